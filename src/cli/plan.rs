//! `vsrehab plan`: task → IK → stiffness shaping → VSM carriage positions, per waypoint; and the
//! demo section that sets the shaping beside the paper's statements (Nelson et al. 2020, §8,
//! Figs. 14, 15 and 18), then frees the elbow angle ψ.

use super::args::{name, ArmArg, ElbowArg, JointArg, ObjectiveArg, Output, PathArg, PresetArg};
use super::{CliResult, Section};
use robot_kin::nalgebra::Vector3;
use robot_kin::shaping::{
    shape_alignment, shape_path, Bounds, Elbow, Objective, PathShape, RedundancyOptions, Status,
};
use robot_kin::{paper_helix, paper_line, Robot, Space};
use serde_json::{json, Value};
use std::fmt::Write as _;
use vsrehab::plan::{plan_with, Joint, Plan};

use super::args::HELIX_POINTS;

/// The choices of one `vsrehab plan`.
#[derive(Clone, Copy, Debug, clap::Args)]
pub struct PlanArgs {
    /// Task path.
    #[arg(long, value_enum, default_value_t = PathArg::Line)]
    pub path: PathArg,
    /// What the compliances are shaped for.
    #[arg(long, value_enum, default_value_t = ObjectiveArg::Isotropy)]
    pub objective: ObjectiveArg,
    /// Elbow placement.
    #[arg(long, value_enum, default_value_t = ElbowArg::Z0)]
    pub elbow: ElbowArg,
    /// VSM preset on every actuator input.
    #[arg(long, value_enum, default_value_t = PresetArg::Fig9)]
    pub preset: PresetArg,
    /// Joint spring built from the preset's mechanism.
    #[arg(long, value_enum, default_value_t = JointArg::Antagonistic)]
    pub joint: JointArg,
    /// The patient's arm kept clear of the robot.
    #[arg(long, value_enum, default_value_t = ArmArg::Synthetic)]
    pub arm: ArmArg,
}

/// A shaping status's JSON name (its words with `_` for spaces).
fn status_name(s: Status) -> String {
    s.to_string().replace([' ', '-'], "_")
}

/// The plan as one JSON document (field names in `docs/cli.md`; NaN is `null`).
fn plan_json(a: &PlanArgs, pl: &Plan, opts: &RedundancyOptions) -> Value {
    let v4 = |v: &robot_kin::nalgebra::Vector4<f64>| vec![v[0], v[1], v[2], v[3]];
    let rows: Vec<Value> = pl
        .rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            json!({
                "i": i,
                "point_m": [r.point.x, r.point.y, r.point.z],
                "theta_rad": v4(&r.theta),
                "psi_rad": r.psi,
                "c_rad_per_n_m": v4(&r.c),
                "k_n_m_per_rad": v4(&r.k),
                "dl_m": v4(&r.dl),
                "dl_converged": r.dl_converged,
                "carriage_travel_m": r.carriage_travel,
                "kappa_star": r.kappa_star,
                "kappa": r.kappa,
                "misalignment_rad": r.misalignment,
                "ratio": r.ratio,
                "cond_j": r.cond_j,
                "clearance_m": r.clearance,
                "certified": r.certified,
                "status": status_name(r.status),
            })
        })
        .collect();
    json!({
        "path": name(&a.path),
        "objective": name(&a.objective),
        "elbow": name(&a.elbow),
        "preset": name(&a.preset),
        "joint": name(&a.joint),
        "arm": name(&a.arm),
        "pulley_radius_m": pl.pulley_radius,
        "epsilon": pl.epsilon,
        "clearance_margin_m": opts.clearance,
        "range": {
            "k_min_n_m_per_rad": pl.range.k_min,
            "k_max_n_m_per_rad": pl.range.k_max,
            "dl_min_m": pl.range.dl_min,
            "dl_max_m": pl.range.dl_max,
        },
        "bounds": {
            "c_min_rad_per_n_m": pl.bounds.c_min(),
            "c_max_rad_per_n_m": pl.bounds.c_max(),
        },
        "rows": rows,
        "max_carriage_travel_m": pl.max_carriage_travel(),
        "max_log10_c_step": pl.shape.max_log10_c_step(),
        "max_psi_step_rad": pl.shape.max_psi_step(),
        "max_joint_step_rad": pl.shape.max_joint_step(),
        "min_clearance_m": pl.shape.min_clearance(),
        "total_cost": pl.shape.total_cost,
        "reference_cost": pl.shape.reference_cost,
        "constraints_met": pl.shape.constraints_met,
    })
}

