//! Each injected fault, detected or handled at the pty level by the link and the simulated firmware.
//! All in lockstep on the simulated clock: no wall-clock assertions.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::link::LinkPhase;
use linarm_ctl::protocol::{DeviceState, Faults, MotorTargets, NackReason, Status, Switches};
use linarm_ctl::sim::{Direction, Encoder, SimFault};
use linarm_ctl::{LinarmError, Link, LinkConfig, LinkEvent, SimConfig, Simulator};
use std::time::Duration;

const TICK: Duration = Duration::from_millis(1);

struct Rig {
    sim: Simulator,
    link: Link,
    target: MotorTargets,
    sending: bool,
}

impl Rig {
    fn new() -> Self {
        Self::with(SimConfig::default())
    }

    fn with(cfg: SimConfig) -> Self {
        let sim = Simulator::new(cfg).unwrap();
        let link = Link::connect(LinkConfig::new(sim.port_path()), sim.now()).unwrap();
        let mut rig = Self {
            sim,
            link,
            target: MotorTargets::default(),
            sending: false,
        };
        rig.run_until(|r| r.link.is_handshaken(), 20);
        rig
    }

    /// One host tick: device runs 1 ms, host reads, then (if `sending`) sends targets or a heartbeat.
    fn tick(&mut self) -> Result<Option<DeviceState>, LinarmError> {
        self.sim.step(TICK).unwrap();
        let s = self.link.latest_state(self.sim.now());
        if self.sending && self.link.is_connected() {
            let st = self.link.last_state().map(|s| s.status).unwrap_or_default();
            let _ = if st.contains(Status::ENABLED) && st.contains(Status::HOMED) {
                self.link.send_targets(self.target)
            } else {
                self.link.heartbeat()
            };
        }
        s
    }

    fn run_until(&mut self, mut cond: impl FnMut(&mut Self) -> bool, max_ticks: usize) -> usize {
        for i in 0..max_ticks {
            let _ = self.tick();
            if cond(self) {
                return i + 1;
            }
        }
        panic!("condition not met within {max_ticks} ticks");
    }

    fn status(&self) -> Status {
        self.link.last_state().map(|s| s.status).unwrap_or_default()
    }

    fn home_and_enable(&mut self) {
        self.sending = true;
        self.link.home().unwrap();
        self.run_until(
            |r| r.status().contains(Status::HOMED) && !r.status().contains(Status::HOMING),
            30_000,
        );
        let s = self.link.last_state().unwrap();
        self.target = MotorTargets {
            v1: s.motor1,
            v2: s.motor2,
        };
        self.link.enable().unwrap();
        self.run_until(|r| r.status().contains(Status::ENABLED), 10);
        let _: Vec<_> = self.link.take_events().collect();
    }

    fn events(&mut self) -> Vec<LinkEvent> {
        self.link.take_events().collect()
    }

    fn fault_events(&mut self) -> Faults {
        let mut f = Faults::EMPTY;
        for e in self.events() {
            if let LinkEvent::Fault(r) = e {
                f.insert(r.faults);
            }
        }
        f
    }
}

#[test]
fn link_refuses_1200_baud_before_opening() {
    let sim = Simulator::new(SimConfig::default()).unwrap();
    let mut cfg = LinkConfig::new(sim.port_path());
    cfg.baud = 1200;
    match Link::open(cfg) {
        Err(LinarmError::ForbiddenBaud { baud: 1200 }) => {}
        other => panic!("expected ForbiddenBaud, got {other:?}"),
    }
}

