//! Isotropy (Figs. 15 and 18, Nelson et al. 2020): choose the actuator compliances c that make the
//! compliance ellipsoid of C_g(c) = Σ cᵢ jᵢjᵢᵀ as round as possible, i.e. maximise λmin/λmax.
//!
//! C_g is linear in c and κ(C_g(c)) is invariant under c → σc, so with x = c/λmin-scale and t the
//! scale of the box the problem is the semidefinite program (bounds homogenised)
//!
//! ```text
//! minimise κ  over x ∈ ℝ⁴, t ≥ 0, κ
//! s.t.  Σ xᵢ jᵢjᵢᵀ ≽ I,   Σ xᵢ jᵢjᵢᵀ ≼ κ I,   c_min t ≤ xᵢ ≤ c_max t,
//! ```
//!
//! and c = σx for any σ that puts it back in the box (we report the log-centred one,
//! σ = √(c_min c_max / (min x · max x)), the choice with the most room on both sides). It is solved
//! globally two ways: Clarabel with PSD cones ([`IsotropySolver::Clarabel`]) and the fixed-size
//! barrier method of [`super::fast_isotropy`] ([`IsotropySolver::Fast`]). Either way the
//! certificate is computed the same way, from a dual feasible point in closed form, so the reported
//! gap is a proof, not the solver's opinion.

use super::bounds::{normalised_jacobian, Bounds};
use super::error::ShapingError;
use super::fast_isotropy::{dual_bound, kappa_of, solve_fast, solve_fast_warm, weighted_gram};
use super::practical::solve_practical;
use super::result::{
    Certificate, EigenStructure, IsotropyResult, Method, Selection, Start, Status, CERTIFIED_GAP,
};
use super::sdp::{smat3, ConicProblem};
use nalgebra::{Matrix3, Matrix3x4, Vector4};

/// Which solver [`shape_isotropy_with`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum IsotropySolver {
    /// The fast barrier solver, falling back to Clarabel if it cannot certify (the default).
    #[default]
    Auto,
    /// The fast barrier solver only.
    Fast,
    /// Clarabel only.
    Clarabel,
}

/// Maximises λmin/λmax of C_g = J diag(c) Jᵀ over c ∈ `bounds`, certified global.
///
/// `j` is the 3×4 Jacobian in the compliance space (the actuator-input Jacobian of eq. 19 by default).
///
/// # Errors
/// [`ShapingError::NonFiniteJacobian`] or [`ShapingError::RankDeficient`] for a bad `j`.
pub fn shape_isotropy(j: &Matrix3x4<f64>, bounds: &Bounds) -> Result<IsotropyResult, ShapingError> {
    shape_isotropy_with(j, bounds, IsotropySolver::Auto)
}

/// [`shape_isotropy`] with an explicit solver choice.
///
/// # Errors
/// As [`shape_isotropy`].
pub fn shape_isotropy_with(
    j: &Matrix3x4<f64>,
    bounds: &Bounds,
    solver: IsotropySolver,
) -> Result<IsotropyResult, ShapingError> {
    isotropy(j, bounds, solver, None)
}

/// [`shape_isotropy`] warm-started from the compliances `previous` of a nearby problem — the
/// previous waypoint's `c` along a path, where consecutive Jacobians differ little.
///
/// The fast solver starts from `previous` pushed back into the interior (a convex combination with
/// its cold start) at a correspondingly small barrier parameter. The answer carries the same
/// certificate as a cold solve (the closed-form dual bound, gap ≤ [`CERTIFIED_GAP`]); if the warm
/// start does not certify, or `previous` is unusable (not positive and finite, or singular for
/// `j`), the solve is repeated cold, which [`IsotropyResult::start`] reports as
/// [`Start::WarmFellBack`]. Clarabel remains the last resort, as in [`shape_isotropy`].
///
/// # Errors
/// As [`shape_isotropy`] (a bad `previous` is not an error).
pub fn shape_isotropy_from(
    j: &Matrix3x4<f64>,
    bounds: &Bounds,
    previous: &Vector4<f64>,
) -> Result<IsotropyResult, ShapingError> {
    isotropy(j, bounds, IsotropySolver::Auto, Some(previous))
}

