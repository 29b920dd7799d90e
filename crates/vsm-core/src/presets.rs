//! The paper's two VSM examples (Nelson et al. 2020, §7, Figs 8 and 9) with the claims made about them,
//! and the per-dl table and summary that set the model beside those claims.
//!
//! The paper's numbers are unitless (c = 10, EI = 3). The paper gives no pulley radius: the presets
//! take r = 1 and say so ([`VsmPreset::pulley_radius`], printed beside every joint-stiffness
//! result); [`VsmPreset::with_pulley_radius`] sets another (τ ∝ r, dτ/dΔ ∝ r²; the ratios the
//! paper's claims are judged by do not depend on r).
//!
//! **Judging the claims.** The paper's ">10x" (Fig. 8) and "about 20x" (Fig. 9) are statements about
//! K_app = M/α (eq. 39), which it calls "proportional to" the stiffness. K_app is zero at the
//! neutral carriage position (no preload, M = 0), which lies inside both ranges, so the ratio of its
//! extremes is unbounded and the ratio between the two ends of the range depends only on which ends
//! are chosen (and how close one comes to the neutral position). The physical quantity is the joint
//! stiffness dτ/dΔ; the verdict ([`PresetSummary::joint_k_ratio`],
//! [`PresetSummary::verdict_agrees`]) is its max/min over the documented range.

use crate::belt_idler::{BeltIdlerVsm, ExactState, JointStiffness, VsmState};
use crate::error::VsmError;
use core::f64::consts::{FRAC_PI_4, FRAC_PI_6};

/// What the paper claims about one example (Nelson et al. 2020, §7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperClaims {
    /// The claimed change of apparent stiffness over the dl range, as a factor (">10x" → 10).
    pub stiffness_change: f64,
    /// The claim as written.
    pub stiffness_change_text: &'static str,
    /// `true` for a lower bound (">10x"), `false` for an approximate value ("about 20x", taken as
    /// agreeing within a factor 1.5 either way).
    pub stiffness_change_at_least: bool,
    /// The claimed bound on the beam angle ratio (< 1).
    pub beam_angle_ratio_max: f64,
    /// The claimed bound on the lead-screw load ratio (about 35 % / 40 %).
    pub screw_load_ratio_max: f64,
}

/// A named example: the mechanism, its carriage range and the paper's claims.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VsmPreset {
    /// Preset name (`fig8`, `fig9`).
    pub name: &'static str,
    /// The mechanism.
    pub vsm: BeltIdlerVsm,
    /// Lower end of the carriage range. Unit: \[m\] (paper: unitless).
    pub dl_min: f64,
    /// Upper end of the carriage range. Unit: \[m\] (paper: unitless).
    pub dl_max: f64,
    /// The paper's claims.
    pub claims: PaperClaims,
}

/// One row of the per-dl table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VsmRow {
    /// The PRBM equilibrium.
    pub prbm: VsmState,
    /// The exact (elastica) equilibrium with the PRBM's error.
    pub exact: ExactState,
    /// The joint torque and true joint stiffness dτ/dΔ (PRBM, implicit derivative).
    pub joint: JointStiffness,
    /// The same with the exact elastica (central difference).
    pub joint_exact: JointStiffness,
}

impl VsmRow {
    /// Relative error of the PRBM joint stiffness against the elastica's.
    #[must_use]
    pub fn joint_stiffness_error(&self) -> f64 {
        (self.joint.stiffness - self.joint_exact.stiffness).abs() / self.joint_exact.stiffness.abs()
    }
}

/// The model's answers to the paper's claims over a table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PresetSummary {
    /// Smallest K_app over the rows. Unit: \[N·m\].
    pub k_app_min: f64,
    /// Largest K_app over the rows. Unit: \[N·m\].
    pub k_app_max: f64,
    /// K_app(dl_max)/K_app(dl_min): the change between the ends of the range.
    pub k_app_end_ratio: f64,
    /// `true` when the neutral carriage position (K_app = 0) lies inside the range, so that
    /// max/min of K_app is unbounded.
    pub neutral_inside: bool,
    /// Smallest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_min: f64,
    /// Largest true joint stiffness dτ/dΔ. Unit: \[N·m/rad\].
    pub joint_k_max: f64,
    /// Carriage position of the largest joint stiffness. Unit: \[m\].
    pub dl_at_joint_k_max: f64,
    /// Largest beam angle ratio.
    pub max_beam_angle_ratio: f64,
    /// Largest lead-screw load ratio.
    pub max_screw_load_ratio: f64,
    /// Largest PRBM tip-force error against the elastica.
    pub max_prbm_error: f64,
    /// Largest PRBM joint-stiffness error against the elastica.
    pub max_joint_stiffness_error: f64,
    /// Smallest exact joint stiffness. Unit: \[N·m/rad\].
    pub joint_k_exact_min: f64,
    /// Largest exact joint stiffness. Unit: \[N·m/rad\].
    pub joint_k_exact_max: f64,
    /// `true` when every PRBM and exact solve converged.
    pub all_converged: bool,
    /// The verdict's number: max/min of the true joint stiffness dτ/dΔ over the range.
    pub joint_k_ratio: f64,
    /// Whether `joint_k_ratio` agrees with the paper's stiffness-change claim
    /// ([`PaperClaims::stiffness_change_agrees`]).
    pub verdict_agrees: bool,
    /// Whether K_app's end ratio would agree with the claim (what the paper's proxy says; it
    /// depends on the ends chosen, see the module docs).
    pub k_app_agrees: bool,
}

