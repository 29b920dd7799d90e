//! The session runner against a scripted in-process device: the order of operations and every exit
//! path (completed, trip, read error, write error, silence, operator stop) ends in the safe command
//! and a disable; faults are latched and logged. Simulated clock only.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::exercise::Progress;
use linarm_ctl::session_log::LogOptions;
use linarm_ctl::{
    read_log, Command, Controller, Device, DeviceStatus, Exercise, Fault, Limits, LinarmError,
    Measured, Safety, Session, SessionConfig, SessionEnd, SessionLog, Setpoint, SimClock,
};
use std::sync::atomic::Ordering;
use std::time::Duration;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Event {
    Command(Command),
    Enable,
    Disable,
    Home,
}

/// An ideal device: carriages jump to their targets, the handle sits at the equilibrium. Scripted
/// misbehaviour by state index.
struct Scripted {
    x1: f64,
    x2: f64,
    n: u64,
    events: Vec<Event>,
    nan_at: Option<u64>,
    silent_from: Option<u64>,
    read_error_at: Option<u64>,
    write_error_at: Option<u64>,
    writes: u64,
}

impl Scripted {
    fn new() -> Self {
        Self {
            x1: 0.35,
            x2: 0.45,
            n: 0,
            events: Vec::new(),
            nan_at: None,
            silent_from: None,
            read_error_at: None,
            write_error_at: None,
            writes: 0,
        }
    }
    fn last_command(&self) -> Option<Command> {
        self.events.iter().rev().find_map(|e| match e {
            Event::Command(c) => Some(*c),
            _ => None,
        })
    }
    fn ends_safe(&self) -> bool {
        // The last two events: the safe command (disabled) then a disable.
        let n = self.events.len();
        n >= 2
            && matches!(self.events[n - 2], Event::Command(c) if !c.enable)
            && self.events[n - 1] == Event::Disable
    }
}

impl Device for Scripted {
    fn poll_state(&mut self, now: Duration) -> linarm_ctl::Result<Option<Measured>> {
        self.n += 1;
        if self.read_error_at == Some(self.n) {
            return Err(LinarmError::Disconnected {
                reason: "scripted".into(),
            });
        }
        if self.silent_from.is_some_and(|k| self.n >= k) {
            return Ok(None);
        }
        let x_m = if self.nan_at == Some(self.n) {
            f64::NAN
        } else {
            0.5 * (self.x1 + self.x2)
        };
        Ok(Some(Measured {
            t: now.as_secs_f64(),
            x1: self.x1,
            x2: self.x2,
            x_m,
            status: DeviceStatus {
                homed: true,
                enabled: true,
                ..Default::default()
            },
            ..Default::default()
        }))
    }
    fn send_command(&mut self, cmd: &Command) -> linarm_ctl::Result<u16> {
        self.writes += 1;
        self.events.push(Event::Command(*cmd));
        if self.write_error_at == Some(self.writes) {
            return Err(LinarmError::Disconnected {
                reason: "scripted write".into(),
            });
        }
        self.x1 = cmd.x1;
        self.x2 = cmd.x2;
        Ok(0)
    }
    fn enable(&mut self) -> linarm_ctl::Result<u16> {
        self.events.push(Event::Enable);
        Ok(0)
    }
    fn disable(&mut self) -> linarm_ctl::Result<u16> {
        self.events.push(Event::Disable);
        Ok(0)
    }
    fn home(&mut self) -> linarm_ctl::Result<u16> {
        self.events.push(Event::Home);
        Ok(0)
    }
    fn estop(&mut self) -> linarm_ctl::Result<u16> {
        self.events.push(Event::Disable);
        Ok(0)
    }
    fn clear_estop(&mut self) -> linarm_ctl::Result<u16> {
        Ok(0)
    }
}

struct Hold(f64);

impl Exercise for Hold {
    fn setpoint(&mut self, t: f64, _m: &Measured) -> Option<Setpoint> {
        (t < self.0).then(|| Setpoint::hold(0.41, 300.0))
    }
    fn progress(&self) -> Progress {
        Progress {
            rep: 1,
            reps: 1,
            ..Default::default()
        }
    }
    fn duration(&self) -> f64 {
        self.0
    }
}

fn session(dev: Scripted) -> Session<Scripted> {
    Session::new(
        dev,
        Controller::linarm_prototype().unwrap(),
        Safety::new(Limits::linarm_prototype()),
        SessionConfig::default(),
    )
    .unwrap()
}

#[test]
fn completed_run_reads_updates_checks_writes_then_stops_safely() {
    let mut s = session(Scripted::new());
    let mut clock = SimClock::new();
    let mut order_ok = true;
    let mut last_n = 0;
    let summary = s
        .run(&mut Hold(0.2), &mut clock, |r, dev| {
            // One read and one write per tick, the write after the read.
            order_ok &= dev.n == last_n + 1 && dev.writes == dev.n;
            last_n = dev.n;
            assert!(r.command.enable);
        })
        .unwrap();
    assert!(order_ok);
    assert_eq!(summary.end, SessionEnd::Completed);
    assert_eq!(s.device().events[0], Event::Enable);
    assert!(
        s.device().ends_safe(),
        "{:?}",
        &s.device().events[s.device().events.len() - 3..]
    );
    assert!(s.safety().latched().is_none());
    assert_eq!(summary.jitter.missed, 0);
    assert!((summary.duration - 0.2).abs() < 2e-3);
}

