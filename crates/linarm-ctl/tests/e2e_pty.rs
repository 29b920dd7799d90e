//! Lockstep end-to-end over a real pty: the session (controller + safety + log) drives the simulated
//! device through the serial link. Simulated time only; no wall-clock assertion anywhere.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::exercise::Progress;
use linarm_ctl::session_log::LogOptions;
use linarm_ctl::sim::{PatientModel, ReachingProfile};
use linarm_ctl::{
    read_log, Controller, Exercise, ExerciseParams, Limits, Measured, Mode, PointToPoint, Safety,
    Session, SessionConfig, SessionEnd, SessionLog, Setpoint, SimClock, SimConfig, SimDevice,
};
use vsm_core::{EncoderResolution, QuadSpring};

fn session(patient: PatientModel) -> (Session<SimDevice>, SimClock) {
    session_with(patient, Limits::linarm_prototype())
}

fn session_with(patient: PatientModel, limits: Limits) -> (Session<SimDevice>, SimClock) {
    let dev = SimDevice::new(
        SimConfig {
            patient,
            ..SimConfig::default()
        },
        linarm_ctl::LinkConfig::new,
    )
    .unwrap();
    let clock = SimClock::new();
    clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
    let ctl = Controller::linarm_prototype().unwrap();
    let safety = Safety::new(limits);
    let s = Session::new(dev, ctl, safety, SessionConfig::default()).unwrap();
    (s, clock)
}

fn homed_session(patient: PatientModel) -> (Session<SimDevice>, SimClock) {
    homed_session_with(patient, Limits::linarm_prototype())
}

fn homed_session_with(patient: PatientModel, limits: Limits) -> (Session<SimDevice>, SimClock) {
    let (mut s, mut clock) = session_with(patient, limits);
    let m = s.home(&mut clock, 60.0).unwrap();
    assert!(m.status.homed);
    (s, clock)
}

const START: f64 = 0.33;
const GOAL: f64 = 0.48;
const T_MOVE: f64 = 1.5;
const T_HOLD: f64 = 0.3;
const LEAD_IN: f64 = 1.0;

#[test]
fn ten_reaching_reps_in_each_mode() {
    for mode in Mode::ALL {
        let (mut s, mut clock) = homed_session(PatientModel::Free);
        // The patient tries to follow the same reaching profile, through an arm impedance.
        let t0 = s.device().now().as_secs_f64() + LEAD_IN;
        let profile = ReachingProfile {
            start_m: START,
            end_m: GOAL,
            duration_s: T_MOVE,
            rest_s: T_HOLD,
            t0_s: t0,
        };
        s.device_mut()
            .sim_mut()
            .set_patient(PatientModel::Reaching {
                profile,
                k: 300.0,
                c: 10.0,
            });
        let params = ExerciseParams {
            mode,
            k_d: 200.0,
            corridor: 0.02,
            reps: 10,
            rest: T_HOLD,
            lead_in: LEAD_IN,
        };
        let mut ex = PointToPoint::reaching(START, GOAL, T_MOVE, T_HOLD, params).unwrap();
        let limits = *s.safety().limits();
        let mut outside = 0u64;
        let mut max_track_err: f64 = 0.0;
        let mut peak = f64::MIN;
        let summary = s
            .run(&mut ex, &mut clock, |r, _dev| {
                let c = r.command;
                let ok = c.x1 >= limits.carriage_min.unwrap() - 1e-12
                    && c.x2 <= limits.carriage_max.unwrap() + 1e-12
                    && c.x2 >= c.x1
                    && c.x2 - c.x1 <= limits.max_pretension.unwrap() + 1e-12;
                outside += u64::from(!ok);
                if let Some(m) = r.measured {
                    if r.t > LEAD_IN {
                        max_track_err = max_track_err.max((m.x_m - r.x_ref).abs());
                        peak = peak.max(m.x_m);
                    }
                }
            })
            .unwrap();
        assert_eq!(summary.end, SessionEnd::Completed, "{mode:?}: {summary:?}");
        assert_eq!(summary.reps, 10, "{mode:?}");
        assert_eq!(outside, 0, "{mode:?}: commands outside the limits");
        assert_eq!(summary.safety.trips, 0);
        assert_eq!(summary.ticks_without_state, 0, "{mode:?}");
        eprintln!(
            "{mode:?}: ticks {} max |x_m - x_ref| {:.1} mm, peak x_m {:.3} m, max |f| {:.1} N",
            summary.ticks,
            max_track_err * 1e3,
            peak,
            summary.max_force
        );
        match mode {
            // Device and patient agree: the handle follows the reference closely.
            Mode::Assistive | Mode::Corrective => {
                assert!(max_track_err < 0.02, "{mode:?} {max_track_err}")
            }
            // The patient moves against the spring: the goal is not fully reached, but movement happens.
            Mode::Resistive => assert!(peak > START + 0.05 && peak < GOAL, "{peak}"),
            // The device yields: the patient reaches the goal.
            Mode::Passive => assert!(peak > GOAL - 0.02, "{peak}"),
        }
    }
}