#[test]
fn watchdog_trips_when_the_host_goes_silent_and_stays_latched() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sending = false;
    let silent_from = r.sim.now();
    r.run_until(|r| r.sim.faults().contains(Faults::WATCHDOG), 200);
    let tripped_after = r.sim.now() - silent_from;
    assert!(
        tripped_after <= Duration::from_millis(52),
        "{tripped_after:?}"
    );
    assert!(!r.sim.status().contains(Status::ENABLED));
    // Motors braked soon after.
    for _ in 0..20 {
        r.tick().unwrap();
    }
    let t = r.sim.truth();
    let s = r.link.last_state().unwrap();
    assert!(s.faults.contains(Faults::WATCHDOG) && s.status.contains(Status::FAULTED));
    assert!(r.fault_events().contains(Faults::WATCHDOG));
    let x1 = t.x1;
    r.sending = true;
    for _ in 0..100 {
        r.tick().unwrap();
    }
    // Still latched although the host talks again; no motion.
    assert!(r.sim.faults().contains(Faults::WATCHDOG));
    assert!((r.sim.truth().x1 - x1).abs() < 1e-9);
    // Targets are refused until the operator re-enables.
    r.link.send_targets(r.target).unwrap();
    // The NACK comes back within a few device ticks (byte time plus the firmware's receive service;
    // one tick was not always enough on a loaded machine, where the pty hands bytes over late).
    let mut nacked = false;
    for _ in 0..5 {
        r.tick().unwrap();
        if r.events()
            .iter()
            .any(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::Faulted))
        {
            nacked = true;
            break;
        }
    }
    assert!(nacked, "targets sent while faulted were not refused");
    assert!(
        (r.sim.truth().x1 - x1).abs() < 1e-9,
        "no motion while faulted"
    );
    r.link.enable().unwrap();
    r.run_until(|r| r.status().contains(Status::ENABLED), 10);
    assert_eq!(r.sim.faults(), Faults::EMPTY);
}

#[test]
fn dropped_bytes_to_host_show_as_sequence_gaps_and_the_stream_recovers() {
    let mut r = Rig::new();
    r.sending = true;
    r.run_until(|_| true, 5);
    r.sim.inject(SimFault::DropBytes {
        dir: Direction::ToHost,
        count: 40,
    });
    for _ in 0..10 {
        r.tick().unwrap();
    }
    let st = r.link.stats();
    assert!(st.states_lost >= 1, "{st:?}");
    assert!(r
        .events()
        .iter()
        .any(|e| matches!(e, LinkEvent::SeqGap { .. })));
    assert_eq!(r.link.phase(), LinkPhase::Live);
    assert!(r.tick().unwrap().is_some());
}

#[test]
fn flipped_and_inserted_bytes_are_rejected_without_bad_states() {
    let mut r = Rig::new();
    r.sending = true;
    r.run_until(|_| true, 5);
    let mut last_seq = r.link.last_state().unwrap().seq;
    for k in 0..50u32 {
        if k % 5 == 0 {
            r.sim.inject(SimFault::FlipBits {
                dir: Direction::ToHost,
                count: 1 + k % 3,
                mask: 0x10,
            });
        }
        if k % 7 == 0 {
            r.sim.inject(SimFault::InsertBytes {
                dir: Direction::ToHost,
                bytes: vec![0x00, 0x82, 0x13, 0x00, 0x55],
            });
        }
        if let Some(s) = r.tick().unwrap() {
            assert!(
                s.seq.wrapping_sub(last_seq) < 100,
                "sequence went backwards"
            );
            last_seq = s.seq;
            assert!(s.status.contains(Status::HANDSHAKEN));
            assert_eq!(s.motor1, 0);
        }
    }
    assert!(r.link.stats().bad_frames > 0);
    assert_eq!(r.link.phase(), LinkPhase::Live);
}

#[test]
fn duplicated_frames_are_ignored_and_truncated_frames_cost_at_most_two() {
    let mut r = Rig::new();
    r.sending = true;
    r.run_until(|_| true, 5);
    let before = r.link.stats();
    r.sim.inject(SimFault::DuplicateFrame);
    for _ in 0..5 {
        r.tick().unwrap();
    }
    let mid = r.link.stats();
    assert_eq!(
        mid.states_rx - before.states_rx,
        5,
        "duplicate counted once"
    );
    assert_eq!(mid.states_lost, before.states_lost);
    r.sim.inject(SimFault::TruncateFrame { keep: 9 });
    for _ in 0..5 {
        r.tick().unwrap();
    }
    let after = r.link.stats();
    assert!(
        after.states_lost - mid.states_lost <= 2 && after.states_lost > mid.states_lost,
        "{after:?}"
    );
    assert!(after.bad_frames > mid.bad_frames);
}

