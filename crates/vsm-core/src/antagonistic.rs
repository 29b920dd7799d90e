//! The agonist/antagonist VSM joint: two belt–idler–beam mechanisms, one on each span of the belt
//! between the input and the output pulley, in opposition.
//!
//! One mechanism ([`BeltIdlerVsm`]) tensions one belt span, so its torque τ₁(Δ) = T(Δ)·r is
//! one-sided and preloaded: τ₁(0) = T₀r ≠ 0 and the belt goes slack in one direction. Nelson et al.
//! 2020 (§5, under eq. 22) say the joint stiffnesses "can be controlled on each joint by the use of
//! two agonist/antagonist actuators". Here the second mechanism, mirrored, tensions the other span.
//! A relative rotation Δ of the output vs the input pulley (radius r) shortens one span's belt path
//! by rΔ and lengthens the other's by rΔ, so with carriage positions dl_a (agonist) and dl_b
//! (antagonist)
//!
//! ```text
//! τ(Δ) = r · (T(dl_a, Δ) − T(dl_b, −Δ)),     dτ/dΔ(0) = k₁(dl_a) + k₁(dl_b),
//! ```
//!
//! with T the belt tension of one span (PRBM equilibrium, `belt_idler`) and k₁ = r dT/dΔ the
//! one-sided joint stiffness. For symmetric settings dl_a = dl_b = dl the torque is odd,
//! τ(−Δ) = −τ(Δ), τ(0) = 0 (the two preloads cancel), and the joint stiffness is 2k₁(dl): a
//! linear, symmetric spring to first order, which is what the robot's compliance C_g = J diag(c) Jᵀ
//! (eq. 23) assumes. The pulley radius r is a parameter of the pair; it scales τ by r and dτ/dΔ by r².

use crate::belt_idler::{BeltIdlerVsm, JointStiffness};
use crate::error::{SolveStatus, VsmError};
use crate::inverse_map::{Mechanism, StiffnessMap};

/// Two belt–idler–beam mechanisms in opposition on the two belt spans of one joint (module docs).
/// Both have the same geometry and beam (the mirror image of each other).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AntagonisticVsm {
    span: BeltIdlerVsm,
}

