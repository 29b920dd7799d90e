//! Forward kinematics: the transform of eq. (2), the end effector (eq. 3) and the elbow (eq. 12),
//! Nelson et al. 2020.

use crate::error::{check_finite, KinError};
use crate::robot::Robot;
use nalgebra::{Matrix3, Matrix4, Vector3, Vector4};

/// Sines and cosines of the four joint angles, computed once (one `sin_cos` per angle).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Trig {
    pub s: [f64; 4],
    pub c: [f64; 4],
}

impl Trig {
    #[inline(always)]
    pub(crate) fn new(theta: &Vector4<f64>) -> Self {
        let (s, c) = crate::trig::sin_cos4([theta.x, theta.y, theta.z, theta.w]);
        Self { s, c }
    }
}

/// The frames a Jacobian needs: the shoulder rotation R1R2, the elbow P1, the end effector P and the
/// forearm direction in the elbow frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    /// R = Rz(θ1) Rx(θ2): orientation of the upper link.
    pub r12: Matrix3<f64>,
    /// Elbow P1 (eq. 12). Unit: \[m\].
    pub elbow: Vector3<f64>,
    /// End effector P (eq. 3). Unit: \[m\].
    pub p: Vector3<f64>,
}

impl Robot {
    #[inline(always)]
    pub(crate) fn chain(&self, t: &Trig) -> Chain {
        let [s1, s2, s3, s4] = t.s;
        let [c1, c2, c3, c4] = t.c;
        // Rz(θ1) Rx(θ2), column-major: x1 = (c1, s1, 0), y2 = (−s1c2, c1c2, s2), z2 = (s1s2, −c1s2, c2).
        let r12 = Matrix3::new(c1, -s1 * c2, s1 * s2, s1, c1 * c2, -c1 * s2, 0.0, s2, c2);
        // Forearm direction in the elbow frame: Rz(θ3) Ry(θ4) x̂ = (c3c4, s3c4, −s4).
        let d_local = Vector3::new(c3 * c4, s3 * c4, -s4);
        let elbow = r12.column(1) * self.l1();
        let p = elbow + r12 * d_local * self.l2();
        Chain { r12, elbow, p }
    }

    /// End-effector position P (eq. 3). Unit: \[m\]. `theta` are the joint angles θ1..θ4. Unit: \[rad\].
    ///
    /// # Errors
    /// [`KinError::NonFinite`] if an angle is not finite.
    pub fn fk(&self, theta: &Vector4<f64>) -> Result<Vector3<f64>, KinError> {
        check_finite("theta", theta.as_slice())?;
        Ok(self.chain(&Trig::new(theta)).p)
    }

    /// Elbow position P1 = (−L1 s1 c2, L1 c1 c2, L1 s2) (eq. 12). Unit: \[m\].
    ///
    /// # Errors
    /// [`KinError::NonFinite`] if an angle is not finite.
    pub fn elbow(&self, theta: &Vector4<f64>) -> Result<Vector3<f64>, KinError> {
        check_finite("theta", theta.as_slice())?;
        let (s1, c1) = theta.x.sin_cos();
        let (s2, c2) = theta.y.sin_cos();
        Ok(Vector3::new(-s1 * c2, c1 * c2, s2) * self.l1())
    }

    /// The full homogeneous end-effector transform T of eq. (2): rotation of the forearm frame and
    /// the position P (translation in metres).
    ///
    /// # Errors
    /// [`KinError::NonFinite`] if an angle is not finite.
    pub fn transform(&self, theta: &Vector4<f64>) -> Result<Matrix4<f64>, KinError> {
        check_finite("theta", theta.as_slice())?;
        let t = Trig::new(theta);
        let ch = self.chain(&t);
        let [_, _, s3, s4] = t.s;
        let [_, _, c3, c4] = t.c;
        // Rz(θ3) Ry(θ4) (eq. 1).
        let r34 = Matrix3::new(c3 * c4, -s3, c3 * s4, s3 * c4, c3, s3 * s4, -s4, 0.0, c4);
        let r = ch.r12 * r34;
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&ch.p);
        Ok(m)
    }

    /// End-effector positions for many configurations (one row per configuration).
    ///
    /// # Errors
    /// The first configuration's error, if any angle is not finite.
    pub fn fk_batch(&self, thetas: &[Vector4<f64>]) -> Result<Vec<Vector3<f64>>, KinError> {
        thetas.iter().map(|t| self.fk(t)).collect()
    }
}
