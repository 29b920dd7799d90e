//! The stiffness-shaping optimiser (robot_kin::shaping, Nelson et al. 2020 §8).
//!
//! * `isotropy/line11_warm`, `isotropy/helix100_warm` — certified isotropy (fixed-size HKM
//!   primal-dual + closed-form dual certificate) along the paper's 11-waypoint line, z = 0 elbow
//!   (Figs. 12, 15), and a 100-waypoint pseudoinverse helix (Figs. 17–18), each waypoint
//!   warm-started from the previous one's c (`shape_isotropy_from`, as `shape_path` does); every
//!   solve certified (gap ≤ 1e-7), none fell back. Target ≤ 20 µs per waypoint.
//! * `isotropy/line11_fast`, `isotropy/helix100_fast` — the same, every waypoint cold.
//! * `isotropy/line11_clarabel` — Clarabel (PSD cones) on the same SDPs, for comparison.
//! * `isotropy/line11_practical`, `isotropy/helix100_practical` — the practical second stage
//!   (`shape_isotropy_practical`, ε = 1 %): certified κ* (warm-started), then the ε-optimal c nearest
//!   the previous waypoint's (barrier method). `isotropy/helix100_along` — `shape_isotropy_along`:
//!   forward and backward walks and the DP between them (what `shape_path` reports). No target of
//!   their own; the certified first stage keeps its ≤ 20 µs.
//! * `free_psi/helix100_grid72` — the free-ψ path plan: 72-angle ψ grid × 100 waypoints, DP with
//!   smoothness and the ψ/joint rate limits, golden-section refinement, then the practical c along
//!   the chosen path. `free_psi/helix100_grid72_arm` — the same beside the synthetic arm (clearance
//!   ≥ 0.05 excluded from the DP). Target ≤ 0.5 s.
//!
//! * `isotropy_batch/helix100_{threads1,all_cores}` — `robot_kin::batch::shape_isotropy` (what
//!   Python's `shape_isotropy_batch` runs), ε = 0, every row cold and independent.
//!
//! Issue 12, 2026-12-16 17:14 UTC, machine otherwise idle but its CPU ≈ 3× slower than on 12-12
//! (`benches/kinematics.rs`, same day), `OPENBLAS_NUM_THREADS=1 cargo bench --bench optimiser --
//! --warm-up-time 1 --measurement-time 3 isotropy`: line11_warm 248 µs, helix100_warm 2.06 ms,
//! line11_fast 313 µs = 28.5 µs/waypoint, helix100_fast 2.45 ms, line11_clarabel 6.87 ms;
//! isotropy_batch/helix100_threads1 2.97 ms = 29.7 µs/waypoint, **all_cores 2.02 ms = 20.2 µs**;
//! after the second stage's τ growth went from × 20 to × 100 (15–20 % fewer Newton steps,
//! `practical.rs`): line11_practical 1.28 ms (2.04 ms with × 20 at 16:40, same machine),
//! helix100_practical 11.2 ms, helix100_along 27.7 ms.
//!
//! Issue 11 (practical compliances, rate limits, arm), 2026-12-16 06:12 UTC, load ≈ 4.3 (another
//! engineer's build running; figures inflated), `OPENBLAS_NUM_THREADS=1 cargo bench --bench
//! optimiser -- --warm-up-time 1 --measurement-time 3`, criterion medians:
//! line11_warm 104 µs = **9.5 µs/waypoint**, helix100_warm 723 µs = **7.2 µs/waypoint** (target
//! ≤ 20 µs: met; the first stage is unchanged), line11_fast 125 µs, helix100_fast 1.11 ms,
//! line11_clarabel 2.45 ms; line11_practical 1.14 ms = 104 µs/waypoint, helix100_practical
//! 7.85 ms = 78 µs/waypoint, helix100_along 20.7 ms = 207 µs/waypoint (two walks + DP);
//! free_psi/helix100_grid72 212 ms, helix100_grid72_arm 184 ms (≤ 0.5 s: met). (Before the
//! second stage's tolerance change, τ × 8 to 1e-8·f: 133 µs/waypoint practical, along 29.5 ms.)
//!
//! Run briefly on the shared 2-core machine:
//! `OPENBLAS_NUM_THREADS=1 cargo bench --bench optimiser -- --warm-up-time 1 --measurement-time 3`
//! (OpenBLAS's idle worker threads otherwise spin in sched_yield and steal the second core).
//!
//! Instruction counts (repeatable on this noisy machine, unlike wall times): callgrind on this
//! binary, counting only inside `shape_isotropy_{with,from}` (normalisation, solve, certificate and
//! the result's eigen-decomposition), divided by the number of calls:
//! `valgrind --tool=callgrind --toggle-collect='*shape_isotropy_with*'
//!  --toggle-collect='*shape_isotropy_from*' target/release/deps/optimiser-… --bench
//!  --profile-time 1 'isotropy/helix100_warm$'`.
//!
//! Quiet-machine figures (2026-12-12 12:44 UTC, load ≈ 1, `OPENBLAS_NUM_THREADS=1`, criterion medians):
//! isotropy/line11_warm 93.1 µs = **8.5 µs/waypoint**, helix100_warm 706 µs = **7.1 µs/waypoint**
//! (target ≤ 20 µs: met), line11_fast (cold) 106 µs = 9.7 µs/waypoint, helix100_fast 1.03 ms,
//! line11_clarabel 2.02 ms = 184 µs/waypoint, free_psi/helix100_grid72 103 ms (≤ 0.5 s: met).
//!
//! Results, 2026-12-12, vsrehab 0.1.0, the 2-core AMD EPYC rust-pyo3 machine shared with other
//! engineers' builds (wall times inflated and noisy; criterion's ranges below are ±5–10 %).
//!
//! Before (commit 8fefb76: cold starts only, nalgebra Cholesky + inverses of S every iteration,
//! trigonometric eigenvalues for every step length, stop at a tenth of the certified gap):
//! * callgrind: 101 800 Ir per solve on the line, 100 600 on the helix (~9.7 iterations).
//! * line11_fast 301 µs (27 µs/waypoint) and helix100_fast 3.56 ms (36 µs/waypoint) at load 6–8;
//!   the same binary re-run at load 3.2–3.4 (12:22 UTC, right after the "after" run below):
//!   line11_fast 230 µs (20.9 µs/waypoint), helix100_fast 2.09 ms (20.9 µs/waypoint),
//!   line11_clarabel 2.81 ms, free_psi/helix100_grid72 243 ms (457 ms at load 6–8).
//!
//! After (warm start along the path; Cholesky factors of S kept with the iterate, S⁻¹ = L⁻ᵀL⁻¹,
//! a written-out 3×3 Cholesky; corrector step lengths from a Newton upper bound on λmax of
//! L⁻¹ΔL⁻ᵀ formed from the triangular factor, predictor step lengths from the bare bound q + 2p;
//! closed-form extremes for the start and the rank check; stop as soon as the certificate proves
//! half the certified gap; the iterate updated in place):
//! * callgrind: line11_fast 66 800 Ir/solve, line11_warm 57 600, helix100_fast 68 300,
//!   helix100_warm 48 100 (−43 % on the line, −52 % on the helix against before). Iterations
//!   (tests/shaping_warm_start.rs): the helix's 99 warm solves take 563 against 846 cold (5.7 vs
//!   8.5 per solve), the line's 10 take 69 against 84. (A written-out 6×6 Cholesky was tried: +3 %
//!   instructions against nalgebra's, dropped.)
//! * `OPENBLAS_NUM_THREADS=1 cargo bench --bench optimiser -- --warm-up-time 1 --measurement-time 3`
//!   at load 3.3–3.4 (12:21 UTC):
//!   - isotropy/line11_warm        129 µs per 11 = 11.7 µs/waypoint
//!   - isotropy/helix100_warm      956 µs per 100 = 9.6 µs/waypoint
//!   - isotropy/line11_fast        151 µs = 13.7 µs/waypoint
//!   - isotropy/helix100_fast      1.27 ms = 12.7 µs/waypoint
//!   - isotropy/line11_clarabel    2.98 ms = 271 µs/waypoint (≈ 23× the warm fast solver)
//!   - free_psi/helix100_grid72    132 ms (7 300 certified isotropy solves, warm-started along
//!     the ψ grid and the path, + DP + refinement), target 0.5 s

