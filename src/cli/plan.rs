//! `vsrehab plan`: task → IK → stiffness shaping → VSM carriage positions, per waypoint; and the
//! demo section that sets the shaping beside the paper's statements (Nelson et al. 2020, §8,
//! Figs. 14, 15 and 18), then frees the elbow angle ψ.

use super::CliResult;
use robot_kin::nalgebra::Vector3;
use robot_kin::shaping::{
    shape_alignment, shape_path, Bounds, Elbow, Objective, PathShape, RedundancyOptions, Status,
};
use robot_kin::{paper_helix, paper_line, HumanArm, Path, Robot, Space};
use std::fmt::Write as _;
use vsm_core::VsmPreset;
use vsrehab::plan::{plan_with, Joint};

/// Waypoints of the helix (the paper does not print its count).
const HELIX_POINTS: usize = 100;

fn task(path: &str) -> Result<Path, Box<dyn std::error::Error>> {
    match path {
        "line" => Ok(paper_line()),
        "helix" => Ok(paper_helix(HELIX_POINTS)?),
        other => Err(format!("unknown path '{other}' (expected line or helix)").into()),
    }
}

/// Runs `vsrehab plan`.
pub fn run(
    path: &str,
    objective: &str,
    elbow: &str,
    preset: &str,
    joint: &str,
    arm: &str,
    csv: Option<&std::path::Path>,
) -> CliResult {
    let p = task(path)?;
    let objective: Objective = objective.parse()?;
    let elbow: Elbow = elbow.parse()?;
    let preset = VsmPreset::by_name(preset)
        .ok_or_else(|| format!("unknown preset '{preset}' (expected fig8 or fig9)"))?;
    let joint: Joint = joint.parse()?;
    let arm = match arm {
        "synthetic" => Some(HumanArm::synthetic()),
        "none" => None,
        other => return Err(format!("unknown arm '{other}' (expected synthetic or none)").into()),
    };
    let opts = RedundancyOptions::default();
    let pl = plan_with(
        &Robot::paper(),
        &p,
        objective,
        elbow,
        &preset,
        joint,
        &opts,
        arm.as_ref(),
    )?;
    let path_name = if path == "helix" {
        "helix (this project's: the paper gives no parameters)"
    } else {
        "line (the paper's)"
    };
    println!(
        "Plan: path {path_name}, objective {objective:?}, elbow {elbow:?}, VSM preset {} on every actuator input as a {} joint, pulley radius r = {} (assumed: the paper gives none)",
        preset.name,
        match joint {
            Joint::Antagonistic => "antagonistic (agonist/antagonist pair, both carriages at dl)",
            _ => "one-sided (one idler span, preloaded)",
        },
        pl.pulley_radius
    );
    if objective == Objective::Isotropy {
        println!(
            "isotropy: kappa* is the certified optimum per waypoint; kappa is the practical choice within (1 + eps) of it, eps = {} (smoothest c along the path)",
            pl.epsilon
        );
    }
    match &arm {
        Some(_) => println!(
            "arm: SYNTHETIC (shoulder (0.1, 0.8, 0.9), segments 0.55/0.5, elbow lowest; contact ball {} at the handle ignored); clearance margin {} (free psi only; fixed elbows are reported)",
            robot_kin::CONTACT_RADIUS,
            opts.clearance
        ),
        None => println!("arm: none (no interference check)"),
    }
    println!(
        "VSM joint stiffness reachable: k in [{:.4}, {:.4}] N·m/rad (dl in [{:.3}, {:.3}]) → compliance bounds c in [{:.4}, {:.4}] (ratio {:.1})",
        pl.range.k_min,
        pl.range.k_max,
        pl.range.dl_min,
        pl.range.dl_max,
        pl.bounds.c_min(),
        pl.bounds.c_max(),
        pl.bounds.ratio()
    );
    print!("{}", pl.table());
    println!(
        "max carriage travel between waypoints {:.3}; max |dlog10 c| {:.3}; max psi step {:.3} rad; max joint step {:.3} rad; min clearance {:.3}",
        pl.max_carriage_travel(),
        pl.shape.max_log10_c_step(),
        pl.shape.max_psi_step(),
        pl.shape.max_joint_step(),
        pl.shape.min_clearance()
    );
    if elbow == Elbow::Free {
        println!(
            "total cost {:.4} (fixed z = 0 elbow: {:.4}); smoothness w_psi = {}, w_c = {}; limits psi rate {} rad and joint rate {} rad per waypoint; constraints met: {}",
            pl.shape.total_cost,
            pl.shape.reference_cost,
            opts.psi_weight,
            opts.c_weight,
            opts.psi_rate,
            opts.joint_rate,
            pl.shape.constraints_met
        );
    }
    if pl.rows.iter().any(|r| !r.dl_converged) {
        println!("note: some carriage positions did not converge (NaN or flagged in the CSV)");
    }
    if let Some(file) = csv {
        std::fs::write(file, pl.to_csv())?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

fn max_by(v: &PathShape, f: impl Fn(&robot_kin::shaping::WaypointShape) -> f64) -> f64 {
    v.waypoints.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
}

/// The paper's three cases beside its statements, then the same with ψ free (the `vsrehab demo`
/// section of the shaping optimiser).
pub fn demo_section() -> CliResult {
    print!("{}", demo_text()?);
    Ok(())
}

fn demo_text() -> Result<String, Box<dyn std::error::Error>> {
    let robot = Robot::paper();
    let b = Bounds::paper();
    let opts = RedundancyOptions::default();
    let line = paper_line();
    let helix = paper_helix(HELIX_POINTS)?;
    let mut o = String::new();
    let _ = writeln!(o, "Stiffness shaping (Nelson et al. 2020, §8): actuator compliances c in [{}, {}], L1 = L2 = 1, C_g = J diag(c) J^T in actuator space (eq. 19, 23)", b.c_min(), b.c_max());
    // Fig. 14: alignment, elbow in z = 0.
    let al = shape_path(&robot, &line, Objective::Alignment, Elbow::Z0, &b, &opts)?;
    let _ = writeln!(o, "\nFig. 14 — line, elbow in z = 0, alignment (the paper's objective; LOCAL: Nelder–Mead multistart like fmincon, started also from the best points of a 4×7³ log grid; not certified):");
    let _ = writeln!(
        o,
        "{:>3} {:>36} {:>9} {:>22}",
        "k", "c1..c4", "mis[deg]", "tangent principal axis"
    );
    let mut infeasible = 0;
    for (k, w) in al.waypoints.iter().enumerate() {
        let j = robot.jacobian(&w.theta, Space::Input)?;
        let t = line.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        let pa = shape_alignment(&j, &t, &b)?.principal_axis;
        if pa.status == Status::Infeasible {
            infeasible += 1;
        }
        let _ = writeln!(
            o,
            "{k:>3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>9.2} {:>22}",
            w.c[0],
            w.c[1],
            w.c[2],
            w.c[3],
            w.misalignment.to_degrees(),
            pa.status.to_string()
        );
    }
    let worst = max_by(&al, |w| w.misalignment).to_degrees();
    let _ = writeln!(o, "paper: misalignment \"severe\" with the elbow fixed — ours: up to {worst:.1} deg; the convex test (certified) finds the tangent cannot be made a principal axis within the bounds at {infeasible} of {} waypoints.", line.len());
    // Fig. 15: isotropy, z = 0.
    let iso = shape_path(&robot, &line, Objective::Isotropy, Elbow::Z0, &b, &opts)?;
    let _ = writeln!(
        o,
        "\nFig. 15 — line, elbow in z = 0, isotropy: kappa* certified optimum (SDP, dual bound), c the practical choice with kappa within (1 + eps) of it, eps = {}:",
        opts.epsilon
    );
    let _ = writeln!(
        o,
        "{:>3} {:>36} {:>8} {:>8} {:>9}",
        "k", "c1..c4 (practical)", "kappa*", "kappa", "certified"
    );
    for (k, w) in iso.waypoints.iter().enumerate() {
        let _ = writeln!(
            o,
            "{k:>3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>9}",
            w.c[0], w.c[1], w.c[2], w.c[3], w.kappa_star, w.kappa, w.certified
        );
    }
    let kmax = max_by(&iso, |w| w.kappa_star);
    let any_opt = RedundancyOptions {
        epsilon: 0.0,
        ..opts
    };
    let iso_any = shape_path(&robot, &line, Objective::Isotropy, Elbow::Z0, &b, &any_opt)?;
    let _ = writeln!(o, "paper: aspect ratio \"reaching above 4.5:1\" — ours: max kappa* {kmax:.3}:1 (certified global optimum per waypoint, so no c in the box does better); practical c: max kappa {:.3}:1, neighbouring c within a factor 10^{:.2} (the first stage's arbitrary optimal c: 10^{:.2}).",
        max_by(&iso, |w| w.kappa),
        iso.max_log10_c_step(),
        iso_any.max_log10_c_step()
    );
    // Fig. 13 line by pseudoinverse, isotropy.
    let pinv = shape_path(&robot, &line, Objective::Isotropy, Elbow::Pinv, &b, &opts)?;
    let _ = writeln!(
        o,
        "\nFig. 13 path (pseudoinverse line), isotropy: max certified kappa* {:.3}:1 (z = 0: {kmax:.3}:1)",
        max_by(&pinv, |w| w.kappa_star)
    );
    // Fig. 18 helix by pseudoinverse.
    let hel = shape_path(&robot, &helix, Objective::Isotropy, Elbow::Pinv, &b, &opts)?;
    let hel_any = shape_path(
        &robot,
        &helix,
        Objective::Isotropy,
        Elbow::Pinv,
        &b,
        &any_opt,
    )?;
    let hmax = max_by(&hel, |w| w.kappa_star);
    let hmin = hel
        .waypoints
        .iter()
        .map(|w| w.kappa_star)
        .fold(f64::INFINITY, f64::min);
    let _ = writeln!(o, "\nFig. 18 — this project's helix (the paper gives no parameters; {HELIX_POINTS} waypoints, pseudoinverse IK), isotropy: certified kappa* in [{hmin:.3}, {hmax:.3}]; practical c (eps = {}): max kappa {:.3}, max |dlog10 c| {:.3} (first stage: {:.3})",
        opts.epsilon,
        max_by(&hel, |w| w.kappa),
        hel.max_log10_c_step(),
        hel_any.max_log10_c_step()
    );
    let _ = writeln!(o, "paper: \"better than with the straight-line trajectory, though still not perfect\" — ours: max {hmax:.3}:1 vs the line's {kmax:.3}:1, never 1:1.");
    // ψ free.
    let _ = writeln!(o, "\nWith the elbow angle psi free (redundancy, the paper's open question; DP over a psi grid (72 points; 24 for alignment) + refinement, smoothness w_psi = {}, w_c = {}; psi rate <= {} rad and joint rate <= {} rad per waypoint; no arm here — `vsrehab plan --elbow free` keeps the synthetic arm {} away):", opts.psi_weight, opts.c_weight, opts.psi_rate, opts.joint_rate, opts.clearance);
    let iso_free = shape_path(&robot, &line, Objective::Isotropy, Elbow::Free, &b, &opts)?;
    let al_opts = RedundancyOptions { grid: 24, ..opts };
    let al_free = shape_path(
        &robot,
        &line,
        Objective::Alignment,
        Elbow::Free,
        &b,
        &al_opts,
    )?;
    let _ = writeln!(
        o,
        "{:>3} {:>8} {:>8} {:>8} | {:>9} {:>9} {:>8}",
        "k", "kappa* z0", "free", "psi", "mis z0", "free (local)", "psi"
    );
    for k in 0..line.len() {
        if let (Some(a), Some(bf), Some(c), Some(d)) = (
            iso.waypoints.get(k),
            iso_free.waypoints.get(k),
            al.waypoints.get(k),
            al_free.waypoints.get(k),
        ) {
            let _ = writeln!(
                o,
                "{k:>3} {:>8.3} {:>8.3} {:>8.3} | {:>8.2}° {:>8.2}° {:>8.3}",
                a.kappa_star,
                bf.kappa_star,
                bf.psi,
                c.misalignment.to_degrees(),
                d.misalignment.to_degrees(),
                d.psi
            );
        }
    }
    let hel_free = shape_path(&robot, &helix, Objective::Isotropy, Elbow::Free, &b, &opts)?;
    let _ = writeln!(
        o,
        "line: max kappa* {:.3} → {:.3} with psi free (max psi step {:.3} rad); max misalignment {:.1}° → {:.2}° (local solves). helix (this project's): max kappa* {:.3} (pinv) → {:.3} with psi free.",
        kmax,
        max_by(&iso_free, |w| w.kappa_star),
        iso_free.max_psi_step(),
        worst,
        max_by(&al_free, |w| w.misalignment).to_degrees(),
        hmax,
        max_by(&hel_free, |w| w.kappa_star)
    );
    Ok(o)
}

#[cfg(test)]
mod tests {
    #[test]
    fn demo_sets_ours_beside_the_paper() {
        let t = super::demo_text().unwrap();
        println!("{t}");
        for s in ["\"severe\"", "4.5:1", "still not perfect", "psi free"] {
            assert!(t.contains(s), "missing {s}");
        }
    }
}
