//! The belt–idler–beam variable-stiffness mechanism of Nelson, Nouaille & Poisson (2020), §6,
//! eqs (24)–(39), with Howell's PRBM, the exact elastica, and the joint torque–deflection map.
//!
//! Frame (paper Fig. 5, ARCHITECTURE.md §4.1): input pulley centre at (−c, 0), output pulley at (+c, 0);
//! the idler centre P lies on the ellipse with foci (±c, 0), semi-minor axis b_e = L_b sin φ (eq. 24)
//! and semi-major axis a_e = √(c² + b_e²) (eq. 25), x²/a_e² + y²/b_e² = 1 (eq. 29). The beam base sits
//! on the lead-screw carriage at (dl, 0) and the undeflected beam points at angle φ from +x, so at
//! dl = −L_b cos φ ([`BeltIdlerVsm::neutral_dl`]) the undeflected tip is the top of the ellipse and the
//! beam carries no preload. Θ is the PRB angle, counter-clockwise positive (negative when the beam is
//! pushed down, as in the paper).

use crate::elastica::tip_for_angle_raw;
use crate::error::{finite, positive, SolveStatus, VsmError};
use crate::prbm::{
    gamma, gamma_slope, howell_load_ratio, k_theta, k_theta_slope, n_in_fit_range, theta_max,
};
use crate::roots::brent;
use core::f64::consts::PI;

/// The belt–idler–beam VSM (Nelson et al. 2020, §6). Lengths in \[m\], EI in \[N·m²\] (the paper's
/// examples are unitless: any consistent unit system works).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeltIdlerVsm {
    /// Half spacing of the pulley centres c (focal distance of the ellipse). Unit: \[m\].
    c: f64,
    /// Beam length L_b. Unit: \[m\].
    l_b: f64,
    /// Undeflected beam angle φ from +x. Unit: \[rad\].
    phi: f64,
    /// Flexural rigidity EI of the beam. Unit: \[N·m²\].
    ei: f64,
    /// Pulley radius r. Unit: \[m\].
    pulley_radius: f64,
    /// Ellipse semi-minor axis b_e = L_b sin φ (eq. 24). Unit: \[m\].
    b_e: f64,
    /// Ellipse semi-major axis a_e = √(c² + b_e²) (eq. 25). Unit: \[m\].
    a_e: f64,
    /// sin φ, cos φ (cached).
    sc_phi: (f64, f64),
}

/// The PRBM equilibrium at one carriage position ([`BeltIdlerVsm::state`]). Field names follow
/// `python-api.md`.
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

/// The same equilibrium with the exact elastica ([`BeltIdlerVsm::state_exact`]).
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
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrbmError {
    /// |F_PRBM − F_exact| / F_exact (0 where both vanish). Dimensionless.
    pub tip_force: f64,
    /// |P_PRBM − P_exact| / |P_exact − undeflected tip| (0 where both vanish). Dimensionless.
    pub idler: f64,
}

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

/// The carriage position that gives a target joint stiffness ([`BeltIdlerVsm::dl_for_joint_stiffness`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlSolution {
    /// Carriage position. Unit: \[m\].
    pub dl: f64,
    /// The joint stiffness reached there. Unit: \[N·m/rad\].
    pub stiffness: f64,
    /// Function evaluations of the root search.
    pub evaluations: u32,
    /// How the root search ended.
    pub status: SolveStatus,
}

/// Iteration limit of the γ ↔ n and φ_F fixed points.
const MAX_FP_ITER: u32 = 100;
/// Fixed-point tolerance on γ (ARCHITECTURE.md §4.1) and on φ_F.
const FP_TOL: f64 = 1e-12;
/// Scan step for the nearest circle–ellipse intersection.
const SCAN_STEP: f64 = 0.02;

/// Geometry of one solve: the carriage position and the (possibly shrunk) ellipse.
#[derive(Debug, Clone, Copy)]
struct Setup {
    dl: f64,
    a: f64,
    b2: f64,
}

/// Derived quantities at a converged point, shared by the state and its derivative.
#[derive(Debug, Clone, Copy)]
struct Point {
    theta: f64,
    gamma: f64,
    x: f64,
    y: f64,
    phi_l: f64,
    phi_r: f64,
    phi_f: f64,
    n: f64,
}

