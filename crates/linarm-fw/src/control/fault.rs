//! The fault list: why a session stopped, with the offending value and the limit. Shared by the
//! safety stage, the session, the log and the errors (it imports none of them).

use linarm_proto::{Faults, NackReason};

/// The quantity a limit applies to, for fault reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Device time stamp \[s\].
    Time,
    /// Carriage 1 position \[m\].
    Carriage1,
    /// Carriage 2 position \[m\].
    Carriage2,
    /// Handle position \[m\].
    Handle,
    /// Carriage 1 target \[m\].
    Target1,
    /// Carriage 2 target \[m\].
    Target2,
}

impl Quantity {
    /// Name for messages and logs.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Time => "time",
            Quantity::Carriage1 => "x1",
            Quantity::Carriage2 => "x2",
            Quantity::Handle => "x_m",
            Quantity::Target1 => "target x1",
            Quantity::Target2 => "target x2",
        }
    }
}

/// Why the safety stage tripped. Each variant carries the offending value and the limit.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Fault {
    /// A non-finite value in the state or the command.
    NonFinite {
        /// Which value.
        quantity: Quantity,
    },
    /// A measured position outside its limits.
    PositionLimit {
        /// Which position.
        quantity: Quantity,
        /// Its value. Unit: \[m\].
        value: f64,
        /// Lower limit, if any. Unit: \[m\].
        min: Option<f64>,
        /// Upper limit, if any. Unit: \[m\].
        max: Option<f64>,
    },
    /// A coil spring longer than l_s,max.
    SpringElongation {
        /// The longest coil's length. Unit: \[m\].
        length: f64,
        /// The limit. Unit: \[m\].
        max: f64,
    },
    /// The estimated handle force beyond its limit.
    ForceLimit {
        /// The force. Unit: \[N\].
        force: f64,
        /// The limit on its magnitude. Unit: \[N\].
        max: f64,
    },
    /// The handle speed beyond its limit.
    SpeedLimit {
        /// The filtered speed. Unit: \[m/s\].
        speed: f64,
        /// The limit on its magnitude. Unit: \[m/s\].
        max: f64,
    },
    /// Motion requested before the device was homed.
    NotHomed,
    /// The state stream went silent.
    StateTimeout {
        /// Age of the newest state. Unit: \[s\].
        age: f64,
        /// The watchdog timeout. Unit: \[s\].
        timeout: f64,
    },
    /// The device reported a fault.
    DeviceFault {
        /// The firmware's fault code.
        code: u16,
    },
    /// The e-stop is active.
    EStop,
    /// A closed switch inconsistent with the encoders (stuck switch, or lost counts).
    SwitchInconsistent {
        /// The switch's index in `Measured::switches`.
        switch: usize,
        /// The position the encoders report. Unit: \[m\].
        position: f64,
        /// Where the switch sits. Unit: \[m\].
        expected: f64,
        /// The tolerance. Unit: \[m\].
        tolerance: f64,
    },
    /// The handle encoder did not change while the spring's force on the handle changed more than
    /// any plausible hold of the handle allows ([`crate::control::safety::check_handle_moves`]): a frozen or slipping handle
    /// encoder (or a broken handle belt).
    HandleEncoderFrozen {
        /// Change of the estimated handle force since the handle count last changed. Unit: \[N\].
        force_change: f64,
        /// The largest change allowed. Unit: \[N\].
        max_force_change: f64,
    },
    /// The link reported an error (I/O, protocol): treated as a disconnect.
    Link,
    /// The operator or the program stopped the session with an error (or a run was left
    /// without being ended: the run guard's safe stop).
    Aborted,
    /// The device refused targets: `count` consecutive refusals for `reason` (StaleState,
    /// OutOfRange), or one refusal that means the device is not following at all (Faulted,
    /// NotEnabled, NotHomed, Busy, …) while the session expects it enabled.
    Nacked {
        /// Why the device refused.
        reason: NackReason,
        /// Consecutive refusals seen.
        count: u32,
        /// The limit on consecutive refusals.
        max: u32,
    },
    /// The device's state says it is not enabled although it processed the session's enable.
    EnableLost,
    /// The state has carriage 1 beyond carriage 2 (x1 > x2): impossible on the rail, so an encoder
    /// or the homing reference is wrong.
    CarriageOrder {
        /// Carriage 1 position. Unit: \[m\].
        x1: f64,
        /// Carriage 2 position. Unit: \[m\].
        x2: f64,
    },
    /// Device time did not advance plausibly between two states: it went back, froze, or jumped
    /// further than the host's clock moved (plus the allowed skew).
    DeviceTime {
        /// Device time of the previous state. Unit: \[s\].
        previous: f64,
        /// Device time of this state. Unit: \[s\].
        now: f64,
        /// Host time elapsed between the two. Unit: \[s\].
        host_elapsed: f64,
        /// Largest excess of device over host time allowed. Unit: \[s\].
        max_skew: f64,
    },
    /// Too many device frames lost at once (sequence numbers skipped).
    SeqGap {
        /// Frames missing in this gap.
        lost: u32,
        /// The limit.
        max: u32,
    },
    /// Set-point mode (protocol v3): the device's set-point watchdog expired — no set-point
    /// reached it for its period, so it ramped to the safe passive state (`SETPOINT_STALE`).
    SetpointTimeout {
        /// The longest gap between two set-points the host sent in this run (its stall), on the
        /// host's clock. Unit: \[s\].
        gap: f64,
    },
}

