//! The second isotropy stage: among the compliances whose aspect ratio is within a factor (1 + ε) of
//! the certified optimum, the one a robot can follow.
//!
//! The isotropy optimum is flat in c: κ(c) within 1 % of κ* leaves a box of ratio 4–25 in c, and
//! the first stage returns an arbitrary, often extreme, member of that set (bang-bang, full-box c
//! that jumps 100× between neighbouring waypoints). Nelson et al. 2020 (§8) report compliances
//! "more within practical bounds"; this stage makes that a stated choice. With β the proven lower
//! bound of the first stage (β ≤ κ_opt ≤ κ*) and t = (1 + ε)β,
//!
//! ```text
//! minimise   Σᵢ (uᵢ/pᵢ + pᵢ/uᵢ)                 (= 2 Σ cosh(ln uᵢ − ln pᵢ): distance in log c)
//! over u ∈ ℝ⁴, s
//! s.t.       s I ≼ Σ uᵢ aᵢaᵢᵀ ≼ t s I,   1 ≤ uᵢ ≤ ρ,
//! ```
//!
//! in the normalised units of [`super::fast_isotropy`] (aᵢ the columns of J/‖J‖_F, u = c/c_min,
//! ρ = c_max/c_min). κ(C) ≤ t holds exactly when some s > 0 has sI ≼ C ≼ tsI, so for fixed t the
//! feasible set is an LMI in (u, s) and the problem is convex; the objective is convex in u and
//! smallest at u = p. p is the previous waypoint's c (nearest in log c) or the log-centre of the box
//! √(c_min c_max) (the most central). Any feasible u satisfies κ(c) ≤ (1 + ε)β ≤ (1 + ε)κ_opt: the
//! certificate of the first stage covers the second.
//!
//! **Solver.** A primal barrier method on fixed-size types: Newton on τf + φ with φ the log-det and
//! log barriers (ν = 14), τ × 100 per outer step until ν/τ ≤ 1e-6·f, a backtracking line search
//! that keeps every iterate strictly feasible (its Cholesky factors are the check). Started from the
//! first stage's c blended towards the box centre until κ < t, with s = √(λmin λmax / t) (strictly
//! inside both LMIs exactly when κ < t).

use super::fast_isotropy::{kappa_of, sym3_max_eig, weighted_gram};
use nalgebra::{Cholesky, Matrix3, Matrix3x4, Matrix5, Vector4, Vector5};

/// Barrier parameter: two 3×3 LMIs and eight linear inequalities.
const NU: f64 = 14.0;
/// Growth of τ per outer step. Newton steps over the paper's 100-waypoint helix (ε = 1 %): × 20
/// 5 778 most-central / 5 004 nearest-previous, × 100 4 916 / 4 022 (the chosen c equal to 1e-6
/// in Σ|ln c|), × 1000 fewer than × 20 but some solves end short of the tolerance.
const TAU_GROWTH: f64 = 100.0;
/// Relative accuracy ν/τ ≤ `REL_TOL`·f of the second-stage objective: 1e-6 of f ≥ 8 puts c within
/// ≈ 1e-3 in ln c of the nearest ε-optimal point, far below any meaning of "nearest" here (the
/// ε-promise itself holds at every iterate).
const REL_TOL: f64 = 1e-6;
/// Newton steps per outer step at most.
const MAX_NEWTON: u32 = 40;
/// Newton steps in all at most.
const MAX_TOTAL: u32 = 400;

/// What the second stage hands back (normalised: c = c_min·u).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PracticalOutcome {
    /// The chosen u (c = c_min u), strictly inside the box and strictly κ(u) < t.
    pub u: Vector4<f64>,
    /// Newton steps taken.
    pub iterations: u32,
    /// True when the barrier method reached its tolerance (the point is feasible either way).
    pub converged: bool,
}

/// Cholesky-based inverse of a symmetric 3×3 matrix, `None` unless positive definite.
fn spd_inverse(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    Cholesky::new(*m).map(|c| c.inverse())
}

