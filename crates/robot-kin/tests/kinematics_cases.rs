//! Example-based tests: the paper's cases, the error contract, and the geometry helpers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use robot_kin::nalgebra::{Vector3, Vector4};
use robot_kin::*;

#[test]
fn transform_translation_is_fk_and_rotation_is_orthonormal() {
    let robot = Robot::new(1.2, 0.8).unwrap();
    let theta = Vector4::new(0.3, -0.7, 1.1, 0.4);
    let t = robot.transform(&theta).unwrap();
    let p = robot.fk(&theta).unwrap();
    assert!((t.fixed_view::<3, 1>(0, 3) - p).norm() < 1e-15);
    let r = t.fixed_view::<3, 3>(0, 0).into_owned();
    assert!((r.transpose() * r - robot_kin::nalgebra::Matrix3::identity()).norm() < 1e-14);
    assert!((r.determinant() - 1.0).abs() < 1e-14);
    // Eq. (2), entry t14 as printed: −L1 s1 c2 + L2 (c1 c3 c4 − s1 c2 s3 c4 − s1 s2 s4).
    let (s1, c1) = theta.x.sin_cos();
    let (s2, c2) = theta.y.sin_cos();
    let (s3, c3) = theta.z.sin_cos();
    let (s4, c4) = theta.w.sin_cos();
    let t14 = -1.2 * s1 * c2 + 0.8 * (c1 * c3 * c4 - s1 * c2 * s3 * c4 - s1 * s2 * s4);
    assert!((t[(0, 3)] - t14).abs() < 1e-15);
    // The forearm axis is the first column of T (Sx(L2) translates along it).
    assert!((t.fixed_view::<3, 1>(0, 0) * 0.8 + robot.elbow(&theta).unwrap() - p).norm() < 1e-14);
}

#[test]
fn elbow_circle_matches_eqs_7_to_10() {
    let robot = Robot::paper();
    let p = Vector3::new(0.2, 0.2, 0.2);
    let c = robot.elbow_circle(&p).unwrap();
    let d = p.norm();
    let cos_a = (1.0 + d * d - 1.0) / (2.0 * d);
    assert!((c.radius - (1.0 - cos_a * cos_a).sqrt()).abs() < 1e-15);
    assert!((c.center - p * ((1.0 + d * d - 1.0) / (2.0 * d * d))).norm() < 1e-15);
    // ψ = 0 is the highest elbow, and every ψ satisfies eqs. (5) and (6).
    let top = c.point(0.0).z;
    for k in 0..36 {
        let e = c.point(k as f64 * 0.1745);
        assert!(e.z <= top + 1e-15);
        assert!(((e - c.center).norm() - c.radius).abs() < 1e-14);
        assert!(c.center.dot(&(e - c.center)).abs() < 1e-14);
    }
    // ψ turns right-handed about OP.
    assert!((c.axis.cross(&c.u) - c.v).norm() < 1e-15);
    // OP ∥ z: ψ = 0 is along +x.
    let cz = robot.elbow_circle(&Vector3::new(0.0, 0.0, 1.0)).unwrap();
    assert!((cz.point(0.0) - cz.center).normalize().x > 1.0 - 1e-12);
}

#[test]
fn unreachable_targets_are_typed_errors_naming_the_distance() {
    let robot = Robot::new(1.0, 0.5).unwrap();
    match robot.ik(&Vector3::new(2.0, 0.0, 0.0), 0.0, IkBranch::PRIMARY) {
        Err(KinError::Unreachable { distance, min, max }) => {
            assert_eq!(distance, 2.0);
            assert_eq!((min, max), (0.5, 1.5));
        }
        other => panic!("expected Unreachable, got {other:?}"),
    }
    assert!(matches!(
        robot.ik(&Vector3::new(0.1, 0.0, 0.0), 0.0, IkBranch::PRIMARY),
        Err(KinError::Unreachable { .. })
    ));
    assert!(matches!(
        Robot::new(0.0, 1.0),
        Err(KinError::NonPositiveLength { name: "l1", .. })
    ));
    assert!(matches!(
        Robot::new(1.0, f64::NAN),
        Err(KinError::NonFinite { what: "l2", .. })
    ));
    assert!(matches!(
        Robot::paper().fk(&Vector4::new(0.0, f64::INFINITY, 0.0, 0.0)),
        Err(KinError::NonFinite { index: 1, .. })
    ));
    assert!(matches!(
        Robot::paper().elbow_circle(&Vector3::zeros()),
        Err(KinError::Singular { .. })
    ));
}

