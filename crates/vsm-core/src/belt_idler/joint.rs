//! Joint torque and stiffness of one idler span (beyond Nelson et al. 2020; `docs/shaping-and-vsm.md`):
//! a relative rotation Δ of the output vs the input pulley (radius r) shortens the idler-side belt by
//! rΔ, i.e. a_e → a_e − rΔ/2; the equilibrium on that ellipse gives the belt tension T and τ = T·r.
//! τ is **one-sided and preloaded**: τ(0) = T₀r ≠ 0 away from the neutral carriage position, and
//! the belt goes slack (τ = 0) for Δ < 0 at the neutral position. A symmetric joint is the
//! agonist/antagonist pair of [`crate::AntagonisticVsm`] (Nelson §5, under eq. 22).

use super::{BeltIdlerVsm, ExactState, Point, Setup, VsmState};
use crate::error::{dl_interval, SolveStatus, VsmError};
use crate::prbm::{gamma_slope, k_theta, k_theta_slope};

/// Joint torque and its derivative ([`BeltIdlerVsm::joint_stiffness`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStiffness {
    /// Carriage position dl. Unit: \[m\].
    pub dl: f64,
    /// Torque τ(0) = T r transmitted by the idler span at zero relative rotation (the preload). Unit: \[N·m\].
    pub torque: f64,
    /// dτ/dΔ at Δ = 0 by implicit differentiation of the equilibrium. Unit: \[N·m/rad\].
    pub stiffness: f64,
    /// Status of the underlying equilibrium.
    pub status: SolveStatus,
}

/// The reachable joint stiffness over a carriage interval ([`BeltIdlerVsm::joint_stiffness_range`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStiffnessRange {
    /// Smallest dτ/dΔ. Unit: \[N·m/rad\].
    pub k_min: f64,
    /// Largest dτ/dΔ. Unit: \[N·m/rad\].
    pub k_max: f64,
    /// Carriage position of k_min. Unit: \[m\].
    pub dl_at_min: f64,
    /// Carriage position of k_max. Unit: \[m\].
    pub dl_at_max: f64,
}

/// One equilibrium solve at a carriage position serving the PRBM state, the joint torque and
/// stiffness, and (when asked for) the exact elastica equilibrium started from it
/// ([`BeltIdlerVsm::equilibrium`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// The PRBM state.
    pub state: VsmState,
    /// τ(0) and dτ/dΔ of this idler span, from the same solve.
    pub joint: JointStiffness,
    /// The exact (elastica) equilibrium, when asked for.
    pub exact: Option<ExactState>,
}

impl BeltIdlerVsm {
    /// The PRBM equilibrium at `dl` \[m\] solved once, with the joint torque τ(0) and stiffness
    /// dτ/dΔ from the same converged point and, if `exact`, the elastica equilibrium started from
    /// it ([`Self::state`], [`Self::joint_stiffness`] and [`Self::state_exact`] in one solve).
    ///
    /// # Errors
    /// As [`Self::state`].
    pub fn equilibrium(&self, dl: f64, exact: bool) -> Result<Equilibrium, VsmError> {
        let s = self.setup(dl, 0.0)?;
        let (p, it, st) = self.solve_point(&s)?;
        let state = self.state_from(&s, &p, it, st);
        let joint = JointStiffness {
            dl,
            torque: state.belt_tension * self.pulley_radius,
            stiffness: self.d_tau_d_delta(&s, &p),
            status: st,
        };
        let exact = exact.then(|| self.solve_exact_from(&s, &p, &state));
        Ok(Equilibrium {
            state,
            joint,
            exact,
        })
    }

