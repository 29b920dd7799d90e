//! Property tests of the kinematics: FK∘IK round trips, analytic Jacobians against central finite
//! differences, θ↔ϕ, compliance symmetry and semidefiniteness, and no panic on hostile numbers.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use robot_kin::nalgebra::{Matrix3x4, Vector3, Vector4};
use robot_kin::*;

fn robot_strategy() -> impl Strategy<Value = Robot> {
    (0.3f64..2.0, 0.3f64..2.0).prop_map(|(a, b)| Robot::new(a, b).unwrap())
}

/// A reachable target well inside the shell (away from the boundary singularities).
fn target_for(robot: &Robot, dir: Vector3<f64>, frac: f64) -> Option<Vector3<f64>> {
    let (lo, hi) = robot.reach();
    let n = dir.norm();
    if n < 1e-3 {
        return None;
    }
    let d = lo + (hi - lo) * frac;
    Some(dir / n * d)
}

fn theta_strategy() -> impl Strategy<Value = Vector4<f64>> {
    prop::array::uniform4(-3.0f64..3.0).prop_map(Vector4::from)
}

/// The paper's θ-Jacobian, transcribed term by term from eq. (18).
fn eq18(robot: &Robot, t: &Vector4<f64>) -> Matrix3x4<f64> {
    let (l1, l2) = (robot.l1(), robot.l2());
    let (s1, c1) = t.x.sin_cos();
    let (s2, c2) = t.y.sin_cos();
    let (s3, c3) = t.z.sin_cos();
    let (s4, c4) = t.w.sin_cos();
    Matrix3x4::new(
        -l1 * c1 * c2 - l2 * (s1 * c3 * c4 + c1 * c2 * s3 * c4 + c1 * s2 * s4),
        l1 * s1 * s2 + l2 * (s1 * s2 * s3 * c4 - s1 * c2 * s4),
        -l2 * (c1 * s3 * c4 + s1 * c2 * c3 * c4),
        l2 * (-c1 * c3 * s4 + s1 * c2 * s3 * s4 - s1 * s2 * c4),
        -l1 * s1 * c2 + l2 * (c1 * c3 * c4 - s1 * c2 * s3 * c4 - s1 * s2 * s4),
        -l1 * c1 * s2 + l2 * (-c1 * s2 * s3 * c4 + c1 * c2 * s4),
        l2 * (-s1 * s3 * c4 + c1 * c2 * c3 * c4),
        l2 * (-s1 * c3 * s4 - c1 * c2 * s3 * s4 + c1 * s2 * c4),
        0.0,
        l1 * c2 + l2 * (c2 * s3 * c4 + s2 * s4),
        l2 * (s2 * c3 * c4),
        -l2 * (s2 * s3 * s4 + c2 * c4),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn fk_of_ik_returns_the_target(robot in robot_strategy(),
                                   dir in prop::array::uniform3(-1.0f64..1.0),
                                   frac in 0.02f64..0.98, psi in -7.0f64..7.0, b in 0u32..4) {
        let Some(p) = target_for(&robot, Vector3::from(dir), frac) else { return Ok(()) };
        let branch = IkBranch::from_index(b).unwrap();
        let theta = robot.ik(&p, psi, branch).unwrap();
        let err = (robot.fk(&theta).unwrap() - p).norm();
        prop_assert!(err < 1e-12, "FK(IK(p)) off by {err}");
        // The elbow is where ψ put it.
        let circle = robot.elbow_circle(&p).unwrap();
        prop_assert!((robot.elbow(&theta).unwrap() - circle.point(psi)).norm() < 1e-12);
    }

    #[test]
    fn ik_of_fk_recovers_a_configuration_with_the_same_elbow(robot in robot_strategy(), theta in theta_strategy()) {
        let p = robot.fk(&theta).unwrap();
        let elbow = robot.elbow(&theta).unwrap();
        if robot.elbow_circle(&p).is_err() { return Ok(()) }
        // Among the four branches one must reproduce θ (mod 2π) unless at a singularity.
        let best = (0..4).map(|b| {
            let t = robot.ik_elbow(&p, &elbow, IkBranch::from_index(b).unwrap()).unwrap();
            (t - theta).map(|d| (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).norm()
        }).fold(f64::INFINITY, f64::min);
        let (_, c2) = theta.y.sin_cos();
        let (_, c4) = theta.w.sin_cos();
        if c2.abs() > 1e-3 && c4.abs() > 1e-3 {
            prop_assert!(best < 1e-9, "no branch reproduces θ: {best}");
        }
    }

    #[test]
    fn jacobian_columns_match_central_differences(robot in robot_strategy(), theta in theta_strategy()) {
        let h = 1e-6;
        let jt = robot.jacobian(&theta, Space::Joint).unwrap();
        let jp = robot.jacobian(&theta, Space::Input).unwrap();
        // θ-space: perturb θ.
        for i in 0..4 {
            let mut a = theta; a[i] += h;
            let mut b = theta; b[i] -= h;
            let fd = (robot.fk(&a).unwrap() - robot.fk(&b).unwrap()) / (2.0 * h);
            prop_assert!((fd - jt.column(i)).norm() < 1e-7, "θ column {i}");
        }
        // ϕ-space: perturb ϕ and map back with eq. (17).
        let phi = joints_to_inputs(&theta);
        for i in 0..4 {
            let mut a = phi; a[i] += h;
            let mut b = phi; b[i] -= h;
            let fd = (robot.fk(&inputs_to_joints(&a)).unwrap() - robot.fk(&inputs_to_joints(&b)).unwrap()) / (2.0 * h);
            prop_assert!((fd - jp.column(i)).norm() < 1e-7, "ϕ column {i}");
        }
        // And the paper's printed eq. (18) is the same matrix.
        prop_assert!((eq18(&robot, &theta) - jt).norm() < 1e-12);
        prop_assert!((jt * dtheta_dphi() - jp).norm() < 1e-12);
    }

    #[test]
    fn theta_phi_round_trip(theta in theta_strategy()) {
        let back = inputs_to_joints(&joints_to_inputs(&theta));
        prop_assert!((back - theta).norm() < 1e-15);
    }

    #[test]
    fn compliance_is_symmetric_psd(robot in robot_strategy(), theta in theta_strategy(),
                                   c in prop::array::uniform4(0.0f64..10.0)) {
        let c = Vector4::from(c);
        for space in [Space::Input, Space::Joint] {
            let cg = robot.compliance(&theta, &c, space).unwrap();
            prop_assert!((cg - cg.transpose()).norm() <= 1e-14 * (1.0 + cg.norm()));
            let e = ComplianceEllipsoid::new(&cg).unwrap();
            prop_assert!(e.eigenvalues.x >= -1e-12 * (1.0 + e.eigenvalues.z));
            prop_assert!(e.eigenvalues.x <= e.eigenvalues.y && e.eigenvalues.y <= e.eigenvalues.z);
        }
    }

    #[test]
    fn geometric_stiffness_is_the_hessian_of_the_load_work(robot in robot_strategy(), theta in theta_strategy(),
                                                           f in prop::array::uniform3(-5.0f64..5.0)) {
        let f = Vector3::from(f);
        let h = 1e-5;
        for space in [Space::Joint, Space::Input] {
            let kg = robot.geometric_stiffness(&theta, &f, space).unwrap();
            prop_assert!((kg - kg.transpose()).norm() < 1e-12);
            // Column k of the Hessian = ∂(Jᵀ F)/∂q_k by central differences.
            let m = dtheta_dphi();
            for k in 0..4 {
                let mut dq = Vector4::zeros(); dq[k] = h;
                let dtheta = match space { Space::Joint => dq, Space::Input => m * dq };
                let ja = robot.jacobian(&(theta + dtheta), space).unwrap();
                let jb = robot.jacobian(&(theta - dtheta), space).unwrap();
                let fd = (ja.transpose() * f - jb.transpose() * f) / (2.0 * h);
                prop_assert!((fd - kg.column(k)).norm() < 1e-6 * (1.0 + f.norm()), "space {space:?} column {k}");
            }
        }
    }

    #[test]
    fn null_space_motion_keeps_the_end_effector(robot in robot_strategy(), theta in theta_strategy(), step in -0.2f64..0.2) {
        let p = robot.fk(&theta).unwrap();
        let j = robot.jacobian(&theta, Space::Joint).unwrap();
        if condition_number(&j) > 1e6 { return Ok(()) }
        let n = null_space(&j).unwrap();
        prop_assert!((j * n).norm() < 1e-12 * (1.0 + j.norm()));
        if let Ok(t) = robot.null_space_motion(&theta, step) {
            prop_assert!((robot.fk(&t).unwrap() - p).norm() < 1e-10);
        }
    }

    #[test]
    fn no_panic_on_arbitrary_numbers(a in any::<f64>(), b in any::<f64>(), c in any::<f64>(), d in any::<f64>(),
                                     l1 in any::<f64>(), l2 in any::<f64>(), psi in any::<f64>()) {
        let robot = Robot::new(l1, l2).unwrap_or_default();
        let t = Vector4::new(a, b, c, d);
        let p = Vector3::new(a, b, c);
        let _ = robot.fk(&t);
        let _ = robot.transform(&t);
        let _ = robot.jacobian(&t, Space::Input);
        let _ = robot.elbow_circle(&p);
        let _ = robot.ik(&p, psi, IkBranch::PRIMARY);
        let _ = robot.ik_elbow(&p, &Vector3::new(d, psi, a), IkBranch::PRIMARY);
        let _ = robot.ik_elbow_coordinate(&p, 2, d, Sign::Negative, IkBranch::PRIMARY);
        let _ = robot.ik_pinv_path(&[p, Vector3::new(b, c, d)], &t, &PinvOptions::default());
        let _ = robot.compliance(&t, &Vector4::new(psi, a, b, c), Space::Joint);
        let _ = robot.loaded_compliance(&t, &Vector4::new(psi, a, b, c), &p, Space::Input);
        let _ = robot.null_space_motion(&t, psi);
        let _ = robot.psi_of(&t);
        let _ = robot.clearance(&t, &[p, Vector3::new(d, psi, a)]);
        let _ = line(&p, &Vector3::new(d, psi, a), 3);
        let _ = helix(&p, d, psi, a, 5);
        let (s, _, _) = min_jerk(a / b);
        prop_assert!((0.0..=1.0).contains(&s));
        if let Ok(e) = ComplianceEllipsoid::new(&robot_kin::nalgebra::Matrix3::new(a, b, c, b, d, psi, c, psi, l1)) {
            let _ = e.aspect_ratio();
            let _ = e.misalignment(&p);
        }
    }
}