#[test]
fn fixing_an_elbow_coordinate_gives_both_roots_or_a_typed_error() {
    let robot = Robot::paper();
    let p = Vector3::new(0.4, 0.3, 0.5);
    for root in [Sign::Positive, Sign::Negative] {
        let (theta, _) = robot
            .ik_elbow_coordinate(&p, 2, 0.0, root, IkBranch::PRIMARY)
            .unwrap();
        assert!(robot.elbow(&theta).unwrap().z.abs() < 1e-12);
        assert!((robot.fk(&theta).unwrap() - p).norm() < 1e-12);
    }
    let (a, _) = robot
        .ik_elbow_coordinate(&p, 0, 0.1, Sign::Positive, IkBranch::PRIMARY)
        .unwrap();
    let (b, _) = robot
        .ik_elbow_coordinate(&p, 0, 0.1, Sign::Negative, IkBranch::PRIMARY)
        .unwrap();
    assert!(
        (robot.elbow(&a).unwrap() - robot.elbow(&b).unwrap()).norm() > 1e-3,
        "two distinct elbows"
    );
    match robot.ik_elbow_coordinate(&p, 2, 5.0, Sign::Positive, IkBranch::PRIMARY) {
        Err(KinError::NoElbowRoot {
            axis: 'z',
            value,
            min,
            max,
        }) => {
            assert_eq!(value, 5.0);
            assert!(min < max && max < 5.0);
        }
        other => panic!("expected NoElbowRoot, got {other:?}"),
    }
}

#[test]
fn explicit_elbow_off_the_circle_is_rejected() {
    let robot = Robot::paper();
    let p = Vector3::new(0.5, 0.5, 0.5);
    assert!(matches!(
        robot.ik_elbow(&p, &Vector3::new(1.0, 1.0, 0.0), IkBranch::PRIMARY),
        Err(KinError::ElbowOffCircle { .. })
    ));
}

#[test]
fn z0_path_keeps_the_elbow_in_the_plane_along_the_paper_line() {
    let robot = Robot::paper();
    let path = paper_line();
    let track = robot.ik_z0_path(&path.points).unwrap();
    assert_eq!(track.len(), 11);
    for (t, p) in track.iter().zip(&path.points) {
        assert!(t.elbow.z.abs() < 1e-12);
        assert!((robot.fk(&t.theta).unwrap() - p).norm() < 1e-12);
        // Eq. (14): θ2 = asin(P1z/L1) = 0 with the elbow in z = 0.
        assert!(t.theta.y.abs() < 1e-12);
    }
    // The elbow moves continuously (no root switch).
    for w in track.windows(2) {
        assert!((w[1].elbow - w[0].elbow).norm() < 0.2);
    }
}

#[test]
fn pinv_path_tracks_without_drift_and_moves_less_in_joint_space() {
    let robot = Robot::paper();
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points).unwrap();
    let pinv = robot
        .ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default())
        .unwrap();
    assert_eq!(pinv.status, TrackStatus::Converged);
    assert!(pinv.max_error < 1e-12);
    for (t, p) in pinv.theta.iter().zip(&path.points) {
        assert!((robot.fk(t).unwrap() - p).norm() < 1e-12);
    }
    // The paper's observation (Fig. 13 vs 12): the pseudoinverse path has less joint motion.
    let travel = |ts: &[Vector4<f64>]| ts.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>();
    let z0_theta: Vec<_> = z0.iter().map(|t| t.theta).collect();
    assert!(
        travel(&pinv.theta) < travel(&z0_theta),
        "pinv {} vs z0 {}",
        travel(&pinv.theta),
        travel(&z0_theta)
    );
}

