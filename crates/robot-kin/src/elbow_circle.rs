//! The elbow circle: for a target P every elbow P1 with |OP1| = L1 and |P1P| = L2 lies on a circle
//! about the line OP (eqs. 5–10, Nelson et al. 2020), parametrised here by an angle ψ.

use crate::error::{check_finite, KinError};
use crate::robot::Robot;
use nalgebra::Vector3;

/// Below this |OP| (relative to L1 + L2) the axis OP is undefined.
const TINY: f64 = 1e-12;

/// The locus of the elbow for one end-effector target (eqs. 5–10).
///
/// ψ convention (ARCHITECTURE.md, Conventions): ψ = 0 where the elbow is highest, i.e. along `u`, the component
/// of +z normal to OP (when OP ∥ z, `u` is the component of +x normal to OP); ψ turns right-handed
/// about `axis` = OP/|OP|, so elbow(ψ) = Q + r (cos ψ u + sin ψ v) with v = axis × u.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElbowCircle {
    /// Centre Q = (L1 cos α / |OP|) P (eq. 10). Unit: \[m\].
    pub center: Vector3<f64>,
    /// Radius r = L1 sin α (eq. 7). Unit: \[m\].
    pub radius: f64,
    /// Unit axis OP/|OP| (the circle's normal, eq. 6).
    pub axis: Vector3<f64>,
    /// Unit in-plane direction of ψ = 0 (elbow highest).
    pub u: Vector3<f64>,
    /// Unit in-plane direction of ψ = π/2, `axis × u`.
    pub v: Vector3<f64>,
}

impl ElbowCircle {
    /// The elbow at angle ψ on the circle. Unit: \[m\].
    pub fn point(&self, psi: f64) -> Vector3<f64> {
        let (s, c) = psi.sin_cos();
        self.center + (self.u * c + self.v * s) * self.radius
    }

    /// The angle ψ of a point (projected onto the circle's plane), in (−π, π].
    pub fn angle_of(&self, point: &Vector3<f64>) -> f64 {
        let d = point - self.center;
        d.dot(&self.v).atan2(d.dot(&self.u))
    }

    /// The two angles ψ where coordinate `axis` (0 = x, 1 = y, 2 = z) of the elbow equals `value`.
    ///
    /// This is the paper's "specify one of P1x, P1y, P1z" construction (§4): on the circle the
    /// coordinate is Q_k + r (u_k cos ψ + v_k sin ψ) = A cos ψ + B sin ψ + Q_k, so
    /// ψ = atan2(B, A) ± acos((value − Q_k)/√(A² + B²)). Returned as `[plus, minus]`.
    ///
    /// # Errors
    /// [`KinError::NoElbowRoot`] if no point of the circle has that coordinate;
    /// [`KinError::InvalidArgument`] for an axis index > 2; [`KinError::NonFinite`] for a NaN value.
    pub fn angles_with_coordinate(&self, axis: usize, value: f64) -> Result<[f64; 2], KinError> {
        check_finite("elbow coordinate", &[value])?;
        if axis > 2 {
            return Err(KinError::InvalidArgument {
                name: "axis",
                value: axis as f64,
                reason: "must be 0 (x), 1 (y) or 2 (z)",
            });
        }
        let a = self.radius * self.u[axis];
        let b = self.radius * self.v[axis];
        let amp = a.hypot(b);
        let rhs = value - self.center[axis];
        let name = ['x', 'y', 'z'][axis];
        let tol = 1e-12 * (1.0 + self.center.norm() + self.radius);
        if rhs.abs() > amp + tol {
            return Err(KinError::NoElbowRoot {
                axis: name,
                value,
                min: self.center[axis] - amp,
                max: self.center[axis] + amp,
            });
        }
        if amp <= tol {
            // The coordinate is constant on the circle (or the circle is a point): every ψ is a root.
            return Ok([0.0, 0.0]);
        }
        let base = b.atan2(a);
        let half = (rhs / amp).clamp(-1.0, 1.0).acos();
        Ok([base + half, base - half])
    }
}

impl Robot {
    /// The elbow circle for end-effector target `p` (eqs. 5–10).
    ///
    /// # Errors
    /// [`KinError::NonFinite`] for a non-finite target, [`KinError::Unreachable`] if
    /// |OP| ∉ [|L1 − L2|, L1 + L2]; [`KinError::Singular`] for P = O (possible only when L1 = L2).
    pub fn elbow_circle(&self, p: &Vector3<f64>) -> Result<ElbowCircle, KinError> {
        check_finite("p", p.as_slice())?;
        let (l1, l2) = (self.l1(), self.l2());
        let (min, max) = self.reach();
        let d = p.norm();
        let tol = 1e-12 * max;
        if !(d >= min - tol && d <= max + tol) {
            return Err(KinError::Unreachable {
                distance: d,
                min,
                max,
            });
        }
        if d <= TINY * max {
            // L1 = L2 and P = O: every elbow on a sphere works, the axis OP is undefined.
            return Err(KinError::Singular {
                what: "elbow circle (target at the base, OP undefined)",
                condition: f64::INFINITY,
            });
        }
        let axis = p / d;
        // Eq. (8): law of cosines in the triangle P O P1.
        let cos_a = ((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d)).clamp(-1.0, 1.0);
        let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
        let center = axis * (l1 * cos_a); // eq. (10)
        let radius = l1 * sin_a; // eq. (7)
        let mut u = Vector3::z() - axis * axis.z;
        if u.norm() < 1e-9 {
            u = Vector3::x() - axis * axis.x;
        }
        let u = u.normalize();
        let v = axis.cross(&u);
        Ok(ElbowCircle {
            center,
            radius,
            axis,
            u,
            v,
        })
    }
}
