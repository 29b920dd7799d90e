//! Protocol v2 over a real pty, in lockstep on the simulated clock: the e-stop is left only by a
//! `CLEAR_ESTOP` carrying the device's current challenge; ENABLE and HOME are refused while it is
//! latched; replayed frames (same bytes resent) are refused `NACK Replayed`; the NACK precedence of
//! `TARGETS`; the exact spring-span boundary. Each of these fails on the v1 firmware model.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::{
    msg_type, DeviceState, Faults, Hello, Message, MotorTargets, NackReason, Status, Switches,
    PROTOCOL_VERSION,
};
use linarm_ctl::sim::{SimConfig, SimFault, Simulator};
use linarm_ctl::{Link, LinkConfig, LinkEvent};
use std::time::Duration;

const TICK: Duration = Duration::from_millis(1);

struct Rig {
    sim: Simulator,
    link: Link,
    /// The exact bytes of the link's hello (seq 1, ack 0).
    hello_bytes: Vec<u8>,
}

impl Rig {
    fn new() -> Self {
        let sim = Simulator::new(SimConfig::default()).unwrap();
        let link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
        let hello = Message::Hello(Hello {
            protocol_version: PROTOCOL_VERSION,
            watchdog_ms: link.config().watchdog_ms,
            state_period_us: link.requested_state_period_us(),
            setpoint_watchdog_ms: 0,
        });
        assert_eq!(link.last_command_seq(), 1);
        let mut r = Self {
            sim,
            link,
            hello_bytes: hello.encode(1, 0).as_bytes().to_vec(),
        };
        for _ in 0..20 {
            r.tick();
            if r.link.is_handshaken() && r.link.last_state().is_some() {
                let _: Vec<_> = r.link.take_events().collect();
                return r;
            }
        }
        panic!("no handshake");
    }

    /// The device runs one tick, the host reads; nothing is sent.
    fn tick(&mut self) -> Option<DeviceState> {
        self.sim.step(TICK).unwrap();
        self.link.latest_state(self.sim.now()).unwrap()
    }

    /// `n` ticks, each followed by a heartbeat (keeps the watchdog fed).
    fn idle(&mut self, n: usize) {
        for _ in 0..n {
            self.tick();
            self.link.heartbeat().unwrap();
        }
    }

    fn state(&self) -> DeviceState {
        self.link.last_state().unwrap()
    }

    fn home(&mut self) {
        self.link.home().unwrap();
        for _ in 0..30_000 {
            self.idle(1);
            let s = self.state();
            if s.status.contains(Status::HOMED) && !s.status.contains(Status::HOMING) {
                let _: Vec<_> = self.link.take_events().collect();
                return;
            }
        }
        panic!("homing did not finish");
    }

    /// The NACKs (rejected type, reason) that arrive within 10 ticks, sending nothing meanwhile (well
    /// inside the 50 ms watchdog); then two more ticks so the newest state postdates them.
    fn nacks_now(&mut self) -> Vec<(u8, NackReason)> {
        let mut got = Vec::new();
        for _ in 0..10 {
            self.tick();
            got.extend(self.link.take_events().filter_map(|e| match e {
                LinkEvent::Nack(n, _) => Some((n.rejected_type, n.reason)),
                _ => None,
            }));
            if !got.is_empty() {
                break;
            }
        }
        self.tick();
        self.tick();
        got.extend(self.link.take_events().filter_map(|e| match e {
            LinkEvent::Nack(n, _) => Some((n.rejected_type, n.reason)),
            _ => None,
        }));
        got
    }

    /// Sends `msg` through the link and returns the exact bytes it wrote (re-encoded with the seq the
    /// link used and the ack it had), so the frame can be replayed verbatim later.
    fn send_recorded(&mut self, msg: Message) -> Vec<u8> {
        let ack = self.link.last_state().map_or(0, |s| s.seq);
        let seq = self.link.send(msg).unwrap();
        assert_eq!(seq, self.link.last_command_seq());
        msg.encode(seq, ack).as_bytes().to_vec()
    }
}

