//! Alignment (Fig. 14, Nelson et al. 2020): orient the compliance ellipsoid along the path.
//!
//! **The paper's objective, exactly**: φ(c) = the angle between the unit tangent τ and the nearer of
//! the two most compliant principal axes of C_g(c) (the two largest eigenvalues), c ∈ [c_min, c_max].
//! It is nonconvex and nonsmooth (eigenvectors swap); the paper minimised it with fmincon. We minimise
//! it locally with Nelder–Mead (argmin) from several starts in the log-box parametrisation
//! cᵢ = exp(ln c_min + (ln c_max − ln c_min)(1 + sin uᵢ)/2), among them the best points of a log
//! grid over the box (scale invariance puts one compliance at c_max: 4 faces × 7³). **Never
//! certified**: global only at the grid's resolution.
//!
//! **Convex formulation** ([`super::principal_axis`]): make τ an eigenvector *and* the most compliant
//! axis, maximising the ratio r = λ_τ/λmax(N) of tangent to normal compliance (an SDP). If r* ≥ 1 the
//! paper's objective is exactly 0 at its solution — a certified global optimum, since φ ≥ 0.
//!
//! **Certified lower bound** where the eigenvector condition cannot be met: with δ(c) the angle
//! between τ and C_gτ, ‖P⊥C_gτ‖ ≤ sin φ (λmax − λmin) and τᵀC_gτ ≥ λmin give
//! tan δ(c) ≤ sin φ(c)(κ(c) − 1); and κ(c) ≤ ρ·κ(JJᵀ) on the box. So
//! sin φ ≥ tan δ_min / (ρ κ(JJᵀ) − 1), where tan δ_min = min ‖P⊥C_gτ‖/τᵀC_gτ is a second-order
//! cone program solved globally (Clarabel). The bound is rigorous and usually weak; a tight one is
//! the certified bracket of [`AlignmentOptions::bracket_tolerance`] (branch and bound over the
//! principal axis's direction, [`super::alignment_bound`]).
//!
//! **Which c** ([`AlignmentOptions::practical`], on by default): where the convex answer certifies
//! 0, the optimum is a whole convex set (τ an eigenvector and the most compliant axis: two linear
//! equalities and a 2×2 LMI in c), and the SDP's point is an extreme member of it. The second stage
//! ([`super::practical_axis`]) picks the member nearest the previous waypoint's c in log c, or the
//! most central in the box; its misalignment is still 0. Where the optimum is not certified 0 the
//! objective is nonconvex and `c` is the best local answer.

use super::alignment_bound::alignment_bracket;
pub use super::alignment_bound::AlignmentBracket;
use super::bounds::{normalised_jacobian, unit_tangent, Bounds};
use super::error::ShapingError;
use super::isotropy::shape_isotropy;
use super::local::nelder_mead;
use super::practical_axis::{nearest_on_axis, AxisSet};
use super::principal_axis::{normal_basis, solve_axis, Kind};
use super::result::{Certificate, EigenStructure, Method, Selection, Status};
use super::sdp::ConicProblem;
use nalgebra::{Matrix3x4, Vector3, Vector4};

/// The local (paper, fmincon-like) answer.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalAlignment {
    /// Compliances. Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// The paper's objective at `c`. Unit: \[rad\].
    pub misalignment: f64,
    /// Number of starts run.
    pub starts: usize,
    /// [`Status::Optimal`] when the best start's simplex converged, else [`Status::NotConverged`].
    pub status: Status,
}

/// The convex answer: the tangent made the most compliant principal axis.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalAxisAlignment {
    /// Compliances (NaN when infeasible). Unit: \[rad/(N·m)\].
    pub c: Vector4<f64>,
    /// Optimal λ_τ/λmax(N) (0 when τ cannot be made an eigenvector in the box).
    pub ratio: f64,
    /// The paper's objective at `c` (NaN when infeasible). Unit: \[rad\].
    pub misalignment: f64,
    /// Clarabel's certificate of the ratio.
    pub certificate: Certificate,
    /// [`Status::Infeasible`] when τ cannot be made an eigenvector.
    pub status: Status,
}

