//! Set-point mode (protocol v3) end to end: the host streams set-points at 100 Hz over a real pty,
//! the simulator runs the firmware core (`linarm-fw`), whose own 1 kHz loop renders them. Lockstep
//! tests run on a simulated clock (a host stall is the clock jumping while the host does nothing);
//! the real-time test runs the same exercise against the threaded simulator.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::NackReason;
use linarm_ctl::runner::SETPOINT_COMMAND_WATCHDOG_MS;
use linarm_ctl::sim::RealtimeSim;
use linarm_ctl::{
    connect_realtime, run_exercise, ExerciseSpec, Fault, LinkConfig, MonotonicClock,
    RealtimeSimDevice, RunOptions, SessionEnd, SimClock, SimConfig, SimDevice, Simulator,
    TickReport,
};
use std::sync::{atomic::AtomicBool, Arc};
use std::time::Duration;

fn setpoint_device() -> SimDevice {
    SimDevice::new(SimConfig::default(), |p| LinkConfig {
        watchdog_ms: SETPOINT_COMMAND_WATCHDOG_MS,
        ..LinkConfig::new(p)
    })
    .unwrap()
}

fn opts() -> RunOptions {
    RunOptions {
        setpoint_rate_hz: Some(100.0),
        ..RunOptions::default()
    }
}

/// Runs the default 3-rep reaching exercise in set-point mode; `stall(t)` says how long the host
/// stalls (its clock jumps, nothing is read or sent) after the tick at session time t.
fn run_with_stalls(
    mut stall: impl FnMut(f64) -> Option<Duration>,
) -> (linarm_ctl::SessionSummary, Vec<TickReport>) {
    let dev = setpoint_device();
    let clock = SimClock::new();
    clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
    let mut c = clock.clone();
    let mut ticks = Vec::new();
    let out = run_exercise(
        dev,
        &mut c,
        &ExerciseSpec::default(),
        &opts(),
        Arc::new(AtomicBool::new(false)),
        &mut |r| {
            ticks.push(*r);
            if let Some(d) = stall(r.t) {
                clock.advance(u64::try_from(d.as_nanos()).unwrap());
            }
        },
    )
    .unwrap();
    (out.summary, ticks)
}

#[test]
fn a_three_rep_exercise_in_setpoint_mode_completes_rendered_by_the_device() {
    let (s, ticks) = run_with_stalls(|_| None);
    assert_eq!(s.end, SessionEnd::Completed, "{:?}", s.end);
    assert_eq!(s.reps, 3);
    assert_eq!(s.answers.nacks(), 0, "{:?}", s.answers);
    assert_eq!(s.answers.fault_reports, 0);
    // 100 Hz set-points over a 1 kHz state stream: one tick per 10 ms.
    let per_s = ticks.len() as f64 / s.duration;
    assert!((per_s - 100.0).abs() < 2.0, "{per_s} ticks/s");
    // The device renders the exercise's stiffness (200 N/m) and estimates the force itself.
    let moving: Vec<_> = ticks.iter().filter(|r| r.t > 1.5).collect();
    assert!(moving.iter().all(|r| (r.telemetry.k_d - 200.0).abs() < 0.1));
    assert!(moving.iter().any(|r| r.telemetry.force.abs() > 0.5));
    // The handle followed the reaching profile (the device's loop moved the carriages).
    let max_x = ticks
        .iter()
        .filter_map(|r| r.measured.map(|m| m.x_m))
        .fold(0.0, f64::max);
    assert!(max_x > 0.44, "reached {max_x}");
}

#[test]
fn a_300_ms_host_stall_twice_in_setpoint_mode_completes_with_zero_faults() {
    let mut stalls = vec![2.0, 4.0];
    let (s, ticks) = run_with_stalls(|t| {
        if stalls.first().is_some_and(|&at| t >= at) {
            stalls.remove(0);
            Some(Duration::from_millis(300))
        } else {
            None
        }
    });
    assert!(stalls.is_empty(), "both stalls happened");
    assert_eq!(s.end, SessionEnd::Completed, "{:?}", s.end);
    assert_eq!(s.reps, 3);
    assert_eq!(s.answers.nacks(), 0);
    assert_eq!(
        s.answers.fault_reports, 0,
        "no FAULT frame, not even the event"
    );
    // The stalls are real: the host saw the 300 ms gaps (the device kept streaming meanwhile).
    let gaps = ticks.windows(2).filter(|w| w[1].t - w[0].t > 0.29).count();
    assert_eq!(gaps, 2);
    assert!(s.answers.worst_state_age > 0.29, "{:?}", s.answers);
}

