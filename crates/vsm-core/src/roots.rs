//! Private scalar root finding: Brent's method on a sign-changing bracket.

use crate::error::SolveStatus;

/// A root of a scalar function with how the search ended.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Root {
    /// The root estimate.
    pub x: f64,
    /// Function evaluations used.
    pub evaluations: u32,
    /// How the search ended.
    pub status: SolveStatus,
}

/// Brent's method (Brent 1973, ch. 4) for f(x) = 0 on \[a, b\] with f(a), f(b) of opposite sign (or one
/// of them zero). Returns `None` when the bracket does not change sign or is not finite.
pub(crate) fn brent<F: FnMut(f64) -> f64>(
    mut f: F,
    a: f64,
    b: f64,
    tol: f64,
    max_eval: u32,
) -> Option<Root> {
    let (mut a, mut b) = (a, b);
    let (mut fa, mut fb) = (f(a), f(b));
    let mut evaluations = 2;
    if !(fa.is_finite() && fb.is_finite() && a.is_finite() && b.is_finite()) {
        return None;
    }
    if fa == 0.0 {
        return Some(Root {
            x: a,
            evaluations,
            status: SolveStatus::Converged,
        });
    }
    if fb == 0.0 {
        return Some(Root {
            x: b,
            evaluations,
            status: SolveStatus::Converged,
        });
    }
    if fa.signum() == fb.signum() {
        return None;
    }
    let (mut c, mut fc) = (a, fa);
    let (mut d, mut e) = (b - a, b - a);
    while evaluations < max_eval {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Some(Root {
                x: b,
                evaluations,
                status: SolveStatus::Converged,
            });
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            let min1 = 3.0 * xm * q - (tol1 * q).abs();
            let min2 = (e * q).abs();
            if 2.0 * p < min1.min(min2) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b);
        evaluations += 1;
        if !fb.is_finite() {
            return Some(Root {
                x: a,
                evaluations,
                status: SolveStatus::NumericalFailure,
            });
        }
    }
    Some(Root {
        x: b,
        evaluations,
        status: SolveStatus::MaxIterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_cubic_root() {
        let r = brent(|x| x * x * x - 2.0, 0.0, 2.0, 1e-15, 100).unwrap();
        assert!((r.x - 2f64.cbrt()).abs() < 1e-14);
        assert!(r.status.is_converged());
        assert!(brent(|x| x * x + 1.0, -1.0, 1.0, 1e-12, 100).is_none());
    }
}
