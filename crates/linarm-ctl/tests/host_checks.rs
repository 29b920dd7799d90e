//! The host trusts nothing: every answer of the device is checked every tick, limits hold in
//! absolute time, and a run left without `end` is stopped by its guard. Lockstep over a real pty
//! (the simulator behind `SimDevice`), on the simulated clock; a tampering wrapper plays a device
//! that lies (the states it returns are altered after a given tick).

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::exercise::Progress;
use linarm_ctl::protocol::NackReason;
use linarm_ctl::sim::{FirmwareParams, PatientModel};
use linarm_ctl::{
    Command, Controller, Device, Exercise, ExerciseParams, Fault, Limits, LinkConfig, LinkEvent,
    Measured, Mode, PointToPoint, Safety, Session, SessionConfig, SessionEnd, SimClock, SimConfig,
    SimDevice, Simulator,
};
use std::time::Duration;

fn device(sim: SimConfig, link: impl FnOnce(std::path::PathBuf) -> LinkConfig) -> SimDevice {
    SimDevice::new(sim, link).unwrap()
}

fn homed<D: Device>(dev: D, now: Duration, limits: Limits) -> (Session<D>, SimClock) {
    let clock = SimClock::new();
    clock.advance_to(u64::try_from(now.as_nanos()).unwrap());
    let mut s = Session::new(
        dev,
        Controller::linarm_prototype().unwrap(),
        Safety::new(limits),
        SessionConfig::default(),
    )
    .unwrap();
    let mut c = clock.clone();
    assert!(s.home(&mut c, 60.0).unwrap().status.homed);
    (s, clock)
}

fn reaching(reps: u32) -> PointToPoint {
    let params = ExerciseParams {
        mode: Mode::Assistive,
        k_d: 200.0,
        reps,
        ..ExerciseParams::default()
    };
    PointToPoint::reaching(0.33, 0.48, 1.5, 0.3, params).unwrap()
}

/// A device that alters the states of `inner` from the `from`-th state on.
struct Tamper<D: Device, F: FnMut(u64, &mut Measured)> {
    inner: D,
    n: u64,
    f: F,
}

impl<D: Device, F: FnMut(u64, &mut Measured)> Device for Tamper<D, F> {
    fn poll_state(&mut self, now: Duration) -> linarm_ctl::Result<Option<Measured>> {
        let s = self.inner.poll_state(now)?;
        Ok(s.map(|mut m| {
            self.n += 1;
            (self.f)(self.n, &mut m);
            m
        }))
    }
    fn send_command(&mut self, cmd: &Command) -> linarm_ctl::Result<u16> {
        self.inner.send_command(cmd)
    }
    fn enable(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.enable()
    }
    fn disable(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.disable()
    }
    fn home(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.home()
    }
    fn estop(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.estop()
    }
    fn clear_estop(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.clear_estop()
    }
    fn heartbeat(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.heartbeat()
    }
    fn drain_events(&mut self, f: &mut dyn FnMut(&LinkEvent)) {
        self.inner.drain_events(f)
    }
    fn state_period(&self) -> Duration {
        self.inner.state_period()
    }
    fn with_simulator(&mut self, f: &mut dyn FnMut(&mut Simulator)) -> bool {
        self.inner.with_simulator(f)
    }
}

/// Runs 1 rep of reaching on a homed simulated device whose states are altered by `f` after
/// homing (state numbers count from the first state of the run).
fn run_tampered(f: impl FnMut(u64, &mut Measured)) -> linarm_ctl::SessionSummary {
    let dev = device(SimConfig::default(), LinkConfig::new);
    let now = dev.now();
    let (s, clock) = homed(dev, now, Limits::linarm_prototype());
    // Re-wrap the homed device: the tampering starts with the run.
    let dev = Tamper {
        inner: into_device(s),
        n: 0,
        f,
    };
    let mut s = Session::new(
        dev,
        Controller::linarm_prototype().unwrap(),
        Safety::new(Limits::linarm_prototype()),
        SessionConfig::default(),
    )
    .unwrap();
    let mut c = clock;
    s.run(&mut reaching(1), &mut c, |_, _| {}).unwrap()
}

