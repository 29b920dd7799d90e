//! Redundancy: the elbow angle ψ optimised together with the compliances — the question Nelson et
//! al. 2020 leave open (§8: "the additional freedom of robot elbow placement may be used to improve
//! the compliance optimization … This bears further investigation"; §9).
//!
//! For a waypoint p the elbow lies on its circle (eqs. 5–10) at angle ψ; each ψ gives θ(ψ) by the
//! closed-form IK, a Jacobian J(ψ) and an inner shaping problem in c. The node cost is
//!
//! ```text
//! f(ψ) = ln κ*(ψ)             (isotropy: the certified optimum of the inner SDP)
//!        φ*(ψ)                (alignment: the paper's objective in rad, local inner solve)
//!        ln r*(ψ) or −ln r*(ψ) (assistive/resistive, corrective: the convex mode ratio)
//!        −ln λmin(C_g(c_max))  (passive)
//! ```
//!
//! * **Per waypoint** ([`shape_waypoint`]): f on a uniform grid of ψ over the whole circle (global
//!   at the grid's resolution), then golden-section refinement in the best grid cell.
//! * **Whole path** ([`shape_path`] with [`Elbow::Free`]): minimise
//!   Σₖ f(ψₖ) + w_ψ Σₖ wrap(ψₖ − ψₖ₋₁)² + w_c Σₖ ‖ln cₖ − ln cₖ₋₁‖² by dynamic programming over the
//!   grid, then coordinate-wise golden-section refinement accepting only improvements.
//!
//! The fixed-elbow solution (the paper's z = 0 elbow) is always one of the candidate states, so the
//! result is never worse than it in the total cost (and, per waypoint, never worse in f).

use super::alignment::shape_alignment;
use super::bounds::{unit_tangent, Bounds};
use super::error::ShapingError;
use super::isotropy::{shape_isotropy, shape_isotropy_from};
use super::modes::{shape_mode, Mode};
use super::result::{EigenStructure, Status};
use crate::ik::IkBranch;
use crate::jacobian::{condition_number, Space};
use crate::robot::Robot;
use crate::trajectory::Path;
use nalgebra::{Matrix3x4, Vector3, Vector4};
use std::f64::consts::{PI, TAU};

/// What the compliances are shaped for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Objective {
    /// Maximise λmin/λmax (Figs. 15, 18).
    Isotropy,
    /// The paper's alignment objective (Fig. 14).
    Alignment,
    /// A rehabilitation mode (§5).
    Mode(Mode),
}

impl std::str::FromStr for Objective {
    type Err = ShapingError;
    fn from_str(s: &str) -> Result<Self, ShapingError> {
        match s {
            "isotropy" => Ok(Objective::Isotropy),
            "alignment" => Ok(Objective::Alignment),
            other => other
                .parse()
                .map(Objective::Mode)
                .map_err(|_| ShapingError::UnknownName {
                    what: "objective",
                    name: other.to_owned(),
                    expected: "isotropy, alignment, assistive, resistive, corrective or passive",
                }),
        }
    }
}

/// How the elbow is placed along a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Elbow {
    /// The elbow in the plane z = 0 (Fig. 12, Nelson et al. 2020).
    Z0,
    /// The Jacobian pseudoinverse path (eq. 4, Fig. 13) from the z = 0 pose at the first waypoint.
    Pinv,
    /// ψ optimised with the compliances (DP over a ψ grid, then refinement).
    Free,
}

impl std::str::FromStr for Elbow {
    type Err = ShapingError;
    fn from_str(s: &str) -> Result<Self, ShapingError> {
        match s {
            "z0" => Ok(Elbow::Z0),
            "pinv" => Ok(Elbow::Pinv),
            "free" => Ok(Elbow::Free),
            _ => Err(ShapingError::UnknownName {
                what: "elbow placement",
                name: s.to_owned(),
                expected: "z0, pinv or free",
            }),
        }
    }
}

/// Options of the redundancy search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RedundancyOptions {
    /// Number of ψ grid points on the circle (≥ 4).
    pub grid: usize,
    /// Weight w_ψ of the smoothness cost on ψ. Unit: \[1/rad²\].
    pub psi_weight: f64,
    /// Weight w_c of the smoothness cost on ln c.
    pub c_weight: f64,
    /// Golden-section refinement after the grid/DP.
    pub refine: bool,
    /// IK branch used on the grid.
    pub branch: IkBranch,
}

