//! `vsrehab vsm --preset fig8|fig9`: the belt–idler–beam VSM of Nelson et al. (2020, §6–7) per carriage
//! position, and the model's answers beside the paper's claims. Also LINarm's spring (Malosio et al.).

use super::args::PresetArg;
use super::{CliResult, Section};
use serde_json::{json, Value};
use std::fmt::Write as _;
use vsm_core::{PresetSummary, QuadSpring, VsmPreset, VsmRow};

/// Carriage step of the printed table (the paper's unitless length).
const DL_STEP: f64 = 0.5;

fn rows(p: &VsmPreset) -> Result<Vec<VsmRow>, vsm_core::VsmError> {
    let points = ((p.dl_max - p.dl_min) / DL_STEP).round() as u32 + 1;
    p.table(points)
}

fn header(o: &mut String, p: &VsmPreset) {
    let v = &p.vsm;
    let _ = writeln!(
        o,
        "Belt-idler-beam VSM, preset {} (Nelson et al. 2020, §7): c = {}, L_b = {}, phi = {:.4} rad, EI = {}, pulley radius r = {} (not given in the paper)",
        p.name,
        v.c(),
        v.l_b(),
        v.phi(),
        v.ei(),
        v.pulley_radius()
    );
    let (a, b) = v.ellipse();
    let _ = writeln!(
        o,
        "ellipse a_e = {a:.4}, b_e = {b:.4} (eqs 24-25); neutral carriage dl = -L_b cos(phi) = {:.4} (no preload)",
        v.neutral_dl()
    );
}

fn table(o: &mut String, rows: &[VsmRow]) {
    let _ = writeln!(
        o,
        "{:>6} {:>9} {:>7} {:>7} {:>7} {:>9} {:>8} {:>8} {:>6} {:>6} {:>8} {:>10} {:>10} {:>8} {:>5}",
        "dl",
        "Theta",
        "n",
        "gamma",
        "K_Theta",
        "M",
        "alpha",
        "K_app",
        "beam",
        "screw",
        "PRBMerr",
        "dtau/dD",
        "exact",
        "k err",
        "iter"
    );
    for r in rows {
        let s = &r.prbm;
        let _ = writeln!(
        o,
            "{:>6.2} {:>9.5} {:>7.4} {:>7.5} {:>7.4} {:>9.5} {:>8.5} {:>8.5} {:>6.3} {:>6.3} {:>7.2}% {:>10.5} {:>10.5} {:>7.2}% {:>5}",
            s.dl,
            s.theta,
            s.n,
            s.gamma,
            s.k_theta,
            s.moment,
            s.alpha,
            s.k_app,
            s.beam_angle_ratio,
            s.screw_load_ratio,
            100.0 * r.exact.prbm_error.tip_force,
            r.joint.stiffness,
            r.joint_exact.stiffness,
            100.0 * r.joint_stiffness_error(),
            s.iterations
        );
    }
    let _ = writeln!(o, "(beam = |Theta|/Theta_max(n); screw = |F_x|/|F|; PRBMerr = |F_prbm - F_elastica|/F_elastica; dtau/dD = true joint stiffness, PRBM and exact; k err = their relative difference)");
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "agrees"
    } else {
        "DISAGREES"
    }
}