/// Takes the device back out of a session (homing leaves it homed and disabled).
fn into_device<D: Device>(s: Session<D>) -> D {
    s.into_device()
}

#[test]
fn a_device_that_clears_enabled_for_300_ms_ends_the_session_with_enable_lost() {
    let s = run_tampered(|n, m| {
        if (2000..2300).contains(&n) {
            m.status.enabled = false;
        }
    });
    assert_eq!(s.end, SessionEnd::Faulted(Fault::EnableLost));
    assert_eq!(s.states, 2000, "caught on the first such state");
}

#[test]
fn carriage_1_beyond_carriage_2_ends_the_session() {
    let s = run_tampered(|n, m| {
        if n >= 1500 {
            std::mem::swap(&mut m.x1, &mut m.x2);
        }
    });
    assert!(
        matches!(s.end, SessionEnd::Faulted(Fault::CarriageOrder { x1, x2 }) if x1 > x2),
        "{:?}",
        s.end
    );
    assert_eq!(s.states, 1500);
}

#[test]
fn device_time_that_goes_back_freezes_or_jumps_ends_the_session() {
    for (what, tamper) in [
        ("back", -0.5),
        ("frozen", f64::NAN), // replaced by the previous state's time below
        ("jump", 10.0),
    ] {
        let mut prev_t = 0.0;
        let s = run_tampered(|n, m| {
            if n == 1200 {
                m.t = if tamper.is_nan() {
                    prev_t
                } else {
                    m.t + tamper
                };
            }
            prev_t = m.t;
        });
        assert!(
            matches!(s.end, SessionEnd::Faulted(Fault::DeviceTime { .. })),
            "{what}: {:?}",
            s.end
        );
        assert_eq!(s.states, 1200, "{what}");
    }
}

#[test]
fn stale_state_nacks_end_the_session_with_a_named_fault() {
    // A firmware that refuses every target whose ack lags its frame sequence at all, streaming
    // 10 states per host tick: the host's newest state is always a few frames old when its
    // targets arrive — what a host that fell behind sees, every tick (the 4 007 of 4 513).
    let firmware = FirmwareParams {
        max_ack_lag: 0,
        ..SimConfig::default().firmware
    };
    let dev = device(
        SimConfig {
            firmware,
            ..SimConfig::default()
        },
        |p| LinkConfig {
            state_period_us: 100,
            ..LinkConfig::new(p)
        },
    );
    let now = dev.now();
    let (mut s, mut clock) = homed(dev, now, Limits::linarm_prototype());
    let summary = s.run(&mut reaching(3), &mut clock, |_, _| {}).unwrap();
    let k = Limits::linarm_prototype().max_consecutive_nacks.unwrap();
    assert_eq!(
        summary.end,
        SessionEnd::Faulted(Fault::Nacked {
            reason: NackReason::StaleState,
            count: k,
            max: k
        }),
        "{summary:?}"
    );
    // Counted to the end of the tick that tripped (the device answers in bursts).
    let n = summary.answers.nacks_for(NackReason::StaleState);
    assert!((u64::from(k)..u64::from(k) + 10).contains(&n), "{n}");
    assert!(
        summary.ticks < 100,
        "stopped within a few ticks: {}",
        summary.ticks
    );
}

