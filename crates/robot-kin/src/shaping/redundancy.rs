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
//! result is never worse than it in the total cost (and, per waypoint, never worse in f) whenever it
//! satisfies the constraints below.
//!
//! **A path a robot can follow, beside a patient** ([`shape_path_with`]). Hard constraints, applied
//! in the DP and the refinement alike:
//! * ψ rate: |wrap(ψₖ − ψₖ₋₁)| ≤ [`RedundancyOptions::psi_rate`] per waypoint step (default
//!   [`DEFAULT_PSI_RATE`]);
//! * joint rate: |wrap(θᵢ,ₖ − θᵢ,ₖ₋₁)| ≤ [`RedundancyOptions::joint_rate`] per waypoint step (default
//!   [`DEFAULT_JOINT_RATE`]);
//! * with a [`HumanArm`], the clearance between the robot's links and the arm (beyond the contact
//!   ball at the handle) ≥ [`RedundancyOptions::clearance`] (default [`DEFAULT_CLEARANCE`]); every
//!   waypoint reports its clearance.
//!
//! When no ψ path meets them, the fixed-elbow path is returned and [`PathShape::constraints_met`]
//! says so.
//!
//! **Practical compliances.** The DP ranks ψ by the certified optimum of the objective at ψ (κ* for
//! isotropy, the optimal ratio for the modes, the misalignment for alignment); once the path is
//! chosen, each waypoint's c is re-chosen by the second stage (ε = [`RedundancyOptions::epsilon`]):
//! [`shape_isotropy_practical`] along the path, [`super::shape_mode_practical`] and the practical
//! choice of [`super::shape_alignment_with`] nearest the previous waypoint's c, so c changes smoothly
//! while the objective stays within (1 + ε) of its optimum. The DP's smoothness term on ln c is
//! therefore skipped with ε > 0 (the first-stage c it would compare is an arbitrary member of a flat
//! optimum), except for the passive mode, whose optimum c = c_max is unique.

use super::alignment::{shape_alignment_with, AlignmentOptions};
use super::bounds::{unit_tangent, Bounds};
use super::error::ShapingError;
use super::isotropy::{
    shape_isotropy, shape_isotropy_along, shape_isotropy_from, shape_isotropy_practical,
    DEFAULT_EPSILON,
};
use super::local::golden_section;
use super::modes::{shape_mode_practical, Mode};
use super::result::{EigenStructure, Status};
use crate::human_arm::HumanArm;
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
    /// ε of the practical second stage along the path (isotropy, modes; alignment chooses among
    /// its exactly aligned c when ε > 0); 0: the first stage's own optimum.
    pub epsilon: f64,
    /// Largest elbow-angle step |Δψ| between neighbouring waypoints. Unit: \[rad per waypoint\].
    pub psi_rate: f64,
    /// Largest joint-angle step |Δθᵢ| between neighbouring waypoints. Unit: \[rad per waypoint\].
    pub joint_rate: f64,
    /// Smallest admissible clearance between the robot and the arm, when an arm is given. Unit: \[m\].
    pub clearance: f64,
}

/// Default ψ rate: 0.25 rad (≈ 14°) per waypoint step, three cells of the default 72-point grid.
/// The fixed-elbow paths the paper plans step by at most 0.07 rad (line, z = 0; about 0.09 m of
/// hand travel per step) and 0.03 rad (helix, pseudoinverse); 0.25 rad leaves the search room to
/// move the elbow while ruling out the 1.06 rad jump an unconstrained DP makes on the line with the
/// VSM's bounds.
pub const DEFAULT_PSI_RATE: f64 = 0.25;

/// Default joint rate: 0.35 rad (≈ 20°) per waypoint step. The paper's fixed-elbow line steps its
/// joints by at most 0.12 rad (z = 0 elbow), this project's 100-point helix by 0.02 rad (pseudoinverse); 0.35 rad admits any
/// ψ step within [`DEFAULT_PSI_RATE`] on these paths while ruling out the θ1 0.37 → −0.48 flip.
pub const DEFAULT_JOINT_RATE: f64 = 0.35;