/// The default tolerance ε of [`shape_isotropy_practical`]: 1 % above the certified optimum. Over
/// the paper's line and helix this leaves a box ratio of 4–25 in c around the optimum, enough for the
/// c of neighbouring waypoints to stay within a factor ≈ 3 of each other (tests/shaping_practical.rs).
pub const DEFAULT_EPSILON: f64 = 0.01;

/// Largest ε accepted by [`shape_isotropy_practical`] (a factor 11 above the optimum is no longer
/// "near optimal").
const MAX_EPSILON: f64 = 10.0;

/// Practical, certified isotropy: the certified optimum κ* first ([`shape_isotropy`], warm-started
/// from `previous` when given), then, among the compliances with κ(c) ≤ (1 + ε)β — β the proven
/// lower bound on the optimum, so κ(c) ≤ (1 + ε)·κ_opt — the c nearest `previous` in log c (the
/// previous waypoint's c along a path), or without `previous` the most central in the box (nearest
/// √(c_min c_max) in log c). The second stage is a convex problem (κ ≤ t is an LMI in (c, s) for
/// fixed t; module `practical`) solved by a fixed-size barrier method.
///
/// The result reports κ(c) (`kappa`), κ* (`kappa_star`), ε (`epsilon`) and how c was chosen
/// (`selection`); `certified()` means the first stage is certified and κ(c) ≤ (1 + ε)β. `epsilon
/// = 0` returns the first stage's own optimum ([`Selection::AnyOptimal`]); when the second stage
/// cannot start (first stage not certified, or ε below its gap) the first stage's c is returned
/// with [`Selection::FellBack`].
///
/// # Errors
/// As [`shape_isotropy`]; [`ShapingError::InvalidOption`] for ε outside [0, 10] or non-finite.
pub fn shape_isotropy_practical(
    j: &Matrix3x4<f64>,
    bounds: &Bounds,
    epsilon: f64,
    previous: Option<&Vector4<f64>>,
) -> Result<IsotropyResult, ShapingError> {
    check_epsilon(epsilon)?;
    let usable = previous.filter(|p| p.iter().all(|v| v.is_finite() && *v > 0.0));
    let first = isotropy(j, bounds, IsotropySolver::Auto, usable)?;
    let rho = bounds.ratio();
    if epsilon == 0.0 || rho <= 1.0 {
        return Ok(first);
    }
    let mut fell_back = first;
    fell_back.selection = Selection::FellBack;
    fell_back.epsilon = epsilon;
    let beta = first.certificate.bound;
    if !(first.certificate.certified && beta > 0.0) {
        return Ok(fell_back);
    }
    let a = normalised_jacobian(j)?;
    // A hair below (1 + ε)β, so rounding in the reported κ can never cross the promise.
    let t = (1.0 + epsilon) * beta * (1.0 - 1e-9);
    let cmin = bounds.c_min();
    let (target, selection) = match usable {
        Some(p) => (
            p.map(|v| (v / cmin).clamp(1.0, rho)),
            Selection::NearestPrevious,
        ),
        None => (Vector4::repeat(rho.sqrt()), Selection::MostCentral),
    };
    let u_star = first.c.map(|v| (v / cmin).clamp(1.0, rho));
    let Some(out) = solve_practical(&a, rho, t, &target, &u_star) else {
        return Ok(fell_back);
    };
    let c = out.u.map(|v| (v * cmin).clamp(cmin, bounds.c_max()));
    let eigen = EigenStructure::of(j, &c);
    let mut kappa = eigen.aspect_ratio();
    if !kappa.is_finite() {
        kappa = kappa_of(&weighted_gram(&a, &c));
    }
    if kappa.is_nan() || kappa > (1.0 + epsilon) * beta {
        // Cannot happen for a strictly feasible barrier iterate; never report a broken promise.
        return Ok(fell_back);
    }
    Ok(IsotropyResult {
        c,
        kappa,
        eigen,
        certificate: first.certificate,
        status: if out.converged {
            first.status
        } else {
            Status::ReducedAccuracy
        },
        method: first.method,
        iterations: first.iterations + out.iterations,
        start: first.start,
        kappa_star: first.kappa,
        epsilon,
        selection,
    })
}