impl AntagonisticVsm {
    /// The pair with pulley half-spacing `c` \[m\], beam length `l_b` \[m\], undeflected beam angle
    /// `phi` \[rad\] ∈ (0, π), flexural rigidity `ei` \[N·m²\] and pulley radius `pulley_radius` \[m\]
    /// (the parameters of [`BeltIdlerVsm::new`], shared by both spans).
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::new`].
    pub fn new(c: f64, l_b: f64, phi: f64, ei: f64, pulley_radius: f64) -> Result<Self, VsmError> {
        Ok(Self {
            span: BeltIdlerVsm::new(c, l_b, phi, ei, pulley_radius)?,
        })
    }

    /// The pair made of two copies of `span`.
    #[must_use]
    pub fn from_span(span: BeltIdlerVsm) -> Self {
        Self { span }
    }

    /// One span's mechanism (the agonist; the antagonist is its mirror image).
    #[must_use]
    pub fn span(&self) -> &BeltIdlerVsm {
        &self.span
    }

    /// Pulley radius r. Unit: \[m\].
    #[must_use]
    pub fn pulley_radius(&self) -> f64 {
        self.span.pulley_radius()
    }

    /// Joint torque τ(Δ) = r(T(dl_a, Δ) − T(dl_b, −Δ)) \[N·m\] for carriage positions `dl_a`
    /// (agonist) and `dl_b` (antagonist) \[m\] and relative pulley rotation `delta` \[rad\]: the
    /// restoring torque, positive for Δ > 0 when dl_a = dl_b.
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::joint_torque`] for either span.
    pub fn joint_torque_pair(&self, dl_a: f64, dl_b: f64, delta: f64) -> Result<f64, VsmError> {
        let ta = self.span.joint_torque(dl_a, delta)?;
        let tb = self.span.joint_torque(dl_b, -delta)?;
        Ok(ta - tb)
    }

    /// Joint torque τ(Δ) \[N·m\] at the symmetric setting dl_a = dl_b = `dl` \[m\]: odd in Δ,
    /// τ(0) = 0. Argument order as [`BeltIdlerVsm::joint_torque`].
    ///
    /// # Errors
    /// As [`Self::joint_torque_pair`].
    pub fn joint_torque(&self, dl: f64, delta: f64) -> Result<f64, VsmError> {
        self.joint_torque_pair(dl, dl, delta)
    }

    /// τ(0) = r(T_a − T_b) (zero for symmetric settings) and dτ/dΔ = k₁(dl_a) + k₁(dl_b) at Δ = 0
    /// \[N·m/rad\], from the implicit derivative of each span's equilibrium. A span without
    /// pretension (exactly at the neutral position) acts on one side of Δ = 0 only and counts half:
    /// at dl_a = dl_b = neutral the pair is linear with slope k₁ on both sides. Near the neutral
    /// position the pair is linear only while both spans stay taut, |Δ| below a slack angle that
    /// shrinks with the pretension ([`Self::pretension`]).
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::joint_stiffness`] for either span.
    pub fn joint_stiffness_pair(&self, dl_a: f64, dl_b: f64) -> Result<JointStiffness, VsmError> {
        let a = self.span.joint_stiffness(dl_a)?;
        let b = if dl_b == dl_a {
            a
        } else {
            self.span.joint_stiffness(dl_b)?
        };
        Ok(JointStiffness {
            dl: dl_a,
            torque: a.torque - b.torque,
            stiffness: engaged(&a) * a.stiffness + engaged(&b) * b.stiffness,
            status: worst(a.status, b.status),
        })
    }

    /// The joint stiffness dτ/dΔ at Δ = 0 \[N·m/rad\] at the symmetric setting `dl` \[m\]: twice one
    /// span's, with τ(0) = 0.
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::joint_stiffness`].
    pub fn joint_stiffness(&self, dl: f64) -> Result<JointStiffness, VsmError> {
        self.joint_stiffness_pair(dl, dl)
    }

    /// The belt pretension T₀ of each span at the symmetric setting `dl` \[m\]: the preload the two
    /// spans carry against each other at Δ = 0 (it loads the pulley bearings, not the joint). Unit: \[N\].
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::state`].
    pub fn pretension(&self, dl: f64) -> Result<f64, VsmError> {
        Ok(self.span.state(dl)?.belt_tension)
    }

    /// τ(Δ) with the exact elastica in both spans, symmetric setting. Unit: \[N·m\].
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::joint_torque_exact`].
    pub fn joint_torque_exact(&self, dl: f64, delta: f64) -> Result<f64, VsmError> {
        Ok(self.span.joint_torque_exact(dl, delta)? - self.span.joint_torque_exact(dl, -delta)?)
    }

    /// The inverse map of the pair at symmetric settings over \[`dl_min`, `dl_max`\]: a requested
    /// joint stiffness k gives the carriage position dl of **both** mechanisms, with 2k₁(dl) = k.
    ///
    /// # Errors
    /// As [`BeltIdlerVsm::stiffness_map`].
    pub fn stiffness_map(
        &self,
        dl_min: f64,
        dl_max: f64,
        samples: u32,
    ) -> Result<StiffnessMap, VsmError> {
        StiffnessMap::build(Mechanism::Antagonistic(*self), dl_min, dl_max, samples)
    }
}

/// 1 for a pretensioned span, ½ for one without pretension (taut on one side of Δ = 0 only).
fn engaged(j: &JointStiffness) -> f64 {
    if j.torque > 0.0 {
        1.0
    } else {
        0.5
    }
}

