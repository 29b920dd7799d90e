//! The PRBM equilibrium of the belt–idler–beam VSM at one carriage position (Nelson et al. 2020,
//! eqs 26–39): Howell's pseudo-rigid-body model with the pivot at (1 − γ)L_b, the idler where the
//! PRB circle meets the belt ellipse nearest the undeflected tip (eq. 28), the belt force along the
//! bisector of the belt segments (eqs 32–34), and the γ ↔ n fixed point to |Δγ| < 1e-12.

use super::{BeltIdlerVsm, Point, Setup, FP_TOL, MAX_FP_ITER, SCAN_STEP};
use crate::error::{SolveStatus, VsmError};
use crate::prbm::{gamma, k_theta, n_in_fit_range, theta_max};
use crate::roots::brent;
use core::f64::consts::PI;

/// The PRBM equilibrium at one carriage position ([`BeltIdlerVsm::state`]). Field names are those of
/// the Python `VsmState` (`crates/pyvsrehab/README.md`).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VsmState {
    /// Carriage position dl. Unit: \[m\].
    pub dl: f64,
    /// PRB angle Θ (eqs 30–31), negative when the beam is pushed down. Unit: \[rad\].
    pub theta: f64,
    /// Howell's load ratio n (n > 0 compression; equals the paper's eq. 35 here). Dimensionless.
    pub n: f64,
    /// Characteristic radius factor γ(n) at the fixed point. Dimensionless.
    pub gamma: f64,
    /// Stiffness coefficient K_Θ(n). Dimensionless.
    pub k_theta: f64,
    /// PRB torsion spring K = γ K_Θ EI / L_b (eq. 36). Unit: \[N·m/rad\].
    pub k: f64,
    /// Beam base moment M = K Θ (eq. 37). Unit: \[N·m\].
    pub moment: f64,
    /// Transmission ratio α = sin(φ_F − Θ − φ) (eq. 38). Dimensionless.
    pub alpha: f64,
    /// Apparent stiffness K_app = M/α (eq. 39; the paper's "proportional to"). Unit: \[N·m\].
    pub k_app: f64,
    /// Direction of the belt force on the idler φ_F (eq. 34, via atan2). Unit: \[rad\].
    pub phi_f: f64,
    /// Idler centre P = (x, y) (eqs 28–31). Unit: \[m\].
    pub idler: [f64; 2],
    /// Magnitude of the belt force on the beam tip |F| = M/(γ L_b α). Unit: \[N\].
    pub tip_force: f64,
    /// Belt tension T = |F| / (2 cos(half the angle between the belt segments)). Unit: \[N\].
    pub belt_tension: f64,
    /// Beam angle ratio |Θ|/Θmax(n) (paper Figs 8–9; ≤ 1 inside the PRBM's validity). Dimensionless.
    pub beam_angle_ratio: f64,
    /// Lead-screw load ratio |F_x|/|F| (paper Figs 8–9). Dimensionless.
    pub screw_load_ratio: f64,
    /// `true` when n is inside the fits' range (−5, 10] and |Θ| ≤ Θmax(n).
    pub prbm_valid: bool,
    /// Fixed-point iterations of γ ↔ n.
    pub iterations: u32,
    /// How the fixed point ended (tolerance |Δγ| < 1e-12).
    pub status: SolveStatus,
}

impl BeltIdlerVsm {
    /// Newton's method on H from `t0`, accepted only if it stays on the same side of Θ = 0, within
    /// `reach` of `t0`, and converges (|step| ≤ 1e-15) in 30 steps.
    fn newton_theta(&self, s: &Setup, g: f64, t0: f64, reach: f64) -> Option<f64> {
        let mut t = t0;
        for _ in 0..30 {
            let (h, dh) = self.h_and_slope(s, t, g);
            let step = h / dh;
            if !step.is_finite() {
                return None;
            }
            t -= step;
            if (t - t0).abs() > reach || (t0 != 0.0 && t.signum() != t0.signum()) {
                return None;
            }
            if step.abs() <= 1e-15 * (1.0 + t.abs()) {
                return Some(t);
            }
        }
        None
    }

