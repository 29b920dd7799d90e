//! LINarm's quadrangular spring (Malosio et al., §II-B, eqs 5–6, and §IV for the prototype).
//!
//! Frame: x along the LINarm rail. The two triangular-spring vertices sit on the belt carriages at
//! V₁ = x1 and V₂ = x2 (x1 ≤ x2); the hinges of all four coil springs are on the handle m at x_m.
//! x_e = (x1 + x2)/2, l_q = x2 − x1 ≥ 0, d_q = x_m − x_e. Spring 1 spans l_t1 = l_q/2 + d_q and pulls
//! the handle towards V₁ (−x); spring 2 spans l_t2 = l_q/2 − d_q and pulls it towards V₂ (+x), so the
//! spring force on the handle is
//!
//! f_q(d_q, l_q) = f_t(l_q/2 − d_q) − f_t(l_q/2 + d_q)                 (eq. 5, signs made explicit)
//!
//! and the restoring stiffness is k_q,d = −∂f_q/∂d_q = k_t(l_t1) + k_t(l_t2) > 0 (eq. 6), the
//! set-point sensitivity k_q,l = ∂f_q/∂l_q = ½ \[k_t(l_t2) − k_t(l_t1)\].
//! An external force f_m on the handle is in equilibrium when f_m + f_q = 0, hence the force estimate
//! f_m = −f_q(d_q, l_q) from positions only (Fig. 10).

use crate::error::{finite, non_negative, positive, SolveStatus, VsmError};
use crate::fmath;
use crate::triangular::TriangularSpring;

/// The quadrangular spring s_q of LINarm: two equal triangular springs in opposition (Malosio et al.,
/// Fig. 6), with the coil springs' maximum length as the stroke limit.
///
/// Parameters are validated once in [`QuadSpring::new`]; every evaluation checks only its inputs
/// (finite, l_q ≥ 0, no coil spring beyond l_s,max) and then runs a closed form without allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadSpring {
    /// The triangular spring used on both sides.
    spring: TriangularSpring,
    /// Maximum coil spring length l_s,max. Unit: \[m\].
    l_s_max: f64,
    /// Maximum triangular spring length l_t,max = √(l_s,max² − b²). Unit: \[m\].
    l_t_max: f64,
}

/// Force and both stiffnesses of the quadrangular spring at one configuration (the controller-tick path,
/// [`QuadSpring::eval`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadEval {
    /// Spring force on the handle f_q (eq. 5). Unit: \[N\].
    pub force: f64,
    /// Restoring stiffness k_q,d = −∂f_q/∂d_q (eq. 6). Unit: \[N/m\].
    pub stiffness: f64,
    /// Set-point sensitivity k_q,l = ∂f_q/∂l_q (eq. 6). Unit: \[N/m\].
    pub stiffness_l: f64,
}

/// The handle's equilibrium under an external force ([`QuadSpring::equilibrium`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandleEquilibrium {
    /// Handle position x_m. Unit: \[m\].
    pub x_m: f64,
    /// Displacement from the unloaded equilibrium d_q = x_m − x_e. Unit: \[m\].
    pub d_q: f64,
    /// Restoring stiffness k_q,d at the equilibrium. Unit: \[N/m\].
    pub stiffness: f64,
    /// Iterations of the safeguarded Newton solve.
    pub iterations: u32,
    /// How the solve ended.
    pub status: SolveStatus,
}

/// Position resolutions of LINarm's encoders (Malosio et al., §IV and Fig. 15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EncoderResolution {
    /// Resolution of each carriage position x1, x2 (motor encoder through the belt). Unit: \[m\].
    pub motor: f64,
    /// Resolution of the handle position x_m (handle encoder). Unit: \[m\].
    pub handle: f64,
}

impl EncoderResolution {
    /// The prototype's resolutions: E_l,q = 0.02 mm on the motors, E_d,q = 0.95 mm on the handle.
    #[must_use]
    pub fn linarm_prototype() -> Self {
        Self {
            motor: 0.02e-3,
            handle: 0.95e-3,
        }
    }
}

