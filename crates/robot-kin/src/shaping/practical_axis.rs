//! The second stage of the principal-axis problems (the modes of §5 and the convex alignment of
//! Fig. 14, Nelson et al. 2020): among the compliances whose tangent-to-normal ratio is within a
//! factor (1 + ε) of the certified optimum, the one nearest a target in log c.
//!
//! Like the isotropy optimum, these optima are flat in c: the first stage (a Clarabel SDP,
//! [`super::principal_axis`]) returns an extreme point of a wide near-optimal set, and neighbouring
//! waypoints can get compliances far apart. With u = c/c_min ∈ [1, ρ]⁴, λ_τ(u) the compliance along
//! the unit tangent τ, N(u) the 2×2 block across it and o(u) = 0 the two linear equalities that keep
//! τ an eigenvector (dropped when the first stage was relaxed):
//!
//! ```text
//! minimise   Σᵢ (uᵢ/pᵢ + wᵢ)                    (wᵢ ≥ pᵢ/uᵢ: Σ uᵢ/pᵢ + pᵢ/uᵢ, distance in log c)
//! s.t.       o(u) = 0,  1 ≤ uᵢ ≤ ρ,  ‖(2√pᵢ, uᵢ − wᵢ)‖ ≤ uᵢ + wᵢ,
//!            stiffest  (assistive, resistive):  r̄ N(u) − λ_τ(u) I ≽ 0     (λ_τ/λmin(N) ≤ r̄)
//!            most compliant (corrective, alignment): λ_τ(u) I − r̲ N(u) ≽ 0 (λ_τ/λmax(N) ≥ r̲)
//! ```
//!
//! For the stiffest kind r̄ = (1 + ε)·β with β the first stage's proven lower bound (β ≤ r_opt), so
//! every feasible u has ratio ≤ (1 + ε) r_opt; for the most compliant kind r̲ = β/(1 + ε) with β the
//! proven upper bound, so ratio ≥ r_opt/(1 + ε). The certificate of the first stage covers the
//! second. The objective Σ (uᵢ/pᵢ + pᵢ/uᵢ) = 2 Σ cosh(ln uᵢ − ln pᵢ) is convex in u and smallest at
//! u = p; the rotated cones make it a second-order cone program with one 2×2 PSD cone, solved by
//! Clarabel (a few hundred microseconds: these objectives are not in the optimiser's hot loop).

use super::principal_axis::{tangent_terms, Kind, TangentTerms};
use super::result::Status;
use super::sdp::ConicProblem;
use nalgebra::{Matrix2, Matrix3x4, Vector3, Vector4};

/// Which near-optimal set the second stage searches (besides the box and o(u) = 0).
#[derive(Debug, Clone, Copy)]
pub(crate) enum AxisSet {
    /// The ratio LMI of the module docs for this kind and bound (r̄ or r̲).
    Ratio(Kind, f64),
    /// λ_τ(u) ≥ m·vᵀN(u)v (m ≥ 1) for a fixed unit v of τ⊥ (coordinates in [`normal_basis`]): a
    /// linear inequality that keeps τ among the two most compliant axes (λ_τ ≥ vᵀNv ≥ λmin(N)).
    AboveNormal(nalgebra::Vector2<f64>, f64),
}

/// The chosen point of the second stage, in normalised units (c = c_min·u).
#[derive(Debug, Clone, Copy)]
pub(crate) struct AxisChoice {
    /// The chosen u ∈ [1, ρ]⁴.
    pub u: Vector4<f64>,
    /// Clarabel's status of the second stage.
    pub status: Status,
}

/// Solves the second stage for normalised Jacobian `a`, unit tangent `t`, box ratio `rho`, the
/// near-optimal set `set`, the normalised target `p` (each in [1, ρ]) and whether the eigenvector
/// equalities are kept. `None` when the solve has no usable point.
pub(crate) fn nearest_on_axis(
    a: &Matrix3x4<f64>,
    t: &Vector3<f64>,
    rho: f64,
    set: AxisSet,
    p: &Vector4<f64>,
    keep_axis: bool,
) -> Option<AxisChoice> {
    let usable_set = match set {
        AxisSet::Ratio(_, bound) => bound.is_finite() && bound > 0.0,
        AxisSet::AboveNormal(v, m) => {
            v.iter().all(|x| x.is_finite()) && v.norm() > 0.0 && m.is_finite() && m >= 1.0
        }
    };
    if !(usable_set && rho >= 1.0 && p.iter().all(|v| *v > 0.0)) {
        return None;
    }
    // Variables: u₀..u₃ (0..4), w₀..w₃ (4..8).
    const NV: usize = 8;
    let mut q = vec![0.0; NV];
    for i in 0..4 {
        q[i] = 1.0 / p[i];
        q[4 + i] = 1.0;
    }
    let mut prob = ConicProblem::new(NV, &q);
    let TangentTerms { lt, o1, o2, nm } = tangent_terms(a, t);
    if keep_axis {
        prob.eq(&[(o1.to_vec(), 0.0), (o2.to_vec(), 0.0)]);
    }
    // 1 ≤ uᵢ ≤ ρ.
    let mut rows = Vec::with_capacity(8);
    for i in 0..4 {
        let mut lo = vec![0.0; NV];
        lo[i] = -1.0;
        rows.push((lo, -1.0));
        let mut hi = vec![0.0; NV];
        hi[i] = 1.0;
        rows.push((hi, rho));
    }
    prob.le(&rows);
    // wᵢ uᵢ ≥ pᵢ (wᵢ ≥ pᵢ/uᵢ): ‖(2√pᵢ, uᵢ − wᵢ)‖ ≤ uᵢ + wᵢ.
    for i in 0..4 {
        let mut head = vec![0.0; NV];
        head[i] = 1.0;
        head[4 + i] = 1.0;
        let mut diff = vec![0.0; NV];
        diff[i] = 1.0;
        diff[4 + i] = -1.0;
        prob.soc(&[(head, 0.0), (vec![0.0; NV], 2.0 * p[i].sqrt()), (diff, 0.0)]);
    }
    match set {
        AxisSet::Ratio(kind, bound) => {
            // The ratio LMI, Σᵢ uᵢ Fᵢ ≽ 0.
            let mut terms: Vec<Matrix2<f64>> = Vec::with_capacity(4);
            for i in 0..4 {
                terms.push(match kind {
                    Kind::TangentStiffest => nm[i] * bound - Matrix2::identity() * lt[i],
                    Kind::TangentMostCompliant => Matrix2::identity() * lt[i] - nm[i] * bound,
                });
            }
            prob.lmi(&Matrix2::zeros(), &terms);
        }
        AxisSet::AboveNormal(v, m) => {
            // m·vᵀN(u)v − λ_τ(u) ≤ 0.
            let v = v.normalize();
            let mut row = vec![0.0; NV];
            for i in 0..4 {
                row[i] = m * (v.transpose() * nm[i] * v)[(0, 0)] - lt[i];
            }
            prob.le(&[(row, 0.0)]);
        }
    }
    let sol = prob.solve(1e-9);
    if !sol.status.has_solution() {
        return None;
    }
    let u = Vector4::from_iterator(sol.x.iter().take(4).copied());
    if !u.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some(AxisChoice {
        u: u.map(|v| v.clamp(1.0, rho)),
        status: sol.status,
    })
}
