//! The convex programs that keep the path tangent τ a principal axis of C_g (used by the modes and
//! by the convex alignment). With (n₁, n₂) an orthonormal basis of τ⊥, aᵢ the Jacobian columns and
//! x = t·c the homogenised compliances (c_min t ≤ xᵢ ≤ c_max t):
//!
//! ```text
//! λ_τ(x) = Σ xᵢ (aᵢ·τ)²                      (compliance along the tangent)
//! o_k(x) = Σ xᵢ (aᵢ·τ)(aᵢ·n_k) = 0, k = 1,2   (τ is an eigenvector of C_g)
//! N(x)   = Σ xᵢ [aᵢ·n_k][aᵢ·n_l]             (2×2 compliance across the tangent)
//! ```
//!
//! * [`Kind::TangentMostCompliant`]: maximise λ_τ s.t. N ≼ I — the optimum is the largest ratio
//!   λ_τ / λmax(N) (≥ 1: τ is the most compliant axis). A value 0 means τ cannot be made an
//!   eigenvector at all within the box.
//! * [`Kind::TangentStiffest`]: minimise λ_τ s.t. N ≽ I — the smallest ratio λ_τ / λmin(N).
//!
//! Both are SDPs (one 2×2 PSD cone) solved by Clarabel; `relaxed` drops o = 0.

use super::bounds::Bounds;
use super::isotropy::centre_in_box;
use super::result::{Certificate, Status};
use super::sdp::ConicProblem;
use nalgebra::{Matrix2, Matrix3x4, Vector3, Vector4};

/// Which ratio of tangent to normal compliance to optimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Maximise λ_τ / λmax(N).
    TangentMostCompliant,
    /// Minimise λ_τ / λmin(N).
    TangentStiffest,
}

/// Outcome of one principal-axis program.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisSolution {
    /// Compliances, centred in the box.
    pub c: Vector4<f64>,
    /// The optimal ratio (λ_τ/λmax(N) or λ_τ/λmin(N)).
    pub ratio: f64,
    /// Clarabel's primal/dual gap as a certificate.
    pub certificate: Certificate,
    /// Solver status.
    pub status: Status,
}

/// An orthonormal basis (n₁, n₂) of the plane normal to the unit vector `t`.
pub(crate) fn normal_basis(t: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if t.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let n1 = (helper - t * t.dot(&helper)).normalize();
    let n2 = t.cross(&n1);
    (n1, n2)
}

/// The per-column terms of the module docs for normalised `a` and unit tangent `t`: λ_τ's
/// coefficients (aᵢ·τ)², the two off-axis rows o₁, o₂ and the 2×2 normal blocks, in the basis of
/// [`normal_basis`].
pub(crate) struct TangentTerms {
    pub lt: [f64; 4],
    pub o1: [f64; 4],
    pub o2: [f64; 4],
    pub nm: [Matrix2<f64>; 4],
}

pub(crate) fn tangent_terms(a: &Matrix3x4<f64>, t: &Vector3<f64>) -> TangentTerms {
    let (n1, n2) = normal_basis(t);
    let mut out = TangentTerms {
        lt: [0.0; 4],
        o1: [0.0; 4],
        o2: [0.0; 4],
        nm: [Matrix2::zeros(); 4],
    };
    for i in 0..4 {
        let col = a.column(i);
        let (p, q1, q2) = (col.dot(t), col.dot(&n1), col.dot(&n2));
        out.lt[i] = p * p;
        out.o1[i] = p * q1;
        out.o2[i] = p * q2;
        out.nm[i] = Matrix2::new(q1 * q1, q1 * q2, q1 * q2, q2 * q2);
    }
    out
}

/// Solves one principal-axis program for normalised `a` and unit tangent `t`.
pub(crate) fn solve_axis(
    a: &Matrix3x4<f64>,
    t: &Vector3<f64>,
    bounds: &Bounds,
    kind: Kind,
    relaxed: bool,
) -> AxisSolution {
    let rho = bounds.ratio();
    let TangentTerms { lt, o1, o2, nm } = tangent_terms(a, t);
    // Variables (x₁..x₄, t).
    let sign = match kind {
        Kind::TangentMostCompliant => -1.0,
        Kind::TangentStiffest => 1.0,
    };
    let q: Vec<f64> = lt
        .iter()
        .map(|v| sign * v)
        .chain(std::iter::once(0.0))
        .collect();
    let mut p = ConicProblem::new(5, &q);
    if !relaxed {
        let row = |o: &[f64; 4]| {
            (
                o.iter()
                    .copied()
                    .chain(std::iter::once(0.0))
                    .collect::<Vec<f64>>(),
                0.0,
            )
        };
        p.eq(&[row(&o1), row(&o2)]);
    }
    p.homogenised_box(rho);
    let mut terms: Vec<Matrix2<f64>> = Vec::with_capacity(5);
    match kind {
        // I − N(x) ≽ 0.
        Kind::TangentMostCompliant => {
            terms.extend(nm.iter().map(|m| -m));
            terms.push(Matrix2::zeros());
            p.lmi(&Matrix2::identity(), &terms);
        }
        // N(x) − I ≽ 0.
        Kind::TangentStiffest => {
            terms.extend(nm.iter().copied());
            terms.push(Matrix2::zeros());
            p.lmi(&(-Matrix2::identity()), &terms);
        }
    }
    let sol = p.solve(1e-10);
    let x = Vector4::from_iterator(sol.x.iter().take(4).copied());
    let usable = sol.status.has_solution() && x.iter().all(|v| v.is_finite());
    if !usable {
        return AxisSolution {
            c: Vector4::repeat(f64::NAN),
            ratio: f64::NAN,
            certificate: Certificate::local(),
            status: sol.status,
        };
    }
    let value = sign * sol.primal;
    let dual = sign * sol.dual;
    let certificate = Certificate::from_bound(value, dual);
    let feasible = x.max() > 0.0 && value > 1e-9;
    let status = if feasible {
        sol.status
    } else {
        Status::Infeasible
    };
    let c = if feasible {
        centre_in_box(&x.map(|v| v.max(0.0)), bounds)
    } else {
        Vector4::repeat(f64::NAN)
    };
    AxisSolution {
        c,
        ratio: if feasible { value } else { 0.0 },
        certificate,
        status,
    }
}