/// Worst-case bounds of the force and stiffness estimates ([`QuadSpring::estimate_error`]): exact
/// over the quantisation cell, and the first-order (linearised) bounds beside them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateError {
    /// The force estimate f_m = −f_q. Unit: \[N\].
    pub force: f64,
    /// First-order bound Σ|∂f/∂xᵢ|Eᵢ of |error| of the force estimate. Unit: \[N\].
    pub force_bound: f64,
    /// The stiffness k_q,d. Unit: \[N/m\].
    pub stiffness: f64,
    /// First-order bound of |error| of the stiffness. Unit: \[N/m\].
    pub stiffness_bound: f64,
    /// Exact worst-case |error| of the force estimate over the whole quantisation cell
    /// (vertices and interior extremes; module `estimate_cell`). Unit: \[N\].
    pub force_bound_exact: f64,
    /// Exact worst-case |error| of k_q,d over the quantisation cell. Unit: \[N/m\].
    pub stiffness_bound_exact: f64,
}

/// Iteration limit of the handle equilibrium solve.
const MAX_EQ_ITER: u32 = 100;

impl QuadSpring {
    /// A quadrangular spring from coil springs of stiffness `k_s` \[N/m\], free length `l_s0` \[m\] and
    /// maximum length `l_s_max` \[m\], hinged at half distance `b` \[m\].
    ///
    /// # Errors
    /// Non-finite or non-positive parameters; `l_s_max` not above both `b` and `l_s0`
    /// ([`VsmError::OutOfRange`]).
    pub fn new(k_s: f64, l_s0: f64, b: f64, l_s_max: f64) -> Result<Self, VsmError> {
        let spring = TriangularSpring::new(k_s, l_s0, b)?;
        positive("l_s_max", l_s_max)?;
        let lo = b.max(l_s0);
        if l_s_max <= lo {
            return Err(VsmError::OutOfRange {
                name: "l_s_max",
                value: l_s_max,
                min: lo,
                max: f64::INFINITY,
            });
        }
        let l_t_max = fmath::sqrt((l_s_max - b) * (l_s_max + b));
        Ok(Self {
            spring,
            l_s_max,
            l_t_max,
        })
    }

    /// The LINarm prototype (Malosio et al., §IV; Vanel U.091.085.0444.A springs), in SI:
    /// k_s = 0.25 N/mm = 250 N/m, l_s0 = b = 44.4 mm, l_s,max = 150.4 mm.
    #[must_use]
    pub fn linarm_prototype() -> Self {
        let (k_s, b, l_s_max) = (250.0_f64, 0.0444_f64, 0.1504_f64);
        Self {
            spring: TriangularSpring::new_unvalidated(k_s, b, b),
            l_s_max,
            l_t_max: fmath::sqrt((l_s_max - b) * (l_s_max + b)),
        }
    }

    /// The triangular spring used on both sides.
    #[must_use]
    pub fn triangular(&self) -> &TriangularSpring {
        &self.spring
    }
    /// Coil spring stiffness k_s. Unit: \[N/m\].
    #[must_use]
    pub fn k_s(&self) -> f64 {
        self.spring.k_s()
    }
    /// Coil spring free length l_s,0. Unit: \[m\].
    #[must_use]
    pub fn l_s0(&self) -> f64 {
        self.spring.l_s0()
    }
    /// Half hinge distance b. Unit: \[m\].
    #[must_use]
    pub fn b(&self) -> f64 {
        self.spring.b()
    }
    /// Maximum coil spring length l_s,max. Unit: \[m\].
    #[must_use]
    pub fn l_s_max(&self) -> f64 {
        self.l_s_max
    }
    /// Maximum triangular spring span l_t,max = √(l_s,max² − b²). Unit: \[m\].
    #[must_use]
    pub fn l_t_max(&self) -> f64 {
        self.l_t_max
    }
    /// Largest vertex distance l_q = 2 l_t,max (both coil springs at l_s,max at d_q = 0). Unit: \[m\].
    #[must_use]
    pub fn l_q_max(&self) -> f64 {
        2.0 * self.l_t_max
    }