    /// The intersection of the PRB circle with the ellipse nearest to Θ = 0 (eq. 28), or `None`.
    /// `Some(0.0)` also when the undeflected tip is inside the ellipse (slack belt, see `slack`).
    fn nearest_theta(&self, s: &Setup, g: f64, guess: Option<f64>) -> Option<f64> {
        let hh = |t: f64| {
            let (x, y) = self.prb_point(s, t, g);
            Self::h(s, x, y)
        };
        let h0 = hh(0.0);
        if h0.abs() <= 1e-14 || h0 < 0.0 {
            return Some(0.0);
        }
        if let Some(t0) = guess.filter(|t| t.is_finite() && *t != 0.0) {
            // Warm start: Newton from the previous root (γ moved only a little).
            if let Some(t) = self.newton_theta(s, g, t0, 0.05) {
                return Some(t);
            }
        } else {
            // Cold start: march by Newton from Θ = 0 towards decreasing H (the tip starts outside the
            // ellipse); accepted when each step keeps H > 0 (no root skipped) until convergence.
            if let Some(t) = self.newton_march(s, g) {
                return Some(t);
            }
        }
        let steps = (PI / SCAN_STEP).ceil() as u32;
        let (mut prev_p, mut prev_m) = (h0, h0);
        for k in 1..=steps {
            let t = f64::from(k) * SCAN_STEP;
            let (hp, hm) = (hh(t), hh(-t));
            let mut best: Option<f64> = None;
            if hp < 0.0 && prev_p >= 0.0 {
                best = brent(hh, t - SCAN_STEP, t, 1e-15, 100).map(|r| r.x);
            }
            if hm < 0.0 && prev_m >= 0.0 {
                if let Some(r) = brent(hh, -t, -t + SCAN_STEP, 1e-15, 100) {
                    best = match best {
                        Some(b) if b.abs() <= r.x.abs() => Some(b),
                        _ => Some(r.x),
                    };
                }
            }
            if best.is_some() {
                return best;
            }
            prev_p = hp;
            prev_m = hm;
        }
        None
    }

    /// From Θ = 0 (H > 0) Newton steps towards the ellipse; `None` when a step jumps past a root
    /// (H < 0), turns back, or does not converge: the caller then scans.
    fn newton_march(&self, s: &Setup, g: f64) -> Option<f64> {
        let (mut h, mut dh) = self.h_and_slope(s, 0.0, g);
        let dir = -dh.signum();
        let mut t = 0.0_f64;
        for _ in 0..40 {
            let step = -h / dh;
            if !step.is_finite() || step * dir <= 0.0 || step.abs() > 0.5 {
                return None;
            }
            let t_new = t + step;
            let (h_new, dh_new) = self.h_and_slope(s, t_new, g);
            if h_new < -1e-15 {
                // Jumped over the root: it lies in [t, t_new], which held no other crossing only if
                // H stayed convex; bracket and refine.
                let hh = |x: f64| self.h_and_slope(s, x, g).0;
                return brent(hh, t.min(t_new), t.max(t_new), 1e-15, 100).map(|r| r.x);
            }
            t = t_new;
            h = h_new;
            dh = dh_new;
            if step.abs() <= 1e-15 * (1.0 + t.abs()) || h.abs() <= 1e-16 {
                return Some(t);
            }
        }
        None
    }

    /// The γ ↔ n fixed point; returns the converged point, iterations and status.
    pub(super) fn solve_point(&self, s: &Setup) -> Result<(Point, u32, SolveStatus), VsmError> {
        let mut g = 0.85;
        let mut theta = self
            .nearest_theta(s, g, None)
            .ok_or_else(|| self.no_intersection(s.dl))?;
        let mut status = SolveStatus::MaxIterations;
        let mut iterations = 0;
        for it in 1..=MAX_FP_ITER {
            iterations = it;
            let (x, y) = self.prb_point(s, theta, g);
            let (_, _, _, n) = self.belt_at(x, y);
            let g_new = gamma(n);
            let dg = g_new - g;
            g = g_new;
            match self.nearest_theta(s, g, Some(theta)) {
                Some(t) => theta = t,
                None => {
                    status = SolveStatus::NumericalFailure;
                    break;
                }
            }
            if !dg.is_finite() {
                status = SolveStatus::NumericalFailure;
                break;
            }
            if dg.abs() < FP_TOL {
                status = SolveStatus::Converged;
                break;
            }
        }
        let (x, y) = self.prb_point(s, theta, g);
        let (phi_l, phi_r, phi_f, n) = self.belt_at(x, y);
        Ok((
            Point {
                theta,
                gamma: g,
                x,
                y,
                phi_l,
                phi_r,
                phi_f,
                n,
            },
            iterations,
            status,
        ))
    }