/// The ε of every second stage: finite and in [0, 10].
pub(crate) fn check_epsilon(epsilon: f64) -> Result<(), ShapingError> {
    if epsilon.is_finite() && (0.0..=MAX_EPSILON).contains(&epsilon) {
        Ok(())
    } else {
        Err(ShapingError::InvalidOption {
            name: "epsilon",
            value: epsilon,
            reason: "must be finite and in [0, 10]",
        })
    }
}

/// Practical, certified isotropy along a path of Jacobians `js`: every waypoint within (1 + ε) of
/// its certified optimum, the compliances as smooth along the path as the ε-sets allow.
///
/// A greedy walk ([`shape_isotropy_practical`] from each previous c) can be forced into a jump
/// where the optimum moves to another region of c (the paper's helix, waypoint 81: the region
/// the walk is in stops being ε-optimal). Here two walks are made, forward from the most central c
/// and backward from the last waypoint, and at each waypoint the c is chosen on the segment between
/// the two (every point of it is ε-optimal: {c : κ(c) ≤ t} is convex for fixed t) by dynamic
/// programming over 21 points per segment, minimising Σₖ ‖ln cₖ − ln cₖ₋₁‖² (a small preference for
/// the forward walk keeps the first waypoint the most central). Each result is reported as by
/// [`shape_isotropy_practical`], with [`Selection::Smoothest`].
///
/// # Errors
/// As [`shape_isotropy_practical`] at any waypoint (its index is not reported: check the Jacobians
/// first to know it).
pub fn shape_isotropy_along(
    js: &[Matrix3x4<f64>],
    bounds: &Bounds,
    epsilon: f64,
) -> Result<Vec<IsotropyResult>, ShapingError> {
    let mut fwd: Vec<IsotropyResult> = Vec::with_capacity(js.len());
    for j in js {
        let prev = fwd.last().map(|r| r.c);
        fwd.push(shape_isotropy_practical(j, bounds, epsilon, prev.as_ref())?);
    }
    if epsilon == 0.0 || js.len() < 2 || fwd.iter().any(|r| r.selection == Selection::FellBack) {
        return Ok(fwd);
    }
    let n = js.len();
    let mut bwd: Vec<Vector4<f64>> = vec![Vector4::zeros(); n];
    // The backward walk's first stage proves its own lower bound on the same optimum; the larger
    // of the two is proven too, and every point of the segment is within (1 + ε) of it.
    let mut beta: Vec<f64> = fwd.iter().map(|r| r.certificate.bound).collect();
    let mut next = fwd[n - 1].c;
    for k in (0..n).rev() {
        let r = shape_isotropy_practical(&js[k], bounds, epsilon, Some(&next))?;
        if r.selection == Selection::FellBack {
            return Ok(fwd);
        }
        bwd[k] = r.c;
        beta[k] = beta[k].max(r.certificate.bound);
        next = r.c;
    }
    const STEPS: usize = 20;
    const PREFER_FORWARD: f64 = 1e-4;
    let fc: Vec<Vector4<f64>> = fwd.iter().map(|r| r.c).collect();
    let cand = |k: usize, l: usize| {
        let lam = l as f64 / STEPS as f64;
        fc[k] * (1.0 - lam) + bwd[k] * lam
    };
    // ln of every candidate, once.
    let logs: Vec<[Vector4<f64>; STEPS + 1]> = (0..n)
        .map(|k| std::array::from_fn(|l| cand(k, l).map(f64::ln)))
        .collect();
    let dist = |k: usize, m: usize, l: usize| (logs[k - 1][m] - logs[k][l]).norm_squared();
    let mut acc: Vec<[(f64, usize); STEPS + 1]> = Vec::with_capacity(n);
    let mut first = [(0.0, 0); STEPS + 1];
    for (l, slot) in first.iter_mut().enumerate() {
        *slot = (PREFER_FORWARD * l as f64, 0);
    }
    acc.push(first);
    for k in 1..n {
        let mut row = [(f64::INFINITY, 0); STEPS + 1];
        for (l, slot) in row.iter_mut().enumerate() {
            for (m, prev) in acc[k - 1].iter().enumerate() {
                let v = prev.0 + dist(k, m, l) + PREFER_FORWARD * l as f64;
                if v < slot.0 {
                    *slot = (v, m);
                }
            }
        }
        acc.push(row);
    }
    let mut l = acc[n - 1]
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .map_or(0, |(i, _)| i);
    let mut out = fwd;
    for k in (0..n).rev() {
        let c = cand(k, l);
        let r = &mut out[k];
        let eigen = EigenStructure::of(&js[k], &c);
        let mut kappa = eigen.aspect_ratio();
        if !kappa.is_finite() {
            kappa = normalised_jacobian(&js[k])
                .map_or(f64::INFINITY, |a| kappa_of(&weighted_gram(&a, &c)));
        }
        // Convexity keeps the segment ε-optimal; rounding could only ever touch the boundary.
        if kappa <= (1.0 + epsilon) * beta[k] {
            r.certificate = Certificate::from_bound(r.kappa_star, beta[k]);
            r.c = c;
            r.kappa = kappa;
            r.eigen = eigen;
            r.selection = Selection::Smoothest;
        }
        l = acc[k][l].1;
    }
    Ok(out)
}