impl Fault {
    /// Short stable name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Fault::NonFinite { .. } => "non_finite",
            Fault::PositionLimit { .. } => "position_limit",
            Fault::SpringElongation { .. } => "spring_elongation",
            Fault::ForceLimit { .. } => "force_limit",
            Fault::SpeedLimit { .. } => "speed_limit",
            Fault::NotHomed => "not_homed",
            Fault::StateTimeout { .. } => "state_timeout",
            Fault::DeviceFault { .. } => "device_fault",
            Fault::EStop => "estop",
            Fault::SwitchInconsistent { .. } => "switch_inconsistent",
            Fault::HandleEncoderFrozen { .. } => "handle_encoder_frozen",
            Fault::Link => "link",
            Fault::Aborted => "aborted",
            Fault::Nacked { .. } => "nacked",
            Fault::EnableLost => "enable_lost",
            Fault::CarriageOrder { .. } => "carriage_order",
            Fault::DeviceTime { .. } => "device_time",
            Fault::SeqGap { .. } => "seq_gap",
            Fault::SetpointTimeout { .. } => "setpoint_timeout",
        }
    }
    /// Small stable code for logs (0 = no fault).
    pub fn code(&self) -> u8 {
        match self {
            Fault::NonFinite { .. } => 1,
            Fault::PositionLimit { .. } => 2,
            Fault::SpringElongation { .. } => 3,
            Fault::ForceLimit { .. } => 4,
            Fault::SpeedLimit { .. } => 5,
            Fault::NotHomed => 6,
            Fault::StateTimeout { .. } => 7,
            Fault::DeviceFault { .. } => 8,
            Fault::EStop => 9,
            Fault::Link => 10,
            Fault::Aborted => 11,
            Fault::Nacked { .. } => 14,
            Fault::EnableLost => 15,
            Fault::CarriageOrder { .. } => 16,
            Fault::DeviceTime { .. } => 17,
            Fault::SeqGap { .. } => 18,
            Fault::SetpointTimeout { .. } => 19,
            Fault::SwitchInconsistent { .. } => 12,
            Fault::HandleEncoderFrozen { .. } => 13,
        }
    }
}

/// An optional limit as text: the value, or `none`.
struct Opt(Option<f64>);

