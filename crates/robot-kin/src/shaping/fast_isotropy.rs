//! The hot-loop isotropy solver: a barrier interior-point method on fixed-size nalgebra types, and
//! the closed-form dual certificate that makes its answer certified without Clarabel.
//!
//! Both work on the *normalised* problem: Ĵ = J/‖J‖_F and the bounds scaled to [1, ρ] with
//! ρ = c_max/c_min (κ is invariant under both scalings). With aᵢ the columns of Ĵ, Aᵢ = aᵢaᵢᵀ and the
//! variables y = (x₁…x₄, t, k), the SDP of [`super::isotropy`] reads
//!
//! ```text
//! minimise k  s.t.  F₁ = Σ xᵢAᵢ − I ≽ 0,   F₂ = kI − Σ xᵢAᵢ ≽ 0,
//!                   gᵢ = xᵢ − t ≥ 0,      hᵢ = ρt − xᵢ ≥ 0.
//! ```
//!
//! **Barrier path.** For growing s the solver minimises s·k − log det F₁ − log det F₂ − Σ log gᵢ −
//! Σ log hᵢ by damped Newton steps (6×6 Cholesky, no heap). On the central path
//! Z₁ = F₁⁻¹/s, Z₂ = F₂⁻¹/s, μᵢ = 1/(s gᵢ), νᵢ = 1/(s hᵢ) is exactly dual feasible with gap 14/s.
//!
//! **Certificate.** The dual is: maximise tr Z₁ over Z₁, Z₂ ≽ 0, μ, ν ≥ 0 with tr Z₂ = 1,
//! aᵢᵀ(Z₁ − Z₂)aᵢ = νᵢ − μᵢ and Σμᵢ = ρ Σνᵢ. For *any* PSD directions W₁ (tr 1) and Z₂ (tr 1), with
//! αᵢ = aᵢᵀW₁aᵢ and bᵢ = aᵢᵀZ₂aᵢ, the point Z₁ = βW₁ can be completed with nonnegative μ, ν
//! exactly when g(β) = Σ(bᵢ − βαᵢ)⁺ − ρ Σ(βαᵢ − bᵢ)⁺ ≥ 0. g is piecewise linear and decreasing, so
//! the largest such β — a proven lower bound on the optimal κ — is found in closed form
//! ([`dual_bound`]). The solver's answer is certified when κ(c) − β ≤ 1e-7·β. Inexact centring only
//! loosens the bound; it never makes it wrong.

use nalgebra::{Cholesky, Matrix3, Matrix3x4, Matrix6, Vector3, Vector4, Vector6};

/// Barrier parameter ν of the problem: two 3×3 LMIs and eight linear inequalities.
const NU: f64 = 14.0;
/// Growth of the barrier weight s per outer step.
const GROWTH: f64 = 60.0;
/// Newton-decrement² below which a point counts as centred.
const CENTRED: f64 = 0.05;
/// Total Newton-step budget.
const MAX_NEWTON: u32 = 300;

/// What the fast solver hands back (normalised variables).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FastOutcome {
    /// Homogenised compliances x (c ∝ x).
    pub x: Vector4<f64>,
    /// κ = λmax/λmin of Σ xᵢAᵢ.
    pub kappa: f64,
    /// Proven lower bound on the optimal κ.
    pub bound: f64,
    /// Newton steps taken.
    pub iterations: u32,
    /// True when the relative gap reached the target.
    pub converged: bool,
}

/// C = Σ xᵢ aᵢaᵢᵀ.
#[inline]
pub(crate) fn weighted_gram(a: &Matrix3x4<f64>, x: &Vector4<f64>) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for i in 0..4 {
        let col = a.column(i);
        m += col * col.transpose() * x[i];
    }
    m
}

