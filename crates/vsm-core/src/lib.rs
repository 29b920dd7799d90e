//! # vsm-core: variable-stiffness elements and their nonlinear equilibrium
//!
//! Pure models, no I/O, SI units at every public boundary (the papers' unitless examples are named
//! presets). Two families:
//!
//! ## The belt–idler–beam VSM (Nelson, Nouaille & Poisson 2020, §6, eqs 24–39)
//!
//! A belt runs from the input pulley at (−c, 0) over an idler to the output pulley at (+c, 0); the
//! inextensible belt keeps the idler centre P on the ellipse with foci (±c, 0), b_e = L_b sin φ,
//! a_e = √(c² + b_e²) (eqs 24–25, 29). The idler is the tip of a cantilever of length L_b and rigidity
//! EI whose base rides on a lead-screw carriage at (dl, 0), undeflected at angle φ from +x; at
//! dl = −L_b cos φ the beam carries no preload. [`BeltIdlerVsm::state`] solves the PRBM equilibrium
//! (Howell: pivot at (1−γ)L_b, link γL_b, spring K = γ K_Θ EI/L_b) as the fixed point of γ ↔ n to
//! |Δγ| < 1e-12; [`BeltIdlerVsm::state_exact`] solves the same equilibrium with the exact elastica
//! (elliptic integrals, [`elastica_tip_for_angle`]; RK4 shooting [`elastica_shooting`] as a
//! cross-check) and reports the PRBM's error. [`BeltIdlerVsm::joint_torque`] and
//! [`BeltIdlerVsm::joint_stiffness`] give the torque τ(Δ) = T r for a relative pulley rotation Δ (belt
//! path shortened by rΔ) and the true joint stiffness dτ/dΔ at Δ = 0, the physical quantity behind
//! the paper's K_app = M/α (eq. 39).
//!
//! **Conventions.** Angles in radians, counter-clockwise positive; the PRB angle Θ is negative when
//! the beam is pushed down. The load ratio n follows Howell: with u the undeformed beam axis (base →
//! tip), n = −(F·u)/|F·u⊥|, so n > 0 is compression ([`howell_load_ratio`]); in the paper's
//! configurations this equals its eq. (35), n = cot(φ_F − φ − π). The belt-force direction φ_F uses
//! atan2 (eqs 32–34). γ(n), K_Θ(n): Howell & Midha 1995, Howell, Midha & Norton 1996 ([`gamma`],
//! [`k_theta`]); Θmax(n) from this project's recomputation (`docs/prbm.md` §1.5, [`theta_max`]).
//!
//! ## LINarm's springs (Malosio et al., §II, eqs 1–7)
//!
//! [`TriangularSpring`]: two coil springs (k_s, l_s0) hinged at ±b, f_t = 2 k_s (l_s − l_s0) l_t/l_s.
//! [`QuadSpring`]: two triangular springs in opposition between the carriages x1 ≤ x2 and the handle
//! x_m; l_q = x2 − x1, d_q = x_m − (x1 + x2)/2, f_q = f_t(l_q/2 − d_q) − f_t(l_q/2 + d_q) on the handle,
//! k_q,d = −∂f_q/∂d_q > 0. Set-points, handle equilibrium, force estimate and its error bound from the
//! encoder resolutions, and a least-squares [`calibrate`] of (k_s, l_s0, b).
//!
//! ## `std` and `no_std`
//!
//! The `std` feature (default) holds everything above. Without it (`default-features = false`) the
//! crate is `#![no_std]`, allocation-free, and exposes LINarm's springs only — [`TriangularSpring`],
//! [`QuadSpring`] with its set-points, force estimate, equilibrium and error bounds, [`VsmError`],
//! [`SolveStatus`] — with `libm` for the float functions (the std build uses `f64`'s own, so host
//! results do not change). The firmware core `linarm-fw` builds it for `thumbv7m-none-eabi`.
//!
//! ## Errors and outcomes
//!
//! Bad input is a [`VsmError`] carrying the offending value and the limit, found before any
//! iteration. An iteration that did not converge is a [`SolveStatus`] inside the `Ok` result.
//!
//! ## Example
//!
//! ```
//! use vsm_core::{BeltIdlerVsm, QuadSpring, VsmError};
//!
//! # fn main() -> Result<(), VsmError> {
//! // Nelson et al. Fig. 8: c = 10, L_b = 2, φ = π/4, EI = 3 (unitless), pulley radius 1.
//! let vsm = BeltIdlerVsm::new(10.0, 2.0, std::f64::consts::FRAC_PI_4, 3.0, 1.0)?;
//! let s = vsm.state(3.0)?;
//! assert!(s.status.is_converged() && s.theta < 0.0);
//! assert!(s.beam_angle_ratio < 1.0 && s.screw_load_ratio < 0.35);
//! let exact = vsm.state_exact(3.0)?;
//! assert!(exact.prbm_error.tip_force < 0.06);
//! let k = vsm.joint_stiffness(3.0)?.stiffness; // dτ/dΔ \[N·m/rad\]
//! assert!(k > 0.0);
//!
//! // LINarm prototype: the stiffest set-point comes out near the paper's 0.98 N/mm.
//! let q = QuadSpring::linarm_prototype();
//! let (_, k_max) = q.stiffness_range();
//! let (x1, x2) = q.setpoints(0.30, 0.5 * k_max)?;
//! assert!((q.stiffness(0.0, x2 - x1)? - 0.5 * k_max).abs() < 1e-9);
//! assert!(matches!(q.setpoints(0.30, 2.0 * k_max), Err(VsmError::StiffnessOutOfRange { .. })));
//! # Ok(())
//! # }
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]

#[cfg(feature = "std")]
mod antagonistic;
#[cfg(feature = "std")]
mod belt_idler;
#[cfg(feature = "std")]
mod calibration;
#[cfg(feature = "std")]
mod design;
#[cfg(feature = "std")]
mod elastica;
mod error;
#[cfg(feature = "std")]
mod estimate_cell;
mod fmath;
#[cfg(feature = "std")]
mod inverse_map;
#[cfg(feature = "std")]
mod prbm;
#[cfg(feature = "std")]
mod presets;
mod quad_spring;
#[cfg(feature = "std")]
mod roots;
mod triangular;

#[cfg(feature = "std")]
pub use antagonistic::AntagonisticVsm;
#[cfg(feature = "std")]
pub use belt_idler::{
    BeltIdlerVsm, Equilibrium, ExactState, JointStiffness, JointStiffnessRange, PrbmError, VsmState,
};
#[cfg(feature = "std")]
pub use calibration::{calibrate, Calibration, CalibrationSample, Estimate};
#[cfg(feature = "std")]
pub use design::{Design, DesignEval, DesignPoint, DesignSpace, DesignSweep, MAX_DL_SAMPLES};
#[cfg(feature = "std")]
pub use elastica::{
    elastica_shooting, elastica_tip_for_angle, elastica_tip_for_load, ElasticaSolution, ElasticaTip,
};
pub use error::{SolveStatus, VsmError};
#[cfg(feature = "std")]
pub use inverse_map::{DlSolution, StiffnessMap};
#[cfg(feature = "std")]
pub use prbm::{
    gamma, gamma_slope, howell_load_ratio, k_theta, k_theta_slope, n_in_fit_range, theta_max,
};
#[cfg(feature = "std")]
pub use presets::{PaperClaims, PresetSummary, VsmPreset, VsmRow};
pub use quad_spring::{EncoderResolution, EstimateError, HandleEquilibrium, QuadEval, QuadSpring};
pub use triangular::TriangularSpring;