/// F₁ = C − sI and F₂ = tsI − C for y = (u, s), with their inverses; `None` unless strictly feasible.
fn slacks(
    a: &Matrix3x4<f64>,
    rho: f64,
    t: f64,
    y: &Vector5<f64>,
) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let u = Vector4::new(y[0], y[1], y[2], y[3]);
    if u.iter().any(|v| !(*v > 1.0 && *v < rho)) || y[4].is_nan() || y[4] <= 0.0 {
        return None;
    }
    let c = weighted_gram(a, &u);
    let f1 = c - Matrix3::identity() * y[4];
    let f2 = Matrix3::identity() * (t * y[4]) - c;
    Some((spd_inverse(&f1)?, spd_inverse(&f2)?))
}

/// τ f(u) + φ(y): the value, or `None` outside the strict interior.
fn merit(
    a: &Matrix3x4<f64>,
    rho: f64,
    t: f64,
    p: &Vector4<f64>,
    tau: f64,
    y: &Vector5<f64>,
) -> Option<f64> {
    let u = Vector4::new(y[0], y[1], y[2], y[3]);
    if u.iter().any(|v| !(*v > 1.0 && *v < rho)) || y[4].is_nan() || y[4] <= 0.0 {
        return None;
    }
    let c = weighted_gram(a, &u);
    let f1 = Cholesky::new(c - Matrix3::identity() * y[4])?;
    let f2 = Cholesky::new(Matrix3::identity() * (t * y[4]) - c)?;
    let logdet = |l: &Cholesky<f64, nalgebra::U3>| {
        let m = l.l_dirty();
        2.0 * (m[(0, 0)].ln() + m[(1, 1)].ln() + m[(2, 2)].ln())
    };
    let mut phi = -logdet(&f1) - logdet(&f2);
    let mut f = 0.0;
    for i in 0..4 {
        phi -= (u[i] - 1.0).ln() + (rho - u[i]).ln();
        f += u[i] / p[i] + p[i] / u[i];
    }
    Some(tau * f + phi)
}

/// The objective f(u) = Σ uᵢ/pᵢ + pᵢ/uᵢ.
fn objective(u: &Vector4<f64>, p: &Vector4<f64>) -> f64 {
    (0..4).map(|i| u[i] / p[i] + p[i] / u[i]).sum()
}