impl BeltIdlerVsm {
    /// A VSM with pulley half-spacing `c` \[m\], beam length `l_b` \[m\], undeflected beam angle `phi`
    /// \[rad\] ∈ (0, π), flexural rigidity `ei` \[N·m²\] and pulley radius `pulley_radius` \[m\].
    ///
    /// # Errors
    /// Non-finite or non-positive lengths/rigidity, φ outside (0, π).
    pub fn new(c: f64, l_b: f64, phi: f64, ei: f64, pulley_radius: f64) -> Result<Self, VsmError> {
        positive("c", c)?;
        positive("l_b", l_b)?;
        positive("ei", ei)?;
        positive("pulley_radius", pulley_radius)?;
        finite("phi", phi)?;
        if !(phi > 0.0 && phi < PI) {
            return Err(VsmError::OutOfRange {
                name: "phi",
                value: phi,
                min: 0.0,
                max: PI,
            });
        }
        Ok(Self::new_unvalidated(c, l_b, phi, ei, pulley_radius))
    }

    /// A VSM from parameters already known to be valid (the named presets).
    pub(crate) fn new_unvalidated(c: f64, l_b: f64, phi: f64, ei: f64, pulley_radius: f64) -> Self {
        let b_e = l_b * phi.sin();
        Self {
            c,
            l_b,
            phi,
            ei,
            pulley_radius,
            b_e,
            a_e: c.hypot(b_e),
            sc_phi: phi.sin_cos(),
        }
    }

    /// Half spacing of the pulleys c. Unit: \[m\].
    #[must_use]
    pub fn c(&self) -> f64 {
        self.c
    }
    /// Beam length L_b. Unit: \[m\].
    #[must_use]
    pub fn l_b(&self) -> f64 {
        self.l_b
    }
    /// Undeflected beam angle φ. Unit: \[rad\].
    #[must_use]
    pub fn phi(&self) -> f64 {
        self.phi
    }
    /// Flexural rigidity EI. Unit: \[N·m²\].
    #[must_use]
    pub fn ei(&self) -> f64 {
        self.ei
    }
    /// Pulley radius r. Unit: \[m\].
    #[must_use]
    pub fn pulley_radius(&self) -> f64 {
        self.pulley_radius
    }
    /// Ellipse semi-axes (a_e, b_e) (eqs 24–25). Unit: \[m\].
    #[must_use]
    pub fn ellipse(&self) -> (f64, f64) {
        (self.a_e, self.b_e)
    }
    /// The carriage position with no beam preload, dl = −L_b cos φ. Unit: \[m\].
    #[must_use]
    pub fn neutral_dl(&self) -> f64 {
        -self.l_b * self.phi.cos()
    }

    fn setup(&self, dl: f64, delta: f64) -> Result<Setup, VsmError> {
        finite("dl", dl)?;
        finite("delta", delta)?;
        // A relative rotation Δ shortens the idler-side belt path by rΔ: 2a → 2a − rΔ.
        let a = self.a_e - 0.5 * self.pulley_radius * delta;
        if a <= self.c {
            let d_max = 2.0 * (self.a_e - self.c) / self.pulley_radius;
            return Err(VsmError::OutOfRange {
                name: "delta",
                value: delta,
                min: f64::NEG_INFINITY,
                max: d_max,
            });
        }
        Ok(Setup {
            dl,
            a,
            b2: (a - self.c) * (a + self.c),
        })
    }

    fn no_intersection(&self, dl: f64) -> VsmError {
        VsmError::NoIntersection {
            dl,
            a_e: self.a_e,
            b_e: self.b_e,
            dl_min: -(self.a_e + self.l_b),
            dl_max: self.a_e + self.l_b,
        }
    }

    /// Idler on the PRB circle at angle Θ for γ (eqs 26–27, 30–31).
    #[inline]
    fn prb_point(&self, s: &Setup, theta: f64, g: f64) -> (f64, f64) {
        let (sp, cp) = self.sc_phi;
        let (sq, cq) = (self.phi + theta).sin_cos();
        (
            s.dl + (1.0 - g) * self.l_b * cp + g * self.l_b * cq,
            (1.0 - g) * self.l_b * sp + g * self.l_b * sq,
        )
    }

    /// H(Θ) = h(P(Θ, γ)) and dH/dΘ.
    #[inline]
    fn h_and_slope(&self, s: &Setup, theta: f64, g: f64) -> (f64, f64) {
        let (sp, cp) = self.sc_phi;
        let (sq, cq) = (self.phi + theta).sin_cos();
        let r = g * self.l_b;
        let x = s.dl + (self.l_b - r) * cp + r * cq;
        let y = (self.l_b - r) * sp + r * sq;
        let (ia2, ib2) = (1.0 / (s.a * s.a), 1.0 / s.b2);
        (
            x * x * ia2 + y * y * ib2 - 1.0,
            2.0 * r * (-x * ia2 * sq + y * ib2 * cq),
        )
    }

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

