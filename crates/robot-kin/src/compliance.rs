//! Cartesian compliance from joint (or actuator) compliances (eqs. 20–23, Nelson et al. 2020) and the
//! conservative congruence term under an end-effector load, which the paper neglects.

use crate::error::{check_finite, KinError};
use crate::jacobian::Space;
use crate::robot::Robot;
use nalgebra::{Matrix3, Matrix3x4, Matrix4, SymmetricEigen, Vector3, Vector4};

/// C_g = J diag(c) Jᵀ (eq. 23) for compliances `c` (one per column of J). Unit of C_g: \[m/N\] when
/// c is in \[rad/(N·m)\].
///
/// # Errors
/// [`KinError::NonFinite`] for a non-finite entry, [`KinError::InvalidArgument`] for a negative
/// compliance.
pub fn compliance(j: &Matrix3x4<f64>, c: &Vector4<f64>) -> Result<Matrix3<f64>, KinError> {
    check_finite("jacobian", j.as_slice())?;
    check_finite("c", c.as_slice())?;
    if let Some(&bad) = c.iter().find(|&&x| x < 0.0) {
        return Err(KinError::InvalidArgument {
            name: "c",
            value: bad,
            reason: "compliances must be ≥ 0",
        });
    }
    Ok(compliance_unchecked(j, c))
}

/// C_g = Σᵢ cᵢ jᵢ jᵢᵀ without checks (the hot-loop form; C_g is linear in c).
#[inline]
pub fn compliance_unchecked(j: &Matrix3x4<f64>, c: &Vector4<f64>) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for i in 0..4 {
        let col = j.column(i);
        m += col * col.transpose() * c[i];
    }
    m
}

/// The compliance ellipsoid: eigenvalues (ascending) and principal axes of a symmetric C_g.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplianceEllipsoid {
    /// λ1 ≤ λ2 ≤ λ3. Unit: \[m/N\].
    pub eigenvalues: Vector3<f64>,
    /// Unit principal axes, column k for eigenvalue k.
    pub axes: Matrix3<f64>,
}