#[test]
fn only_a_fresh_clear_estop_with_the_current_challenge_leaves_the_estop() {
    let mut r = Rig::new();
    r.home();

    // The operator's ENABLE, recorded byte for byte.
    let enable_bytes = r.send_recorded(Message::Enable);
    assert!(r.nacks_now().is_empty());
    assert!(r.state().status.contains(Status::ENABLED));
    r.idle(5);

    // E-stop: latched, disabled, and the challenge changed with it.
    let before = r.state().challenge;
    r.link.estop().unwrap();
    assert!(r.nacks_now().is_empty());
    let s = r.state();
    assert!(s.status.contains(Status::ESTOP) && s.faults.contains(Faults::ESTOP));
    assert!(!s.status.contains(Status::ENABLED));
    assert_ne!(s.challenge, before, "the e-stop renews the challenge");
    assert_eq!(s.challenge, r.sim.estop_challenge());

    // 1. The recorded ENABLE, resent verbatim: refused as replayed, nothing changes.
    r.link.write_raw(&enable_bytes).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::ENABLE, NackReason::Replayed)]
    );
    let s = r.state();
    assert!(s.status.contains(Status::ESTOP) && s.faults.contains(Faults::ESTOP));
    assert!(!s.status.contains(Status::ENABLED));

    // 2. A fresh ENABLE during the e-stop: refused, and its seq is the device's `ack` (processed).
    let seq = r.link.enable().unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::ENABLE, NackReason::EStopLatched)]
    );
    let s = r.state();
    assert_eq!(
        s.ack, seq,
        "a refused fresh command is still the acknowledged one"
    );
    assert!(s.status.contains(Status::ESTOP) && !s.status.contains(Status::ENABLED));

    // 3. HOME during the e-stop: refused, no homing, still homed.
    r.link.home().unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::HOME, NackReason::EStopLatched)]
    );
    let s = r.state();
    assert!(s.status.contains(Status::ESTOP) && s.status.contains(Status::HOMED));
    assert!(!s.status.contains(Status::HOMING));

    // 4. A CLEAR_ESTOP with an old challenge (the one before the e-stop): refused, challenge renewed.
    let current = r.state().challenge;
    r.link
        .send(Message::ClearEStop { challenge: before })
        .unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::CLEAR_ESTOP, NackReason::BadChallenge)]
    );
    let s = r.state();
    assert!(s.status.contains(Status::ESTOP));
    assert_ne!(
        s.challenge, current,
        "a refused attempt consumes the challenge"
    );

    // 5. The challenge the host read before that failed attempt is consumed too.
    r.link
        .send(Message::ClearEStop { challenge: current })
        .unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::CLEAR_ESTOP, NackReason::BadChallenge)]
    );
    assert!(r.state().status.contains(Status::ESTOP));

    // 6. CLEAR_ESTOP with the current challenge: the e-stop is left, the device stays disabled.
    let challenge = r.state().challenge;
    let clear_bytes = r.send_recorded(Message::ClearEStop { challenge });
    assert!(r.nacks_now().is_empty());
    let s = r.state();
    assert!(!s.status.contains(Status::ESTOP) && !s.faults.contains(Faults::ESTOP));
    assert!(!s.status.contains(Status::ENABLED), "cleared, but disabled");
    assert!(s.status.contains(Status::HOMED));
    assert_ne!(s.challenge, challenge);

    // 7. A second e-stop; the accepted CLEAR_ESTOP, resent verbatim, is refused.
    r.link.estop().unwrap();
    assert!(r.nacks_now().is_empty());
    assert!(r.state().status.contains(Status::ESTOP));
    r.link.write_raw(&clear_bytes).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::CLEAR_ESTOP, NackReason::Replayed)]
    );
    assert!(r.state().status.contains(Status::ESTOP));
    // Its challenge, in a fresh frame, is no better.
    r.link.send(Message::ClearEStop { challenge }).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::CLEAR_ESTOP, NackReason::BadChallenge)]
    );

    // 8. A replayed HELLO restarts the session but clears nothing, and does not re-open the window for
    //    the recorded frames: the replayed ENABLE is still refused.
    let hello_bytes = r.hello_bytes.clone();
    r.link.write_raw(&hello_bytes).unwrap();
    for _ in 0..10 {
        r.tick();
        if r.link.last_state().is_some() {
            break;
        }
    }
    r.idle(2);
    let s = r.state();
    assert!(s.status.contains(Status::ESTOP) && s.status.contains(Status::HANDSHAKEN));
    assert!(!s.status.contains(Status::ENABLED));
    let _: Vec<_> = r.link.take_events().collect();
    r.link.write_raw(&enable_bytes).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::ENABLE, NackReason::Replayed)]
    );

    // 9. The link's own path: clear with the newest challenge, then a fresh ENABLE enables.
    r.link.clear_estop().unwrap();
    assert!(r.nacks_now().is_empty());
    assert!(!r.state().status.contains(Status::ESTOP));
    r.link.enable().unwrap();
    assert!(r.nacks_now().is_empty());
    let s = r.state();
    assert!(s.status.contains(Status::ENABLED) && s.faults.is_empty());

    // 10. CLEAR_ESTOP with no e-stop latched: NACK NoEStop, nothing changes.
    r.link.clear_estop().unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::CLEAR_ESTOP, NackReason::NoEStop)]
    );
    assert!(r.state().status.contains(Status::ENABLED));
}