/// κ = λmax/λmin of a symmetric positive definite matrix (∞ when not positive definite).
#[inline]
pub(crate) fn kappa_of(m: &Matrix3<f64>) -> f64 {
    let ev = m.symmetric_eigenvalues();
    let lo = ev.min();
    let hi = ev.max();
    if lo > 0.0 && lo.is_finite() && hi.is_finite() {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// The closed-form dual bound: the largest β such that (βW₁, Z₂, μ, ν) is dual feasible, for
/// trace-one PSD directions `w1` and `z2` (see the module docs). Returns 0 when nothing better is
/// proven.
pub(crate) fn dual_bound(a: &Matrix3x4<f64>, rho: f64, w1: &Matrix3<f64>, z2: &Matrix3<f64>) -> f64 {
    let mut alpha = [0.0; 4];
    let mut b = [0.0; 4];
    for i in 0..4 {
        let col = a.column(i);
        alpha[i] = (col.transpose() * w1 * col)[0].max(0.0);
        b[i] = (col.transpose() * z2 * col)[0].max(0.0);
    }
    // g(β) = Σ wᵢ(β)(bᵢ − βαᵢ), wᵢ = 1 before the breakpoint bᵢ/αᵢ and ρ after it.
    let g = |beta: f64| -> f64 {
        let mut s = 0.0;
        for i in 0..4 {
            let r = b[i] - beta * alpha[i];
            s += if r >= 0.0 { r } else { rho * r };
        }
        s
    };
    let mut bps = [f64::INFINITY; 4];
    for i in 0..4 {
        if alpha[i] > 0.0 {
            bps[i] = b[i] / alpha[i];
        }
    }
    let mut knots = bps;
    knots.sort_by(f64::total_cmp);
    let mut lo = 0.0;
    if g(lo) < 0.0 {
        return 0.0;
    }
    for &next in &knots {
        if next.is_finite() && next > lo && g(next) >= 0.0 {
            lo = next;
            continue;
        }
        if next.is_finite() && next <= lo {
            continue;
        }
        break;
    }
    // g is linear on (lo, next knot): terms whose breakpoint lies beyond lo still weigh 1.
    let slope: f64 = (0..4).map(|i| if bps[i] > lo { alpha[i] } else { rho * alpha[i] }).sum();
    if !(slope > 0.0) {
        return lo;
    }
    let root = lo + g(lo) / slope;
    // A hair inside, so rounding can never put the bound above the true optimum.
    root * (1.0 - 4.0 * f64::EPSILON)
}

/// Value, gradient and Hessian of the barrier at y for weight s; `None` outside the domain.
fn barrier(a: &Matrix3x4<f64>, rho: f64, y: &Vector6<f64>, s: f64) -> Option<(f64, Vector6<f64>, Matrix6<f64>, [Matrix3<f64>; 2])> {
    let x = Vector4::new(y[0], y[1], y[2], y[3]);
    let t = y[4];
    let k = y[5];
    let c = weighted_gram(a, &x);
    let f1 = c - Matrix3::identity();
    let f2 = Matrix3::identity() * k - c;
    let ch1 = Cholesky::new(f1)?;
    let ch2 = Cholesky::new(f2)?;
    let mut g = [0.0; 4];
    let mut h = [0.0; 4];
    for i in 0..4 {
        g[i] = x[i] - t;
        h[i] = rho * t - x[i];
        if g[i] <= 0.0 || h[i] <= 0.0 {
            return None;
        }
    }
    let logdet = |l: &Matrix3<f64>| 2.0 * (l[(0, 0)].ln() + l[(1, 1)].ln() + l[(2, 2)].ln());
    let mut value = s * k - logdet(&ch1.l()) - logdet(&ch2.l());
    for i in 0..4 {
        value -= g[i].ln() + h[i].ln();
    }
    let f1i = ch1.inverse();
    let f2i = ch2.inverse();
    let mut u = [Vector3::zeros(); 4];
    let mut v = [Vector3::zeros(); 4];
    for i in 0..4 {
        u[i] = f1i * a.column(i);
        v[i] = f2i * a.column(i);
    }
    let mut grad = Vector6::zeros();
    let mut hess = Matrix6::zeros();
    for i in 0..4 {
        let ai = a.column(i);
        grad[i] = -ai.dot(&u[i]) + ai.dot(&v[i]) - 1.0 / g[i] + 1.0 / h[i];
        for j in 0..=i {
            let e = ai.dot(&u[j]).powi(2) + ai.dot(&v[j]).powi(2);
            hess[(i, j)] = e;
            hess[(j, i)] = e;
        }
        let ig2 = 1.0 / (g[i] * g[i]);
        let ih2 = 1.0 / (h[i] * h[i]);
        hess[(i, i)] += ig2 + ih2;
        hess[(i, 4)] = -ig2 - rho * ih2;
        hess[(4, i)] = hess[(i, 4)];
        hess[(4, 4)] += ig2 + rho * rho * ih2;
        grad[4] += 1.0 / g[i] - rho / h[i];
        hess[(i, 5)] = -v[i].norm_squared();
        hess[(5, i)] = hess[(i, 5)];
    }
    grad[5] = s - f2i.trace();
    hess[(5, 5)] = f2i.norm_squared();
    Some((value, grad, hess, [f1i, f2i]))
}

/// The barrier value alone (the line search's cheap test); `None` outside the domain.
fn barrier_value(a: &Matrix3x4<f64>, rho: f64, y: &Vector6<f64>, s: f64) -> Option<f64> {
    let t = y[4];
    let k = y[5];
    let mut value = s * k;
    for i in 0..4 {
        let g = y[i] - t;
        let h = rho * t - y[i];
        if !(g > 0.0 && h > 0.0) {
            return None;
        }
        value -= g.ln() + h.ln();
    }
    let c = weighted_gram(a, &Vector4::new(y[0], y[1], y[2], y[3]));
    let l1 = Cholesky::new(c - Matrix3::identity())?.l();
    let l2 = Cholesky::new(Matrix3::identity() * k - c)?.l();
    for i in 0..3 {
        value -= 2.0 * (l1[(i, i)].ln() + l2[(i, i)].ln());
    }
    value.is_finite().then_some(value)
}

/// A strictly feasible start: every x at the log-centre of the box, scaled so λmin(C) = 2.
fn start(a: &Matrix3x4<f64>, rho: f64) -> Option<Vector6<f64>> {
    let gram = a * a.transpose();
    let ev = gram.symmetric_eigenvalues();
    let lo = ev.min();
    let hi = ev.max();
    if !(lo > 0.0) || !hi.is_finite() {
        return None;
    }
    let mid = rho.sqrt();
    let t = 2.0 / (mid * lo);
    let xv = mid * t;
    let k = 1.5 * xv * hi + 1.0;
    Some(Vector6::new(xv, xv, xv, xv, t, k))
}

/// Certificate of the current barrier point: κ of its x and the closed-form dual bound.
fn certify(a: &Matrix3x4<f64>, rho: f64, y: &Vector6<f64>, inv: &[Matrix3<f64>; 2]) -> (f64, f64) {
    let x = Vector4::new(y[0], y[1], y[2], y[3]);
    let kappa = kappa_of(&weighted_gram(a, &x));
    let tr1 = inv[0].trace();
    let tr2 = inv[1].trace();
    if !(tr1 > 0.0 && tr2 > 0.0) {
        return (kappa, 0.0);
    }
    // The central-path duals F⁻¹/s, and sharpened ones F⁻ᵖ that put more weight on the extreme
    // eigenspaces (where the optimal duals live); any trace-one PSD pair gives a valid bound.
    let (p1, p2) = (inv[0] * inv[0], inv[1] * inv[1]);
    let (q1, q2) = (p1 * inv[0], p2 * inv[1]);
    let w1 = [inv[0] / tr1, p1 / p1.trace(), q1 / q1.trace()];
    let z2 = [inv[1] / tr2, p2 / p2.trace(), q2 / q2.trace()];
    let mut bound: f64 = 0.0;
    for w in &w1 {
        for z in &z2 {
            let b = dual_bound(a, rho, w, z);
            if b.is_finite() {
                bound = bound.max(b);
            }
        }
    }
    (kappa, bound)
}

/// Solves the normalised isotropy SDP; `gap` is the relative gap asked for.
pub(crate) fn solve_fast(a: &Matrix3x4<f64>, rho: f64, gap: f64) -> FastOutcome {
    let failed = |iterations| FastOutcome {
        x: Vector4::repeat(f64::NAN),
        kappa: f64::NAN,
        bound: f64::NAN,
        iterations,
        converged: false,
    };
    let Some(mut y) = start(a, rho) else {
        return failed(0);
    };
    let Some((_, _, _, inv0)) = barrier(a, rho, &y, 1.0) else {
        return failed(0);
    };
    let mut s = inv0[1].trace().max(1e-6);
    let mut iterations = 0u32;
    let mut best = (f64::INFINITY, 0.0, y);
    loop {
        // Centre for this s.
        let mut centred = false;
        let mut inv = inv0;
        while iterations < MAX_NEWTON {
            let Some((f, grad, hess, invs)) = barrier(a, rho, &y, s) else {
                return failed(iterations);
            };
            inv = invs;
            // Near the end the Hessian is ill-conditioned: regularise rather than give up.
            let Some(ch) = Cholesky::new(hess).or_else(|| {
                let d = hess.diagonal().max() * 1e-13;
                Cholesky::new(hess + Matrix6::identity() * d)
            }) else {
                break;
            };
            let step = -ch.solve(&grad);
            let dec2 = -grad.dot(&step);
            if !dec2.is_finite() {
                break;
            }
            iterations += 1;
            // Armijo backtracking from the full step, staying in the domain.
            let mut alpha = 1.0;
            let mut moved = false;
            for _ in 0..40 {
                let trial = y + step * alpha;
                if let Some(ft) = barrier_value(a, rho, &trial, s) {
                    if ft <= f - 0.1 * alpha * dec2 + 1e-13 * f.abs().max(1.0) {
                        y = trial;
                        moved = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !moved || dec2 < CENTRED {
                centred = moved || dec2 < CENTRED;
                if moved {
                    if let Some((_, _, _, invs)) = barrier(a, rho, &y, s) {
                        inv = invs;
                    }
                }
                break;
            }
        }
        let (kappa, bound) = certify(a, rho, &y, &inv);
        if bound > best.1 || (kappa < best.0 && bound >= best.1) {
            best = (kappa.min(best.0), bound.max(best.1), y);
        }
        let rel = (kappa - bound) / bound.max(1e-300);
        if rel <= gap {
            return FastOutcome {
                x: Vector4::new(y[0], y[1], y[2], y[3]),
                kappa,
                bound,
                iterations,
                converged: true,
            };
        }
        if iterations >= MAX_NEWTON || !centred || NU / s < 1e-15 * y[5] {
            let yb = best.2;
            return FastOutcome {
                x: Vector4::new(yb[0], yb[1], yb[2], yb[3]),
                kappa: best.0,
                bound: best.1,
                iterations,
                converged: false,
            };
        }
        s *= GROWTH;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_like_jacobian_is_isotropic() {
        let a = Matrix3x4::new(1.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0, 0.0, 1.0, 0.5) / 2.0;
        let out = solve_fast(&a, 1000.0, 1e-9);
        assert!(out.converged, "{out:?}");
        // x₄ → its lower bound and x₁..₃ equal gives κ close to 1.
        assert!(out.kappa < 1.0 + 1e-3, "{out:?}");
        assert!(out.bound <= out.kappa * (1.0 + 1e-12));
    }

    #[test]
    fn dual_bound_never_exceeds_any_primal_value() {
        let a = Matrix3x4::new(1.0, 0.2, 0.3, -0.5, 0.1, 1.0, -0.4, 0.2, 0.0, 0.3, 1.0, 0.7);
        let w = Matrix3::new(0.5, 0.1, 0.0, 0.1, 0.3, 0.0, 0.0, 0.0, 0.2);
        let z = Matrix3::new(0.2, 0.0, 0.1, 0.0, 0.4, 0.0, 0.1, 0.0, 0.4);
        let lb = dual_bound(&a, 10.0, &w, &z);
        for x in [Vector4::new(1.0, 1.0, 1.0, 1.0), Vector4::new(1.0, 10.0, 1.0, 3.0), Vector4::new(10.0, 1.0, 5.0, 1.0)] {
            assert!(lb <= kappa_of(&weighted_gram(&a, &x)) + 1e-12);
        }
    }
}