/// An exercise that holds the equilibrium at `x` with stiffness `k_d` for `duration` seconds.
struct HoldFor {
    x: f64,
    k_d: f64,
    duration: f64,
}

impl Exercise for HoldFor {
    fn setpoint(&mut self, t: f64, _m: &Measured) -> Option<Setpoint> {
        (t < self.duration).then(|| Setpoint::hold(self.x, self.k_d))
    }
    fn progress(&self) -> Progress {
        Progress::default()
    }
    fn duration(&self) -> f64 {
        self.duration
    }
}

#[test]
fn rendered_stiffness_within_5_percent_and_force_within_fig15_bound() {
    let spring = QuadSpring::linarm_prototype();
    let res = EncoderResolution::linarm_prototype();
    let x0 = 0.40;
    for (k_d, offset) in [
        (30.0, 0.06),
        (60.0, 0.06),
        (100.0, 0.06),
        (150.0, 0.06),
        (300.0, 0.05),
        (400.0, 0.05),
        (500.0, 0.05),
        (650.0, 0.045),
        (800.0, 0.04),
    ] {
        // The hand holds the handle firmly at x0 + offset: a 20 kN/m clamp, far stiffer than an arm,
        // so the frozen-handle plausibility check (which assumes at most 5 kN/m) is switched off:
        // a clamped handle is indistinguishable from a frozen encoder.
        let hand = x0 + offset;
        let limits = Limits {
            max_hold_stiffness: None,
            ..Limits::linarm_prototype()
        };
        let (mut s, mut clock) = homed_session_with(
            PatientModel::Held {
                x_m: hand,
                k: 20_000.0,
                c: 200.0,
            },
            limits,
        );
        assert!(k_d < s.controller().k_d_max(), "feasible");
        let mut ex = HoldFor {
            x: x0,
            k_d,
            duration: 3.0,
        };
        let mut samples = Vec::new();
        let summary = s
            .run(&mut ex, &mut clock, |r, dev| {
                if r.t > 2.0 {
                    let truth = dev.sim().truth();
                    samples.push((r.telemetry, truth, r.measured));
                }
            })
            .unwrap();
        assert_eq!(summary.end, SessionEnd::Completed);
        let n = samples.len() as f64;
        let mut k_sum = 0.0;
        let mut worst_force_excess: f64 = f64::MIN;
        for (tel, truth, m) in &samples {
            // Rendered stiffness: the force the device applies to the hand over the hand's
            // displacement from the virtual spring's anchor x_d.
            k_sum += -truth.f_spring / (truth.x_m - tel.x_d);
            let m = m.unwrap();
            let bound = spring
                .estimate_error(m.d_q(), m.l_q(), res)
                .unwrap()
                .force_bound;
            // True external force in equilibrium = −f_spring (static hold).
            let err = (tel.force - (-truth.f_spring)).abs();
            worst_force_excess = worst_force_excess.max(err - bound);
        }
        let k_rendered = k_sum / n;
        let rel = (k_rendered - k_d).abs() / k_d;
        eprintln!("k_d {k_d}: rendered {k_rendered:.1} N/m ({:.2} %), force excess over bound {worst_force_excess:.3} N", rel * 100.0);
        assert!(rel < 0.05, "k_d {k_d}: rendered {k_rendered}");
        assert!(
            worst_force_excess <= 1e-9,
            "force estimate beyond the Fig. 15 bound by {worst_force_excess} N"
        );
    }
}

