//! Warm-started isotropy along a path: every warm result is certified exactly as a cold one, agrees
//! with it, and a useless previous point falls back to a cold start instead of failing.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use robot_kin::nalgebra::{Matrix3x4, Vector4};
use robot_kin::shaping::{
    shape_isotropy, shape_isotropy_from, Bounds, IsotropyResult, Method, Start, CERTIFIED_GAP,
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

/// Warm-starts each waypoint from the previous one's c, checking it against a cold solve.
fn check_path(js: &[Matrix3x4<f64>], b: &Bounds) -> (u32, u32, usize) {
    let (mut warm_iters, mut cold_iters, mut fell_back) = (0, 0, 0);
    let mut prev: Option<IsotropyResult> = None;
    for (k, j) in js.iter().enumerate() {
        let cold = shape_isotropy(j, b).unwrap();
        let r = match prev {
            Some(p) => shape_isotropy_from(j, b, &p.c).unwrap(),
            None => cold,
        };
        assert!(r.certified(), "waypoint {k}: {r:?}");
        assert!(r.gap() <= CERTIFIED_GAP && r.certificate.bound <= r.kappa);
        assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
        let rel = (r.kappa - cold.kappa).abs() / cold.kappa;
        // Both are certified to within their gaps of the same optimum, so each κ is at least the
        // other's bound and they differ by at most the two gaps (observed: up to ~6e-9, since
        // both stop as soon as the certificate allows; see benches/optimiser.rs).
        assert!(r.kappa >= cold.certificate.bound && cold.kappa >= r.certificate.bound);
        assert!(
            rel <= r.gap() + cold.gap() + 1e-12,
            "waypoint {k}: warm {} cold {} ({rel:e})",
            r.kappa,
            cold.kappa
        );
        assert!(rel <= 2.0 * CERTIFIED_GAP);
        if prev.is_some() {
            assert_eq!(r.method, Method::FastBarrier);
            fell_back += usize::from(r.start == Start::WarmFellBack);
            warm_iters += r.iterations;
            cold_iters += cold.iterations;
        }
        prev = Some(r);
    }
    (warm_iters, cold_iters, fell_back)
}

#[test]
fn warm_started_line_equals_cold_and_is_certified() {
    let robot = Robot::paper();
    let (w, c, f) = check_path(&line_jacobians(&robot), &Bounds::paper());
    println!("line: warm {w} iterations, cold {c}, fell back {f}");
    assert!(w <= c, "warm {w} vs cold {c} iterations");
}

#[test]
fn warm_started_helix_equals_cold_and_is_certified() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let (w, c, f) = check_path(&helix_jacobians(&robot, 100), &b);
    println!("helix: warm {w} iterations, cold {c}, fell back {f}");
    assert!(w < c, "warm {w} vs cold {c} iterations");
    // Other boxes too (the plan's VSM-reachable range is narrower than the paper's).
    for b in [
        Bounds::new(0.05, 2.0).unwrap(),
        Bounds::new(1.0, 1.5).unwrap(),
    ] {
        check_path(&helix_jacobians(&robot, 40), &b);
    }
}

#[test]
fn garbage_or_far_previous_points_still_certify_or_fall_back() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let js = line_jacobians(&robot);
    let far = shape_isotropy(&js[0], &b).unwrap().c;
    let garbage = [
        Vector4::repeat(f64::NAN),
        Vector4::new(1.0, f64::INFINITY, 1.0, 1.0),
        Vector4::new(-1.0, 1.0, 1.0, 1.0),
        Vector4::zeros(),
        Vector4::new(1e-300, 1e300, 1.0, 1.0),
        Vector4::new(1e6, 1e6, 1e6, 1e6),
        Vector4::new(0.01, 10.0, 0.01, 10.0),
        far,
    ];
    for j in &js {
        let cold = shape_isotropy(j, &b).unwrap();
        for g in &garbage {
            let r = shape_isotropy_from(j, &b, g).unwrap();
            assert!(r.certified(), "from {g:?}: {r:?}");
            assert!(
                matches!(r.start, Start::Warm | Start::WarmFellBack),
                "{r:?}"
            );
            let rel = (r.kappa - cold.kappa).abs() / cold.kappa;
            assert!(rel <= 1e-7, "from {g:?}: {} vs {}", r.kappa, cold.kappa);
        }
    }
    // Unusable previous points are reported as a fall back, never an error.
    let r = shape_isotropy_from(&js[3], &b, &Vector4::repeat(f64::NAN)).unwrap();
    assert_eq!(r.start, Start::WarmFellBack);
    assert_eq!(shape_isotropy(&js[3], &b).unwrap().start, Start::Cold);
}

#[test]
fn warm_start_keeps_the_input_checks() {
    let b = Bounds::paper();
    let mut j = Matrix3x4::identity();
    j[(0, 3)] = f64::NAN;
    assert!(shape_isotropy_from(&j, &b, &Vector4::repeat(1.0)).is_err());
    let rank1 = Matrix3x4::from_fn(|r, _| if r == 0 { 1.0 } else { 0.0 });
    assert!(shape_isotropy_from(&rank1, &b, &Vector4::repeat(1.0)).is_err());
}