fn summary(o: &mut String, p: &VsmPreset, s: &PresetSummary) {
    let c = &p.claims;
    let joint_ratio = s.joint_k_max / s.joint_k_min;
    let _ = writeln!(o, "Summary beside the paper's claims:");
    let _ = writeln!(
        o,
        "  stiffness change (verdict)  paper {:<10} model dtau/dDelta {:.4} .. {:.4} N.m/rad = {:.1}x over dl in [{}, {}]  {}",
        c.stiffness_change_text,
        s.joint_k_min,
        s.joint_k_max,
        joint_ratio,
        p.dl_min,
        p.dl_max,
        verdict(s.verdict_agrees)
    );
    let _ = writeln!(
        o,
        "  the paper's proxy K_app     K_app {:.4} -> {:.4} N.m over the grid, {:.0}x between the ends of dl (would {}; depends on the ends chosen)",
        s.k_app_min,
        s.k_app_max,
        s.k_app_end_ratio,
        if s.k_app_agrees { "agree" } else { "disagree" }
    );
    let _ = writeln!(
        o,
        "  antagonistic pair           dtau/dDelta {:.4} .. {:.4} N.m/rad (twice one span's, tau(0) = 0, r = {} assumed)",
        2.0 * s.joint_k_min,
        2.0 * s.joint_k_max,
        p.pulley_radius()
    );
    let _ = writeln!(
        o,
        "  beam angle ratio            paper < {:<8} model max {:.3}                                              {}",
        c.beam_angle_ratio_max,
        s.max_beam_angle_ratio,
        verdict(s.max_beam_angle_ratio < c.beam_angle_ratio_max)
    );
    let _ = writeln!(
        o,
        "  lead-screw load ratio       paper <= ~{:.0} %  model max {:.1} %                                             {}",
        100.0 * c.screw_load_ratio_max,
        100.0 * s.max_screw_load_ratio,
        verdict(s.max_screw_load_ratio <= c.screw_load_ratio_max)
    );
    let _ = writeln!(
        o,
        "  PRBM vs exact elastica      (docs/prbm.md §4: 1-6 % for a given load) model max tip-force error {:.2} %; all solves converged: {}",
        100.0 * s.max_prbm_error,
        s.all_converged
    );
    let _ = writeln!(
        o,
        "  exact joint stiffness       dtau/dDelta {:.4} .. {:.4} N.m/rad = {:.1}x; PRBM joint-stiffness error up to {:.2} %",
        s.joint_k_exact_min,
        s.joint_k_exact_max,
        s.joint_k_exact_max / s.joint_k_exact_min,
        100.0 * s.max_joint_stiffness_error
    );
    if s.neutral_inside {
        let _ = writeln!(
        o,
            "  note: K_app = M/alpha = |F| gamma L_b (eq. 39) is proportional to the beam preload, which vanishes at the neutral dl = {:.3}",
            p.vsm.neutral_dl()
        );
        let _ = writeln!(o, "        inside the range, so max/min of K_app over the range is unbounded and the factor depends on the ends compared.");
    }
    let _ = writeln!(
        o,
        "  note: the true joint stiffness peaks at dl = {:.2}, just right of the neutral dl, where the nearly flat belt gives",
        s.dl_at_joint_k_max
    );
    let _ = writeln!(o, "        the idler a large lever (a small belt shortening r*Delta moves the idler far), and falls as the carriage moves on:");
    let _ = writeln!(
        o,
        "        it changes by {joint_ratio:.1}x, mostly in the opposite sense to K_app. K_app is a preload measure, not dtau/dDelta (the paper calls it local)."
    );
}

/// The preset's parameters as JSON.
fn preset_json(p: &VsmPreset) -> Value {
    let v = &p.vsm;
    let (a, b) = v.ellipse();
    json!({
        "name": p.name,
        "c_m": v.c(),
        "l_b_m": v.l_b(),
        "phi_rad": v.phi(),
        "ei_n_m2": v.ei(),
        "pulley_radius_m": v.pulley_radius(),
        "ellipse_a_m": a,
        "ellipse_b_m": b,
        "neutral_dl_m": v.neutral_dl(),
        "dl_min_m": p.dl_min,
        "dl_max_m": p.dl_max,
    })
}

/// One table row as JSON.
fn row_json(r: &VsmRow) -> Value {
    let s = &r.prbm;
    json!({
        "dl_m": s.dl,
        "theta_rad": s.theta,
        "n": s.n,
        "gamma": s.gamma,
        "k_theta": s.k_theta,
        "moment_n_m": s.moment,
        "alpha": s.alpha,
        "k_app_n_m": s.k_app,
        "beam_angle_ratio": s.beam_angle_ratio,
        "screw_load_ratio": s.screw_load_ratio,
        "prbm_tip_force_error": r.exact.prbm_error.tip_force,
        "joint_stiffness_prbm_n_m_per_rad": r.joint.stiffness,
        "joint_stiffness_exact_n_m_per_rad": r.joint_exact.stiffness,
        "joint_stiffness_error": r.joint_stiffness_error(),
        "iterations": s.iterations,
        "converged": s.status.is_converged(),
    })
}

