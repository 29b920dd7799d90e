//! Position Jacobians in joint space θ (eq. 18) and actuator space ϕ (eq. 19), Nelson et al. 2020.
//!
//! Computed geometrically — column i is aᵢ × (P − oᵢ) for joint axis aᵢ through oᵢ — which is the
//! same matrix as the paper's eq. (18) term by term (tested), at one `sin_cos` per angle.

use crate::error::{check_finite, KinError};
use crate::fk::{Chain, Trig};
use crate::robot::Robot;
use nalgebra::{Matrix3x4, Vector3, Vector4};

/// The space a Jacobian (and so a compliance matrix) is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Space {
    /// Actuator inputs ϕ of the differentials (eq. 19). The stiffness elements sit between the motors
    /// and the differentials, so this is the default compliance space (ARCHITECTURE.md, Conventions).
    #[default]
    Input,
    /// Joint angles θ (eq. 18).
    Joint,
}

/// Joint axes of the chain (unit vectors) and the points they pass through.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Axes {
    /// aᵢ, unit joint axes in the base frame.
    pub a: [Vector3<f64>; 4],
    /// P − oᵢ: lever arm from the axis point to the end effector. Unit: \[m\].
    pub lever: [Vector3<f64>; 4],
}

impl Robot {
    #[inline(always)]
    pub(crate) fn axes(&self, t: &Trig, ch: &Chain) -> Axes {
        let [_, _, s3, _] = t.s;
        let [_, _, c3, _] = t.c;
        let a1 = Vector3::z();
        let a2: Vector3<f64> = ch.r12.column(0).into();
        let a3: Vector3<f64> = ch.r12.column(2).into();
        // Rz(θ3) ŷ = (−s3, c3, 0) in the upper-link frame.
        let a4 = ch.r12 * Vector3::new(-s3, c3, 0.0);
        let fore = ch.p - ch.elbow;
        Axes {
            a: [a1, a2, a3, a4],
            lever: [ch.p, ch.p, fore, fore],
        }
    }

    #[inline(always)]
    pub(crate) fn jacobian_from(ax: &Axes, space: Space) -> Matrix3x4<f64> {
        let j: [Vector3<f64>; 4] = [
            ax.a[0].cross(&ax.lever[0]),
            ax.a[1].cross(&ax.lever[1]),
            ax.a[2].cross(&ax.lever[2]),
            ax.a[3].cross(&ax.lever[3]),
        ];
        match space {
            Space::Joint => Matrix3x4::from_columns(&j),
            // Eq. (19): J = ½ θJ [[1,−1,0,0],[1,1,0,0],[0,0,1,−1],[0,0,1,1]].
            Space::Input => Matrix3x4::from_columns(&[
                (j[0] + j[1]) * 0.5,
                (j[1] - j[0]) * 0.5,
                (j[2] + j[3]) * 0.5,
                (j[3] - j[2]) * 0.5,
            ]),
        }
    }

    /// The 3×4 position Jacobian at `theta` in `space` (eq. 18 for [`Space::Joint`], eq. 19 for
    /// [`Space::Input`]). Unit: \[m/rad\].
    ///
    /// # Errors
    /// [`KinError::NonFinite`] if an angle is not finite.
    pub fn jacobian(&self, theta: &Vector4<f64>, space: Space) -> Result<Matrix3x4<f64>, KinError> {
        Ok(self.fk_jacobian(theta, space)?.1)
    }

    /// End-effector position and Jacobian together, sharing the trigonometry: the hot-loop call.
    ///
    /// # Errors
    /// [`KinError::NonFinite`] if an angle is not finite.
    #[inline]
    pub fn fk_jacobian(
        &self,
        theta: &Vector4<f64>,
        space: Space,
    ) -> Result<(Vector3<f64>, Matrix3x4<f64>), KinError> {
        check_finite("theta", theta.as_slice())?;
        let t = Trig::new(theta);
        let ch = self.chain(&t);
        let ax = self.axes(&t, &ch);
        Ok((ch.p, Self::jacobian_from(&ax, space)))
    }

    /// Jacobians for many configurations.
    ///
    /// # Errors
    /// The first configuration's error, if any angle is not finite.
    pub fn jacobian_batch(
        &self,
        thetas: &[Vector4<f64>],
        space: Space,
    ) -> Result<Vec<Matrix3x4<f64>>, KinError> {
        thetas.iter().map(|t| self.jacobian(t, space)).collect()
    }
}

/// Condition number σmax/σmin of a 3×4 Jacobian (infinite when rank-deficient or non-finite).
pub fn condition_number(j: &Matrix3x4<f64>) -> f64 {
    if j.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    let sv = j.singular_values();
    let max = sv.max();
    let min = sv.min();
    if min <= max * f64::EPSILON || min <= 0.0 {
        f64::INFINITY
    } else {
        max / min
    }
}

/// A unit vector spanning the null space of a rank-3 3×4 Jacobian: the joint motion that keeps the
/// end effector still (the robot's one degree of redundancy). Its sign is fixed by the signed 3×3
/// minors (generalised cross product), so it varies smoothly with the configuration.
///
/// # Errors
/// [`KinError::Singular`] if J has rank < 3.
pub fn null_space(j: &Matrix3x4<f64>) -> Result<Vector4<f64>, KinError> {
    let c: [Vector3<f64>; 4] = [
        j.column(0).into(),
        j.column(1).into(),
        j.column(2).into(),
        j.column(3).into(),
    ];
    let det = |a: &Vector3<f64>, b: &Vector3<f64>, d: &Vector3<f64>| a.dot(&b.cross(d));
    // Expansion of det([r; J]) = 0 along its first row r (any row of J): nᵢ = (−1)ⁱ Mᵢ.
    let m = [
        det(&c[1], &c[2], &c[3]),
        det(&c[0], &c[2], &c[3]),
        det(&c[0], &c[1], &c[3]),
        det(&c[0], &c[1], &c[2]),
    ];
    let n = Vector4::new(m[0], -m[1], m[2], -m[3]);
    let norm = n.norm();
    let scale = j.norm().powi(3);
    if !norm.is_finite() || norm <= 1e-14 * scale || scale == 0.0 {
        return Err(KinError::Singular {
            what: "Jacobian (null space)",
            condition: condition_number(j),
        });
    }
    Ok(n / norm)
}