#[test]
fn nan_state_trips_disables_latches_and_logs_the_fault() {
    let path = std::env::temp_dir().join(format!("linarm-scripted-{}.csv", std::process::id()));
    let mut dev = Scripted::new();
    dev.nan_at = Some(120);
    let log = SessionLog::create(&path, &[], LogOptions::default()).unwrap();
    let mut s = session(dev).with_log(log);
    let mut clock = SimClock::new();
    let summary = s.run(&mut Hold(1.0), &mut clock, |_, _| {}).unwrap();
    assert_eq!(
        summary.end,
        SessionEnd::Faulted(Fault::NonFinite {
            quantity: linarm_ctl::safety::Quantity::Handle
        })
    );
    assert!(s.device().ends_safe());
    // The safe command holds the last good measured carriage positions.
    let safe = s.device().last_command().unwrap();
    assert!(!safe.enable && safe.x1.is_finite() && safe.x2.is_finite());
    // Latched: refused until the explicit re-enable.
    assert!(matches!(
        s.run(&mut Hold(1.0), &mut clock, |_, _| {}),
        Err(LinarmError::FaultLatched { .. })
    ));
    s.finish_log().unwrap();
    let d = read_log(&path).unwrap();
    // Every tick before the fault, and the tripping tick itself (with its fault code).
    assert_eq!(d.records.len(), 120);
    assert!(d.records[..119].iter().all(|r| r.fault == 0 && r.enable));
    assert_eq!(
        d.records[119].fault,
        Fault::NonFinite {
            quantity: linarm_ctl::safety::Quantity::Handle
        }
        .code()
    );
    assert!(!d.records[119].enable);
    assert_eq!(d.faults.len(), 1);
    assert_eq!(d.faults[0].name, "non_finite");
    assert_eq!(d.faults[0].after_record, 120);
    let _ = std::fs::remove_file(&path);

    let mut s = Session::new(
        {
            let mut d = Scripted::new();
            d.nan_at = Some(5);
            d
        },
        Controller::linarm_prototype().unwrap(),
        Safety::new(Limits::linarm_prototype()),
        SessionConfig::default(),
    )
    .unwrap();
    let mut clock = SimClock::new();
    let first = s.run(&mut Hold(0.1), &mut clock, |_, _| {}).unwrap();
    assert!(first.fault().is_some());
    assert!(s.clear_and_enable().unwrap().is_some());
    let again = s.run(&mut Hold(0.1), &mut clock, |_, _| {}).unwrap();
    assert_eq!(again.end, SessionEnd::Completed);
}

#[test]
fn read_error_is_a_link_fault_and_still_stops_safely() {
    let mut dev = Scripted::new();
    dev.read_error_at = Some(50);
    let mut s = session(dev);
    let summary = s
        .run(&mut Hold(1.0), &mut SimClock::new(), |_, _| {})
        .unwrap();
    assert_eq!(summary.end, SessionEnd::Faulted(Fault::Link));
    assert!(s.device().ends_safe());
}

#[test]
fn write_error_is_a_link_fault_and_still_stops_safely() {
    let mut dev = Scripted::new();
    dev.write_error_at = Some(30);
    let mut s = session(dev);
    let summary = s
        .run(&mut Hold(1.0), &mut SimClock::new(), |_, _| {})
        .unwrap();
    assert_eq!(summary.end, SessionEnd::Faulted(Fault::Link));
    assert!(s.device().ends_safe());
}

#[test]
fn silence_trips_the_watchdog_on_the_third_missing_state() {
    let mut dev = Scripted::new();
    dev.silent_from = Some(100);
    let mut s = session(dev);
    let mut clock = SimClock::new();
    let summary = s.run(&mut Hold(1.0), &mut clock, |_, _| {}).unwrap();
    match summary.end {
        SessionEnd::Faulted(Fault::StateTimeout { age, timeout }) => {
            assert!((age - 3e-3).abs() < 1e-9, "age {age}");
            assert_eq!(timeout, 2.5e-3);
        }
        e => panic!("{e:?}"),
    }
    assert_eq!(summary.ticks_without_state, 3);
    assert!(s.device().ends_safe());
}

#[test]
fn operator_stop_flag_stops_safely() {
    let mut s = session(Scripted::new());
    let stop = s.stop_flag();
    let mut n = 0;
    let summary = s
        .run(&mut Hold(10.0), &mut SimClock::new(), |_, _| {
            n += 1;
            if n == 40 {
                stop.store(true, Ordering::Relaxed);
            }
        })
        .unwrap();
    assert_eq!(summary.end, SessionEnd::Stopped);
    assert!(s.device().ends_safe());
    assert!(s.safety().latched().is_none(), "a stop is not a fault");
}

#[test]
fn time_limit_stops_safely() {
    let mut s = Session::new(
        Scripted::new(),
        Controller::linarm_prototype().unwrap(),
        Safety::new(Limits::linarm_prototype()),
        SessionConfig {
            max_duration: Some(0.05),
            ..SessionConfig::default()
        },
    )
    .unwrap();
    let summary = s
        .run(&mut Hold(10.0), &mut SimClock::new(), |_, _| {})
        .unwrap();
    assert_eq!(summary.end, SessionEnd::TimeLimit);
    assert!(s.device().ends_safe());
}

#[test]
fn overruns_are_skipped_and_counted_on_the_simulated_clock() {
    let mut s = session(Scripted::new());
    let clock = SimClock::new();
    let mut c2 = clock.clone();
    let work = clock.clone();
    let mut n = 0;
    let summary = s
        .run(&mut Hold(0.3), &mut c2, |_, _| {
            n += 1;
            if n % 50 == 0 {
                work.advance(2_500_000); // this tick's work took 2.5 periods
            }
        })
        .unwrap();
    assert_eq!(summary.end, SessionEnd::Completed);
    assert!(summary.jitter.missed > 0);
    assert_eq!(
        summary.jitter.missed % 2,
        0,
        "2 deadlines skipped per overrun"
    );
}
