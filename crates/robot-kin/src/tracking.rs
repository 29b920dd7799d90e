//! Closed-form tracking of a path with a constrained elbow: the elbow kept in a plane (the paper's
//! z = 0 case, Fig. 12, Nelson et al. 2020) or at prescribed angles ψ.

use crate::error::KinError;
use crate::ik::{IkBranch, Sign};
use crate::robot::Robot;
use nalgebra::{Vector3, Vector4};

/// One tracked waypoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedPoint {
    /// Joint angles θ. Unit: \[rad\].
    pub theta: Vector4<f64>,
    /// Elbow angle ψ on the elbow circle. Unit: \[rad\].
    pub psi: f64,
    /// Elbow position P1. Unit: \[m\].
    pub elbow: Vector3<f64>,
}

impl Robot {
    /// Tracks `points` with elbow coordinate `axis` (0 = x, 1 = y, 2 = z) held at `value`.
    /// `first_root` picks the elbow at the first waypoint ([`Sign::Positive`]: the larger ψ); after
    /// that each waypoint takes the root nearest the previous elbow, so the elbow moves continuously.
    ///
    /// # Errors
    /// As [`Robot::ik_elbow_coordinate`], for the first waypoint that fails.
    pub fn ik_plane_path(
        &self,
        points: &[Vector3<f64>],
        axis: usize,
        value: f64,
        first_root: Sign,
        branch: IkBranch,
    ) -> Result<Vec<TrackedPoint>, KinError> {
        let mut out: Vec<TrackedPoint> = Vec::with_capacity(points.len());
        for p in points {
            let circle = self.elbow_circle(p)?;
            let roots = circle.angles_with_coordinate(axis, value)?;
            let psi = match out.last() {
                None => match first_root {
                    Sign::Positive => roots[0],
                    Sign::Negative => roots[1],
                },
                Some(prev) => {
                    let d = |psi: f64| (circle.point(psi) - prev.elbow).norm();
                    if d(roots[0]) <= d(roots[1]) {
                        roots[0]
                    } else {
                        roots[1]
                    }
                }
            };
            let elbow = circle.point(psi);
            out.push(TrackedPoint {
                theta: self.ik_unchecked(p, &elbow, branch),
                psi,
                elbow,
            });
        }
        Ok(out)
    }

    /// The paper's Fig. 12 solution: the elbow in the horizontal plane z = 0 along `points`.
    ///
    /// Of the two elbows in that plane the paper's figure does not say which it drew; this takes the
    /// root with the smaller ψ ([`Sign::Negative`]), which for the paper's line puts the upper link
    /// near the robot's home direction +y (θ1 ≈ 0.57 → −0.05 rad); the other root mirrors it
    /// across the plane x = y. [`Robot::ik_plane_path`] gives either.
    ///
    /// # Errors
    /// As [`Robot::ik_plane_path`].
    pub fn ik_z0_path(&self, points: &[Vector3<f64>]) -> Result<Vec<TrackedPoint>, KinError> {
        self.ik_plane_path(points, 2, 0.0, Sign::Negative, IkBranch::PRIMARY)
    }

    /// Tracks `points` with the elbow at the given angles `psis` (one per waypoint).
    ///
    /// # Errors
    /// [`KinError::InvalidArgument`] if the lengths differ; as [`Robot::ik`] otherwise.
    pub fn ik_psi_path(
        &self,
        points: &[Vector3<f64>],
        psis: &[f64],
        branch: IkBranch,
    ) -> Result<Vec<TrackedPoint>, KinError> {
        if points.len() != psis.len() {
            return Err(KinError::InvalidArgument {
                name: "psis",
                value: psis.len() as f64,
                reason: "need one ψ per waypoint",
            });
        }
        points
            .iter()
            .zip(psis)
            .map(|(p, &psi)| {
                let circle = self.elbow_circle(p)?;
                let theta = self.ik(p, psi, branch)?;
                Ok(TrackedPoint {
                    theta,
                    psi,
                    elbow: circle.point(psi),
                })
            })
            .collect()
    }
}