impl Default for RedundancyOptions {
    fn default() -> Self {
        Self {
            grid: 72,
            psi_weight: 0.05,
            c_weight: 0.005,
            refine: true,
            branch: IkBranch::PRIMARY,
        }
    }
}

impl RedundancyOptions {
    fn check(&self) -> Result<(), ShapingError> {
        if self.grid < 4 || self.grid > 100_000 {
            return Err(ShapingError::InvalidOption {
                name: "grid",
                value: self.grid as f64,
                reason: "must be in 4..=100000",
            });
        }
        for (name, w) in [("psi_weight", self.psi_weight), ("c_weight", self.c_weight)] {
            if !(w >= 0.0 && w.is_finite()) {
                return Err(ShapingError::InvalidOption {
                    name,
                    value: w,
                    reason: "must be finite and ≥ 0",
                });
            }
        }
        Ok(())
    }
}

/// The shaping of one waypoint at one elbow placement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaypointShape {
    /// Joint angles θ. Unit: \[rad\].
    pub theta: Vector4<f64>,
    /// Elbow angle ψ on the elbow circle. Unit: \[rad\].
    pub psi: f64,
    /// Actuator compliances. Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Node cost f(ψ) of the objective (module docs).
    pub cost: f64,
    /// κ = λmax/λmin of C_g(c).
    pub kappa: f64,
    /// The paper's alignment objective at c (Fig. 14). Unit: \[rad\].
    pub misalignment: f64,
    /// Mode ratio (tangent to normal compliance) when the objective is a mode, else NaN.
    pub ratio: f64,
    /// Condition number of the actuator-input Jacobian J.
    pub cond_j: f64,
    /// The compliance ellipsoid.
    pub eigen: EigenStructure,
    /// Whether the inner shaping is certified global.
    pub certified: bool,
    /// Status of the inner shaping.
    pub status: Status,
}

/// Result of [`shape_path`].
#[derive(Debug, Clone, PartialEq)]
pub struct PathShape {
    /// One shaping per waypoint.
    pub waypoints: Vec<WaypointShape>,
    /// The fixed-elbow (z = 0) shaping of the same path, for comparison (equal to `waypoints` for
    /// [`Elbow::Z0`]).
    pub reference: Vec<WaypointShape>,
    /// Total cost (node costs plus smoothness) of `waypoints`.
    pub total_cost: f64,
    /// Total cost of `reference`.
    pub reference_cost: f64,
}

/// Shapes one configuration θ for the objective; `warm` is the c of a nearby shaping (the previous
/// waypoint or ψ), from which the isotropy solver is warm-started (same certificate, cold fallback).
fn shape_at(
    robot: &Robot,
    theta: &Vector4<f64>,
    psi: f64,
    tangent: &Vector3<f64>,
    objective: Objective,
    bounds: &Bounds,
    warm: Option<&Vector4<f64>>,
) -> Result<WaypointShape, ShapingError> {
    let j: Matrix3x4<f64> = robot
        .jacobian(theta, Space::Input)
        .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
    let cond_j = condition_number(&j);
    let (c, cost, ratio, certified, status) = match objective {
        Objective::Isotropy => {
            let r = match warm {
                Some(prev) => shape_isotropy_from(&j, bounds, prev)?,
                None => shape_isotropy(&j, bounds)?,
            };
            (r.c, r.kappa.ln(), f64::NAN, r.certified(), r.status)
        }
        Objective::Alignment => {
            let r = shape_alignment(&j, tangent, bounds)?;
            (r.c, r.misalignment, f64::NAN, r.certified, r.status)
        }
        Objective::Mode(mode) => {
            let r = shape_mode(&j, tangent, mode, bounds)?;
            let cost = match mode {
                Mode::Corrective => -r.ratio.ln(),
                Mode::Passive => -r.eigen.eigenvalues.x.ln(),
                _ => r.ratio.ln(),
            };
            (r.c, cost, r.ratio, r.certificate.certified, r.status)
        }
    };
    let eigen = EigenStructure::of(&j, &c);
    let cost = if cost.is_finite() {
        cost
    } else {
        f64::INFINITY
    };
    Ok(WaypointShape {
        theta: *theta,
        psi,
        c,
        cost,
        kappa: eigen.aspect_ratio(),
        misalignment: eigen.misalignment(tangent),
        ratio,
        cond_j,
        eigen,
        certified,
        status,
    })
}