    #[inline]
    fn h(s: &Setup, x: f64, y: f64) -> f64 {
        x * x / (s.a * s.a) + y * y / s.b2 - 1.0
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

    /// Belt angles and Howell's n at the idler point (eqs 32–35 with atan2).
    fn belt_at(&self, x: f64, y: f64) -> (f64, f64, f64, f64) {
        let phi_l = y.atan2(x + self.c);
        let phi_r = y.atan2(x - self.c);
        let phi_f = 0.5 * (phi_l + phi_r) + PI;
        let (n, _) = howell_load_ratio(phi_f.cos(), phi_f.sin(), self.phi);
        (phi_l, phi_r, phi_f, n)
    }

    /// The γ ↔ n fixed point; returns the converged point, iterations and status.
    fn solve_point(&self, s: &Setup) -> Result<(Point, u32, SolveStatus), VsmError> {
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

    fn state_from(&self, s: &Setup, p: &Point, iterations: u32, status: SolveStatus) -> VsmState {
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
        let dl = s.dl;
        let (p, it, st) = self.solve_point(s)?;
        let prbm = self.state_from(s, &p, it, st);
        let (sp, cp) = self.phi.sin_cos();
        let base_tip = (dl + self.l_b * cp, self.l_b * sp);
        if p.theta == 0.0 {
            return Ok(ExactState {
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
            });
        }
        // Howell frame of the beam: u along the beam, side = deflection side.
        let mut phi_f = p.phi_f;
        // θ₀ ≈ c_θ |Θ| (prbm.md §1.4) as the first guess.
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
        Ok(ExactState {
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
        })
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

    /// Joint torque τ(Δ) = T r (ARCHITECTURE.md §4.1): a relative rotation Δ \[rad\] of the output vs the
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
        finite("dl_min", dl_min)?;
        finite("dl_max", dl_max)?;
        if dl_min >= dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: dl_min,
                max: dl_max,
            });
        }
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

