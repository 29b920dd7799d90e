//! The safety stage: pure limit checks and clamps, and a supervisor that latches faults.
//!
//! Pattern (`linarm-link.md`, IEC 80601-2-78 / ISO 13482 style risk controls; libfranka's
//! `control_loop.cpp`): every tick the loop passes the controller's proposed command through
//! [`Safety::step`]. The measured state is checked (finite, position limits over the 600 mm stroke,
//! coil spring length ≤ l_s,max, force and speed limits, device fault and e-stop, homing before motion),
//! the command is checked (finite) and clamped (position limits, pretension range, rate limit).
//! While enabled, a plausibility check catches a frozen handle encoder on the host
//! ([`check_handle_moves`], tracked by [`HandleWatch`]): the handle count unchanged while the
//! spring's estimated force on the handle changed more than the stiffest plausible hold allows (the
//! firmware only catches it at the next index crossing, if the handle crosses the index at all).
//! Any trip yields the safe command (hold the measured carriage positions, motors disabled), a latched
//! [`Fault`], and the supervisor stays [`SafetyState::Faulted`] until an explicit
//! [`Safety::clear_and_enable`]: never an automatic resume. A watchdog on the state stream
//! ([`Safety::watch_state_age`]) trips when the device stops talking.
//!
//! Every check is also a free pure function, tested inside, at and beyond its bound; a bound equal to
//! the limit passes (limits are inclusive).

pub use super::fault::{Fault, Quantity};
pub use super::types::coil_length;
use super::types::{Command, DeviceStatus, Measured, Telemetry};

/// Safety limits. Every field is data with a unit; `None` means "no limit".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Lowest handle position (rail frame of `docs/protocol.md`: the 600 mm stroke is [0.1, 0.7] m). Unit: \[m\].
    pub handle_min: Option<f64>,
    /// Highest handle position. Unit: \[m\].
    pub handle_max: Option<f64>,
    /// Lowest carriage position, measured or commanded. Unit: \[m\].
    pub carriage_min: Option<f64>,
    /// Highest carriage position, measured or commanded. Unit: \[m\].
    pub carriage_max: Option<f64>,
    /// Largest commanded pretension l_q = x2 − x1 (the lowest is 0). Unit: \[m\].
    pub max_pretension: Option<f64>,
    /// Hinge half distance b of the coil springs, to compute their length (Malosio Fig. 4). Unit: \[m\].
    pub hinge_half_distance: f64,
    /// Largest coil spring length, l_s,max = 150.4 mm on the prototype. Unit: \[m\].
    pub max_coil_length: Option<f64>,
    /// Largest estimated handle force magnitude. Unit: \[N\].
    pub max_force: Option<f64>,
    /// Largest filtered handle speed. Unit: \[m/s\].
    pub max_handle_speed: Option<f64>,
    /// Largest rate of change of each carriage target, in real elapsed time between two commands.
    /// Unit: \[m/s\].
    pub max_target_rate: Option<f64>,
    /// Largest change of a carriage target from one command to the next, however long the tick
    /// (a host stall): after a stall the target ramps, it never jumps. Unit: \[m\].
    pub max_target_step: Option<f64>,
    /// Consecutive `StaleState`/`OutOfRange` refusals of targets that end the session
    /// ([`Fault::Nacked`]); any other refusal while enabled ends it at once.
    pub max_consecutive_nacks: Option<u32>,
    /// Largest number of device frames lost in one sequence gap before the session stops
    /// ([`Fault::SeqGap`]).
    pub max_seq_gap: Option<u32>,
    /// Largest amount by which device time may advance beyond the host time elapsed between two
    /// states ([`Fault::DeviceTime`]; device time must also strictly increase). Unit: \[s\].
    pub max_device_time_skew: Option<f64>,
    /// Largest age of the newest state before the watchdog trips. Unit: \[s\].
    pub state_timeout: Option<f64>,
    /// Refuse motion until the device reports it is homed.
    pub require_homing: bool,
    /// Largest distance between a closed end-stroke switch and the position where it sits (a
    /// closed switch far from it is stuck or miswired). Unit: \[m\].
    pub switch_tolerance: Option<f64>,
    /// Handle encoder resolution (one count: 0.95 mm on the prototype). Unit: \[m\].
    pub handle_resolution: f64,
    /// The stiffest hold of the handle by the patient's arm the frozen-handle check allows for
    /// ([`check_handle_moves`], [`frozen_handle_force`]); `None` disables the check. Unit: \[N/m\].
    pub max_hold_stiffness: Option<f64>,
    /// Force the spring must build up before a held handle is expected to move at all (static
    /// friction of the handle slide, both directions), for the frozen-handle check. Unit: \[N\].
    pub hold_force_margin: f64,
    /// How long the handle count must stay unchanged before the frozen-handle check judges it: a
    /// handle turning round (velocity through zero) stands within one count for tens of ms while
    /// its inertia and the arm's damping, not its stiffness, take up the changing spring force.
    /// Unit: \[s\].
    pub min_still_time: f64,
}

