//! The workspace atlas: for each task point, the elbow angle ψ (on the elbow circle of eqs 5–10,
//! Nelson et al. 2020) whose certified isotropy optimum κ* (the convex SDP of §5, eq 23:
//! maximise λmin/λmax of C_g = J diag(c) Jᵀ) is lowest among the ψ of a uniform grid that keep the
//! robot clear of the patient's arm, with that ψ's compliances c, clearance and cond(J).
//!
//! The points are independent: [`atlas`] runs them over a rayon pool (`threads` workers, or the
//! global pool). Each point costs `psi_count` certified solves (≈ 7 µs each on one core) plus one
//! practical second-stage solve (the ε-optimal, most central c at the chosen ψ).
//!
//! A point the robot cannot reach, or where no ψ of the grid is clear of the arm with a certified
//! solve, is reported in [`AtlasPoint::status`], never as a silent NaN.

use crate::jacobian::{condition_number, Space};
use crate::shaping::{self, Bounds, ShapingError};
use crate::{IkBranch, Robot};
use nalgebra::{Vector3, Vector4};
use rayon::prelude::*;

/// What the atlas does at each point.
#[derive(Debug, Clone, PartialEq)]
pub struct AtlasOptions {
    /// Number of ψ on the uniform grid over [−π, π) (≥ 1).
    pub psi_count: usize,
    /// Compliance bounds of every actuator.
    pub bounds: Bounds,
    /// ε of the practical second stage at the chosen ψ (κ within (1 + ε) of κ*).
    pub epsilon: f64,
    /// IK branch used for every ψ.
    pub branch: IkBranch,
    /// The patient's arm as a polyline (≥ 2 points), fixed for all task points; `None`: no arm.
    pub arm: Option<Vec<Vector3<f64>>>,
    /// Smallest admissible robot–arm clearance \[m\] (ignored without an arm).
    pub clearance: f64,
    /// Worker threads: `None` the global rayon pool, `Some(n)` a pool of n threads.
    pub threads: Option<usize>,
}

impl Default for AtlasOptions {
    fn default() -> Self {
        Self {
            psi_count: 72,
            bounds: Bounds::new(0.01, 10.0).unwrap_or_else(|_| unreachable_bounds()),
            epsilon: shaping::DEFAULT_EPSILON,
            branch: IkBranch::PRIMARY,
            arm: None,
            clearance: shaping::DEFAULT_CLEARANCE,
            threads: None,
        }
    }
}

// (0.01, 10.0) is a valid box; this is never called.
fn unreachable_bounds() -> Bounds {
    Bounds::new(1.0, 1.0).unwrap_or_else(|_| unreachable_bounds())
}

/// Why a point has no result.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum AtlasStatus {
    /// A ψ was found: every field is set.
    Ok,
    /// The point is outside the reachable shell (or at the origin).
    Unreachable,
    /// Reachable, but no ψ of the grid is clear of the arm with a certified solve.
    NoAdmissiblePsi,
}

impl std::fmt::Display for AtlasStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            AtlasStatus::Ok => "ok",
            AtlasStatus::Unreachable => "unreachable",
            AtlasStatus::NoAdmissiblePsi => "no-admissible-psi",
        })
    }
}

/// The atlas at one task point. Unless `status` is [`AtlasStatus::Ok`] the numbers are NaN (and
/// `c` NaN) and `admissible` counts the ψ that passed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasPoint {
    /// The outcome.
    pub status: AtlasStatus,
    /// The chosen ψ \[rad\].
    pub psi: f64,
    /// Certified optimum κ* at ψ (the lowest over the admissible grid).
    pub kappa_star: f64,
    /// κ of the practical c at ψ (≤ (1 + ε) κ*).
    pub kappa: f64,
    /// The practical compliances at ψ \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Robot–arm clearance at ψ \[m\] (+∞ without an arm).
    pub clearance: f64,
    /// cond(J) = σmax/σmin of the input-space Jacobian (eq 19) at ψ.
    pub cond_j: f64,
    /// How many ψ of the grid were admissible (clear of the arm, certified).
    pub admissible: usize,
}

