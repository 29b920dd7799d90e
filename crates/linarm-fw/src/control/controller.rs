//! The pure per-tick LINarm controller: setpoints (x_e, k_d) → motor targets (x1, x2).
//!
//! # Model (Malosio et al., §II–III)
//! The quadrangular spring's two vertices V1, V2 sit on the belt carriages at x1 < x2, the handle at
//! x_m. x_e = (x1 + x2)/2 is the equilibrium, l_q = x2 − x1 the pretension, d_q = x_m − x_e the handle's
//! deflection (eq 5–6 and the text after). The mechanical stiffness k_q = k_q,d(d_q = 0, l_q) grows with
//! the pretension l_q (Fig. 8), from 0 at l_q = 0 to ≈ 0.98 N/mm at l_q = 287 mm.
//!
//! # Force estimate (Fig. 10)
//! In quasi-static equilibrium the force the patient applies on the handle, f_m, balances the spring:
//! f_m = −f_q(d_q, l_q) (the model's `estimate_force`), plus an optional viscous friction compensation
//! b_h·v_m with a *filtered* handle velocity: differencing the 0.95 mm handle encoder at 1 kHz gives
//! 0.95 m/s per count, so v_m comes from a critically damped second-order tracking filter
//! ([`VelocityFilter`]).
//!
//! # Admittance with a virtual series spring (Fig. 11(c), eq 7)
//! A desired stiffness k_d is split into the mechanical k_q and a virtual spring k_c in series:
//! k_d = (1/k_c + 1/k_q)⁻¹ ⇒ k_c = k_d k_q / (k_q − k_d). Feasible only for k_d < k_q, so the
//! pretension is chosen as k_q = k_d / ρ (ρ = [`ControllerConfig::pretension_ratio`], default 0.5, i.e.
//! k_q = 2 k_d), floored at `k_q_min` (a spring at zero pretension cannot sense force) and capped at the
//! largest pretension `k_q_max` that leaves `max_deflection` of spring travel before l_s,max. Requests above
//! `max_ratio`·k_q_max are clamped and reported ([`Telemetry::stiffness_clamped`]).
//!
//! The virtual spring is rendered by moving the equilibrium: x_e = x_d + x_c, with
//! b_v ẋ_c = k_c (x_c* − x_c) (a spring–damper; the damper b_v = max(b_min, τ_a (k_q + k_c)) keeps
//! the discrete loop through the carriages' servo lag well damped). For a linear spring x_c* = f_m/k_c,
//! and in steady state d_q = f_m/k_q, so x_m − x_d = f_m (1/k_c + 1/k_q) = f_m/k_d: eq 7. The
//! quadrangular spring is nonlinear (Fig. 7–8: at low pretension it stiffens markedly with d_q), so
//! eq 7 is applied in secant form: 1/k_c = 1/k_d − 1/k̄_q with k̄_q = f_m/d_q the spring's average
//! stiffness (eq 4), i.e. x_c* = f_m/k_d − d_q; the rendered stiffness is then k_d whatever the
//! deflection, and the nominal k_c (at d_q = 0) sets the dynamics. With k_d = 0 (passive) the device
//! follows the patient through the damper alone: b_v ẋ_c = f_m. x_c is integrated implicitly
//! (unconditionally stable for any dt).
//!
//! # Modes on a 1-DOF device (Nelson et al. 2020, §5; Malosio et al., §III)
//! Nelson §5 defines the modes on a path: *assistive* and *resistive* stiffen along the path tangent,
//! *corrective* stiffens normal to it when the user deviates, *passive* is zero stiffness. LINarm has one
//! axis, which is the tangent; there is no normal direction. Our interpretation, along the axis:
//! * [`Mode::Passive`]: k_d = 0 (Nelson: "a passive mode (zero stiffness)"); the equilibrium is held at
//!   the anchor and the device yields to the patient through the admittance damper (transparent).
//! * [`Mode::Assistive`]: the virtual spring's anchor x_d moves along the exercise reference (the
//!   minimum-jerk profile), pulling the patient along the path with stiffness k_d.
//! * [`Mode::Resistive`]: the anchor stays at the start of the current movement, so the patient stretches
//!   a spring of stiffness k_d while moving toward the goal (a theraband along the path).
//! * [`Mode::Corrective`]: deviation from the planned motion is the error along the axis itself: zero
//!   stiffness inside a corridor of half-width w around the reference, stiffness k_d outside, pushing
//!   back to the corridor's edge (the 1-D analogue of "stiffen normal to the path").
//!
//! # Real time
//! [`Controller::update`] is pure arithmetic on the controller's own fixed-size state: no I/O, no
//! allocation, no locks. The pretension l_q for a new k_q is solved once per change of k_q and cached.