    /// Joint torque τ(Δ) = T r: a relative rotation Δ \[rad\] of the output vs the
    /// input pulley shortens the idler-side belt by rΔ, i.e. a_e → a_e − rΔ/2; the PRBM equilibrium on
    /// that ellipse gives the tip force, the belt tension T (force balance at the idler) and τ.
    /// For Δ < 0 at the neutral carriage position the belt goes slack and τ = 0. Unit: \[N·m\].
    ///
    /// # Errors
    /// Non-finite input; Δ so large that the ellipse degenerates (a ≤ c); no intersection.
    pub fn joint_torque(&self, dl: f64, delta: f64) -> Result<f64, VsmError> {
        let s = self.setup(dl, delta)?;
        let (p, it, st) = self.solve_point(&s)?;
        Ok(self.state_from(&s, &p, it, st).belt_tension * self.pulley_radius)
    }

    /// The true joint stiffness dτ/dΔ at Δ = 0 (the physical quantity behind K_app), by implicit
    /// differentiation of the PRBM equilibrium E₁ = h(P(Θ, γ); a) = 0, E₂ = γ − γ(n(P)) = 0 with
    /// da/dΔ = −r/2. At the neutral carriage position this is the right-hand derivative (the belt is
    /// slack for Δ < 0). Unit: \[N·m/rad\].
    ///
    /// # Errors
    /// As [`Self::state`].
    pub fn joint_stiffness(&self, dl: f64) -> Result<JointStiffness, VsmError> {
        let s = self.setup(dl, 0.0)?;
        let (p, it, st) = self.solve_point(&s)?;
        let state = self.state_from(&s, &p, it, st);
        let stiffness = self.d_tau_d_delta(&s, &p);
        Ok(JointStiffness {
            dl,
            torque: state.belt_tension * self.pulley_radius,
            stiffness,
            status: st,
        })
    }

    fn d_tau_d_delta(&self, s: &Setup, p: &Point) -> f64 {
        let (l_b, c, r) = (self.l_b, self.c, self.pulley_radius);
        let (x, y, g, th) = (p.x, p.y, p.gamma, p.theta);
        let psi = self.phi + th;
        let (sq, cq) = psi.sin_cos();
        let (sp, cp) = self.phi.sin_cos();
        // ∂P/∂Θ and ∂P/∂γ.
        let p_t = [-g * l_b * sq, g * l_b * cq];
        let p_g = [l_b * (cq - cp), l_b * (sq - sp)];
        // ∇h and ∂h/∂a (b² = a² − c²).
        let gh = [2.0 * x / (s.a * s.a), 2.0 * y / s.b2];
        let h_a = -2.0 * x * x / (s.a * s.a * s.a) - 2.0 * y * y * s.a / (s.b2 * s.b2);
        // ∇φ_l, ∇φ_r, ∇φ_F.
        let dl2 = (x + c).powi(2) + y * y;
        let dr2 = (x - c).powi(2) + y * y;
        let g_l = [-y / dl2, (x + c) / dl2];
        let g_r = [-y / dr2, (x - c) / dr2];
        let g_f = [0.5 * (g_l[0] + g_r[0]), 0.5 * (g_l[1] + g_r[1])];
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        // dn/dφ_F = sign(sin δ)/sin² δ, δ = φ_F − φ.
        let sd = (p.phi_f - self.phi).sin();
        let n_f = sd.signum() / (sd * sd);
        let gs = if p.theta == 0.0 {
            0.0
        } else {
            gamma_slope(p.n)
        };
        let e1_t = dot(gh, p_t);
        let e1_g = dot(gh, p_g);
        let e2_t = -gs * n_f * dot(g_f, p_t);
        let e2_g = 1.0 - gs * n_f * dot(g_f, p_g);
        let e1_d = h_a * (-0.5 * r);
        let det = e1_t * e2_g - e1_g * e2_t;
        let th_d = (-e1_d * e2_g) / det;
        let g_d = (e1_d * e2_t) / det;
        let dp = [p_t[0] * th_d + p_g[0] * g_d, p_t[1] * th_d + p_g[1] * g_d];
        let dphi_f = dot(g_f, dp);
        let dphi_l = dot(g_l, dp);
        let dphi_r = dot(g_r, dp);
        let dn = n_f * dphi_f;
        // τ = A Θ, A = r K_Θ(n) EI / (2 L_b² sin(φ_F − ψ) cos(½(φ_r − φ_l))).
        let kt = k_theta(p.n);
        let s_fp = (p.phi_f - psi).sin();
        let half = 0.5 * (p.phi_r - p.phi_l);
        let a_coef = r * kt * self.ei / (2.0 * l_b * l_b * s_fp * half.cos());
        let dlog_a = k_theta_slope(p.n) / kt * dn - (p.phi_f - psi).cos() / s_fp * (dphi_f - th_d)
            + 0.5 * half.tan() * (dphi_r - dphi_l);
        a_coef * th_d + th * a_coef * dlog_a
    }

