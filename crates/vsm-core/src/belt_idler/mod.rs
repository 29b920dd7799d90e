//! The belt–idler–beam variable-stiffness mechanism of Nelson, Nouaille & Poisson (2020), §6,
//! eqs (24)–(39), with Howell's PRBM, the exact elastica, and the joint torque–deflection map.
//!
//! Frame (paper Fig. 5): input pulley centre at (−c, 0), output pulley at (+c, 0);
//! the idler centre P lies on the ellipse with foci (±c, 0), semi-minor axis b_e = L_b sin φ (eq. 24)
//! and semi-major axis a_e = √(c² + b_e²) (eq. 25), x²/a_e² + y²/b_e² = 1 (eq. 29). The beam base sits
//! on the lead-screw carriage at (dl, 0) and the undeflected beam points at angle φ from +x, so at
//! dl = −L_b cos φ ([`BeltIdlerVsm::neutral_dl`]) the undeflected tip is the top of the ellipse and the
//! beam carries no preload. Θ is the PRB angle, counter-clockwise positive (negative when the beam is
//!
//! One file per concept: this file holds the mechanism (parameters, ellipse, the geometry every
//! solve shares); `prbm_state.rs` the PRBM equilibrium (the γ ↔ n fixed point, eqs 26–39);
//! `exact.rs` the same equilibrium with the exact elastica; `joint.rs` the joint torque τ(Δ) and
//! stiffness dτ/dΔ of one idler span, and [`Equilibrium`], one solve serving all three.

mod exact;
mod joint;
mod prbm_state;

pub use exact::{ExactState, PrbmError};
pub use joint::{Equilibrium, JointStiffness, JointStiffnessRange};
pub use prbm_state::VsmState;

use crate::error::{finite, positive, VsmError};
use crate::prbm::howell_load_ratio;
use core::f64::consts::PI;

/// The belt–idler–beam VSM (Nelson et al. 2020, §6). Lengths in \[m\], EI in \[N·m²\] (the paper's
/// examples are unitless: any consistent unit system works).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeltIdlerVsm {
    /// Half spacing of the pulley centres c (focal distance of the ellipse). Unit: \[m\].
    c: f64,
    /// Beam length L_b. Unit: \[m\].
    l_b: f64,
    /// Undeflected beam angle φ from +x. Unit: \[rad\].
    phi: f64,
    /// Flexural rigidity EI of the beam. Unit: \[N·m²\].
    ei: f64,
    /// Pulley radius r. Unit: \[m\].
    pulley_radius: f64,
    /// Ellipse semi-minor axis b_e = L_b sin φ (eq. 24). Unit: \[m\].
    b_e: f64,
    /// Ellipse semi-major axis a_e = √(c² + b_e²) (eq. 25). Unit: \[m\].
    a_e: f64,
    /// sin φ, cos φ (cached).
    sc_phi: (f64, f64),
}

/// Iteration limit of the γ ↔ n and φ_F fixed points.
const MAX_FP_ITER: u32 = 100;
/// Fixed-point tolerance on γ and on φ_F.
const FP_TOL: f64 = 1e-12;
/// Scan step for the nearest circle–ellipse intersection.
const SCAN_STEP: f64 = 0.02;

/// Geometry of one solve: the carriage position and the (possibly shrunk) ellipse.
#[derive(Debug, Clone, Copy)]
struct Setup {
    dl: f64,
    a: f64,
    b2: f64,
}

/// Derived quantities at a converged point, shared by the state and its derivative.
#[derive(Debug, Clone, Copy)]
struct Point {
    theta: f64,
    gamma: f64,
    x: f64,
    y: f64,
    phi_l: f64,
    phi_r: f64,
    phi_f: f64,
    n: f64,
}

impl BeltIdlerVsm {
    /// A VSM with pulley half-spacing `c` \[m\], beam length `l_b` \[m\], undeflected beam angle `phi`
    /// \[rad\] ∈ (0, π), flexural rigidity `ei` \[N·m²\] and pulley radius `pulley_radius` \[m\].
    ///
    /// # Errors
    /// Non-finite or non-positive lengths/rigidity, φ outside (0, π).
    pub fn new(c: f64, l_b: f64, phi: f64, ei: f64, pulley_radius: f64) -> Result<Self, VsmError> {
        positive("c", c)?;
        positive("l_b", l_b)?;
        positive("ei", ei)?;
        positive("pulley_radius", pulley_radius)?;
        finite("phi", phi)?;
        if !(phi > 0.0 && phi < PI) {
            return Err(VsmError::OutOfRange {
                name: "phi",
                value: phi,
                min: 0.0,
                max: PI,
            });
        }
        Ok(Self::new_unvalidated(c, l_b, phi, ei, pulley_radius))
    }

    /// A VSM from parameters already known to be valid (the named presets).
    pub(crate) fn new_unvalidated(c: f64, l_b: f64, phi: f64, ei: f64, pulley_radius: f64) -> Self {
        let b_e = l_b * phi.sin();
        Self {
            c,
            l_b,
            phi,
            ei,
            pulley_radius,
            b_e,
            a_e: c.hypot(b_e),
            sc_phi: phi.sin_cos(),
        }
    }

    /// Half spacing of the pulleys c. Unit: \[m\].
    #[must_use]
    pub fn c(&self) -> f64 {
        self.c
    }

    /// Beam length L_b. Unit: \[m\].
    #[must_use]
    pub fn l_b(&self) -> f64 {
        self.l_b
    }

    /// Undeflected beam angle φ. Unit: \[rad\].
    #[must_use]
    pub fn phi(&self) -> f64 {
        self.phi
    }

    /// Flexural rigidity EI. Unit: \[N·m²\].
    #[must_use]
    pub fn ei(&self) -> f64 {
        self.ei
    }