/// Result of [`shape_alignment`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignmentResult {
    /// The best compliances found (the smaller misalignment of the two answers).
    pub c: Vector4<f64>,
    /// The paper's objective at `c`. Unit: \[rad\].
    pub misalignment: f64,
    /// The compliance ellipsoid at `c`.
    pub eigen: EigenStructure,
    /// True when `misalignment` is proven globally optimal (the convex answer reached 0).
    pub certified: bool,
    /// A proven lower bound on the paper's objective over the box. Unit: \[rad\].
    pub lower_bound: f64,
    /// Status of the answer `c` came from.
    pub status: Status,
    /// Which answer `c` came from.
    pub method: Method,
    /// The local multistart answer.
    pub local: LocalAlignment,
    /// The convex principal-axis answer.
    pub principal_axis: PrincipalAxisAlignment,
    /// How `c` was chosen among the optimal compliances ([`Selection::AnyOptimal`] for the local
    /// answer or when [`AlignmentOptions::practical`] is off).
    pub selection: Selection,
    /// The certified bracket, when asked for ([`AlignmentOptions::bracket_tolerance`]) and the
    /// optimum is not certified 0.
    pub bracket: Option<AlignmentBracket>,
}

/// Options of [`shape_alignment_with`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignmentOptions {
    /// Where the optimum is certified 0, choose among the exactly aligned c the nearest `previous`
    /// (or the most central); off: the SDP's own (extreme) point.
    pub practical: bool,
    /// The previous waypoint's compliances. Unit: \[rad/(N·m)\].
    pub previous: Option<Vector4<f64>>,
    /// Width of the certified bracket [lower, misalignment] to prove where the optimum is not
    /// certified 0 (branch and bound, tens of milliseconds); `None`: the cheap deflection bound
    /// only. Unit: \[rad\].
    pub bracket_tolerance: Option<f64>,
    /// Budget of second-order cone solves of the bracket search.
    pub max_bracket_solves: usize,
}

impl Default for AlignmentOptions {
    fn default() -> Self {
        Self {
            practical: true,
            previous: None,
            bracket_tolerance: None,
            max_bracket_solves: 20_000,
        }
    }
}

/// Maps an unconstrained u to the box (log scale).
fn to_box(u: &[f64; 4], bounds: &Bounds) -> Vector4<f64> {
    let (l0, l1) = (bounds.c_min().ln(), bounds.c_max().ln());
    Vector4::from_fn(|i, _| {
        (l0 + (l1 - l0) * 0.5 * (1.0 + u[i].sin()))
            .exp()
            .clamp(bounds.c_min(), bounds.c_max())
    })
}

/// Inverse of [`to_box`] (for starts).
fn from_box(c: &Vector4<f64>, bounds: &Bounds) -> [f64; 4] {
    let (l0, l1) = (bounds.c_min().ln(), bounds.c_max().ln());
    let mut u = [0.0; 4];
    for i in 0..4 {
        let s = if l1 > l0 {
            2.0 * (c[i].ln() - l0) / (l1 - l0) - 1.0
        } else {
            0.0
        };
        u[i] = s.clamp(-1.0, 1.0).asin();
    }
    u
}

/// Grid points per axis of [`grid_starts`].
const GRID: usize = 7;
/// Best grid points kept as local starts.
const GRID_STARTS: usize = 3;

/// The best [`GRID_STARTS`] points of a log grid (GRID³ per face, one compliance at c_max) as starts.
fn grid_starts(j: &Matrix3x4<f64>, t: &Vector3<f64>, bounds: &Bounds) -> Vec<[f64; 4]> {
    let (l0, l1) = (bounds.c_min().ln(), bounds.c_max().ln());
    let level = |k: usize| (l0 + (l1 - l0) * k as f64 / (GRID - 1) as f64).exp();
    let mut scored: Vec<(f64, Vector4<f64>)> = Vec::with_capacity(4 * GRID * GRID * GRID);
    for face in 0..4 {
        for a in 0..GRID {
            for b in 0..GRID {
                for d in 0..GRID {
                    let mut it = [a, b, d].into_iter();
                    let c = Vector4::from_fn(|i, _| {
                        if i == face {
                            bounds.c_max()
                        } else {
                            it.next().map_or(bounds.c_max(), level)
                        }
                    });
                    scored.push((objective(j, &c, t), c));
                }
            }
        }
    }
    scored.sort_by(|x, y| x.0.total_cmp(&y.0));
    scored
        .iter()
        .take(GRID_STARTS)
        .map(|(_, c)| from_box(c, bounds))
        .collect()
}

/// The paper's alignment objective for compliances `c` (Fig. 14).
fn objective(j: &Matrix3x4<f64>, c: &Vector4<f64>, t: &Vector3<f64>) -> f64 {
    EigenStructure::of(j, c).misalignment(t)
}