impl PaperClaims {
    /// Whether a stiffness change `factor` agrees with the claim.
    #[must_use]
    pub fn stiffness_change_agrees(&self, factor: f64) -> bool {
        if self.stiffness_change_at_least {
            factor > self.stiffness_change
        } else {
            factor >= self.stiffness_change / 1.5 && factor <= self.stiffness_change * 1.5
        }
    }
}

impl VsmPreset {
    /// `fig8`: c = 10, EI = 3, L_b = 2, φ = π/4, dl ∈ \[−2, 7\]; claims ">10x", beam angle ratio < 1,
    /// screw load ≤ about 35 % (Nelson et al. 2020, §7, Fig. 8).
    #[must_use]
    pub fn fig8() -> Self {
        Self {
            name: "fig8",
            vsm: BeltIdlerVsm::new_unvalidated(10.0, 2.0, FRAC_PI_4, 3.0, 1.0),
            dl_min: -2.0,
            dl_max: 7.0,
            claims: PaperClaims {
                stiffness_change: 10.0,
                stiffness_change_text: ">10x",
                stiffness_change_at_least: true,
                beam_angle_ratio_max: 1.0,
                screw_load_ratio_max: 0.35,
            },
        }
    }

    /// `fig9`: c = 10, EI = 3, L_b = 4, φ = π/6, dl ∈ \[−5, 5\]; claims "about 20x", beam angle ratio
    /// < 1, screw load ≤ about 40 % (Nelson et al. 2020, §7, Fig. 9).
    #[must_use]
    pub fn fig9() -> Self {
        Self {
            name: "fig9",
            vsm: BeltIdlerVsm::new_unvalidated(10.0, 4.0, FRAC_PI_6, 3.0, 1.0),
            dl_min: -5.0,
            dl_max: 5.0,
            claims: PaperClaims {
                stiffness_change: 20.0,
                stiffness_change_text: "about 20x",
                stiffness_change_at_least: false,
                beam_angle_ratio_max: 1.0,
                screw_load_ratio_max: 0.40,
            },
        }
    }

