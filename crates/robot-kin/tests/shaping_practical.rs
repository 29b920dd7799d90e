//! Practical, certified isotropy (the second stage): never above (1 + ε)·κ*, never above (1 + ε)
//! times the proven bound, and along the paper's line and helix the compliances of neighbouring
//! waypoints stay within half a decade (|Δ log10 c| ≤ 0.5) where the first stage jumps 100×.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use robot_kin::nalgebra::{Matrix3x4, Vector4};
use robot_kin::shaping::{
    shape_isotropy, shape_isotropy_along, shape_isotropy_practical, Bounds, IsotropyResult,
    Selection, ShapingError, DEFAULT_EPSILON,
};
use robot_kin::{paper_helix, paper_line, PinvOptions, Robot, Space};

fn line_jacobians(robot: &Robot) -> Vec<Matrix3x4<f64>> {
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points).unwrap();
    z0.iter()
        .map(|t| robot.jacobian(&t.theta, Space::Input).unwrap())
        .collect()
}

fn helix_jacobians(robot: &Robot, n: usize) -> Vec<Matrix3x4<f64>> {
    let path = paper_helix(n).unwrap();
    let z0 = robot.ik_z0_path(&path.points[..1]).unwrap();
    let pinv = robot
        .ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default())
        .unwrap();
    pinv.theta
        .iter()
        .map(|t| robot.jacobian(t, Space::Input).unwrap())
        .collect()
}

fn max_dlog10(a: &Vector4<f64>, b: &Vector4<f64>) -> f64 {
    (0..4)
        .map(|i| (a[i].log10() - b[i].log10()).abs())
        .fold(0.0, f64::max)
}

/// Shapes a path practically (each waypoint from the previous one's c); returns the results and the
/// largest |Δ log10 c| between neighbours, for the practical and the first-stage choice.
fn walk(js: &[Matrix3x4<f64>], b: &Bounds, eps: f64) -> (Vec<IsotropyResult>, f64, f64) {
    let mut out: Vec<IsotropyResult> = Vec::new();
    let (mut jump, mut jump_first) = (0.0_f64, 0.0_f64);
    let mut prev_first: Option<Vector4<f64>> = None;
    for (k, j) in js.iter().enumerate() {
        let r = shape_isotropy_practical(j, b, eps, out.last().map(|p| &p.c)).unwrap();
        let first = shape_isotropy(j, b).unwrap();
        assert!(r.certified(), "waypoint {k}: {r:?}");
        assert!(
            r.kappa <= (1.0 + eps) * r.kappa_star,
            "waypoint {k}: κ {} above (1+ε)κ* {}",
            r.kappa,
            (1.0 + eps) * r.kappa_star
        );
        assert!(r.kappa <= (1.0 + eps) * r.certificate.bound);
        assert!((r.kappa_star - first.kappa).abs() <= 2e-7 * first.kappa);
        assert_eq!(r.epsilon, eps);
        let want = if k == 0 {
            Selection::MostCentral
        } else {
            Selection::NearestPrevious
        };
        assert_eq!(r.selection, want, "waypoint {k}");
        assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
        if let Some(p) = out.last() {
            jump = jump.max(max_dlog10(&p.c, &r.c));
        }
        if let Some(p) = prev_first {
            jump_first = jump_first.max(max_dlog10(&p, &first.c));
        }
        prev_first = Some(first.c);
        out.push(r);
    }
    (out, jump, jump_first)
}