impl Limits {
    /// The LINarm prototype (Malosio §IV) in the rail frame: 600 mm handle stroke centred on the
    /// 800 mm rail, l_s,max = 150.4 mm,
    /// b = 44.4 mm, gearmotor-limited carriages (80 RPM × 180 mm ≈ 0.24 m/s), a 50 N force limit,
    /// 1 m/s handle speed, and a state watchdog of 2.5 periods of a 1 kHz stream (it trips when the
    /// newest state is 3 periods old: the third missing state).
    ///
    /// The frozen-handle check assumes a hold no stiffer than 5 kN/m: the end-point stiffness of a
    /// human arm is of the order of 10² – 10³ N/m even co-contracted (Mussa-Ivaldi, Hogan & Bizzi
    /// 1985; Gomi & Osu 1998), so 5 kN/m leaves a wide margin; a rig that clamps the handle harder
    /// must raise it or switch the check off. The force margin is 2 N: the handle's 0.3 N Coulomb
    /// friction both ways, plus the force estimate's own quantisation swing (half a handle count
    /// either side at the stiffest spring, 0.95 mm × 0.98 N/mm ≈ 0.93 N), rounded up. The check
    /// trips when the force estimate moves by more than 0.95 mm × 5 kN/m + 2 N = 6.75 N with the
    /// handle count unchanged for at least 100 ms (a handle turning round is still for a few tens
    /// of ms; 100 ms is also the firmware's following-error time). Reaching sessions over the pty
    /// (all four modes, k_d 100–500 N/m, free hand or a 300 N/m arm) peak at 4.2 N.
    pub fn linarm_prototype() -> Self {
        let b: f64 = 0.0444;
        let l_s_max: f64 = 0.1504;
        Self {
            handle_min: Some(0.1),
            handle_max: Some(0.7),
            carriage_min: Some(0.0),
            carriage_max: Some(0.8),
            max_pretension: Some(2.0 * libm::sqrt(l_s_max * l_s_max - b * b)),
            hinge_half_distance: b,
            max_coil_length: Some(l_s_max),
            max_force: Some(50.0),
            max_handle_speed: Some(1.0),
            max_target_rate: Some(0.3),
            max_target_step: Some(1e-3),
            max_consecutive_nacks: Some(20),
            max_seq_gap: Some(50),
            max_device_time_skew: Some(0.05),
            state_timeout: Some(2.5e-3),
            require_homing: true,
            switch_tolerance: Some(0.005),
            handle_resolution: linarm_proto::units::HANDLE_M_PER_COUNT,
            max_hold_stiffness: Some(5000.0),
            hold_force_margin: 2.0,
            min_still_time: 0.1,
        }
    }