    /// The preset of that name (`fig8`, `fig9`), or `None`.
    #[must_use]
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "fig8" => Some(Self::fig8()),
            "fig9" => Some(Self::fig9()),
            _ => None,
        }
    }

    /// The pulley radius r of the preset (r = 1: the paper gives none). Unit: \[m\].
    #[must_use]
    pub fn pulley_radius(&self) -> f64 {
        self.vsm.pulley_radius()
    }

    /// The same preset with pulley radius `r` \[m\].
    ///
    /// # Errors
    /// [`VsmError::NotPositive`] / [`VsmError::NonFinite`] for a bad `r`.
    pub fn with_pulley_radius(&self, r: f64) -> Result<Self, VsmError> {
        let v = self.vsm;
        Ok(Self {
            vsm: BeltIdlerVsm::new(v.c(), v.l_b(), v.phi(), v.ei(), r)?,
            ..*self
        })
    }

    /// The table at `points` (≥ 2) evenly spaced carriage positions over \[dl_min, dl_max\].
    ///
    /// # Errors
    /// The first error of a solve (none for the paper's presets).
    pub fn table(&self, points: u32) -> Result<Vec<VsmRow>, VsmError> {
        let points = points.max(2);
        (0..points)
            .map(|i| {
                let dl = self.dl_min
                    + (self.dl_max - self.dl_min) * f64::from(i) / f64::from(points - 1);
                // One PRBM solve serves the state, the joint stiffness and the exact start.
                let eq = self.vsm.equilibrium(dl, true)?;
                let exact = match eq.exact {
                    Some(e) => e,
                    None => self.vsm.state_exact(dl)?,
                };
                Ok(VsmRow {
                    prbm: eq.state,
                    exact,
                    joint: eq.joint,
                    joint_exact: self.vsm.joint_stiffness_exact(dl)?,
                })
            })
            .collect()
    }

    /// The model's answers to the claims over `rows`.
    #[must_use]
    pub fn summary(&self, rows: &[VsmRow]) -> PresetSummary {
        let mut s = PresetSummary {
            k_app_min: f64::INFINITY,
            k_app_max: f64::NEG_INFINITY,
            k_app_end_ratio: f64::NAN,
            neutral_inside: (self.dl_min..=self.dl_max).contains(&self.vsm.neutral_dl()),
            joint_k_min: f64::INFINITY,
            joint_k_max: f64::NEG_INFINITY,
            dl_at_joint_k_max: f64::NAN,
            max_beam_angle_ratio: 0.0,
            max_screw_load_ratio: 0.0,
            max_prbm_error: 0.0,
            max_joint_stiffness_error: 0.0,
            joint_k_exact_min: f64::INFINITY,
            joint_k_exact_max: f64::NEG_INFINITY,
            all_converged: true,
            joint_k_ratio: f64::NAN,
            verdict_agrees: false,
            k_app_agrees: false,
        };
        for r in rows {
            s.k_app_min = s.k_app_min.min(r.prbm.k_app);
            s.k_app_max = s.k_app_max.max(r.prbm.k_app);
            s.joint_k_min = s.joint_k_min.min(r.joint.stiffness);
            if r.joint.stiffness > s.joint_k_max {
                s.joint_k_max = r.joint.stiffness;
                s.dl_at_joint_k_max = r.joint.dl;
            }
            s.max_beam_angle_ratio = s.max_beam_angle_ratio.max(r.prbm.beam_angle_ratio);
            s.max_screw_load_ratio = s.max_screw_load_ratio.max(r.prbm.screw_load_ratio);
            s.max_prbm_error = s.max_prbm_error.max(r.exact.prbm_error.tip_force);
            s.max_joint_stiffness_error =
                s.max_joint_stiffness_error.max(r.joint_stiffness_error());
            s.joint_k_exact_min = s.joint_k_exact_min.min(r.joint_exact.stiffness);
            s.joint_k_exact_max = s.joint_k_exact_max.max(r.joint_exact.stiffness);
            s.all_converged &= r.prbm.status.is_converged()
                && r.exact.status.is_converged()
                && r.joint_exact.status.is_converged();
        }
        if let (Some(first), Some(last)) = (rows.first(), rows.last()) {
            s.k_app_end_ratio = last.prbm.k_app / first.prbm.k_app;
        }
        s.joint_k_ratio = s.joint_k_max / s.joint_k_min;
        s.verdict_agrees = self.claims.stiffness_change_agrees(s.joint_k_ratio);
        s.k_app_agrees = self.claims.stiffness_change_agrees(s.k_app_end_ratio);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_named() {
        for p in [VsmPreset::fig8(), VsmPreset::fig9()] {
            let v = p.vsm;
            assert_eq!(
                BeltIdlerVsm::new(v.c(), v.l_b(), v.phi(), v.ei(), v.pulley_radius()).unwrap(),
                v
            );
            assert_eq!(VsmPreset::by_name(p.name), Some(p));
        }
        assert!(VsmPreset::by_name("fig10").is_none());
        let p = VsmPreset::fig9().with_pulley_radius(0.02).unwrap();
        assert_eq!(p.pulley_radius(), 0.02);
        assert!(VsmPreset::fig9().with_pulley_radius(-1.0).is_err());
    }

    #[test]
    fn paper_claims_beside_the_model() {
        for p in [VsmPreset::fig8(), VsmPreset::fig9()] {
            let rows = p.table(37).unwrap();
            let s = p.summary(&rows);
            assert!(s.all_converged);
            // Claims the model reproduces: beam angle ratio < 1, screw load within the stated bound.
            assert!(s.max_beam_angle_ratio < p.claims.beam_angle_ratio_max);
            assert!(s.max_screw_load_ratio <= p.claims.screw_load_ratio_max);
            // K_app changes by more than the claimed factor between the ends of the range (fig8:
            // agrees with ">10x"; fig9: about twice "about 20x", reported, not tuned).
            assert!(s.k_app_end_ratio > p.claims.stiffness_change);
            assert_eq!(
                p.claims.stiffness_change_agrees(s.k_app_end_ratio),
                p.name == "fig8"
            );
            // The true joint stiffness changes far less: the verdict on dτ/dΔ disagrees with both
            // claims (fig8 ≈ 4.3× against ">10x", fig9 ≈ 2.8× against "about 20x"), while the K_app
            // proxy agrees for fig8 only.
            assert!(s.joint_k_max / s.joint_k_min < p.claims.stiffness_change);
            assert_eq!(s.joint_k_ratio, s.joint_k_max / s.joint_k_min);
            assert!(!s.verdict_agrees, "{}: {}", p.name, s.joint_k_ratio);
            assert_eq!(s.k_app_agrees, p.name == "fig8");
            assert!(s.neutral_inside);
            assert!(s.max_prbm_error < 0.06);
        }
    }
}