use super::error::ControlError;
use super::types::{Command, Measured, Mode, Setpoint, Telemetry};

type Result<T> = core::result::Result<T, ControlError>;

impl From<rehab_core::UnknownMode> for ControlError {
    fn from(_: rehab_core::UnknownMode) -> Self {
        ControlError::UnknownMode
    }
}

/// The spring model the controller needs, in the names of `vsm_core::QuadSpring`.
///
/// Implemented for `vsm_core::QuadSpring`; a calibrated model (the paper plans a dynamometer
/// calibration, §II footnote 1) can implement it too. All quantities SI.
pub trait SpringModel {
    /// Force of the quadrangular spring on the handle, f_q (Malosio eq 5). Inputs: d_q, l_q \[m\].
    /// Unit: \[N\], positive toward +x.
    fn force(&self, d_q: f64, l_q: f64) -> f64;
    /// Differential stiffness k_q,d = −∂f_q/∂d_q (eq 6). Unit: \[N/m\].
    fn stiffness(&self, d_q: f64, l_q: f64) -> f64;
    /// The external force on the handle that holds it at (d_q, l_q) in equilibrium (Fig. 10).
    /// Unit: \[N\], positive toward +x.
    fn estimate_force(&self, d_q: f64, l_q: f64) -> f64;
    /// The pretension l_q \[m\] at which k_q,d(0, l_q) = k_q \[N/m\], or `None` if out of range.
    fn pretension_for(&self, k_q: f64) -> Option<f64>;
    /// Half distance b between the coil springs' hinges (Malosio Fig. 4). Unit: \[m\].
    fn hinge_half_distance(&self) -> f64;
    /// Maximum coil spring length l_s,max (mechanical end strokes, Malosio §IV). Unit: \[m\].
    fn max_coil_length(&self) -> f64;
}

impl SpringModel for vsm_core::QuadSpring {
    fn force(&self, d_q: f64, l_q: f64) -> f64 {
        let (d, l) = saturate(self, d_q, l_q);
        vsm_core::QuadSpring::force(self, d, l).unwrap_or(0.0)
    }
    fn stiffness(&self, d_q: f64, l_q: f64) -> f64 {
        let (d, l) = saturate(self, d_q, l_q);
        vsm_core::QuadSpring::stiffness(self, d, l).unwrap_or(0.0)
    }
    fn estimate_force(&self, d_q: f64, l_q: f64) -> f64 {
        let (d, l) = saturate(self, d_q, l_q);
        vsm_core::QuadSpring::estimate_force(self, d, l).unwrap_or(0.0)
    }
    fn pretension_for(&self, k_q: f64) -> Option<f64> {
        self.setpoints(0.0, k_q).ok().map(|(x1, x2)| x2 - x1)
    }
    fn hinge_half_distance(&self) -> f64 {
        self.b()
    }
    fn max_coil_length(&self) -> f64 {
        self.l_s_max()
    }
}