    /// The same, with the spring geometry (b, l_s,max and the largest pretension 2√(l_s,max² − b²))
    /// taken from `spring` (e.g. a calibrated model).
    pub fn with_spring(mut self, spring: &impl super::controller::SpringModel) -> Self {
        let b = spring.hinge_half_distance();
        let l_s_max = spring.max_coil_length();
        self.hinge_half_distance = b;
        self.max_coil_length = Some(l_s_max);
        self.max_pretension = Some(2.0 * libm::sqrt((l_s_max * l_s_max - b * b).max(0.0)));
        self
    }

    /// The same, with the watchdog set to `periods` state periods of `period` \[s\].
    pub fn with_state_period(mut self, period: f64, periods: f64) -> Self {
        self.state_timeout = Some(period * periods);
        self
    }
}

/// Every measured numeric field is finite.
pub fn check_finite_state(m: &Measured) -> Result<(), Fault> {
    let fields = [
        (Quantity::Time, m.t),
        (Quantity::Carriage1, m.x1),
        (Quantity::Carriage2, m.x2),
        (Quantity::Handle, m.x_m),
    ];
    for (quantity, v) in fields {
        if !v.is_finite() {
            return Err(Fault::NonFinite { quantity });
        }
    }
    Ok(())
}

/// Both command targets are finite.
pub fn check_finite_command(c: &Command) -> Result<(), Fault> {
    if !c.x1.is_finite() {
        return Err(Fault::NonFinite {
            quantity: Quantity::Target1,
        });
    }
    if !c.x2.is_finite() {
        return Err(Fault::NonFinite {
            quantity: Quantity::Target2,
        });
    }
    Ok(())
}

/// `value` \[m\] inside the inclusive range [min, max] (`None` = unbounded on that side).
pub fn check_position(
    quantity: Quantity,
    value: f64,
    min: Option<f64>,
    max: Option<f64>,
) -> Result<(), Fault> {
    let below = min.is_some_and(|lo| value < lo);
    let above = max.is_some_and(|hi| value > hi);
    if below || above || !value.is_finite() {
        Err(Fault::PositionLimit {
            quantity,
            value,
            min,
            max,
        })
    } else {
        Ok(())
    }
}

/// The handle and both carriages inside their limits.
pub fn check_positions(m: &Measured, limits: &Limits) -> Result<(), Fault> {
    check_position(
        Quantity::Handle,
        m.x_m,
        limits.handle_min,
        limits.handle_max,
    )?;
    check_position(
        Quantity::Carriage1,
        m.x1,
        limits.carriage_min,
        limits.carriage_max,
    )?;
    check_position(
        Quantity::Carriage2,
        m.x2,
        limits.carriage_min,
        limits.carriage_max,
    )
}

/// The most extended coil spring, √((l_q/2 + |d_q|)² + b²), at most `max` \[m\].
pub fn check_spring_elongation(d_q: f64, l_q: f64, b: f64, max: Option<f64>) -> Result<(), Fault> {
    let Some(max) = max else { return Ok(()) };
    let length = coil_length(d_q, l_q, b);
    if length > max || !length.is_finite() {
        Err(Fault::SpringElongation { length, max })
    } else {
        Ok(())
    }
}

/// |force| at most `max` \[N\].
pub fn check_force(force: f64, max: Option<f64>) -> Result<(), Fault> {
    match max {
        Some(max) if force.abs() > max || !force.is_finite() => {
            Err(Fault::ForceLimit { force, max })
        }
        _ => Ok(()),
    }
}

/// |speed| at most `max` \[m/s\].
pub fn check_speed(speed: f64, max: Option<f64>) -> Result<(), Fault> {
    match max {
        Some(max) if speed.abs() > max || !speed.is_finite() => {
            Err(Fault::SpeedLimit { speed, max })
        }
        _ => Ok(()),
    }
}

/// Indices of the switches in [`Measured::switches`] (the protocol's bit order).
pub mod switch {
    /// Carriage 1 home (x1 at the rail's left end).
    pub const V1_HOME: usize = 0;
    /// Carriage 2 home (x2 at the rail's right end).
    pub const V2_HOME: usize = 1;
    /// Handle at the left end of its stroke.
    pub const HANDLE_MIN: usize = 2;
    /// Handle at the right end of its stroke.
    pub const HANDLE_MAX: usize = 3;
    /// Handle encoder index (rail centre).
    pub const HANDLE_INDEX: usize = 4;
    /// A coil spring at its end stroke.
    pub const SPRING_END: usize = 5;
}