    /// Reachable stiffness at d_q = 0: `(k_min, k_max)` with k_min = max(0, 4 k_s (1 − l_s0/b)) at
    /// l_q = 0 (or where k_t vanishes) and k_max = 4 k_s (1 − l_s0 b²/l_s,max³) at l_q = l_q,max. Unit: \[N/m\].
    #[must_use]
    pub fn stiffness_range(&self) -> (f64, f64) {
        let (k_s, l_s0, b) = (self.k_s(), self.l_s0(), self.b());
        let k_min = (4.0 * k_s * (1.0 - l_s0 / b)).max(0.0);
        let k_max = 4.0 * k_s * (1.0 - l_s0 * b * b / (self.l_s_max * self.l_s_max * self.l_s_max));
        (k_min, k_max)
    }

    /// Validate (d_q, l_q) and return the two triangular-spring spans (l_t1, l_t2).
    #[inline]
    fn spans(&self, d_q: f64, l_q: f64) -> Result<(f64, f64), VsmError> {
        finite("d_q", d_q)?;
        non_negative("l_q", l_q)?;
        let l1 = 0.5 * l_q + d_q;
        let l2 = 0.5 * l_q - d_q;
        let worst = l1.abs().max(l2.abs());
        if worst > self.l_t_max {
            return Err(VsmError::SpringOverExtended {
                length: fmath::hypot(worst, self.b()),
                max: self.l_s_max,
            });
        }
        Ok((l1, l2))
    }

    /// Force, k_q,d and k_q,l in one call: the path for a controller tick (two square roots, no
    /// iteration, no allocation; the parameters were checked once at construction).
    ///
    /// # Errors
    /// Non-finite `d_q`, negative or non-finite `l_q`, or a coil spring beyond l_s,max.
    #[inline]
    pub fn eval(&self, d_q: f64, l_q: f64) -> Result<QuadEval, VsmError> {
        let (l1, l2) = self.spans(d_q, l_q)?;
        let (f1, k1) = self.spring.force_and_stiffness_unchecked(l1);
        let (f2, k2) = self.spring.force_and_stiffness_unchecked(l2);
        Ok(QuadEval {
            force: f2 - f1,
            stiffness: k1 + k2,
            stiffness_l: 0.5 * (k2 - k1),
        })
    }

    /// Spring force on the handle f_q(d_q, l_q) (eq. 5). Unit: \[N\].
    ///
    /// # Errors
    /// As [`Self::eval`].
    pub fn force(&self, d_q: f64, l_q: f64) -> Result<f64, VsmError> {
        let (l1, l2) = self.spans(d_q, l_q)?;
        Ok(self.spring.force_unchecked(l2) - self.spring.force_unchecked(l1))
    }

    /// Restoring stiffness k_q,d = −∂f_q/∂d_q = k_t(l_q/2 + d_q) + k_t(l_q/2 − d_q) (eq. 6). Unit: \[N/m\].
    ///
    /// # Errors
    /// As [`Self::eval`].
    pub fn stiffness(&self, d_q: f64, l_q: f64) -> Result<f64, VsmError> {
        let (l1, l2) = self.spans(d_q, l_q)?;
        Ok(self.spring.stiffness_unchecked(l1) + self.spring.stiffness_unchecked(l2))
    }

    /// Set-point sensitivity k_q,l = ∂f_q/∂l_q = ½ \[k_t(l_q/2 − d_q) − k_t(l_q/2 + d_q)\] (eq. 6). Unit: \[N/m\].
    ///
    /// # Errors
    /// As [`Self::eval`].
    pub fn stiffness_l(&self, d_q: f64, l_q: f64) -> Result<f64, VsmError> {
        let (l1, l2) = self.spans(d_q, l_q)?;
        Ok(0.5 * (self.spring.stiffness_unchecked(l2) - self.spring.stiffness_unchecked(l1)))
    }

