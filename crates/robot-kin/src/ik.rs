//! Closed-form inverse kinematics by the elbow circle (eqs. 11–16, Nelson et al. 2020).
//!
//! With the elbow P1 chosen, (θ1, θ2) follow from P1 = (−L1 s1 c2, L1 c1 c2, L1 s2) (eq. 12) and
//! (θ3, θ4) from the forearm direction expressed in the upper-link frame, (c3 c4, s3 c4, −s4)
//! (eqs. 15–16 after the paper's elimination). atan2 throughout, never a bare atan.

use crate::elbow_circle::ElbowCircle;
use crate::error::{check_finite, KinError};
use crate::robot::Robot;
use nalgebra::{Matrix3, Vector3, Vector4};

/// Sign of a cosine that the closed form cannot see: each differential has two solutions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sign {
    /// cos ≥ 0: the principal value of the paper's arcsin (eqs. 14, 16).
    #[default]
    Positive,
    /// cos < 0: θ → π − θ, with the companion angle shifted by π.
    Negative,
}

/// Which of the four closed-form solutions: the sign of cos θ2 (base differential) and of cos θ4
/// (elbow differential). [`IkBranch::PRIMARY`] is the paper's (eqs. 13–16 with principal arcsines).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IkBranch {
    /// Sign of cos θ2.
    pub shoulder: Sign,
    /// Sign of cos θ4.
    pub wrist: Sign,
}

impl IkBranch {
    /// cos θ2 ≥ 0 and cos θ4 ≥ 0: the paper's solution.
    pub const PRIMARY: Self = Self {
        shoulder: Sign::Positive,
        wrist: Sign::Positive,
    };

    /// Branch by index 0..=3: bit 0 flips the shoulder (θ2), bit 1 the wrist (θ4).
    ///
    /// # Errors
    /// [`KinError::InvalidArgument`] for an index above 3.
    pub fn from_index(i: u32) -> Result<Self, KinError> {
        if i > 3 {
            return Err(KinError::InvalidArgument {
                name: "branch",
                value: f64::from(i),
                reason: "must be 0, 1, 2 or 3",
            });
        }
        let s = |bit: u32| {
            if i & bit == 0 {
                Sign::Positive
            } else {
                Sign::Negative
            }
        };
        Ok(Self {
            shoulder: s(1),
            wrist: s(2),
        })
    }
}

/// Tolerance (relative to the link lengths) for an explicit elbow to count as on the circle.
const ELBOW_TOL: f64 = 1e-9;

fn signed(sign: Sign) -> f64 {
    match sign {
        Sign::Positive => 1.0,
        Sign::Negative => -1.0,
    }
}

impl Robot {
    /// θ for target `p` with the elbow at angle `psi` on the elbow circle (see [`ElbowCircle`] for
    /// the ψ convention). Unit: \[rad\].
    ///
    /// # Errors
    /// [`KinError::NonFinite`], [`KinError::Unreachable`], or [`KinError::Singular`] for P = O.
    pub fn ik(
        &self,
        p: &Vector3<f64>,
        psi: f64,
        branch: IkBranch,
    ) -> Result<Vector4<f64>, KinError> {
        check_finite("psi", &[psi])?;
        let circle = self.elbow_circle(p)?;
        Ok(self.ik_unchecked(p, &circle.point(psi), branch))
    }

    /// θ for target `p` with an explicit elbow point `elbow` (eqs. 13–16).
    ///
    /// # Errors
    /// [`KinError::NonFinite`]; [`KinError::Unreachable`] for `p`; [`KinError::ElbowOffCircle`] if
    /// |OP1| ≠ L1 or |P1P| ≠ L2 beyond 1e-9 (L1 + L2).
    pub fn ik_elbow(
        &self,
        p: &Vector3<f64>,
        elbow: &Vector3<f64>,
        branch: IkBranch,
    ) -> Result<Vector4<f64>, KinError> {
        check_finite("elbow", elbow.as_slice())?;
        self.elbow_circle(p)?;
        let upper_error = elbow.norm() - self.l1();
        let fore_error = (p - elbow).norm() - self.l2();
        let tol = ELBOW_TOL * (self.l1() + self.l2());
        if upper_error.abs() > tol || fore_error.abs() > tol {
            return Err(KinError::ElbowOffCircle {
                elbow: [elbow.x, elbow.y, elbow.z],
                upper_error,
                fore_error,
            });
        }
        Ok(self.ik_unchecked(p, elbow, branch))
    }

