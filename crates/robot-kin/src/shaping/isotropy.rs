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
use super::result::{
    Certificate, EigenStructure, IsotropyResult, Method, Start, Status, CERTIFIED_GAP,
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
    }
}