/// Clamp (d_q, l_q) into the spring's stroke (the coil springs' mechanical end strokes hold the handle
/// there), so a state beyond l_s,max, which the safety stage trips on, still has a finite model value.
fn saturate(s: &vsm_core::QuadSpring, d_q: f64, l_q: f64) -> (f64, f64) {
    let l_t_max = s.l_t_max();
    let l = if l_q.is_finite() {
        l_q.clamp(0.0, 2.0 * l_t_max)
    } else {
        0.0
    };
    let reach = (l_t_max - 0.5 * l).max(0.0);
    let d = if d_q.is_finite() {
        d_q.clamp(-reach, reach)
    } else {
        0.0
    };
    (d, l)
}

/// Controller tuning. All fields SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// Nominal k_d/k_q (0 < ρ < 1): the pretension is set so that k_q = k_d/ρ. Unit: \[-\].
    pub pretension_ratio: f64,
    /// Largest feasible k_d/k_q (ρ ≤ ρ_max < 1); k_d above ρ_max·k_q_max is clamped. Unit: \[-\].
    pub max_ratio: f64,
    /// Lowest mechanical stiffness used (force sensing needs some pretension). Unit: \[N/m\].
    pub k_q_min: f64,
    /// Spring travel reserved for handle deflection at the largest pretension. Unit: \[m\].
    pub max_deflection: f64,
    /// Admittance time constant τ_a: b_v = τ_a (k_q + k_c). Unit: \[s\].
    pub admittance_tau: f64,
    /// Lowest admittance damping b_min (the passive mode's virtual damper). Unit: \[N·s/m\].
    pub min_damping: f64,
    /// Natural frequency of the handle velocity filter. Unit: \[Hz\].
    pub velocity_bandwidth: f64,
    /// Time constant of the first-order force-estimate filter (0 = none). Unit: \[s\].
    pub force_filter_tau: f64,
    /// Viscous handle friction compensated in the force estimate, b_h. Unit: \[N·s/m\].
    pub handle_friction: f64,
    /// Lowest carriage target. Unit: \[m\].
    pub carriage_min: f64,
    /// Highest carriage target. Unit: \[m\].
    pub carriage_max: f64,
    /// Tick used when the given dt is not finite or not positive. Unit: \[s\].
    pub nominal_dt: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            pretension_ratio: 0.5,
            max_ratio: 0.9,
            k_q_min: 150.0,
            max_deflection: 0.04,
            admittance_tau: 0.03,
            min_damping: 10.0,
            velocity_bandwidth: 5.0,
            force_filter_tau: 0.0,
            handle_friction: 0.0,
            carriage_min: 0.0,
            carriage_max: 0.8,
            nominal_dt: 1e-3,
        }
    }
}

/// Critically damped second-order tracking filter for the handle velocity.
///
/// p̈ = ω² (z − p) − 2ω ṗ, integrated semi-implicitly; ṗ is the velocity estimate. One 0.95 mm
/// encoder count moves the estimate by at most about 0.37·ω·0.95 mm/s (≈ 11 mm/s at 5 Hz) instead of
/// the 0.95 m/s of a raw 1 kHz difference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityFilter {
    omega: f64,
    p: f64,
    v: f64,
    initialised: bool,
}

impl VelocityFilter {
    /// A filter with natural frequency `bandwidth_hz` \[Hz\].
    pub fn new(bandwidth_hz: f64) -> Self {
        Self {
            omega: 2.0 * core::f64::consts::PI * bandwidth_hz.max(0.0),
            p: 0.0,
            v: 0.0,
            initialised: false,
        }
    }
    /// Feed a position sample `z` \[m\] after `dt` \[s\]; returns the velocity estimate \[m/s\].
    pub fn update(&mut self, z: f64, dt: f64) -> f64 {
        if !self.initialised {
            self.p = z;
            self.v = 0.0;
            self.initialised = true;
            return 0.0;
        }
        // Sub-step so that ω·h stays small whatever dt the loop hands us.
        let steps = (libm::ceil(dt * self.omega / 0.1) as usize).clamp(1, 64);
        let h = dt / steps as f64;
        for _ in 0..steps {
            let a = self.omega * self.omega * (z - self.p) - 2.0 * self.omega * self.v;
            self.v += a * h;
            self.p += self.v * h;
        }
        self.v
    }
    /// Filtered position \[m\].
    pub fn position(&self) -> f64 {
        self.p
    }
    /// Filtered velocity \[m/s\].
    pub fn velocity(&self) -> f64 {
        self.v
    }
    /// Forget the history.
    pub fn reset(&mut self) {
        self.initialised = false;
        self.v = 0.0;
    }
}

