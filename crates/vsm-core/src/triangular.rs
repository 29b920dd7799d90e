//! LINarm's triangular spring (Malosio et al., §II-A, eqs 1–4).
//!
//! Two equal linear coil springs (stiffness k_s, free length l_s0) are hinged at B₁,₂ = (0, ±b) and
//! joined at V = (l_t, 0). Each coil spring has length l_s = √(l_t² + b²) (Fig. 4) and tension
//! f_s = k_s (l_s − l_s0) (eq. 1); their x-components add up to the virtual spring force
//! f_t = 2 f_s l_t / l_s (eq. 2), which pulls V towards O. f_t is odd in l_t (V may pass through O).

use crate::error::{positive, VsmError};
use crate::fmath;

/// The triangular spring s_t of LINarm (Malosio et al., Fig. 4). Parameters are validated once, in
/// [`TriangularSpring::new`]; the evaluations are then branch-free closed forms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangularSpring {
    /// Coil spring stiffness k_s. Unit: \[N/m\].
    k_s: f64,
    /// Coil spring free length l_s,0. Unit: \[m\].
    l_s0: f64,
    /// Half distance b between the hinges B₁, B₂. Unit: \[m\].
    b: f64,
}

impl TriangularSpring {
    /// A triangular spring of two coil springs of stiffness `k_s` \[N/m\] and free length `l_s0` \[m\],
    /// hinged at half distance `b` \[m\]. All three must be finite and > 0.
    ///
    /// # Errors
    /// [`VsmError::NonFinite`] or [`VsmError::NotPositive`] naming the parameter.
    pub fn new(k_s: f64, l_s0: f64, b: f64) -> Result<Self, VsmError> {
        Ok(Self {
            k_s: positive("k_s", k_s)?,
            l_s0: positive("l_s0", l_s0)?,
            b: positive("b", b)?,
        })
    }

    /// A spring from parameters the caller has already validated (the named presets).
    pub(crate) const fn new_unvalidated(k_s: f64, l_s0: f64, b: f64) -> Self {
        Self { k_s, l_s0, b }
    }

    /// Coil spring stiffness k_s. Unit: \[N/m\].
    #[must_use]
    pub fn k_s(&self) -> f64 {
        self.k_s
    }
    /// Coil spring free length l_s,0. Unit: \[m\].
    #[must_use]
    pub fn l_s0(&self) -> f64 {
        self.l_s0
    }
    /// Half hinge distance b. Unit: \[m\].
    #[must_use]
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Coil spring length l_s = √(l_t² + b²) (Malosio et al., §II-A). Unit: \[m\].
    #[must_use]
    pub fn coil_length(&self, l_t: f64) -> f64 {
        fmath::hypot(l_t, self.b)
    }

    /// l_s = √(l_t² + b²) without `hypot`'s overflow care (the callers' lengths are bounded; an
    /// overflow gives ∞/NaN, never a panic).
    #[inline]
    fn l_s(&self, l_t: f64) -> f64 {
        fmath::sqrt(l_t * l_t + self.b * self.b)
    }

    /// `(f_t, k_t)` with one square root: the controller-tick path of [`crate::QuadSpring::eval`].
    #[inline]
    #[must_use]
    pub fn force_and_stiffness_unchecked(&self, l_t: f64) -> (f64, f64) {
        let l_s = self.l_s(l_t);
        let inv = 1.0 / l_s;
        let f = 2.0 * self.k_s * (l_s - self.l_s0) * l_t * inv;
        let k = 2.0 * self.k_s * (1.0 - self.l_s0 * self.b * self.b * inv * inv * inv);
        (f, k)
    }

    /// Force f_t(l_t) = 2 k_s (l_s − l_s0) l_t / l_s (eq. 2, Malosio et al.), pulling V towards O.
    /// Unit: \[N\]. Non-finite `l_t` propagates as NaN (no panic); use [`Self::force`] for a checked call.
    #[inline]
    #[must_use]
    pub fn force_unchecked(&self, l_t: f64) -> f64 {
        let l_s = self.l_s(l_t);
        let inv = 1.0 / l_s;
        2.0 * self.k_s * (l_s - self.l_s0) * l_t * inv
    }

    /// Differential stiffness k_t = df_t/dl_t = 2 k_s (1 − l_s0 b² / l_s³) (eq. 3, differentiated by
    /// hand from eq. 2). Unit: \[N/m\].
    #[inline]
    #[must_use]
    pub fn stiffness_unchecked(&self, l_t: f64) -> f64 {
        let inv = 1.0 / self.l_s(l_t);
        2.0 * self.k_s * (1.0 - self.l_s0 * self.b * self.b * inv * inv * inv)
    }