#[test]
fn a_replayed_estop_still_stops_and_a_v1_hello_is_refused() {
    let mut r = Rig::new();
    // v1 hello: NACK BadVersion (the v2 session stays).
    r.link
        .send(Message::Hello(Hello {
            protocol_version: 1,
            watchdog_ms: 0,
            state_period_us: 0,
            setpoint_watchdog_ms: 0,
        }))
        .unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::HELLO, NackReason::BadVersion)]
    );
    assert!(r.state().status.contains(Status::HANDSHAKEN));

    // An e-stop, cleared, then the same e-stop bytes replayed: a stop is never refused.
    let estop_bytes = r.send_recorded(Message::EStop);
    assert!(r.nacks_now().is_empty());
    assert!(r.state().status.contains(Status::ESTOP));
    r.link.clear_estop().unwrap();
    assert!(r.nacks_now().is_empty());
    assert!(!r.state().status.contains(Status::ESTOP));
    r.link.write_raw(&estop_bytes).unwrap();
    assert!(r.nacks_now().is_empty());
    assert!(r.state().status.contains(Status::ESTOP));
    // An unhomed device in e-stop: ENABLE says EStopLatched (before NotHomed), HOME too.
    r.link.enable().unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::ENABLE, NackReason::EStopLatched)]
    );
    r.link.home().unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::HOME, NackReason::EStopLatched)]
    );
}

#[test]
fn replayed_commands_do_not_feed_the_watchdog() {
    let mut r = Rig::new();
    let hb = r.send_recorded(Message::Heartbeat);
    // Only replays of that heartbeat from here on: the watchdog (50 ms) trips.
    let mut replayed = 0;
    for _ in 0..80 {
        r.tick();
        r.link.write_raw(&hb).unwrap();
        replayed += 1;
        if r.sim.faults().contains(Faults::WATCHDOG) {
            break;
        }
    }
    assert!(r.sim.faults().contains(Faults::WATCHDOG), "{replayed}");
    assert!(replayed <= 53, "{replayed}");
    let n = r
        .link
        .take_events()
        .filter(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::Replayed))
        .count();
    assert!(n >= 45, "{n}");
}

#[test]
fn targets_nack_precedence_follows_the_documented_order() {
    let mut r = Rig::new();
    let t = MotorTargets {
        v1: 17_500,
        v2: 22_500,
    };
    // Unhomed, disabled: NotHomed (before NotEnabled).
    r.link.send_targets(t).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::TARGETS, NackReason::NotHomed)]
    );
    // While homing: Busy (before NotHomed).
    r.link.home().unwrap();
    r.idle(3);
    assert!(r.state().status.contains(Status::HOMING));
    r.link.send_targets(t).unwrap();
    assert_eq!(r.nacks_now(), vec![(msg_type::TARGETS, NackReason::Busy)]);
    // Let the watchdog trip during homing (aborts it, unhomed): Faulted (before NotHomed).
    for _ in 0..80 {
        r.tick();
    }
    assert!(r.sim.faults().contains(Faults::WATCHDOG));
    let _: Vec<_> = r.link.take_events().collect();
    // A replayed frame while faulted: Replayed comes first.
    let frame = r.send_recorded(Message::Targets(t));
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::TARGETS, NackReason::Faulted)]
    );
    r.link.write_raw(&frame).unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::TARGETS, NackReason::Replayed)]
    );
    // Homed and disabled, an out-of-range target: NotEnabled (before OutOfRange; nothing latches).
    r.home();
    r.link
        .send_targets(MotorTargets { v1: -5, v2: 50_000 })
        .unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::TARGETS, NackReason::NotEnabled)]
    );
    assert!(r.state().faults.is_empty());
}