#[test]
fn pinv_refuses_bad_input_before_iterating() {
    let robot = Robot::paper();
    let t0 = Vector4::new(0.1, 0.2, 0.3, 0.4);
    let bad = [Vector3::new(0.3, 0.3, 0.3), Vector3::new(3.0, 0.0, 0.0)];
    assert!(matches!(
        robot.ik_pinv_path(&bad, &t0, &PinvOptions::default()),
        Err(KinError::Unreachable { .. })
    ));
    assert!(matches!(
        robot.ik_pinv_path(&[], &t0, &PinvOptions::default()),
        Err(KinError::InvalidArgument { .. })
    ));
    let opts = PinvOptions {
        max_step: 0.0,
        ..PinvOptions::default()
    };
    assert!(matches!(
        robot.ik_pinv_path(&bad[..1], &t0, &opts),
        Err(KinError::InvalidArgument {
            name: "max_step",
            ..
        })
    ));
}

#[test]
fn singular_pseudoinverse_is_an_error() {
    // Stretched straight up: θ = 0 puts both links along +y — rank drops.
    let robot = Robot::paper();
    let j = robot
        .jacobian(
            &Vector4::new(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0),
            Space::Joint,
        )
        .unwrap();
    assert!(condition_number(&j) > 1e10);
    assert!(matches!(pseudoinverse(&j), Err(KinError::Singular { .. })));
    assert!(matches!(
        null_space(&robot_kin::nalgebra::Matrix3x4::zeros()),
        Err(KinError::Singular { .. })
    ));
}

#[test]
fn psi_of_inverts_ik() {
    let robot = Robot::new(0.9, 1.1).unwrap();
    let p = Vector3::new(-0.3, 0.8, 0.4);
    for k in -6..=6 {
        let psi = k as f64 * 0.5;
        let theta = robot.ik(&p, psi, IkBranch::PRIMARY).unwrap();
        let back = robot.psi_of(&theta).unwrap();
        let d = (back - psi + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(d.abs() < 1e-10, "ψ {psi} → {back}");
    }
}

#[test]
fn ellipsoid_misalignment_and_aspect_ratio() {
    let cg = robot_kin::nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 4.5));
    let e = ComplianceEllipsoid::new(&cg).unwrap();
    assert!((e.aspect_ratio() - 4.5).abs() < 1e-14);
    assert!(e.misalignment(&Vector3::z()).unwrap() < 1e-14);
    assert!(e.misalignment(&Vector3::y()).unwrap() < 1e-14);
    assert!((e.misalignment(&Vector3::x()).unwrap() - std::f64::consts::FRAC_PI_2).abs() < 1e-14);
    assert!(
        (e.angle_to(0, &Vector3::new(1.0, 1.0, 0.0)).unwrap() - std::f64::consts::FRAC_PI_4).abs()
            < 1e-14
    );
    assert!(matches!(
        e.misalignment(&Vector3::zeros()),
        Err(KinError::InvalidArgument { .. })
    ));
}

#[test]
fn loaded_compliance_reduces_to_eq_23_without_load_and_changes_with_it() {
    let robot = Robot::paper();
    let theta = Vector4::new(0.2, 0.3, -0.4, 0.5);
    let c = Vector4::new(0.5, 1.0, 2.0, 0.1);
    let free = robot.compliance(&theta, &c, Space::Input).unwrap();
    let zero = robot
        .loaded_compliance(&theta, &c, &Vector3::zeros(), Space::Input)
        .unwrap();
    assert!((free - zero).norm() < 1e-12);
    let loaded = robot
        .loaded_compliance(&theta, &c, &Vector3::new(0.0, 0.0, -0.3), Space::Input)
        .unwrap();
    assert!((loaded - free).norm() > 1e-4);
    assert!(matches!(
        robot.loaded_compliance(&theta, &c, &Vector3::new(0.0, 0.0, -1e6), Space::Input),
        Err(KinError::Singular { .. })
    ));
}