/// Each closed end-stroke switch agrees with the encoders within `limits.switch_tolerance`:
/// carriage home switches at `carriage_min`/`carriage_max`, handle switches at
/// `handle_min`/`handle_max`, the spring end switch at `max_coil_length`. (The index switch is
/// left to the firmware, which resets the handle count on it.)
pub fn check_switches(m: &Measured, limits: &Limits) -> Result<(), Fault> {
    let Some(tol) = limits.switch_tolerance else {
        return Ok(());
    };
    let closed = |i: usize| m.switches.get(i).copied().unwrap_or(false);
    let checks = [
        (switch::V1_HOME, m.x1, limits.carriage_min),
        (switch::V2_HOME, m.x2, limits.carriage_max),
        (switch::HANDLE_MIN, m.x_m, limits.handle_min),
        (switch::HANDLE_MAX, m.x_m, limits.handle_max),
        (
            switch::SPRING_END,
            coil_length(m.d_q(), m.l_q(), limits.hinge_half_distance),
            limits.max_coil_length,
        ),
    ];
    for (i, position, expected) in checks {
        if let Some(expected) = expected {
            let off = (position - expected).abs();
            if closed(i) && (off > tol || off.is_nan()) {
                return Err(Fault::SwitchInconsistent {
                    switch: i,
                    position,
                    expected,
                    tolerance: tol,
                });
            }
        }
    }
    Ok(())
}

/// The largest change of the spring's force on the handle \[N\] that a handle held still by the
/// patient can take without its encoder changing by one count: `resolution` · `max_hold_stiffness`
/// \+ `force_margin`.
///
/// Model (static): the patient's arm holds the handle with stiffness at most k_p
/// (`max_hold_stiffness` \[N/m\]) about where the hand is, against `force_margin` \[N\] of static
/// friction. A change ΔF of the spring's force on the handle (the carriages moving the equilibrium
/// x_e, or the pretension l_q) moves the handle by at least (|ΔF| − F_margin)/k_p; a move of one
/// `resolution` \[m\] always changes a rounded encoder count, so the count must change once
/// |ΔF| > resolution · k_p + F_margin. A frozen handle encoder shows the opposite: the force
/// estimate, computed from the frozen reading and the moving carriages, changes while the count
/// does not.
pub fn frozen_handle_force(resolution: f64, max_hold_stiffness: f64, force_margin: f64) -> f64 {
    resolution.abs() * max_hold_stiffness.max(0.0) + force_margin.max(0.0)
}

/// The frozen handle encoder check: `force_change` \[N\] (how far the estimated handle force has
/// moved since the handle count last changed, `still_for` \[s\] ago) at most [`frozen_handle_force`]
/// of `limits.handle_resolution`, `limits.max_hold_stiffness` (`None` = no check) and
/// `limits.hold_force_margin`, once the handle has been still for `limits.min_still_time`.
/// Both bounds are inclusive (still exactly `min_still_time` is judged; a change exactly at the
/// limit passes).
pub fn check_handle_moves(force_change: f64, still_for: f64, limits: &Limits) -> Result<(), Fault> {
    let Some(k_p) = limits.max_hold_stiffness else {
        return Ok(());
    };
    if still_for < limits.min_still_time {
        return Ok(());
    }
    let max_force_change =
        frozen_handle_force(limits.handle_resolution, k_p, limits.hold_force_margin);
    if force_change.abs() > max_force_change || force_change.is_nan() {
        Err(Fault::HandleEncoderFrozen {
            force_change,
            max_force_change,
        })
    } else {
        Ok(())
    }
}

