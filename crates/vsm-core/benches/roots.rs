//! Brent root finding: `vsm-core`'s own (private, `roots.rs`) against argmin's `BrentRoot`, on the
//! solve `vsm-core` runs most — the exact elastica tip for a given load (docs/prbm.md §3.1:
//! λL(θ₀) = √(F L²/EI) on θ₀ ∈ (0, φ), tolerance 1e-14, at most 200 evaluations), in the three
//! load regimes of the test fixtures (transverse, compressive, strongly compressive).
//!
//! The argmin solve uses the same bracket and tolerance through the public
//! `elastica_tip_for_angle`, and is checked to find the same θ₀ (to 1e-10 rad) before timing.
//!
//! Results, 2026-12-16 (2-core VM shared with three other builds, load average ≈ 8; `cargo bench -p
//! vsm-core --bench roots -- --warm-up-time 1 --measurement-time 3`), own vs argmin per solve:
//!   n=0 F=1: 7.28 µs vs 8.79 µs; n=1 F=2: 11.8 µs vs 6.04 µs; n=3 F=4: 5.71 µs vs (noise-bound)
//!   — wall-clock figures on this load swing by 2× between neighbouring runs, so they decide nothing.
//! Evaluations (deterministic): identical, 11 / 10 / 12 — the same algorithm.
//! Instructions (deterministic: `valgrind --tool=callgrind --toggle-collect=FN* BENCH --bench --test`,
//! the three cases, each solved twice — the agreement check and the test run):
//!   own `elastica_tip_for_load` 143 909 Ir, argmin `BrentRoot` through `Executor` 183 160 Ir:
//!   argmin costs 27 % more instructions for the same evaluations (its executor's state, key-value
//!   log and termination checks per iteration), although the own path also computes the final tip.
//! Decision: keep `roots.rs` (docs/build.md, "Kept where a library exists").

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::brent::BrentRoot;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::cell::Cell;
use std::f64::consts::PI;
use std::hint::black_box;
use vsm_core::{elastica_tip_for_angle, elastica_tip_for_load};

/// (φ, F L²/EI) of the fixture table's regimes.
const CASES: [(&str, f64, f64); 3] = [
    ("n=0 F=1", PI / 2.0, 1.0),
    ("n=1 F=2", 3.0 * PI / 4.0, 2.0),
    ("n=3 F=4", 2.819_842_099_193_151, 4.0),
];

/// λ(θ₀) − λ_target, counting evaluations.
struct Residual {
    phi: f64,
    lam: f64,
    evals: Cell<u32>,
}

impl CostFunction for Residual {
    type Param = f64;
    type Output = f64;
    fn cost(&self, t: &f64) -> Result<f64, Error> {
        self.evals.set(self.evals.get() + 1);
        if *t <= 0.0 {
            return Ok(-self.lam);
        }
        Ok(elastica_tip_for_angle(self.phi, *t)?.load.sqrt() - self.lam)
    }
}

/// The same solve as `elastica_tip_for_load` (same upper-end search, bracket and tolerance) with
/// argmin's Brent: returns (θ₀, evaluations).
fn argmin_tip_for_load(phi: f64, load: f64) -> Result<(f64, u32), Error> {
    let lam = load.sqrt();
    let r = Residual {
        phi,
        lam,
        evals: Cell::new(0),
    };
    let mut hi = phi * (1.0 - 1e-3);
    let mut tries = 0;
    while r.cost(&hi)? < 0.0 && tries < 60 {
        hi = phi - 0.1 * (phi - hi);
        tries += 1;
    }
    r.evals.set(0); // count Brent's evaluations only, as `ElasticaSolution::evaluations` does
    let res = Executor::new(&r, BrentRoot::new(0.0, hi, 1e-14))
        .configure(|s| s.max_iters(200))
        .timer(false)
        .run()?;
    let theta0 = *res
        .state()
        .get_best_param()
        .ok_or_else(|| Error::msg("no root"))?;
    Ok((theta0, r.evals.get()))
}

impl CostFunction for &Residual {
    type Param = f64;
    type Output = f64;
    fn cost(&self, t: &f64) -> Result<f64, Error> {
        (*self).cost(t)
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("elastica_tip_for_load");
    for (name, phi, load) in CASES {
        let own = elastica_tip_for_load(phi, load).expect("valid case");
        let (theta0, evals) = argmin_tip_for_load(phi, load).expect("argmin solves it");
        assert!(
            (own.tip.theta0 - theta0).abs() < 1e-10,
            "{name}: own {} vs argmin {theta0}",
            own.tip.theta0
        );
        eprintln!(
            "{name}: theta0 {:.12} rad; evaluations: own Brent {}, argmin BrentRoot {evals}",
            own.tip.theta0, own.evaluations
        );
        g.bench_with_input(
            BenchmarkId::new("own_brent", name),
            &(phi, load),
            |b, &(p, l)| b.iter(|| elastica_tip_for_load(black_box(p), black_box(l))),
        );
        g.bench_with_input(
            BenchmarkId::new("argmin_brent_root", name),
            &(phi, load),
            |b, &(p, l)| b.iter(|| argmin_tip_for_load(black_box(p), black_box(l))),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
