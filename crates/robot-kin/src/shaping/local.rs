//! The private argmin adapter: Nelder–Mead on four unconstrained variables, the counterpart of the
//! paper's fmincon, and golden-section search on one (the elbow angle's refinement). Local only —
//! nothing here is ever called certified.

use argmin::core::{CostFunction, Error, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::goldensectionsearch::GoldenSectionSearch;
use argmin::solver::neldermead::NelderMead;

/// What one local run found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LocalOutcome {
    /// The best point.
    pub u: [f64; 4],
    /// Its cost.
    pub cost: f64,
    /// True when the simplex collapsed below the tolerance (not the iteration limit).
    pub converged: bool,
}

struct Problem<'a> {
    f: &'a dyn Fn(&[f64; 4]) -> f64,
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        let mut u = [0.0; 4];
        for (dst, src) in u.iter_mut().zip(p) {
            *dst = *src;
        }
        let v = (self.f)(&u);
        Ok(if v.is_finite() { v } else { f64::MAX })
    }
}

/// Minimises `f` from `start` with an initial simplex of edge `step`.
pub(crate) fn nelder_mead(
    f: &dyn Fn(&[f64; 4]) -> f64,
    start: &[f64; 4],
    step: f64,
    max_iters: u64,
) -> LocalOutcome {
    let mut simplex = vec![start.to_vec()];
    for k in 0..4 {
        let mut v = start.to_vec();
        if let Some(x) = v.get_mut(k) {
            *x += step;
        }
        simplex.push(v);
    }
    let fallback = LocalOutcome {
        u: *start,
        cost: f(start),
        converged: false,
    };
    let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(1e-12) else {
        return fallback;
    };
    let run = Executor::new(Problem { f }, solver)
        .configure(|s| s.max_iters(max_iters))
        .run();
    let Ok(res) = run else {
        return fallback;
    };
    let state = res.state();
    let Some(best) = state.get_best_param() else {
        return fallback;
    };
    let mut u = [0.0; 4];
    for (dst, src) in u.iter_mut().zip(best) {
        *dst = *src;
    }
    let converged = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(TerminationReason::SolverConverged)
    );
    LocalOutcome {
        u,
        cost: state.get_best_cost(),
        converged,
    }
}

struct Scalar<'a> {
    f: &'a dyn Fn(f64) -> f64,
}

impl CostFunction for Scalar<'_> {
    type Param = f64;
    type Output = f64;

    fn cost(&self, x: &f64) -> Result<f64, Error> {
        let v = (self.f)(*x);
        Ok(if v.is_finite() { v } else { f64::MAX })
    }
}

/// Golden-section search of `f` on [lo, hi] (argmin), at most `max_iters` steps from the midpoint;
/// returns the best point and its cost, or `None` when the interval is empty or the search fails.
pub(crate) fn golden_section(
    f: &dyn Fn(f64) -> f64,
    lo: f64,
    hi: f64,
    max_iters: u64,
) -> Option<(f64, f64)> {
    if !(lo < hi && lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let solver = GoldenSectionSearch::new(lo, hi)
        .ok()?
        .with_tolerance(1e-9)
        .ok()?;
    let res = Executor::new(Scalar { f }, solver)
        .configure(|s| s.param(0.5 * (lo + hi)).max_iters(max_iters))
        .run()
        .ok()?;
    let state = res.state();
    let x = *state.get_best_param()?;
    Some((x, state.get_best_cost()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_section_finds_a_parabola_minimum() {
        let f = |x: f64| (x - 0.3).powi(2);
        let (x, v) = golden_section(&f, -1.0, 1.0, 60).unwrap();
        assert!((x - 0.3).abs() < 1e-6 && v < 1e-12, "{x} {v}");
        assert!(golden_section(&f, 1.0, -1.0, 60).is_none());
    }
}
