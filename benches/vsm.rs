//! vsm-core benchmarks: the belt–idler–beam VSM equilibrium per carriage position (PRBM and
//! exact elastica) and the LINarm spring force + stiffness per call (the controller-tick path).
//!
//! Targets: PRBM equilibrium ≤ 2 µs per dl, exact ≤ 50 µs per dl, LINarm force + stiffness ≤ 20 ns.
//!
//! Results log (newest first; `cargo bench --bench vsm -- --warm-up-time 1 --measurement-time 3`):
//! * 2026-12-12 12:43 UTC, v0.1.0, same machine quiet (load ≈ 1), criterion medians: PRBM state
//!   1.01 µs/dl (≤ 2 µs: met), exact state 13.1 µs/dl (≤ 50 µs: met), joint stiffness 1.14 µs/dl,
//!   LINarm `eval` 17.4 ns/call (≤ 20 ns: met), `force` then `stiffness` 25.4 ns.
//! * 2026-12-12, v0.1.0, 2-core shared VM (rust-pyo3 kind) with other engineers' builds running
//!   (load average ≈ 8, so wall-clock figures are inflated about 2–4×). Criterion (wall clock, median):
//!   PRBM state 1.0–2.1 µs/dl, exact state 14.6–32.5 µs/dl, joint stiffness 1.6–2.2 µs/dl,
//!   LINarm `eval` (force + k_q,d + k_q,l) 29–41 ns/call, `force` then `stiffness` 57–78 ns.
//!   Process CPU time over 1e8 / 2e5 / 2e4 calls in a release loop at the same time (from
//!   /proc/self/stat, i.e. without the time the scheduler gave to others): LINarm `eval` 7.6 ns/call,
//!   PRBM 1.05 µs/dl, exact 13.0 µs/dl. All three targets are met in CPU time; re-run on a quiet
//!   machine for clean wall-clock numbers.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use vsm_core::{QuadSpring, VsmPreset};

fn bench(c: &mut Criterion) {
    let fig8 = VsmPreset::fig8();
    let dls: Vec<f64> = (0..19).map(|i| -2.0 + 0.5 * f64::from(i)).collect();
    let mut i = 0;
    c.bench_function("vsm_prbm_state/dl (fig8)", |b| {
        b.iter(|| {
            i = (i + 1) % dls.len();
            black_box(fig8.vsm.state(black_box(dls[i])).unwrap())
        })
    });
    let mut i = 0;
    c.bench_function("vsm_exact_state/dl (fig8, incl. PRBM start)", |b| {
        b.iter(|| {
            i = (i + 1) % dls.len();
            black_box(fig8.vsm.state_exact(black_box(dls[i])).unwrap())
        })
    });
    let mut i = 0;
    c.bench_function("vsm_joint_stiffness/dl (fig8)", |b| {
        b.iter(|| {
            i = (i + 1) % dls.len();
            black_box(fig8.vsm.joint_stiffness(black_box(dls[i])).unwrap())
        })
    });

    let q = QuadSpring::linarm_prototype();
    let (x1, x2) = q.setpoints(0.3, 600.0).unwrap();
    let l_q = x2 - x1;
    let mut d = 0.0_f64;
    c.bench_function("linarm_quad_spring_eval/call (force + k_d + k_l)", |b| {
        b.iter(|| {
            d = if d > 0.02 { -0.02 } else { d + 1e-4 };
            black_box(q.eval(black_box(d), black_box(l_q)).unwrap())
        })
    });
    c.bench_function(
        "linarm_force_then_stiffness/call (two checked calls)",
        |b| {
            b.iter(|| {
                d = if d > 0.02 { -0.02 } else { d + 1e-4 };
                let f = q.force(black_box(d), black_box(l_q)).unwrap();
                let k = q.stiffness(black_box(d), black_box(l_q)).unwrap();
                black_box((f, k))
            })
        },
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
