//! Lockstep end-to-end over a real pty: handshake, homing, enable, targets followed, state stream.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::{DeviceState, Faults, MotorTargets, Status, Switches};
use linarm_ctl::{
    Link, LinkConfig, LinkEvent, SimConfig, Simulator, HANDLE_M_PER_COUNT, MOTOR_M_PER_COUNT,
};
use std::time::Duration;

const TICK: Duration = Duration::from_millis(1);

/// One host tick: the device runs for `TICK`, then the host reads the newest state.
fn tick(sim: &mut Simulator, link: &mut Link) -> Option<DeviceState> {
    sim.step(TICK).unwrap();
    link.latest_state(sim.now()).unwrap()
}

fn connect(sim: &mut Simulator) -> Link {
    let mut link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
    for _ in 0..10 {
        tick(sim, &mut link);
        if link.is_handshaken() {
            return link;
        }
    }
    panic!("no handshake");
}

fn home(sim: &mut Simulator, link: &mut Link) -> DeviceState {
    link.home().unwrap();
    for _ in 0..30_000 {
        let s = tick(sim, link);
        link.heartbeat().unwrap();
        if let Some(s) = s {
            if s.status.contains(Status::HOMED) && !s.status.contains(Status::HOMING) {
                return s;
            }
            assert!(s.faults.is_empty(), "fault while homing: {}", s.faults);
        }
    }
    panic!("homing did not finish");
}

#[test]
fn handshake_reports_version_watchdog_and_period() {
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = connect(&mut sim);
    let ack = link.hello_ack().unwrap();
    assert_eq!(ack.protocol_version, linarm_ctl::protocol::PROTOCOL_VERSION);
    assert_eq!(ack.watchdog_ms, 50);
    assert_eq!(ack.state_period_us, 1000);
    assert!(matches!(
        link.take_events().next(),
        Some(LinkEvent::Handshaken(_))
    ));
    // The stream runs at one state per period, with consecutive sequence numbers.
    let mut seqs = Vec::new();
    for _ in 0..20 {
        if let Some(s) = tick(&mut sim, &mut link) {
            seqs.push(s.seq);
            assert!(s
                .status
                .contains(Status::HANDSHAKEN | Status::WATCHDOG_ARMED));
            assert!(!s.status.contains(Status::HOMED));
        }
        link.heartbeat().unwrap();
    }
    assert!(seqs.len() >= 19);
    assert!(seqs.windows(2).all(|w| w[1] == w[0].wrapping_add(1)));
    assert_eq!(link.stats().states_lost, 0);
}

#[test]
fn homing_references_encoders_then_targets_are_followed() {
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = connect(&mut sim);
    let s = home(&mut sim, &mut link);
    // Park pose: x_e at the rail centre, l_q = 0.1 m; counts are absolute.
    assert!(
        (s.x1_m() - 0.35).abs() < 3.0 * MOTOR_M_PER_COUNT,
        "x1 {}",
        s.x1_m()
    );
    assert!(
        (s.x2_m() - 0.45).abs() < 3.0 * MOTOR_M_PER_COUNT,
        "x2 {}",
        s.x2_m()
    );
    assert!(!s.status.contains(Status::ENABLED), "homing ends disabled");
    let truth = sim.truth();
    assert!((s.x1_m() - truth.x1).abs() <= MOTOR_M_PER_COUNT);
    assert!(
        (s.handle_m() - truth.x_m).abs() <= HANDLE_M_PER_COUNT,
        "{} vs {}",
        s.handle_m(),
        truth.x_m
    );

    link.enable().unwrap();
    let target = MotorTargets::from_m(0.25, 0.50).unwrap();
    let mut last = None;
    for _ in 0..3000 {
        link.send_targets(target).unwrap();
        if let Some(s) = tick(&mut sim, &mut link) {
            last = Some(s);
        }
    }
    let s = last.unwrap();
    assert!(
        s.status.contains(Status::ENABLED),
        "status {} faults {}",
        s.status,
        s.faults
    );
    assert_eq!(s.faults, Faults::EMPTY);
    assert!(
        (s.motor1 - target.v1).abs() <= 2,
        "{} vs {}",
        s.motor1,
        target.v1
    );
    assert!((s.motor2 - target.v2).abs() <= 2);
    let t = sim.truth();
    // Free handle settles at x_e (within friction) and the spring is nearly unloaded.
    assert!((t.x_m - 0.375).abs() < 2e-3, "x_m {}", t.x_m);
    assert!(t.f_spring.abs() < 0.5);
    assert!(!s.switches.contains(Switches::SPRING_END));
    // The state's ack echoes the newest command the device accepted.
    assert!(link.last_command_seq().wrapping_sub(s.ack) <= 2);
}

#[test]
fn carriage_speed_is_limited_by_the_gearmotor() {
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = connect(&mut sim);
    home(&mut sim, &mut link);
    link.enable().unwrap();
    let target = MotorTargets::from_m(0.55, 0.65).unwrap();
    let mut vmax: f64 = 0.0;
    let mut prev = sim.truth().x1;
    for _ in 0..2000 {
        link.send_targets(target).unwrap();
        tick(&mut sim, &mut link);
        let x = sim.truth().x1;
        vmax = vmax.max((x - prev) / TICK.as_secs_f64());
        prev = x;
    }
    assert!(vmax <= 0.24 + 1e-9 && vmax > 0.2, "vmax {vmax}");
}

