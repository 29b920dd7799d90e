//! Simulator physics seen through the protocol: force estimate from the reported encoders against the
//! true force (Malosio et al. Fig. 15 bound), patient models, byte-time emulation. Lockstep only.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::{DeviceState, MotorTargets, Status};
use linarm_ctl::sim::{PatientModel, ReachingProfile};
use linarm_ctl::{Link, LinkConfig, SimConfig, Simulator};
use std::time::Duration;
use vsm_core::{EncoderResolution, QuadSpring};

const TICK: Duration = Duration::from_millis(1);

fn tick(sim: &mut Simulator, link: &mut Link, send: Option<MotorTargets>) -> Option<DeviceState> {
    sim.step(TICK).unwrap();
    let s = link.latest_state(sim.now()).unwrap();
    match send {
        Some(t) => link.send_targets(t).unwrap(),
        None => link.heartbeat().unwrap(),
    };
    s
}

/// A homed and enabled device.
fn ready(cfg: SimConfig) -> (Simulator, Link) {
    let mut sim = Simulator::new(cfg).unwrap();
    let mut link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
    for _ in 0..10 {
        tick(&mut sim, &mut link, None);
    }
    assert!(link.is_handshaken());
    link.home().unwrap();
    for _ in 0..30_000 {
        tick(&mut sim, &mut link, None);
        let st = link.last_state().unwrap().status;
        if st.contains(Status::HOMED) && !st.contains(Status::HOMING) {
            break;
        }
    }
    link.enable().unwrap();
    for _ in 0..5 {
        tick(&mut sim, &mut link, None);
    }
    assert!(link.last_state().unwrap().status.contains(Status::ENABLED));
    (sim, link)
}

fn settle(sim: &mut Simulator, link: &mut Link, t: MotorTargets, ms: usize) -> DeviceState {
    let mut last = None;
    for _ in 0..ms {
        if let Some(s) = tick(sim, link, Some(t)) {
            last = Some(s);
        }
    }
    last.unwrap()
}

#[test]
fn force_estimate_from_reported_encoders_is_within_the_fig15_bound_of_the_true_force() {
    let (mut sim, mut link) = ready(SimConfig::default());
    let spring = QuadSpring::linarm_prototype();
    let res = EncoderResolution::linarm_prototype();
    let mut worst_ratio: f64 = 0.0;
    for &(l_q, push) in &[
        (0.10, 2.0),
        (0.20, -5.0),
        (0.25, 8.0),
        (0.15, 0.0),
        (0.27, -3.0),
        (0.20, 15.0),
    ] {
        let target = MotorTargets::from_m(0.40 - l_q / 2.0, 0.40 + l_q / 2.0).unwrap();
        // Move with the hand off (a push during the move could hit the springs' end strokes).
        sim.set_patient(PatientModel::Free);
        settle(&mut sim, &mut link, target, 1500);
        sim.set_patient(PatientModel::Push { force_n: push });
        let s = settle(&mut sim, &mut link, target, 3000);
        assert!(s.faults.is_empty(), "{}", s.faults);
        let truth = sim.truth();
        assert!(truth.v_m.abs() < 1e-4, "not settled: v {}", truth.v_m);
        // Quasi-static balance: the spring holds the hand (up to the bushings' friction).
        assert!((truth.f_patient + truth.f_spring).abs() < 0.1, "{truth:?}");
        let d_q = s.handle_m() - 0.5 * (s.x1_m() + s.x2_m());
        let l = s.x2_m() - s.x1_m();
        let est = spring.estimate_force(d_q, l).unwrap();
        let bound = spring.estimate_error(d_q, l, res).unwrap().force_bound;
        // The estimate f_m = −f_q from the encoders, against the true spring force on the handle.
        let err = (est + truth.f_spring).abs();
        worst_ratio = worst_ratio.max(err / bound);
        assert!(
            err <= bound,
            "l_q {l_q} push {push}: estimate {est} vs true {} (bound {bound})",
            -truth.f_spring
        );
        // The true stiffness is the model's at the true configuration.
        let k = spring.stiffness(truth.d_q, truth.l_q).unwrap();
        assert!((k - truth.k_q).abs() < 1e-9 * k.max(1.0));
    }
    assert!(worst_ratio > 0.0);
}

#[test]
fn a_held_handle_stays_near_the_hand_and_loads_the_spring() {
    let (mut sim, mut link) = ready(SimConfig::default());
    let target = MotorTargets::from_m(0.30, 0.50).unwrap(); // x_e = 0.40, l_q = 0.2
    settle(&mut sim, &mut link, target, 1000);
    sim.set_patient(PatientModel::Held {
        x_m: 0.42,
        k: 5000.0,
        c: 50.0,
    });
    settle(&mut sim, &mut link, target, 1000);
    let t = sim.truth();
    // Hand stiffness 5000 N/m vs spring ~ 900 N/m: the handle sits between, near the hand.
    assert!(t.x_m > 0.415 && t.x_m < 0.42, "x_m {}", t.x_m);
    assert!(t.f_spring < -10.0, "spring pulls back: {}", t.f_spring);
}

