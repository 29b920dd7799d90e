//! The second stage of the modes and the alignment (the principal-axis problems): never outside
//! (1 + ε) of the certified optimal ratio, the tangent still a principal axis, and along the
//! paper's line and helix never rougher than the first stage.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use robot_kin::nalgebra::{Matrix3x4, Vector3, Vector4};
use robot_kin::shaping::{
    shape_alignment, shape_alignment_with, shape_mode, shape_mode_practical, shape_path_with,
    AlignmentOptions, Bounds, Elbow, Mode, Objective, RedundancyOptions, Selection, ShapingError,
    Status,
};
use robot_kin::{paper_helix, paper_line, PinvOptions, Robot, Space};

/// Σ 2 cosh(ln cᵢ − ln centre): the distance in log c the second stage minimises.
fn off_centre(c: &Vector4<f64>, b: &Bounds) -> f64 {
    let centre = (b.c_min() * b.c_max()).sqrt();
    c.iter().map(|v| v / centre + centre / v).sum()
}

fn line_cases(robot: &Robot) -> Vec<(Matrix3x4<f64>, Vector3<f64>)> {
    let path = paper_line();
    let z0 = robot.ik_z0_path(&path.points).unwrap();
    z0.iter()
        .zip(&path.tangents)
        .map(|(t, tg)| (robot.jacobian(&t.theta, Space::Input).unwrap(), *tg))
        .collect()
}

fn helix_cases(robot: &Robot, n: usize) -> Vec<(Matrix3x4<f64>, Vector3<f64>)> {
    let path = paper_helix(n).unwrap();
    let z0 = robot.ik_z0_path(&path.points[..1]).unwrap();
    let pinv = robot
        .ik_pinv_path(&path.points, &z0[0].theta, &PinvOptions::default())
        .unwrap();
    pinv.theta
        .iter()
        .zip(&path.tangents)
        .map(|(t, tg)| (robot.jacobian(t, Space::Input).unwrap(), *tg))
        .collect()
}

fn promise_kept(mode: Mode, ratio: f64, bound: f64, eps: f64) -> bool {
    match mode {
        Mode::Corrective => ratio >= bound / (1.0 + eps) * (1.0 - 1e-12),
        _ => ratio <= (1.0 + eps) * bound * (1.0 + 1e-12),
    }
}

#[test]
fn modes_walk_the_line_and_the_helix_within_half_a_decade() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let eps = 0.01;
    for (name, cases) in [
        ("line", line_cases(&robot)),
        ("helix", helix_cases(&robot, 40)),
    ] {
        for mode in [Mode::Assistive, Mode::Corrective] {
            let mut prev: Option<Vector4<f64>> = None;
            let (mut jump, mut jump_first) = (0.0_f64, 0.0_f64);
            let mut prev_first: Option<Vector4<f64>> = None;
            for (k, (j, t)) in cases.iter().enumerate() {
                let first = shape_mode(j, t, mode, &b).unwrap();
                let r = shape_mode_practical(j, t, mode, &b, eps, prev.as_ref()).unwrap();
                assert!(r.status.has_solution(), "{name} {mode:?} {k}: {r:?}");
                if r.selection != Selection::FellBack {
                    assert!(
                        promise_kept(mode, r.ratio, r.certificate.bound, eps),
                        "{name} {mode:?} {k}: ratio {} bound {}",
                        r.ratio,
                        r.certificate.bound
                    );
                    if r.status != Status::Relaxed {
                        assert!(r.deflection <= first.deflection + 1e-6);
                    }
                }
                assert_eq!(r.ratio_star, first.ratio);
                if let Some(p) = prev {
                    jump = jump.max(
                        (0..4)
                            .map(|i| (r.c[i] / p[i]).log10().abs())
                            .fold(0.0, f64::max),
                    );
                }
                if let Some(p) = prev_first {
                    jump_first = jump_first.max(
                        (0..4)
                            .map(|i| (first.c[i] / p[i]).log10().abs())
                            .fold(0.0, f64::max),
                    );
                }
                prev = Some(r.c);
                prev_first = Some(first.c);
            }
            eprintln!("{name} {mode:?}: max |Δlog10 c| {jump:.3} (first stage {jump_first:.3})");
            // Within half a decade, or never rougher than the first stage where that is rougher
            // (its corner c can be constant: corrective on the line). Where the optimum itself moves (assistive on the line, waypoint 2 → 3: the
            // ε-set at 3 needs c₃ ≤ 10^-1.75; both modes on the helix, whose optimum crosses
            // the box) no choice within ε avoids the step.
            assert!(
                jump <= 0.5_f64.max(jump_first + 1e-6),
                "{name} {mode:?}: {jump} > {jump_first}"
            );
        }
    }
}

#[test]
fn the_first_waypoint_is_more_central_than_the_first_stage() {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let (j, t) = line_cases(&robot)[3];
    let first = shape_mode(&j, &t, Mode::Assistive, &b).unwrap();
    let r = shape_mode_practical(&j, &t, Mode::Assistive, &b, 0.01, None).unwrap();
    assert_eq!(r.selection, Selection::MostCentral);
    assert!(off_centre(&r.c, &b) <= off_centre(&first.c, &b) + 1e-9);
    // Passive: the unique optimum c = c_max, no second stage.
    let p = shape_mode_practical(&j, &t, Mode::Passive, &b, 0.01, None).unwrap();
    assert_eq!(p.selection, Selection::AnyOptimal);
    assert!(p.c.iter().all(|v| *v == b.c_max()));
}