/// Solves the second stage for the normalised Jacobian `a`, box ratio `rho` (> 1), threshold
/// `t` (> κ of `u_star`), target `p` (in the box) and first-stage optimum `u_star` (in the box).
/// `None` when no strictly feasible start is found (t not above κ(u_star)).
pub(crate) fn solve_practical(
    a: &Matrix3x4<f64>,
    rho: f64,
    t: f64,
    p: &Vector4<f64>,
    u_star: &Vector4<f64>,
) -> Option<PracticalOutcome> {
    let centre = Vector4::repeat(rho.sqrt());
    // A strictly feasible start: u* blended towards the centre (strictly inside the box) while κ < t.
    let mut theta: f64 = 0.5;
    let mut u0 = None;
    for _ in 0..60 {
        let u = u_star * (1.0 - theta) + centre * theta;
        let k = kappa_of(&weighted_gram(a, &u));
        if k < t && u.iter().all(|v| *v > 1.0 && *v < rho) {
            u0 = Some(u);
            break;
        }
        theta *= 0.5;
    }
    let u0 = u0?;
    let m = weighted_gram(a, &u0);
    let m = (m + m.transpose()) * 0.5;
    let hi = sym3_max_eig(&m);
    let lo = -sym3_max_eig(&(-m));
    let mut y = Vector5::new(u0[0], u0[1], u0[2], u0[3], (lo * hi / t).sqrt());
    slacks(a, rho, t, &y)?;
    let cols = [
        a.column(0).into_owned(),
        a.column(1).into_owned(),
        a.column(2).into_owned(),
        a.column(3).into_owned(),
    ];
    let mut tau = 1.0 / objective(&u0, p);
    let mut total = 0;
    let mut converged = false;
    'outer: loop {
        for _ in 0..MAX_NEWTON {
            let Some((g1, g2)) = slacks(a, rho, t, &y) else {
                break 'outer;
            };
            let (g1s, g2s) = (g1 * g1, g2 * g2);
            let mut grad = Vector5::zeros();
            let mut h = Matrix5::zeros();
            for i in 0..4 {
                let (ui, pi) = (y[i], p[i]);
                let (lo_s, hi_s) = (ui - 1.0, rho - ui);
                grad[i] = tau * (1.0 / pi - pi / (ui * ui)) - 1.0 / lo_s + 1.0 / hi_s
                    - cols[i].dot(&(g1 * cols[i]))
                    + cols[i].dot(&(g2 * cols[i]));
                h[(i, i)] +=
                    tau * 2.0 * pi / (ui * ui * ui) + 1.0 / (lo_s * lo_s) + 1.0 / (hi_s * hi_s);
                for j in 0..=i {
                    let v =
                        cols[i].dot(&(g1 * cols[j])).powi(2) + cols[i].dot(&(g2 * cols[j])).powi(2);
                    h[(i, j)] += v;
                    if i != j {
                        h[(j, i)] += v;
                    }
                }
                let v = -cols[i].dot(&(g1s * cols[i])) - t * cols[i].dot(&(g2s * cols[i]));
                h[(i, 4)] = v;
                h[(4, i)] = v;
            }
            grad[4] = g1.trace() - t * g2.trace();
            h[(4, 4)] = g1s.trace() + t * t * g2s.trace();
            let Some(ch) = Cholesky::new(h) else {
                break 'outer;
            };
            let dy = -ch.solve(&grad);
            let decrement = -grad.dot(&dy);
            total += 1;
            if !decrement.is_finite() {
                break 'outer;
            }
            if decrement * 0.5 <= 1e-10 {
                break;
            }
            // Backtracking (Armijo) inside the strict interior.
            let Some(f0) = merit(a, rho, t, p, tau, &y) else {
                break 'outer;
            };
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..50 {
                let yn = y + dy * step;
                if let Some(fn_) = merit(a, rho, t, p, tau, &yn) {
                    if fn_ <= f0 - 0.25 * step * decrement {
                        y = yn;
                        accepted = true;
                        break;
                    }
                }
                step *= 0.5;
            }
            if !accepted || total >= MAX_TOTAL {
                break 'outer;
            }
        }
        let u = Vector4::new(y[0], y[1], y[2], y[3]);
        if NU / tau <= REL_TOL * objective(&u, p) {
            converged = true;
            break;
        }
        tau *= TAU_GROWTH;
    }
    Some(PracticalOutcome {
        u: Vector4::new(y[0], y[1], y[2], y[3]),
        iterations: total,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a() -> Matrix3x4<f64> {
        let j = Matrix3x4::new(1.0, 0.2, 0.0, -0.3, 0.1, 1.0, 0.4, 0.2, 0.0, -0.2, 1.0, 0.5);
        j / j.norm()
    }

    #[test]
    fn the_chosen_point_is_strictly_inside_and_nearer_the_target() {
        let a = a();
        let rho: f64 = 1000.0;
        // A first-stage-like point on the box edge and a loose threshold.
        let u_star = Vector4::new(1.0, 3.0, 1000.0, 20.0);
        let t = 1.2 * kappa_of(&weighted_gram(&a, &u_star));
        let p = Vector4::repeat(rho.sqrt());
        let out = solve_practical(&a, rho, t, &p, &u_star).unwrap();
        assert!(out.converged, "{out:?}");
        assert!(kappa_of(&weighted_gram(&a, &out.u)) < t);
        assert!(out.u.iter().all(|v| *v > 1.0 && *v < rho));
        assert!(objective(&out.u, &p) < objective(&u_star, &p));
    }

    #[test]
    fn the_target_itself_is_returned_when_feasible() {
        let a = a();
        let rho: f64 = 1000.0;
        let p = Vector4::new(10.0, 20.0, 30.0, 15.0);
        let t = 2.0 * kappa_of(&weighted_gram(&a, &p));
        let out = solve_practical(&a, rho, t, &p, &p).unwrap();
        assert!(((out.u - p).component_div(&p)).amax() < 1e-3, "{:?}", out.u);
    }

    #[test]
    fn no_start_below_the_first_stage() {
        let a = a();
        let u = Vector4::repeat(5.0);
        let k = kappa_of(&weighted_gram(&a, &u));
        assert!(solve_practical(&a, 100.0, 0.5 * k, &u, &u).is_none());
    }
}