/// Default clearance margin: 0.05 in the robot's units (5 cm for a metre-long arm): about a
/// fist's thickness of soft tissue and clothing around the limb segments, which the arm
/// polyline (bone axes) does not model.
pub const DEFAULT_CLEARANCE: f64 = 0.05;

impl Default for RedundancyOptions {
    fn default() -> Self {
        Self {
            grid: 72,
            psi_weight: 0.05,
            c_weight: 0.005,
            refine: true,
            branch: IkBranch::PRIMARY,
            epsilon: DEFAULT_EPSILON,
            psi_rate: DEFAULT_PSI_RATE,
            joint_rate: DEFAULT_JOINT_RATE,
            clearance: DEFAULT_CLEARANCE,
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
        if !(self.epsilon.is_finite() && (0.0..=10.0).contains(&self.epsilon)) {
            return Err(ShapingError::InvalidOption {
                name: "epsilon",
                value: self.epsilon,
                reason: "must be finite and in [0, 10]",
            });
        }
        for (name, v) in [("psi_rate", self.psi_rate), ("joint_rate", self.joint_rate)] {
            if v.is_nan() || v <= 0.0 {
                return Err(ShapingError::InvalidOption {
                    name,
                    value: v,
                    reason: "must be > 0 rad per waypoint (+inf: no limit)",
                });
            }
        }
        if !(self.clearance >= 0.0 && self.clearance.is_finite()) {
            return Err(ShapingError::InvalidOption {
                name: "clearance",
                value: self.clearance,
                reason: "must be finite and ≥ 0 m",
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
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
    /// Whether the inner shaping is certified global (isotropy with ε > 0: κ within (1 + ε) of the
    /// certified optimum).
    pub certified: bool,
    /// Status of the inner shaping.
    pub status: Status,
    /// The certified optimal κ* at this θ (isotropy), else NaN.
    pub kappa_star: f64,
    /// Clearance between the robot and the arm beyond the contact ball; NaN without an arm,
    /// +∞ when nothing is left to compare. Unit: \[m\].
    pub clearance: f64,
}

/// Result of [`shape_path`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
    /// Whether `waypoints` meets the ψ-rate, joint-rate and clearance constraints
    /// ([`RedundancyOptions`]); `false` when no ψ path met them and the fixed-elbow path was kept,
    /// or for a fixed-elbow path that breaks them.
    pub constraints_met: bool,
}

impl PathShape {
    /// Largest |wrap(ψₖ − ψₖ₋₁)| along `waypoints`. Unit: \[rad\].
    pub fn max_psi_step(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| wrap(w[1].psi - w[0].psi).abs())
            .fold(0.0, f64::max)
    }

    /// Largest |wrap(θᵢ,ₖ − θᵢ,ₖ₋₁)| along `waypoints`. Unit: \[rad\].
    pub fn max_joint_step(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| joint_step(&w[0].theta, &w[1].theta))
            .fold(0.0, f64::max)
    }

    /// Smallest clearance along `waypoints` (NaN without an arm). Unit: \[m\].
    pub fn min_clearance(&self) -> f64 {
        self.waypoints
            .iter()
            .map(|w| w.clearance)
            .fold(f64::NAN, f64::min)
    }

    /// Largest |Δ log10 cᵢ| between neighbouring waypoints.
    pub fn max_log10_c_step(&self) -> f64 {
        self.waypoints
            .windows(2)
            .map(|w| {
                (0..4)
                    .map(|i| (w[1].c[i].log10() - w[0].c[i].log10()).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    }
}

/// Largest wrapped joint step between two configurations. Unit: \[rad\].
fn joint_step(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
    (0..4).map(|i| wrap(b[i] - a[i]).abs()).fold(0.0, f64::max)
}

#[allow(clippy::too_many_arguments)] // private: the waypoint problem, the warm start and ε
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
    epsilon: f64,
) -> Result<WaypointShape, ShapingError> {
    let j: Matrix3x4<f64> = robot
        .jacobian(theta, Space::Input)
        .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
    let cond_j = condition_number(&j);
    let mut kappa_star = f64::NAN;
    let (c, cost, ratio, certified, status) = match objective {
        Objective::Isotropy => {
            let r = if epsilon > 0.0 {
                shape_isotropy_practical(&j, bounds, epsilon, warm)?
            } else {
                match warm {
                    Some(prev) => shape_isotropy_from(&j, bounds, prev)?,
                    None => shape_isotropy(&j, bounds)?,
                }
            };
            kappa_star = r.kappa_star;
            // The node cost is the certified optimum, whatever c the second stage picked.
            (r.c, r.kappa_star.ln(), f64::NAN, r.certified(), r.status)
        }
        Objective::Alignment => {
            let opts = AlignmentOptions {
                practical: epsilon > 0.0,
                previous: warm.copied(),
                ..AlignmentOptions::default()
            };
            let r = shape_alignment_with(&j, tangent, bounds, &opts)?;
            (r.c, r.misalignment, f64::NAN, r.certified, r.status)
        }
        Objective::Mode(mode) => {
            let r = shape_mode_practical(&j, tangent, mode, bounds, epsilon, warm)?;
            // The node cost is the certified optimum, whatever c the second stage picked.
            let cost = match mode {
                Mode::Corrective => -r.ratio_star.ln(),
                Mode::Passive => -r.eigen.eigenvalues.x.ln(),
                _ => r.ratio_star.ln(),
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
        kappa_star,
        clearance: f64::NAN,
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
    shape_at(robot, &theta, psi, tangent, objective, bounds, warm, 0.0).ok()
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

/// Refines ψ around `centre` by golden-section search on [ψ − step, ψ + step]: `shape` shapes the
/// waypoint at a ψ (or refuses), `score` ranks a shape. Returns the best shape the search evaluated
/// with its score, so the winner is not solved twice.
fn refine_psi(
    centre: f64,
    step: f64,
    iters: u64,
    shape: &dyn Fn(f64) -> Option<WaypointShape>,
    score: &dyn Fn(&WaypointShape) -> f64,
) -> Option<(f64, WaypointShape)> {
    let found: std::cell::RefCell<Option<(f64, WaypointShape)>> = std::cell::RefCell::new(None);
    let f = |psi: f64| {
        let Some(w) = shape(wrap(psi)) else {
            return f64::INFINITY;
        };
        let v = score(&w);
        let mut best = found.borrow_mut();
        if best.as_ref().is_none_or(|(b, _)| v < *b) {
            *best = Some((v, w));
        }
        v
    };
    golden_section(&f, centre - step, centre + step, iters);
    found.into_inner()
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
        Some((theta, psi)) => shape_at(robot, &theta, psi, &t, objective, bounds, None, 0.0).ok(),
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
        let shape = |psi: f64| {
            shape_psi(
                robot,
                p,
                psi,
                &t,
                objective,
                bounds,
                opts.branch,
                Some(&bg.c),
            )
        };
        let found = refine_psi(bg.psi, step, 20, &shape, &|w| w.cost).map(|(_, w)| w);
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
    let best = best.ok_or(ShapingError::RankDeficient {
        sigma_min: 0.0,
        ratio: 0.0,
    })?;
    if opts.epsilon > 0.0 {
        // The practical choice at the winning ψ: the most central ε-optimal c.
        return shape_at(
            robot,
            &best.theta,
            best.psi,
            &t,
            objective,
            bounds,
            None,
            opts.epsilon,
        );
    }
    Ok(best)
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

/// What the path search holds fixed: the options, the objective and whether the ln c term counts.
#[derive(Debug, Clone, Copy)]
struct Rules<'a> {
    opts: &'a RedundancyOptions,
    /// The ln c smoothness term (skipped for isotropy with ε > 0, module docs).
    c_term: bool,
}

/// Smoothness cost between consecutive waypoint shapings; +∞ when the step breaks the ψ or joint
/// rate.
fn transition(a: &WaypointShape, b: &WaypointShape, rules: &Rules<'_>) -> f64 {
    let opts = rules.opts;
    let dpsi = wrap(b.psi - a.psi);
    if dpsi.abs() > opts.psi_rate || joint_step(&a.theta, &b.theta) > opts.joint_rate {
        return f64::INFINITY;
    }
    let mut dc = 0.0;
    if rules.c_term {
        for i in 0..4 {
            let d = b.c[i].ln() - a.c[i].ln();
            dc += d * d;
        }
    }
    opts.psi_weight * dpsi * dpsi + opts.c_weight * dc
}

fn total_cost(w: &[WaypointShape], rules: &Rules<'_>) -> f64 {
    let nodes: f64 = w.iter().map(|s| s.cost).sum();
    let edges: f64 = w
        .windows(2)
        .map(|p| match p {
            [a, b] => transition(a, b, rules),
            _ => 0.0,
        })
        .sum();
    nodes + edges
}

/// Whether a shaping keeps the clearance margin (always, without an arm).
fn clear(w: &WaypointShape, opts: &RedundancyOptions) -> bool {
    w.clearance.is_nan() || w.clearance >= opts.clearance
}

/// Shapes a whole path for `objective` with the elbow placed by `elbow`
/// ([`Elbow::Free`]: dynamic programming over the ψ grid, then refinement; never worse in total cost
/// than the z = 0 elbow, which is returned as `reference`). No arm: [`shape_path_with`] with `None`.
///
/// # Errors
/// As [`shape_path_with`].
pub fn shape_path(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    elbow: Elbow,
    bounds: &Bounds,
    opts: &RedundancyOptions,
) -> Result<PathShape, ShapingError> {
    shape_path_with(robot, path, objective, elbow, bounds, opts, None)
}

/// Clearance of the robot at `theta` from the arm polyline `line` (NaN without one).
fn clearance_of(robot: &Robot, theta: &Vector4<f64>, line: Option<&Vec<Vector3<f64>>>) -> f64 {
    match line {
        None => f64::NAN,
        // A configuration whose clearance cannot be computed (non-finite) is not admissible.
        Some(l) => HumanArm::clearance(robot, theta, l).unwrap_or(f64::NEG_INFINITY),
    }
}

/// [`shape_path`] beside a patient: with `arm`, elbow placements closer to the arm than
/// [`RedundancyOptions::clearance`] are excluded from the free-ψ search and every waypoint reports
/// its clearance; the ψ and joint rates of the options bound every step (module docs). With a fixed
/// elbow (z = 0, pseudoinverse) nothing is excluded and the clearance is only reported.
///
/// # Errors
/// [`ShapingError::InvalidOption`] for an empty path or bad options, [`ShapingError::InvalidTangent`],
/// [`ShapingError::Kinematics`] for a waypoint the robot cannot reach or an arm that cannot reach a
/// waypoint (or a malformed arm), and the shaping errors of a fixed-elbow waypoint (e.g.
/// [`ShapingError::RankDeficient`] at a singular configuration).
pub fn shape_path_with(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    elbow: Elbow,
    bounds: &Bounds,
    opts: &RedundancyOptions,
    arm: Option<&HumanArm>,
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
    let lines: Option<Vec<Vec<Vector3<f64>>>> = match arm {
        None => None,
        Some(a) => {
            a.check(n)
                .map_err(|source| ShapingError::Kinematics { index: 0, source })?;
            let mut v = Vec::with_capacity(n);
            for (index, p) in path.points.iter().enumerate() {
                v.push(
                    a.polyline(index, p)
                        .map_err(|source| ShapingError::Kinematics { index, source })?,
                );
            }
            Some(v)
        }
    };
    let line = |k: usize| lines.as_ref().and_then(|l| l.get(k));
    let rules = Rules {
        opts,
        c_term: !(opts.epsilon > 0.0 && objective != Objective::Mode(Mode::Passive)),
    };
    let fixed_kind = if elbow == Elbow::Pinv {
        Elbow::Pinv
    } else {
        Elbow::Z0
    };
    let fixed = fixed_elbow(robot, &path.points, fixed_kind)?;
    // The reference, sequentially: each waypoint warm-started from (and, for practical isotropy,
    // chosen nearest) the previous waypoint's c.
    let reference = shape_sequence(
        robot,
        path,
        objective,
        bounds,
        &fixed,
        lines.as_deref(),
        opts.epsilon,
    )?;
    let reference_cost = total_cost(&reference, &rules);
    let reference_ok = reference_cost.is_finite() && reference.iter().all(|w| clear(w, opts));
    if elbow != Elbow::Free {
        return Ok(PathShape {
            waypoints: reference.clone(),
            reference,
            total_cost: reference_cost,
            reference_cost,
            constraints_met: reference_ok,
        });
    }
    // States per waypoint: the fixed elbow (first-stage c, like the grid), then the grid.
    let step = TAU / opts.grid as f64;
    let mut states: Vec<Vec<WaypointShape>> = Vec::with_capacity(n);
    // The c last found at each grid angle, warm-starting the same angle at the next waypoint.
    let mut grid_c: Vec<Option<Vector4<f64>>> = vec![None; opts.grid];
    let mut prev_ref: Option<Vector4<f64>> = None;
    for (k, p) in path.points.iter().enumerate() {
        let t = path.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        let t = unit_tangent(&t)?;
        let mut s = Vec::with_capacity(opts.grid + 1);
        if let Some((theta, psi)) = fixed.get(k) {
            if let Ok(mut w) = shape_at(
                robot,
                theta,
                *psi,
                &t,
                objective,
                bounds,
                prev_ref.as_ref(),
                0.0,
            ) {
                prev_ref = Some(w.c);
                w.clearance = clearance_of(robot, &w.theta, line(k));
                if w.cost.is_finite() && clear(&w, opts) {
                    s.push(w);
                }
            }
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
            if let Some(mut w) = shaped {
                w.clearance = clearance_of(robot, &w.theta, line(k));
                if w.cost.is_finite() && clear(&w, opts) {
                    s.push(w);
                }
            }
        }
        states.push(s);
    }
    // Dynamic programming (Viterbi) over the states; infeasible steps cost +∞.
    let mut acc: Vec<Vec<(f64, usize)>> = Vec::with_capacity(n);
    for (k, sk) in states.iter().enumerate() {
        let mut row = Vec::with_capacity(sk.len());
        for s in sk {
            let best = match (k, acc.last(), k.checked_sub(1).and_then(|i| states.get(i))) {
                (0, _, _) | (_, None, _) | (_, _, None) => (s.cost, 0),
                (_, Some(prev_acc), Some(prev)) => {
                    let mut b = (f64::INFINITY, 0);
                    for (i, (pa, ps)) in prev_acc.iter().zip(prev).enumerate() {
                        let v = pa.0 + transition(ps, s, &rules) + s.cost;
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
    let feasible = acc
        .last()
        .is_some_and(|last| last.iter().any(|v| v.0.is_finite()))
        && states.iter().all(|s| !s.is_empty());
    if !feasible {
        // No ψ path meets the constraints: keep the fixed elbow and say so.
        return Ok(PathShape {
            waypoints: reference.clone(),
            reference,
            total_cost: reference_cost,
            reference_cost,
            constraints_met: false,
        });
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
    // Local refinement: golden section on each ψₖ with its neighbours fixed, improvements only,
    // within the constraints.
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
                    if !clear(w, opts) {
                        return f64::INFINITY;
                    }
                    w.cost
                        + prev.map_or(0.0, |a| transition(&a, w, &rules))
                        + next.map_or(0.0, |b| transition(w, &b, &rules))
                };
                let base = local(&cur);
                let shape = |psi: f64| {
                    let mut w = shape_psi(
                        robot,
                        p,
                        psi,
                        &t,
                        objective,
                        bounds,
                        opts.branch,
                        Some(&cur.c),
                    )?;
                    w.clearance = clearance_of(robot, &w.theta, line(k));
                    Some(w)
                };
                let found = refine_psi(cur.psi, step, 14, &shape, &local);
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
    // The chosen elbow path, re-shaped in order: the practical second stage picks each c nearest
    // the previous waypoint's (the DP above ranked ψ by the certified optimum).
    if opts.epsilon > 0.0 {
        let chosen: Vec<(Vector4<f64>, f64)> = waypoints.iter().map(|w| (w.theta, w.psi)).collect();
        waypoints = shape_sequence(
            robot,
            path,
            objective,
            bounds,
            &chosen,
            lines.as_deref(),
            opts.epsilon,
        )?;
    }
    let mut total = total_cost(&waypoints, &rules);
    let mut constraints_met = total.is_finite() && waypoints.iter().all(|w| clear(w, opts));
    if reference_ok && total > reference_cost {
        // Cannot happen with the reference among the states, but rounding never makes it worse.
        waypoints.clone_from(&reference);
        total = reference_cost;
        constraints_met = true;
    }
    Ok(PathShape {
        waypoints,
        reference,
        total_cost: total,
        reference_cost,
        constraints_met,
    })
}

/// Shapes the configurations `elbows` (θ, ψ) of a path in order, each warm-started from (and for
/// practical isotropy chosen nearest) the previous waypoint's c; fills in the clearance.
#[allow(clippy::too_many_arguments)] // private: the path problem and how to walk it
fn shape_sequence(
    robot: &Robot,
    path: &Path,
    objective: Objective,
    bounds: &Bounds,
    elbows: &[(Vector4<f64>, f64)],
    lines: Option<&[Vec<Vector3<f64>>]>,
    epsilon: f64,
) -> Result<Vec<WaypointShape>, ShapingError> {
    if objective == Objective::Isotropy && epsilon > 0.0 {
        // The whole path at once: the smoothest ε-optimal compliances (shape_isotropy_along).
        let mut js = Vec::with_capacity(elbows.len());
        for (k, (theta, _)) in elbows.iter().enumerate() {
            js.push(
                robot
                    .jacobian(theta, Space::Input)
                    .map_err(|source| ShapingError::Kinematics { index: k, source })?,
            );
        }
        let rs = shape_isotropy_along(&js, bounds, epsilon)?;
        let mut out = Vec::with_capacity(elbows.len());
        for (k, ((theta, psi), r)) in elbows.iter().zip(&rs).enumerate() {
            let t = path.tangents.get(k).copied().unwrap_or_else(Vector3::x);
            let t = unit_tangent(&t)?;
            out.push(WaypointShape {
                theta: *theta,
                psi: *psi,
                c: r.c,
                cost: if r.kappa_star.is_finite() {
                    r.kappa_star.ln()
                } else {
                    f64::INFINITY
                },
                kappa: r.kappa,
                misalignment: r.eigen.misalignment(&t),
                ratio: f64::NAN,
                cond_j: condition_number(&js[k]),
                eigen: r.eigen,
                certified: r.certified(),
                status: r.status,
                kappa_star: r.kappa_star,
                clearance: clearance_of(robot, theta, lines.and_then(|l| l.get(k))),
            });
        }
        return Ok(out);
    }
    let mut out: Vec<WaypointShape> = Vec::with_capacity(elbows.len());
    for (k, (theta, psi)) in elbows.iter().enumerate() {
        let t = path.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        let warm = out.last().map(|w| w.c);
        let mut shaped = shape_at(
            robot,
            theta,
            *psi,
            &t,
            objective,
            bounds,
            warm.as_ref(),
            epsilon,
        )
        .map_err(|e| match e {
            ShapingError::Kinematics { source, .. } => {
                ShapingError::Kinematics { index: k, source }
            }
            other => other,
        })?;
        shaped.clearance = clearance_of(robot, theta, lines.and_then(|l| l.get(k)));
        out.push(shaped);
    }
    Ok(out)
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
}
