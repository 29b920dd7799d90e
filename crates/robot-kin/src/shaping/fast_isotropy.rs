//! The hot-loop isotropy solver: a primal-dual interior-point method on fixed-size nalgebra types
//! (no heap), and the closed-form dual certificate that makes its answer certified without Clarabel.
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
//! **Iteration.** HKM direction with Mehrotra's predictor–corrector, kept exactly feasible in y
//! (the slacks F are recomputed from y; X is driven to feasibility by the residual). Per iteration:
//! one 6×6 Schur complement and its Cholesky factor, shared by both solves; the 3×3 Cholesky
//! factors of F₁, F₂ are computed once, when an iterate is accepted (they are its positive-definiteness
//! check), and give F⁻¹ = L⁻ᵀL⁻¹ and the step lengths; step lengths come from an upper bound on
//! λmax(−L⁻¹ΔL⁻ᵀ), never overestimating the step. The certificate below takes its directions
//! W₁, Z₂ from X₁, X₂ (gap ≈ 14µ near the central path) and the iteration stops as soon as it
//! proves the gap asked for.
//!
//! **Warm start** ([`solve_fast_warm`]). Along a path the previous waypoint's c is made feasible for
//! the new Jacobian (scaled so λmin = 1, k = λmax) and blended with the cold start,
//! y₀ = (1 − θ)y_prev + θy_cold, θ = [`WARM_THETA`]: strictly interior, at a much smaller µ, and
//! centred (X = µF⁻¹). It only changes where the iteration starts: the stopping rule and the
//! certificate are the same as a cold start's.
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

