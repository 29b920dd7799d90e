//! vsm-core benchmarks (issue 3): the belt–idler–beam VSM equilibrium per carriage position (PRBM and
//! exact elastica) and the LINarm spring force + stiffness per call (the controller-tick path).
//!
//! Targets: PRBM equilibrium ≤ 2 µs per dl, exact ≤ 50 µs per dl, LINarm force + stiffness ≤ 20 ns.
//!
//! Results log (newest first; `cargo bench --bench vsm -- --warm-up-time 1 --measurement-time 3`):
//! * RESULTS: see below.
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
    c.bench_function("linarm_force_then_stiffness/call (two checked calls)", |b| {
        b.iter(|| {
            d = if d > 0.02 { -0.02 } else { d + 1e-4 };
            let f = q.force(black_box(d), black_box(l_q)).unwrap();
            let k = q.stiffness(black_box(d), black_box(l_q)).unwrap();
            black_box((f, k))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