/// Relative gap at which the fast solver stops: as soon as its closed-form certificate proves half
/// of [`CERTIFIED_GAP`] (the other half is margin for the closed-form κ, accurate to ~√ε near a
/// double eigenvalue, against the reported κ of the fully eigen-decomposed c). A tenth, as before,
/// cost 7 % more iterations for nothing: over 9 000 random Jacobians the worst reported gap was the
/// same 7.7e-8 either way.
const FAST_GAP: f64 = CERTIFIED_GAP * 0.5;

fn isotropy(
    j: &Matrix3x4<f64>,
    bounds: &Bounds,
    solver: IsotropySolver,
    previous: Option<&Vector4<f64>>,
) -> Result<IsotropyResult, ShapingError> {
    let a = normalised_jacobian(j)?;
    let rho = bounds.ratio();
    if rho <= 1.0 {
        // A degenerate box: c is fixed, the answer is exact.
        let c = Vector4::repeat(bounds.c_min());
        return Ok(finish(
            j,
            bounds,
            &c,
            kappa_of(&weighted_gram(&a, &c)),
            Status::Optimal,
            Method::ClosedForm,
            0,
        ));
    }
    if solver != IsotropySolver::Clarabel {
        let mut start = Start::Cold;
        let mut spent = 0;
        if let Some(prev) = previous {
            match solve_fast_warm(&a, rho, FAST_GAP, prev) {
                Some(out) if out.converged => {
                    let mut r = finish(
                        j,
                        bounds,
                        &out.x,
                        out.bound,
                        Status::Optimal,
                        Method::FastBarrier,
                        out.iterations,
                    );
                    r.start = Start::Warm;
                    if r.certified() {
                        return Ok(r);
                    }
                    spent = out.iterations;
                }
                Some(out) => spent = out.iterations,
                None => {}
            }
            start = Start::WarmFellBack;
        }
        let out = solve_fast(&a, rho, FAST_GAP);
        if out.converged || solver == IsotropySolver::Fast {
            let status = if out.converged {
                Status::Optimal
            } else {
                Status::NotConverged
            };
            let mut r = finish(
                j,
                bounds,
                &out.x,
                out.bound,
                status,
                Method::FastBarrier,
                spent + out.iterations,
            );
            r.start = start;
            // Auto never returns an uncertified fast answer: Clarabel is the last resort.
            if r.certified() || solver == IsotropySolver::Fast {
                return Ok(r);
            }
        }
    }
    let mut r = clarabel_isotropy(j, &a, bounds);
    if previous.is_some() {
        r.start = Start::WarmFellBack;
    }
    Ok(r)
}