fn worst(a: SolveStatus, b: SolveStatus) -> SolveStatus {
    if a.is_converged() {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets::VsmPreset;
    use proptest::prelude::*;

    fn pairs() -> [(AntagonisticVsm, f64, f64); 2] {
        let (a, b) = (VsmPreset::fig8(), VsmPreset::fig9());
        [
            (AntagonisticVsm::from_span(a.vsm), a.dl_min, a.dl_max),
            (AntagonisticVsm::from_span(b.vsm), b.dl_min, b.dl_max),
        ]
    }

    #[test]
    fn symmetric_torque_is_odd_and_zero_at_rest() {
        for (p, lo, hi) in pairs() {
            for i in 0..=10 {
                let dl = lo + (hi - lo) * f64::from(i) / 10.0;
                assert!(p.joint_torque(dl, 0.0).unwrap().abs() <= 1e-9);
                let j = p.joint_stiffness(dl).unwrap();
                assert!(j.torque.abs() <= 1e-9);
                for d in [1e-4, 1e-2, 0.05, 0.15] {
                    let tp = p.joint_torque(dl, d).unwrap();
                    let tm = p.joint_torque(dl, -d).unwrap();
                    assert!(
                        (tp + tm).abs() <= 1e-9 * (1.0 + tp.abs()),
                        "dl {dl} Δ {d}: {tp} {tm}"
                    );
                    assert!(tp > 0.0, "restoring torque at dl {dl} Δ {d}: {tp}");
                }
            }
        }
    }

    #[test]
    fn pair_stiffness_is_the_sum_and_matches_the_torque_slope() {
        for (p, lo, hi) in pairs() {
            let neutral = p.span().neutral_dl();
            let grid = (0..=8).map(|i| lo + (hi - lo) * f64::from(i) / 8.0);
            for dl in grid.chain([neutral]) {
                let j = p.joint_stiffness(dl).unwrap();
                let one = p.span().joint_stiffness(dl).unwrap().stiffness;
                if dl != p.span().neutral_dl() {
                    assert!((j.stiffness - 2.0 * one).abs() <= 1e-12 * one.abs());
                }
                // Central difference of τ: both spans stay taut for small Δ away from neutral; at the
                // neutral position each span is one-sided but the pair's slope is the sum.
                let h = 1e-6;
                let fd =
                    (p.joint_torque(dl, h).unwrap() - p.joint_torque(dl, -h).unwrap()) / (2.0 * h);
                assert!(
                    (fd - j.stiffness).abs() <= 1e-4 * (1.0 + j.stiffness),
                    "dl {dl}: {fd} vs {}",
                    j.stiffness
                );
            }
        }
    }

    #[test]
    fn the_pair_map_sets_both_carriages() {
        let pre = VsmPreset::fig9();
        let p = AntagonisticVsm::from_span(pre.vsm);
        let m = p.stiffness_map(pre.dl_min, pre.dl_max, 81).unwrap();
        let one = pre.vsm.stiffness_map(pre.dl_min, pre.dl_max, 81).unwrap();
        assert!((m.k_max() - 2.0 * one.k_max()).abs() < 1e-12 * m.k_max());
        let k = 0.5 * (m.k_min() + m.k_max());
        let s = m.dl_for(k).unwrap();
        assert!((p.joint_stiffness(s.dl).unwrap().stiffness - k).abs() < 1e-9 * k);
        assert!(p.pretension(s.dl).unwrap() > 0.0);
        assert!(p.joint_torque_exact(s.dl, 0.0).unwrap().abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_and_input_are_errors() {
        assert!(AntagonisticVsm::new(10.0, 2.0, 0.5, 3.0, 0.0).is_err());
        let p = AntagonisticVsm::new(10.0, 2.0, 0.5, 3.0, 0.05).unwrap();
        assert_eq!(p.pulley_radius(), 0.05);
        assert!(matches!(
            p.joint_torque(f64::NAN, 0.0),
            Err(VsmError::NonFinite { .. })
        ));
        assert!(p.joint_torque(0.0, 1e6).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn odd_for_any_symmetric_setting(frac in 0.0..1.0f64, delta in -0.18..0.18f64, fig9 in any::<bool>()) {
            let pre = if fig9 { VsmPreset::fig9() } else { VsmPreset::fig8() };
            let p = AntagonisticVsm::from_span(pre.vsm);
            let dl = pre.dl_min + frac * (pre.dl_max - pre.dl_min);
            let tp = p.joint_torque(dl, delta).unwrap();
            let tm = p.joint_torque(dl, -delta).unwrap();
            prop_assert!((tp + tm).abs() <= 1e-9);
            prop_assert!(tp * delta >= 0.0);
        }
    }
}