#[test]
fn bad_epsilon_is_an_error_and_zero_is_the_first_stage() {
    let robot = Robot::paper();
    let (j, t) = line_cases(&robot)[2];
    let b = Bounds::paper();
    for eps in [-0.1, f64::NAN, 11.0] {
        assert!(matches!(
            shape_mode_practical(&j, &t, Mode::Assistive, &b, eps, None),
            Err(ShapingError::InvalidOption {
                name: "epsilon",
                ..
            })
        ));
    }
    let a = shape_mode(&j, &t, Mode::Resistive, &b).unwrap();
    let z = shape_mode_practical(&j, &t, Mode::Resistive, &b, 0.0, None).unwrap();
    assert_eq!(a, z);
}

#[test]
fn exactly_aligned_compliances_are_chosen_centrally_and_stay_aligned() {
    // Random Jacobians where the convex answer certifies a misalignment of 0: the practical c is
    // still exactly aligned and no further from the box centre than the SDP's extreme point.
    let b = Bounds::new(0.1, 10.0).unwrap();
    let mut seen = 0;
    let mut s = 99u64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..60 {
        let j = Matrix3x4::from_fn(|_, _| rnd());
        let t = Vector3::new(rnd(), rnd(), rnd());
        let Ok(r) = shape_alignment(&j, &t, &b) else {
            continue;
        };
        if !r.certified {
            continue;
        }
        seen += 1;
        assert!(r.misalignment <= 1e-6, "{r:?}");
        assert_eq!(r.selection, Selection::MostCentral);
        assert!(
            off_centre(&r.c, &b) <= off_centre(&r.principal_axis.c, &b) + 1e-9,
            "{} > {}: {r:?}",
            off_centre(&r.c, &b),
            off_centre(&r.principal_axis.c, &b)
        );
        let old = shape_alignment_with(
            &j,
            &t,
            &b,
            &AlignmentOptions {
                practical: false,
                ..AlignmentOptions::default()
            },
        )
        .unwrap();
        assert_eq!(old.selection, Selection::AnyOptimal);
        assert_eq!(old.c, r.principal_axis.c);
    }
    assert!(seen >= 5, "only {seen} certified cases");
}

#[test]
fn a_mode_path_is_smooth_and_within_epsilon() {
    let robot = Robot::paper();
    let path = paper_line();
    let b = Bounds::paper();
    let opts = RedundancyOptions::default();
    let shape = shape_path_with(
        &robot,
        &path,
        Objective::Mode(Mode::Assistive),
        Elbow::Z0,
        &b,
        &opts,
        None,
    )
    .unwrap();
    for w in &shape.waypoints {
        assert!(w.status.has_solution() || w.status == Status::Relaxed);
        // The node cost is ln of the certified optimal ratio; the chosen c is within (1 + ε).
        assert!(
            w.ratio <= (1.0 + opts.epsilon) * w.cost.exp() * (1.0 + 1e-6),
            "{w:?}"
        );
    }
    let first = shape_path_with(
        &robot,
        &path,
        Objective::Mode(Mode::Assistive),
        Elbow::Z0,
        &b,
        &RedundancyOptions {
            epsilon: 0.0,
            ..opts
        },
        None,
    )
    .unwrap();
    assert!(shape.max_log10_c_step() <= first.max_log10_c_step() + 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]
    /// The second stage never leaves the ε-set of the certified ratio, for random Jacobians,
    /// tangents, boxes, ε, modes and previous points.
    #[test]
    fn never_outside_epsilon_of_the_certified_ratio(
        e in prop::array::uniform12(-1.0..1.0f64),
        tg in prop::array::uniform3(-1.0..1.0f64),
        log_rho in 0.0..3.0f64,
        eps in 0.0..0.2f64,
        corrective in any::<bool>(),
        prev in prop::array::uniform4(-3.0..3.0f64),
        with_prev in any::<bool>(),
    ) {
        let j = Matrix3x4::from_row_slice(&e);
        let t = Vector3::from_row_slice(&tg);
        let b = Bounds::new(0.01, 0.01 * 10f64.powf(log_rho)).unwrap();
        let p = Vector4::from_iterator(prev.iter().map(|v| 10f64.powf(*v)));
        let mode = if corrective { Mode::Corrective } else { Mode::Assistive };
        match shape_mode_practical(&j, &t, mode, &b, eps, with_prev.then_some(&p)) {
            Ok(r) => {
                if r.selection == Selection::NearestPrevious || r.selection == Selection::MostCentral {
                    prop_assert!(promise_kept(mode, r.ratio, r.certificate.bound, eps), "{r:?}");
                }
                prop_assert!(r.c.iter().all(|&c| (b.c_min()..=b.c_max()).contains(&c)));
            }
            Err(ShapingError::RankDeficient { .. } | ShapingError::InvalidTangent { .. }) => {}
            Err(other) => prop_assert!(false, "{other}"),
        }
    }
}
