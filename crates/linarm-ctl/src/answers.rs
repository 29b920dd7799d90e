//! The host checks every answer of the device (libfranka stops the robot after 20 consecutive
//! lost packets; a host that never reads the answers to its commands is not closing a loop).
//!
//! Every tick the session hands the device's events (NACKs, fault reports, sequence gaps) and the
//! newest state to an [`AnswerMonitor`], which counts them ([`AnswerStats`], in the session
//! summary) and returns a [`Fault`] when an answer means the loop is not closed any more:
//!
//! * NACKs: [`Limits::max_consecutive_nacks`] consecutive `StaleState`/`OutOfRange` refusals of
//!   targets, or any other refusal of targets or of the enable while the session expects the
//!   device enabled ([`Fault::Nacked`]). A refusal is "consecutive" until a state acknowledges a
//!   later command that was not refused (the device answers commands in order, and a NACK always
//!   precedes the next state in the device's frame sequence).
//! * The state: the ENABLED bit once the device has processed the session's enable
//!   ([`Fault::EnableLost`]), x1 ≤ x2 ([`Fault::CarriageOrder`]), device time strictly increasing
//!   and never ahead of the host's clock by more than [`Limits::max_device_time_skew`]
//!   ([`Fault::DeviceTime`]; the 32-bit microsecond clock's wrap is handled), and sequence gaps
//!   of at most [`Limits::max_seq_gap`] frames ([`Fault::SeqGap`]).
//!
//! The positions inside the rail, the HOMED and ESTOP bits and the device's own fault word are
//! checked by the safety stage ([`crate::Safety::check_state`]) on the same state.

use crate::fault::Fault;
use crate::link::LinkEvent;
use crate::protocol::{msg_type, NackReason};
use crate::safety::Limits;
use crate::types::Measured;

/// Span of the device's 32-bit microsecond clock. Unit: \[s\].
const DEVICE_CLOCK_SPAN_S: f64 = 4_294_967_296e-6;

/// What the device answered during a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AnswerStats {
    /// NACKs received, by reason code (index = the protocol's reason byte).
    pub nacks_by_reason: [u64; 16],
    /// Fault reports (`FAULT` frames) received.
    pub fault_reports: u64,
    /// Sequence gaps seen (each one or more device frames lost).
    pub seq_gaps: u64,
    /// Device frames lost in all gaps.
    pub frames_lost: u64,
    /// States that arrived more than 1.5 state periods after the previous one.
    pub late_states: u64,
    /// Longest time the host went without a new state. Unit: \[s\].
    pub worst_state_age: f64,
    /// Longest run of consecutive StaleState/OutOfRange refusals.
    pub max_consecutive_nacks: u32,
}

impl AnswerStats {
    /// NACKs in all.
    pub fn nacks(&self) -> u64 {
        self.nacks_by_reason.iter().sum()
    }
    /// NACKs for `reason`.
    pub fn nacks_for(&self, reason: NackReason) -> u64 {
        self.nacks_by_reason
            .get(usize::from(reason as u8))
            .copied()
            .unwrap_or(0)
    }
}

/// The per-run checker. Create with [`AnswerMonitor::new`] at the start of a run.
#[derive(Clone, Debug, Default)]
pub struct AnswerMonitor {
    stats: AnswerStats,
    consecutive: u32,
    /// The first targets sent after the newest refusal: a state acknowledging them (with no
    /// refusal in between) ends the run of refusals.
    probe_seq: Option<u16>,
    awaiting_probe: bool,
    /// The session's enable command, once sent.
    enable_seq: Option<u16>,
    /// A refusal that ends the run, held until the next state: if that state reports a device
    /// fault or the e-stop, the safety stage names the cause instead (the refusal was its echo).
    pending: Option<Fault>,
    prev_state: Option<(f64, u64)>,
}

/// Whether `b` is `a` or newer in the protocol's modulo-2¹⁶ order.
fn at_or_after(b: u16, a: u16) -> bool {
    b.wrapping_sub(a) < 0x8000
}

