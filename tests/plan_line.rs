//! The end-to-end plan (task → IK → shaping → VSM carriage positions) on the paper's line and helix.

use vsrehab::plan::{plan, vsm_range, PlanError};
use vsrehab::robot_kin::nalgebra::Vector3;
use vsrehab::robot_kin::shaping::{Elbow, Mode, Objective, RedundancyOptions, Status};
use vsrehab::robot_kin::{paper_helix, paper_line, Path, Robot};
use vsrehab::vsm_core::VsmPreset;

#[test]
fn line_isotropy_plan_reaches_the_vsm_settings() {
    let preset = VsmPreset::fig9();
    let range = vsm_range(&preset).unwrap();
    assert!(range.k_min > 0.0 && range.k_max > range.k_min);
    let pl = plan(
        &Robot::paper(),
        &paper_line(),
        Objective::Isotropy,
        Elbow::Z0,
        &preset,
        &RedundancyOptions::default(),
    )
    .unwrap();
    assert_eq!(pl.rows.len(), 11);
    for r in &pl.rows {
        assert!(r.certified, "{r:?}");
        assert!(r.dl_converged, "{r:?}");
        for i in 0..4 {
            assert!((pl.bounds.c_min()..=pl.bounds.c_max()).contains(&r.c[i]));
            assert!((r.k[i] * r.c[i] - 1.0).abs() < 1e-12);
            assert!(
                (range.dl_min - 1e-9..=range.dl_max + 1e-9).contains(&r.dl[i]),
                "{r:?}"
            );
            // The carriage position gives back the stiffness asked for.
            let k = preset.vsm.joint_stiffness(r.dl[i]).unwrap().stiffness;
            assert!((k - r.k[i]).abs() <= 1e-6 * r.k[i], "{k} vs {}", r.k[i]);
        }
    }
    let csv = pl.to_csv();
    assert_eq!(csv.lines().count(), 12);
    assert!(csv.starts_with("i,x,y,z,theta1"));
    assert!(pl.table().lines().count() >= 12);
}

#[test]
fn free_elbow_plan_is_no_worse_and_modes_run() {
    let preset = VsmPreset::fig8();
    let opts = RedundancyOptions {
        grid: 24,
        ..RedundancyOptions::default()
    };
    let robot = Robot::paper();
    let helix = paper_helix(12).unwrap();
    let free = plan(
        &robot,
        &helix,
        Objective::Isotropy,
        Elbow::Free,
        &preset,
        &opts,
    )
    .unwrap();
    assert!(free.shape.total_cost <= free.shape.reference_cost + 1e-12);
    let m = plan(
        &robot,
        &paper_line(),
        Objective::Mode(Mode::Corrective),
        Elbow::Pinv,
        &preset,
        &opts,
    )
    .unwrap();
    assert!(m
        .rows
        .iter()
        .all(|r| r.status.has_solution() || r.status == Status::Infeasible));
}

#[test]
fn unreachable_task_is_a_typed_error() {
    let far = Path {
        points: vec![Vector3::new(3.0, 0.0, 0.0)],
        tangents: vec![Vector3::x()],
    };
    let r = plan(
        &Robot::paper(),
        &far,
        Objective::Isotropy,
        Elbow::Z0,
        &VsmPreset::fig9(),
        &RedundancyOptions::default(),
    );
    assert!(matches!(r, Err(PlanError::Shaping(_))), "{r:?}");
}
