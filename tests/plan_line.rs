//! The end-to-end plan (task → IK → shaping → VSM carriage positions) on the paper's line and helix.

use vsrehab::plan::{plan, plan_with, stiffness_map, vsm_range, Joint, PlanError};
use vsrehab::robot_kin::nalgebra::Vector3;
use vsrehab::robot_kin::shaping::{Elbow, Mode, Objective, RedundancyOptions, Status};
use vsrehab::robot_kin::{paper_helix, paper_line, HumanArm, Path, Robot};
use vsrehab::vsm_core::{AntagonisticVsm, VsmPreset};

#[test]
fn line_isotropy_plan_reaches_the_vsm_settings() {
    let preset = VsmPreset::fig9();
    let one = vsm_range(&preset).unwrap();
    assert!(one.k_min > 0.0 && one.k_max > one.k_min);
    // The default joint is the antagonistic pair: twice one span's stiffness on the same branch.
    let pair = AntagonisticVsm::from_span(preset.vsm);
    let map = stiffness_map(&preset, Joint::Antagonistic).unwrap();
    // (without the flat top of k(dl): a few per cent below the pair's peak)
    assert!(map.k_max() <= 2.0 * one.k_max && map.k_max() > 1.8 * one.k_max);
    let (dl_min, dl_max) = map.dl_range();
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
            assert!((dl_min - 1e-9..=dl_max + 1e-9).contains(&r.dl[i]), "{r:?}");
            // Both carriages at dl give back the stiffness asked for, with no torque at rest.
            let j = pair.joint_stiffness(r.dl[i]).unwrap();
            assert!(
                (j.stiffness - r.k[i]).abs() <= 1e-6 * r.k[i],
                "{j:?} vs {}",
                r.k[i]
            );
            assert!(j.torque.abs() < 1e-9);
        }
        // Practical compliances: within 1 % of the certified optimum.
        assert!(r.kappa <= (1.0 + pl.epsilon) * r.kappa_star, "{r:?}");
    }
    assert_eq!(pl.joint, Joint::Antagonistic);
    assert_eq!(pl.pulley_radius, 1.0);
    assert_eq!(pl.rows[0].carriage_travel, 0.0);
    assert!(pl.shape.max_log10_c_step() <= 0.5);
    println!(
        "line z0 fig9: max carriage travel {:.3}",
        pl.max_carriage_travel()
    );
    let csv = pl.to_csv();
    assert_eq!(csv.lines().count(), 12);
    assert!(csv.starts_with("i,x,y,z,theta1"));
    assert!(pl.table().lines().count() >= 12);
}

#[test]
fn free_elbow_with_the_vsm_bounds_follows_its_rates_beside_the_arm() {
    // The case of the review: `vsrehab plan --elbow free` on the line with the fig9 VSM made ψ jump
    // 1.06 rad between two waypoints (θ1 0.367 → −0.483).
    let preset = VsmPreset::fig9();
    let opts = RedundancyOptions::default();
    let robot = Robot::paper();
    let arm = HumanArm::synthetic();
    let pl = plan_with(
        &robot,
        &paper_line(),
        Objective::Isotropy,
        Elbow::Free,
        &preset,
        Joint::Antagonistic,
        &opts,
        Some(&arm),
    )
    .unwrap();
    assert!(pl.shape.constraints_met);
    assert!(pl.shape.max_psi_step() <= opts.psi_rate + 1e-12);
    assert!(pl.shape.max_joint_step() <= opts.joint_rate + 1e-12);
    assert!(pl.rows.iter().all(|r| r.clearance >= opts.clearance));
    assert!(pl.shape.max_log10_c_step() <= 0.5);
    println!(
        "line free fig9 + arm: max psi step {:.3}, max joint step {:.3}, min clearance {:.3}, max carriage travel {:.3}",
        pl.shape.max_psi_step(),
        pl.shape.max_joint_step(),
        pl.shape.min_clearance(),
        pl.max_carriage_travel()
    );
    // One-sided joints still plan (documented as a linearisation about the preload).
    let one = plan_with(
        &robot,
        &paper_line(),
        Objective::Isotropy,
        Elbow::Z0,
        &preset,
        Joint::OneSided,
        &opts,
        None,
    )
    .unwrap();
    assert!(one.rows.iter().all(|r| r.dl_converged));
    assert!(one.range.k_max < pl.range.k_max);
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