/// The per-tick controller. See the module docs for the control law.
#[derive(Clone, Debug)]
pub struct Controller<S: SpringModel = vsm_core::QuadSpring> {
    spring: S,
    cfg: ControllerConfig,
    l_q_min: f64,
    l_q_max: f64,
    k_q_max: f64,
    k_q_min: f64,
    setpoint: Setpoint,
    velocity: VelocityFilter,
    force_f: f64,
    force_init: bool,
    x_c: f64,
    x_e: f64,
    active: bool,
    last_mode: Mode,
    last_ref: f64,
    last_anchor: f64,
    cached_k_q: f64,
    cached_l_q: f64,
    last: Command,
    telemetry: Telemetry,
}

fn check_param(name: &'static str, value: f64, ok: bool) -> Result<()> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ControlError::Parameter { name, value })
    }
}

impl Controller<vsm_core::QuadSpring> {
    /// The LINarm prototype's spring (`QuadSpring::linarm_prototype`) with the default tuning.
    pub fn linarm_prototype() -> Result<Self> {
        Self::new(
            vsm_core::QuadSpring::linarm_prototype(),
            ControllerConfig::default(),
        )
    }
}

impl<S: SpringModel> Controller<S> {
    /// A controller for `spring` with `cfg`; validates the configuration and precomputes the
    /// pretension range.
    pub fn new(spring: S, cfg: ControllerConfig) -> Result<Self> {
        check_param(
            "pretension_ratio",
            cfg.pretension_ratio,
            cfg.pretension_ratio > 0.0 && cfg.pretension_ratio < 1.0,
        )?;
        check_param(
            "max_ratio",
            cfg.max_ratio,
            cfg.max_ratio >= cfg.pretension_ratio && cfg.max_ratio < 1.0,
        )?;
        check_param("k_q_min", cfg.k_q_min, cfg.k_q_min > 0.0)?;
        check_param(
            "max_deflection",
            cfg.max_deflection,
            cfg.max_deflection >= 0.0,
        )?;
        check_param(
            "admittance_tau",
            cfg.admittance_tau,
            cfg.admittance_tau >= 0.0,
        )?;
        check_param("min_damping", cfg.min_damping, cfg.min_damping > 0.0)?;
        check_param(
            "velocity_bandwidth",
            cfg.velocity_bandwidth,
            cfg.velocity_bandwidth > 0.0,
        )?;
        check_param(
            "force_filter_tau",
            cfg.force_filter_tau,
            cfg.force_filter_tau >= 0.0,
        )?;
        check_param(
            "handle_friction",
            cfg.handle_friction,
            cfg.handle_friction >= 0.0,
        )?;
        check_param("carriage_min", cfg.carriage_min, true)?;
        check_param(
            "carriage_max",
            cfg.carriage_max,
            cfg.carriage_max > cfg.carriage_min,
        )?;
        check_param("nominal_dt", cfg.nominal_dt, cfg.nominal_dt > 0.0)?;

        let b = spring.hinge_half_distance();
        let l_s_max = spring.max_coil_length();
        check_param("spring.max_coil_length", l_s_max, l_s_max > b && b >= 0.0)?;
        // Largest l_t the end strokes allow: √(l_s,max² − b²); keep max_deflection of it free.
        let l_t_max = libm::sqrt(l_s_max * l_s_max - b * b);
        let l_q_max = 2.0 * (l_t_max - cfg.max_deflection);
        check_param("max_deflection", cfg.max_deflection, l_q_max > 0.0)?;
        let k_q_max = spring.stiffness(0.0, l_q_max);
        check_param(
            "k_q_min",
            cfg.k_q_min,
            k_q_max.is_finite() && cfg.k_q_min < k_q_max,
        )?;
        let l_q_min = spring
            .pretension_for(cfg.k_q_min)
            .filter(|l| l.is_finite() && *l >= 0.0 && *l <= l_q_max)
            .ok_or(ControlError::Parameter {
                name: "k_q_min",
                value: cfg.k_q_min,
            })?;

        Ok(Self {
            spring,
            cfg,
            l_q_min,
            l_q_max,
            k_q_max,
            k_q_min: cfg.k_q_min,
            setpoint: Setpoint::hold(0.0, 0.0),
            velocity: VelocityFilter::new(cfg.velocity_bandwidth),
            force_f: 0.0,
            force_init: false,
            x_c: 0.0,
            x_e: 0.0,
            active: false,
            last_mode: Mode::Passive,
            last_ref: 0.0,
            last_anchor: 0.0,
            cached_k_q: cfg.k_q_min,
            cached_l_q: l_q_min,
            last: Command::default(),
            telemetry: Telemetry::default(),
        })
    }