/// What the fast solver hands back (normalised variables).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FastOutcome {
    /// Homogenised compliances x (c ∝ x).
    pub x: Vector4<f64>,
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
    // Closed-form extreme eigenvalues (absolute error ~ ε‖M‖, ample for the 1e-7 gap test; the
    // reported κ is recomputed by a full eigen-decomposition).
    let sym = sym(m);
    let hi = sym3_max_eig(&sym);
    let lo = -sym3_max_eig(&(-sym));
    if lo > 0.0 && lo.is_finite() && hi.is_finite() {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// The closed-form dual bound: the largest β such that (βW₁, Z₂, μ, ν) is dual feasible, for
/// trace-one PSD directions `w1` and `z2` (see the module docs). Returns 0 when nothing better is
/// proven.
pub(crate) fn dual_bound(
    a: &Matrix3x4<f64>,
    rho: f64,
    w1: &Matrix3<f64>,
    z2: &Matrix3<f64>,
) -> f64 {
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
    let slope: f64 = (0..4)
        .map(|i| {
            if bps[i] > lo {
                alpha[i]
            } else {
                rho * alpha[i]
            }
        })
        .sum();
    if slope.is_nan() || slope <= 0.0 {
        return lo;
    }
    let root = lo + g(lo) / slope;
    // A hair inside, so rounding can never put the bound above the true optimum.
    root * (1.0 - 4.0 * f64::EPSILON)
}

/// A strictly feasible start: every x at the log-centre of the box, scaled so λmin(C) = 2.
fn start(a: &Matrix3x4<f64>, rho: f64) -> Option<Vector6<f64>> {
    let gram = sym(&(a * a.transpose()));
    // Closed-form extremes (the start only needs to be strictly feasible; λmin is checked).
    let mut hi = sym3_max_eig(&gram);
    let mut lo = -sym3_max_eig(&(-gram));
    if lo.is_nan() || lo <= 1e-6 * hi {
        // Badly conditioned: the closed form's absolute error ~ε‖M‖ matters, use the QR iteration.
        let ev = gram.symmetric_eigenvalues();
        (lo, hi) = (ev.min(), ev.max());
    }
    if lo.is_nan() || lo <= 0.0 || !hi.is_finite() {
        return None;
    }
    let mid = rho.sqrt();
    let t = 2.0 / (mid * lo);
    let xv = mid * t;
    let k = 1.5 * xv * hi + 1.0;
    Some(Vector6::new(xv, xv, xv, xv, t, k))
}

/// The iterate of the primal-dual method: dual variables y, slacks S, primal (multiplier) X.
#[derive(Debug, Clone, Copy)]
struct Iterate {
    y: Vector6<f64>,
    s1: Matrix3<f64>,
    s2: Matrix3<f64>,
    sl: [f64; 8],
    /// L⁻¹ of the Cholesky factors of S₁ and S₂ (computed once per iterate, when it is accepted).
    ls1: Matrix3<f64>,
    ls2: Matrix3<f64>,
    x1: Matrix3<f64>,
    x2: Matrix3<f64>,
    xl: [f64; 8],
}

/// The eight linear slacks (gᵢ, hᵢ) of y, in the order g₁, h₁, g₂, h₂, …
#[inline]
fn linear_slacks(y: &Vector6<f64>, rho: f64) -> [f64; 8] {
    let mut out = [0.0; 8];
    for i in 0..4 {
        out[2 * i] = y[i] - y[4];
        out[2 * i + 1] = rho * y[4] - y[i];
    }
    out
}

/// Coefficient of variable m in linear row l (the LP block of 𝒜ₘ, with s = −𝒜ᵀy).
#[inline]
fn lin_coef(l: usize, m: usize, rho: f64) -> f64 {
    let i = l / 2;
    let upper = l % 2 == 1;
    match (upper, m) {
        (false, m) if m == i => -1.0,
        (false, 4) => 1.0,
        (true, m) if m == i => 1.0,
        (true, 4) => -rho,
        _ => 0.0,
    }
}

/// Largest eigenvalue of a symmetric 3×3 matrix, closed form (trigonometric method).
#[inline]
pub(crate) fn sym3_max_eig(m: &Matrix3<f64>) -> f64 {
    let p1 = m[(0, 1)].powi(2) + m[(0, 2)].powi(2) + m[(1, 2)].powi(2);
    let q = m.trace() / 3.0;
    let p2 = (m[(0, 0)] - q).powi(2) + (m[(1, 1)] - q).powi(2) + (m[(2, 2)] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if p.is_nan() || p <= 0.0 {
        return q;
    }
    let bm = (m - Matrix3::identity() * q) / p;
    let r = (bm.determinant() / 2.0).clamp(-1.0, 1.0);
    q + 2.0 * p * (r.acos() / 3.0).cos()
}

/// L⁻¹ for the Cholesky factor L of a symmetric 3×3 X = LLᵀ (lower triangle read, written out:
/// no pivoting, no heap), or `None` unless X is positive definite.
#[inline]
fn chol_inv(x: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let d0 = x[(0, 0)];
    if !(d0 > 0.0 && d0.is_finite()) {
        return None;
    }
    let l00 = d0.sqrt();
    let l10 = x[(1, 0)] / l00;
    let l20 = x[(2, 0)] / l00;
    let d1 = x[(1, 1)] - l10 * l10;
    if d1.is_nan() || d1 <= 0.0 {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (x[(2, 1)] - l20 * l10) / l11;
    let d2 = x[(2, 2)] - l20 * l20 - l21 * l21;
    if d2.is_nan() || d2 <= 0.0 {
        return None;
    }
    let l22 = d2.sqrt();
    let (i00, i11, i22) = (1.0 / l00, 1.0 / l11, 1.0 / l22);
    let i10 = -l10 * i00 * i11;
    let i21 = -l21 * i11 * i22;
    let i20 = -(l20 * i00 + l21 * i10) * i22;
    Some(Matrix3::new(i00, 0.0, 0.0, i10, i11, 0.0, i20, i21, i22))
}

/// An upper bound on the largest eigenvalue of the symmetric 3×3 matrix with diagonal (d0, d1, d2)
/// and off-diagonal (o10, o20, o21), tight to ~1e-3 relative after at most `newton` steps: Newton on the characteristic
/// polynomial of the trace-free part, started at the bound q + 2p of the trigonometric method,
/// descends monotonically onto the largest root (the polynomial is convex and increasing there),
/// so every iterate is a valid bound. Cheaper than the closed form's acos/cos, and all a step
/// length needs.
#[inline]
fn sym3_max_eig_upper(
    d0: f64,
    d1: f64,
    d2: f64,
    o10: f64,
    o20: f64,
    o21: f64,
    newton: usize,
) -> f64 {
    let q = (d0 + d1 + d2) / 3.0;
    let (b00, b11, b22) = (d0 - q, d1 - q, d2 - q);
    // f(μ) = μ³ − βμ − γ with β = tr(B²)/2, γ = det B.
    let beta = 0.5 * (b00 * b00 + b11 * b11 + b22 * b22) + o10 * o10 + o20 * o20 + o21 * o21;
    if beta.is_nan() || beta <= 0.0 {
        return q;
    }
    let gamma = b00 * (b11 * b22 - o21 * o21) - o10 * (o10 * b22 - o21 * o20)
        + o20 * (o10 * o21 - b11 * o20);
    let mut mu = 2.0 * (beta / 3.0).sqrt();
    let floor = 1e-13 * mu;
    for _ in 0..newton {
        let f = (mu * mu - beta) * mu - gamma;
        let fp = 3.0 * mu * mu - beta;
        if !(f > 0.0 && fp > 0.0) {
            break;
        }
        let step = f / fp;
        mu -= step;
        // Relative to the eigenvalue itself, so a step length near a boundary stays accurate.
        if step <= 1e-3 * (q + mu).abs() + floor {
            break;
        }
    }
    q + mu
}

/// [`psd_step_n`] with the Newton refinement: the corrector's step lengths.
#[inline]
fn psd_step(li: &Matrix3<f64>, d: &Matrix3<f64>) -> f64 {
    psd_step_n(li, d, 16)
}

/// [`psd_step_n`] from the bare bound λmax ≤ q + 2p, no Newton: the predictor's step lengths, which
/// only set the centring σ = (⟨X,S⟩ₐ/⟨X,S⟩)³. Shorter predictor steps centre a little more, and
/// measured fewer iterations, not more (73 700 against 77 400 over 9 000 random Jacobians; the
/// corrector with a cruder bound takes far more).
#[inline]
fn psd_step_bound(li: &Matrix3<f64>, d: &Matrix3<f64>) -> f64 {
    psd_step_n(li, d, 0)
}

/// Largest α with X + αD ≻ 0, given L⁻¹ of X = LLᵀ: X + αD = L(I + αM)Lᵀ with M = L⁻¹DL⁻ᵀ, so the
/// boundary is at α = −1/λmin(M). Never overestimates α (an upper bound on λmax(−M) is used). `d`
/// must be symmetric; M is formed from the triangular structure of L⁻¹ (lower triangle only).
#[inline]
fn psd_step_n(li: &Matrix3<f64>, d: &Matrix3<f64>, newton: usize) -> f64 {
    let (l00, l10, l11, l20, l21, l22) = (
        li[(0, 0)],
        li[(1, 0)],
        li[(1, 1)],
        li[(2, 0)],
        li[(2, 1)],
        li[(2, 2)],
    );
    // P = L⁻¹D (lower-triangular times full), then the lower triangle of M = P L⁻ᵀ.
    let row = |r: usize| Vector3::new(d[(r, 0)], d[(r, 1)], d[(r, 2)]);
    let (r0, r1, r2) = (row(0), row(1), row(2));
    let p0 = r0 * l00;
    let p1 = r0 * l10 + r1 * l11;
    let p2 = r0 * l20 + r1 * l21 + r2 * l22;
    let m00 = p0.x * l00;
    let m10 = p1.x * l00;
    let m11 = p1.x * l10 + p1.y * l11;
    let m20 = p2.x * l00;
    let m21 = p2.x * l10 + p2.y * l11;
    let m22 = p2.x * l20 + p2.y * l21 + p2.z * l22;
    let lmax = sym3_max_eig_upper(-m00, -m11, -m22, -m10, -m20, -m21, newton);
    if lmax > 0.0 {
        1.0 / lmax
    } else {
        f64::INFINITY
    }
}

#[inline]
fn lin_step(x: &[f64; 8], d: &[f64; 8]) -> f64 {
    let mut a = f64::INFINITY;
    for l in 0..8 {
        if d[l] < 0.0 {
            a = a.min(-x[l] / d[l]);
        }
    }
    a
}

#[inline]
fn sym(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

/// Certificate of an iterate: κ of its x and the closed-form dual bound from its X.
fn certify(a: &Matrix3x4<f64>, rho: f64, it: &Iterate) -> (f64, f64) {
    let x = Vector4::new(it.y[0], it.y[1], it.y[2], it.y[3]);
    let kappa = kappa_of(&weighted_gram(a, &x));
    let (tr1, tr2) = (it.x1.trace(), it.x2.trace());
    if !(tr1 > 0.0 && tr2 > 0.0) {
        return (kappa, 0.0);
    }
    (kappa, dual_bound(a, rho, &(it.x1 / tr1), &(it.x2 / tr2)))
}

/// Weight θ of the cold start in a warm start y₀ = (1 − θ)·y_prev + θ·y_cold: enough to push the
/// previous optimum (which sits on the boundary: some xᵢ at a bound, λmin and λmax active) back into
/// the interior, small enough to start at a far smaller barrier parameter than a cold start.
const WARM_THETA: f64 = 0.01;

/// Solves the normalised isotropy SDP by a primal-dual interior-point method (HKM direction,
/// Mehrotra predictor–corrector) on fixed-size types, started dual-feasible on the central path;
/// `gap` is the relative gap asked for.
pub(crate) fn solve_fast(a: &Matrix3x4<f64>, rho: f64, gap: f64) -> FastOutcome {
    match start(a, rho) {
        Some(y0) => solve_from(a, rho, gap, &y0),
        None => FastOutcome::failed(0),
    }
}

/// [`solve_fast`] warm-started from the compliances `previous` of a nearby problem (the previous
/// waypoint of a path): the previous point, put in the box and scaled to be feasible for this
/// `a`, is blended with the cold start ([`WARM_THETA`]) so the start is strictly interior with a
/// small barrier parameter, and centred (X = µS⁻¹). `None` when `previous` is unusable (not
/// positive and finite, or singular for this `a`); the caller then starts cold.
pub(crate) fn solve_fast_warm(
    a: &Matrix3x4<f64>,
    rho: f64,
    gap: f64,
    previous: &Vector4<f64>,
) -> Option<FastOutcome> {
    let y_cold = start(a, rho)?;
    let y_prev = feasible_from(a, rho, previous)?;
    let y0 = y_prev * (1.0 - WARM_THETA) + y_cold * WARM_THETA;
    Some(solve_from(a, rho, gap, &y0))
}

/// The point (x, t, k) of compliances `c` for this `a`: x clipped into a box [t, ρt] of its own
/// scale, then scaled so λmin(Σ xᵢAᵢ) = 1, with k = λmax (feasible, on the boundary).
fn feasible_from(a: &Matrix3x4<f64>, rho: f64, c: &Vector4<f64>) -> Option<Vector6<f64>> {
    let hi = c.max();
    if !(c.min() > 0.0 && hi.is_finite()) {
        return None;
    }
    let t = (hi / rho).max(c.min());
    let x = c.map(|v| v.clamp(t, hi));
    let m = sym(&weighted_gram(a, &x));
    let lmax = sym3_max_eig(&m);
    let lmin = -sym3_max_eig(&(-m));
    if !(lmin > 1e-12 * lmax && lmax.is_finite()) {
        return None;
    }
    let s = 1.0 / lmin;
    Some(Vector6::new(
        x[0] * s,
        x[1] * s,
        x[2] * s,
        x[3] * s,
        t * s,
        lmax * s,
    ))
}

impl FastOutcome {
    fn failed(iterations: u32) -> Self {
        Self {
            x: Vector4::repeat(f64::NAN),
            bound: f64::NAN,
            iterations,
            converged: false,
        }
    }
}

/// The interior-point iteration from a strictly feasible y₀ (X started centred, X = µS⁻¹).
fn solve_from(a: &Matrix3x4<f64>, rho: f64, gap: f64, y0: &Vector6<f64>) -> FastOutcome {
    const MAX_ITER: u32 = 60;
    let cols: [Vector3<f64>; 4] = [
        a.column(0).into_owned(),
        a.column(1).into_owned(),
        a.column(2).into_owned(),
        a.column(3).into_owned(),
    ];
    let outer: [Matrix3<f64>; 4] = [
        cols[0] * cols[0].transpose(),
        cols[1] * cols[1].transpose(),
        cols[2] * cols[2].transpose(),
        cols[3] * cols[3].transpose(),
    ];
    let slacks = |y: &Vector6<f64>| {
        let mut c = Matrix3::zeros();
        for m in 0..4 {
            c += outer[m] * y[m];
        }
        (
            c - Matrix3::identity(),
            Matrix3::identity() * y[5] - c,
            linear_slacks(y, rho),
        )
    };
    let (s1, s2, sl) = slacks(y0);
    let (Some(ls1), Some(ls2)) = (chol_inv(&s1), chol_inv(&s2)) else {
        return FastOutcome::failed(0);
    };
    if sl.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return FastOutcome::failed(0);
    }
    let s1i = ls1.tr_mul(&ls1);
    let s2i = ls2.tr_mul(&ls2);
    let mu0 = 1.0 / s2i.trace();
    let mut xl = [0.0; 8];
    for l in 0..8 {
        xl[l] = mu0 / sl[l];
    }
    let mut it = Iterate {
        y: *y0,
        s1,
        s2,
        sl,
        ls1,
        ls2,
        x1: s1i * mu0,
        x2: s2i * mu0,
        xl,
    };
    let mut best: (f64, f64, Vector6<f64>) = (f64::INFINITY, 0.0, *y0);
    for iter in 1..=MAX_ITER {
        // S⁻¹ = L⁻ᵀL⁻¹ from the factor kept with the iterate (exactly symmetric).
        let s1i = it.ls1.tr_mul(&it.ls1);
        let s2i = it.ls2.tr_mul(&it.ls2);
        let (Some(lx1), Some(lx2)) = (chol_inv(&it.x1), chol_inv(&it.x2)) else {
            break;
        };
        // Primal residual rp = b − 𝒜(X): b = (0,0,0,0,0,−1).
        let xa1: [Vector3<f64>; 4] = [
            it.x1 * cols[0],
            it.x1 * cols[1],
            it.x1 * cols[2],
            it.x1 * cols[3],
        ];
        let xa2: [Vector3<f64>; 4] = [
            it.x2 * cols[0],
            it.x2 * cols[1],
            it.x2 * cols[2],
            it.x2 * cols[3],
        ];
        let mut ax = Vector6::zeros();
        for m in 0..4 {
            ax[m] = -cols[m].dot(&xa1[m]) + cols[m].dot(&xa2[m]);
        }
        ax[5] = -it.x2.trace();
        for l in 0..8 {
            for m in [l / 2, 4] {
                ax[m] += lin_coef(l, m, rho) * it.xl[l];
            }
        }
        let mut rp = -ax;
        rp[5] -= 1.0;
        let xs = it.x1.dot(&it.s1)
            + it.x2.dot(&it.s2)
            + (0..8).map(|l| it.xl[l] * it.sl[l]).sum::<f64>();
        let mu = xs / NU;
        // Schur complement M_mn = ⟨𝒜ₘ, X 𝒜ₙ S⁻¹⟩.
        let mut mm = Matrix6::zeros();
        let sa1: [Vector3<f64>; 4] = [s1i * cols[0], s1i * cols[1], s1i * cols[2], s1i * cols[3]];
        let sa2: [Vector3<f64>; 4] = [s2i * cols[0], s2i * cols[1], s2i * cols[2], s2i * cols[3]];
        for m in 0..4 {
            for n in 0..=m {
                let v = cols[m].dot(&xa1[n]) * cols[n].dot(&sa1[m])
                    + cols[m].dot(&xa2[n]) * cols[n].dot(&sa2[m]);
                mm[(m, n)] = v;
                mm[(n, m)] = v;
            }
            // Block 2 with 𝒜ₖ = −I: ⟨Aₘ, X₂(−I)S₂⁻¹⟩ = −aₘᵀX₂S₂⁻¹aₘ.
            let v = -xa2[m].dot(&sa2[m]);
            mm[(m, 5)] = v;
            mm[(5, m)] = v;
        }
        mm[(5, 5)] = it.x2.dot(&s2i);
        for l in 0..8 {
            let w = it.xl[l] / it.sl[l];
            let i = l / 2;
            let (ci, ct) = (lin_coef(l, i, rho), lin_coef(l, 4, rho));
            mm[(i, i)] += w * ci * ci;
            mm[(i, 4)] += w * ci * ct;
            mm[(4, i)] += w * ci * ct;
            mm[(4, 4)] += w * ct * ct;
        }
        let Some(chol) = Cholesky::new(mm).or_else(|| {
            let d = mm.diagonal().max() * 1e-14;
            Cholesky::new(mm + Matrix6::identity() * d)
        }) else {
            break;
        };
        // One HKM solve for a given right-hand side R = σμS⁻¹ − X (− corrector) in each block.
        let solve = |r1: &Matrix3<f64>, r2: &Matrix3<f64>, rl: &[f64; 8]| {
            // rhs_m = rp_m − ⟨𝒜ₘ, R⟩ (dual-feasible iterates: Rd = 0).
            let mut rhs = rp;
            for m in 0..4 {
                rhs[m] -= -cols[m].dot(&(r1 * cols[m])) + cols[m].dot(&(r2 * cols[m]));
            }
            rhs[5] -= -r2.trace();
            for (l, r) in rl.iter().enumerate() {
                for m in [l / 2, 4] {
                    rhs[m] -= lin_coef(l, m, rho) * r;
                }
            }
            let dy = chol.solve(&rhs);
            // ΔS = −𝒜ᵀΔy.
            let mut ds1 = Matrix3::zeros();
            for m in 0..4 {
                ds1 += outer[m] * dy[m];
            }
            let ds2 = Matrix3::identity() * dy[5] - ds1;
            let dsl = linear_slacks(&dy, rho);
            (dy, ds1, ds2, dsl)
        };
        let dx_of = |r1: &Matrix3<f64>,
                     r2: &Matrix3<f64>,
                     rl: &[f64; 8],
                     ds1: &Matrix3<f64>,
                     ds2: &Matrix3<f64>,
                     dsl: &[f64; 8]| {
            let dx1 = sym(&(r1 - it.x1 * ds1 * s1i));
            let dx2 = sym(&(r2 - it.x2 * ds2 * s2i));
            let mut dxl = [0.0; 8];
            for l in 0..8 {
                dxl[l] = rl[l] - it.xl[l] * dsl[l] / it.sl[l];
            }
            (dx1, dx2, dxl)
        };
        // Predictor (σ = 0).
        let r1 = -it.x1;
        let r2 = -it.x2;
        let mut rl = it.xl.map(|v| -v);
        let (_, ds1a, ds2a, dsla) = solve(&r1, &r2, &rl);
        let (dx1a, dx2a, dxla) = dx_of(&r1, &r2, &rl, &ds1a, &ds2a, &dsla);
        let ap = psd_step_bound(&lx1, &dx1a)
            .min(psd_step_bound(&lx2, &dx2a))
            .min(lin_step(&it.xl, &dxla))
            .min(1.0);
        let ad = psd_step_bound(&it.ls1, &ds1a)
            .min(psd_step_bound(&it.ls2, &ds2a))
            .min(lin_step(&it.sl, &dsla))
            .min(1.0);
        let mut xs_aff = (it.x1 + dx1a * ap).dot(&(it.s1 + ds1a * ad))
            + (it.x2 + dx2a * ap).dot(&(it.s2 + ds2a * ad));
        for l in 0..8 {
            xs_aff += (it.xl[l] + ap * dxla[l]) * (it.sl[l] + ad * dsla[l]);
        }
        let sigma = (xs_aff / xs).clamp(0.0, 1.0).powi(3);
        // Corrector: R = σμS⁻¹ − X − ΔXₐΔSₐS⁻¹.
        let r1 = s1i * (sigma * mu) - it.x1 - dx1a * ds1a * s1i;
        let r2 = s2i * (sigma * mu) - it.x2 - dx2a * ds2a * s2i;
        for l in 0..8 {
            rl[l] = (sigma * mu - dxla[l] * dsla[l]) / it.sl[l] - it.xl[l];
        }
        let (dy, ds1, ds2, dsl) = solve(&r1, &r2, &rl);
        let (dx1, dx2, dxl) = dx_of(&r1, &r2, &rl, &ds1, &ds2, &dsl);
        let ap = (0.98
            * psd_step(&lx1, &dx1)
                .min(psd_step(&lx2, &dx2))
                .min(lin_step(&it.xl, &dxl)))
        .min(1.0);
        let ad = (0.98
            * psd_step(&it.ls1, &ds1)
                .min(psd_step(&it.ls2, &ds2))
                .min(lin_step(&it.sl, &dsl)))
        .min(1.0);
        if !(ap > 0.0 && ad > 0.0) {
            break;
        }
        let y = it.y + dy * ad;
        // Recompute the slacks from y, so the iterate stays exactly dual feasible; their factors
        // are the positive-definiteness check and next iteration's S⁻¹.
        let (s1, s2, sl) = slacks(&y);
        let (Some(ls1), Some(ls2)) = (chol_inv(&s1), chol_inv(&s2)) else {
            break;
        };
        if sl.iter().any(|v| v.is_nan() || *v <= 0.0) {
            break;
        }
        // In place: the iterate is ~600 bytes, not worth a copy per iteration.
        for (x, d) in it.xl.iter_mut().zip(&dxl) {
            *x += ap * d;
        }
        it.x1 += dx1 * ap;
        it.x2 += dx2 * ap;
        it.y = y;
        it.s1 = s1;
        it.s2 = s2;
        it.sl = sl;
        it.ls1 = ls1;
        it.ls2 = ls2;
        // Certify only once the complementarity says the gap may be small (the check costs two
        // closed-form eigenvalues and the dual bound).
        if NU * mu > 100.0 * gap * it.y[5] && iter < MAX_ITER {
            continue;
        }
        let (kappa, bound) = certify(a, rho, &it);
        if kappa < best.0 {
            best.0 = kappa;
            best.2 = it.y;
        }
        best.1 = best.1.max(bound);
        if (best.0 - best.1) <= gap * best.1 {
            let yb = best.2;
            return FastOutcome {
                x: Vector4::new(yb[0], yb[1], yb[2], yb[3]),
                bound: best.1,
                iterations: iter,
                converged: true,
            };
        }
    }
    let yb = best.2;
    FastOutcome {
        x: Vector4::new(yb[0], yb[1], yb[2], yb[3]),
        bound: best.1,
        iterations: MAX_ITER,
        converged: false,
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
        let kappa = kappa_of(&weighted_gram(&a, &out.x));
        assert!(kappa < 1.0 + 1e-3, "{out:?}");
        assert!(out.bound <= kappa * (1.0 + 1e-12));
    }

    #[test]
    fn closed_form_max_eigenvalue_matches_the_iterative_one() {
        let ms = [
            Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 3.0),
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
            Matrix3::new(4.0, -2.0, 1.0, -2.0, 3.0, 0.5, 1.0, 0.5, -1.0),
            Matrix3::new(1e-8, 0.0, 0.0, 0.0, 1.0, 1e-3, 0.0, 1e-3, 1.0),
        ];
        for m in ms {
            let exact = m.symmetric_eigenvalues().max();
            let ours = sym3_max_eig(&m);
            // acos near ±1 (a double eigenvalue) loses half the digits: ~√ε relative.
            assert!(
                (ours - exact).abs() <= 1e-7 * exact.abs().max(1.0),
                "{ours} vs {exact}"
            );
        }
    }

    #[test]
    fn newton_max_eigenvalue_is_a_tight_upper_bound() {
        let ms = [
            Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 3.0),
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
            Matrix3::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
            Matrix3::new(4.0, -2.0, 1.0, -2.0, 3.0, 0.5, 1.0, 0.5, -1.0),
            Matrix3::new(-10.0, 0.0, 0.0, 0.0, -10.0, 0.0, 0.0, 0.0, 1e-3),
            Matrix3::new(-5.0, 1.0, 0.3, 1.0, -4.0, 0.2, 0.3, 0.2, -1e-4),
        ];
        for m in ms {
            let exact = m.symmetric_eigenvalues().max();
            let ours = sym3_max_eig_upper(
                m[(0, 0)],
                m[(1, 1)],
                m[(2, 2)],
                m[(1, 0)],
                m[(2, 0)],
                m[(2, 1)],
                16,
            );
            let spread = m.symmetric_eigenvalues().amax();
            assert!(ours >= exact - 1e-14 * spread, "{ours} vs {exact}");
            assert!(
                ours - exact <= 2e-3 * exact.abs() + 1e-12 * spread,
                "{ours} vs {exact}"
            );
        }
    }

    #[test]
    fn psd_step_stops_at_the_boundary() {
        let x = Matrix3::new(2.0, 0.5, 0.1, 0.5, 1.0, 0.2, 0.1, 0.2, 0.5);
        let d = Matrix3::new(-1.0, 0.3, 0.0, 0.3, -0.2, 0.1, 0.0, 0.1, 0.4);
        let li = chol_inv(&x).unwrap_or_else(Matrix3::zeros);
        assert!((li * x * li.transpose() - Matrix3::identity()).amax() < 1e-12);
        let a = psd_step(&li, &d);
        assert!(a.is_finite() && a > 0.0);
        let min_eig = |t: f64| (x + d * t).symmetric_eigenvalues().min();
        assert!(min_eig(a) >= -1e-12, "step {a} overshoots");
        assert!(min_eig(a * 1.01) < 0.0, "step {a} is not tight");
        assert!(psd_step_bound(&li, &d) <= a * (1.0 + 1e-12));
        assert_eq!(psd_step(&li, &Matrix3::identity()), f64::INFINITY);
    }

    #[test]
    fn dual_bound_never_exceeds_any_primal_value() {
        let a = Matrix3x4::new(1.0, 0.2, 0.3, -0.5, 0.1, 1.0, -0.4, 0.2, 0.0, 0.3, 1.0, 0.7);
        let w = Matrix3::new(0.5, 0.1, 0.0, 0.1, 0.3, 0.0, 0.0, 0.0, 0.2);
        let z = Matrix3::new(0.2, 0.0, 0.1, 0.0, 0.4, 0.0, 0.1, 0.0, 0.4);
        let lb = dual_bound(&a, 10.0, &w, &z);
        for x in [
            Vector4::new(1.0, 1.0, 1.0, 1.0),
            Vector4::new(1.0, 10.0, 1.0, 3.0),
            Vector4::new(10.0, 1.0, 5.0, 1.0),
        ] {
            assert!(lb <= kappa_of(&weighted_gram(&a, &x)) + 1e-12);
        }
    }
}
