//! The stiffness-shaping optimiser (robot_kin::shaping, Nelson et al. 2020 §8).
//!
//! * `isotropy/line11_fast` — certified isotropy (fixed-size HKM primal-dual + closed-form dual
//!   certificate) over the paper's 11-waypoint line, z = 0 elbow (Figs. 12, 15). Target ≤ 20 µs per
//!   waypoint.
//! * `isotropy/helix100_fast` — the same over a 100-waypoint pseudoinverse helix (Figs. 17–18).
//! * `isotropy/line11_clarabel` — Clarabel (PSD cones) on the same SDPs, for comparison.
//! * `free_psi/helix100_grid72` — the free-ψ path plan: 72-angle ψ grid × 100 waypoints, DP with
//!   smoothness, golden-section refinement. Target ≤ 0.5 s.
//!
//! Run briefly on the shared 2-core machine:
//! `OPENBLAS_NUM_THREADS=1 cargo bench --bench optimiser -- --warm-up-time 1 --measurement-time 3`
//! (OpenBLAS's idle worker threads otherwise spin in sched_yield and steal the second core).
//!
//! Results (2026-12-12, vsrehab 0.1.0, robot-kin with the HKM fast solver; the 2-core rust-pyo3
//! machine shared with three other engineers' builds, load average 6–8, so wall times are inflated
//! about 2× — Clarabel alone, ~0.2 ms per SDP on an idle machine, measured 0.37 ms here):
//! * isotropy/line11_fast       301 µs per 11 waypoints = 27 µs/waypoint wall (every solve certified,
//!   ~10 interior-point iterations). CPU time of the same solver over 20 000 random Jacobians
//!   (`perf stat -e task-clock`): 17.5 µs/solve, including the result's eigen-decomposition.
//! * isotropy/helix100_fast     3.56 ms per 100 waypoints = 36 µs/waypoint wall
//! * isotropy/line11_clarabel   4.09 ms per 11 waypoints = 372 µs/waypoint wall (≈ 14× slower)
//! * free_psi/helix100_grid72   457 ms (7 300 certified isotropy solves + DP + refinement), target 0.5 s

use criterion::{criterion_group, criterion_main, Criterion};
use robot_kin::nalgebra::Matrix3x4;
use robot_kin::shaping::{
    shape_isotropy_from, shape_isotropy_with, shape_path, Bounds, Elbow, IsotropySolver, Objective,
    RedundancyOptions, Start,
};
use robot_kin::{paper_helix, paper_line, PinvOptions, Robot, Space};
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
    g.finish();
}

criterion_group!(benches, isotropy, free_psi);
criterion_main!(benches);