impl core::fmt::Display for Opt {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.0 {
            Some(v) => write!(f, "{v}"),
            None => f.write_str("none"),
        }
    }
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let opt = Opt;
        match self {
            Fault::NonFinite { quantity } => write!(f, "{} is not finite", quantity.name()),
            Fault::PositionLimit {
                quantity,
                value,
                min,
                max,
            } => {
                write!(
                    f,
                    "{} = {value} m outside [{}, {}] m",
                    quantity.name(),
                    opt(*min),
                    opt(*max)
                )
            }
            Fault::SpringElongation { length, max } => {
                write!(f, "coil spring length {length} m > {max} m")
            }
            Fault::ForceLimit { force, max } => write!(f, "handle force {force} N beyond ±{max} N"),
            Fault::SpeedLimit { speed, max } => {
                write!(f, "handle speed {speed} m/s beyond ±{max} m/s")
            }
            Fault::NotHomed => write!(f, "motion requested before homing"),
            Fault::StateTimeout { age, timeout } => {
                write!(f, "no state for {age} s (watchdog {timeout} s)")
            }
            Fault::DeviceFault { code } => write_device_faults(f, *code),
            Fault::EStop => write!(
                f,
                "e-stop latched: motors disabled; make the patient safe, then leave it \
                 deliberately (CLEAR_ESTOP with the device's challenge: `linarm clear-estop`) and \
                 re-enable"
            ),
            Fault::SwitchInconsistent {
                switch,
                position,
                expected,
                tolerance,
            } => write!(
                f,
                "switch {switch} closed at {position} m, {expected} m ± {tolerance} m expected"
            ),
            Fault::HandleEncoderFrozen {
                force_change,
                max_force_change,
            } => write!(
                f,
                "handle encoder unchanged while its spring force changed by {force_change} N (> {max_force_change} N): frozen handle encoder"
            ),
            Fault::Link => write!(
                f,
                "link lost: the serial port failed or the device stopped answering (cable, power, \
                 USB reset); the device's own watchdog has disabled the motors — check the \
                 connection, reconnect, then re-enable"
            ),
            Fault::Aborted => write!(f, "aborted: the run was stopped with an error; motors disabled"),
            Fault::Nacked { reason, count, max } => write!(
                f,
                "the device refused {count} command(s) in a row ({}; limit {max}): {} — the \
                 session stopped; check the device state, then re-enable",
                reason.name(),
                reason.meaning()
            ),
            Fault::EnableLost => write!(
                f,
                "the device dropped ENABLED while the session was running (it disabled itself \
                 without reporting a fault) — check the device, then re-enable"
            ),
            Fault::CarriageOrder { x1, x2 } => write!(
                f,
                "carriage 1 at {x1} m is beyond carriage 2 at {x2} m (x1 > x2 cannot happen on \
                 the rail): an encoder or the homing reference is wrong — home again"
            ),
            Fault::DeviceTime {
                previous,
                now,
                host_elapsed,
                max_skew,
            } => {
                let what = if now < previous {
                    "went back"
                } else if now == previous {
                    "froze"
                } else {
                    "jumped"
                };
                write!(
                    f,
                    "device time {what}: {previous} s → {now} s while {host_elapsed} s passed on \
                     the host (skew limit {max_skew} s): the firmware restarted or its clock is \
                     broken — reconnect and home again"
                )
            }
            Fault::SeqGap { lost, max } => write!(
                f,
                "{lost} device frames lost at once (limit {max}): the link is dropping data — \
                 check the cable and the baud rate"
            ),
            Fault::SetpointTimeout { gap } => write!(
                f,
                "set-point watchdog: the device went without a set-point for longer than its \
                 watchdog and ramped to the passive state (zero stiffness); the host's longest \
                 gap between set-points was {gap} s — the host stalled; check its load, then \
                 re-enable"
            ),
        }
    }
}

/// A device fault word, every set bit by name with what it means and what to do
/// ([`Faults::describe`], `docs/protocol.md` §5).
fn write_device_faults(f: &mut core::fmt::Formatter<'_>, code: u16) -> core::fmt::Result {
    write!(f, "device fault {}", Faults(code).description())
}