#[test]
fn stiffness_beyond_reach_is_clamped_and_reported() {
    let (mut s, mut clock) = homed_session(PatientModel::Free);
    let mut ex = HoldFor {
        x: 0.4,
        k_d: 5_000.0,
        duration: 0.5,
    };
    let summary = s.run(&mut ex, &mut clock, |_, _| {}).unwrap();
    assert_eq!(summary.end, SessionEnd::Completed);
    assert!(summary.stiffness_clamped_ticks > 0);
}

#[test]
fn session_log_has_every_tick_and_reads_back() {
    let path = std::env::temp_dir().join(format!("linarm-e2e-log-{}.csv", std::process::id()));
    let (s, mut clock) = homed_session(PatientModel::Free);
    let log =
        SessionLog::create(&path, &[("exercise", "hold".into())], LogOptions::default()).unwrap();
    let mut s = s.with_log(log);
    let mut ex = HoldFor {
        x: 0.4,
        k_d: 200.0,
        duration: 0.5,
    };
    let summary = s.run(&mut ex, &mut clock, |_, _| {}).unwrap();
    let stats = s.finish_log().unwrap().unwrap();
    assert_eq!(stats.dropped, 0);
    let d = read_log(&path).unwrap();
    assert!(d.complete);
    assert_eq!(d.meta("exercise"), Some("hold"));
    // The last state ends the exercise: no command, no record.
    assert_eq!(d.records.len() as u64 + 1, summary.states);
    assert!(d.records.iter().all(|r| r.k_d == 200.0));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn device_clocked_reaching_over_the_pty() {
    use linarm_ctl::Clocking;
    let mut dev = SimDevice::new(SimConfig::default(), linarm_ctl::LinkConfig::new).unwrap();
    let clock = SimClock::new();
    dev.attach_clock(clock.clone());
    let cfg = SessionConfig {
        clocking: Clocking::DeviceClocked,
        ..SessionConfig::default()
    };
    let safety = Safety::new(Limits::linarm_prototype());
    let mut s = Session::new(dev, Controller::linarm_prototype().unwrap(), safety, cfg).unwrap();
    let mut c = clock.clone();
    s.home(&mut c, 60.0).unwrap();
    let params = ExerciseParams {
        mode: Mode::Assistive,
        reps: 2,
        ..ExerciseParams::default()
    };
    let mut ex = PointToPoint::reaching(START, GOAL, T_MOVE, T_HOLD, params).unwrap();
    let mut max_err: f64 = 0.0;
    let summary = s
        .run(&mut ex, &mut c, |r, _| {
            if let Some(m) = r.measured {
                max_err = max_err.max((m.x_m - r.x_ref).abs());
            }
        })
        .unwrap();
    assert_eq!(summary.end, SessionEnd::Completed, "{summary:?}");
    assert_eq!(summary.reps, 2);
    // The state stream is the clock: one tick per state, none missed.
    assert_eq!(summary.ticks_without_state, 0);
    assert_eq!(summary.jitter.missed, 0);
    assert!(max_err < 0.1, "{max_err}");
}

#[test]
fn bilateral_mirror_and_shared_target_over_two_ptys() {
    use linarm_ctl::exercise::Coupling;
    use linarm_ctl::run_bilateral;
    for coupling in [Coupling::SharedTarget, Coupling::Mirror { axis: 0.4 }] {
        let clock = SimClock::new();
        let mk = || {
            let dev = SimDevice::new(SimConfig::default(), linarm_ctl::LinkConfig::new).unwrap();
            clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap());
            Session::new(
                dev,
                Controller::linarm_prototype().unwrap(),
                Safety::new(Limits::linarm_prototype()),
                SessionConfig::default(),
            )
            .unwrap()
        };
        let mut a = mk();
        let mut b = mk();
        let mut c = clock.clone();
        // Home both together (each device's watchdog needs feeding while the other homes).
        use linarm_ctl::Device;
        a.device_mut().home().unwrap();
        b.device_mut().home().unwrap();
        let (mut ha, mut hb) = (false, false);
        for _ in 0..60_000 {
            c.advance(1_000_000);
            let now = std::time::Duration::from_nanos(c.get());
            if let Some(m) = a.device_mut().poll_state(now).unwrap() {
                ha = m.status.homed && !m.status.fault;
            }
            if let Some(m) = b.device_mut().poll_state(now).unwrap() {
                hb = m.status.homed && !m.status.fault;
            }
            a.device_mut().heartbeat().unwrap();
            b.device_mut().heartbeat().unwrap();
            if ha && hb {
                break;
            }
        }
        assert!(ha && hb, "homing");
        // The leader's patient reaches; the follower's hand is passive (free).
        let t0 = a.device().now().as_secs_f64() + LEAD_IN;
        let profile = ReachingProfile {
            start_m: START,
            end_m: GOAL,
            duration_s: T_MOVE,
            rest_s: T_HOLD,
            t0_s: t0,
        };
        a.device_mut()
            .sim_mut()
            .set_patient(PatientModel::Reaching {
                profile,
                k: 300.0,
                c: 10.0,
            });
        let params = ExerciseParams {
            mode: Mode::Assistive,
            reps: 2,
            lead_in: LEAD_IN,
            rest: T_HOLD,
            ..ExerciseParams::default()
        };
        let mut ex = PointToPoint::reaching(START, GOAL, T_MOVE, T_HOLD, params).unwrap();
        let mut max_err: f64 = 0.0;
        let (sa, sb) = run_bilateral(&mut a, &mut b, coupling, &mut ex, &mut c, |ra, rb| {
            if let (Some(ma), Some(mb)) = (ra.measured, rb.and_then(|r| r.measured)) {
                if ra.t > LEAD_IN + 0.5 {
                    let want = match coupling {
                        Coupling::Mirror { axis } => 2.0 * axis - ma.x_m,
                        _ => ra.x_ref,
                    };
                    max_err = max_err.max((mb.x_m - want).abs());
                }
            }
        })
        .unwrap();
        assert_eq!(sa.end, SessionEnd::Completed, "{coupling:?}");
        assert_eq!(sb.end, SessionEnd::Completed, "{coupling:?}");
        eprintln!("{coupling:?}: follower max error {:.1} mm", max_err * 1e3);
        assert!(max_err < 0.03, "{coupling:?}: follower off by {max_err}");
    }
}

