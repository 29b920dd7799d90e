//! The (L_b, φ) design sweep of Nelson et al. 2020, §7 ("values of L_b in the range \[1 5\] and values of
//! φ in the range \[0 π/2\] were simulated"): per design, the stiffness range over a carriage window and
//! the worst beam and lead-screw load ratios.

use crate::belt_idler::BeltIdlerVsm;
use crate::error::{finite, positive, VsmError};

/// The fixed parts of a design sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignSweep {
    /// Pulley half spacing c. Unit: \[m\].
    pub c: f64,
    /// Flexural rigidity EI. Unit: \[N·m²\].
    pub ei: f64,
    /// Pulley radius r. Unit: \[m\].
    pub pulley_radius: f64,
    /// Lower end of the carriage window. Unit: \[m\].
    pub dl_min: f64,
    /// Upper end of the carriage window. Unit: \[m\].
    pub dl_max: f64,
    /// Carriage positions evaluated per design (≥ 2).
    pub dl_samples: u32,
}

/// One design of the sweep. Carriage positions where the tip cannot reach the ellipse, or where the
/// PRBM is outside its validity (|Θ| > Θmax(n) or n outside the fits), are skipped and counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignPoint {
    /// Beam length L_b. Unit: \[m\].
    pub l_b: f64,
    /// Undeflected beam angle φ. Unit: \[rad\].
    pub phi: f64,
    /// Carriage positions with a valid PRBM equilibrium.
    pub valid_samples: u32,
    /// Smallest K_app (eq. 39) over the valid positions. Unit: \[N·m\].
    pub k_app_min: f64,
    /// Largest K_app. Unit: \[N·m\].
    pub k_app_max: f64,
    /// Smallest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_min: f64,
    /// Largest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_max: f64,
    /// Worst beam angle ratio |Θ|/Θmax(n) over all reachable positions (valid or not).
    pub max_beam_angle_ratio: f64,
    /// Worst lead-screw load ratio |F_x|/|F| over the valid positions.
    pub max_screw_load_ratio: f64,
}

impl DesignSweep {
    /// Evaluate every (L_b, φ) pair of `l_b` × `phi`.
    ///
    /// # Errors
    /// Non-finite or non-positive c, EI, r; an empty carriage window; fewer than 2 samples; any
    /// (L_b, φ) that [`BeltIdlerVsm::new`] refuses.
    pub fn run(&self, l_b: &[f64], phi: &[f64]) -> Result<Vec<DesignPoint>, VsmError> {
        positive("c", self.c)?;
        positive("ei", self.ei)?;
        positive("pulley_radius", self.pulley_radius)?;
        finite("dl_min", self.dl_min)?;
        finite("dl_max", self.dl_max)?;
        if self.dl_min >= self.dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: self.dl_min,
                max: self.dl_max,
            });
        }
        if self.dl_samples < 2 {
            return Err(VsmError::OutOfRange {
                name: "dl_samples",
                value: f64::from(self.dl_samples),
                min: 2.0,
                max: f64::INFINITY,
            });
        }
        let mut out = Vec::with_capacity(l_b.len() * phi.len());
        for &lb in l_b {
            for &ph in phi {
                let vsm = BeltIdlerVsm::new(self.c, lb, ph, self.ei, self.pulley_radius)?;
                out.push(self.point(&vsm));
            }
        }
        Ok(out)
    }

    fn point(&self, vsm: &BeltIdlerVsm) -> DesignPoint {
        let mut p = DesignPoint {
            l_b: vsm.l_b(),
            phi: vsm.phi(),
            valid_samples: 0,
            k_app_min: f64::INFINITY,
            k_app_max: f64::NEG_INFINITY,
            joint_k_min: f64::INFINITY,
            joint_k_max: f64::NEG_INFINITY,
            max_beam_angle_ratio: 0.0,
            max_screw_load_ratio: 0.0,
        };
        let n = self.dl_samples;
        for i in 0..n {
            let dl = self.dl_min + (self.dl_max - self.dl_min) * f64::from(i) / f64::from(n - 1);
            let Ok(s) = vsm.state(dl) else { continue };
            p.max_beam_angle_ratio = p.max_beam_angle_ratio.max(s.beam_angle_ratio);
            if !(s.prbm_valid && s.status.is_converged()) {
                continue;
            }
            let Ok(j) = vsm.joint_stiffness(dl) else {
                continue;
            };
            p.valid_samples += 1;
            p.k_app_min = p.k_app_min.min(s.k_app);
            p.k_app_max = p.k_app_max.max(s.k_app);
            p.joint_k_min = p.joint_k_min.min(j.stiffness);
            p.joint_k_max = p.joint_k_max.max(j.stiffness);
            p.max_screw_load_ratio = p.max_screw_load_ratio.max(s.screw_load_ratio);
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn arbitrary_input_never_panics(
            c in any::<f64>(), ei in any::<f64>(), r in any::<f64>(), lo in any::<f64>(), hi in any::<f64>(),
            n in 0u32..6, lb in any::<f64>(), ph in any::<f64>(),
        ) {
            let sweep = DesignSweep { c, ei, pulley_radius: r, dl_min: lo, dl_max: hi, dl_samples: n };
            let _ = sweep.run(&[lb, 2.0], &[ph, 0.7]);
        }
    }

    #[test]
    fn sweep_covers_the_papers_ranges() {
        let sweep = DesignSweep {
            c: 10.0,
            ei: 3.0,
            pulley_radius: 1.0,
            dl_min: -5.0,
            dl_max: 7.0,
            dl_samples: 13,
        };
        let l_b = [1.0, 2.0, 3.0, 4.0, 5.0];
        let phi = [0.1, 0.4, 0.8, 1.2, 1.5];
        let pts = sweep.run(&l_b, &phi).unwrap();
        assert_eq!(pts.len(), 25);
        assert!(pts.iter().any(|p| p.valid_samples > 0));
        // The fig8 design is in the sweep's neighbourhood and behaves as its preset.
        let p = sweep.run(&[2.0], &[core::f64::consts::FRAC_PI_4]).unwrap();
        assert!(p[0].max_screw_load_ratio < 0.35);
        assert!(sweep.run(&[-1.0], &[0.5]).is_err());
        let bad = DesignSweep {
            dl_samples: 1,
            ..sweep
        };
        assert!(bad.run(&l_b, &phi).is_err());
    }
}