use criterion::{criterion_group, criterion_main, Criterion};
use robot_kin::nalgebra::Matrix3x4;
use robot_kin::shaping::{
    shape_isotropy_along, shape_isotropy_from, shape_isotropy_practical, shape_isotropy_with,
    shape_path, shape_path_with, Bounds, Elbow, IsotropySolver, Objective, RedundancyOptions,
    Start, DEFAULT_EPSILON,
};
use robot_kin::{batch, paper_helix, paper_line, HumanArm, PinvOptions, Robot, Space};
use std::hint::black_box;

fn jacobians_line(robot: &Robot) -> Vec<Matrix3x4<f64>> {
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points).unwrap_or_default();
    z0.iter()
        .filter_map(|t| robot.jacobian(&t.theta, Space::Input).ok())
        .collect()
}

fn jacobians_helix(robot: &Robot) -> Vec<Matrix3x4<f64>> {
    let Ok(path) = paper_helix(100) else {
        return Vec::new();
    };
    let Ok(z0) = robot.ik_z0_path(&path.points[..1]) else {
        return Vec::new();
    };
    let Ok(pinv) = robot.ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default()) else {
        return Vec::new();
    };
    pinv.theta
        .iter()
        .filter_map(|t| robot.jacobian(t, Space::Input).ok())
        .collect()
}