#[test]
fn clearance_finds_the_closest_pair() {
    let robot = Robot::paper();
    // θ = 0: upper link along +y to (0,1,0), forearm along +x to (1,1,0).
    let theta = Vector4::zeros();
    let arm = [
        Vector3::new(0.5, 1.0, 0.3),
        Vector3::new(0.5, 1.0, 1.0),
        Vector3::new(0.5, 0.0, 1.0),
    ];
    let c = robot.clearance(&theta, &arm).unwrap();
    assert!((c.distance - 0.3).abs() < 1e-14);
    assert_eq!((c.robot_link, c.arm_segment), (1, 0));
    assert!((c.on_robot - Vector3::new(0.5, 1.0, 0.0)).norm() < 1e-14);
    // Brute force over sampled points agrees.
    let mut best = f64::INFINITY;
    for i in 0..=200 {
        for k in 0..=200 {
            let s = i as f64 / 200.0;
            let t = k as f64 / 200.0;
            let a = if s < 0.5 {
                Vector3::new(0.0, 2.0 * s, 0.0)
            } else {
                Vector3::new(2.0 * s - 1.0, 1.0, 0.0)
            };
            let b = if t < 0.5 {
                arm[0] + (arm[1] - arm[0]) * (2.0 * t)
            } else {
                arm[1] + (arm[2] - arm[1]) * (2.0 * t - 1.0)
            };
            best = best.min((a - b).norm());
        }
    }
    assert!(c.distance <= best + 1e-12);
    assert!(best - c.distance < 0.01);
}