    /// θ for target `p` with one elbow coordinate fixed (`axis` 0 = x, 1 = y, 2 = z), the paper's
    /// construction of §4. `root` picks one of the two elbows ([`Sign::Positive`]: the larger ψ).
    /// Returns θ and the elbow's ψ.
    ///
    /// # Errors
    /// As [`Robot::elbow_circle`], plus [`KinError::NoElbowRoot`] when no elbow has that coordinate.
    pub fn ik_elbow_coordinate(
        &self,
        p: &Vector3<f64>,
        axis: usize,
        value: f64,
        root: Sign,
        branch: IkBranch,
    ) -> Result<(Vector4<f64>, f64), KinError> {
        let circle = self.elbow_circle(p)?;
        let [plus, minus] = circle.angles_with_coordinate(axis, value)?;
        let psi = match root {
            Sign::Positive => plus,
            Sign::Negative => minus,
        };
        Ok((self.ik_unchecked(p, &circle.point(psi), branch), psi))
    }

    /// The elbow angle ψ of configuration `theta` on the elbow circle of its own end effector.
    ///
    /// # Errors
    /// [`KinError::NonFinite`]; [`KinError::Singular`] when the end effector is at the base.
    pub fn psi_of(&self, theta: &Vector4<f64>) -> Result<f64, KinError> {
        let p = self.fk(theta)?;
        let circle: ElbowCircle = self.elbow_circle(&p)?;
        Ok(circle.angle_of(&self.elbow(theta)?))
    }

    /// Eqs. (13)–(16) with atan2 and both branches; the inputs are known to be consistent.
    pub(crate) fn ik_unchecked(
        &self,
        p: &Vector3<f64>,
        elbow: &Vector3<f64>,
        branch: IkBranch,
    ) -> Vector4<f64> {
        let (l1, l2) = (self.l1(), self.l2());
        // Eq. (14): s2 = P1z / L1; the branch sets the sign of c2.
        let s2 = (elbow.z / l1).clamp(-1.0, 1.0);
        let k2 = signed(branch.shoulder);
        let c2 = k2 * (1.0 - s2 * s2).max(0.0).sqrt();
        let theta2 = s2.atan2(c2);
        // Eq. (13): θ1 = atan2(−P1x, P1y) for c2 > 0 (sign-corrected for c2 < 0). At the shoulder
        // singularity (elbow on the z axis) θ1 is free: take 0.
        let horiz = elbow.x.hypot(elbow.y);
        let theta1 = if horiz <= 1e-14 * l1 {
            0.0
        } else {
            (-k2 * elbow.x).atan2(k2 * elbow.y)
        };
        let (s1, c1) = theta1.sin_cos();
        let r12 = Matrix3::new(c1, -s1 * c2, s1 * s2, s1, c1 * c2, -c1 * s2, 0.0, s2, c2);
        // Forearm direction in the upper-link frame: (c3 c4, s3 c4, −s4) = R12ᵀ (P − P1) / L2.
        let d = r12.transpose() * (p - elbow) / l2;
        // Eq. (16): s4 = −d_z; the branch sets the sign of c4.
        let s4 = (-d.z).clamp(-1.0, 1.0);
        let k4 = signed(branch.wrist);
        let c4 = k4 * (1.0 - s4 * s4).max(0.0).sqrt();
        let theta4 = s4.atan2(c4);
        // Eq. (15): θ3 = atan2(d_y, d_x) (sign-corrected for c4 < 0); free at the wrist singularity.
        let theta3 = if d.x.hypot(d.y) <= 1e-14 {
            0.0
        } else {
            (k4 * d.y).atan2(k4 * d.x)
        };
        Vector4::new(theta1, theta2, theta3, theta4)
    }
}