/// The summary beside the paper's claims as JSON.
fn summary_json(p: &VsmPreset, s: &PresetSummary) -> Value {
    let c = &p.claims;
    json!({
        "paper_stiffness_change": c.stiffness_change_text,
        "joint_k_min_n_m_per_rad": s.joint_k_min,
        "joint_k_max_n_m_per_rad": s.joint_k_max,
        "joint_k_ratio": s.joint_k_ratio,
        "dl_at_joint_k_max_m": s.dl_at_joint_k_max,
        "verdict_agrees": s.verdict_agrees,
        "k_app_min_n_m": s.k_app_min,
        "k_app_max_n_m": s.k_app_max,
        "k_app_end_ratio": s.k_app_end_ratio,
        "k_app_agrees": s.k_app_agrees,
        "neutral_inside": s.neutral_inside,
        "paper_beam_angle_ratio_max": c.beam_angle_ratio_max,
        "max_beam_angle_ratio": s.max_beam_angle_ratio,
        "paper_screw_load_ratio_max": c.screw_load_ratio_max,
        "max_screw_load_ratio": s.max_screw_load_ratio,
        "max_prbm_error": s.max_prbm_error,
        "joint_k_exact_min_n_m_per_rad": s.joint_k_exact_min,
        "joint_k_exact_max_n_m_per_rad": s.joint_k_exact_max,
        "max_joint_stiffness_error": s.max_joint_stiffness_error,
        "all_converged": s.all_converged,
    })
}

/// `vsrehab vsm --preset NAME [--json]`: the per-dl table and the summary beside the paper's
/// claims. JSON: `{"preset": {...}, "rows": [...], "summary": {...}}` (`docs/cli.md`).
///
/// # Errors
/// A model error (none for the paper's presets).
pub fn run(preset: PresetArg, as_json: bool) -> CliResult {
    let p = preset.preset();
    let rows = rows(&p)?;
    let s = p.summary(&rows);
    if as_json {
        return super::print_json(&json!({
            "preset": preset_json(&p),
            "rows": rows.iter().map(row_json).collect::<Vec<_>>(),
            "summary": summary_json(&p, &s),
        }));
    }
    let mut o = String::new();
    header(&mut o, &p);
    table(&mut o, &rows);
    summary(&mut o, &p, &s);
    print!("{o}");
    Ok(())
}

/// The demo's VSM section: both presets' summaries and LINarm's stiffness range. JSON:
/// `{"presets": [{"preset", "summary"}], "linarm_spring": {...}}`.
///
/// # Errors
/// A model error (none for the built-in presets).
pub fn demo_section() -> Result<Section, Box<dyn std::error::Error>> {
    let mut o = String::new();
    let mut presets = Vec::new();
    let _ = writeln!(o, "== Variable-stiffness elements (vsm-core) ==");
    for p in [VsmPreset::fig8(), VsmPreset::fig9()] {
        header(&mut o, &p);
        let rows = rows(&p)?;
        let s = p.summary(&rows);
        summary(&mut o, &p, &s);
        presets.push(json!({"preset": preset_json(&p), "summary": summary_json(&p, &s)}));
        let _ = writeln!(o);
    }
    let q = QuadSpring::linarm_prototype();
    let (k_min, k_max) = q.stiffness_range();
    let _ = writeln!(
        o,
        "LINarm quadrangular spring (Malosio et al. §IV): k_q at d_q = 0 from {:.3} N/mm (l_q = 0) to {:.4} N/mm at l_q = {:.1} mm (paper: 0 .. 0.98 N/mm at 287 mm)",
        k_min / 1000.0,
        k_max / 1000.0,
        q.l_q_max() * 1000.0
    );
    let _ = writeln!(o);
    Ok(Section {
        text: o,
        json: json!({
            "presets": presets,
            "linarm_spring": {
                "k_min_n_per_m": k_min,
                "k_max_n_per_m": k_max,
                "l_q_max_m": q.l_q_max(),
                "paper_k_max_n_per_m": 980.0,
                "paper_l_q_m": 0.287,
            },
        }),
    })
}