/// Shapes waypoint `p` at elbow angle ψ (closed-form IK), or `None` where IK or shaping refuses
/// (a singular elbow placement is simply not a candidate).
#[allow(clippy::too_many_arguments)] // private: the waypoint problem, the angle and the warm start
fn shape_psi(
    robot: &Robot,
    p: &Vector3<f64>,
    psi: f64,
    tangent: &Vector3<f64>,
    objective: Objective,
    bounds: &Bounds,
    branch: IkBranch,
    warm: Option<&Vector4<f64>>,
) -> Option<WaypointShape> {
    let theta = robot.ik(p, psi, branch).ok()?;
    shape_at(robot, &theta, psi, tangent, objective, bounds, warm).ok()
}

/// ψ wrapped to (−π, π].
fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// Golden-section search of `f` on [lo, hi]; returns (x, f(x)).
fn golden(f: &mut dyn FnMut(f64) -> f64, lo: f64, hi: f64, iters: usize) -> (f64, f64) {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..iters {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = f(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = f(x2);
        }
    }
    if f1 <= f2 {
        (x1, f1)
    } else {
        (x2, f2)
    }
}

/// The best elbow angle ψ and compliances for one waypoint: a grid over the whole elbow circle,
/// then golden-section refinement; `fixed` (e.g. the z = 0 elbow's θ and ψ) is always a candidate.
///
/// # Errors
/// [`ShapingError::InvalidTangent`], [`ShapingError::InvalidOption`], [`ShapingError::Kinematics`]
/// for an unreachable or non-finite `p`, [`ShapingError::RankDeficient`] if no placement works.
pub fn shape_waypoint(
    robot: &Robot,
    p: &Vector3<f64>,
    tangent: &Vector3<f64>,
    objective: Objective,
    bounds: &Bounds,
    fixed: Option<(Vector4<f64>, f64)>,
    opts: &RedundancyOptions,
) -> Result<WaypointShape, ShapingError> {
    opts.check()?;
    let t = unit_tangent(tangent)?;
    robot
        .elbow_circle(p)
        .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
    let step = TAU / opts.grid as f64;
    let mut best: Option<WaypointShape> = match fixed {
        Some((theta, psi)) => shape_at(robot, &theta, psi, &t, objective, bounds, None).ok(),
        None => None,
    };
    let mut best_grid: Option<WaypointShape> = None;
    // Each grid angle is warm-started from its neighbour's compliances.
    let mut prev_c: Option<Vector4<f64>> = best.map(|b| b.c);
    for g in 0..opts.grid {
        let psi = -PI + step * g as f64;
        let s = shape_psi(
            robot,
            p,
            psi,
            &t,
            objective,
            bounds,
            opts.branch,
            prev_c.as_ref(),
        );
        if let Some(s) = s {
            prev_c = Some(s.c);
            if best_grid.is_none_or(|b| s.cost < b.cost) {
                best_grid = Some(s);
            }
        }
    }
    if let (true, Some(bg)) = (opts.refine, best_grid) {
        // Keep the best shape the search evaluates, so the winner is not solved twice.
        let mut found: Option<WaypointShape> = None;
        let mut f = |psi: f64| {
            let Some(w) = shape_psi(
                robot,
                p,
                wrap(psi),
                &t,
                objective,
                bounds,
                opts.branch,
                Some(&bg.c),
            ) else {
                return f64::INFINITY;
            };
            if found.is_none_or(|b| w.cost < b.cost) {
                found = Some(w);
            }
            w.cost
        };
        golden(&mut f, bg.psi - step, bg.psi + step, 20);
        if let Some(w) = found {
            if w.cost < bg.cost {
                best_grid = Some(w);
            }
        }
    }
    if let Some(bg) = best_grid {
        if best.is_none_or(|b| bg.cost < b.cost) {
            best = Some(bg);
        }
    }
    best.ok_or(ShapingError::RankDeficient {
        sigma_min: 0.0,
        ratio: 0.0,
    })
}

/// The fixed-elbow configurations of a path (z = 0 or pseudoinverse), with their ψ.
fn fixed_elbow(
    robot: &Robot,
    points: &[Vector3<f64>],
    elbow: Elbow,
) -> Result<Vec<(Vector4<f64>, f64)>, ShapingError> {
    let z0 = robot
        .ik_z0_path(points)
        .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
    match elbow {
        Elbow::Pinv => {
            let theta0 = z0.first().map(|t| t.theta).unwrap_or_else(Vector4::zeros);
            let path = robot
                .ik_pinv_path(points, &theta0, &crate::pinv::PinvOptions::default())
                .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
            path.theta
                .iter()
                .enumerate()
                .map(|(index, th)| {
                    let psi = robot
                        .psi_of(th)
                        .map_err(|source| ShapingError::Kinematics { index, source })?;
                    Ok((*th, psi))
                })
                .collect()
        }
        _ => Ok(z0.iter().map(|t| (t.theta, t.psi)).collect()),
    }
}

