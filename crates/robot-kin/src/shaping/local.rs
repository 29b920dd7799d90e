//! The private argmin adapter: Nelder–Mead on four unconstrained variables, the counterpart of the
//! paper's fmincon. Local only — nothing here is ever called certified.

use argmin::core::{CostFunction, Error, Executor, State, TerminationReason, TerminationStatus};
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
