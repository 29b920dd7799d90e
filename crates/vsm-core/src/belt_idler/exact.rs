//! The belt–idler–beam equilibrium with the exact elastica instead of the PRBM (beyond Nelson et
//! al. 2020, who call the coupled model closed-form-free): a fixed point on the belt-force
//! direction φ_F, each step solving the elliptic-integral elastica for the tip slope θ₀ that puts
//! the tip on the ellipse; the PRBM's error against it; the exact joint torque and stiffness.

use super::{BeltIdlerVsm, JointStiffness, Point, Setup, VsmState, FP_TOL, MAX_FP_ITER};
use crate::elastica::tip_for_angle_raw;
use crate::error::{SolveStatus, VsmError};
use crate::prbm::howell_load_ratio;
use crate::roots::brent;

/// The same equilibrium with the exact elastica ([`BeltIdlerVsm::state_exact`]).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactState {
    /// Carriage position dl. Unit: \[m\].
    pub dl: f64,
    /// Tip slope change θ₀ of the elastica, counter-clockwise positive. Unit: \[rad\].
    pub theta0: f64,
    /// Howell's load ratio n of the belt force. Dimensionless.
    pub n: f64,
    /// Direction of the belt force φ_F. Unit: \[rad\].
    pub phi_f: f64,
    /// Idler centre P on the ellipse. Unit: \[m\].
    pub idler: [f64; 2],
    /// Magnitude of the belt force on the tip. Unit: \[N\].
    pub tip_force: f64,
    /// Clamp moment of the beam (counter-clockwise positive). Unit: \[N·m\].
    pub moment: f64,
    /// Belt tension. Unit: \[N\].
    pub belt_tension: f64,
    /// Lead-screw load ratio |F_x|/|F|. Dimensionless.
    pub screw_load_ratio: f64,
    /// The PRBM's error against this solution.
    pub prbm_error: PrbmError,
    /// The PRBM state used as the starting point.
    pub prbm: VsmState,
    /// Fixed-point iterations on the force direction.
    pub iterations: u32,
    /// How the fixed point ended (tolerance |Δφ_F| < 1e-12).
    pub status: SolveStatus,
}

/// Error of the PRBM equilibrium against the exact one at the same dl.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrbmError {
    /// |F_PRBM − F_exact| / F_exact (0 where both vanish). Dimensionless.
    pub tip_force: f64,
    /// |P_PRBM − P_exact| / |P_exact − undeflected tip| (0 where both vanish). Dimensionless.
    pub idler: f64,
}

impl BeltIdlerVsm {
    /// The equilibrium with the exact elastica instead of the PRBM (elliptic-integral closed form,
    /// `elastica`): fixed point on the force direction φ_F to |Δφ_F| < 1e-12, each step solving for the
    /// tip slope θ₀ that puts the tip on the ellipse. Also returns the PRBM's error against it.
    ///
    /// # Errors
    /// As [`Self::state`].
    pub fn state_exact(&self, dl: f64) -> Result<ExactState, VsmError> {
        let s = self.setup(dl, 0.0)?;
        self.solve_exact(&s)
    }

    /// Joint torque τ(Δ) as [`Self::joint_torque`] but with the exact elastica. Unit: \[N·m\].
    ///
    /// # Errors
    /// As [`Self::joint_torque`].
    pub fn joint_torque_exact(&self, dl: f64, delta: f64) -> Result<f64, VsmError> {
        let s = self.setup(dl, delta)?;
        Ok(self.solve_exact(&s)?.belt_tension * self.pulley_radius)
    }

