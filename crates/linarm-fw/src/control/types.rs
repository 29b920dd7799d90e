//! The value types every part of the crate shares: what the device reports ([`Measured`],
//! [`DeviceStatus`]), what the host commands ([`Command`]), what an exercise asks ([`Setpoint`],
//! [`Mode`]) and what the controller computed ([`Telemetry`]). All SI. They live on the ground floor:
//! the controller, the safety stage, the session and the log import them, and they import nothing of
//! those.

/// Number of microswitches on the device (end strokes and encoder resets; Malosio §IV).
pub const SWITCH_COUNT: usize = 6;

/// Length of the most extended coil spring, for handle deflection `d_q` and pretension `l_q` \[m\].
///
/// The triangular springs' virtual lengths are l_t = l_q/2 ± d_q, each coil l_s = √(l_t² + b²)
/// (Malosio §II-A). Unit: \[m\].
pub fn coil_length(d_q: f64, l_q: f64, b: f64) -> f64 {
    let l_t = 0.5 * l_q.abs() + d_q.abs();
    libm::hypot(l_t, b)
}

/// What a device reports each state period, converted to SI by the protocol layer.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measured {
    /// Device time stamp. Unit: \[s\].
    pub t: f64,
    /// Motor carriage 1 (vertex V1) position. Unit: \[m\].
    pub x1: f64,
    /// Motor carriage 2 (vertex V2) position. Unit: \[m\].
    pub x2: f64,
    /// Handle position x_m. Unit: \[m\].
    pub x_m: f64,
    /// The six microswitches, `true` = pressed.
    pub switches: [bool; SWITCH_COUNT],
    /// Device status flags.
    pub status: DeviceStatus,
    /// The state frame's sequence number (protocol header `seq`; 0 without a wire).
    pub seq: u16,
    /// The newest command sequence the device had processed when it sent this state (header
    /// `ack`; 0 without a wire).
    pub ack: u16,
}

impl Measured {
    /// A reading of a homed, enabled device at time `t` \[s\] with carriages at `x1`, `x2` and the
    /// handle at `x_m` \[m\], everything else at its default (no switch, no fault): the fixture of
    /// the safety stage's tests and of integrators' own.
    pub fn homed(t: f64, x1: f64, x2: f64, x_m: f64) -> Self {
        Measured {
            t,
            x1,
            x2,
            x_m,
            status: DeviceStatus {
                homed: true,
                enabled: true,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    /// Whether every numeric field is finite.
    pub fn is_finite(&self) -> bool {
        self.t.is_finite() && self.x1.is_finite() && self.x2.is_finite() && self.x_m.is_finite()
    }
    /// Equilibrium x_e = (x1 + x2)/2 (Malosio §II-B). Unit: \[m\].
    pub fn x_e(&self) -> f64 {
        0.5 * (self.x1 + self.x2)
    }
    /// Pretension l_q = x2 − x1. Unit: \[m\].
    pub fn l_q(&self) -> f64 {
        self.x2 - self.x1
    }
    /// Handle deflection d_q = x_m − x_e. Unit: \[m\].
    pub fn d_q(&self) -> f64 {
        self.x_m - self.x_e()
    }
}

/// Device status flags, as reported in the state stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeviceStatus {
    /// Homing completed since power-up.
    pub homed: bool,
    /// Motors enabled (servoing to the targets).
    pub enabled: bool,
    /// The firmware has latched a fault.
    pub fault: bool,
    /// The e-stop is active.
    pub estop: bool,
    /// The firmware's own fault code (0 = none).
    pub fault_code: u16,
}

/// Motor targets for the two carriages.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// Carriage 1 (V1) target position. Unit: \[m\].
    pub x1: f64,
    /// Carriage 2 (V2) target position. Unit: \[m\].
    pub x2: f64,
    /// Whether the motors should be enabled.
    pub enable: bool,
}

impl Command {
    /// Whether both targets are finite.
    pub fn is_finite(&self) -> bool {
        self.x1.is_finite() && self.x2.is_finite()
    }
    /// Hold the measured carriage positions, motors disabled.
    pub fn hold(m: &Measured) -> Self {
        Self {
            x1: m.x1,
            x2: m.x2,
            enable: false,
        }
    }
}

/// Exercise modes (Nelson et al. 2020, §5), interpreted along LINarm's axis (see the module docs):
/// the one `Mode` of the project, `rehab_core::Mode`.
pub use rehab_core::Mode;

/// What the exercise asks of the controller at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Exercise mode.
    pub mode: Mode,
    /// Reference position of the exercise (e.g. the minimum-jerk profile) now. Unit: \[m\].
    pub x_ref: f64,
    /// Start of the current movement: the resistive mode's anchor. Unit: \[m\].
    pub x_anchor: f64,
    /// Desired stiffness k_d (ignored in passive mode). Unit: \[N/m\].
    pub k_d: f64,
    /// Corrective mode's corridor half-width w. Unit: \[m\].
    pub corridor: f64,
}

impl Setpoint {
    /// Hold position `x` with stiffness `k_d` (assistive mode with a still reference).
    pub fn hold(x: f64, k_d: f64) -> Self {
        Self {
            mode: Mode::Assistive,
            x_ref: x,
            x_anchor: x,
            k_d,
            corridor: 0.0,
        }
    }
}

/// Everything the controller computed at its last tick (for the safety stage and the log).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Telemetry {
    /// Mode used.
    pub mode: Mode,
    /// Estimated external force on the handle f_m (Fig. 10). Unit: \[N\].
    pub force: f64,
    /// Filtered handle velocity. Unit: \[m/s\].
    pub velocity: f64,
    /// Filtered handle position. Unit: \[m\].
    pub position: f64,
    /// Measured handle deflection d_q. Unit: \[m\].
    pub d_q: f64,
    /// Measured pretension l_q. Unit: \[m\].
    pub l_q: f64,
    /// Stiffness requested by the exercise. Unit: \[N/m\].
    pub k_requested: f64,
    /// Stiffness rendered (after clamping), k_d of eq 7. Unit: \[N/m\].
    pub k_d: f64,
    /// Mechanical stiffness targeted through the pretension, k_q. Unit: \[N/m\].
    pub k_q: f64,
    /// Mechanical stiffness at the measured pretension, k_q,d(d_q, l_q). Unit: \[N/m\].
    pub k_q_measured: f64,
    /// Virtual series stiffness k_c (eq 7; 0 = pure damper). Unit: \[N/m\].
    pub k_c: f64,
    /// Virtual spring anchor x_d. Unit: \[m\].
    pub x_d: f64,
    /// Commanded equilibrium x_e = x_d + x_c. Unit: \[m\].
    pub x_e: f64,
    /// The stiffness request exceeded what the device can render and was clamped.
    pub stiffness_clamped: bool,
    /// The equilibrium request was beyond the carriages' reach and was clamped.
    pub reach_clamped: bool,
}