#[test]
fn hand_to_mouth_in_each_mode() {
    for mode in Mode::ALL {
        let (mut s, mut clock) = homed_session(PatientModel::Free);
        let params = ExerciseParams {
            mode,
            k_d: 250.0,
            reps: 2,
            ..ExerciseParams::default()
        };
        let mut ex = PointToPoint::hand_to_mouth(0.45, 0.32, T_MOVE, params).unwrap();
        let summary = s.run(&mut ex, &mut clock, |_, _| {}).unwrap();
        assert_eq!(summary.end, SessionEnd::Completed, "{mode:?}");
        assert_eq!(summary.reps, 2);
        assert_eq!(summary.safety.trips, 0);
    }
}

#[test]
fn motion_before_homing_trips_not_homed_and_stays_safe() {
    let (mut s, mut clock) = session(PatientModel::Free);
    let mut ex = HoldFor {
        x: 0.4,
        k_d: 200.0,
        duration: 1.0,
    };
    let summary = s.run(&mut ex, &mut clock, |_, _| {}).unwrap();
    // The host reads the device's answer to its enable (NACK NotHomed) before the state.
    assert_eq!(
        summary.end,
        SessionEnd::Faulted(linarm_ctl::Fault::Nacked {
            reason: linarm_ctl::protocol::NackReason::NotHomed,
            count: 1,
            max: 0
        })
    );
    assert_eq!(summary.states, 1, "tripped on the first state");
    // The disable reaches the device at its next step.
    let t = s.device().now() + std::time::Duration::from_millis(5);
    s.device_mut().advance(t).unwrap();
    assert!(!s
        .device()
        .sim()
        .status()
        .contains(linarm_ctl::protocol::Status::ENABLED));
    // Both ends refuse: the firmware answered the session's ENABLE with NACK NotHomed, and the
    // session counted it.
    assert_eq!(
        summary
            .answers
            .nacks_for(linarm_ctl::protocol::NackReason::NotHomed),
        1
    );
}