    /// dk_t/dl_t = 6 k_s l_s0 b² l_t / l_s⁵. Unit: \[N/m²\].
    #[inline]
    #[must_use]
    pub fn stiffness_slope_unchecked(&self, l_t: f64) -> f64 {
        let l_s = self.l_s(l_t);
        let l_s2 = l_s * l_s;
        6.0 * self.k_s * self.l_s0 * self.b * self.b * l_t / (l_s2 * l_s2 * l_s)
    }

    /// Force f_t (eq. 2). Unit: \[N\].
    ///
    /// # Errors
    /// [`VsmError::NonFinite`] if `l_t` is not finite.
    pub fn force(&self, l_t: f64) -> Result<f64, VsmError> {
        crate::error::finite("l_t", l_t)?;
        Ok(self.force_unchecked(l_t))
    }

    /// Differential stiffness k_t = df_t/dl_t (eq. 3). Unit: \[N/m\].
    ///
    /// # Errors
    /// [`VsmError::NonFinite`] if `l_t` is not finite.
    pub fn stiffness(&self, l_t: f64) -> Result<f64, VsmError> {
        crate::error::finite("l_t", l_t)?;
        Ok(self.stiffness_unchecked(l_t))
    }

    /// Average stiffness k̄_t = f_t / l_t (eq. 4); its limit 2 k_s (1 − l_s0/b) at l_t = 0. Unit: \[N/m\].
    ///
    /// # Errors
    /// [`VsmError::NonFinite`] if `l_t` is not finite.
    pub fn average_stiffness(&self, l_t: f64) -> Result<f64, VsmError> {
        crate::error::finite("l_t", l_t)?;
        let l_s = fmath::hypot(l_t, self.b);
        Ok(2.0 * self.k_s * (l_s - self.l_s0) / l_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn normalised_force_and_stiffness_fig5() {
        // k_s = 1, l_s0 = b = 1 (Malosio et al., Fig. 5): k_t(0) = 0, k_t → 2 for large l_t.
        let s = TriangularSpring::new(1.0, 1.0, 1.0).unwrap();
        assert_eq!(s.force(0.0).unwrap(), 0.0);
        assert!(s.stiffness(0.0).unwrap().abs() < 1e-15);
        assert!((s.stiffness(1e4).unwrap() - 2.0).abs() < 1e-9);
        assert!(s.force(-2.0).unwrap() == -s.force(2.0).unwrap());
        assert!(s.average_stiffness(0.0).unwrap().abs() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_errors() {
        assert!(matches!(
            TriangularSpring::new(-1.0, 1.0, 1.0),
            Err(VsmError::NotPositive { name: "k_s", .. })
        ));
        assert!(matches!(
            TriangularSpring::new(1.0, f64::NAN, 1.0),
            Err(VsmError::NonFinite { name: "l_s0", .. })
        ));
        assert!(TriangularSpring::new(1.0, 1.0, 0.0).is_err());
        let s = TriangularSpring::new(1.0, 1.0, 1.0).unwrap();
        assert!(s.force(f64::INFINITY).is_err());
    }

    proptest! {
        #[test]
        fn stiffness_matches_central_difference(
            k_s in 1.0..1000.0f64, l_s0 in 0.01..0.2f64, b in 0.01..0.2f64, l_t in -0.3..0.3f64,
        ) {
            let s = TriangularSpring::new(k_s, l_s0, b).unwrap();
            let h = 1e-6;
            let fd = (s.force_unchecked(l_t + h) - s.force_unchecked(l_t - h)) / (2.0 * h);
            prop_assert!((s.stiffness_unchecked(l_t) - fd).abs() <= 1e-6 * (1.0 + k_s));
            let (f, k) = s.force_and_stiffness_unchecked(l_t);
            prop_assert!((f - s.force_unchecked(l_t)).abs() <= 1e-12 * (1.0 + f.abs()));
            prop_assert!((k - s.stiffness_unchecked(l_t)).abs() <= 1e-12 * (1.0 + k.abs()));
            let fd2 = (s.stiffness_unchecked(l_t + h) - s.stiffness_unchecked(l_t - h)) / (2.0 * h);
            let slope = s.stiffness_slope_unchecked(l_t);
            prop_assert!((slope - fd2).abs() <= 1e-5 * (1.0 + slope.abs()));
        }

        #[test]
        fn arbitrary_input_never_panics(k_s in any::<f64>(), l_s0 in any::<f64>(), b in any::<f64>(), l_t in any::<f64>()) {
            if let Ok(s) = TriangularSpring::new(k_s, l_s0, b) {
                let _ = s.force(l_t);
                let _ = s.stiffness(l_t);
                let _ = s.average_stiffness(l_t);
            }
        }
    }
}