#[test]
fn the_spring_span_limit_is_exactly_14369_counts() {
    let mut r = Rig::new();
    // l_q,max = 2·√(l_s,max² − b²) with l_s,max = 150.4 mm, b = 44.4 mm; 0.02 mm per count.
    let expected = (2.0 * (150.4f64.powi(2) - 44.4f64.powi(2)).sqrt() / 0.02).floor();
    assert_eq!(expected, 14_369.0);
    let l_q_max = r.sim.config().firmware.l_q_max;
    assert!((l_q_max / 0.02e-3 - 14_369.7).abs() < 0.1, "{l_q_max}");
    r.home();
    r.link.enable().unwrap();
    assert!(r.nacks_now().is_empty());
    let v1 = 12_000;
    r.link
        .send_targets(MotorTargets {
            v1,
            v2: v1 + 14_369,
        })
        .unwrap();
    assert!(r.nacks_now().is_empty());
    assert!(r.state().faults.is_empty());
    r.link
        .send_targets(MotorTargets {
            v1,
            v2: v1 + 14_370,
        })
        .unwrap();
    assert_eq!(
        r.nacks_now(),
        vec![(msg_type::TARGETS, NackReason::OutOfRange)]
    );
    assert!(r.state().faults.contains(Faults::TARGET_RANGE));
}

#[test]
fn a_stale_or_out_of_range_target_says_out_of_range_first() {
    let mut r = Rig::new();
    r.home();
    r.link.enable().unwrap();
    assert!(r.nacks_now().is_empty());
    // Stop reading for 60 device frames, then an out-of-range target: OutOfRange (before StaleState).
    for _ in 0..60 {
        r.sim.step(TICK).unwrap();
        r.link.heartbeat().unwrap();
    }
    r.link
        .send_targets(MotorTargets { v1: 0, v2: 40_001 })
        .unwrap();
    let n = r.nacks_now();
    assert!(
        n.contains(&(msg_type::TARGETS, NackReason::OutOfRange)),
        "{n:?}"
    );
    assert!(
        !n.iter().any(|(_, r)| *r == NackReason::StaleState),
        "{n:?}"
    );
    assert!(r.state().faults.contains(Faults::TARGET_RANGE));
}

#[test]
fn a_carriage_switch_closed_at_enable_latches_end_stroke() {
    let mut r = Rig::new();
    r.home();
    // V2_HOME reads closed (stuck) while disabled: nothing latches without power on the motors
    // except the stuck-switch check (motor2 far from 40 000: SWITCH).
    r.sim.inject(SimFault::StuckSwitch {
        switch: Switches::V2_HOME,
        closed: true,
        duration: None,
    });
    r.idle(3);
    assert!(!r.sim.faults().contains(Faults::END_STROKE));
    let _: Vec<_> = r.link.take_events().collect();
    // ENABLE is accepted (the switch was closed before it); the first tick after it sees the closed
    // switch as a closing edge: END_STROKE latches and the device disables again.
    r.link.enable().unwrap();
    let mut end_stroke = false;
    for _ in 0..5 {
        r.tick();
        r.link.heartbeat().unwrap();
        end_stroke |= r
            .link
            .take_events()
            .any(|e| matches!(e, LinkEvent::Fault(f) if f.faults.contains(Faults::END_STROKE)));
    }
    assert!(end_stroke);
    let s = r.state();
    assert!(s.faults.contains(Faults::END_STROKE) && !s.status.contains(Status::ENABLED));
}

#[test]
fn a_second_host_continues_after_the_devices_sequence_baseline() {
    let mut r = Rig::new();
    for _ in 0..200 {
        r.tick();
        r.link.heartbeat().unwrap();
    }
    let baseline = r.link.last_command_seq();
    assert!(baseline > 200);
    // A new host process on the same device: its counter restarts, its hello (seq 1) is not fresh.
    let Rig { mut sim, link, .. } = r;
    drop(link);
    let mut link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
    assert_eq!(link.last_command_seq(), 1);
    for _ in 0..20 {
        sim.step(TICK).unwrap();
        link.latest_state(sim.now()).unwrap();
        if link.is_handshaken() && link.last_state().is_some() {
            break;
        }
    }
    assert!(link.is_handshaken());
    // The hello-ack's `ack` was the baseline: the link continues after it, so it is not refused.
    assert_eq!(link.last_command_seq(), baseline);
    let _: Vec<_> = link.take_events().collect();
    for _ in 0..100 {
        sim.step(TICK).unwrap();
        link.latest_state(sim.now()).unwrap();
        link.heartbeat().unwrap();
    }
    assert!(!link.take_events().any(|e| matches!(e, LinkEvent::Nack(..))));
    assert!(!sim.faults().contains(Faults::WATCHDOG));
}
