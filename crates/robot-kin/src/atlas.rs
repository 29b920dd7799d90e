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
//!
//! **Tangents and modes** ([`atlas_modes`]): κ does not depend on the path tangent τ, but the
//! rehabilitation modes of §5 do (`shaping::modes`: the ratio of tangent to normal compliance with
//! τ kept a principal axis). For each point × tangent the ψ of the same grid with the best certified
//! mode ratio (ratio_star: the lowest for assistive/resistive, the highest for corrective and
//! passive) among those clear of the arm, with its practical c, clearance, cond(J). τ and −τ are
//! the same path direction: every tangent is put in a canonical sign first (its largest-magnitude
//! component positive), so the result is invariant to τ → −τ exactly.

use crate::jacobian::{condition_number, Space};
use crate::shaping::{self, Bounds, Mode, ShapingError, Status};
use crate::ElbowCircle;
use crate::{IkBranch, Robot};
use nalgebra::{Matrix3x4, Vector3, Vector4};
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

/// The ψ of the atlas grid (`opts.psi_count` angles from −π) whose pose is clear of the arm by
/// `opts.clearance` and has a Jacobian, in grid order: (ψ, θ, clearance, J in input space).
fn clear_psi<'a>(
    robot: &'a Robot,
    p: &'a Vector3<f64>,
    circle: &'a ElbowCircle,
    opts: &'a AtlasOptions,
) -> impl Iterator<Item = (f64, Vector4<f64>, f64, Matrix3x4<f64>)> + 'a {
    let n = opts.psi_count;
    (0..n).filter_map(move |k| {
        let psi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (k as f64) / (n as f64);
        let theta = robot.ik_unchecked(p, &circle.point(psi), opts.branch);
        let clear = match &opts.arm {
            None => f64::INFINITY,
            Some(arm) => robot.clearance(&theta, arm).ok()?.distance,
        };
        if clear < opts.clearance {
            return None;
        }
        let j = robot.jacobian(&theta, Space::Input).ok()?;
        Some((psi, theta, clear, j))
    })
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
    let mut best: Option<(f64, f64, Vector4<f64>, f64)> = None; // (κ*, ψ, θ, clearance)
    let mut admissible = 0;
    for (psi, theta, clear, j) in clear_psi(robot, p, &circle, opts) {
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
    in_pool(opts.threads, run)
}

/// Largest number of tangents per call of [`atlas_modes`].
pub const MAX_TANGENTS: usize = 10_000;

/// The mode atlas at one point and one tangent ([`atlas_modes`]). Unless `status` is
/// [`AtlasStatus::Ok`] the numbers are NaN (and `c` NaN) and `admissible` counts the ψ that passed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeAtlasPoint {
    /// The outcome.
    pub status: AtlasStatus,
    /// The chosen ψ \[rad\].
    pub psi: f64,
    /// Certified optimal mode ratio at ψ (the best over the admissible grid; tangent to normal
    /// compliance, dimensionless: λ_τ/λmin(N) for assistive/resistive, λ_τ/λmax(N) otherwise).
    pub ratio_star: f64,
    /// The ratio of the practical c at ψ (within (1 + ε) of `ratio_star`).
    pub ratio: f64,
    /// Angle between τ and C_g τ at the practical c \[rad\] (0: τ a principal axis).
    pub deflection: f64,
    /// The practical compliances at ψ \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Robot–arm clearance at ψ \[m\] (+∞ without an arm).
    pub clearance: f64,
    /// cond(J) = σmax/σmin of the input-space Jacobian (eq 19) at ψ.
    pub cond_j: f64,
    /// The mode solve's status at ψ: [`Status::Relaxed`] when τ could not be kept a principal
    /// axis within the box (the ratio is then that of the relaxed problem).
    pub solve: Status,
    /// How many ψ of the grid were admissible (clear of the arm, certified).
    pub admissible: usize,
}

impl ModeAtlasPoint {
    fn empty(status: AtlasStatus, admissible: usize) -> Self {
        Self {
            status,
            psi: f64::NAN,
            ratio_star: f64::NAN,
            ratio: f64::NAN,
            deflection: f64::NAN,
            c: Vector4::repeat(f64::NAN),
            clearance: f64::NAN,
            cond_j: f64::NAN,
            solve: Status::NotConverged,
            admissible,
        }
    }
}