#[test]
fn a_1_s_host_stall_ramps_the_device_to_passive_and_the_host_reports_the_setpoint_watchdog() {
    let mut once = true;
    let (s, ticks) = run_with_stalls(|t| {
        (once && t >= 2.0).then(|| {
            once = false;
            Duration::from_secs(1)
        })
    });
    match s.end {
        SessionEnd::Faulted(Fault::SetpointTimeout { gap }) => {
            assert!((1.0..=1.02).contains(&gap), "gap {gap}");
        }
        e => panic!("{e:?}"),
    }
    // The device's SETPOINT_WATCHDOG event frame may be among the frames dropped while the host
    // stalled (`docs/protocol.md` §1); SETPOINT_STALE in every state since is what the host acts on.
    assert!(s.answers.fault_reports <= 1, "{:?}", s.answers);
    // The state the host tripped on shows the device ramping down from 200 N/m (or already passive;
    // which state of the stall survives the dropped frames varies; the ramp itself is checked on the
    // firmware core in crates/linarm-fw/tests/setpoint_mode.rs).
    let last = ticks.last().unwrap();
    assert_eq!(last.tripped.map(|f| f.name()), Some("setpoint_timeout"));
    assert!(last.telemetry.k_d < 199.0, "k {}", last.telemetry.k_d);
    assert!(Fault::SetpointTimeout { gap: 0.6 }
        .to_string()
        .contains("passive"));
}

#[test]
fn the_setpoint_rate_is_validated() {
    for bad in [0.0, 10.0, 1000.0, f64::NAN] {
        let o = RunOptions {
            setpoint_rate_hz: Some(bad),
            ..RunOptions::default()
        };
        assert!(o.validate().is_err(), "{bad}");
    }
    assert!(opts().validate().is_ok());
    assert_eq!(NackReason::OutOfRange.name(), "OutOfRange");
}

/// The 3-rep exercise (t_move 0.8 s) in set-point mode over a pty against a fresh real-time
/// simulator, on the wall clock; the simulator is handed back (not yet stopped) for its counters.
fn realtime_exercise() -> (linarm_ctl::Result<linarm_ctl::RunOutcome>, RealtimeSim) {
    let sim = Simulator::new(SimConfig::default()).unwrap();
    let rt = sim.spawn_realtime(Duration::from_micros(250)).unwrap();
    let link = connect_realtime(LinkConfig {
        watchdog_ms: SETPOINT_COMMAND_WATCHDOG_MS,
        ..LinkConfig::new(rt.port_path())
    })
    .unwrap();
    let dev = RealtimeSimDevice::new(link, &rt);
    let spec = ExerciseSpec {
        t_move: 0.8,
        rest: 0.2,
        lead_in: 0.3,
        ..ExerciseSpec::default()
    };
    let out = run_exercise(
        dev,
        &mut MonotonicClock,
        &spec,
        &opts(),
        Arc::new(AtomicBool::new(false)),
        &mut |_| {},
    );
    (out, rt)
}

#[test]
fn the_same_exercise_over_a_pty_against_the_realtime_simulator_in_setpoint_mode() {
    let (out, rt) = realtime_exercise();
    let _ = rt.stop();
    let s = out.unwrap().summary;
    assert_eq!(
        s.end,
        SessionEnd::Completed,
        "{:?} {:?}",
        s.end,
        s.link_error
    );
    assert_eq!(s.reps, 3);
    assert_eq!(s.answers.nacks(), 0);
}

/// Under a CPU-hog load (one busy thread per core), the 3-rep exercise in set-point mode against the
/// real-time simulator completes every time. Ignored by default (it takes minutes and loads the
/// machine): `cargo test -p linarm-ctl --release --test setpoint_mode -- --ignored` (runs from
/// `LINARM_HOG_RUNS`, default 20; busy threads from `LINARM_HOG_THREADS`, default one per core).
#[test]
#[ignore = "minutes of real time under a CPU-hog load"]
fn twenty_runs_under_cpu_hog_load_complete() {
    use std::sync::atomic::Ordering;
    let runs: u32 = std::env::var("LINARM_HOG_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20);
    let stop = Arc::new(AtomicBool::new(false));
    let cores = std::env::var("LINARM_HOG_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()));
    let hogs: Vec<_> = (0..cores)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 1u64;
                while !stop.load(Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let mut ends = Vec::new();
    for _ in 0..runs {
        let (out, rt) = realtime_exercise();
        let rts = rt.stats();
        let fw = rt.with(|s| s.stats().firmware).unwrap_or_default();
        let _ = rt.stop();
        let line = match &out {
            Ok(o) => {
                let s = &o.summary;
                format!(
                    "{:?} host: setpoints {} max gap at write {:.3} s, ticks {} without state {}, worst state age {:.3} s; \
                     sim thread: max step {:?}, skipped {:?} in {} skips; fw: setpoint timeouts {}, rx overflow {} B, bad frames {}, commands {}, nacks {} (replayed {}), host nacks {}",
                    s.end, s.setpoints_sent, s.max_setpoint_gap, s.ticks, s.ticks_without_state,
                    s.answers.worst_state_age, rts.max_step, rts.skipped, rts.skips,
                    fw.setpoint_timeouts, fw.rx_overflow_bytes, fw.rx_bad_frames, fw.commands, fw.nacks, fw.replayed, s.answers.nacks()
                )
            }
            Err(e) => format!("error {e}"),
        };
        eprintln!("run {}: {line}", ends.len() + 1);
        ends.push(out.map(|o| (o.summary.end, o.summary.max_setpoint_gap)));
    }
    stop.store(true, Ordering::Relaxed);
    for h in hogs {
        let _ = h.join();
    }
    eprintln!("{ends:?}");
    let completed = ends
        .iter()
        .filter(|e| matches!(e, Ok((SessionEnd::Completed, _))))
        .count();
    assert_eq!(completed, runs as usize, "{ends:?}");
}