    /// The joint stiffness dτ/dΔ at Δ = 0 with the exact elastica, by a central difference of
    /// [`Self::joint_torque_exact`] with step 1e-4 rad (one-sided at the neutral position, where the
    /// belt is slack for Δ < 0). The reference for the PRBM's [`Self::joint_stiffness`]. Unit: \[N·m/rad\].
    ///
    /// # Errors
    /// As [`Self::state`].
    pub fn joint_stiffness_exact(&self, dl: f64) -> Result<JointStiffness, VsmError> {
        const H: f64 = 1e-4;
        let s0 = self.setup(dl, 0.0)?;
        let e0 = self.solve_exact(&s0)?;
        let sp = self.setup(dl, H)?;
        let ep = self.solve_exact(&sp)?;
        let sm = self.setup(dl, -H)?;
        let em = self.solve_exact(&sm)?;
        let r = self.pulley_radius;
        let (t0, tp, tm) = (
            e0.belt_tension * r,
            ep.belt_tension * r,
            em.belt_tension * r,
        );
        let stiffness = if tm > 0.0 {
            (tp - tm) / (2.0 * H)
        } else {
            (tp - t0) / H
        };
        let status = [e0.status, ep.status, em.status]
            .into_iter()
            .find(|st| !st.is_converged())
            .unwrap_or(SolveStatus::Converged);
        Ok(JointStiffness {
            dl,
            torque: t0,
            stiffness,
            status,
        })
    }

    fn solve_exact(&self, s: &Setup) -> Result<ExactState, VsmError> {
        let (p, it, st) = self.solve_point(s)?;
        Ok(self.solve_exact_from(s, &p, &self.state_from(s, &p, it, st)))
    }

    /// The exact equilibrium started from the converged PRBM point `p` (state `prbm`) of the same setup.
    pub(super) fn solve_exact_from(&self, s: &Setup, p: &Point, prbm: &VsmState) -> ExactState {
        let dl = s.dl;
        let prbm = *prbm;
        let (sp, cp) = self.phi.sin_cos();
        let base_tip = (dl + self.l_b * cp, self.l_b * sp);
        if p.theta == 0.0 {
            return ExactState {
                dl,
                theta0: 0.0,
                n: p.n,
                phi_f: p.phi_f,
                idler: [base_tip.0, base_tip.1],
                tip_force: 0.0,
                moment: 0.0,
                belt_tension: 0.0,
                screw_load_ratio: p.phi_f.cos().abs(),
                prbm_error: PrbmError {
                    tip_force: 0.0,
                    idler: 0.0,
                },
                prbm,
                iterations: 0,
                status: SolveStatus::Converged,
            };
        }
        // Howell frame of the beam: u along the beam, side = deflection side.
        let mut phi_f = p.phi_f;
        // θ₀ ≈ c_θ |Θ| (docs/prbm.md §1.4) as the first guess.
        let mut theta0 = 1.24 * p.theta.abs();
        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        let mut tip = (f64::NAN, f64::NAN, f64::NAN, f64::NAN);
        for iter in 1..=MAX_FP_ITER {
            iterations = iter;
            let (n, side) = howell_load_ratio(phi_f.cos(), phi_f.sin(), self.phi);
            let _ = n;
            let delta = phi_f - self.phi;
            let phi_h = delta.sin().abs().atan2(delta.cos());
            let world = |t: f64| {
                let e = tip_for_angle_raw(phi_h, t);
                let x = dl + self.l_b * (e.x * cp - side * e.y * sp);
                let y = self.l_b * (e.x * sp + side * e.y * cp);
                (x, y, e.load, e.moment)
            };
            let hh = |t: f64| {
                let (x, y, _, _) = world(t);
                Self::h(s, x, y)
            };
            let Some(t) = self.bracket_theta0(&hh, theta0, phi_h) else {
                status = SolveStatus::NumericalFailure;
                break;
            };
            theta0 = t;
            tip = world(theta0);
            let (_, _, phi_f_new, _) = self.belt_at(tip.0, tip.1);
            let d = phi_f_new - phi_f;
            phi_f = phi_f_new;
            if !d.is_finite() {
                status = SolveStatus::NumericalFailure;
                break;
            }
            if d.abs() < FP_TOL {
                status = SolveStatus::Converged;
                break;
            }
        }
        let (_, side) = howell_load_ratio(phi_f.cos(), phi_f.sin(), self.phi);
        let (x, y, load, m0) = tip;
        let (phi_l, phi_r, _, n) = self.belt_at(x, y);
        let tip_force = load * self.ei / (self.l_b * self.l_b);
        let belt_tension = tip_force / (2.0 * (0.5 * (phi_r - phi_l)).cos());
        let defl = (x - base_tip.0).hypot(y - base_tip.1);
        let prbm_error = PrbmError {
            tip_force: (prbm.tip_force - tip_force).abs() / tip_force,
            idler: (prbm.idler[0] - x).hypot(prbm.idler[1] - y) / defl,
        };
        ExactState {
            dl,
            theta0: side * theta0,
            n,
            phi_f,
            idler: [x, y],
            tip_force,
            moment: side * m0 * self.ei / self.l_b,
            belt_tension,
            screw_load_ratio: phi_f.cos().abs(),
            prbm_error,
            prbm,
            iterations,
            status,
        }
    }