impl AtlasPoint {
    fn empty(status: AtlasStatus, admissible: usize) -> Self {
        Self {
            status,
            psi: f64::NAN,
            kappa_star: f64::NAN,
            kappa: f64::NAN,
            c: Vector4::repeat(f64::NAN),
            clearance: f64::NAN,
            cond_j: f64::NAN,
            admissible,
        }
    }
}

fn check(opts: &AtlasOptions, points: &[Vector3<f64>]) -> Result<(), ShapingError> {
    let bad = |name, value: f64, reason| {
        Err(ShapingError::InvalidOption {
            name,
            value,
            reason,
        })
    };
    if opts.psi_count == 0 || opts.psi_count > 100_000 {
        return bad("psi_count", opts.psi_count as f64, "must be in 1..=100000");
    }
    if !(opts.clearance.is_finite() && opts.clearance >= 0.0) {
        return bad("clearance", opts.clearance, "must be finite and >= 0");
    }
    if opts.threads == Some(0) {
        return bad("threads", 0.0, "must be >= 1");
    }
    if let Some(arm) = &opts.arm {
        if arm.len() < 2 {
            return bad("arm", arm.len() as f64, "needs at least 2 points");
        }
        if arm.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
            return bad("arm", f64::NAN, "points must be finite");
        }
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return bad(
            "points",
            i as f64,
            "every task point must be finite (value: its index)",
        );
    }
    // ε is checked by the practical stage itself; check it here too, before any work.
    if !(opts.epsilon.is_finite() && opts.epsilon >= 0.0) {
        return bad("epsilon", opts.epsilon, "must be finite and >= 0");
    }
    Ok(())
}

/// The atlas at one point (see the module docs).
///
/// # Errors
/// A solver error other than a rank-deficient Jacobian (which only excludes that ψ).
pub fn atlas_point(
    robot: &Robot,
    p: &Vector3<f64>,
    opts: &AtlasOptions,
) -> Result<AtlasPoint, ShapingError> {
    let Ok(circle) = robot.elbow_circle(p) else {
        return Ok(AtlasPoint::empty(AtlasStatus::Unreachable, 0));
    };
    let n = opts.psi_count;
    let mut best: Option<(f64, f64, Vector4<f64>, f64)> = None; // (κ*, ψ, θ, clearance)
    let mut admissible = 0;
    for k in 0..n {
        let psi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (k as f64) / (n as f64);
        let theta = robot.ik_unchecked(p, &circle.point(psi), opts.branch);
        let clear = match &opts.arm {
            None => f64::INFINITY,
            Some(arm) => match robot.clearance(&theta, arm) {
                Ok(c) => c.distance,
                Err(_) => continue,
            },
        };
        if clear < opts.clearance {
            continue;
        }
        let Ok(j) = robot.jacobian(&theta, Space::Input) else {
            continue;
        };
        // ε = 0: the certified optimum κ* alone (the fast certified route of the practical entry,
        // ~10× cheaper than the generic SDP path); the practical c is computed once, below.
        let r = match shaping::shape_isotropy_practical(&j, &opts.bounds, 0.0, None) {
            Ok(r) => r,
            Err(ShapingError::RankDeficient { .. }) => continue,
            Err(e) => return Err(e),
        };
        if !r.certified() || !r.kappa_star.is_finite() {
            continue;
        }
        admissible += 1;
        if best.is_none_or(|b| r.kappa_star < b.0) {
            best = Some((r.kappa_star, psi, theta, clear));
        }
    }
    let Some((kappa_star, psi, theta, clearance)) = best else {
        return Ok(AtlasPoint::empty(AtlasStatus::NoAdmissiblePsi, admissible));
    };
    let j = robot
        .jacobian(&theta, Space::Input)
        .map_err(|e| ShapingError::Kinematics {
            index: 0,
            source: e,
        })?;
    let practical = shaping::shape_isotropy_practical(&j, &opts.bounds, opts.epsilon, None)?;
    Ok(AtlasPoint {
        status: AtlasStatus::Ok,
        psi,
        kappa_star,
        kappa: practical.kappa,
        c: practical.c,
        clearance,
        cond_j: condition_number(&j),
        admissible,
    })
}

