//! LINarm's quadrangular spring (Malosio et al.): stiffness range, set-points, force-estimate error
//! bounds from the encoder resolutions (Fig. 15) and a calibration from synthetic data.
use vsm_core::{calibrate, CalibrationSample, EncoderResolution, QuadSpring};

fn main() -> Result<(), vsm_core::VsmError> {
    let q = QuadSpring::linarm_prototype();
    let (k_min, k_max) = q.stiffness_range();
    println!(
        "k_q(d_q = 0): {k_min:.1} .. {k_max:.2} N/m, l_q,max = {:.2} mm",
        q.l_q_max() * 1e3
    );
    let res = EncoderResolution::linarm_prototype();
    for k in [100.0, 500.0, 900.0] {
        let (x1, x2) = q.setpoints(0.3, k)?;
        for d_q in [0.0, 0.01, 0.03] {
            let e = q.estimate_error(d_q, x2 - x1, res)?;
            println!(
                "k_q {k:5.0} N/m  l_q {:6.1} mm  d_q {:4.0} mm: f_m {:7.3} N +- {:.3} N, k {:6.1} +- {:.2} N/m",
                (x2 - x1) * 1e3,
                d_q * 1e3,
                e.force,
                e.force_bound,
                e.stiffness,
                e.stiffness_bound
            );
        }
    }
    let truth = QuadSpring::new(263.0, 0.0431, 0.0452, 0.1504)?;
    let mut samples = Vec::new();
    let mut s: u64 = 12345;
    for i in 0..12 {
        for j in -6..=6 {
            let (l_q, d_q) = (0.01 + 0.02 * f64::from(i), 0.004 * f64::from(j));
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let noise = ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.1;
            if let Ok(f) = truth.estimate_force(d_q, l_q) {
                samples.push(CalibrationSample {
                    d_q,
                    l_q,
                    force: f + noise,
                });
            }
        }
    }
    let c = calibrate(&samples)?;
    println!(
        "calibration ({} samples, {:?}, {} iterations, rms {:.4} N): k_s {:.2} +- {:.2} (263), l_s0 {:.5} +- {:.5} (0.0431), b {:.5} +- {:.5} (0.0452)",
        samples.len(), c.status, c.iterations, c.rms_residual,
        c.k_s.value, c.k_s.std_uncertainty, c.l_s0.value, c.l_s0.std_uncertainty, c.b.value, c.b.std_uncertainty
    );
    Ok(())
}