    /// Estimate of the external force on the handle from positions only, f_m = −f_q(d_q, l_q)
    /// (Malosio et al., §III and Fig. 10). Positive f_m pushes the handle towards +x. Unit: \[N\].
    ///
    /// # Errors
    /// As [`Self::eval`].
    pub fn estimate_force(&self, d_q: f64, l_q: f64) -> Result<f64, VsmError> {
        self.force(d_q, l_q).map(|f| -f)
    }

    /// Worst-case errors of the force estimate and of k_q,d caused by the encoder resolutions
    /// (Malosio et al., Fig. 15). Each of x1, x2 is off by up to `res.motor` and x_m by up to
    /// `res.handle`, independently. `force_bound_exact`, `stiffness_bound_exact`: the exact worst
    /// case over that cell (its vertices and interior extremes, module `estimate_cell`);
    /// `force_bound`, `stiffness_bound`: the first-order Σ |∂(·)/∂x_i| E_i (with d_q = x_m −
    /// (x1+x2)/2, l_q = x2 − x1), which vanishes where the gradient does (the stiffness along
    /// d_q = 0) and is below the exact one elsewhere.
    ///
    /// # Errors
    /// As [`Self::eval`], and negative or non-finite resolutions.
    #[cfg(feature = "std")]
    pub fn estimate_error(
        &self,
        d_q: f64,
        l_q: f64,
        res: EncoderResolution,
    ) -> Result<EstimateError, VsmError> {
        non_negative("motor resolution", res.motor)?;
        non_negative("handle resolution", res.handle)?;
        let (l1, l2) = self.spans(d_q, l_q)?;
        let s = &self.spring;
        let (k1, k2) = (s.stiffness_unchecked(l1), s.stiffness_unchecked(l2));
        let k_d = k1 + k2;
        let k_l = 0.5 * (k2 - k1);
        // F = −f_q: ∂F/∂d = k_d, ∂F/∂l = −k_l; ∂d/∂x_m = 1, ∂d/∂x1 = ∂d/∂x2 = −½, ∂l/∂x1 = −1, ∂l/∂x2 = 1.
        let f_bound = k_d.abs() * res.handle
            + ((-0.5 * k_d + k_l).abs() + (-0.5 * k_d - k_l).abs()) * res.motor;
        // k = k_d: ∂k/∂d = k_t'(l1) − k_t'(l2), ∂k/∂l = ½ [k_t'(l1) + k_t'(l2)].
        let (s1, s2) = (
            s.stiffness_slope_unchecked(l1),
            s.stiffness_slope_unchecked(l2),
        );
        let kd_d = s1 - s2;
        let kd_l = 0.5 * (s1 + s2);
        let k_bound = kd_d.abs() * res.handle
            + ((-0.5 * kd_d - kd_l).abs() + (-0.5 * kd_d + kd_l).abs()) * res.motor;
        let (force_bound_exact, stiffness_bound_exact) =
            crate::estimate_cell::exact_bounds(s, l1, l2, res.handle, res.motor);
        Ok(EstimateError {
            force: s.force_unchecked(l1) - s.force_unchecked(l2),
            force_bound: f_bound,
            stiffness: k_d,
            stiffness_bound: k_bound,
            force_bound_exact,
            stiffness_bound_exact,
        })
    }

