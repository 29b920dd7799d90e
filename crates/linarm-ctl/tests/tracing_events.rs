//! `tracing` for integrators: a session run through `run_exercise` on the lockstep simulator emits
//! the runner's span and its events, and the link's handshake event, to an installed subscriber
//! (and nothing is printed without one: the library installs none).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use linarm_ctl::{run_exercise, ExerciseSpec, RunOptions, SimClock, SimConfig, SimDevice};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id, Record};
use tracing::{Event, Metadata, Subscriber};

/// Records span names and event messages.
#[derive(Default)]
struct Recorder {
    next: AtomicU64,
    spans: Mutex<Vec<String>>,
    messages: Mutex<Vec<String>>,
}

struct Message<'a>(&'a mut String);

impl Visit for Message<'_> {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            *self.0 = format!("{value:?}");
        }
    }
}

/// The subscriber handed to `tracing` (the test keeps another handle to read the records).
struct Handle(Arc<Recorder>);

impl Subscriber for Handle {
    fn enabled(&self, _: &Metadata<'_>) -> bool {
        true
    }
    fn new_span(&self, span: &Attributes<'_>) -> Id {
        self.0
            .spans
            .lock()
            .unwrap()
            .push(span.metadata().name().to_owned());
        Id::from_u64(self.0.next.fetch_add(1, Ordering::Relaxed) + 1)
    }
    fn record(&self, _: &Id, _: &Record<'_>) {}
    fn record_follows_from(&self, _: &Id, _: &Id) {}
    fn event(&self, event: &Event<'_>) {
        let mut m = String::new();
        event.record(&mut Message(&mut m));
        self.0.messages.lock().unwrap().push(m);
    }
    fn enter(&self, _: &Id) {}
    fn exit(&self, _: &Id) {}
}

#[test]
fn a_session_reports_its_span_and_events_to_an_installed_subscriber() {
    let rec = Arc::new(Recorder::default());
    let summary = tracing::subscriber::with_default(Handle(Arc::clone(&rec)), || {
        let dev = SimDevice::new(SimConfig::default(), linarm_ctl::LinkConfig::new).unwrap();
        let mut clock = SimClock::new();
        clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
        let spec = ExerciseSpec {
            reps: 1,
            ..ExerciseSpec::default()
        };
        run_exercise(
            dev,
            &mut clock,
            &spec,
            &RunOptions::default(),
            Arc::new(AtomicBool::new(false)),
            &mut |_| {},
        )
        .unwrap()
        .summary
    });
    assert_eq!(summary.reps, 1);
    let spans = rec.spans.lock().unwrap();
    assert!(spans.iter().any(|s| s == "run_exercise"), "{spans:?}");
    let messages = rec.messages.lock().unwrap();
    for m in [
        "session starts: homing",
        "homed: the exercise runs",
        "session over",
        "handshake answered",
    ] {
        assert!(
            messages.iter().any(|x| x == m),
            "missing {m:?} in {messages:?}"
        );
    }
}
