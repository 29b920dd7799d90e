//! Redundancy (§8–9, Nelson et al. 2020): the elbow angle ψ optimised with c is never worse than
//! the fixed (z = 0) elbow.

use robot_kin::nalgebra::Vector3;
use robot_kin::shaping::{
    shape_path, shape_path_with, shape_waypoint, Bounds, Elbow, Objective, RedundancyOptions,
    ShapingError,
};
use robot_kin::{paper_helix, paper_line, HumanArm, Path, Robot};

#[test]
fn free_psi_is_never_worse_than_the_fixed_elbow() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let opts = RedundancyOptions {
        grid: 36,
        ..RedundancyOptions::default()
    };
    let line = paper_line();
    let z0 = shape_path(&robot, &line, Objective::Isotropy, Elbow::Z0, &b, &opts).unwrap();
    let free = shape_path(&robot, &line, Objective::Isotropy, Elbow::Free, &b, &opts).unwrap();
    assert!(free.total_cost <= z0.total_cost + 1e-12);
    assert!((free.reference_cost - z0.total_cost).abs() < 1e-12);
    assert!(free.waypoints.iter().all(|w| w.certified));
    // Without smoothness, every waypoint on its own is no worse than the z = 0 elbow.
    let per = RedundancyOptions {
        psi_weight: 0.0,
        c_weight: 0.0,
        ..opts
    };
    let free = shape_path(&robot, &line, Objective::Isotropy, Elbow::Free, &b, &per).unwrap();
    // (In the certified optimum κ*: the reported κ is the practical choice within (1 + ε) of it.)
    for (f, r) in free.waypoints.iter().zip(&z0.waypoints) {
        assert!(
            f.kappa_star <= r.kappa_star * (1.0 + 1e-9),
            "{} > {}",
            f.kappa_star,
            r.kappa_star
        );
        assert!(f.kappa <= f.kappa_star * (1.0 + opts.epsilon));
    }
}

#[test]
fn free_psi_keeps_its_rates_and_the_arm_clearance() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let opts = RedundancyOptions::default();
    let arm = HumanArm::synthetic();
    for path in [paper_line(), paper_helix(40).unwrap()] {
        let free = shape_path_with(
            &robot,
            &path,
            Objective::Isotropy,
            Elbow::Free,
            &b,
            &opts,
            Some(&arm),
        )
        .unwrap();
        assert!(free.constraints_met);
        assert!(
            free.max_psi_step() <= opts.psi_rate + 1e-12,
            "{}",
            free.max_psi_step()
        );
        assert!(free.max_joint_step() <= opts.joint_rate + 1e-12);
        assert!(free.waypoints.iter().all(|w| w.clearance >= opts.clearance));
        assert!(free.min_clearance() >= opts.clearance);
        assert!(
            free.max_log10_c_step() <= 0.5,
            "{}",
            free.max_log10_c_step()
        );
        for w in &free.waypoints {
            assert!(w.certified && w.kappa <= (1.0 + opts.epsilon) * w.kappa_star);
        }
        // The fixed elbow only reports its clearance.
        let z0 = shape_path_with(
            &robot,
            &path,
            Objective::Isotropy,
            Elbow::Z0,
            &b,
            &opts,
            Some(&arm),
        )
        .unwrap();
        assert!(z0.waypoints.iter().all(|w| w.clearance.is_finite()));
    }
    // Without an arm the clearance is NaN; a tight margin nobody can meet keeps the fixed elbow and
    // says so.
    let line = paper_line();
    let free = shape_path(&robot, &line, Objective::Isotropy, Elbow::Free, &b, &opts).unwrap();
    assert!(free.min_clearance().is_nan() && free.constraints_met);
    let impossible = RedundancyOptions {
        clearance: 10.0,
        ..opts
    };
    let r = shape_path_with(
        &robot,
        &line,
        Objective::Isotropy,
        Elbow::Free,
        &b,
        &impossible,
        Some(&arm),
    )
    .unwrap();
    assert!(!r.constraints_met);
    let psi = |w: &[robot_kin::shaping::WaypointShape]| w.iter().map(|s| s.psi).collect::<Vec<_>>();
    assert_eq!(psi(&r.waypoints), psi(&r.reference));
    for bad in [
        RedundancyOptions {
            psi_rate: 0.0,
            ..opts
        },
        RedundancyOptions {
            joint_rate: f64::NAN,
            ..opts
        },
        RedundancyOptions {
            clearance: -1.0,
            ..opts
        },
        RedundancyOptions {
            epsilon: -0.1,
            ..opts
        },
    ] {
        assert!(matches!(
            shape_path(&robot, &line, Objective::Isotropy, Elbow::Free, &b, &bad),
            Err(ShapingError::InvalidOption { .. })
        ));
    }
}