#[test]
fn corrupted_commands_are_dropped_by_the_firmware_and_acks_catch_up() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sim.inject(SimFault::FlipBits {
        dir: Direction::ToDevice,
        count: 3,
        mask: 0x04,
    });
    for _ in 0..10 {
        r.tick().unwrap();
    }
    let s = r.link.last_state().unwrap();
    assert!(r.link.last_command_seq().wrapping_sub(s.ack) <= 2);
    assert_eq!(s.faults, Faults::EMPTY);
    assert!(s.status.contains(Status::ENABLED));
}

#[test]
fn a_short_stall_makes_the_link_stale_within_three_periods_then_it_recovers() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sim.inject(SimFault::Stall {
        duration: Duration::from_millis(20),
    });
    let t0 = r.sim.now();
    let mut stale_at = None;
    for _ in 0..40 {
        if let Err(LinarmError::Stale { .. }) = r.tick() {
            stale_at.get_or_insert(r.sim.now());
        }
    }
    let detect = stale_at.unwrap() - t0;
    // Last state arrived at most one period before t0; stale when silence exceeds 3 periods.
    assert!(detect <= Duration::from_millis(4), "{detect:?}");
    assert_eq!(r.link.phase(), LinkPhase::Live);
    // 20 ms < 50 ms watchdog: the device did not trip.
    assert_eq!(r.sim.faults(), Faults::EMPTY);
    assert!(r
        .events()
        .iter()
        .any(|e| matches!(e, LinkEvent::Stale { .. })));
}

#[test]
fn a_long_stall_trips_the_device_watchdog() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sim.inject(SimFault::Stall {
        duration: Duration::from_millis(120),
    });
    for _ in 0..150 {
        let _ = r.tick();
    }
    assert!(r.sim.faults().contains(Faults::WATCHDOG));
    assert!(!r.sim.status().contains(Status::ENABLED));
    // The fault report may have been dropped by the full transmit buffer; the state word has it.
    let s = r.link.last_state().unwrap();
    assert!(s.faults.contains(Faults::WATCHDOG) && !s.status.contains(Status::ENABLED));
}

#[test]
fn unplug_is_detected_and_reconnect_follows_the_repointed_symlink_disabled() {
    let mut r = Rig::new();
    r.home_and_enable();
    let old_dev = r.link.resolved_path().unwrap().to_path_buf();
    r.sim.inject(SimFault::Unplug {
        replug_after: Some(Duration::from_millis(200)),
    });
    let t0 = r.sim.now();
    let mut lost_at = None;
    for _ in 0..10 {
        if let Err(e) = r.tick() {
            assert!(
                matches!(
                    e,
                    LinarmError::Disconnected { .. } | LinarmError::Stale { .. }
                ),
                "{e}"
            );
            lost_at.get_or_insert(r.sim.now());
        }
    }
    assert!(lost_at.unwrap() - t0 <= Duration::from_millis(3));
    // Writes fail too: the port is closed.
    let _ = r.link.heartbeat();
    let _ = r.link.poll(r.sim.now());
    assert_eq!(r.link.phase(), LinkPhase::Disconnected);
    // Reconnect attempts with back-off until the device is back.
    let mut attempts = 0;
    for _ in 0..2000 {
        r.sim.step(TICK).unwrap();
        let now = r.sim.now();
        if !r.link.is_handshaken() {
            // Ok(false): still backing off; Ok(true) or Err: an attempt was made.
            if !matches!(r.link.reconnect(now), Ok(false)) {
                attempts += 1;
            }
        }
        let _ = r.link.poll(now);
        if r.link.is_handshaken() && r.link.last_state().is_some() {
            break;
        }
    }
    assert!(r.link.is_handshaken());
    assert!(attempts >= 2, "backed off and retried: {attempts}");
    // The kernel may reuse the pts number; what matters is that the link followed the symlink.
    assert_eq!(r.link.resolved_path(), r.sim.device_path());
    let _ = old_dev;
    assert_eq!(r.sim.stats().replugs, 1);
    r.link.reset_backoff();
    r.sending = true;
    for _ in 0..5 {
        r.tick().unwrap();
    }
    let s = r.link.last_state().unwrap();
    assert!(!s.status.contains(Status::ENABLED), "comes back disabled");
    assert!(
        s.faults.contains(Faults::WATCHDOG),
        "the device tripped its watchdog while unplugged"
    );
    assert!(s.status.contains(Status::HOMED), "kept power: still homed");
    r.link.enable().unwrap();
    r.run_until(|r| r.status().contains(Status::ENABLED), 10);
}