/// The symmetric part of `m` and its eigen-decomposition with eigenvalues ascending (axes in the
/// same order, one per column): the one sorted decomposition of the crate.
pub(crate) fn sorted_eigen(m: &Matrix3<f64>) -> (Matrix3<f64>, Vector3<f64>, Matrix3<f64>) {
    let sym = (m + m.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let eigenvalues = Vector3::from_fn(|k, _| eig.eigenvalues[idx[k]]);
    let axes = Matrix3::from_columns(&idx.map(|i| eig.eigenvectors.column(i).into_owned()));
    (sym, eigenvalues, axes)
}

impl ComplianceEllipsoid {
    /// Eigen-decomposition of the symmetric part of `c_g`.
    ///
    /// # Errors
    /// [`KinError::NonFinite`] for a non-finite entry.
    pub fn new(c_g: &Matrix3<f64>) -> Result<Self, KinError> {
        check_finite("compliance", c_g.as_slice())?;
        let (_, eigenvalues, axes) = sorted_eigen(c_g);
        Ok(Self { eigenvalues, axes })
    }

    /// Aspect ratio λmax/λmin ≥ 1 (infinite when C_g is singular): the paper's Figs. 15 and 18.
    pub fn aspect_ratio(&self) -> f64 {
        let (lo, hi) = (self.eigenvalues.x, self.eigenvalues.z);
        if lo <= hi * f64::EPSILON || lo <= 0.0 {
            f64::INFINITY
        } else {
            hi / lo
        }
    }

    /// Angle in [0, π/2] between principal axis `k` (0 = softest ... 2 = most compliant) and a
    /// direction (its sign is irrelevant). Unit: \[rad\].
    ///
    /// # Errors
    /// [`KinError::InvalidArgument`] for `k` > 2 or a zero/non-finite direction.
    pub fn angle_to(&self, k: usize, direction: &Vector3<f64>) -> Result<f64, KinError> {
        if k > 2 {
            return Err(KinError::InvalidArgument {
                name: "k",
                value: k as f64,
                reason: "axis index must be 0, 1 or 2",
            });
        }
        let d = unit(direction)?;
        Ok(self.axes.column(k).dot(&d).abs().min(1.0).acos())
    }

    /// The paper's alignment objective (Fig. 14): the angle between `direction` and the nearer of
    /// the two most compliant axes (largest eigenvalues). Unit: \[rad\].
    ///
    /// # Errors
    /// [`KinError::InvalidArgument`] for a zero or non-finite direction.
    pub fn misalignment(&self, direction: &Vector3<f64>) -> Result<f64, KinError> {
        Ok(self
            .angle_to(1, direction)?
            .min(self.angle_to(2, direction)?))
    }
}

/// `v / |v|`, or an error for a zero or non-finite vector.
pub(crate) fn unit(v: &Vector3<f64>) -> Result<Vector3<f64>, KinError> {
    check_finite("direction", v.as_slice())?;
    let n = v.norm();
    if n <= f64::MIN_POSITIVE || !n.is_finite() {
        return Err(KinError::InvalidArgument {
            name: "direction",
            value: n,
            reason: "must be a non-zero vector",
        });
    }
    Ok(v / n)
}

impl Robot {
    /// C_g at configuration `theta` for compliances `c` in `space` (eq. 23).
    ///
    /// # Errors
    /// As [`Robot::jacobian`] and [`compliance`].
    pub fn compliance(
        &self,
        theta: &Vector4<f64>,
        c: &Vector4<f64>,
        space: Space,
    ) -> Result<Matrix3<f64>, KinError> {
        compliance(&self.jacobian(theta, space)?, c)
    }

    /// Hessian of F·P(q) in `space`: K_G = ∂(Jᵀ F)/∂q, the conservative congruence (geometric
    /// stiffness) term of a constant end-effector force `force` \[N\]. Unit: \[N·m/rad\].
    ///
    /// For revolute joints with columns jᵢ = aᵢ × (P − oᵢ): ∂jᵢ/∂q_k = a_k × jᵢ for k ≤ i and
    /// aᵢ × j_k for k > i, so K_G(i, k) = F · (a_min × j_max). In ϕ it is Mᵀ K_G M with M = ∂θ/∂ϕ.
    ///
    /// # Errors
    /// [`KinError::NonFinite`] in `theta` or `force`.
    pub fn geometric_stiffness(
        &self,
        theta: &Vector4<f64>,
        force: &Vector3<f64>,
        space: Space,
    ) -> Result<Matrix4<f64>, KinError> {
        check_finite("theta", theta.as_slice())?;
        check_finite("force", force.as_slice())?;
        let t = crate::fk::Trig::new(theta);
        let ch = self.chain(&t);
        let ax = self.axes(&t, &ch);
        let j = Robot::jacobian_from(&ax, Space::Joint);
        let mut kg = Matrix4::zeros();
        for i in 0..4 {
            for k in 0..4 {
                let (lo, hi) = if i <= k { (i, k) } else { (k, i) };
                let jh: Vector3<f64> = j.column(hi).into();
                kg[(i, k)] = force.dot(&ax.a[lo].cross(&jh));
            }
        }
        Ok(match space {
            Space::Joint => kg,
            Space::Input => {
                let m = crate::differential::dtheta_dphi();
                m.transpose() * kg * m
            }
        })
    }

    /// Cartesian compliance under a constant end-effector load: δP = J (K − K_G)⁻¹ Jᵀ δF with
    /// K = diag(1/c). With `force` = 0 this is eq. (23). The load softens or stiffens the robot.
    ///
    /// # Errors
    /// As [`compliance`]; [`KinError::InvalidArgument`] for a zero compliance (infinitely stiff
    /// joints have no K here); [`KinError::Singular`] if K − K_G is not positive definite (the load
    /// buckles the compliant robot).
    pub fn loaded_compliance(
        &self,
        theta: &Vector4<f64>,
        c: &Vector4<f64>,
        force: &Vector3<f64>,
        space: Space,
    ) -> Result<Matrix3<f64>, KinError> {
        let j = self.jacobian(theta, space)?;
        compliance(&j, c)?;
        if let Some(&bad) = c.iter().find(|&&x| x <= 0.0) {
            return Err(KinError::InvalidArgument {
                name: "c",
                value: bad,
                reason: "compliances must be > 0 under a load",
            });
        }
        let k = Matrix4::from_diagonal(&c.map(|x| 1.0 / x));
        let kg = self.geometric_stiffness(theta, force, space)?;
        let eff = k - kg;
        let eff = (eff + eff.transpose()) * 0.5;
        match eff.cholesky() {
            Some(ch) => Ok(j * ch.inverse() * j.transpose()),
            None => Err(KinError::Singular {
                what: "K − K_G (load beyond the stability limit)",
                condition: f64::INFINITY,
            }),
        }
    }
}
