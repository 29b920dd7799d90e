//! Interference between the robot's links and a human arm (Nelson et al. 2020, Fig. 16): minimum
//! distance between the segments O–P1, P1–P and the segments of a shoulder–elbow–wrist polyline.

use crate::error::{check_finite, KinError};
use crate::robot::Robot;
use nalgebra::{Vector3, Vector4};

/// The closest pair found between the robot and the arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// Minimum distance. Unit: \[m\].
    pub distance: f64,
    /// Closest point on the robot. Unit: \[m\].
    pub on_robot: Vector3<f64>,
    /// Closest point on the arm. Unit: \[m\].
    pub on_arm: Vector3<f64>,
    /// Robot link: 0 = upper link O–P1, 1 = forearm P1–P.
    pub robot_link: usize,
    /// Arm segment index (0 = first pair of polyline points).
    pub arm_segment: usize,
}

/// Closest points between segments [p0, p1] and [q0, q1] (Ericson, *Real-Time Collision Detection*,
/// §5.1.9), robust to degenerate (zero-length) and parallel segments.
pub fn segment_closest_points(
    p0: &Vector3<f64>,
    p1: &Vector3<f64>,
    q0: &Vector3<f64>,
    q1: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-300;
    let (s, t);
    if a <= eps && e <= eps {
        return (*p0, *q0);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    (p0 + d1 * s, q0 + d2 * t)
}

impl Robot {
    /// Minimum distance between the robot at `theta` (links O–P1 and P1–P) and a human arm given as
    /// a polyline (e.g. shoulder, elbow, wrist).
    ///
    /// # Errors
    /// [`KinError::NonFinite`]; [`KinError::InvalidArgument`] for fewer than 2 arm points.
    pub fn clearance(
        &self,
        theta: &Vector4<f64>,
        arm: &[Vector3<f64>],
    ) -> Result<Clearance, KinError> {
        for p in arm {
            check_finite("arm point", p.as_slice())?;
        }
        if arm.len() < 2 {
            return Err(KinError::InvalidArgument {
                name: "arm",
                value: arm.len() as f64,
                reason: "the arm polyline needs at least 2 points",
            });
        }
        let o = Vector3::zeros();
        let p1 = self.elbow(theta)?;
        let p = self.fk(theta)?;
        let links = [(o, p1), (p1, p)];
        let mut best: Option<Clearance> = None;
        for (li, (a, b)) in links.iter().enumerate() {
            for (si, w) in arm.windows(2).enumerate() {
                if let [q0, q1] = w {
                    let (x, y) = segment_closest_points(a, b, q0, q1);
                    let d = (x - y).norm();
                    if best.is_none_or(|c| d < c.distance) {
                        best = Some(Clearance {
                            distance: d,
                            on_robot: x,
                            on_arm: y,
                            robot_link: li,
                            arm_segment: si,
                        });
                    }
                }
            }
        }
        best.ok_or(KinError::InvalidArgument {
            name: "arm",
            value: arm.len() as f64,
            reason: "no arm segment",
        })
    }
}

/// The part of segment [a, b] outside the open ball of radius `r` about `c` nearest `a`'s end, when
/// `b` is inside the ball: the segment is cut where it enters the ball. `None` if it lies wholly inside.
fn clip_end(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
    r: f64,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let inside = |p: &Vector3<f64>| (p - c).norm() < r;
    if !inside(b) {
        return Some((*a, *b));
    }
    if inside(a) {
        return None;
    }
    // |a + t (b − a) − c| = r for the smallest t ∈ [0, 1].
    let d = b - a;
    let f = a - c;
    let (qa, qb, qc) = (d.dot(&d), 2.0 * f.dot(&d), f.dot(&f) - r * r);
    let disc = (qb * qb - 4.0 * qa * qc).max(0.0);
    let t = ((-qb - disc.sqrt()) / (2.0 * qa)).clamp(0.0, 1.0);
    Some((*a, a + d * t))
}

impl Robot {
    /// Like [`Robot::clearance`], but ignoring everything within `contact_radius` of the end effector,
    /// where robot and patient are meant to touch (the handle): the paper's Fig. 16 check that "the
    /// robot elbow and arm segments" avoid the human arm. Segments ending inside that ball are cut at
    /// its surface. Returns `None` when nothing is left to compare.
    ///
    /// # Errors
    /// As [`Robot::clearance`]; [`KinError::InvalidArgument`] for a negative or non-finite radius.
    pub fn clearance_beyond_contact(
        &self,
        theta: &Vector4<f64>,
        arm: &[Vector3<f64>],
        contact_radius: f64,
    ) -> Result<Option<Clearance>, KinError> {
        if !(contact_radius >= 0.0 && contact_radius.is_finite()) {
            return Err(KinError::InvalidArgument {
                name: "contact_radius",
                value: contact_radius,
                reason: "must be finite and ≥ 0 m",
            });
        }
        for p in arm {
            check_finite("arm point", p.as_slice())?;
        }
        let o = Vector3::zeros();
        let p1 = self.elbow(theta)?;
        let p = self.fk(theta)?;
        let links = [
            clip_end(&o, &p1, &p, contact_radius),
            clip_end(&p1, &p, &p, contact_radius),
        ];
        let mut best: Option<Clearance> = None;
        for (li, link) in links.iter().enumerate() {
            let Some((a, b)) = link else { continue };
            for (si, w) in arm.windows(2).enumerate() {
                let [q0, q1] = w else { continue };
                // Cut the arm segment at the ball from whichever end lies inside it.
                let seg = if (q0 - p).norm() < contact_radius {
                    clip_end(q1, q0, &p, contact_radius).map(|(x, y)| (y, x))
                } else {
                    clip_end(q0, q1, &p, contact_radius)
                };
                let Some((q0, q1)) = seg else { continue };
                let (x, y) = segment_closest_points(a, b, &q0, &q1);
                let d = (x - y).norm();
                if best.is_none_or(|c| d < c.distance) {
                    best = Some(Clearance {
                        distance: d,
                        on_robot: x,
                        on_arm: y,
                        robot_link: li,
                        arm_segment: si,
                    });
                }
            }
        }
        Ok(best)
    }
}

/// A human arm (shoulder, elbow, wrist) whose wrist is at `hand`, with the elbow hanging at its lowest
/// point on the arm's own elbow circle — the posture gravity favours. The same circle construction as
/// the robot's (eqs. 5–10, Nelson et al. 2020) with the shoulder as the base; lengths in metres.
/// The paper's Fig. 16 uses measured (Vicon) arm data, which is not published: this is a plausible
/// synthetic stand-in, and is labelled so wherever it is shown.
///
/// # Errors
/// [`KinError::NonPositiveLength`] for a segment length ≤ 0, [`KinError::Unreachable`] if the hand is
/// out of the arm's reach, [`KinError::NonFinite`] for non-finite input.
pub fn arm_with_lowest_elbow(
    shoulder: &Vector3<f64>,
    upper_arm: f64,
    forearm: f64,
    hand: &Vector3<f64>,
) -> Result<[Vector3<f64>; 3], KinError> {
    check_finite("shoulder", shoulder.as_slice())?;
    let arm = Robot::new(upper_arm, forearm)?;
    let circle = arm.elbow_circle(&(hand - shoulder))?;
    // ψ = 0 is the highest elbow (ElbowCircle); ψ = π the lowest.
    let elbow = shoulder + circle.point(std::f64::consts::PI);
    Ok([*shoulder, elbow, *hand])
}