#[test]
fn a_firmware_reboot_is_detected_and_needs_a_new_handshake_and_homing() {
    let mut r = Rig::new();
    r.home_and_enable();
    let boot = r.link.hello_ack().unwrap().boot_id;
    r.sim.inject(SimFault::Reboot);
    let t0 = r.sim.now();
    let mut detected = None;
    for _ in 0..10 {
        let res = r.tick();
        if res.is_err() || !r.link.is_handshaken() {
            detected.get_or_insert(r.sim.now());
        }
    }
    assert!(detected.unwrap() - t0 <= Duration::from_millis(3));
    for _ in 0..100 {
        r.sim.step(TICK).unwrap();
        if !r.link.is_handshaken() {
            let _ = r.link.reconnect(r.sim.now());
        }
        let _ = r.link.poll(r.sim.now());
        if r.link.last_state().is_some() && r.link.is_handshaken() {
            break;
        }
    }
    let ack = r.link.hello_ack().unwrap();
    assert_ne!(ack.boot_id, boot);
    assert!(r
        .events()
        .iter()
        .any(|e| matches!(e, LinkEvent::Rebooted { .. })));
    assert_eq!(r.link.stats().reboots, 1);
    let s = r.link.last_state().unwrap();
    assert!(s.seq < 50, "sequence restarted: {}", s.seq);
    assert!(!s.status.contains(Status::HOMED) && !s.status.contains(Status::ENABLED));
}

#[test]
fn a_stuck_home_switch_latches_a_switch_fault() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sim.inject(SimFault::StuckSwitch {
        switch: Switches::V1_HOME,
        closed: true,
        duration: None,
    });
    r.run_until(|r| r.sim.faults().contains(Faults::SWITCH), 10);
    assert!(!r.sim.status().contains(Status::ENABLED));
    r.tick().unwrap();
    let s = r.link.last_state().unwrap();
    assert!(s.switches.contains(Switches::V1_HOME) && s.faults.contains(Faults::SWITCH));
}

#[test]
fn a_frozen_motor_encoder_latches_a_following_error() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.sim.inject(SimFault::FrozenEncoder {
        encoder: Encoder::Motor1,
        duration: None,
    });
    r.target = MotorTargets::from_m(0.30, 0.45).unwrap();
    let n = r.run_until(|r| r.sim.faults().contains(Faults::FOLLOWING), 500);
    assert!(n <= 150);
    assert!(!r.sim.status().contains(Status::ENABLED));
    let t = r.sim.truth();
    // The runaway stopped: braked well before an end stroke.
    assert!(t.x1 > 0.25, "x1 {}", t.x1);
}

#[test]
fn a_frozen_handle_encoder_is_caught_at_the_index_switch() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.target = MotorTargets::from_m(0.25, 0.35).unwrap();
    r.run_until(|r| (r.sim.truth().x_m - 0.30).abs() < 1e-3, 3000);
    r.sim.inject(SimFault::FrozenEncoder {
        encoder: Encoder::Handle,
        duration: None,
    });
    r.target = MotorTargets::from_m(0.40, 0.50).unwrap();
    r.run_until(|r| r.sim.faults().contains(Faults::ENCODER), 3000);
    assert!(!r.sim.status().contains(Status::ENABLED));
}

