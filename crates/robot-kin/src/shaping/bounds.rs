//! The compliance box c ∈ [c_min, c_max] and the checks every shaping call runs on its input.

use super::error::ShapingError;
use super::fast_isotropy::sym3_max_eig;
use nalgebra::{Matrix3x4, Vector3};

/// Bounds on the four actuator compliances: c_min ≤ cᵢ ≤ c_max. Unit: \[rad/(N·m)\].
///
/// The paper optimises in [0.01, 10] ([`Bounds::paper`], §8, Nelson et al. 2020); the plan uses
/// the range a variable-stiffness mechanism can reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    c_min: f64,
    c_max: f64,
}

impl Bounds {
    /// Bounds `c_min ≤ c ≤ c_max`.
    ///
    /// # Errors
    /// [`ShapingError::InvalidBounds`] unless 0 < c_min ≤ c_max < ∞.
    pub fn new(c_min: f64, c_max: f64) -> Result<Self, ShapingError> {
        if !(c_min > 0.0 && c_min.is_finite() && c_max.is_finite() && c_min <= c_max) {
            return Err(ShapingError::InvalidBounds { c_min, c_max });
        }
        Ok(Self { c_min, c_max })
    }

    /// The paper's box [0.01, 10] (§8, Nelson et al. 2020).
    pub fn paper() -> Self {
        Self {
            c_min: 0.01,
            c_max: 10.0,
        }
    }

    /// Lower bound. Unit: \[rad/(N·m)\].
    pub fn c_min(&self) -> f64 {
        self.c_min
    }

    /// Upper bound. Unit: \[rad/(N·m)\].
    pub fn c_max(&self) -> f64 {
        self.c_max
    }

    /// ρ = c_max/c_min ≥ 1: the only thing scale-invariant objectives see of the box.
    pub fn ratio(&self) -> f64 {
        self.c_max / self.c_min
    }
}

impl Default for Bounds {
    fn default() -> Self {
        Self::paper()
    }
}

/// σmin/σmax below which a Jacobian counts as rank deficient.
pub const RANK_TOL: f64 = 1e-8;

/// Checks J is finite and of full row rank; returns it normalised by its Frobenius norm.
pub(crate) fn normalised_jacobian(j: &Matrix3x4<f64>) -> Result<Matrix3x4<f64>, ShapingError> {
    for col in 0..4 {
        for row in 0..3 {
            let value = j[(row, col)];
            if !value.is_finite() {
                return Err(ShapingError::NonFiniteJacobian { row, col, value });
            }
        }
    }
    // Scale by the largest entry first, so huge finite entries do not overflow the norm.
    let amax = j.amax();
    if amax <= 0.0 {
        return Err(ShapingError::RankDeficient {
            sigma_min: 0.0,
            ratio: 0.0,
        });
    }
    let scaled = j / amax;
    let norm = amax * scaled.norm();
    let a = scaled / scaled.norm();
    let gram = a * a.transpose();
    let gram = (gram + gram.transpose()) * 0.5;
    // Closed-form extremes when well conditioned (absolute error ~ε‖M‖, far from the threshold);
    // near it, the QR iteration decides.
    let mut hi = sym3_max_eig(&gram);
    let mut lo = -sym3_max_eig(&(-gram));
    if !(lo > 1e-6 * hi && hi.is_finite()) {
        let ev = gram.symmetric_eigenvalues();
        (lo, hi) = (ev.min(), ev.max());
    }
    let lo = lo.max(0.0);
    let ratio = (lo / hi).sqrt();
    if ratio.is_nan() || ratio < RANK_TOL {
        return Err(ShapingError::RankDeficient {
            sigma_min: lo.sqrt() * norm,
            ratio,
        });
    }
    Ok(a)
}

/// The unit tangent, or an error for a zero or non-finite one.
pub(crate) fn unit_tangent(t: &Vector3<f64>) -> Result<Vector3<f64>, ShapingError> {
    let n = t.norm();
    if !(t.iter().all(|v| v.is_finite()) && n.is_finite() && n > f64::MIN_POSITIVE * 1e6) {
        return Err(ShapingError::InvalidTangent {
            tangent: [t.x, t.y, t.z],
        });
    }
    Ok(t / n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_check_their_order_and_sign() {
        assert_eq!(Bounds::paper().ratio(), 1000.0);
        assert!(Bounds::new(1.0, 1.0).is_ok());
        for (lo, hi) in [
            (0.0, 1.0),
            (-1.0, 1.0),
            (2.0, 1.0),
            (f64::NAN, 1.0),
            (1.0, f64::INFINITY),
        ] {
            assert!(matches!(
                Bounds::new(lo, hi),
                Err(ShapingError::InvalidBounds { .. })
            ));
        }
    }

    #[test]
    fn huge_finite_jacobians_normalise_without_overflow() {
        let j = Matrix3x4::new(
            1e300, 0.0, 0.0, 1e300, 0.0, 1e300, 0.0, 0.0, 0.0, 0.0, 1e300, 0.0,
        );
        let a = normalised_jacobian(&j).unwrap();
        assert!((a.norm() - 1.0).abs() < 1e-12);
        assert!(matches!(
            unit_tangent(&Vector3::zeros()),
            Err(ShapingError::InvalidTangent { .. })
        ));
    }
}
