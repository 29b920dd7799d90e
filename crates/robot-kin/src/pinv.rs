//! Redundancy resolution by the Jacobian pseudoinverse along a path (eq. 4, Nelson et al. 2020),
//! with a Newton correction on the position error so the end effector never drifts, and motion in
//! the null space (the self-motion of the elbow about OP).

use crate::error::{check_finite, KinError};
use crate::jacobian::{null_space, Space};
use crate::robot::Robot;
use nalgebra::{Matrix3, Matrix3x4, Matrix4x3, Vector3, Vector4};

/// Most predictor steps one segment may take (a bound on the work a tiny `max_step` can ask for).
const MAX_SUBSTEPS: f64 = 1e6;

/// Options of the pseudoinverse tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinvOptions {
    /// Largest Cartesian step of one predictor update; longer segments are subdivided. Unit: \[m\].
    pub max_step: f64,
    /// Newton stops when |P − fk(θ)| is below this. Unit: \[m\].
    pub tolerance: f64,
    /// Newton iterations allowed per waypoint.
    pub max_newton: usize,
    /// The Jacobian whose minimum-norm step is taken: θ (the paper's eq. 4) or ϕ.
    pub space: Space,
}

impl Default for PinvOptions {
    fn default() -> Self {
        Self {
            max_step: 0.01,
            tolerance: 1e-13,
            max_newton: 30,
            space: Space::Joint,
        }
    }
}

/// How a tracked path ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackStatus {
    /// Every waypoint reached within the tolerance.
    Converged,
    /// Newton stopped at the iteration limit at some waypoint; `max_error` says how far off.
    MaxIterations,
}

/// Result of [`Robot::ik_pinv_path`].
#[derive(Debug, Clone, PartialEq)]
pub struct PinvPath {
    /// θ at each waypoint. Unit: \[rad\].
    pub theta: Vec<Vector4<f64>>,
    /// Largest |P − fk(θ)| over the waypoints after correction. Unit: \[m\].
    pub max_error: f64,
    /// Newton iterations spent in total.
    pub iterations: usize,
    /// Whether every waypoint met the tolerance.
    pub status: TrackStatus,
}

/// J⁺ = Jᵀ (J Jᵀ)⁻¹ (eq. 4), or a [`KinError::Singular`] when J Jᵀ is (numerically) singular.
pub fn pseudoinverse(j: &Matrix3x4<f64>) -> Result<Matrix4x3<f64>, KinError> {
    let jjt: Matrix3<f64> = j * j.transpose();
    let scale = jjt.trace().abs().max(f64::MIN_POSITIVE);
    let det = jjt.determinant();
    match jjt.cholesky() {
        Some(ch) if det > 1e-24 * scale.powi(3) => Ok(j.transpose() * ch.inverse()),
        _ => Err(KinError::Singular {
            what: "J Jᵀ (pseudoinverse)",
            condition: crate::jacobian::condition_number(j),
        }),
    }
}

impl Robot {
    /// Newton on the position error from `theta` towards `target`, minimum-norm steps.
    fn correct(
        &self,
        theta: &mut Vector4<f64>,
        target: &Vector3<f64>,
        opts: &PinvOptions,
    ) -> Result<(f64, usize), KinError> {
        let m = crate::differential::dtheta_dphi();
        for it in 0..=opts.max_newton {
            let (p, j) = self.fk_jacobian(theta, opts.space)?;
            let err = target - p;
            let e = err.norm();
            if e <= opts.tolerance || it == opts.max_newton {
                return Ok((e, it));
            }
            let step = pseudoinverse(&j)? * err;
            *theta += match opts.space {
                Space::Joint => step,
                Space::Input => m * step,
            };
        }
        Ok((f64::INFINITY, opts.max_newton))
    }

    /// Tracks `points` from `theta0` by the pseudoinverse (eq. 4), subdividing each segment into steps
    /// of at most `opts.max_step` and correcting by Newton at every waypoint, so the result does not
    /// drift. `theta0` should place the end effector at `points[0]`; it is corrected there first.
    ///
    /// # Errors
    /// [`KinError::NonFinite`] in the inputs, [`KinError::Unreachable`] for a waypoint outside the
    /// workspace, [`KinError::InvalidArgument`] for bad options or an empty path, and
    /// [`KinError::Singular`] if the path runs through a singular configuration.
    pub fn ik_pinv_path(
        &self,
        points: &[Vector3<f64>],
        theta0: &Vector4<f64>,
        opts: &PinvOptions,
    ) -> Result<PinvPath, KinError> {
        check_finite("theta0", theta0.as_slice())?;
        if points.is_empty() {
            return Err(KinError::InvalidArgument {
                name: "points",
                value: 0.0,
                reason: "need at least one waypoint",
            });
        }
        if !(opts.max_step > 0.0 && opts.max_step.is_finite()) {
            return Err(KinError::InvalidArgument {
                name: "max_step",
                value: opts.max_step,
                reason: "must be finite and > 0",
            });
        }
        if !(opts.tolerance > 0.0 && opts.tolerance.is_finite()) {
            return Err(KinError::InvalidArgument {
                name: "tolerance",
                value: opts.tolerance,
                reason: "must be finite and > 0",
            });
        }
        for p in points {
            self.elbow_circle(p)?; // finite and reachable, before any iteration
        }
        let m = crate::differential::dtheta_dphi();
        let mut theta = *theta0;
        let mut out = Vec::with_capacity(points.len());
        let (mut max_error, mut iterations) = (0.0_f64, 0_usize);
        let mut prev: Option<Vector3<f64>> = None;
        for target in points {
            if let Some(from) = prev {
                let seg = target - from;
                let steps = (seg.norm() / opts.max_step).ceil().max(1.0);
                if steps > MAX_SUBSTEPS {
                    return Err(KinError::InvalidArgument {
                        name: "max_step",
                        value: opts.max_step,
                        reason: "a segment would need more than 10⁶ predictor steps",
                    });
                }
                let n = steps as usize;
                for _ in 0..n {
                    // Predictor: Δθ = J⁺ ΔP (eq. 4).
                    let (_, j) = self.fk_jacobian(&theta, opts.space)?;
                    let step = pseudoinverse(&j)? * (seg / n as f64);
                    theta += match opts.space {
                        Space::Joint => step,
                        Space::Input => m * step,
                    };
                }
            }
            let (e, it) = self.correct(&mut theta, target, opts)?;
            max_error = max_error.max(e);
            iterations += it;
            out.push(theta);
            prev = Some(*target);
        }
        let status = if max_error <= opts.tolerance {
            TrackStatus::Converged
        } else {
            TrackStatus::MaxIterations
        };
        Ok(PinvPath {
            theta: out,
            max_error,
            iterations,
            status,
        })
    }

    /// Self-motion: moves `theta` by `step` radians (arc length in joint space) along the null space
    /// of J_θ, then corrects by Newton so the end effector stays where it was. The elbow turns about
    /// OP; the sign follows [`null_space`].
    ///
    /// # Errors
    /// [`KinError::NonFinite`]; [`KinError::Singular`] at a singular configuration.
    pub fn null_space_motion(
        &self,
        theta: &Vector4<f64>,
        step: f64,
    ) -> Result<Vector4<f64>, KinError> {
        check_finite("step", &[step])?;
        let (p, j) = self.fk_jacobian(theta, Space::Joint)?;
        let mut t = theta + null_space(&j)? * step;
        self.correct(&mut t, &p, &PinvOptions::default())?;
        Ok(t)
    }
}