    /// Inverse map: a carriage position in \[`dl_min`, `dl_max`\] whose joint stiffness dτ/dΔ equals
    /// `k` \[N·m/rad\], by Brent's method on a monotone branch.
    ///
    /// dτ/dΔ is not monotone in dl: it peaks a little to the right of the neutral position (the belt is
    /// flattest at the top of the ellipse) and falls on both sides. The interval is sampled at 33
    /// points to locate the peak; the search runs on the branch right of the peak,
    /// \[dl_peak, dl_max\] (the longer, falling branch in the paper's presets), when `k` lies in its
    /// range, else on the left branch \[dl_min, dl_peak\].
    ///
    /// # Errors
    /// Non-finite input, empty interval, any sampled dl without an equilibrium, or
    /// [`VsmError::JointStiffnessOutOfRange`] when neither branch reaches `k`.
    pub fn dl_for_joint_stiffness(
        &self,
        k: f64,
        dl_min: f64,
        dl_max: f64,
    ) -> Result<DlSolution, VsmError> {
        finite("k", k)?;
        finite("dl_min", dl_min)?;
        finite("dl_max", dl_max)?;
        if dl_min >= dl_max {
            return Err(VsmError::EmptyInterval {
                name: "dl",
                min: dl_min,
                max: dl_max,
            });
        }
        const SAMPLES: u32 = 33;
        let mut peak = (dl_min, f64::NEG_INFINITY);
        let (mut k_lo_end, mut k_hi_end) = (f64::NAN, f64::NAN);
        let mut overall = (f64::INFINITY, f64::NEG_INFINITY);
        for i in 0..SAMPLES {
            let dl = dl_min + (dl_max - dl_min) * f64::from(i) / f64::from(SAMPLES - 1);
            let kk = self.joint_stiffness(dl)?.stiffness;
            if i == 0 {
                k_lo_end = kk;
            }
            k_hi_end = kk;
            overall = (overall.0.min(kk), overall.1.max(kk));
            if kk > peak.1 {
                peak = (dl, kk);
            }
        }
        let f = |d: f64| {
            self.joint_stiffness(d)
                .map_or(f64::NAN, |j| j.stiffness - k)
        };
        let within = |a: f64, b: f64| k >= a.min(b) && k <= a.max(b);
        let branch = if within(peak.1, k_hi_end) {
            Some((peak.0, dl_max))
        } else if within(k_lo_end, peak.1) {
            Some((dl_min, peak.0))
        } else {
            None
        };
        let Some((a, b)) = branch else {
            return Err(VsmError::JointStiffnessOutOfRange {
                k,
                min: overall.0,
                max: overall.1,
            });
        };
        if a == b {
            return Ok(DlSolution {
                dl: a,
                stiffness: peak.1,
                evaluations: 0,
                status: SolveStatus::Converged,
            });
        }
        match brent(f, a, b, 1e-12 * (1.0 + dl_max.abs()), 200) {
            Some(r) => Ok(DlSolution {
                dl: r.x,
                stiffness: f(r.x) + k,
                evaluations: r.evaluations,
                status: r.status,
            }),
            None => Ok(DlSolution {
                dl: f64::NAN,
                stiffness: f64::NAN,
                evaluations: 0,
                status: SolveStatus::NumericalFailure,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_4;
    use proptest::prelude::*;

    fn fig8() -> BeltIdlerVsm {
        BeltIdlerVsm::new(10.0, 2.0, FRAC_PI_4, 3.0, 1.0).unwrap()
    }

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
            // prbm.md §4: force-driven PRBM error up to ~6 % of the load.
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
            // prbm.md §4: a K_Θ error of a few per cent feeds directly into the stiffness.
            assert!(
                (p.stiffness - e.stiffness).abs() / e.stiffness < 0.06,
                "dl {dl}: {p:?} vs {e:?}"
            );
            let t = v.joint_torque_exact(dl, 0.0).unwrap();
            assert!((t - e.torque).abs() < 1e-12);
        }
    }

    #[test]
    fn out_of_reach_carriage_is_an_error() {
        let v = fig8();
        assert!(matches!(
            v.state(100.0),
            Err(VsmError::NoIntersection { .. })
        ));
        assert!(matches!(v.state(f64::NAN), Err(VsmError::NonFinite { .. })));
        assert!(BeltIdlerVsm::new(10.0, -2.0, 0.5, 3.0, 1.0).is_err());
        assert!(BeltIdlerVsm::new(10.0, 2.0, 0.0, 3.0, 1.0).is_err());
        assert!(v.joint_torque(0.0, 1e3).is_err());
    }

    #[test]
    fn slack_belt_at_neutral_for_negative_delta() {
        let v = fig8();
        assert_eq!(v.joint_torque(v.neutral_dl(), -1e-3).unwrap(), 0.0);
        assert!(v.joint_torque(v.neutral_dl(), 1e-3).unwrap() > 0.0);
    }

    #[test]
    fn inverse_map_round_trip() {
        let v = fig8();
        let r = v.joint_stiffness_range(v.neutral_dl(), 7.0, 20).unwrap();
        assert!(r.k_min < r.k_max);
        for frac in [0.1, 0.5, 0.9] {
            let k = r.k_min + frac * (r.k_max - r.k_min);
            let sol = v.dl_for_joint_stiffness(k, -2.0, 7.0).unwrap();
            assert!(sol.status.is_converged());
            assert!((v.joint_stiffness(sol.dl).unwrap().stiffness - k).abs() < 1e-8 * k);
        }
        // Values between k(neutral) and the peak (right of neutral) are reachable too.
        let peak = v.joint_stiffness_range(-2.0, 7.0, 91).unwrap();
        let k_neutral = v.joint_stiffness(v.neutral_dl()).unwrap().stiffness;
        let k = 0.5 * (k_neutral + peak.k_max);
        let sol = v.dl_for_joint_stiffness(k, -2.0, 7.0).unwrap();
        assert!((v.joint_stiffness(sol.dl).unwrap().stiffness - k).abs() < 1e-8 * k);
        assert!(matches!(
            v.dl_for_joint_stiffness(1e6, -2.0, 7.0),
            Err(VsmError::JointStiffnessOutOfRange { .. })
        ));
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

        #[test]
        fn arbitrary_input_never_panics(
            c in any::<f64>(), l_b in any::<f64>(), phi in any::<f64>(), ei in any::<f64>(),
            dl in any::<f64>(), delta in any::<f64>(), k in any::<f64>(),
        ) {
            let v = fig8();
            let _ = v.state(dl);
            let _ = v.joint_torque(dl, delta);
            let _ = v.dl_for_joint_stiffness(k, dl, delta);
            let _ = v.joint_stiffness_range(dl, delta, 3);
            let _ = v.joint_torque_exact(dl, delta);
            if let Ok(w) = BeltIdlerVsm::new(c, l_b, phi, ei, 1.0) {
                let _ = w.state(dl);
                let _ = w.state_exact(dl);
                let _ = w.joint_stiffness_exact(dl);
            }
        }

        #[test]
        fn reasonable_geometry_never_panics(
            l_b in 0.5..6.0f64, phi in 0.01..3.1f64, dl in -20.0..20.0f64,
        ) {
            let v = BeltIdlerVsm::new(10.0, l_b, phi, 3.0, 1.0).unwrap();
            if let Ok(s) = v.state(dl) {
                prop_assert!(s.theta.is_finite());
            }
            let _ = v.state_exact(dl);
            let _ = v.joint_stiffness(dl);
        }
    }
}