#[test]
fn force_estimate_during_reaching_stays_within_the_fig15_bound() {
    let spring = QuadSpring::linarm_prototype();
    let res = EncoderResolution::linarm_prototype();
    let (mut s, mut clock) = homed_session(PatientModel::Free);
    let t0 = s.device().now().as_secs_f64() + LEAD_IN;
    let profile = ReachingProfile {
        start_m: START,
        end_m: GOAL,
        duration_s: T_MOVE,
        rest_s: T_HOLD,
        t0_s: t0,
    };
    s.device_mut()
        .sim_mut()
        .set_patient(PatientModel::Reaching {
            profile,
            k: 300.0,
            c: 10.0,
        });
    let params = ExerciseParams {
        mode: Mode::Assistive,
        k_d: 300.0,
        reps: 3,
        rest: T_HOLD,
        lead_in: LEAD_IN,
        ..ExerciseParams::default()
    };
    let mut ex = PointToPoint::reaching(START, GOAL, T_MOVE, T_HOLD, params).unwrap();
    let (mut n, mut within) = (0u64, 0u64);
    let mut worst: f64 = 0.0;
    let mut prev_truth: Option<linarm_ctl::sim::TrueState> = None;
    s.run(&mut ex, &mut clock, |r, dev| {
        let truth = dev.sim().truth();
        let (Some(m), Some(prev)) = (r.measured, prev_truth) else {
            prev_truth = Some(truth);
            return;
        };
        prev_truth = Some(truth);
        // The state read at this tick was sampled one period earlier (wire latency): compare with
        // the true spring force then, and with the bound of Fig. 15 at the measured point.
        let bound = spring
            .estimate_error(m.d_q(), m.l_q(), res)
            .unwrap()
            .force_bound;
        let err = (r.telemetry.force - (-prev.f_spring)).abs();
        n += 1;
        within += u64::from(err <= bound);
        worst = worst.max(err - bound);
    })
    .unwrap();
    let frac = within as f64 / n as f64;
    eprintln!("force estimate within the Fig. 15 bound on {:.2} % of {n} ticks; worst excess {worst:.3} N", frac * 100.0);
    assert!(frac > 0.99, "{frac}");
}

#[test]
fn a_raised_stop_flag_ends_homing_with_the_device_disabled() {
    let (mut s, mut clock) = session(PatientModel::Free);
    s.stop_flag()
        .store(true, std::sync::atomic::Ordering::Relaxed);
    match s.home(&mut clock, 60.0) {
        Err(linarm_ctl::LinarmError::Stopped { during: "homing" }) => {}
        other => panic!("expected Stopped, got {other:?}"),
    }
    let t = s.device().now() + std::time::Duration::from_millis(5);
    s.device_mut().advance(t).unwrap();
    let st = s.device().sim().status();
    assert!(
        !st.contains(linarm_ctl::protocol::Status::HOMING)
            && !st.contains(linarm_ctl::protocol::Status::ENABLED)
    );
}

#[test]
fn a_free_hand_in_every_mode_never_looks_like_a_frozen_handle_encoder() {
    // The frozen-handle check's false-positive guard: a free handle follows the spring (static
    // friction only), so its count changes before the force estimate moves by 6.75 N. Stiff k_d
    // gives the largest swings (4.2 N in the resistive mode at 500 N/m when the bound was chosen).
    for mode in Mode::ALL {
        let (mut s, mut clock) = homed_session(PatientModel::Free);
        let params = ExerciseParams {
            mode,
            k_d: 500.0,
            corridor: 0.02,
            reps: 2,
            rest: T_HOLD,
            lead_in: LEAD_IN,
        };
        let mut ex = PointToPoint::reaching(START, GOAL, T_MOVE, T_HOLD, params).unwrap();
        let summary = s.run(&mut ex, &mut clock, |_, _| {}).unwrap();
        assert_eq!(summary.end, SessionEnd::Completed, "{mode:?}: {summary:?}");
    }
}