/// The atlas at every point, in order, over a rayon pool (see the module docs).
///
/// # Errors
/// [`ShapingError::InvalidOption`] for bad options or a non-finite point (before any work); a
/// solver error of any point.
pub fn atlas(
    robot: &Robot,
    points: &[Vector3<f64>],
    opts: &AtlasOptions,
) -> Result<Vec<AtlasPoint>, ShapingError> {
    check(opts, points)?;
    let run = || -> Result<Vec<AtlasPoint>, ShapingError> {
        points
            .par_iter()
            .map(|p| atlas_point(robot, p, opts))
            .collect()
    };
    match opts.threads {
        None => run(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|_| ShapingError::InvalidOption {
                name: "threads",
                value: n as f64,
                reason: "could not start a thread pool of that size",
            })?
            .install(run),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(0.4, 0.4, 0.4),
            Vector3::new(0.6, 0.2, 0.3),
            Vector3::new(5.0, 0.0, 0.0),
        ]
    }

    #[test]
    fn atlas_is_the_minimum_over_the_grid_and_parallel_equals_serial() {
        let robot = Robot::paper();
        let opts = AtlasOptions {
            psi_count: 12,
            ..AtlasOptions::default()
        };
        let a = atlas(&robot, &pts(), &opts).unwrap();
        let serial: Vec<_> = pts()
            .iter()
            .map(|p| atlas_point(&robot, p, &opts).unwrap())
            .collect();
        // NaN ≠ NaN: compare the Debug forms (shortest round-trip decimals: equal iff bit-equal
        // for every finite value, and NaN to NaN).
        let same =
            |x: &[AtlasPoint], y: &[AtlasPoint]| assert_eq!(format!("{x:?}"), format!("{y:?}"));
        same(&a, &serial);
        let one = atlas(
            &robot,
            &pts(),
            &AtlasOptions {
                threads: Some(1),
                ..opts.clone()
            },
        )
        .unwrap();
        same(&a, &one);
        assert_eq!(a[2].status, AtlasStatus::Unreachable);
        // Independent check of the minimum: every grid ψ's κ* is ≥ the atlas's.
        let p = pts()[0];
        let circle = robot.elbow_circle(&p).unwrap();
        for k in 0..12 {
            let psi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (k as f64) / 12.0;
            let th = robot.ik(&p, psi, IkBranch::PRIMARY).unwrap();
            assert!((robot.elbow(&th).unwrap() - circle.point(psi)).norm() < 1e-9);
            let j = robot.jacobian(&th, Space::Input).unwrap();
            let r = shaping::shape_isotropy_practical(&j, &opts.bounds, 0.0, None).unwrap();
            assert!(r.kappa_star >= a[0].kappa_star - 1e-12);
        }
        assert!(a[0].kappa <= (1.0 + opts.epsilon) * a[0].kappa_star * (1.0 + 1e-9));
        assert!(a[0].cond_j >= 1.0 && a[0].clearance.is_infinite());
    }

    #[test]
    fn bad_options_are_errors_before_work() {
        let robot = Robot::paper();
        for opts in [
            AtlasOptions {
                psi_count: 0,
                ..AtlasOptions::default()
            },
            AtlasOptions {
                clearance: f64::NAN,
                ..AtlasOptions::default()
            },
            AtlasOptions {
                threads: Some(0),
                ..AtlasOptions::default()
            },
        ] {
            assert!(matches!(
                atlas(&robot, &pts(), &opts),
                Err(ShapingError::InvalidOption { .. })
            ));
        }
        let nan = [Vector3::new(f64::NAN, 0.0, 0.0)];
        assert!(atlas(&robot, &nan, &AtlasOptions::default()).is_err());
    }

    #[test]
    fn an_arm_in_the_way_excludes_psi() {
        let robot = Robot::paper();
        let p = Vector3::new(0.4, 0.4, 0.4);
        // An arm through the whole elbow circle's neighbourhood at a huge clearance: nothing passes.
        let opts = AtlasOptions {
            psi_count: 8,
            arm: Some(vec![Vector3::new(0.0, 0.0, 0.0), p]),
            clearance: 10.0,
            ..AtlasOptions::default()
        };
        let a = atlas_point(&robot, &p, &opts).unwrap();
        assert_eq!(a.status, AtlasStatus::NoAdmissiblePsi);
        assert!(a.kappa_star.is_nan());
    }
}