/// Runs `vsrehab plan`: the table (text), or with `--json` one JSON document, or with `--csv -`
/// only the CSV on standard output.
///
/// # Errors
/// A planning error (the library's message), or the CSV file could not be written.
pub fn run(a: &PlanArgs, csv: Option<&Output>, as_json: bool) -> CliResult {
    let p = a.path.path()?;
    let objective = a.objective.objective();
    let elbow = a.elbow.elbow();
    let preset = a.preset.preset();
    let joint = a.joint.joint();
    let arm = a.arm.arm();
    let opts = RedundancyOptions::default();
    let _span = tracing::info_span!(
        "vsrehab_plan",
        path = %name(&a.path),
        objective = %name(&a.objective),
        elbow = %name(&a.elbow)
    )
    .entered();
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
    if as_json {
        return super::print_json(&plan_json(a, &pl, &opts));
    }
    if csv == Some(&Output::Stdout) {
        print!("{}", pl.to_csv());
        if pl.rows.iter().any(|r| !r.dl_converged) {
            eprintln!("vsrehab: note: some carriage positions did not converge (NaN in the CSV)");
        }
        return Ok(());
    }
    let path_name = match a.path {
        PathArg::Helix => "helix (this project's: the paper gives no parameters)",
        PathArg::Line => "line (the paper's)",
    };
    println!(
        "Plan: path {path_name}, objective {}, elbow {}, VSM preset {} on every actuator input as a {} joint, pulley radius r = {} (assumed: the paper gives none)",
        name(&a.objective),
        name(&a.elbow),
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
        "VSM joint stiffness reachable: k in [{:.4}, {:.4}] N·m/rad (dl in [{:.3}, {:.3}] m) → compliance bounds c in [{:.4}, {:.4}] rad/(N·m) (ratio {:.1})",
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
        "max carriage travel between waypoints {:.3} m; max |dlog10 c| {:.3}; max psi step {:.3} rad; max joint step {:.3} rad; min clearance {:.3} m",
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
            if pl.shape.constraints_met { "yes" } else { "no" }
        );
    }
    if pl.rows.iter().any(|r| !r.dl_converged) {
        println!("note: some carriage positions did not converge (NaN or flagged in the CSV)");
    }
    if let Some(Output::File(file)) = csv {
        std::fs::write(file, pl.to_csv())
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

fn max_by(v: &PathShape, f: impl Fn(&robot_kin::shaping::WaypointShape) -> f64) -> f64 {
    v.waypoints.iter().map(f).fold(f64::NEG_INFINITY, f64::max)
}

/// The paper's three cases beside its statements, then the same with ψ free (the `vsrehab demo`
/// section of the shaping optimiser).
///
/// JSON (`docs/cli.md`): `{"bounds", "fig14": {"rows", "max_misalignment_rad",
/// "principal_axis_infeasible"}, "fig15": {"rows", "max_kappa_star", "max_kappa", ...}, "fig13_pinv",
/// "fig18_helix", "free_psi"}`.
pub fn demo_section() -> Result<Section, Box<dyn std::error::Error>> {
    let (text, json) = demo_text()?;
    Ok(Section { text, json })
}

fn demo_text() -> Result<(String, Value), Box<dyn std::error::Error>> {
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
    let mut fig14 = Vec::new();
    for (k, w) in al.waypoints.iter().enumerate() {
        let j = robot.jacobian(&w.theta, Space::Input)?;
        let t = line.tangents.get(k).copied().unwrap_or_else(Vector3::x);
        let pa = shape_alignment(&j, &t, &b)?.principal_axis;
        if pa.status == Status::Infeasible {
            infeasible += 1;
        }
        fig14.push(json!({
            "k": k,
            "c_rad_per_n_m": [w.c[0], w.c[1], w.c[2], w.c[3]],
            "misalignment_rad": w.misalignment,
            "principal_axis_status": status_name(pa.status),
        }));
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
    let mut fig15 = Vec::new();
    for (k, w) in iso.waypoints.iter().enumerate() {
        fig15.push(json!({
            "k": k,
            "c_rad_per_n_m": [w.c[0], w.c[1], w.c[2], w.c[3]],
            "kappa_star": w.kappa_star,
            "kappa": w.kappa,
            "certified": w.certified,
        }));
        let _ = writeln!(
            o,
            "{k:>3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>8.3} {:>9}",
            w.c[0],
            w.c[1],
            w.c[2],
            w.c[3],
            w.kappa_star,
            w.kappa,
            if w.certified { "yes" } else { "no" }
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
    let mut free = Vec::new();
    for k in 0..line.len() {
        if let (Some(a), Some(bf), Some(c), Some(d)) = (
            iso.waypoints.get(k),
            iso_free.waypoints.get(k),
            al.waypoints.get(k),
            al_free.waypoints.get(k),
        ) {
            free.push(json!({
                "k": k,
                "kappa_star_z0": a.kappa_star,
                "kappa_star_free": bf.kappa_star,
                "psi_isotropy_rad": bf.psi,
                "misalignment_z0_rad": c.misalignment,
                "misalignment_free_rad": d.misalignment,
                "psi_alignment_rad": d.psi,
            }));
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
    let json = json!({
        "bounds": {"c_min_rad_per_n_m": b.c_min(), "c_max_rad_per_n_m": b.c_max()},
        "epsilon": opts.epsilon,
        "fig14_alignment_z0": {
            "rows": fig14,
            "max_misalignment_rad": max_by(&al, |w| w.misalignment),
            "principal_axis_infeasible": infeasible,
            "waypoints": line.len(),
        },
        "fig15_isotropy_z0": {
            "rows": fig15,
            "max_kappa_star": kmax,
            "max_kappa": max_by(&iso, |w| w.kappa),
            "max_log10_c_step": iso.max_log10_c_step(),
            "max_log10_c_step_first_stage": iso_any.max_log10_c_step(),
        },
        "fig13_isotropy_pinv": {"max_kappa_star": max_by(&pinv, |w| w.kappa_star)},
        "fig18_isotropy_helix_pinv": {
            "waypoints": HELIX_POINTS,
            "min_kappa_star": hmin,
            "max_kappa_star": hmax,
            "max_kappa": max_by(&hel, |w| w.kappa),
            "max_log10_c_step": hel.max_log10_c_step(),
            "max_log10_c_step_first_stage": hel_any.max_log10_c_step(),
        },
        "free_psi": {
            "rows": free,
            "line_max_kappa_star": max_by(&iso_free, |w| w.kappa_star),
            "line_max_psi_step_rad": iso_free.max_psi_step(),
            "line_max_misalignment_rad": max_by(&al_free, |w| w.misalignment),
            "helix_max_kappa_star": max_by(&hel_free, |w| w.kappa_star),
        },
    });
    Ok((o, json))
}

#[cfg(test)]
mod tests {
    #[test]
    fn demo_sets_ours_beside_the_paper() {
        let (t, _) = super::demo_text().unwrap();
        println!("{t}");
        for s in ["\"severe\"", "4.5:1", "still not perfect", "psi free"] {
            assert!(t.contains(s), "missing {s}");
        }
    }
}
