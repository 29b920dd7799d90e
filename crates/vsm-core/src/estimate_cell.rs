//! The exact worst case of LINarm's force and stiffness estimates over the encoder quantisation
//! cell (Malosio et al., Fig. 15), not a linearisation.
//!
//! The estimate is computed from the measured positions (x̂1, x̂2, x̂m); the true ones lie anywhere
//! in the cell |x1 − x̂1| ≤ E_l, |x2 − x̂2| ≤ E_l, |xm − x̂m| ≤ E_d. With the handle error a and the
//! carriage errors u, v the two triangular-spring spans are L1 = xm − x1 = L̂1 + a − u and
//! L2 = x2 − xm = L̂2 + v − a, and both estimates have the form Φ = A(L1) + B(L2):
//! the force f_m = f_t(L1) − f_t(L2) (A = f_t, B = −f_t) and the stiffness k_q,d = k_t(L1) + k_t(L2).
//! The extremes of Φ over the box (a, u, v) satisfy the KKT conditions, so they are among
//!
//! * a at a bound (±E_d): then u and v separate, each an interval maximum of A or B (its ends and
//!   the interior roots of A′, B′);
//! * u and v at bounds, a interior: the roots in a of A′(L1) = B′(L2);
//! * u, v, a interior: L1 and L2 both critical (A′ = B′ = 0), where such a pair fits in the cell.
//!
//! All candidates are evaluated exactly; the roots are found by sampling (64 points) and Brent's
//! method. The first-order bound Σ|∂Φ/∂xᵢ|Eᵢ ([`crate::QuadSpring::estimate_error`]) vanishes
//! where the gradient does (the stiffness along d_q = 0) and underestimates elsewhere.

use crate::roots::brent;
use crate::triangular::TriangularSpring;

/// Sign-change roots of `f` on [lo, hi] (sampling at `n` points, then Brent).
fn roots(f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, n: u32) -> Vec<f64> {
    let mut out = Vec::new();
    if hi.partial_cmp(&lo) != Some(core::cmp::Ordering::Greater) {
        return out;
    }
    let mut x0 = lo;
    let mut f0 = f(lo);
    for i in 1..=n {
        let x1 = lo + (hi - lo) * f64::from(i) / f64::from(n);
        let f1 = f(x1);
        if f0 == 0.0 {
            out.push(x0);
        } else if f0 * f1 < 0.0 {
            if let Some(r) = brent(f, x0, x1, 1e-15 * (1.0 + x1.abs()), 100) {
                out.push(r.x);
            }
        }
        x0 = x1;
        f0 = f1;
    }
    if f0 == 0.0 {
        out.push(hi);
    }
    out
}

/// One side of Φ: the value and slope of A (or B) at a span.
type Side<'a> = &'a dyn Fn(f64) -> (f64, f64);

/// The maximum of Φ(a, u, v) = A(l1 + a − u) + B(l2 + v − a) over |a| ≤ ed, |u|, |v| ≤ el.
fn max_over_cell(a_fn: Side<'_>, b_fn: Side<'_>, l1: f64, l2: f64, ed: f64, el: f64) -> f64 {
    let a_val = |x: f64| a_fn(x).0;
    let b_val = |x: f64| b_fn(x).0;
    let a_der = |x: f64| a_fn(x).1;
    let b_der = |x: f64| b_fn(x).1;
    let w = ed + el;
    let crit_a = roots(&a_der, l1 - w, l1 + w, 64);
    let crit_b = roots(&b_der, l2 - w, l2 + w, 64);
    let interval_max = |val: &dyn Fn(f64) -> f64, crit: &[f64], lo: f64, hi: f64| {
        crit.iter()
            .filter(|c| (lo..=hi).contains(*c))
            .map(|&c| val(c))
            .fold(val(lo).max(val(hi)), f64::max)
    };
    let mut best = f64::NEG_INFINITY;
    // a at a bound: u and v separate.
    for a in [-ed, ed] {
        let m1 = interval_max(&a_val, &crit_a, l1 + a - el, l1 + a + el);
        let m2 = interval_max(&b_val, &crit_b, l2 - a - el, l2 - a + el);
        best = best.max(m1 + m2);
    }
    // u, v at bounds, a interior: A′(L1) = B′(L2).
    for u in [-el, el] {
        for v in [-el, el] {
            let g = |a: f64| a_der(l1 + a - u) - b_der(l2 + v - a);
            for a in roots(&g, -ed, ed, 64) {
                best = best.max(a_val(l1 + a - u) + b_val(l2 + v - a));
            }
        }
    }
    // Everything interior: both spans critical, where a handle error a fits both.
    for &c1 in &crit_a {
        for &c2 in &crit_b {
            // |c1 − l1 − a| ≤ el, |c2 − l2 + a| ≤ el, |a| ≤ ed.
            let lo = (c1 - l1 - el).max(l2 - c2 - el).max(-ed);
            let hi = (c1 - l1 + el).min(l2 - c2 + el).min(ed);
            if lo <= hi {
                best = best.max(a_val(c1) + b_val(c2));
            }
        }
    }
    best
}

/// The exact worst-case |error| of the force estimate and of k_q,d over the quantisation cell at
/// measured spans `l1`, `l2` \[m\] with handle resolution `ed` and carriage resolution `el` \[m\]:
/// (force bound \[N\], stiffness bound \[N/m\]).
pub(crate) fn exact_bounds(s: &TriangularSpring, l1: f64, l2: f64, ed: f64, el: f64) -> (f64, f64) {
    let f = |x: f64| (s.force_unchecked(x), s.stiffness_unchecked(x));
    let neg_f = |x: f64| (-s.force_unchecked(x), -s.stiffness_unchecked(x));
    let k = |x: f64| (s.stiffness_unchecked(x), s.stiffness_slope_unchecked(x));
    let neg_k = |x: f64| (-s.stiffness_unchecked(x), -s.stiffness_slope_unchecked(x));
    let f_hat = s.force_unchecked(l1) - s.force_unchecked(l2);
    let k_hat = s.stiffness_unchecked(l1) + s.stiffness_unchecked(l2);
    // Force Φ = f_t(L1) − f_t(L2): max with (f, −f), min = −max with (−f, f).
    let f_max = max_over_cell(&f, &neg_f, l1, l2, ed, el);
    let f_min = -max_over_cell(&neg_f, &f, l1, l2, ed, el);
    let k_max = max_over_cell(&k, &k, l1, l2, ed, el);
    let k_min = -max_over_cell(&neg_k, &neg_k, l1, l2, ed, el);
    (
        (f_max - f_hat).max(f_hat - f_min).max(0.0),
        (k_max - k_hat).max(k_hat - k_min).max(0.0),
    )
}