/// τ as a unit vector with its largest-magnitude component positive (the first of equal
/// magnitudes): τ and −τ map to the same bits. `None` for a zero or non-finite τ.
pub fn canonical_tangent(t: &Vector3<f64>) -> Option<Vector3<f64>> {
    let n = t.norm();
    if !(t.iter().all(|v| v.is_finite()) && n.is_finite() && n > f64::MIN_POSITIVE * 1e6) {
        return None;
    }
    let mut k = 0;
    for i in 1..3 {
        if t[i].abs() > t[k].abs() {
            k = i;
        }
    }
    let u = t / n;
    Some(if u[k] < 0.0 { -u } else { u })
}

/// True when `a` is a better mode ratio than `b` for `mode` (lower for assistive/resistive,
/// higher for corrective and passive: the direction [`shaping::shape_mode`] optimises).
fn better(mode: Mode, a: f64, b: f64) -> bool {
    match mode {
        Mode::Assistive | Mode::Resistive => a < b,
        Mode::Corrective | Mode::Passive => a > b,
    }
}

fn check_tangents(tangents: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>, ShapingError> {
    if tangents.is_empty() || tangents.len() > MAX_TANGENTS {
        return Err(ShapingError::InvalidOption {
            name: "tangents",
            value: tangents.len() as f64,
            reason: "the number of tangents must be in 1..=10000",
        });
    }
    tangents
        .iter()
        .map(|t| {
            canonical_tangent(t).ok_or(ShapingError::InvalidTangent {
                tangent: [t.x, t.y, t.z],
            })
        })
        .collect()
}

/// The mode atlas at one point for every tangent, in the order of `tangents` (see the module
/// docs). The IK, clearance and Jacobian of each ψ are shared by all tangents.
///
/// # Errors
/// [`ShapingError::InvalidOption`] for no or too many tangents, [`ShapingError::InvalidTangent`]
/// for a zero or non-finite one; a solver error other than a rank-deficient Jacobian (which only
/// excludes that ψ).
pub fn atlas_point_modes(
    robot: &Robot,
    p: &Vector3<f64>,
    tangents: &[Vector3<f64>],
    mode: Mode,
    opts: &AtlasOptions,
) -> Result<Vec<ModeAtlasPoint>, ShapingError> {
    let ts = check_tangents(tangents)?;
    point_modes(robot, p, &ts, mode, opts)
}

/// (ratio*, ψ, J, clearance) of the best admissible ψ so far.
type Best = (f64, f64, Matrix3x4<f64>, f64);

// `ts` canonical already.
fn point_modes(
    robot: &Robot,
    p: &Vector3<f64>,
    ts: &[Vector3<f64>],
    mode: Mode,
    opts: &AtlasOptions,
) -> Result<Vec<ModeAtlasPoint>, ShapingError> {
    let Ok(circle) = robot.elbow_circle(p) else {
        return Ok(vec![
            ModeAtlasPoint::empty(AtlasStatus::Unreachable, 0);
            ts.len()
        ]);
    };
    // Per tangent: (ratio*, ψ, J, clearance) of the best admissible ψ so far, and the count.
    let mut best: Vec<Option<Best>> = vec![None; ts.len()];
    let mut admissible = vec![0usize; ts.len()];
    for (psi, _, clear, j) in clear_psi(robot, p, &circle, opts) {
        for (i, t) in ts.iter().enumerate() {
            // The first stage alone: the certified optimal ratio (§5); the practical c once, below.
            let r = match shaping::shape_mode(&j, t, mode, &opts.bounds) {
                Ok(r) => r,
                Err(ShapingError::RankDeficient { .. }) => continue,
                Err(e) => return Err(e),
            };
            if !(r.certificate.certified && r.status.has_solution() && r.ratio_star.is_finite()) {
                continue;
            }
            admissible[i] += 1;
            if best[i].is_none_or(|b| better(mode, r.ratio_star, b.0)) {
                best[i] = Some((r.ratio_star, psi, j, clear));
            }
        }
    }
    ts.iter()
        .zip(best)
        .zip(admissible)
        .map(|((t, b), adm)| {
            let Some((ratio_star, psi, j, clearance)) = b else {
                return Ok(ModeAtlasPoint::empty(AtlasStatus::NoAdmissiblePsi, adm));
            };
            let r = shaping::shape_mode_practical(&j, t, mode, &opts.bounds, opts.epsilon, None)?;
            Ok(ModeAtlasPoint {
                status: AtlasStatus::Ok,
                psi,
                ratio_star,
                ratio: r.ratio,
                deflection: r.deflection,
                c: r.c,
                clearance,
                cond_j: condition_number(&j),
                solve: r.status,
                admissible: adm,
            })
        })
        .collect()
}

/// The mode atlas of every point × tangent over a rayon pool, point-major (entry `i·T + k` is
/// point i, tangent k; see the module docs). The per-point isotropy atlas is [`atlas`].
///
/// # Errors
/// As [`atlas`] and [`atlas_point_modes`], all checked before any work.
pub fn atlas_modes(
    robot: &Robot,
    points: &[Vector3<f64>],
    tangents: &[Vector3<f64>],
    mode: Mode,
    opts: &AtlasOptions,
) -> Result<Vec<ModeAtlasPoint>, ShapingError> {
    check(opts, points)?;
    let ts = check_tangents(tangents)?;
    let run = || -> Result<Vec<ModeAtlasPoint>, ShapingError> {
        let per: Vec<Vec<ModeAtlasPoint>> = points
            .par_iter()
            .map(|p| point_modes(robot, p, &ts, mode, opts))
            .collect::<Result<_, _>>()?;
        Ok(per.into_iter().flatten().collect())
    };
    in_pool(opts.threads, run)
}

fn in_pool<T: Send>(
    threads: Option<usize>,
    run: impl FnOnce() -> Result<T, ShapingError> + Send,
) -> Result<T, ShapingError> {
    crate::batch::in_pool(threads, run).map_err(|e| ShapingError::InvalidOption {
        name: "threads",
        value: e.requested as f64,
        reason: e.reason,
    })?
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

    fn tangents() -> Vec<Vector3<f64>> {
        vec![
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.3, -0.5, 0.8),
            Vector3::new(0.0, 0.0, -2.0),
        ]
    }

    #[test]
    fn mode_atlas_equals_the_direct_per_point_call_and_the_grid_optimum() {
        let robot = Robot::paper();
        let opts = AtlasOptions {
            psi_count: 8,
            ..AtlasOptions::default()
        };
        let same = |x: &[ModeAtlasPoint], y: &[ModeAtlasPoint]| {
            assert_eq!(format!("{x:?}"), format!("{y:?}"))
        };
        for mode in [Mode::Assistive, Mode::Corrective] {
            let a = atlas_modes(&robot, &pts(), &tangents(), mode, &opts).unwrap();
            assert_eq!(a.len(), pts().len() * tangents().len());
            let direct: Vec<_> = pts()
                .iter()
                .flat_map(|p| atlas_point_modes(&robot, p, &tangents(), mode, &opts).unwrap())
                .collect();
            same(&a, &direct);
            let one = atlas_modes(
                &robot,
                &pts(),
                &tangents(),
                mode,
                &AtlasOptions {
                    threads: Some(1),
                    ..opts.clone()
                },
            )
            .unwrap();
            same(&a, &one);
            assert!(a[6..].iter().all(|q| q.status == AtlasStatus::Unreachable));
            // Independently: every grid ψ's certified ratio at point 0, tangent 1, by shape_mode on
            // the raw (non-canonical) tangent.
            let p = pts()[0];
            let t = tangents()[1];
            let got = a[1];
            assert_eq!(got.status, AtlasStatus::Ok);
            let mut best: Option<(f64, f64)> = None;
            for k in 0..8 {
                let psi = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (k as f64) / 8.0;
                let th = robot.ik(&p, psi, IkBranch::PRIMARY).unwrap();
                let j = robot.jacobian(&th, Space::Input).unwrap();
                let r = shaping::shape_mode(&j, &t, mode, &opts.bounds).unwrap();
                if r.certificate.certified
                    && r.status.has_solution()
                    && best.is_none_or(|b| better(mode, r.ratio_star, b.0))
                {
                    best = Some((r.ratio_star, psi));
                }
            }
            let (r_best, psi_best) = best.unwrap();
            assert!((got.ratio_star - r_best).abs() <= 1e-6 * r_best.abs());
            assert!((got.psi - psi_best).abs() < 1e-12);
            // The practical c keeps its promise, and cond(J) is that of the chosen ψ.
            match mode {
                Mode::Corrective => {
                    assert!(got.ratio >= got.ratio_star / (1.0 + opts.epsilon) * (1.0 - 1e-6))
                }
                _ => assert!(got.ratio <= got.ratio_star * (1.0 + opts.epsilon) * (1.0 + 1e-6)),
            }
            let th = robot.ik(&p, got.psi, IkBranch::PRIMARY).unwrap();
            let j = robot.jacobian(&th, Space::Input).unwrap();
            assert!((got.cond_j - condition_number(&j)).abs() < 1e-9 * got.cond_j);
        }
    }

    #[test]
    fn mode_atlas_is_invariant_to_the_sign_and_scale_of_the_tangent() {
        let robot = Robot::paper();
        let opts = AtlasOptions {
            psi_count: 6,
            ..AtlasOptions::default()
        };
        let t = tangents();
        let flipped: Vec<_> = t.iter().map(|v| -v).collect();
        let a = atlas_modes(&robot, &pts()[..2], &t, Mode::Resistive, &opts).unwrap();
        let b = atlas_modes(&robot, &pts()[..2], &flipped, Mode::Resistive, &opts).unwrap();
        // τ → −τ: the same bits.
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert!(a.iter().all(|q| q.status == AtlasStatus::Ok));
        // A scaled tangent normalises to within an ulp: the same ψ, the ratio to solver tolerance.
        let scaled: Vec<_> = t.iter().map(|v| -v * 3.0).collect();
        let s = atlas_modes(&robot, &pts()[..2], &scaled, Mode::Resistive, &opts).unwrap();
        for (x, y) in a.iter().zip(&s) {
            assert_eq!(x.psi, y.psi);
            assert!((x.ratio_star - y.ratio_star).abs() <= 1e-6 * x.ratio_star);
        }
        // Independently of the canonical sign: the shaping itself sees ±τ alike (to solver tolerance).
        let th = robot.ik(&pts()[0], a[1].psi, IkBranch::PRIMARY).unwrap();
        let j = robot.jacobian(&th, Space::Input).unwrap();
        let rp = shaping::shape_mode(&j, &t[1], Mode::Resistive, &opts.bounds).unwrap();
        let rm = shaping::shape_mode(&j, &(-t[1]), Mode::Resistive, &opts.bounds).unwrap();
        assert!((rp.ratio_star - rm.ratio_star).abs() <= 1e-6 * rp.ratio_star);
        assert!((rp.ratio_star - a[1].ratio_star).abs() <= 1e-6 * rp.ratio_star);
        assert_eq!(
            canonical_tangent(&Vector3::new(0.0, -2.0, 1.0)),
            Some(Vector3::new(0.0, 2.0, -1.0) / 5f64.sqrt())
        );
    }

    #[test]
    fn mode_atlas_refuses_bad_tangents_before_work() {
        let robot = Robot::paper();
        let opts = AtlasOptions::default();
        let m = Mode::Assistive;
        assert!(matches!(
            atlas_modes(&robot, &pts(), &[], m, &opts),
            Err(ShapingError::InvalidOption { .. })
        ));
        for bad in [Vector3::zeros(), Vector3::new(f64::NAN, 1.0, 0.0)] {
            assert!(matches!(
                atlas_modes(&robot, &pts(), &[bad], m, &opts),
                Err(ShapingError::InvalidTangent { .. })
            ));
        }
        let arm = AtlasOptions {
            psi_count: 8,
            arm: Some(vec![Vector3::new(0.0, 0.0, 0.0), pts()[0]]),
            clearance: 10.0,
            ..AtlasOptions::default()
        };
        let q = atlas_point_modes(&robot, &pts()[0], &tangents(), m, &arm).unwrap();
        assert!(q
            .iter()
            .all(|x| x.status == AtlasStatus::NoAdmissiblePsi && x.ratio.is_nan()));
    }
}