#[test]
fn a_reaching_patient_moves_a_soft_device_along_the_profile() {
    let (mut sim, mut link) = ready(SimConfig::default());
    let target = MotorTargets::from_m(0.38, 0.42).unwrap(); // l_q = 40 mm: soft
    settle(&mut sim, &mut link, target, 500);
    let t0 = sim.now().as_secs_f64();
    let profile = ReachingProfile {
        start_m: 0.40,
        end_m: 0.46,
        duration_s: 1.0,
        rest_s: 0.5,
        t0_s: t0,
    };
    sim.set_patient(PatientModel::Reaching {
        profile,
        k: 3000.0,
        c: 60.0,
    });
    let mut max_x: f64 = 0.0;
    let mut max_lag: f64 = 0.0;
    for _ in 0..3000 {
        tick(&mut sim, &mut link, Some(target));
        let t = sim.truth();
        max_x = max_x.max(t.x_m);
        max_lag = max_lag.max((profile.position(t.t_s) - t.x_m).abs());
    }
    assert!(max_x > 0.45, "reached {max_x}");
    assert!(max_lag < 0.02, "lag {max_lag}");
}

#[test]
fn at_115200_baud_the_wire_limits_the_state_stream() {
    // 40-byte v3 states take 3.47 ms at 115 200 baud: a 1 kHz stream cannot fit, the device buffer
    // fills and drops whole frames, and the host sees about 288 states per second.
    let cfg = SimConfig {
        baud: 115_200,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(cfg).unwrap();
    let mut lc = LinkConfig::new(sim.port_path());
    lc.baud = 115_200;
    lc.state_period_us = 1000; // insist on 1 kHz
    let mut link = Link::connect(lc, sim.now()).unwrap();
    for _ in 0..20 {
        tick(&mut sim, &mut link, None);
    }
    let before = link.stats().states_rx;
    for _ in 0..2000 {
        sim.step(TICK).unwrap();
        let _ = link.poll(sim.now());
        if sim.now().as_millis() % 20 == 0 {
            link.heartbeat().unwrap();
        }
    }
    let rate = (link.stats().states_rx - before) as f64 / 2.0;
    assert!((rate - 288.0).abs() < 15.0, "states per second {rate}");
    assert!(sim.stats().frames_dropped > 1000);
    // Dropped frames show as sequence gaps at the host.
    assert!(link.stats().states_lost > 1000);
}

#[test]
fn at_115200_baud_the_link_asks_for_a_period_the_wire_can_carry() {
    let cfg = SimConfig {
        baud: 115_200,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(cfg).unwrap();
    let mut lc = LinkConfig::new(sim.port_path());
    lc.baud = 115_200;
    let mut link = Link::connect(lc, sim.now()).unwrap();
    // 3.47 ms per 40-byte state × 1.5 margin = 5.21 ms → the next whole millisecond, 6 ms.
    assert_eq!(link.requested_state_period_us(), 6000);
    for _ in 0..1000 {
        sim.step(TICK).unwrap();
        link.poll(sim.now()).unwrap();
        link.heartbeat().unwrap();
    }
    assert_eq!(link.hello_ack().unwrap().state_period_us, 6000);
    assert!(link.stats().states_rx >= 160);
    assert_eq!(link.stats().states_lost, 0);
    assert_eq!(sim.stats().frames_dropped, 0);
}

#[test]
fn at_1_mbaud_each_state_arrives_within_the_next_host_tick() {
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
    for _ in 0..5 {
        tick(&mut sim, &mut link, None);
    }
    for _ in 0..200 {
        let s = tick(&mut sim, &mut link, None).expect("a state every tick");
        let age = sim.now().as_secs_f64() - s.device_time_s();
        assert!(age > 0.0 && age <= 1e-3 + 1e-9, "age {age}");
    }
    assert_eq!(link.stats().states_lost, 0);
}

#[test]
fn lockstep_runs_are_deterministic() {
    let run = || {
        let (mut sim, mut link) = ready(SimConfig::default());
        sim.set_patient(PatientModel::Push { force_n: 3.0 });
        let s = settle(
            &mut sim,
            &mut link,
            MotorTargets::from_m(0.3, 0.5).unwrap(),
            300,
        );
        (s, sim.truth().x_m.to_bits(), link.stats().bytes_rx)
    };
    assert_eq!(run(), run());
}