fn isotropy(c: &mut Criterion) {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let line = jacobians_line(&robot);
    let helix = jacobians_helix(&robot);
    assert_eq!(line.len(), 11);
    assert_eq!(helix.len(), 100);
    let mut g = c.benchmark_group("isotropy");
    let run = |js: &[Matrix3x4<f64>], solver| {
        let mut certified = 0;
        for j in js {
            if let Ok(r) = shape_isotropy_with(black_box(j), &b, solver) {
                certified += usize::from(r.certified());
            }
        }
        certified
    };
    // Along the path: each waypoint warm-started from the previous one's c (as `shape_path` does).
    let run_warm = |js: &[Matrix3x4<f64>]| {
        let (mut certified, mut warm) = (0, 0);
        let mut prev = None;
        for j in js {
            let r = match prev {
                Some(c) => shape_isotropy_from(black_box(j), &b, &c),
                None => shape_isotropy_with(black_box(j), &b, IsotropySolver::Auto),
            };
            if let Ok(r) = r {
                certified += usize::from(r.certified());
                warm += usize::from(r.start == Start::Warm);
                prev = Some(r.c);
            }
        }
        (certified, warm)
    };
    assert_eq!(
        run(&line, IsotropySolver::Fast),
        11,
        "every fast solve certified"
    );
    assert_eq!(run_warm(&line), (11, 10), "every warm solve certified");
    assert_eq!(run_warm(&helix), (100, 99), "every warm solve certified");
    g.bench_function("line11_warm", |bch| bch.iter(|| run_warm(&line)));
    g.bench_function("helix100_warm", |bch| bch.iter(|| run_warm(&helix)));
    g.bench_function("line11_fast", |bch| {
        bch.iter(|| run(&line, IsotropySolver::Fast))
    });
    g.bench_function("helix100_fast", |bch| {
        bch.iter(|| run(&helix, IsotropySolver::Fast))
    });
    g.bench_function("line11_clarabel", |bch| {
        bch.iter(|| run(&line, IsotropySolver::Clarabel))
    });
    // The practical second stage: greedy (each waypoint nearest the previous) and along the path
    // (forward + backward walks + DP on the segments between them).
    let run_practical = |js: &[Matrix3x4<f64>]| {
        let mut certified = 0;
        let mut prev = None;
        for j in js {
            if let Ok(r) =
                shape_isotropy_practical(black_box(j), &b, DEFAULT_EPSILON, prev.as_ref())
            {
                certified += usize::from(r.certified());
                prev = Some(r.c);
            }
        }
        certified
    };
    assert_eq!(run_practical(&line), 11, "every practical solve certified");
    g.bench_function("line11_practical", |bch| bch.iter(|| run_practical(&line)));
    g.bench_function("helix100_practical", |bch| {
        bch.iter(|| run_practical(&helix))
    });
    g.bench_function("helix100_along", |bch| {
        bch.iter(|| shape_isotropy_along(black_box(&helix), &b, DEFAULT_EPSILON).map(|r| r.len()))
    });
    g.finish();

    // `robot_kin::batch::shape_isotropy` (what Python's shape_isotropy_batch runs): every row
    // cold and independent, on one thread and on all cores.
    let mut g = c.benchmark_group("isotropy_batch");
    for (name, threads) in [("threads1", Some(1)), ("all_cores", None)] {
        g.bench_function(format!("helix100_{name}"), |bch| {
            bch.iter(|| batch::shape_isotropy(black_box(&helix), &b, 0.0, threads).map(|r| r.len()))
        });
    }
    g.finish();
}

fn free_psi(c: &mut Criterion) {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let Ok(helix) = paper_helix(100) else { return };
    let opts = RedundancyOptions::default();
    let mut g = c.benchmark_group("free_psi");
    g.sample_size(10);
    g.bench_function("helix100_grid72", |bch| {
        bch.iter(|| {
            shape_path(
                &robot,
                black_box(&helix),
                Objective::Isotropy,
                Elbow::Free,
                &b,
                &opts,
            )
            .map(|r| r.total_cost)
        })
    });
    let arm = HumanArm::synthetic();
    g.bench_function("helix100_grid72_arm", |bch| {
        bch.iter(|| {
            shape_path_with(
                &robot,
                black_box(&helix),
                Objective::Isotropy,
                Elbow::Free,
                &b,
                &opts,
                Some(&arm),
            )
            .map(|r| r.total_cost)
        })
    });
    g.finish();
}

criterion_group!(benches, isotropy, free_psi);
criterion_main!(benches);