    /// The reachable joint stiffness dτ/dΔ over carriage positions [`dl_min`, `dl_max`], sampled at
    /// `samples` (≥ 2) evenly spaced points plus the neutral position when it is inside.
    ///
    /// # Errors
    /// Non-finite or empty interval, fewer than 2 samples, or any dl without an equilibrium.
    pub fn joint_stiffness_range(
        &self,
        dl_min: f64,
        dl_max: f64,
        samples: u32,
    ) -> Result<JointStiffnessRange, VsmError> {
        dl_interval(dl_min, dl_max)?;
        if samples < 2 {
            return Err(VsmError::OutOfRange {
                name: "samples",
                value: f64::from(samples),
                min: 2.0,
                max: f64::INFINITY,
            });
        }
        let mut out = JointStiffnessRange {
            k_min: f64::INFINITY,
            k_max: f64::NEG_INFINITY,
            dl_at_min: dl_min,
            dl_at_max: dl_min,
        };
        let neutral = self.neutral_dl();
        let extra = (dl_min..=dl_max).contains(&neutral).then_some(neutral);
        let grid = (0..samples)
            .map(|i| dl_min + (dl_max - dl_min) * f64::from(i) / f64::from(samples - 1));
        for dl in grid.chain(extra) {
            let k = self.joint_stiffness(dl)?.stiffness;
            if k < out.k_min {
                out.k_min = k;
                out.dl_at_min = dl;
            }
            if k > out.k_max {
                out.k_max = k;
                out.dl_at_max = dl;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::fig8;
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn slack_belt_at_neutral_for_negative_delta() {
        let v = fig8();
        assert_eq!(v.joint_torque(v.neutral_dl(), -1e-3).unwrap(), 0.0);
        assert!(v.joint_torque(v.neutral_dl(), 1e-3).unwrap() > 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn joint_stiffness_matches_central_difference(
            l_b in 1.0..5.0f64, phi in 0.2..1.5f64, frac in 0.05..1.0f64,
        ) {
            let v = BeltIdlerVsm::new(10.0, l_b, phi, 3.0, 1.0).unwrap();
            let dl = v.neutral_dl() + frac * 1.5 * l_b;
            let j = v.joint_stiffness(dl);
            prop_assume!(j.is_ok());
            let j = j.unwrap();
            let s = v.state(dl).unwrap();
            prop_assume!(s.prbm_valid && s.status.is_converged());
            for brk in [-2.5, -1.8316, -1.0, 0.5] {
                prop_assume!((s.n - brk).abs() > 1e-2);
            }
            let h = 1e-5;
            // Away from the slack limit (one-sided derivative there).
            prop_assume!(v.joint_torque(dl, -100.0 * h).unwrap() > 0.0);
            let tp = v.joint_torque(dl, h).unwrap();
            let tm = v.joint_torque(dl, -h).unwrap();
            let fd = (tp - tm) / (2.0 * h);
            prop_assert!((j.stiffness - fd).abs() <= 1e-5 * (1.0 + fd.abs()), "analytic {} fd {}", j.stiffness, fd);
            prop_assert!((j.torque - v.joint_torque(dl, 0.0).unwrap()).abs() < 1e-12);
        }
    }
}