    /// Pulley radius r. Unit: \[m\].
    #[must_use]
    pub fn pulley_radius(&self) -> f64 {
        self.pulley_radius
    }

    /// Ellipse semi-axes (a_e, b_e) (eqs 24–25). Unit: \[m\].
    #[must_use]
    pub fn ellipse(&self) -> (f64, f64) {
        (self.a_e, self.b_e)
    }

    /// The carriage position with no beam preload, dl = −L_b cos φ. Unit: \[m\].
    #[must_use]
    pub fn neutral_dl(&self) -> f64 {
        -self.l_b * self.phi.cos()
    }

    fn setup(&self, dl: f64, delta: f64) -> Result<Setup, VsmError> {
        finite("dl", dl)?;
        finite("delta", delta)?;
        // A relative rotation Δ shortens the idler-side belt path by rΔ: 2a → 2a − rΔ.
        let a = self.a_e - 0.5 * self.pulley_radius * delta;
        if a <= self.c {
            let d_max = 2.0 * (self.a_e - self.c) / self.pulley_radius;
            return Err(VsmError::OutOfRange {
                name: "delta",
                value: delta,
                min: f64::NEG_INFINITY,
                max: d_max,
            });
        }
        Ok(Setup {
            dl,
            a,
            b2: (a - self.c) * (a + self.c),
        })
    }

    fn no_intersection(&self, dl: f64) -> VsmError {
        VsmError::NoIntersection {
            dl,
            a_e: self.a_e,
            b_e: self.b_e,
            dl_min: -(self.a_e + self.l_b),
            dl_max: self.a_e + self.l_b,
        }
    }

    /// Idler on the PRB circle at angle Θ for γ (eqs 26–27, 30–31).
    #[inline]
    fn prb_point(&self, s: &Setup, theta: f64, g: f64) -> (f64, f64) {
        let (sp, cp) = self.sc_phi;
        let (sq, cq) = (self.phi + theta).sin_cos();
        (
            s.dl + (1.0 - g) * self.l_b * cp + g * self.l_b * cq,
            (1.0 - g) * self.l_b * sp + g * self.l_b * sq,
        )
    }

    /// H(Θ) = h(P(Θ, γ)) and dH/dΘ.
    #[inline]
    fn h_and_slope(&self, s: &Setup, theta: f64, g: f64) -> (f64, f64) {
        let (sp, cp) = self.sc_phi;
        let (sq, cq) = (self.phi + theta).sin_cos();
        let r = g * self.l_b;
        let x = s.dl + (self.l_b - r) * cp + r * cq;
        let y = (self.l_b - r) * sp + r * sq;
        let (ia2, ib2) = (1.0 / (s.a * s.a), 1.0 / s.b2);
        (
            x * x * ia2 + y * y * ib2 - 1.0,
            2.0 * r * (-x * ia2 * sq + y * ib2 * cq),
        )
    }

    #[inline]
    fn h(s: &Setup, x: f64, y: f64) -> f64 {
        x * x / (s.a * s.a) + y * y / s.b2 - 1.0
    }

    /// Belt angles and Howell's n at the idler point (eqs 32–35 with atan2).
    fn belt_at(&self, x: f64, y: f64) -> (f64, f64, f64, f64) {
        let phi_l = y.atan2(x + self.c);
        let phi_r = y.atan2(x - self.c);
        let phi_f = 0.5 * (phi_l + phi_r) + PI;
        let (n, _) = howell_load_ratio(phi_f.cos(), phi_f.sin(), self.phi);
        (phi_l, phi_r, phi_f, n)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_4;
    use proptest::prelude::*;

    pub(crate) fn fig8() -> BeltIdlerVsm {
        BeltIdlerVsm::new(10.0, 2.0, FRAC_PI_4, 3.0, 1.0).unwrap()
    }

    #[test]
    fn out_of_reach_carriage_is_an_error() {
        let v = fig8();
        assert!(matches!(
            v.state(100.0),
            Err(VsmError::NoIntersection { .. })
        ));
        assert!(matches!(v.state(f64::NAN), Err(VsmError::NonFinite { .. })));
        assert!(BeltIdlerVsm::new(10.0, -2.0, 0.5, 3.0, 1.0).is_err());
        assert!(BeltIdlerVsm::new(10.0, 2.0, 0.0, 3.0, 1.0).is_err());
        assert!(v.joint_torque(0.0, 1e3).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn arbitrary_input_never_panics(
            c in any::<f64>(), l_b in any::<f64>(), phi in any::<f64>(), ei in any::<f64>(),
            dl in any::<f64>(), delta in any::<f64>(), k in any::<f64>(),
        ) {
            let v = fig8();
            let _ = v.state(dl);
            let _ = v.joint_torque(dl, delta);
            let _ = v.dl_for_joint_stiffness(k, dl, delta);
            let _ = v.joint_stiffness_range(dl, delta, 3);
            let _ = v.joint_torque_exact(dl, delta);
            if let Ok(w) = BeltIdlerVsm::new(c, l_b, phi, ei, 1.0) {
                let _ = w.state(dl);
                let _ = w.state_exact(dl);
                let _ = w.joint_stiffness_exact(dl);
            }
        }

        #[test]
        fn reasonable_geometry_never_panics(
            l_b in 0.5..6.0f64, phi in 0.01..3.1f64, dl in -20.0..20.0f64,
        ) {
            let v = BeltIdlerVsm::new(10.0, l_b, phi, 3.0, 1.0).unwrap();
            if let Ok(s) = v.state(dl) {
                prop_assert!(s.theta.is_finite());
            }
            let _ = v.state_exact(dl);
            let _ = v.joint_stiffness(dl);
        }
    }
}