    /// Inverse map: carriage set-points `(x1, x2)` \[m\] that put the unloaded equilibrium at `x_e` \[m\]
    /// with stiffness `k_q` \[N/m\] at d_q = 0. Closed form: k_q = 2 k_t(l_q/2) = 4 k_s (1 − l_s0 b²/l_s³)
    /// gives l_s = (l_s0 b² / (1 − k_q/(4 k_s)))^(1/3) and l_q = 2 √(l_s² − b²).
    ///
    /// # Errors
    /// Non-finite `x_e` or `k_q`; [`VsmError::StiffnessOutOfRange`] when `k_q` is outside
    /// [`Self::stiffness_range`] (above it the coil springs would exceed l_s,max).
    pub fn setpoints(&self, x_e: f64, k_q: f64) -> Result<(f64, f64), VsmError> {
        finite("x_e", x_e)?;
        finite("k_q", k_q)?;
        let (min, max) = self.stiffness_range();
        if !(min..=max).contains(&k_q) {
            return Err(VsmError::StiffnessOutOfRange { k_q, min, max });
        }
        let b = self.b();
        let l_s = fmath::cbrt(self.l_s0() * b * b / (1.0 - k_q / (4.0 * self.k_s())));
        let l_t = fmath::sqrt(((l_s - b) * (l_s + b)).max(0.0)).min(self.l_t_max);
        Ok((x_e - l_t, x_e + l_t))
    }