    pub(super) fn state_from(
        &self,
        s: &Setup,
        p: &Point,
        iterations: u32,
        status: SolveStatus,
    ) -> VsmState {
        let kt = k_theta(p.n);
        let k = p.gamma * kt * self.ei / self.l_b; // eq. (36)
        let moment = k * p.theta; // eq. (37)
        let alpha = (p.phi_f - p.theta - self.phi).sin(); // eq. (38)
        let (k_app, tip_force) = if p.theta == 0.0 {
            (0.0, 0.0)
        } else {
            (moment / alpha, moment / (p.gamma * self.l_b * alpha))
        };
        let half = 0.5 * (p.phi_r - p.phi_l);
        let belt_tension = tip_force / (2.0 * half.cos());
        let ratio = p.theta.abs() / theta_max(p.n);
        VsmState {
            dl: s.dl,
            theta: p.theta,
            n: p.n,
            gamma: p.gamma,
            k_theta: kt,
            k,
            moment,
            alpha,
            k_app,
            phi_f: p.phi_f,
            idler: [p.x, p.y],
            tip_force,
            belt_tension,
            beam_angle_ratio: ratio,
            screw_load_ratio: p.phi_f.cos().abs(),
            prbm_valid: n_in_fit_range(p.n) && ratio <= 1.0,
            iterations,
            status,
        }
    }

    /// The PRBM equilibrium at carriage position `dl` \[m\]: the fixed point of γ ↔ n (idler on the
    /// ellipse ∩ PRB circle nearest the undeflected tip, belt force along the bisector, n, γ(n)) to
    /// |Δγ| < 1e-12, then eqs (36)–(39) and the Figs 8–9 quantities.
    ///
    /// # Errors
    /// Non-finite `dl`; [`VsmError::NoIntersection`] when the tip circle misses the ellipse.
    pub fn state(&self, dl: f64) -> Result<VsmState, VsmError> {
        let s = self.setup(dl, 0.0)?;
        let (p, it, st) = self.solve_point(&s)?;
        Ok(self.state_from(&s, &p, it, st))
    }

    /// [`Self::state`] at every carriage position of `dl`.
    #[must_use]
    pub fn sweep(&self, dl: &[f64]) -> Vec<Result<VsmState, VsmError>> {
        dl.iter().map(|&d| self.state(d)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::fig8;
    use super::*;

    #[test]
    fn neutral_position_carries_no_preload() {
        let v = fig8();
        let s = v.state(v.neutral_dl()).unwrap();
        assert!(s.theta.abs() < 1e-12 && s.tip_force.abs() < 1e-9, "{s:?}");
        assert!(s.status.is_converged());
        let e = v.state_exact(v.neutral_dl()).unwrap();
        assert!(e.tip_force.abs() < 1e-9);
    }

    #[test]
    fn prbm_state_is_a_consistent_fixed_point() {
        let v = fig8();
        let (a, b) = v.ellipse();
        for dl in [-2.0, 0.0, 3.0, 7.0] {
            let s = v.state(dl).unwrap();
            assert!(s.status.is_converged(), "dl {dl}: {:?}", s.status);
            assert!((s.gamma - gamma(s.n)).abs() < 1e-11);
            let [x, y] = s.idler;
            assert!(
                (x * x / (a * a) + y * y / (b * b) - 1.0).abs() < 1e-12,
                "idler on the ellipse (eq. 29)"
            );
            // On the PRB circle (eq. 28).
            let xc = dl + v.l_b() * (1.0 - s.gamma) * v.phi().cos();
            let yc = v.l_b() * (1.0 - s.gamma) * v.phi().sin();
            assert!(((x - xc).hypot(y - yc) - s.gamma * v.l_b()).abs() < 1e-12);
            // Θ negative (pushed down) and the paper's n = cot(φ_F − φ − π) (eq. 35) equals Howell's n.
            assert!(s.theta < 0.0);
            let n_paper = 1.0 / (s.phi_f - v.phi() - PI).tan();
            assert!(
                (n_paper - s.n).abs() < 1e-9,
                "eq. 35 {n_paper} vs Howell {}",
                s.n
            );
            // Torque balance about the PRB pivot: K Θ = |F| γ L_b sin(φ_F − φ − Θ).
            let lhs = s.k * s.theta;
            let rhs = s.tip_force * s.gamma * v.l_b() * (s.phi_f - v.phi() - s.theta).sin();
            assert!((lhs - rhs).abs() < 1e-12 * (1.0 + lhs.abs()));
            // Belt force bisects the belt segments and is the inward normal of the ellipse.
            let normal = (-(y / (b * b))).atan2(-(x / (a * a)));
            let d = (normal - s.phi_f).rem_euclid(2.0 * PI);
            assert!(d.min(2.0 * PI - d) < 1e-9);
            assert!(s.beam_angle_ratio < 1.0 && s.prbm_valid);
        }
    }
}