/// Tracks how far the estimated handle force has moved since the handle encoder last changed (the
/// input of [`check_handle_moves`]). A change of at least half a count, or a closed handle
/// end-stroke switch (the handle is against its stop and cannot move), restarts it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HandleWatch {
    /// (handle position, force, device time) when the count last changed.
    reference: Option<(f64, f64, f64)>,
    change: f64,
    still_for: f64,
}

impl HandleWatch {
    /// Feed one state and the force estimate `force` \[N\] computed from it; returns the largest
    /// |force − force when the handle count last changed| \[N\] and how long ago that was \[s\]
    /// (on the device's clock, `m.t`).
    pub fn update(&mut self, m: &Measured, force: f64, resolution: f64) -> (f64, f64) {
        let at_stop = m.switches.get(switch::HANDLE_MIN).copied().unwrap_or(false)
            || m.switches.get(switch::HANDLE_MAX).copied().unwrap_or(false);
        match self.reference {
            Some((x_m, _, _)) if !at_stop && (m.x_m - x_m).abs() < 0.5 * resolution.abs() => {}
            _ => {
                self.reference = Some((m.x_m, force, m.t));
                self.change = 0.0;
            }
        }
        if let Some((_, f0, t0)) = self.reference {
            let d = (force - f0).abs();
            // NaN propagates (a non-finite force is the finite check's business, but never hidden).
            self.change = if d.is_nan() { d } else { self.change.max(d) };
            // Device time wraps after 71.6 min: a negative span restarts the count.
            self.still_for = m.t - t0;
            if self.still_for < 0.0 {
                self.reference = Some((m.x_m, force, m.t));
                self.change = 0.0;
                self.still_for = 0.0;
            }
        }
        (self.change, self.still_for)
    }
    /// How long the handle count has been unchanged. Unit: \[s\].
    pub fn still_for(&self) -> f64 {
        self.still_for
    }
    /// The force change so far. Unit: \[N\].
    pub fn force_change(&self) -> f64 {
        self.change
    }
    /// Forget the history (after a disable or a trip).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

/// Motion (`enable`) only once the device is homed, when homing is required.
pub fn check_homed(status: &DeviceStatus, enable: bool, required: bool) -> Result<(), Fault> {
    if required && enable && !status.homed {
        Err(Fault::NotHomed)
    } else {
        Ok(())
    }
}

/// The device's own fault and e-stop flags.
pub fn check_device_status(status: &DeviceStatus) -> Result<(), Fault> {
    if status.estop {
        Err(Fault::EStop)
    } else if status.fault {
        Err(Fault::DeviceFault {
            code: status.fault_code,
        })
    } else {
        Ok(())
    }
}

/// The state stream's watchdog: the newest state at most `timeout` \[s\] old.
pub fn check_state_age(age: f64, timeout: Option<f64>) -> Result<(), Fault> {
    match timeout {
        Some(timeout) if age > timeout || age.is_nan() => Err(Fault::StateTimeout { age, timeout }),
        _ => Ok(()),
    }
}

/// Clamp `value` into [min, max] (either may be absent); returns the value and whether it moved.
pub fn clamp_opt(value: f64, min: Option<f64>, max: Option<f64>) -> (f64, bool) {
    let mut v = value;
    if let Some(lo) = min {
        v = v.max(lo);
    }
    if let Some(hi) = max {
        v = v.min(hi);
    }
    (v, v != value)
}

/// Clamp both targets into the carriage limits and the pretension into [0, max_pretension],
/// keeping the equilibrium (x1 + x2)/2 where possible. Returns the command and whether it changed.
pub fn clamp_targets(c: &Command, limits: &Limits) -> (Command, bool) {
    let mut x_e = 0.5 * (c.x1 + c.x2);
    let (l_q, l_clamped) = clamp_opt(c.x2 - c.x1, Some(0.0), limits.max_pretension);
    let lo = limits.carriage_min.map(|v| v + 0.5 * l_q);
    let hi = limits.carriage_max.map(|v| v - 0.5 * l_q);
    let e_clamped = match (lo, hi) {
        (Some(lo), Some(hi)) if lo > hi => {
            x_e = 0.5 * (lo + hi);
            true
        }
        _ => {
            let (v, moved) = clamp_opt(x_e, lo, hi);
            x_e = v;
            moved
        }
    };
    if !l_clamped && !e_clamped {
        // Nothing to do: return the command bit for bit (no rounding through x_e, l_q).
        let (x1, c1) = clamp_opt(c.x1, limits.carriage_min, limits.carriage_max);
        let (x2, c2) = clamp_opt(c.x2, limits.carriage_min, limits.carriage_max);
        return (
            Command {
                x1,
                x2,
                enable: c.enable,
            },
            c1 || c2,
        );
    }
    let out = Command {
        x1: x_e - 0.5 * l_q,
        x2: x_e + 0.5 * l_q,
        enable: c.enable,
    };
    let (x1, c1) = clamp_opt(out.x1, limits.carriage_min, limits.carriage_max);
    let (x2, c2) = clamp_opt(out.x2, limits.carriage_min, limits.carriage_max);
    (
        Command {
            x1,
            x2,
            enable: c.enable,
        },
        l_clamped || e_clamped || c1 || c2,
    )
}

/// Limit each target's change from `prev` to min(`max_rate`·`dt`, `max_step`) (`max_rate`
/// \[m/s\], `dt` \[s\] the real time elapsed since `prev` was sent, `max_step` \[m\]): the rate
/// holds in absolute time, and a long tick (a host stall) never scales the step up beyond
/// `max_step`, so the target ramps after a stall instead of jumping. Returns the command and
/// whether it changed.
pub fn rate_limit(
    prev: &Command,
    c: &Command,
    max_rate: Option<f64>,
    max_step: Option<f64>,
    dt: f64,
) -> (Command, bool) {
    let by_rate = max_rate.map(|rate| (rate * dt).max(0.0));
    let step = match (by_rate, max_step) {
        (None, None) => return (*c, false),
        (Some(a), Some(b)) => a.min(b.max(0.0)),
        (Some(a), None) => a,
        (None, Some(b)) => b.max(0.0),
    };
    // A NaN dt (or rate) gives no motion at all, never an unlimited one.
    let step = if step.is_nan() { 0.0 } else { step };
    let (x1, a) = clamp_opt(c.x1, Some(prev.x1 - step), Some(prev.x1 + step));
    let (x2, b) = clamp_opt(c.x2, Some(prev.x2 - step), Some(prev.x2 + step));
    (
        Command {
            x1,
            x2,
            enable: c.enable,
        },
        a || b,
    )
}

/// The safe command: hold the measured carriage positions (or, if they are not usable, `fallback`'s
/// targets), motors disabled.
pub fn safe_command(m: Option<&Measured>, fallback: &Command) -> Command {
    match m {
        Some(m) if m.x1.is_finite() && m.x2.is_finite() => Command::hold(m),
        _ => Command {
            enable: false,
            ..*fallback
        },
    }
}

/// The supervisor's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyState {
    /// Motors off; no fault latched.
    Disabled,
    /// Motion allowed.
    Enabled,
    /// A fault is latched: motors off until [`Safety::clear_and_enable`].
    Faulted(Fault),
}