#[test]
fn trajectories_have_unit_tangents_and_min_jerk_boundary_conditions() {
    let h = paper_helix(100).unwrap();
    assert_eq!(h.len(), 100);
    for (i, t) in h.tangents.iter().enumerate() {
        assert!((t.norm() - 1.0).abs() < 1e-14);
        if i > 0 && i + 1 < h.len() {
            let fd = (h.points[i + 1] - h.points[i - 1]).normalize();
            assert!((fd - t).norm() < 1e-2);
        }
    }
    let l = line(&Vector3::zeros(), &Vector3::new(1.0, 0.0, 0.0), 5).unwrap();
    assert!((l.points[2] - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    assert!(line(&Vector3::zeros(), &Vector3::zeros(), 5).is_err());
    assert!(line(&Vector3::zeros(), &Vector3::x(), 1).is_err());
    let poly = polyline(
        &[Vector3::zeros(), Vector3::x(), Vector3::new(1.0, 1.0, 0.0)],
        5,
    )
    .unwrap();
    assert!((poly.points[2] - Vector3::x()).norm() < 1e-15);
    assert!((poly.tangents[4] - Vector3::y()).norm() < 1e-15);
    assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
    let (s, v, a) = min_jerk(1.0);
    assert!((s - 1.0).abs() < 1e-15 && v.abs() < 1e-15 && a.abs() < 1e-12);
    let (s, v, _) = min_jerk(0.5);
    assert!((s - 0.5).abs() < 1e-15 && (v - 1.875).abs() < 1e-12);
    let path = robot_kin::paper_line();
    assert!(robot_kin::min_jerk_samples(&path, 0.0, 5).is_err());
    assert!(robot_kin::min_jerk_samples(&path, f64::NAN, 5).is_err());
}

#[test]
fn synthetic_arm_has_its_segment_lengths_and_the_lowest_elbow() {
    let s = Vector3::new(0.2, 0.9, 0.9);
    let hand = Vector3::new(0.5, 0.5, 0.5);
    let [sh, el, wr] = arm_with_lowest_elbow(&s, 0.6, 0.55, &hand).unwrap();
    assert_eq!((sh, wr), (s, hand));
    assert!(((el - sh).norm() - 0.6).abs() < 1e-12);
    assert!(((wr - el).norm() - 0.55).abs() < 1e-12);
    // No other elbow on the circle is lower.
    let circle = Robot::new(0.6, 0.55)
        .unwrap()
        .elbow_circle(&(hand - s))
        .unwrap();
    for k in 0..72 {
        assert!((s + circle.point(k as f64 * 0.0873)).z >= el.z - 1e-12);
    }
    assert!(matches!(
        arm_with_lowest_elbow(&s, 0.1, 0.1, &hand),
        Err(KinError::Unreachable { .. })
    ));
}

#[test]
fn clearance_beyond_contact_ignores_the_handle_but_sees_the_links() {
    let robot = Robot::paper();
    let theta = Vector4::zeros(); // O → (0,1,0) → (1,1,0)
    let p = robot.fk(&theta).unwrap();
    // An arm whose wrist is at the end effector and whose elbow is 0.4 above the robot's elbow.
    let arm = [Vector3::new(0.0, 1.0, 1.0), Vector3::new(0.0, 1.0, 0.4), p];
    assert!(
        robot.clearance(&theta, &arm).unwrap().distance < 1e-15,
        "touches at the hand"
    );
    let c = robot
        .clearance_beyond_contact(&theta, &arm, 0.2)
        .unwrap()
        .unwrap();
    assert!(
        c.distance > 0.05,
        "the arms converge only towards the handle: {c:?}"
    );
    // The closest pair is outside the contact ball.
    assert!((c.on_robot - p).norm() >= 0.2 - 1e-12 && (c.on_arm - p).norm() >= 0.2 - 1e-12);
    // Brute force over the clipped geometry agrees.
    let mut best = f64::INFINITY;
    let segs = [(arm[0], arm[1]), (arm[1], arm[2])];
    for i in 0..=400 {
        let s = i as f64 / 400.0;
        let a = if s < 0.5 {
            Vector3::new(0.0, 2.0 * s, 0.0)
        } else {
            Vector3::new(2.0 * s - 1.0, 1.0, 0.0)
        };
        if (a - p).norm() < 0.2 {
            continue;
        }
        for (q0, q1) in segs {
            for k in 0..=400 {
                let b = q0 + (q1 - q0) * (k as f64 / 400.0);
                if (b - p).norm() < 0.2 {
                    continue;
                }
                best = best.min((a - b).norm());
            }
        }
    }
    assert!(
        c.distance <= best + 1e-9 && best - c.distance < 0.01,
        "{} vs {best}",
        c.distance
    );
    assert!(robot.clearance_beyond_contact(&theta, &arm, -1.0).is_err());
    assert!(robot
        .clearance_beyond_contact(&theta, &arm, 10.0)
        .unwrap()
        .is_none());
}

#[test]
fn absurd_sizes_are_errors_not_allocation_aborts() {
    let (a, b) = (Vector3::zeros(), Vector3::new(1.0, 1.0, 1.0));
    assert!(matches!(
        line(&a, &b, 1 << 40),
        Err(KinError::InvalidArgument { name: "n", .. })
    ));
    assert!(matches!(
        helix(&a, 0.2, 0.1, 1.0, usize::MAX),
        Err(KinError::InvalidArgument { name: "n", .. })
    ));
    assert!(matches!(
        polyline(&[a, b], MAX_WAYPOINTS + 1),
        Err(KinError::InvalidArgument { name: "n", .. })
    ));
    let robot = Robot::paper();
    let pts = [Vector3::new(0.3, 0.3, 0.3), Vector3::new(0.6, 0.3, 0.3)];
    let t0 = robot.ik(&pts[0], 0.0, IkBranch::PRIMARY).unwrap();
    let opts = PinvOptions {
        max_step: 1e-300,
        ..PinvOptions::default()
    };
    assert!(matches!(
        robot.ik_pinv_path(&pts, &t0, &opts),
        Err(KinError::InvalidArgument {
            name: "max_step",
            ..
        })
    ));
}