/// Smoothness cost between consecutive waypoint shapings.
fn transition(a: &WaypointShape, b: &WaypointShape, opts: &RedundancyOptions) -> f64 {
    let dpsi = wrap(b.psi - a.psi);
    let mut dc = 0.0;
    for i in 0..4 {
        let d = b.c[i].ln() - a.c[i].ln();
        dc += d * d;
    }
    opts.psi_weight * dpsi * dpsi + opts.c_weight * dc
}

fn total_cost(w: &[WaypointShape], opts: &RedundancyOptions) -> f64 {
    let nodes: f64 = w.iter().map(|s| s.cost).sum();
    let edges: f64 = w
        .windows(2)
        .map(|p| match p {
            [a, b] => transition(a, b, opts),
            _ => 0.0,
        })
        .sum();
    nodes + edges
}

/// Shapes a whole path for `objective` with the elbow placed by `elbow`
/// ([`Elbow::Free`]: dynamic programming over the ψ grid, then refinement; never worse in total cost
/// than the z = 0 elbow, which is returned as `reference`).
///
/// # Errors
/// [`ShapingError::InvalidOption`] for an empty path or bad options, [`ShapingError::InvalidTangent`],
/// [`ShapingError::Kinematics`] for a waypoint the robot cannot reach, and the shaping errors of a
/// fixed-elbow waypoint (e.g. [`ShapingError::RankDeficient`] at a singular configuration).
pub fn shape_path(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    elbow: Elbow,
    bounds: &Bounds,
    opts: &RedundancyOptions,
) -> Result<PathShape, ShapingError> {
    opts.check()?;
    let n = path.points.len();
    if n == 0 || path.tangents.len() != n {
        return Err(ShapingError::InvalidOption {
            name: "path",
            value: n as f64,
            reason: "need at least one waypoint and one tangent per waypoint",
        });
    }
    for t in &path.tangents {
        unit_tangent(t)?;
    }
    for (index, p) in path.points.iter().enumerate() {
        robot
            .elbow_circle(p)
            .map_err(|source| ShapingError::Kinematics { index, source })?;
    }
    let fixed_kind = if elbow == Elbow::Pinv {
        Elbow::Pinv
    } else {
        Elbow::Z0
    };
    let fixed = fixed_elbow(robot, &path.points, fixed_kind)?;
    let mut reference: Vec<WaypointShape> = Vec::with_capacity(n);
    for (k, (theta, psi)) in fixed.iter().enumerate() {
        let t = path.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        // Warm-started from the previous waypoint along the path.
        let warm = reference.last().map(|w| w.c);
        let shaped = shape_at(robot, theta, *psi, &t, objective, bounds, warm.as_ref()).map_err(
            |e| match e {
                ShapingError::Kinematics { source, .. } => {
                    ShapingError::Kinematics { index: k, source }
                }
                other => other,
            },
        )?;
        reference.push(shaped);
    }
    let reference_cost = total_cost(&reference, opts);
    if elbow != Elbow::Free {
        return Ok(PathShape {
            waypoints: reference.clone(),
            reference,
            total_cost: reference_cost,
            reference_cost,
        });
    }
    // States per waypoint: the fixed elbow, then the grid.
    let step = TAU / opts.grid as f64;
    let mut states: Vec<Vec<WaypointShape>> = Vec::with_capacity(n);
    // The c last found at each grid angle, warm-starting the same angle at the next waypoint.
    let mut grid_c: Vec<Option<Vector4<f64>>> = vec![None; opts.grid];
    for (k, p) in path.points.iter().enumerate() {
        let t = path.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        let t = unit_tangent(&t)?;
        let mut s = Vec::with_capacity(opts.grid + 1);
        if let Some(r) = reference.get(k) {
            s.push(*r);
        }
        for (g, slot) in grid_c.iter_mut().enumerate() {
            let shaped = shape_psi(
                robot,
                p,
                -PI + step * g as f64,
                &t,
                objective,
                bounds,
                opts.branch,
                slot.as_ref(),
            );
            *slot = shaped.map(|w| w.c);
            if let Some(w) = shaped {
                if w.cost.is_finite() {
                    s.push(w);
                }
            }
        }
        states.push(s);
    }
    // Dynamic programming (Viterbi) over the states.
    let mut acc: Vec<Vec<(f64, usize)>> = Vec::with_capacity(n);
    for (k, sk) in states.iter().enumerate() {
        let mut row = Vec::with_capacity(sk.len());
        for s in sk {
            let best = match (k, acc.last(), k.checked_sub(1).and_then(|i| states.get(i))) {
                (0, _, _) | (_, None, _) | (_, _, None) => (s.cost, 0),
                (_, Some(prev_acc), Some(prev)) => {
                    let mut b = (f64::INFINITY, 0);
                    for (i, (pa, ps)) in prev_acc.iter().zip(prev).enumerate() {
                        let v = pa.0 + transition(ps, s, opts) + s.cost;
                        if v < b.0 {
                            b = (v, i);
                        }
                    }
                    b
                }
            };
            row.push(best);
        }
        acc.push(row);
    }
    let mut chosen = vec![0usize; n];
    if let Some(last) = acc.last() {
        let mut idx = last
            .iter()
            .enumerate()
            .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map_or(0, |(i, _)| i);
        for k in (0..n).rev() {
            if let Some(c) = chosen.get_mut(k) {
                *c = idx;
            }
            idx = acc.get(k).and_then(|r| r.get(idx)).map_or(0, |v| v.1);
        }
    }
    let mut waypoints: Vec<WaypointShape> = Vec::with_capacity(n);
    for (k, &i) in chosen.iter().enumerate() {
        match states
            .get(k)
            .and_then(|s| s.get(i))
            .or_else(|| reference.get(k))
        {
            Some(w) => waypoints.push(*w),
            None => {
                return Err(ShapingError::RankDeficient {
                    sigma_min: 0.0,
                    ratio: 0.0,
                })
            }
        }
    }
    // Local refinement: golden section on each ψₖ with its neighbours fixed, improvements only.
    if opts.refine {
        for _sweep in 0..2 {
            for k in 0..n {
                let (Some(p), Some(t)) = (path.points.get(k), path.tangents.get(k)) else {
                    continue;
                };
                let t = unit_tangent(t)?;
                let Some(cur) = waypoints.get(k).copied() else {
                    continue;
                };
                let prev = k.checked_sub(1).and_then(|i| waypoints.get(i)).copied();
                let next = waypoints.get(k + 1).copied();
                let local = |w: &WaypointShape| {
                    w.cost
                        + prev.map_or(0.0, |a| transition(&a, w, opts))
                        + next.map_or(0.0, |b| transition(w, &b, opts))
                };
                let base = local(&cur);
                // Keep the best shape the search evaluates, so the winner is not solved twice.
                let mut found: Option<(f64, WaypointShape)> = None;
                let mut f = |psi: f64| {
                    let Some(w) = shape_psi(
                        robot,
                        p,
                        wrap(psi),
                        &t,
                        objective,
                        bounds,
                        opts.branch,
                        Some(&cur.c),
                    ) else {
                        return f64::INFINITY;
                    };
                    let v = local(&w);
                    if found.is_none_or(|(best, _)| v < best) {
                        found = Some((v, w));
                    }
                    v
                };
                golden(&mut f, cur.psi - step, cur.psi + step, 14);
                if let Some((v, w)) = found {
                    if v < base - 1e-12 {
                        if let Some(slot) = waypoints.get_mut(k) {
                            *slot = w;
                        }
                    }
                }
            }
        }
    }
    let mut total = total_cost(&waypoints, opts);
    if total > reference_cost {
        // Cannot happen with the reference among the states, but rounding never makes it worse.
        waypoints.clone_from(&reference);
        total = reference_cost;
    }
    Ok(PathShape {
        waypoints,
        reference,
        total_cost: total,
        reference_cost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_maps_into_the_half_open_circle() {
        for (a, w) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (TAU + 0.5, 0.5),
            (-0.5 - TAU, -0.5),
        ] {
            assert!((wrap(a) - w).abs() < 1e-12, "{a} → {} ≠ {w}", wrap(a));
        }
    }

    #[test]
    fn golden_section_finds_a_parabola_minimum() {
        let mut f = |x: f64| (x - 0.3).powi(2);
        let (x, v) = golden(&mut f, -1.0, 1.0, 60);
        assert!((x - 0.3).abs() < 1e-6 && v < 1e-12);
    }
}