#[test]
fn a_100_ms_host_stall_ramps_the_targets_it_never_jumps() {
    // A device watchdog and a host state watchdog longer than the stall, so the session lives
    // through it and the first command after it shows what the rate limiter does.
    let dev = device(SimConfig::default(), |p| LinkConfig {
        watchdog_ms: 500,
        ..LinkConfig::new(p)
    });
    let limits = Limits {
        state_timeout: Some(0.3),
        ..Limits::linarm_prototype()
    };
    let now = dev.now();
    let (mut s, mut clock) = homed(dev, now, limits);
    let mut ex = reaching(1);
    let rate = limits.max_target_rate.unwrap();
    let max_step = limits.max_target_step.unwrap();
    let mut run = s.begin(&mut clock).unwrap();
    let mut prev: Option<(u64, Command)> = None;
    let mut worst_jump: f64 = 0.0;
    let mut worst_rate_excess: f64 = f64::NEG_INFINITY;
    let mut after_stall = None;
    for tick in 0..4000u32 {
        if [1700, 2500, 2600].contains(&tick) {
            clock.advance(100_000_000); // the host froze for 100 ms (a CPU quota)
        }
        let (now, dt) = run.wait(&mut clock).unwrap();
        let mut sent = None;
        let end = run.tick(
            &mut clock,
            now,
            dt,
            |t, m| ex.setpoint(t, m).map(|sp| (sp, ex.progress())),
            |r, _| sent = Some((r.now_ns, r.command)),
        );
        assert!(end.is_none(), "tick {tick}: {end:?}");
        if let (Some((t0, c0)), Some((t1, c1))) = (prev, sent) {
            let step = (c1.x1 - c0.x1).abs().max((c1.x2 - c0.x2).abs());
            let dt = (t1 - t0) as f64 * 1e-9;
            worst_jump = worst_jump.max(step);
            worst_rate_excess = worst_rate_excess.max(step - rate * dt);
            if tick == 1700 {
                after_stall = Some((step, dt));
            }
        }
        if sent.is_some() {
            prev = sent;
        }
    }
    let summary = run.end(SessionEnd::Stopped, &mut clock);
    let (step, dt) = after_stall.unwrap();
    assert!(dt > 0.1, "the stall is in the command times: {dt}");
    // Without the step limit, 0.3 m/s × 0.101 s = 30 mm would have been allowed.
    assert!(step <= max_step + 1e-12, "step after the stall {step}");
    assert!(worst_jump <= max_step + 1e-12, "largest step {worst_jump}");
    assert!(
        worst_rate_excess <= 1e-12,
        "rate exceeded by {worst_rate_excess}"
    );
    assert!(summary.safety.rate_limits > 0);
    assert!(summary.answers.worst_state_age >= 0.1);
    assert!(summary.answers.late_states >= 3);
}

#[test]
fn a_run_left_without_end_is_stopped_by_its_guard() {
    let dev = device(SimConfig::default(), LinkConfig::new);
    let now = dev.now();
    let (mut s, mut clock) = homed(dev, now, Limits::linarm_prototype());
    fn left_by_question_mark<D: Device>(
        s: &mut Session<D>,
        clock: &mut SimClock,
    ) -> Result<(), &'static str> {
        let mut run = s.begin(clock).map_err(|_| "begin")?;
        let mut ex = reaching(1);
        for _ in 0..500 {
            let (now, dt) = run.wait(clock).map_err(|_| "wait")?;
            let _ = run.tick(
                clock,
                now,
                dt,
                |t, m| ex.setpoint(t, m).map(|sp| (sp, Progress::default())),
                |_, _| {},
            );
        }
        Err("something failed mid-run") // the guard is dropped here, without end()
    }
    assert!(left_by_question_mark(&mut s, &mut clock).is_err());
    assert_eq!(s.safety().latched(), Some(Fault::Aborted));
    let t = s.device().now() + Duration::from_millis(5);
    s.device_mut().advance(t).unwrap();
    assert!(!s
        .device()
        .sim()
        .status()
        .contains(linarm_ctl::protocol::Status::ENABLED));
    // And a new run is refused until the operator re-enables explicitly.
    assert!(s.begin(&mut clock).is_err());
}