/// What [`Safety::step`] decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyOutcome {
    /// The command to send.
    pub command: Command,
    /// The fault that tripped at this step, if any.
    pub tripped: Option<Fault>,
    /// The targets were clamped to the position limits.
    pub position_clamped: bool,
    /// The targets were rate limited.
    pub rate_limited: bool,
}

/// Trip, clamp and enable counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SafetyCounters {
    /// Faults tripped.
    pub trips: u64,
    /// Steps whose targets were position clamped.
    pub position_clamps: u64,
    /// Steps whose targets were rate limited.
    pub rate_limits: u64,
}

/// The latching safety supervisor.
#[derive(Clone, Debug)]
pub struct Safety {
    limits: Limits,
    state: SafetyState,
    prev: Option<Command>,
    handle: HandleWatch,
    counters: SafetyCounters,
}

impl Safety {
    /// A supervisor with `limits`, starting disabled.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            state: SafetyState::Disabled,
            prev: None,
            handle: HandleWatch::default(),
            counters: SafetyCounters::default(),
        }
    }
    /// The limits.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// The current state.
    pub fn state(&self) -> SafetyState {
        self.state
    }
    /// The latched fault, if any.
    pub fn latched(&self) -> Option<Fault> {
        match self.state {
            SafetyState::Faulted(f) => Some(f),
            _ => None,
        }
    }
    /// Counters so far.
    pub fn counters(&self) -> SafetyCounters {
        self.counters
    }
    /// Allow motion. Refused while a fault is latched: use [`Safety::clear_and_enable`].
    pub fn enable(&mut self) -> Result<(), Fault> {
        match self.state {
            SafetyState::Faulted(f) => Err(f),
            _ => {
                if self.state != SafetyState::Enabled {
                    self.prev = None;
                    self.handle.reset();
                }
                self.state = SafetyState::Enabled;
                Ok(())
            }
        }
    }
    /// The operator's explicit re-enable: clear a latched fault and allow motion again.
    /// Returns the fault that was cleared.
    pub fn clear_and_enable(&mut self) -> Option<Fault> {
        let cleared = self.latched();
        self.state = SafetyState::Enabled;
        self.prev = None;
        self.handle.reset();
        cleared
    }
    /// Stop motion (no fault).
    pub fn disable(&mut self) {
        if self.state == SafetyState::Enabled {
            self.state = SafetyState::Disabled;
        }
    }
    /// Latch `fault` (from outside: link errors, watchdog). The first latched fault is kept.
    pub fn trip(&mut self, fault: Fault) {
        if !matches!(self.state, SafetyState::Faulted(_)) {
            self.state = SafetyState::Faulted(fault);
            self.counters.trips += 1;
        }
        self.prev = None;
        self.handle.reset();
    }
    /// The state-stream watchdog: trips (and returns the fault) if the newest state is older than
    /// the limit. `age` \[s\] is measured on the loop's clock.
    pub fn watch_state_age(&mut self, age: f64) -> Option<Fault> {
        match check_state_age(age, self.limits.state_timeout) {
            Ok(()) => None,
            Err(f) => {
                let new = !matches!(self.state, SafetyState::Faulted(_));
                self.trip(f);
                new.then_some(f)
            }
        }
    }

    /// All state checks, in order; the first failure.
    pub fn check_state(&self, m: &Measured, tel: &Telemetry, enable: bool) -> Result<(), Fault> {
        let l = &self.limits;
        check_finite_state(m)?;
        check_device_status(&m.status)?;
        check_homed(&m.status, enable, l.require_homing)?;
        check_positions(m, l)?;
        if m.status.homed {
            check_switches(m, l)?;
        }
        check_spring_elongation(m.d_q(), m.l_q(), l.hinge_half_distance, l.max_coil_length)?;
        check_force(tel.force, l.max_force)?;
        check_speed(tel.velocity, l.max_handle_speed)
    }

    /// One tick of the safety stage: check the state `m` and the controller's `tel`emetry, then
    /// check and clamp the `proposed` command. `dt` \[s\] is the tick. Not enabled, or tripped: the
    /// safe command.
    pub fn step(
        &mut self,
        m: &Measured,
        tel: &Telemetry,
        proposed: &Command,
        dt: f64,
    ) -> SafetyOutcome {
        let mut out = SafetyOutcome {
            command: safe_command(Some(m), proposed),
            tripped: None,
            position_clamped: false,
            rate_limited: false,
        };
        let enabled = self.state == SafetyState::Enabled;
        if !enabled {
            self.handle.reset();
        }
        let checked = self.check_state(m, tel, enabled).and_then(|()| {
            if enabled {
                let (change, still_for) =
                    self.handle
                        .update(m, tel.force, self.limits.handle_resolution);
                check_handle_moves(change, still_for, &self.limits)?;
            }
            check_finite_command(proposed)
        });
        if let Err(f) = checked {
            // Out-of-range states while disabled are still reported, but a disabled device that is
            // merely not homed is not a fault.
            if enabled || !matches!(f, Fault::NotHomed) {
                let new = !matches!(self.state, SafetyState::Faulted(_));
                self.trip(f);
                if new {
                    out.tripped = Some(f);
                }
            }
            return out;
        }
        if !enabled {
            self.prev = None;
            return out;
        }
        let (c, pos) = clamp_targets(proposed, &self.limits);
        let prev = self.prev.unwrap_or(Command::hold(m));
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let (c, rate) = rate_limit(
            &prev,
            &c,
            self.limits.max_target_rate,
            self.limits.max_target_step,
            dt,
        );
        // The rate limit may undo a position clamp only toward the inside; clamp again to be sure.
        let (c, pos2) = clamp_targets(&c, &self.limits);
        let c = Command { enable: true, ..c };
        self.counters.position_clamps += u64::from(pos || pos2);
        self.counters.rate_limits += u64::from(rate);
        self.prev = Some(c);
        out.command = c;
        out.position_clamped = pos || pos2;
        out.rate_limited = rate;
        out
    }

    /// Whether `c` respects the command limits (positions and pretension); for tests and audits.
    pub fn command_within_limits(&self, c: &Command) -> bool {
        let l = &self.limits;
        let tol = 1e-12;
        let pos_ok = |x: f64| {
            x.is_finite()
                && l.carriage_min.is_none_or(|lo| x >= lo - tol)
                && l.carriage_max.is_none_or(|hi| x <= hi + tol)
        };
        let lq = c.x2 - c.x1;
        pos_ok(c.x1) && pos_ok(c.x2) && lq >= -tol && l.max_pretension.is_none_or(|m| lq <= m + tol)
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    fn homed(x1: f64, x2: f64, x_m: f64) -> Measured {
        Measured::homed(0.0, x1, x2, x_m)
    }

    #[test]
    fn prototype_limits_agree_with_the_prototype_spring() {
        let a = Limits::linarm_prototype();
        let b = Limits::linarm_prototype().with_spring(&vsm_core::QuadSpring::linarm_prototype());
        assert_eq!(a.hinge_half_distance, b.hinge_half_distance);
        assert_eq!(a.max_coil_length, b.max_coil_length);
        assert!((a.max_pretension.unwrap() - b.max_pretension.unwrap()).abs() < 1e-12);
    }

    #[test]
    fn enable_refused_while_latched_until_explicit_clear() {
        let mut s = Safety::new(Limits::linarm_prototype());
        assert!(s.enable().is_ok());
        s.trip(Fault::Link);
        assert_eq!(s.enable(), Err(Fault::Link));
        assert_eq!(s.clear_and_enable(), Some(Fault::Link));
        assert_eq!(s.state(), SafetyState::Enabled);
    }

    #[test]
    fn step_with_nan_state_trips_and_disables() {
        let mut s = Safety::new(Limits::linarm_prototype());
        s.enable().unwrap();
        let m = Measured {
            x_m: f64::NAN,
            ..homed(0.2, 0.3, 0.25)
        };
        let c = Command {
            x1: 0.2,
            x2: 0.3,
            enable: true,
        };
        let out = s.step(&m, &Telemetry::default(), &c, 1e-3);
        assert_eq!(
            out.tripped,
            Some(Fault::NonFinite {
                quantity: Quantity::Handle
            })
        );
        assert!(!out.command.enable);
        assert!(matches!(s.state(), SafetyState::Faulted(_)));
        // Latched: a good state afterwards still gives the safe command.
        let out = s.step(&homed(0.2, 0.3, 0.25), &Telemetry::default(), &c, 1e-3);
        assert!(!out.command.enable);
        assert_eq!(out.tripped, None);
    }
}