    /// The first θ₀ ∈ (0, φ_h) where the elastica tip reaches the ellipse, near `guess`.
    fn bracket_theta0(&self, hh: &dyn Fn(f64) -> f64, guess: f64, phi_h: f64) -> Option<f64> {
        let top = phi_h * (1.0 - 1e-9);
        let g = guess.clamp(1e-9, top);
        let w = 1e-3 * (1.0 + g);
        let (lo, hi) = ((g - w).max(0.0), (g + w).min(top));
        if hh(lo) >= 0.0 && hh(hi) < 0.0 {
            return brent(hh, lo, hi, 1e-15, 100).map(|r| r.x);
        }
        // Expand: the tip starts outside (h ≥ 0 at θ₀ = 0) and enters the ellipse.
        let mut hi = g.max(1e-6);
        let mut tries = 0;
        while hh(hi) >= 0.0 && tries < 80 {
            hi = (hi * 1.5).min(top);
            tries += 1;
            if hi >= top {
                break;
            }
        }
        if hh(hi) >= 0.0 {
            return None;
        }
        // The first crossing: scan [0, hi] coarsely from below so a double crossing is not skipped.
        let n = 16;
        let mut a = 0.0;
        for i in 1..=n {
            let b = hi * f64::from(i) / f64::from(n);
            if hh(b) < 0.0 {
                return brent(hh, a, b, 1e-15, 100).map(|r| r.x);
            }
            a = b;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::fig8;

    #[test]
    fn exact_state_puts_the_tip_on_the_ellipse() {
        let v = fig8();
        let (a, b) = v.ellipse();
        for dl in [-2.0, 1.0, 7.0] {
            let e = v.state_exact(dl).unwrap();
            assert!(e.status.is_converged(), "{:?}", e.status);
            let [x, y] = e.idler;
            assert!((x * x / (a * a) + y * y / (b * b) - 1.0).abs() < 1e-12);
            assert!(e.theta0 < 0.0 && e.tip_force > 0.0);
            // docs/prbm.md §4: force-driven PRBM error up to ~6 % of the load.
            assert!(e.prbm_error.tip_force < 0.06, "{:?}", e.prbm_error);
            // Clamp moment magnitude below F L_b.
            assert!(e.moment.abs() <= e.tip_force * v.l_b());
        }
    }

    #[test]
    fn exact_state_matches_shooting_of_its_own_load() {
        // The exact equilibrium's beam, re-solved by shooting for the same load and direction.
        let v = fig8();
        let e = v.state_exact(5.0).unwrap();
        let delta = e.phi_f - v.phi();
        let phi_h = delta.sin().abs().atan2(delta.cos());
        let load = e.tip_force * v.l_b() * v.l_b() / v.ei();
        let shot = crate::elastica::elastica_shooting(phi_h, load, 2000).unwrap();
        assert!((shot.tip.theta0 - e.theta0.abs()).abs() < 1e-8);
    }

    #[test]
    fn exact_joint_stiffness_close_to_prbm() {
        let v = fig8();
        for dl in [-2.0, v.neutral_dl(), 0.0, 4.0, 7.0] {
            let e = v.joint_stiffness_exact(dl).unwrap();
            let p = v.joint_stiffness(dl).unwrap();
            assert!(e.status.is_converged());
            // docs/prbm.md §4: a K_Θ error of a few per cent feeds directly into the stiffness.
            assert!(
                (p.stiffness - e.stiffness).abs() / e.stiffness < 0.06,
                "dl {dl}: {p:?} vs {e:?}"
            );
            let t = v.joint_torque_exact(dl, 0.0).unwrap();
            assert!((t - e.torque).abs() < 1e-12);
        }
    }
}