/// Minimises the paper's alignment objective (Fig. 14) over c ∈ `bounds`, locally from several
/// starts, and solves the convex "tangent as most compliant axis" problem globally; returns both,
/// with the default [`AlignmentOptions`] (the most central exactly aligned c, no bracket search).
///
/// # Errors
/// [`ShapingError::NonFiniteJacobian`], [`ShapingError::RankDeficient`], [`ShapingError::InvalidTangent`].
pub fn shape_alignment(
    j: &Matrix3x4<f64>,
    tangent: &Vector3<f64>,
    bounds: &Bounds,
) -> Result<AlignmentResult, ShapingError> {
    shape_alignment_with(j, tangent, bounds, &AlignmentOptions::default())
}

/// [`shape_alignment`] with options: the choice among optimal c and the certified bracket.
///
/// # Errors
/// As [`shape_alignment`]; [`ShapingError::InvalidOption`] for a bracket tolerance that is not
/// finite and > 0.
pub fn shape_alignment_with(
    j: &Matrix3x4<f64>,
    tangent: &Vector3<f64>,
    bounds: &Bounds,
    opts: &AlignmentOptions,
) -> Result<AlignmentResult, ShapingError> {
    if let Some(tol) = opts.bracket_tolerance {
        if !(tol.is_finite() && tol > 0.0) {
            return Err(ShapingError::InvalidOption {
                name: "bracket_tolerance",
                value: tol,
                reason: "must be finite and > 0 rad",
            });
        }
    }
    let a = normalised_jacobian(j)?;
    let t = unit_tangent(tangent)?;
    // Convex: tangent the most compliant axis.
    let axis = solve_axis(&a, &t, bounds, Kind::TangentMostCompliant, false);
    let axis_mis = if axis.status.has_solution() {
        objective(j, &axis.c, &t)
    } else {
        f64::NAN
    };
    let principal_axis = PrincipalAxisAlignment {
        c: axis.c,
        ratio: axis.ratio,
        misalignment: axis_mis,
        certificate: axis.certificate,
        status: axis.status,
    };
    // Local multistart, as the paper's fmincon.
    let iso = shape_isotropy(j, bounds)?;
    let mut starts: Vec<[f64; 4]> = vec![from_box(&iso.c, bounds), [0.0; 4]];
    if axis.status.has_solution() {
        starts.push(from_box(&axis.c, bounds));
    }
    // Deterministic spread: the 8 sign patterns of the first three coordinates near the box corners.
    for k in 0..8u32 {
        let s = |bit: u32| if k & bit == 0 { -1.2 } else { 1.2 };
        starts.push([s(1), s(2), s(4), if k % 3 == 0 { 1.2 } else { -1.2 }]);
    }
    // Grid starts: the objective is scale-invariant in c, so one compliance can sit at c_max; a
    // log grid of the other three on each of the four faces finds the basins a handful of starts
    // misses (Fig. 14, waypoint 0: 4.19° where the corner starts stop at 6.53°).
    starts.extend(grid_starts(j, &t, bounds));
    let f = |u: &[f64; 4]| objective(j, &to_box(u, bounds), &t);
    let mut best: Option<(f64, [f64; 4], bool)> = None;
    for s in &starts {
        let out = nelder_mead(&f, s, 0.4, 400);
        if best.is_none_or(|(v, _, _)| out.cost < v) {
            best = Some((out.cost, out.u, out.converged));
        }
    }
    let (local_mis, local_u, local_conv) = best.unwrap_or((f64::NAN, [0.0; 4], false));
    let local_c = to_box(&local_u, bounds);
    let local = LocalAlignment {
        c: local_c,
        misalignment: objective(j, &local_c, &t).min(local_mis),
        starts: starts.len(),
        status: if local_conv {
            Status::Optimal
        } else {
            Status::NotConverged
        },
    };
    // Certified answers: the convex one at 0, or the SOCP lower bound.
    let zero_tol = 1e-6;
    let convex_zero =
        axis.status.has_solution() && axis.certificate.certified && axis_mis <= zero_tol;
    let mut lower_bound = if convex_zero {
        0.0
    } else {
        deflection_bound(&a, &t, bounds)
    };
    let use_axis = axis.status.has_solution() && axis_mis <= local.misalignment;
    let (mut c, mut misalignment, status, method) = if use_axis {
        (axis.c, axis_mis, axis.status, Method::Clarabel)
    } else {
        (
            local.c,
            local.misalignment,
            local.status,
            Method::LocalMultistart,
        )
    };
    let mut selection = Selection::AnyOptimal;
    if use_axis && convex_zero && opts.practical && bounds.ratio() > 1.0 {
        let cmin = bounds.c_min();
        let rho = bounds.ratio();
        let usable = opts
            .previous
            .filter(|p| p.iter().all(|v| v.is_finite() && *v > 0.0));
        let (target, sel) = match usable {
            Some(p) => (
                p.map(|v| (v / cmin).clamp(1.0, rho)),
                Selection::NearestPrevious,
            ),
            None => (Vector4::repeat(rho.sqrt()), Selection::MostCentral),
        };
        // Ratio ≥ 1: τ an eigenvector and the most compliant axis. Where the optimum ratio is
        // below 1 (τ the middle axis at the SDP's point), the polyhedron λ_τ ≥ vᵀNv with v the
        // least compliant normal direction there: τ stays among the two most compliant axes. Both
        // with a margin (half the SDP point's, at most 10 %), so the chosen c never sits on a tie
        // of eigenvalues, where the paper's "nearer axis" is undefined.
        let set = if axis.ratio >= 1.0 {
            let margin = (0.5 * (axis.ratio - 1.0)).min(0.1);
            AxisSet::Ratio(Kind::TangentMostCompliant, 1.0 + margin)
        } else {
            let (n1, n2) = normal_basis(&t);
            let cg = EigenStructure::of(&a, &axis.c).c_g;
            let n = nalgebra::Matrix2::new(
                n1.dot(&(cg * n1)),
                n1.dot(&(cg * n2)),
                n2.dot(&(cg * n1)),
                n2.dot(&(cg * n2)),
            );
            let e = n.symmetric_eigen();
            let k = usize::from(e.eigenvalues[1] < e.eigenvalues[0]);
            let lt = t.dot(&(cg * t));
            let low = e.eigenvalues[k];
            let margin = if low > 0.0 {
                (0.5 * (lt / low - 1.0)).clamp(0.0, 0.1)
            } else {
                0.0
            };
            AxisSet::AboveNormal(e.eigenvectors.column(k).into_owned(), 1.0 + margin)
        };
        let choice = nearest_on_axis(&a, &t, rho, set, &target, true);
        selection = Selection::FellBack;
        if let Some(ch) = choice {
            let cc = ch.u.map(|v| (v * cmin).clamp(cmin, bounds.c_max()));
            let mis = objective(j, &cc, &t);
            if mis <= zero_tol {
                c = cc;
                misalignment = mis;
                selection = sel;
            }
        }
    }
    let bracket = match opts.bracket_tolerance {
        Some(tol) if !convex_zero && misalignment.is_finite() => {
            let b = alignment_bracket(
                &a,
                &t,
                bounds.ratio(),
                misalignment,
                tol,
                opts.max_bracket_solves,
            );
            lower_bound = lower_bound.max(b.lower);
            Some(b)
        }
        _ => None,
    };
    Ok(AlignmentResult {
        c,
        misalignment,
        eigen: EigenStructure::of(j, &c),
        certified: use_axis && convex_zero,
        lower_bound,
        status,
        method,
        local,
        principal_axis,
        selection,
        bracket,
    })
}