    /// The spring model.
    pub fn spring(&self) -> &S {
        &self.spring
    }
    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }
    /// Largest mechanical stiffness used, k_q at the largest pretension. Unit: \[N/m\].
    pub fn k_q_max(&self) -> f64 {
        self.k_q_max
    }
    /// Largest renderable stiffness, ρ_max·k_q_max. Unit: \[N/m\].
    pub fn k_d_max(&self) -> f64 {
        self.cfg.max_ratio * self.k_q_max
    }
    /// Pretension range [l_q,min, l_q,max] used. Unit: \[m\].
    pub fn pretension_range(&self) -> (f64, f64) {
        (self.l_q_min, self.l_q_max)
    }
    /// Set what the exercise wants from now on (read at the next [`Controller::update`]).
    pub fn set_setpoint(&mut self, sp: Setpoint) {
        self.setpoint = sp;
    }
    /// The current setpoint.
    pub fn setpoint(&self) -> &Setpoint {
        &self.setpoint
    }
    /// What the last tick computed.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }
    /// Sets the admittance parameters (τ_a, b_min; the set-point's, protocol v3); `Err` (and
    /// nothing changed) unless τ_a ≥ 0 and b_min > 0 are finite.
    pub fn set_admittance(&mut self, tau: f64, min_damping: f64) -> Result<()> {
        check_param("admittance_tau", tau, tau >= 0.0)?;
        check_param("min_damping", min_damping, min_damping > 0.0)?;
        self.cfg.admittance_tau = tau;
        self.cfg.min_damping = min_damping;
        Ok(())
    }

    /// Forget the dynamic state (after a fault or a re-enable): the next tick starts from the
    /// measured equilibrium, so the targets do not jump.
    pub fn reset(&mut self) {
        self.active = false;
        self.velocity.reset();
        self.force_init = false;
        self.x_c = 0.0;
    }

    /// Stiffness split for a request `k_req` \[N/m\]: (k_d, k_q, k_c, clamped), eq 7.
    pub fn split_stiffness(&self, k_req: f64) -> (f64, f64, f64, bool) {
        let k_req = if k_req.is_finite() { k_req } else { 0.0 };
        let k_d_max = self.k_d_max();
        let k_d = k_req.clamp(0.0, k_d_max);
        let clamped = k_req > k_d_max || k_req < 0.0;
        let k_q = (k_d / self.cfg.pretension_ratio).clamp(self.k_q_min, self.k_q_max);
        let k_c = if k_d > 0.0 {
            k_d * k_q / (k_q - k_d)
        } else {
            0.0
        };
        (k_d, k_q, k_c, clamped)
    }

    fn pretension(&mut self, k_q: f64) -> f64 {
        if (k_q - self.cached_k_q).abs() > 1e-9 * self.k_q_max {
            let l = self
                .spring
                .pretension_for(k_q)
                .filter(|l| l.is_finite())
                // Not expected for k_q in [k_q_min, k_q_max]; fall back to the nearer end.
                .unwrap_or(if k_q >= 0.5 * (self.k_q_min + self.k_q_max) {
                    self.l_q_max
                } else {
                    self.l_q_min
                });
            self.cached_k_q = k_q;
            self.cached_l_q = l.clamp(self.l_q_min, self.l_q_max);
        }
        self.cached_l_q
    }

    /// One tick: measured state in, motor targets out. `dt` \[s\] is the time since the previous tick.
    ///
    /// Pure: no I/O, no allocation, no locks. A non-finite measurement leaves the controller's state
    /// untouched and returns the previous command (the safety stage trips on it).
    pub fn update(&mut self, m: &Measured, dt: f64) -> Command {
        if !m.is_finite() {
            return self.last;
        }
        let dt = if dt.is_finite() && dt > 0.0 {
            dt
        } else {
            self.cfg.nominal_dt
        };
        let meas_x_e = m.x_e();
        // A non-finite setpoint position holds the last valid one (the equilibrium on activation).
        let mut sp = self.setpoint;
        let fallback = if self.active { self.last_ref } else { meas_x_e };
        if !sp.x_ref.is_finite() {
            sp.x_ref = fallback;
        }
        if !sp.x_anchor.is_finite() {
            sp.x_anchor = if self.active {
                self.last_anchor
            } else {
                meas_x_e
            };
        }
        if !sp.corridor.is_finite() {
            sp.corridor = 0.0;
        }
        self.last_ref = sp.x_ref;
        self.last_anchor = sp.x_anchor;
        let l_q_meas = m.l_q();
        let d_q = m.d_q();

        if !self.active {
            self.x_e = meas_x_e;
            self.active = true;
            self.last_mode = sp.mode;
            self.x_c = meas_x_e - self.anchor(&sp, m.x_m);
        }
        let v = self.velocity.update(m.x_m, dt);
        let x_f = self.velocity.position();

        // Force estimate (Fig. 10) with filtered-velocity friction compensation.
        let raw_force = self.spring.estimate_force(d_q, l_q_meas) + self.cfg.handle_friction * v;
        let force = if self.cfg.force_filter_tau > 0.0 && self.force_init {
            let a = dt / (self.cfg.force_filter_tau + dt);
            self.force_f + a * (raw_force - self.force_f)
        } else {
            raw_force
        };
        let force = if force.is_finite() { force } else { 0.0 };
        self.force_f = force;
        self.force_init = true;

        // Mode → anchor x_d and requested stiffness.
        let k_req = match sp.mode {
            Mode::Passive => 0.0,
            _ => sp.k_d,
        };
        let x_d = self.anchor(&sp, x_f);
        if sp.mode != self.last_mode {
            // Keep the equilibrium continuous across a mode change.
            self.x_c = self.x_e - x_d;
            self.last_mode = sp.mode;
        }
        let (k_d, k_q, k_c, stiffness_clamped) = self.split_stiffness(k_req);
        let l_q = self.pretension(k_q);

        // Admittance, implicit Euler. With k_d > 0: b_v ẋ_c = k_c (x_c* − x_c), where
        // x_c* = f_m/k_d − d_q is the virtual spring's deflection that makes the total
        // x_m − x_d = f_m/k_d (eq 7 in secant form, 1/k_c = 1/k_d − 1/k̄_q with k̄_q = f_m/d_q the
        // spring's average stiffness, eq 4; for a linear spring x_c* = f_m/k_c). With k_d = 0:
        // b_v ẋ_c = f_m (a pure damper).
        let b_v = (self.cfg.admittance_tau * (k_q + k_c)).max(self.cfg.min_damping);
        let mut x_c = if k_d > 0.0 {
            let target = force / k_d - d_q;
            let a = dt * k_c / b_v;
            (self.x_c + a * target) / (1.0 + a)
        } else {
            self.x_c + dt * force / b_v
        };
        let mut x_e = x_d + x_c;

        // Reach: both carriages inside their travel.
        let lo = self.cfg.carriage_min + 0.5 * l_q;
        let hi = self.cfg.carriage_max - 0.5 * l_q;
        let mut reach_clamped = false;
        if !x_e.is_finite() {
            x_e = self.x_e;
            reach_clamped = true;
        }
        if lo <= hi {
            if x_e < lo || x_e > hi {
                x_e = x_e.clamp(lo, hi);
                reach_clamped = true;
            }
        } else {
            x_e = 0.5 * (self.cfg.carriage_min + self.cfg.carriage_max);
            reach_clamped = true;
        }
        if reach_clamped {
            // Anti-windup: the virtual spring holds what the carriages can do.
            x_c = x_e - x_d;
        }
        if !x_c.is_finite() {
            x_c = 0.0;
        }
        self.x_c = x_c;
        self.x_e = x_e;

        let cmd = Command {
            x1: x_e - 0.5 * l_q,
            x2: x_e + 0.5 * l_q,
            enable: true,
        };
        self.last = cmd;
        self.telemetry = Telemetry {
            mode: sp.mode,
            force,
            velocity: v,
            position: x_f,
            d_q,
            l_q: l_q_meas,
            k_requested: k_req,
            k_d,
            k_q,
            k_q_measured: self.spring.stiffness(d_q, l_q_meas),
            k_c,
            x_d,
            x_e,
            stiffness_clamped,
            reach_clamped,
        };
        cmd
    }

    /// Virtual spring anchor x_d for the setpoint's mode; `x_handle` is the filtered handle position.
    fn anchor(&self, sp: &Setpoint, x_handle: f64) -> f64 {
        match sp.mode {
            Mode::Passive | Mode::Resistive => sp.x_anchor,
            Mode::Assistive => sp.x_ref,
            Mode::Corrective => {
                let w = if sp.corridor.is_finite() {
                    sp.corridor.abs()
                } else {
                    0.0
                };
                let (lo, hi) = (sp.x_ref - w, sp.x_ref + w);
                if x_handle.is_finite() && lo <= hi {
                    x_handle.max(lo).min(hi)
                } else {
                    sp.x_ref
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    /// The LINarm prototype's spring, written out (k_s = 250 N/m, l_s0 = b = 44.4 mm,
    /// l_s,max = 150.4 mm), so the controller tests do not depend on another crate's numerics.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct TestSpring;
    const KS: f64 = 250.0;
    const B: f64 = 0.0444;
    fn f_t(l: f64) -> f64 {
        let ls = l.hypot(B);
        2.0 * KS * (ls - B) * l / ls
    }
    fn k_t(l: f64) -> f64 {
        let s = l * l + B * B;
        2.0 * KS * (1.0 - B * B * B / (s * s.sqrt()))
    }
    impl SpringModel for TestSpring {
        fn force(&self, d: f64, l: f64) -> f64 {
            f_t(0.5 * l - d) - f_t(0.5 * l + d)
        }
        fn stiffness(&self, d: f64, l: f64) -> f64 {
            k_t(0.5 * l - d) + k_t(0.5 * l + d)
        }
        fn estimate_force(&self, d: f64, l: f64) -> f64 {
            -self.force(d, l)
        }
        fn pretension_for(&self, k: f64) -> Option<f64> {
            let (mut lo, mut hi) = (0.0, 0.4);
            if !(k >= 0.0 && k < self.stiffness(0.0, hi)) {
                return None;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if self.stiffness(0.0, mid) < k {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            Some(0.5 * (lo + hi))
        }
        fn hinge_half_distance(&self) -> f64 {
            B
        }
        fn max_coil_length(&self) -> f64 {
            0.1504
        }
    }

    fn ctl() -> Controller<TestSpring> {
        Controller::new(TestSpring, ControllerConfig::default()).unwrap()
    }

    #[test]
    fn series_spring_split_satisfies_eq7() {
        let c = ctl();
        for k_req in [10.0, 100.0, 300.0, 450.0, 700.0] {
            let (k_d, k_q, k_c, clamped) = c.split_stiffness(k_req);
            assert!(!clamped);
            assert!(k_q > k_d);
            let back = 1.0 / (1.0 / k_c + 1.0 / k_q);
            assert!((back - k_req).abs() < 1e-9 * k_req, "{k_req} {back}");
        }
    }

    #[test]
    fn stiffness_beyond_reach_is_clamped_and_reported() {
        let c = ctl();
        let (k_d, k_q, _, clamped) = c.split_stiffness(5000.0);
        assert!(clamped);
        assert_eq!(k_q, c.k_q_max());
        assert!((k_d - 0.9 * c.k_q_max()).abs() < 1e-9);
        assert!(
            c.k_q_max() > 900.0 && c.k_q_max() < 980.0,
            "{}",
            c.k_q_max()
        );
    }

    #[test]
    fn invalid_config_is_an_error_with_the_value() {
        let cfg = ControllerConfig {
            pretension_ratio: 1.5,
            ..Default::default()
        };
        match Controller::new(TestSpring, cfg) {
            Err(ControlError::Parameter { name, value }) => {
                assert_eq!(name, "pretension_ratio");
                assert_eq!(value, 1.5);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn velocity_filter_smooths_one_count_steps() {
        let mut f = VelocityFilter::new(5.0);
        f.update(0.0, 1e-3);
        let mut peak: f64 = 0.0;
        for _ in 0..500 {
            peak = peak.max(f.update(0.95e-3, 1e-3).abs());
        }
        assert!(peak < 0.02, "{peak}");
        // A ramp at 0.1 m/s is tracked.
        let mut f = VelocityFilter::new(5.0);
        let mut v = 0.0;
        for i in 0..2000 {
            v = f.update(0.1 * i as f64 * 1e-3, 1e-3);
        }
        assert!((v - 0.1).abs() < 1e-3, "{v}");
    }

    #[test]
    fn nan_state_returns_previous_command() {
        let mut c = ctl();
        let m = Measured {
            x1: 0.2,
            x2: 0.3,
            x_m: 0.25,
            ..Default::default()
        };
        let first = c.update(&m, 1e-3);
        let bad = Measured { x_m: f64::NAN, ..m };
        assert_eq!(c.update(&bad, 1e-3), first);
    }

    #[test]
    fn quad_spring_matches_the_written_out_model() {
        let q = vsm_core::QuadSpring::linarm_prototype();
        for (d, l) in [(0.0, 0.1), (0.01, 0.2), (-0.03, 0.05), (0.02, 0.24)] {
            assert!((SpringModel::force(&q, d, l) - TestSpring.force(d, l)).abs() < 1e-9);
            assert!((SpringModel::stiffness(&q, d, l) - TestSpring.stiffness(d, l)).abs() < 1e-9);
        }
        for k in [200.0, 500.0, 900.0] {
            let a = SpringModel::pretension_for(&q, k).unwrap();
            let b = TestSpring.pretension_for(k).unwrap();
            assert!((a - b).abs() < 1e-9, "{a} {b}");
        }
        let c = Controller::linarm_prototype().unwrap();
        assert!(c.k_q_max() > 900.0);
    }

    #[test]
    fn mode_names_round_trip() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>().unwrap(), m);
            assert_eq!(Mode::from_code(m.code()), Some(m));
        }
        assert!("bogus".parse::<Mode>().is_err());
    }
}