impl AnswerMonitor {
    /// A fresh monitor.
    pub fn new() -> Self {
        Self::default()
    }

    /// The counts so far.
    pub fn stats(&self) -> AnswerStats {
        self.stats
    }

    /// The session sent its enable with sequence `seq`: from the first state that acknowledges
    /// it, the device must report ENABLED.
    pub fn on_enable_sent(&mut self, seq: u16) {
        self.enable_seq = Some(seq);
    }

    /// The session sent targets with sequence `seq`.
    pub fn on_targets_sent(&mut self, seq: u16) {
        if self.awaiting_probe {
            self.probe_seq = Some(seq);
            self.awaiting_probe = false;
        }
    }

    /// One device event.
    pub fn on_event(&mut self, e: &LinkEvent, limits: &Limits) -> Result<(), Fault> {
        match *e {
            LinkEvent::Nack(n, refused) => {
                // Answers to commands from before this run's enable (the previous run's safe
                // stop, homing) are not this run's.
                match self.enable_seq {
                    Some(e) if at_or_after(refused, e) => {}
                    _ => return Ok(()),
                }
                if let Some(c) = self
                    .stats
                    .nacks_by_reason
                    .get_mut(usize::from(n.reason as u8))
                {
                    *c += 1;
                }
                if !matches!(n.rejected_type, msg_type::TARGETS | msg_type::ENABLE) {
                    return Ok(());
                }
                let tolerable = n.rejected_type == msg_type::TARGETS
                    && matches!(n.reason, NackReason::StaleState | NackReason::OutOfRange);
                if !tolerable {
                    self.pending.get_or_insert(Fault::Nacked {
                        reason: n.reason,
                        count: 1,
                        max: 0,
                    });
                    return Ok(());
                }
                self.consecutive = self.consecutive.saturating_add(1);
                self.stats.max_consecutive_nacks =
                    self.stats.max_consecutive_nacks.max(self.consecutive);
                self.probe_seq = None;
                self.awaiting_probe = true;
                match limits.max_consecutive_nacks {
                    Some(max) if self.consecutive >= max.max(1) => Err(Fault::Nacked {
                        reason: n.reason,
                        count: self.consecutive,
                        max,
                    }),
                    _ => Ok(()),
                }
            }
            LinkEvent::Fault(_) => {
                // The fault word of every state carries it too; the safety stage trips on it.
                self.stats.fault_reports += 1;
                Ok(())
            }
            LinkEvent::SeqGap { expected, got } => {
                let lost = u32::from(got.wrapping_sub(expected));
                self.stats.seq_gaps += 1;
                self.stats.frames_lost += u64::from(lost);
                match limits.max_seq_gap {
                    Some(max) if lost > max => Err(Fault::SeqGap { lost, max }),
                    _ => Ok(()),
                }
            }
            _ => Ok(()),
        }
    }

    /// No state this tick; `age` is the time since the newest one. Unit: \[s\].
    pub fn on_no_state(&mut self, age: f64) {
        if age.is_finite() {
            self.stats.worst_state_age = self.stats.worst_state_age.max(age);
        }
    }

    /// A new state `m`, received at host time `now_ns`, `age` \[s\] after the previous one, with the
    /// state period `period` \[s\].
    pub fn on_state(
        &mut self,
        m: &Measured,
        now_ns: u64,
        age: f64,
        period: f64,
        limits: &Limits,
    ) -> Result<(), Fault> {
        if age.is_finite() {
            self.stats.worst_state_age = self.stats.worst_state_age.max(age);
            if age > 1.5 * period {
                self.stats.late_states += 1;
            }
        }
        // A state acknowledging the probe (targets sent after the newest refusal) that was not
        // refused itself ends the run of refusals.
        if let Some(p) = self.probe_seq {
            if at_or_after(m.ack, p) {
                self.consecutive = 0;
                self.probe_seq = None;
            }
        }
        if let Some(f) = self.pending.take() {
            if !(m.status.fault || m.status.estop) {
                return Err(f);
            }
        }
        let prev = self.prev_state.replace((m.t, now_ns));
        check_carriage_order(m)?;
        if let Some((t_prev, ns_prev)) = prev {
            let host = now_ns.saturating_sub(ns_prev) as f64 * 1e-9;
            check_device_time(t_prev, m.t, host, limits.max_device_time_skew)?;
        }
        if let Some(e) = self.enable_seq {
            if at_or_after(m.ack, e) && !m.status.enabled && !m.status.fault && !m.status.estop {
                // (A device fault or e-stop that disabled it is the safety stage's, with its name.)
                return Err(Fault::EnableLost);
            }
        }
        Ok(())
    }
}