#[test]
fn waypoint_search_beats_its_fixed_candidate() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let p = Vector3::new(0.7, 0.7, 0.7);
    let t = Vector3::new(1.0, 1.0, 1.0);
    let fixed = robot.ik_z0_path(&[p]).unwrap()[0];
    let opts = RedundancyOptions::default();
    let w = shape_waypoint(
        &robot,
        &p,
        &t,
        Objective::Isotropy,
        &b,
        Some((fixed.theta, fixed.psi)),
        &opts,
    )
    .unwrap();
    let r = shape_path(
        &robot,
        &Path {
            points: vec![p],
            tangents: vec![t.normalize()],
        },
        Objective::Isotropy,
        Elbow::Z0,
        &b,
        &opts,
    )
    .unwrap();
    assert!(w.kappa <= r.waypoints[0].kappa * (1.0 + 1e-9));
    assert!((robot.fk(&w.theta).unwrap() - p).norm() < 1e-9);
}

#[test]
fn pinv_helix_and_bad_paths() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let opts = RedundancyOptions::default();
    let helix = paper_helix(20).unwrap();
    let r = shape_path(&robot, &helix, Objective::Isotropy, Elbow::Pinv, &b, &opts).unwrap();
    assert_eq!(r.waypoints.len(), 20);
    let far = Path {
        points: vec![Vector3::new(5.0, 0.0, 0.0)],
        tangents: vec![Vector3::x()],
    };
    assert!(matches!(
        shape_path(&robot, &far, Objective::Isotropy, Elbow::Z0, &b, &opts),
        Err(ShapingError::Kinematics { index: 0, .. })
    ));
    let empty = Path {
        points: vec![],
        tangents: vec![],
    };
    assert!(matches!(
        shape_path(&robot, &empty, Objective::Isotropy, Elbow::Free, &b, &opts),
        Err(ShapingError::InvalidOption { .. })
    ));
    let bad = RedundancyOptions { grid: 2, ..opts };
    assert!(matches!(
        shape_path(
            &robot,
            &paper_line(),
            Objective::Isotropy,
            Elbow::Free,
            &b,
            &bad
        ),
        Err(ShapingError::InvalidOption { .. })
    ));
    assert!("elbow-up".parse::<Elbow>().is_err());
    assert!(matches!(
        "corrective".parse::<Objective>(),
        Ok(Objective::Mode(_))
    ));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]

    /// Hostile waypoints and tangents give a typed error or a result, never a panic.
    #[test]
    fn hostile_paths_never_panic(
        p in proptest::collection::vec(proptest::prelude::any::<f64>(), 3),
        t in proptest::collection::vec(proptest::prelude::any::<f64>(), 3),
        psi in proptest::prelude::any::<f64>(),
    ) {
        let robot = Robot::paper();
        let b = Bounds::paper();
        let opts = RedundancyOptions { grid: 8, refine: false, ..RedundancyOptions::default() };
        let p = Vector3::new(p[0], p[1], p[2]);
        let t = Vector3::new(t[0], t[1], t[2]);
        let path = Path { points: vec![p], tangents: vec![t] };
        let _ = shape_path(&robot, &path, Objective::Isotropy, Elbow::Free, &b, &opts);
        let _ = shape_waypoint(&robot, &p, &t, Objective::Isotropy, &b, None, &opts);
        if let Ok(th) = robot.ik(&Vector3::new(0.3, 0.4, 0.5), psi.rem_euclid(6.0), robot_kin::IkBranch::PRIMARY) {
            let _ = shape_waypoint(&robot, &p, &t, Objective::Isotropy, &b, Some((th, psi)), &opts);
        }
    }
}