/// Clarabel on the normalised SDP, certified with the closed-form dual bound of its dual point.
fn clarabel_isotropy(j: &Matrix3x4<f64>, a: &Matrix3x4<f64>, bounds: &Bounds) -> IsotropyResult {
    let rho = bounds.ratio();
    // Variables (x₁..x₄, t, κ).
    let mut p = ConicProblem::new(6, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let outer: Vec<Matrix3<f64>> = (0..4)
        .map(|i| a.column(i) * a.column(i).transpose())
        .collect();
    let mut t1: Vec<Matrix3<f64>> = outer.clone();
    t1.extend([Matrix3::zeros(), Matrix3::zeros()]);
    p.lmi(&(-Matrix3::identity()), &t1);
    let mut t2: Vec<Matrix3<f64>> = outer.iter().map(|m| -m).collect();
    t2.extend([Matrix3::zeros(), Matrix3::identity()]);
    p.lmi(&Matrix3::zeros(), &t2);
    p.homogenised_box(rho);
    let sol = p.solve(1e-10);
    let x = Vector4::from_iterator(sol.x.iter().take(4).copied());
    if !sol.status.has_solution() || x.iter().any(|v| !v.is_finite()) {
        let c = Vector4::repeat((bounds.c_min() * bounds.c_max()).sqrt());
        let mut r = finish(
            j,
            bounds,
            &c,
            f64::NAN,
            sol.status,
            Method::Clarabel,
            sol.iterations,
        );
        r.certificate = Certificate::local();
        return r;
    }
    let z1 = psd_part(&smat3(sol.z.get(0..6).unwrap_or(&[])));
    let z2 = psd_part(&smat3(sol.z.get(6..12).unwrap_or(&[])));
    let (tr1, tr2) = (z1.trace(), z2.trace());
    let bound = if tr1 > 0.0 && tr2 > 0.0 {
        dual_bound(a, rho, &(z1 / tr1), &(z2 / tr2))
    } else {
        0.0
    };
    finish(
        j,
        bounds,
        &x,
        bound,
        sol.status,
        Method::Clarabel,
        sol.iterations,
    )
}

/// The PSD part of a symmetric matrix (negative eigenvalues clipped), so a dual point is exactly PSD.
pub(crate) fn psd_part(m: &Matrix3<f64>) -> Matrix3<f64> {
    let eig = nalgebra::SymmetricEigen::new((m + m.transpose()) * 0.5);
    let mut d = eig.eigenvalues;
    d.iter_mut().for_each(|v| *v = v.max(0.0));
    eig.eigenvectors * Matrix3::from_diagonal(&d) * eig.eigenvectors.transpose()
}

/// Scales a compliance direction x > 0 to the log-centre of the box (clamped against rounding).
pub(crate) fn centre_in_box(x: &Vector4<f64>, bounds: &Bounds) -> Vector4<f64> {
    let lo = x.min();
    let hi = x.max();
    if !(lo > 0.0 && hi.is_finite()) {
        return Vector4::repeat((bounds.c_min() * bounds.c_max()).sqrt());
    }
    let sigma = (bounds.c_min() * bounds.c_max() / (lo * hi)).sqrt();
    x.map(|v| (v * sigma).clamp(bounds.c_min(), bounds.c_max()))
}

fn finish(
    j: &Matrix3x4<f64>,
    bounds: &Bounds,
    x: &Vector4<f64>,
    bound: f64,
    status: Status,
    method: Method,
    iterations: u32,
) -> IsotropyResult {
    let c = centre_in_box(x, bounds);
    let eigen = EigenStructure::of(j, &c);
    let mut kappa = eigen.aspect_ratio();
    if !kappa.is_finite() {
        // C_g of a huge (finite) J overflows f64 although κ, scale-invariant, does not: take κ from
        // the normalised Jacobian the solvers worked on.
        if let Ok(a) = normalised_jacobian(j) {
            kappa = kappa_of(&weighted_gram(&a, &c));
        }
    }
    let certificate = if bound.is_finite() && bound > 0.0 {
        Certificate::from_bound(kappa, bound)
    } else {
        Certificate::local()
    };
    IsotropyResult {
        c,
        kappa,
        eigen,
        certificate,
        status,
        method,
        iterations,
        start: Start::Cold,
        kappa_star: kappa,
        epsilon: 0.0,
        selection: Selection::AnyOptimal,
    }
}