/// x1 ≤ x2: carriage 1 can never pass carriage 2 on the rail.
pub fn check_carriage_order(m: &Measured) -> Result<(), Fault> {
    if m.x1 > m.x2 {
        Err(Fault::CarriageOrder { x1: m.x1, x2: m.x2 })
    } else {
        Ok(())
    }
}

/// Device time must strictly increase from `previous` to `now` \[s\] (modulo the 32-bit µs clock's
/// wrap, ~71.6 min) and may not run ahead of the host's `host_elapsed` \[s\] by more than
/// `max_skew` \[s\].
pub fn check_device_time(
    previous: f64,
    now: f64,
    host_elapsed: f64,
    max_skew: Option<f64>,
) -> Result<(), Fault> {
    let mut step = now - previous;
    if step < -0.5 * DEVICE_CLOCK_SPAN_S {
        step += DEVICE_CLOCK_SPAN_S;
    }
    let fault = Fault::DeviceTime {
        previous,
        now,
        host_elapsed,
        max_skew: max_skew.unwrap_or(f64::INFINITY),
    };
    if step.is_nan() || step <= 0.0 {
        return Err(fault);
    }
    match max_skew {
        Some(skew) if step > host_elapsed + skew => Err(fault),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::Nack;

    fn nack(reason: NackReason) -> LinkEvent {
        nack_of(reason, 100)
    }

    fn nack_of(reason: NackReason, refused: u16) -> LinkEvent {
        LinkEvent::Nack(
            Nack {
                rejected_type: msg_type::TARGETS,
                reason,
            },
            refused,
        )
    }

    #[test]
    fn device_time_must_increase_within_the_skew() {
        assert!(check_device_time(1.0, 1.001, 0.001, Some(0.05)).is_ok());
        assert!(check_device_time(1.0, 1.0, 0.001, Some(0.05)).is_err()); // froze
        assert!(check_device_time(1.0, 0.9, 0.001, Some(0.05)).is_err()); // back
        assert!(check_device_time(1.0, 1.2, 0.001, Some(0.05)).is_err()); // jumped
        assert!(check_device_time(1.0, 1.2, 0.2, Some(0.05)).is_ok()); // a host stall
        assert!(check_device_time(1.0, f64::NAN, 0.001, Some(0.05)).is_err());
        // The 32-bit µs clock wraps after 4294.967296 s.
        assert!(check_device_time(4294.9670, 0.0005, 0.001, Some(0.05)).is_ok());
    }

    #[test]
    fn carriages_in_order() {
        let mut m = Measured {
            x1: 0.3,
            x2: 0.3,
            ..Default::default()
        };
        assert!(check_carriage_order(&m).is_ok());
        m.x1 = 0.30002;
        assert!(matches!(
            check_carriage_order(&m),
            Err(Fault::CarriageOrder { .. })
        ));
    }

    #[test]
    fn consecutive_stale_nacks_end_the_run_and_an_acknowledged_command_resets_them() {
        let limits = Limits::linarm_prototype();
        let k = limits.max_consecutive_nacks.unwrap_or(0);
        let mut mon = AnswerMonitor::new();
        mon.on_enable_sent(1);
        for i in 0..k - 1 {
            assert!(mon.on_event(&nack(NackReason::StaleState), &limits).is_ok());
            mon.on_targets_sent(10 + i as u16);
        }
        // A state acknowledging targets sent after the newest refusal: the run is over.
        let m = Measured {
            x1: 0.3,
            x2: 0.4,
            ack: 40,
            status: crate::types::DeviceStatus {
                enabled: true,
                homed: true,
                ..Default::default()
            },
            ..Default::default()
        };
        assert!(mon.on_state(&m, 0, 0.001, 0.001, &limits).is_ok());
        for _ in 0..k - 1 {
            assert!(mon.on_event(&nack(NackReason::StaleState), &limits).is_ok());
        }
        assert_eq!(
            mon.on_event(&nack(NackReason::StaleState), &limits),
            Err(Fault::Nacked {
                reason: NackReason::StaleState,
                count: k,
                max: k
            })
        );
        assert_eq!(
            mon.stats().nacks_for(NackReason::StaleState),
            2 * u64::from(k) - 1
        );
    }

    #[test]
    fn a_not_enabled_nack_while_enabled_ends_the_run_at_the_next_state() {
        let limits = Limits::linarm_prototype();
        let mut mon = AnswerMonitor::new();
        let m = Measured {
            x1: 0.3,
            x2: 0.4,
            t: 1.0,
            ..Default::default()
        };
        assert!(mon.on_event(&nack(NackReason::NotEnabled), &limits).is_ok()); // not running
        assert!(mon.on_state(&m, 0, 0.001, 0.001, &limits).is_ok());
        mon.on_enable_sent(3);
        // The answer to a command from before the enable (the last run's safe stop) is ignored.
        assert!(mon
            .on_event(&nack_of(NackReason::Faulted, 2), &limits)
            .is_ok());
        assert_eq!(mon.stats().nacks(), 0);
        assert!(mon.on_event(&nack(NackReason::NotEnabled), &limits).is_ok());
        let m2 = Measured { t: 1.001, ..m };
        assert!(matches!(
            mon.on_state(&m2, 1_000_000, 0.001, 0.001, &limits),
            Err(Fault::Nacked {
                reason: NackReason::NotEnabled,
                ..
            })
        ));
    }

    #[test]
    fn a_faulted_nack_defers_to_the_device_fault_the_state_reports() {
        let limits = Limits::linarm_prototype();
        let mut mon = AnswerMonitor::new();
        mon.on_enable_sent(3);
        assert!(mon.on_event(&nack(NackReason::Faulted), &limits).is_ok());
        let m = Measured {
            x1: 0.3,
            x2: 0.4,
            t: 1.0,
            ack: 9,
            status: crate::types::DeviceStatus {
                fault: true,
                fault_code: 0x0010,
                ..Default::default()
            },
            ..Default::default()
        };
        // The safety stage trips on the fault word with its name (FOLLOWING), not on its echo.
        assert!(mon.on_state(&m, 0, 0.001, 0.001, &limits).is_ok());
    }

    #[test]
    fn enabled_bit_is_required_once_the_enable_was_processed() {
        let limits = Limits::linarm_prototype();
        let mut mon = AnswerMonitor::new();
        mon.on_enable_sent(7);
        let mut m = Measured {
            x1: 0.3,
            x2: 0.4,
            t: 1.0,
            ack: 6,
            ..Default::default()
        };
        assert!(mon.on_state(&m, 0, 0.001, 0.001, &limits).is_ok()); // enable not processed yet
        m.ack = 7;
        m.t = 1.001;
        assert_eq!(
            mon.on_state(&m, 1_000_000, 0.001, 0.001, &limits),
            Err(Fault::EnableLost)
        );
    }

    #[test]
    fn large_sequence_gaps_end_the_run() {
        let limits = Limits::linarm_prototype();
        let mut mon = AnswerMonitor::new();
        let small = LinkEvent::SeqGap {
            expected: 10,
            got: 13,
        };
        assert!(mon.on_event(&small, &limits).is_ok());
        let big = LinkEvent::SeqGap {
            expected: 0xFFF0,
            got: 0x0050,
        };
        assert!(matches!(
            mon.on_event(&big, &limits),
            Err(Fault::SeqGap { lost: 96, .. })
        ));
        assert_eq!(mon.stats().frames_lost, 99);
    }
}
