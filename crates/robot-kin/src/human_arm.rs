//! The patient's arm beside the robot: a model the redundancy search keeps the robot away from
//! (the interference check of Nelson et al. 2020, Fig. 16, turned into a constraint).

use crate::error::{check_finite, KinError};
use crate::interference::arm_with_lowest_elbow;
use crate::robot::Robot;
use nalgebra::{Vector3, Vector4};

/// A human arm whose hand holds the end effector.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum HumanArm {
    /// Shoulder position and segment lengths; at each waypoint the wrist is at the waypoint and the
    /// elbow hangs at its lowest point on the arm's own elbow circle ([`arm_with_lowest_elbow`]).
    Segments {
        /// Shoulder position. Unit: \[m\].
        shoulder: Vector3<f64>,
        /// Upper-arm length (shoulder–elbow). Unit: \[m\].
        upper_arm: f64,
        /// Forearm length (elbow–wrist). Unit: \[m\].
        forearm: f64,
    },
    /// A measured polyline (e.g. shoulder, elbow, wrist) per waypoint, ≥ 2 points each. Unit: \[m\].
    Measured(Vec<Vec<Vector3<f64>>>),
}

/// Radius of the ball about the end effector where robot and hand are meant to touch (the handle),
/// ignored by the clearance: 0.1 in the robot's units (L1 = L2 = 1), as in the Fig. 16 check.
pub const CONTACT_RADIUS: f64 = 0.1;

impl HumanArm {
    /// The synthetic arm of the Fig. 16 check: shoulder (0.1, 0.8, 0.9), upper arm 0.55, forearm
    /// 0.5, elbow hanging lowest. The paper's arm data (Vicon) is not published; this is a plausible
    /// stand-in in the robot's units (L1 = L2 = 1), labelled "synthetic" wherever it is shown.
    #[must_use]
    pub fn synthetic() -> Self {
        HumanArm::Segments {
            shoulder: Vector3::new(0.1, 0.8, 0.9),
            upper_arm: 0.55,
            forearm: 0.5,
        }
    }

    /// Checks the model once, before any search: finite, positive lengths, ≥ 2 points per polyline
    /// and, for a measured arm, one polyline per waypoint.
    ///
    /// # Errors
    /// [`KinError::NonFinite`], [`KinError::NonPositiveLength`], [`KinError::InvalidArgument`].
    pub fn check(&self, waypoints: usize) -> Result<(), KinError> {
        match self {
            HumanArm::Segments {
                shoulder,
                upper_arm,
                forearm,
            } => {
                check_finite("shoulder", shoulder.as_slice())?;
                Robot::new(*upper_arm, *forearm).map(|_| ())
            }
            HumanArm::Measured(lines) => {
                if lines.len() != waypoints {
                    return Err(KinError::InvalidArgument {
                        name: "arm",
                        value: lines.len() as f64,
                        reason: "a measured arm needs one polyline per waypoint",
                    });
                }
                for l in lines {
                    if l.len() < 2 {
                        return Err(KinError::InvalidArgument {
                            name: "arm",
                            value: l.len() as f64,
                            reason: "each arm polyline needs at least 2 points",
                        });
                    }
                    for p in l {
                        check_finite("arm point", p.as_slice())?;
                    }
                }
                Ok(())
            }
        }
    }

    /// The arm polyline at waypoint `index` with the hand at `hand`.
    ///
    /// # Errors
    /// [`KinError::Unreachable`] when a segment arm cannot reach `hand`; [`KinError::InvalidArgument`]
    /// for an index beyond a measured arm.
    pub fn polyline(
        &self,
        index: usize,
        hand: &Vector3<f64>,
    ) -> Result<Vec<Vector3<f64>>, KinError> {
        match self {
            HumanArm::Segments {
                shoulder,
                upper_arm,
                forearm,
            } => Ok(arm_with_lowest_elbow(shoulder, *upper_arm, *forearm, hand)?.to_vec()),
            HumanArm::Measured(lines) => {
                lines.get(index).cloned().ok_or(KinError::InvalidArgument {
                    name: "arm",
                    value: index as f64,
                    reason: "no measured polyline for this waypoint",
                })
            }
        }
    }

    /// Clearance between the robot at `theta` and the arm polyline `arm`, beyond the contact ball
    /// ([`Robot::clearance_beyond_contact`] with [`CONTACT_RADIUS`]); +∞ when nothing is left to
    /// compare. Unit: \[m\].
    ///
    /// # Errors
    /// As [`Robot::clearance_beyond_contact`].
    pub fn clearance(
        robot: &Robot,
        theta: &Vector4<f64>,
        arm: &[Vector3<f64>],
    ) -> Result<f64, KinError> {
        Ok(robot
            .clearance_beyond_contact(theta, arm, CONTACT_RADIUS)?
            .map_or(f64::INFINITY, |c| c.distance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_arm_reaches_the_paper_line_and_checks_its_input() {
        let arm = HumanArm::synthetic();
        arm.check(11).unwrap();
        let p = Vector3::new(0.4, 0.4, 0.4);
        let line = arm.polyline(0, &p).unwrap();
        assert_eq!(line.len(), 3);
        assert!((line[2] - p).norm() < 1e-12);
        let bad = HumanArm::Measured(vec![vec![Vector3::zeros()]]);
        assert!(bad.check(1).is_err());
        let ok = HumanArm::Measured(vec![vec![Vector3::zeros(), Vector3::x()]; 2]);
        assert!(ok.check(3).is_err() && ok.check(2).is_ok());
        let nan = HumanArm::Segments {
            shoulder: Vector3::new(f64::NAN, 0.0, 0.0),
            upper_arm: 1.0,
            forearm: 1.0,
        };
        assert!(nan.check(1).is_err());
    }
}