/// The certified lower bound on the paper's objective from the deflection SOCP (module docs).
fn deflection_bound(a: &Matrix3x4<f64>, t: &Vector3<f64>, bounds: &Bounds) -> f64 {
    let rho = bounds.ratio();
    let (n1, n2) = normal_basis(t);
    // Variables (x₁..x₄, t, s): minimise s s.t. ‖(o₁, o₂)‖ ≤ s, λ_τ(x) = 1, box.
    let mut p = ConicProblem::new(6, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let mut lt = vec![0.0; 6];
    let mut o1 = vec![0.0; 6];
    let mut o2 = vec![0.0; 6];
    for i in 0..4 {
        let col = a.column(i);
        let pt = col.dot(t);
        lt[i] = pt * pt;
        o1[i] = pt * col.dot(&n1);
        o2[i] = pt * col.dot(&n2);
    }
    p.eq(&[(lt, 1.0)]);
    let mut sv = vec![0.0; 6];
    sv[5] = 1.0;
    p.soc(&[(sv, 0.0), (o1, 0.0), (o2, 0.0)]);
    p.homogenised_box(rho);
    let sol = p.solve(1e-10);
    if !sol.status.has_solution() || !sol.dual.is_finite() {
        return 0.0;
    }
    // The dual objective is the proven bound (less the solver tolerance).
    let tan_delta = (sol.dual - 1e-9).max(0.0);
    let ev = (a * a.transpose()).symmetric_eigenvalues();
    let kmax = rho * ev.max() / ev.min();
    if kmax.is_nan() || kmax <= 1.0 {
        return 0.0;
    }
    (tan_delta / (kmax - 1.0)).min(1.0).asin()
}
