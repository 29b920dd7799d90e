//! Kinematics benchmarks: FK + actuator-space Jacobian per call and over a batch.
//!
//! Target: ≤ 60 ns per FK + ϕ-Jacobian call on the 2-core project machine.
//!
//! Results log (newest first; `cargo bench --bench kinematics -- --warm-up-time 1 --measurement-time 3`):
//! * 2026-12-16 17:15 UTC, issue 12, machine idle (load ≈ 1 from this bench alone) but the host's CPU
//!   about 3× slower than on 12-12 (the same `fk_jacobian_input/call` code: 121 ns against 35.4 ns;
//!   no counters in this VM to say why): `batch_fk_jacobian` — `robot_kin::batch::fk_jacobian`, every
//!   position and Jacobian entry written to flat buffers, what Python's `fk_jacobian_batch` runs —
//!   N = 20 000: 149 ns/config on one thread, **70.6 ns on both cores**; N = 200 000: 114 ns and
//!   **72.8 ns**. The old `batch_100k/sum` (sums two entries, so the optimiser may drop the rest) 99 ns.
//!   The ≤ 50 ns/config target of issue 12 is met on both cores only on a host of 12-12's speed
//!   (× 1/3.4 → ≈ 21 ns); not shown today.
//! * 2026-12-12 12:42 UTC, v0.1.0, same machine quiet (load 0.6–1.0): `fk_jacobian_input/call`
//!   **35.4 ns** (target ≤ 60 ns: met), `fk/call` 27.9 ns, `ik_closed_form/call` 197 ns,
//!   batch of 100 000 in 4.19 ms = 41.9 ns per configuration.
//! * 2026-12-12, v0.1.0, 2-core shared VM (rust-pyo3 kind) while four other engineers were compiling
//!   (load average 3.5–9, so criterion's wall clock is inflated 2–3×):
//!   - criterion wall clock, median: `fk_jacobian_input/call` 112 ns (load 3.5, before the four-angle
//!     sin_cos), `fk/call` 101 ns, `ik_closed_form/call` 169 ns; batch of 100 000 89 ns/config.
//!   - CPU time, not wall clock (a release loop of 2·10⁷ `fk_jacobian(.., Space::Input)` calls under
//!     `/usr/bin/time`, user time only): **40.5 ns per FK + ϕ-Jacobian call** — the ≤ 60 ns target
//!     is met in CPU time. Instruction count (callgrind, repeatable whatever the load): 336
//!     instructions per call, loop included. In an isolated loop, `robot_kin`'s vectorisable
//!     four-angle sin/cos took 337 instructions per four angles against 530 for four libm
//!     `sin_cos` calls (−37 %).
//!   - Re-run on a quiet machine for clean wall-clock figures.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use robot_kin::nalgebra::{Vector3, Vector4};
use robot_kin::{batch, IkBranch, Robot, Space};
use std::hint::black_box;

/// Deterministic pseudo-random configurations (xorshift), no extra dependency.
fn configurations(n: usize) -> Vec<Vector4<f64>> {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    (0..n)
        .map(|_| Vector4::new(next(), next(), next(), next()))
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = Robot::paper();
    let theta = Vector4::new(0.3, -0.2, 1.1, 0.4);
    c.bench_function("fk_jacobian_input/call", |b| {
        b.iter(|| robot.fk_jacobian(black_box(&theta), Space::Input).unwrap())
    });
    c.bench_function("fk/call", |b| {
        b.iter(|| robot.fk(black_box(&theta)).unwrap())
    });
    let p = Vector3::new(0.4, 0.5, 0.3);
    c.bench_function("ik_closed_form/call", |b| {
        b.iter(|| {
            robot
                .ik(black_box(&p), black_box(0.3), IkBranch::PRIMARY)
                .unwrap()
        })
    });

    let batch = configurations(100_000);
    let mut g = c.benchmark_group("fk_jacobian_input/batch_100k");
    g.throughput(Throughput::Elements(batch.len() as u64));
    g.sample_size(20);
    g.bench_function("sum", |b| {
        b.iter_batched_ref(
            || (),
            |_| {
                let mut acc = 0.0;
                for t in &batch {
                    let (p, j) = robot.fk_jacobian(t, Space::Input).unwrap();
                    acc += p.x + j[(2, 3)];
                }
                black_box(acc)
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();

    // `robot_kin::batch::fk_jacobian` (what Python's fk_jacobian_batch runs): flat row-major
    // buffers, every position and Jacobian entry written, on one thread and on all cores.
    let mut g = c.benchmark_group("batch_fk_jacobian");
    g.sample_size(20);
    for n in [20_000usize, 200_000] {
        let th: Vec<f64> = configurations(n)
            .iter()
            .flat_map(|t| t.iter().copied())
            .collect();
        let mut pos = vec![0.0; 3 * n];
        let mut jac = vec![0.0; 12 * n];
        g.throughput(Throughput::Elements(n as u64));
        for (name, threads) in [("threads1", Some(1)), ("all_cores", None)] {
            g.bench_function(format!("{n}/{name}"), |b| {
                b.iter(|| {
                    batch::fk_jacobian(
                        &robot,
                        black_box(&th),
                        Space::Input,
                        Some(&mut pos),
                        Some(&mut jac),
                        threads,
                    )
                    .unwrap();
                    black_box((pos[3 * n - 1], jac[12 * n - 1]))
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