#[test]
fn line_and_helix_compliances_stay_within_half_a_decade() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    for (name, js) in [
        ("line", line_jacobians(&robot)),
        ("helix", helix_jacobians(&robot, 100)),
    ] {
        // The greedy walk: certified and ε-optimal everywhere (checked in `walk`); smooth on the
        // line, but forced into one jump on the helix where the optimum changes region.
        let (rs, jump, jump_first) = walk(&js, &b, DEFAULT_EPSILON);
        let along = shape_isotropy_along(&js, &b, DEFAULT_EPSILON).unwrap();
        let mut smooth = 0.0_f64;
        for (k, r) in along.iter().enumerate() {
            assert!(r.certified(), "{name} {k}: {r:?}");
            assert!(r.kappa <= (1.0 + DEFAULT_EPSILON) * r.kappa_star);
            assert!(r.kappa <= (1.0 + DEFAULT_EPSILON) * r.certificate.bound);
            assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
            if k > 0 {
                smooth = smooth.max(max_dlog10(&along[k - 1].c, &r.c));
            }
        }
        println!(
            "{name}: max |Δlog10 c| along {smooth:.3}, greedy {jump:.3}, first stage {jump_first:.3}; max κ/κ* − 1 = {:.2e}",
            along.iter().map(|r| r.kappa / r.kappa_star - 1.0).fold(0.0, f64::max)
        );
        assert_eq!(rs.len(), along.len());
        assert!(smooth <= 0.5, "{name}: {smooth}");
        assert!(
            jump_first > 0.9,
            "{name}: the first stage's c jumps (the defect this fixes)"
        );
    }
}

#[test]
fn first_waypoint_is_the_most_central() {
    // The most central ε-optimal c is at least as central (in log distance to √(c_min c_max)) as
    // the first stage's, and strictly inside the box.
    let robot = Robot::paper();
    let b = Bounds::paper();
    let mid = (b.c_min() * b.c_max()).sqrt().ln();
    let spread = |c: &Vector4<f64>| c.iter().map(|v| (v.ln() - mid).powi(2)).sum::<f64>();
    for j in line_jacobians(&robot) {
        let r = shape_isotropy_practical(&j, &b, 0.01, None).unwrap();
        let first = shape_isotropy(&j, &b).unwrap();
        assert!(spread(&r.c) <= spread(&first.c) + 1e-9);
        assert!(r.c.iter().all(|&c| c > b.c_min() && c < b.c_max()));
    }
}

#[test]
fn epsilon_zero_is_the_first_stage_and_bad_epsilon_is_an_error() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let j = line_jacobians(&robot)[3];
    let r = shape_isotropy_practical(&j, &b, 0.0, None).unwrap();
    let first = shape_isotropy(&j, &b).unwrap();
    assert_eq!(r.selection, Selection::AnyOptimal);
    assert_eq!(r.c, first.c);
    for eps in [-0.1, f64::NAN, f64::INFINITY, 11.0] {
        assert!(matches!(
            shape_isotropy_practical(&j, &b, eps, None),
            Err(ShapingError::InvalidOption {
                name: "epsilon",
                ..
            })
        ));
    }
    // A useless previous c is ignored (most central), not an error.
    let bad = Vector4::new(f64::NAN, 1.0, 1.0, 1.0);
    let r = shape_isotropy_practical(&j, &b, 0.01, Some(&bad)).unwrap();
    assert_eq!(r.selection, Selection::MostCentral);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// The second stage never reports a κ above (1 + ε)κ*, for random Jacobians, boxes, ε and
    /// previous points.
    #[test]
    fn never_above_one_plus_epsilon_times_kappa_star(
        e in prop::array::uniform12(-1.0..1.0f64),
        log_rho in 0.0..4.0f64,
        eps in 0.0..0.2f64,
        prev in prop::array::uniform4(-3.0..3.0f64),
        with_prev in any::<bool>(),
    ) {
        let j = Matrix3x4::from_row_slice(&e);
        let b = Bounds::new(0.01, 0.01 * 10f64.powf(log_rho)).unwrap();
        let p = Vector4::from_iterator(prev.iter().map(|v| 10f64.powf(*v)));
        match shape_isotropy_practical(&j, &b, eps, with_prev.then_some(&p)) {
            Ok(r) => {
                prop_assert!(r.kappa <= (1.0 + eps) * r.kappa_star * (1.0 + 1e-12), "{r:?}");
                if r.certified() && eps > 0.0 {
                    prop_assert!(r.kappa <= (1.0 + eps) * r.certificate.bound);
                }
                prop_assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
            }
            Err(ShapingError::RankDeficient { .. }) => {}
            Err(other) => prop_assert!(false, "{other}"),
        }
    }
}
