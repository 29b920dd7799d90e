//! `vsrehab vsm --preset fig8|fig9`: the belt–idler–beam VSM of Nelson et al. (2020, §6–7) per carriage
//! position, and the model's answers beside the paper's claims. Also LINarm's spring (Malosio et al.).

use super::CliResult;
use vsm_core::{PresetSummary, QuadSpring, VsmPreset, VsmRow};

/// Carriage step of the printed table (the paper's unitless length).
const DL_STEP: f64 = 0.5;

fn preset(name: &str) -> Result<VsmPreset, Box<dyn std::error::Error>> {
    VsmPreset::by_name(name)
        .ok_or_else(|| format!("unknown preset '{name}' (expected fig8 or fig9)").into())
}

fn rows(p: &VsmPreset) -> Result<Vec<VsmRow>, vsm_core::VsmError> {
    let points = ((p.dl_max - p.dl_min) / DL_STEP).round() as u32 + 1;
    p.table(points)
}

fn header(p: &VsmPreset) {
    let v = &p.vsm;
    println!(
        "Belt-idler-beam VSM, preset {} (Nelson et al. 2020, §7): c = {}, L_b = {}, phi = {:.4} rad, EI = {}, pulley radius r = {} (not given in the paper)",
        p.name,
        v.c(),
        v.l_b(),
        v.phi(),
        v.ei(),
        v.pulley_radius()
    );
    let (a, b) = v.ellipse();
    println!(
        "ellipse a_e = {a:.4}, b_e = {b:.4} (eqs 24-25); neutral carriage dl = -L_b cos(phi) = {:.4} (no preload)",
        v.neutral_dl()
    );
}

fn table(rows: &[VsmRow]) {
    println!(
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
        println!(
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
    println!("(beam = |Theta|/Theta_max(n); screw = |F_x|/|F|; PRBMerr = |F_prbm - F_elastica|/F_elastica; dtau/dD = true joint stiffness, PRBM and exact; k err = their relative difference)");
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "agrees"
    } else {
        "DISAGREES"
    }
}

fn summary(p: &VsmPreset, s: &PresetSummary) {
    let c = &p.claims;
    let joint_ratio = s.joint_k_max / s.joint_k_min;
    println!("Summary beside the paper's claims:");
    println!(
        "  stiffness change (verdict)  paper {:<10} model dtau/dDelta {:.4} .. {:.4} N.m/rad = {:.1}x over dl in [{}, {}]  {}",
        c.stiffness_change_text,
        s.joint_k_min,
        s.joint_k_max,
        joint_ratio,
        p.dl_min,
        p.dl_max,
        verdict(s.verdict_agrees)
    );
    println!(
        "  the paper's proxy K_app     K_app {:.4} -> {:.4} N.m over the grid, {:.0}x between the ends of dl (would {}; depends on the ends chosen)",
        s.k_app_min,
        s.k_app_max,
        s.k_app_end_ratio,
        if s.k_app_agrees { "agree" } else { "disagree" }
    );
    println!(
        "  antagonistic pair           dtau/dDelta {:.4} .. {:.4} N.m/rad (twice one span's, tau(0) = 0, r = {} assumed)",
        2.0 * s.joint_k_min,
        2.0 * s.joint_k_max,
        p.pulley_radius()
    );
    println!(
        "  beam angle ratio            paper < {:<8} model max {:.3}                                              {}",
        c.beam_angle_ratio_max,
        s.max_beam_angle_ratio,
        verdict(s.max_beam_angle_ratio < c.beam_angle_ratio_max)
    );
    println!(
        "  lead-screw load ratio       paper <= ~{:.0} %  model max {:.1} %                                             {}",
        100.0 * c.screw_load_ratio_max,
        100.0 * s.max_screw_load_ratio,
        verdict(s.max_screw_load_ratio <= c.screw_load_ratio_max)
    );
    println!(
        "  PRBM vs exact elastica      (docs/prbm.md §4: 1-6 % for a given load) model max tip-force error {:.2} %; all solves converged: {}",
        100.0 * s.max_prbm_error,
        s.all_converged
    );
    println!(
        "  exact joint stiffness       dtau/dDelta {:.4} .. {:.4} N.m/rad = {:.1}x; PRBM joint-stiffness error up to {:.2} %",
        s.joint_k_exact_min,
        s.joint_k_exact_max,
        s.joint_k_exact_max / s.joint_k_exact_min,
        100.0 * s.max_joint_stiffness_error
    );
    if s.neutral_inside {
        println!(
            "  note: K_app = M/alpha = |F| gamma L_b (eq. 39) is proportional to the beam preload, which vanishes at the neutral dl = {:.3}",
            p.vsm.neutral_dl()
        );
        println!("        inside the range, so max/min of K_app over the range is unbounded and the factor depends on the ends compared.");
    }
    println!(
        "  note: the true joint stiffness peaks at dl = {:.2}, just right of the neutral dl, where the nearly flat belt gives",
        s.dl_at_joint_k_max
    );
    println!("        the idler a large lever (a small belt shortening r*Delta moves the idler far), and falls as the carriage moves on:");
    println!(
        "        it changes by {joint_ratio:.1}x, mostly in the opposite sense to K_app. K_app is a preload measure, not dtau/dDelta (the paper calls it local)."
    );
}

/// `vsrehab vsm --preset NAME`: the per-dl table and the summary beside the paper's claims.
///
/// # Errors
/// An unknown preset name, or a model error (none for the paper's presets).
pub fn run(preset_name: &str) -> CliResult {
    let p = preset(preset_name)?;
    header(&p);
    let rows = rows(&p)?;
    table(&rows);
    summary(&p, &p.summary(&rows));
    Ok(())
}

/// The demo's VSM section: both presets' summaries and LINarm's stiffness range.
///
/// # Errors
/// A model error (none for the built-in presets).
pub fn demo_section() -> CliResult {
    println!("== Variable-stiffness elements (vsm-core) ==");
    for p in [VsmPreset::fig8(), VsmPreset::fig9()] {
        header(&p);
        let rows = rows(&p)?;
        summary(&p, &p.summary(&rows));
        println!();
    }
    let q = QuadSpring::linarm_prototype();
    let (k_min, k_max) = q.stiffness_range();
    println!(
        "LINarm quadrangular spring (Malosio et al. §IV): k_q at d_q = 0 from {:.3} N/mm (l_q = 0) to {:.4} N/mm at l_q = {:.1} mm (paper: 0 .. 0.98 N/mm at 287 mm)",
        k_min / 1000.0,
        k_max / 1000.0,
        q.l_q_max() * 1000.0
    );
    println!();
    Ok(())
}