#[test]
fn hello_negotiates_watchdog_and_period_and_rejects_other_versions() {
    use linarm_ctl::protocol::{Hello, Message, NackReason};
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut cfg = LinkConfig::new(sim.port_path());
    cfg.watchdog_ms = 1; // below the minimum: clamped to 5 ms
    cfg.state_period_us = 2000;
    let mut link = Link::open(cfg).unwrap();
    link.send(Message::Hello(Hello {
        protocol_version: 99,
        watchdog_ms: 0,
        state_period_us: 0,
        setpoint_watchdog_ms: 0,
    }))
    .unwrap();
    for _ in 0..5 {
        tick(&mut sim, &mut link);
    }
    assert!(!link.is_handshaken());
    assert!(link
        .take_events()
        .any(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::BadVersion)));
    link.send_hello(sim.now()).unwrap();
    for _ in 0..5 {
        tick(&mut sim, &mut link);
    }
    let ack = link.hello_ack().unwrap();
    assert_eq!((ack.watchdog_ms, ack.state_period_us), (5, 2000));
    let before = link.stats().states_rx;
    for _ in 0..100 {
        tick(&mut sim, &mut link);
        link.heartbeat().unwrap();
    }
    assert_eq!(link.stats().states_rx - before, 50);
}

#[test]
fn a_home_switch_stuck_open_stalls_homing_into_a_latched_fault() {
    use linarm_ctl::sim::SimFault;
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = connect(&mut sim);
    sim.inject(SimFault::StuckSwitch {
        switch: Switches::V1_HOME,
        closed: false,
        duration: None,
    });
    link.home().unwrap();
    let mut faults = Faults::EMPTY;
    for _ in 0..5000 {
        if let Some(s) = tick(&mut sim, &mut link) {
            faults = s.faults;
        }
        link.heartbeat().unwrap();
        if !faults.is_empty() {
            break;
        }
    }
    // Carriage 1 reaches the mechanical end without its switch: the stall is a following error.
    assert!(faults.contains(Faults::FOLLOWING), "{faults}");
    let t = sim.truth();
    assert!(t.x1 < 1e-3 && !t.status.contains(Status::HOMING) && !t.status.contains(Status::HOMED));
}

#[test]
fn enable_before_homing_is_refused_with_not_homed_and_changes_nothing() {
    use linarm_ctl::protocol::NackReason;
    let mut sim = Simulator::new(SimConfig::default()).unwrap();
    let mut link = connect(&mut sim);
    // A latched e-stop on the unhomed device: ENABLE must not clear it either.
    link.estop().unwrap();
    for _ in 0..3 {
        tick(&mut sim, &mut link);
        link.heartbeat().unwrap();
    }
    let _: Vec<_> = link.take_events().collect();
    link.enable().unwrap();
    let mut last = None;
    for _ in 0..20 {
        if let Some(s) = tick(&mut sim, &mut link) {
            last = Some(s);
        }
        link.heartbeat().unwrap();
    }
    let s = last.unwrap();
    assert!(!s.status.contains(Status::ENABLED), "{}", s.status);
    assert!(s.faults.contains(Faults::ESTOP) && s.status.contains(Status::ESTOP));
    let nacks: Vec<_> = link
        .take_events()
        .filter_map(|e| match e {
            LinkEvent::Nack(n, _) => Some(n),
            _ => None,
        })
        .collect();
    assert_eq!(nacks.len(), 1, "{nacks:?}");
    assert_eq!(nacks[0].rejected_type, 0x03);
    // Protocol v2: the latched e-stop is named first; HOME does not clear it either. Only
    // CLEAR_ESTOP (with the state's challenge) leaves it, disabled; then ENABLE says NotHomed.
    assert_eq!(nacks[0].reason, NackReason::EStopLatched);
    link.clear_estop().unwrap();
    for _ in 0..5 {
        tick(&mut sim, &mut link);
        link.heartbeat().unwrap();
    }
    assert!(!sim.status().contains(Status::ESTOP));
    let _: Vec<_> = link.take_events().collect();
    link.enable().unwrap();
    let mut nack = None;
    for _ in 0..10 {
        tick(&mut sim, &mut link);
        link.heartbeat().unwrap();
        nack = nack.or(link.take_events().find_map(|e| match e {
            LinkEvent::Nack(n, _) => Some(n),
            _ => None,
        }));
    }
    assert_eq!(nack.map(|n| n.reason), Some(NackReason::NotHomed));
    assert!(!sim.status().contains(Status::ENABLED));
    // After homing the same ENABLE is accepted.
    link.home().unwrap();
    let mut s = None;
    for _ in 0..30_000 {
        if let Some(st) = tick(&mut sim, &mut link) {
            if st.status.contains(Status::HOMED) && !st.status.contains(Status::HOMING) {
                s = Some(st);
                break;
            }
        }
        link.heartbeat().unwrap();
    }
    let s = s.unwrap();
    assert!(s.faults.is_empty() && !s.status.contains(Status::ENABLED));
    let _: Vec<_> = link.take_events().collect();
    link.enable().unwrap();
    let mut enabled = false;
    for _ in 0..10 {
        if let Some(s) = tick(&mut sim, &mut link) {
            enabled |= s.status.contains(Status::ENABLED);
        }
        link.heartbeat().unwrap();
    }
    assert!(enabled);
    assert!(!link.take_events().any(|e| matches!(e, LinkEvent::Nack(..))));
}