    /// The handle position under an external force `f_ext` \[N\] (positive towards +x) with the carriages
    /// at `x1 ≤ x2` \[m\]: the root of f_q(d_q, l_q) + f_ext = 0 within the stroke (no coil spring beyond
    /// l_s,max), by Newton's method safeguarded by bisection, to |Δd_q| ≤ 1e-15 m.
    ///
    /// # Errors
    /// Non-finite inputs; x2 < x1; l_q beyond l_q,max; [`VsmError::ForceBeyondStroke`] when no
    /// displacement within the stroke balances `f_ext`.
    pub fn equilibrium(&self, x1: f64, x2: f64, f_ext: f64) -> Result<HandleEquilibrium, VsmError> {
        finite("x1", x1)?;
        finite("x2", x2)?;
        finite("f_ext", f_ext)?;
        let l_q = x2 - x1;
        non_negative("l_q = x2 - x1", l_q)?;
        if l_q > self.l_q_max() {
            return Err(VsmError::SpringOverExtended {
                length: fmath::hypot(0.5 * l_q, self.b()),
                max: self.l_s_max,
            });
        }
        let x_e = 0.5 * (x1 + x2);
        let half = 0.5 * l_q;
        // Stroke: |l_q/2 ± d_q| ≤ l_t,max.
        let (mut lo, mut hi) = (half - self.l_t_max, self.l_t_max - half);
        let s = &self.spring;
        let g = |d: f64| s.force_unchecked(half - d) - s.force_unchecked(half + d) + f_ext;
        let (g_lo, g_hi) = (g(lo), g(hi));
        // g(lo) = f_ext + (most positive spring force), g(hi) = f_ext + (most negative spring force).
        if g_lo.signum() == g_hi.signum() && g_lo != 0.0 && g_hi != 0.0 {
            return Err(VsmError::ForceBeyondStroke {
                force: f_ext,
                min: -(g_lo - f_ext),
                max: -(g_hi - f_ext),
            });
        }
        let lo_positive = g_lo > 0.0;
        let mut d = 0.0_f64.clamp(lo, hi);
        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        for it in 1..=MAX_EQ_ITER {
            iterations = it;
            let gd = g(d);
            if gd == 0.0 {
                status = SolveStatus::Converged;
                break;
            }
            // Keep the bracket [lo, hi] with g(lo), g(hi) of opposite signs.
            if (gd > 0.0) == lo_positive {
                lo = d;
            } else {
                hi = d;
            }
            let slope = -(s.stiffness_unchecked(half - d) + s.stiffness_unchecked(half + d));
            let newton = d - gd / slope;
            let next = if newton.is_finite() && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let step = (next - d).abs();
            d = next;
            if step <= 1e-15 || hi - lo <= 1e-15 {
                status = SolveStatus::Converged;
                break;
            }
        }
        Ok(HandleEquilibrium {
            x_m: x_e + d,
            d_q: d,
            stiffness: s.stiffness_unchecked(half - d) + s.stiffness_unchecked(half + d),
            iterations,
            status,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn prototype_k_q_max_near_paper() {
        // Malosio et al. §IV: k_q,max = 0.98 N/mm at l_q = 287 mm, d_q = 0 (coil springs at l_s,max).
        let q = QuadSpring::linarm_prototype();
        let l_q = 2.0 * (0.1504_f64.powi(2) - 0.0444_f64.powi(2)).sqrt();
        assert!((l_q - 0.287).abs() < 0.5e-3, "l_q = {l_q}");
        let k = q.stiffness(0.0, l_q).unwrap();
        // The model gives 974.3 N/m = 0.974 N/mm (0.6 % below the paper's rounded 0.98 N/mm).
        assert!((k - 980.0).abs() / 980.0 < 0.01, "k_q,max = {k} N/m");
        assert!((q.stiffness_range().1 - k).abs() < 1e-9);
        assert_eq!(q.stiffness(0.0, 0.0).unwrap(), 0.0);
    }

    #[test]
    fn normalised_stiffness_spans_0_to_4_fig8() {
        let q = QuadSpring::new(1.0, 1.0, 1.0, 1e6).unwrap();
        assert!(q.stiffness(0.0, 0.0).unwrap().abs() < 1e-15);
        let k_large = q.stiffness(0.0, 2e4).unwrap();
        assert!((k_large - 4.0).abs() < 1e-9, "{k_large}");
        // Monotone in l_q at d_q = 0.
        let mut last = -1.0;
        for i in 0..200 {
            let k = q.stiffness(0.0, f64::from(i) * 0.1).unwrap();
            assert!(k > last);
            last = k;
        }
    }

    #[test]
    fn force_sign_restores_handle() {
        let q = QuadSpring::linarm_prototype();
        assert!(q.force(0.01, 0.2).unwrap() < 0.0);
        assert!(q.force(-0.01, 0.2).unwrap() > 0.0);
        assert_eq!(q.force(0.0, 0.2).unwrap(), 0.0);
        assert!(q.estimate_force(0.01, 0.2).unwrap() > 0.0);
    }

    #[test]
    fn setpoints_round_trip() {
        let q = QuadSpring::linarm_prototype();
        let (k_min, k_max) = q.stiffness_range();
        for i in 0..=100 {
            let k = k_min + (k_max - k_min) * f64::from(i) / 100.0;
            let (x1, x2) = q.setpoints(0.3, k).unwrap();
            let k_back = q.stiffness(0.0, x2 - x1).unwrap();
            assert!((k_back - k).abs() < 1e-9, "k = {k}, back {k_back}");
            assert!((0.5 * (x1 + x2) - 0.3).abs() < 1e-15);
        }
        assert!(matches!(
            q.setpoints(0.0, k_max * 1.01),
            Err(VsmError::StiffnessOutOfRange { .. })
        ));
        assert!(q.setpoints(0.0, -1.0).is_err());
        assert!(q.setpoints(f64::NAN, 10.0).is_err());
    }

    #[test]
    fn over_extension_and_bad_lengths_are_errors() {
        let q = QuadSpring::linarm_prototype();
        assert!(matches!(
            q.force(0.0, 0.3),
            Err(VsmError::SpringOverExtended { .. })
        ));
        assert!(matches!(q.force(0.0, -0.1), Err(VsmError::Negative { .. })));
        assert!(matches!(
            q.force(f64::NAN, 0.1),
            Err(VsmError::NonFinite { .. })
        ));
        assert!(QuadSpring::new(250.0, 0.0444, 0.0444, 0.03).is_err());
    }

    #[test]
    fn equilibrium_balances_external_force() {
        let q = QuadSpring::linarm_prototype();
        let (x1, x2) = q.setpoints(0.4, 500.0).unwrap();
        for f in [-20.0, -5.0, 0.0, 1.0, 15.0] {
            let eq = q.equilibrium(x1, x2, f).unwrap();
            assert!(eq.status.is_converged());
            let fq = q.force(eq.d_q, x2 - x1).unwrap();
            assert!((fq + f).abs() < 1e-9, "f = {f}, residual {}", fq + f);
            assert!((q.estimate_force(eq.d_q, x2 - x1).unwrap() - f).abs() < 1e-9);
        }
        assert!(matches!(
            q.equilibrium(x1, x2, 1e4),
            Err(VsmError::ForceBeyondStroke { .. })
        ));
        // Zero stiffness at the centre (l_q = 0): still solved by the bisection safeguard.
        let eq = q.equilibrium(0.2, 0.2, 1.0).unwrap();
        assert!(eq.status.is_converged());
        assert!((q.force(eq.d_q, 0.0).unwrap() + 1.0).abs() < 1e-9);
    }

    #[test]
    fn estimate_error_prototype_magnitudes() {
        let q = QuadSpring::linarm_prototype();
        let res = EncoderResolution::linarm_prototype();
        let e = q.estimate_error(0.0, 0.2, res).unwrap();
        // At d_q = 0 the handle encoder dominates (Fig. 15): bound ≈ k_q,d · (E_d + E_l).
        let k = q.stiffness(0.0, 0.2).unwrap();
        assert!((e.force_bound - k * (res.handle + res.motor)).abs() < 1e-12);
        assert!(e.force_bound > 0.0 && e.stiffness_bound >= 0.0);
    }

    /// Dense brute force over the quantisation cell: (max |Δf|, max |Δk|).
    fn brute_force(
        q: &QuadSpring,
        d_q: f64,
        l_q: f64,
        res: EncoderResolution,
        n: i32,
    ) -> (f64, f64) {
        let s = q.triangular();
        let (l1, l2) = (0.5 * l_q + d_q, 0.5 * l_q - d_q);
        let f0 = s.force_unchecked(l1) - s.force_unchecked(l2);
        let k0 = s.stiffness_unchecked(l1) + s.stiffness_unchecked(l2);
        let (mut fe, mut ke) = (0.0_f64, 0.0_f64);
        let t = |i: i32| f64::from(i) / f64::from(n);
        for ia in -n..=n {
            for iu in -n..=n {
                for iv in -n..=n {
                    let a = t(ia) * res.handle;
                    let (u, v) = (t(iu) * res.motor, t(iv) * res.motor);
                    let (m1, m2) = (l1 + a - u, l2 + v - a);
                    fe = fe.max((s.force_unchecked(m1) - s.force_unchecked(m2) - f0).abs());
                    ke = ke.max((s.stiffness_unchecked(m1) + s.stiffness_unchecked(m2) - k0).abs());
                }
            }
        }
        (fe, ke)
    }

    #[test]
    fn exact_cell_bound_beats_the_first_order_one_where_it_matters() {
        let q = QuadSpring::linarm_prototype();
        let res = EncoderResolution::linarm_prototype();
        // Where the stiffness gradient vanishes (l_q = 0, d_q = 0: k_t′(0) = 0) the first-order
        // stiffness bound is zero; the exact one is not.
        let e0 = q.estimate_error(0.0, 0.0, res).unwrap();
        assert!(
            e0.stiffness_bound.abs() < 1e-12 && e0.stiffness_bound_exact > 0.0,
            "{e0:?}"
        );
        // Elsewhere the first-order one underestimates the stiffness error (≈ 1.7× here).
        let e = q.estimate_error(0.0, 0.2, res).unwrap();
        assert!(e.stiffness_bound_exact > 1.5 * e.stiffness_bound, "{e:?}");
        let (fb, kb) = brute_force(&q, 0.0, 0.2, res, 12);
        assert!(
            e.force_bound_exact >= fb * (1.0 - 1e-12)
                && e.stiffness_bound_exact >= kb * (1.0 - 1e-12)
        );
        assert!(
            e.force_bound_exact <= fb * (1.0 + 1e-6) + 1e-12,
            "{} vs {fb}",
            e.force_bound_exact
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The exact bound is never below a dense brute-force scan of the cell, and it is attained
        /// (no more than the scan's maximum plus the scan's resolution error).
        #[test]
        fn exact_cell_bound_is_at_least_a_dense_scan(
            d_q in -0.1..0.1f64, l_q in 0.0..0.28f64,
            em in 1e-5..5e-3f64, eh in 1e-5..5e-3f64,
        ) {
            let q = QuadSpring::linarm_prototype();
            let res = EncoderResolution { motor: em, handle: eh };
            let e = q.estimate_error(d_q, l_q, res);
            prop_assume!(e.is_ok());
            let e = e.unwrap();
            let (fb, kb) = brute_force(&q, d_q, l_q, res, 6);
            prop_assert!(e.force_bound_exact >= fb * (1.0 - 1e-12) - 1e-15, "{} < {fb}", e.force_bound_exact);
            prop_assert!(e.stiffness_bound_exact >= kb * (1.0 - 1e-12) - 1e-12, "{} < {kb}", e.stiffness_bound_exact);
        }

        #[test]
        fn analytic_derivatives_match_central_differences(
            k_s in 10.0..1000.0f64, b in 0.02..0.06f64, r in 0.8..1.2f64,
            l_q in 0.0..0.25f64, d_q in -0.05..0.05f64,
        ) {
            let q = QuadSpring::new(k_s, r * b, b, 0.2).unwrap();
            prop_assume!(q.force(d_q, l_q).is_ok());
            let h = 1e-7;
            prop_assume!(q.force(d_q + h, l_q + h).is_ok() && q.force(d_q - h, (l_q - h).max(0.0)).is_ok());
            prop_assume!(l_q >= h);
            let fd_d = (q.force(d_q + h, l_q).unwrap() - q.force(d_q - h, l_q).unwrap()) / (2.0 * h);
            let fd_l = (q.force(d_q, l_q + h).unwrap() - q.force(d_q, l_q - h).unwrap()) / (2.0 * h);
            let e = q.eval(d_q, l_q).unwrap();
            let tol = 1e-5 * k_s;
            prop_assert!((e.stiffness + fd_d).abs() < tol, "k_d {} fd {}", e.stiffness, -fd_d);
            prop_assert!((e.stiffness_l - fd_l).abs() < tol, "k_l {} fd {}", e.stiffness_l, fd_l);
            prop_assert_eq!(e.force, q.force(d_q, l_q).unwrap());
        }

        #[test]
        fn setpoints_round_trip_any_stiffness(frac in 0.0..=1.0f64, x_e in -1.0..1.0f64) {
            let q = QuadSpring::linarm_prototype();
            let (lo, hi) = q.stiffness_range();
            let k = lo + frac * (hi - lo);
            let (x1, x2) = q.setpoints(x_e, k).unwrap();
            prop_assert!((q.stiffness(0.0, x2 - x1).unwrap() - k).abs() < 1e-9);
        }

        #[test]
        fn arbitrary_input_never_panics(
            a in any::<f64>(), b in any::<f64>(), c in any::<f64>(), d in any::<f64>(),
            x in any::<f64>(), y in any::<f64>(), f in any::<f64>(),
        ) {
            let q = QuadSpring::linarm_prototype();
            let _ = q.eval(x, y);
            let _ = q.setpoints(x, y);
            let _ = q.equilibrium(x, y, f);
            let _ = q.estimate_error(x, y, EncoderResolution { motor: a, handle: b });
            if let Ok(q2) = QuadSpring::new(a, b, c, d) {
                let _ = q2.equilibrium(x, y, f);
                let _ = q2.setpoints(x, f);
                let _ = q2.force(x, y);
            }
        }
    }
}