#[test]
fn a_panic_mid_run_is_stopped_by_the_guard_too() {
    let dev = device(SimConfig::default(), LinkConfig::new);
    let now = dev.now();
    let (mut s, mut clock) = homed(dev, now, Limits::linarm_prototype());
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut run = s.begin(&mut clock).unwrap();
        let mut ex = reaching(1);
        for i in 0..300 {
            let (now, dt) = run.wait(&mut clock).unwrap();
            let _ = run.tick(
                &mut clock,
                now,
                dt,
                |t, m| ex.setpoint(t, m).map(|sp| (sp, Progress::default())),
                |_, _| assert!(i < 200, "an observer bug"),
            );
        }
    }));
    assert!(r.is_err());
    assert_eq!(s.safety().latched(), Some(Fault::Aborted));
    let t = s.device().now() + Duration::from_millis(5);
    s.device_mut().advance(t).unwrap();
    assert!(!s
        .device()
        .sim()
        .status()
        .contains(linarm_ctl::protocol::Status::ENABLED));
}

#[test]
fn the_summary_counts_what_the_device_answered() {
    let dev = device(
        SimConfig {
            patient: PatientModel::Free,
            ..SimConfig::default()
        },
        LinkConfig::new,
    );
    let now = dev.now();
    let limits = Limits {
        state_timeout: Some(0.025),
        ..Limits::linarm_prototype()
    };
    let (mut s, mut clock) = homed(dev, now, limits);
    // Lose some device frames mid-run: small gaps are counted, not fatal.
    let t = s.device().now() + Duration::from_millis(1500);
    s.device_mut().sim_mut().schedule(
        t,
        linarm_ctl::sim::SimFault::DropBytes {
            dir: linarm_ctl::sim::Direction::ToHost,
            count: 60,
        },
    );
    let summary = s.run(&mut reaching(1), &mut clock, |_, _| {}).unwrap();
    assert_eq!(summary.end, SessionEnd::Completed, "{summary:?}");
    assert!(summary.answers.seq_gaps >= 1 && summary.answers.frames_lost >= 2);
    assert_eq!(summary.answers.nacks(), 0);
}

#[test]
fn leaving_an_e_stop_takes_the_challenge_then_an_explicit_enable() {
    let dev = device(SimConfig::default(), LinkConfig::new);
    let now = dev.now();
    let (mut s, mut clock) = homed(dev, now, Limits::linarm_prototype());
    s.estop().unwrap();
    // The session refuses to run while the e-stop is latched.
    assert!(s.run(&mut reaching(1), &mut clock, |_, _| {}).is_err());
    // Clearing the host's latch and enabling is not enough: the device keeps its e-stop and
    // refuses the enable (ENABLE never clears an e-stop in protocol v2).
    s.clear_and_enable().unwrap();
    let summary = s.run(&mut reaching(1), &mut clock, |_, _| {}).unwrap();
    assert!(
        matches!(
            summary.end,
            SessionEnd::Faulted(Fault::EStop)
                | SessionEnd::Faulted(Fault::Nacked {
                    reason: NackReason::EStopLatched,
                    ..
                })
        ),
        "{:?}",
        summary.end
    );
    assert!(summary.states <= 2, "refused at once: {}", summary.states);
    // The operator's deliberate action: answer the device's challenge, then re-enable.
    s.clear_estop().unwrap();
    let t = s.device().now() + Duration::from_millis(5);
    s.device_mut().advance(t).unwrap();
    clock.advance_to(u64::try_from(t.as_nanos()).unwrap());
    assert!(!s
        .device()
        .sim()
        .status()
        .contains(linarm_ctl::protocol::Status::ESTOP));
    s.clear_and_enable().unwrap();
    let summary = s.run(&mut reaching(1), &mut clock, |_, _| {}).unwrap();
    assert_eq!(summary.end, SessionEnd::Completed, "{summary:?}");
}