#[test]
fn e_stop_and_out_of_range_targets_latch_faults() {
    let mut r = Rig::new();
    r.home_and_enable();
    r.link.estop().unwrap();
    r.run_until(|r| r.status().contains(Status::ESTOP), 5);
    assert!(r.sim.faults().contains(Faults::ESTOP) && !r.sim.status().contains(Status::ENABLED));
    // v2: ENABLE does not leave the e-stop; CLEAR_ESTOP with the state's challenge does (disabled).
    r.link.enable().unwrap();
    r.run_until(
        |r| {
            r.events()
                .iter()
                .any(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::EStopLatched))
        },
        5,
    );
    assert!(r.sim.status().contains(Status::ESTOP) && !r.sim.status().contains(Status::ENABLED));
    r.link.clear_estop().unwrap();
    r.run_until(|r| !r.status().contains(Status::ESTOP), 5);
    assert!(!r.status().contains(Status::ENABLED));
    r.link.enable().unwrap();
    r.run_until(|r| r.status().contains(Status::ENABLED), 5);
    assert!(!r.status().contains(Status::ESTOP));
    // l_q beyond the springs' end strokes is refused and latched.
    r.target = MotorTargets::from_m(0.20, 0.60).unwrap();
    r.run_until(|r| r.sim.faults().contains(Faults::TARGET_RANGE), 5);
    assert!(r
        .events()
        .iter()
        .any(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::OutOfRange)));
}

#[test]
fn a_slow_receive_thread_overflows_the_16_byte_queue_and_says_so() {
    let mut r = Rig::new();
    r.sending = true;
    r.sim.inject(SimFault::RxServicePeriod {
        period: Duration::from_millis(3),
    });
    let mut saw = false;
    for _ in 0..30 {
        // Bursts of three 9-byte heartbeats per tick: 27 bytes per ms, serviced every 3 ms.
        r.link.heartbeat().unwrap();
        r.link.heartbeat().unwrap();
        if let Some(s) = r.tick().unwrap() {
            saw |= s.status.contains(Status::RX_OVERFLOW);
        }
    }
    assert!(saw);
    assert!(r.sim.stats().firmware.rx_overflow_bytes > 0);
}

#[test]
fn targets_computed_from_old_states_are_refused() {
    let mut r = Rig::new();
    r.home_and_enable();
    let x1 = r.sim.truth().x1;
    let moved = MotorTargets::from_m(0.30, 0.45).unwrap();
    // The host stops reading (its acknowledged state freezes) but keeps commanding.
    for k in 0..100 {
        r.sim.step(TICK).unwrap();
        r.link
            .send_targets(if k < 60 { r.target } else { moved })
            .unwrap();
    }
    let _ = r.link.poll(r.sim.now());
    assert!(r
        .events()
        .iter()
        .any(|e| matches!(e, LinkEvent::Nack(n, _) if n.reason == NackReason::StaleState)));
    // The last 40 commands lag by more than 50 frames: refused, the carriage holds.
    let moved_by = (r.sim.truth().x1 - x1).abs();
    assert!(moved_by < 1e-4, "{moved_by}");
    assert_eq!(
        r.sim.faults(),
        Faults::EMPTY,
        "not a fault: the previous targets are held"
    );
    // Reading again, the host's commands are accepted.
    r.target = moved;
    r.run_until(|r| (r.sim.truth().x1 - 0.30).abs() < 1e-4, 2000);
}

#[test]
fn opening_a_missing_port_or_a_port_in_use_is_a_typed_error() {
    match Link::open(LinkConfig::new("/nonexistent/ttyLINARM")) {
        Err(LinarmError::Open { .. }) => {}
        other => panic!("expected Open, got {other:?}"),
    }
    let sim = Simulator::new(SimConfig::default()).unwrap();
    let first = Link::open(LinkConfig::new(sim.port_path())).unwrap();
    // Exclusive open (TIOCEXCL + flock): a second opener is refused while the first holds the port.
    match Link::open(LinkConfig::new(sim.port_path())) {
        Err(LinarmError::Open { .. }) => {}
        other => panic!("expected Open (port in use), got {other:?}"),
    }
    drop(first);
    assert!(Link::open(LinkConfig::new(sim.port_path())).is_ok());
}
