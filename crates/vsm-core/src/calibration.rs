//! Least-squares calibration of LINarm's spring parameters (k_s, l_s0, b) from measured
//! (d_q, l_q, force) samples, the dynamometer calibration Malosio et al. plan (§II footnote 1, §IV).
//!
//! Model: the external force that holds the handle at (d_q, l_q) is f_m = −f_q(d_q, l_q; k_s, l_s0, b)
//! (eqs 2 and 5). Residuals r_i = f_m(d_i, l_i; p) − F_i. Start: for a grid of b the model is linear in
//! (2 k_s, 2 k_s l_s0) and is solved in closed form (variable projection); the best grid point then
//! seeds a Gauss–Newton refinement of all three parameters (argmin). Standard uncertainties come from
//! the covariance s² (JᵀJ)⁻¹ at the optimum, with s² = RSS/(N − 3).

use crate::error::{finite, non_negative, positive, SolveStatus, VsmError};
use crate::quad_spring::QuadSpring;
use argmin::core::{Executor, Jacobian, Operator, State, TerminationReason, TerminationStatus};
use argmin::solver::gaussnewton::GaussNewton;
use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, Vector2, Vector3};

/// One calibration measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationSample {
    /// Handle displacement from the unloaded equilibrium d_q. Unit: \[m\].
    pub d_q: f64,
    /// Vertex distance l_q = x2 − x1. Unit: \[m\].
    pub l_q: f64,
    /// Measured external force on the handle f_m (positive towards +x). Unit: \[N\].
    pub force: f64,
}

/// An estimated parameter with its standard uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The least-squares estimate (unit of the parameter).
    pub value: f64,
    /// Its standard uncertainty (one standard deviation, same unit).
    pub std_uncertainty: f64,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Coil spring stiffness k_s. Unit: \[N/m\].
    pub k_s: Estimate,
    /// Coil spring free length l_s,0. Unit: \[m\].
    pub l_s0: Estimate,
    /// Half hinge distance b. Unit: \[m\].
    pub b: Estimate,
    /// Parameter covariance in the order (k_s, l_s0, b). Units: products of the parameters' units.
    pub covariance: [[f64; 3]; 3],
    /// Root-mean-square residual. Unit: \[N\].
    pub rms_residual: f64,
    /// Gauss–Newton iterations.
    pub iterations: u64,
    /// How the refinement ended.
    pub status: SolveStatus,
}

impl Calibration {
    /// A [`QuadSpring`] with the estimated parameters and the given maximum coil length `l_s_max` \[m\].
    ///
    /// # Errors
    /// As [`QuadSpring::new`].
    pub fn spring(&self, l_s_max: f64) -> Result<QuadSpring, VsmError> {
        QuadSpring::new(self.k_s.value, self.l_s0.value, self.b.value, l_s_max)
    }
}

/// Number of fitted parameters.
const P: usize = 3;
/// Gauss–Newton iteration limit.
const MAX_ITERS: u64 = 100;

/// f_t with the parameters as arguments, and its partial derivatives (∂k_s, ∂l_s0, ∂b).
fn f_t_and_grad(l_t: f64, k_s: f64, l_s0: f64, b: f64) -> (f64, [f64; 3]) {
    let l_s = l_t.hypot(b);
    let f = 2.0 * k_s * (l_s - l_s0) * l_t / l_s;
    let dk = 2.0 * (l_s - l_s0) * l_t / l_s;
    let dl0 = -2.0 * k_s * l_t / l_s;
    let db = 2.0 * k_s * l_t * l_s0 * b / (l_s * l_s * l_s);
    (f, [dk, dl0, db])
}

/// The least-squares problem handed to argmin (private adapter).
struct Fit<'a> {
    samples: &'a [CalibrationSample],
}

impl Fit<'_> {
    /// Model external force f_m = f_t(l1) − f_t(l2) and its gradient.
    fn model(s: &CalibrationSample, p: &[f64]) -> (f64, [f64; 3]) {
        let (k_s, l_s0, b) = match p {
            [a, c, d, ..] => (*a, *c, *d),
            _ => (f64::NAN, f64::NAN, f64::NAN),
        };
        let (f1, g1) = f_t_and_grad(0.5 * s.l_q + s.d_q, k_s, l_s0, b);
        let (f2, g2) = f_t_and_grad(0.5 * s.l_q - s.d_q, k_s, l_s0, b);
        (f1 - f2, [g1[0] - g2[0], g1[1] - g2[1], g1[2] - g2[2]])
    }
}

impl Operator for Fit<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, p: &Self::Param) -> Result<Self::Output, argmin::core::Error> {
        let p = p.as_slice();
        Ok(DVector::from_iterator(
            self.samples.len(),
            self.samples.iter().map(|s| Self::model(s, p).0 - s.force),
        ))
    }
}

impl Jacobian for Fit<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, p: &Self::Param) -> Result<Self::Jacobian, argmin::core::Error> {
        let p = p.as_slice();
        let mut j = DMatrix::zeros(self.samples.len(), P);
        for (mut row, s) in j.row_iter_mut().zip(self.samples) {
            let g = Self::model(s, p).1;
            for (c, v) in row.iter_mut().zip(g) {
                *c = v;
            }
        }
        Ok(j)
    }
}

/// Closed-form fit of (2k_s, 2k_s l_s0) at fixed b; returns (k_s, l_s0, rss).
fn linear_fit_at(samples: &[CalibrationSample], b: f64) -> Option<(f64, f64, f64)> {
    // f_m = A (l1 − l2) − B (l1/s1 − l2/s2), A = 2 k_s, B = 2 k_s l_s0.
    let mut ata = Matrix2::zeros();
    let mut aty = Vector2::zeros();
    let rows = samples.iter().map(|s| {
        let (l1, l2) = (0.5 * s.l_q + s.d_q, 0.5 * s.l_q - s.d_q);
        let u = l1 - l2;
        let v = -(l1 / l1.hypot(b) - l2 / l2.hypot(b));
        (Vector2::new(u, v), s.force)
    });
    for (a, y) in rows.clone() {
        ata += a * a.transpose();
        aty += a * y;
    }
    let x = ata.try_inverse()? * aty;
    let rss: f64 = rows.map(|(a, y)| (a.dot(&x) - y).powi(2)).sum();
    let (big_a, big_b) = (x.x, x.y);
    if !(big_a.is_finite() && big_b.is_finite()) || big_a == 0.0 {
        return None;
    }
    Some((0.5 * big_a, big_b / big_a, rss))
}

/// Fit (k_s, l_s0, b) to `samples` by least squares (see the module doc).
///
/// # Errors
/// Fewer than 4 samples; non-finite values; negative l_q; data with no displacement (every d_q = 0).
/// A refinement that did not converge is reported in [`Calibration::status`], not as an error.
pub fn calibrate(samples: &[CalibrationSample]) -> Result<Calibration, VsmError> {
    if samples.len() <= P {
        return Err(VsmError::TooFewSamples {
            got: samples.len(),
            need: P + 1,
        });
    }
    let mut scale = 0.0_f64;
    for s in samples {
        finite("d_q", s.d_q)?;
        non_negative("l_q", s.l_q)?;
        finite("force", s.force)?;
        scale = scale.max((0.5 * s.l_q).abs() + s.d_q.abs());
    }
    if samples.iter().all(|s| s.d_q == 0.0) {
        return Err(VsmError::DegenerateData {
            reason: "every d_q is zero: the spring force is zero whatever the parameters",
        });
    }
    positive("largest spring span in the data", scale)?;
    // Variable projection over a log grid of b in [1e-3, 10] × the largest span.
    let mut best: Option<(f64, f64, f64, f64)> = None;
    for i in 0..=120 {
        let b = scale * 10f64.powf(-3.0 + 4.0 * f64::from(i) / 120.0);
        if let Some((k_s, l_s0, rss)) = linear_fit_at(samples, b) {
            if best.is_none_or(|(_, _, _, r)| rss < r) {
                best = Some((k_s, l_s0, b, rss));
            }
        }
    }
    let Some((k0, l0, b0, _)) = best else {
        return Err(VsmError::DegenerateData {
            reason: "the samples do not determine the spring parameters",
        });
    };
    let problem = Fit { samples };
    let init = DVector::from_vec(vec![k0, l0, b0]);
    let solver = GaussNewton::new();
    let run = Executor::new(problem, solver)
        .configure(|s| s.param(init.clone()).max_iters(MAX_ITERS))
        .run();
    let (param, iterations, status) = match run {
        Ok(res) => {
            let st = res.state();
            let p = st
                .get_best_param()
                .or_else(|| st.get_param())
                .cloned()
                .unwrap_or_else(|| init.clone());
            let status = match st.get_termination_status() {
                TerminationStatus::Terminated(TerminationReason::SolverConverged)
                | TerminationStatus::Terminated(TerminationReason::TargetCostReached) => {
                    SolveStatus::Converged
                }
                TerminationStatus::Terminated(TerminationReason::MaxItersReached) => {
                    SolveStatus::MaxIterations
                }
                _ => SolveStatus::NumericalFailure,
            };
            (p, st.get_iter(), status)
        }
        Err(_) => (init, 0, SolveStatus::NumericalFailure),
    };
    let ps = match param.as_slice() {
        [k, l, b] => [*k, *l, b.abs()],
        _ => [f64::NAN; 3],
    };
    let mut jtj = Matrix3::zeros();
    let mut rss = 0.0;
    for s in samples {
        let (f, g) = Fit::model(s, &ps);
        let g = Vector3::from(g);
        jtj += g * g.transpose();
        rss += (f - s.force).powi(2);
    }
    let dof = (samples.len() - P) as f64;
    let s2 = rss / dof;
    let (cov, status) = match jtj.try_inverse() {
        Some(inv) => (inv * s2, status),
        None => (
            Matrix3::from_element(f64::NAN),
            SolveStatus::NumericalFailure,
        ),
    };
    let status = if ps.iter().all(|v| v.is_finite()) {
        status
    } else {
        SolveStatus::NumericalFailure
    };
    let diag = cov.diagonal();
    let est = |value: f64, var: f64| Estimate {
        value,
        std_uncertainty: var.max(0.0).sqrt(),
    };
    let [k_s, l_s0, b] = ps;
    Ok(Calibration {
        k_s: est(k_s, diag.x),
        l_s0: est(l_s0, diag.y),
        b: est(b, diag.z),
        covariance: cov.into(),
        rms_residual: (rss / samples.len() as f64).sqrt(),
        iterations,
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic standard-normal noise (xorshift64* + Box–Muller), no extra dependency.
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u, v) = (self.uniform(), self.uniform());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }
    }

    fn synthetic(truth: &QuadSpring, sigma: f64, seed: u64) -> Vec<CalibrationSample> {
        let mut noise = Noise(seed);
        let mut out = Vec::new();
        for i in 0..12 {
            let l_q = 0.02 * f64::from(i) + 0.01;
            for j in -6..=6 {
                let d_q = 0.004 * f64::from(j);
                if let Ok(f) = truth.estimate_force(d_q, l_q) {
                    out.push(CalibrationSample {
                        d_q,
                        l_q,
                        force: f + sigma * noise.normal(),
                    });
                }
            }
        }
        out
    }

    #[test]
    fn recovers_known_parameters_within_uncertainty() {
        let truth = QuadSpring::new(263.0, 0.0431, 0.0452, 0.1504).unwrap();
        for seed in [1_u64, 7, 12345] {
            let data = synthetic(&truth, 0.05, seed);
            let c = calibrate(&data).unwrap();
            assert!(c.status.is_converged(), "{:?}", c.status);
            for (e, t) in [
                (c.k_s, truth.k_s()),
                (c.l_s0, truth.l_s0()),
                (c.b, truth.b()),
            ] {
                assert!(e.std_uncertainty > 0.0);
                let z = (e.value - t).abs() / e.std_uncertainty;
                assert!(
                    z < 4.0,
                    "estimate {} truth {} sigma {} (z = {z})",
                    e.value,
                    t,
                    e.std_uncertainty
                );
            }
            assert!(
                (c.rms_residual - 0.05).abs() < 0.02,
                "rms {}",
                c.rms_residual
            );
            assert!(c.spring(0.1504).is_ok());
        }
    }

    #[test]
    fn exact_data_recovers_parameters_exactly() {
        let truth = QuadSpring::linarm_prototype();
        let c = calibrate(&synthetic(&truth, 0.0, 3)).unwrap();
        assert!((c.k_s.value - 250.0).abs() < 1e-6);
        assert!((c.l_s0.value - 0.0444).abs() < 1e-9);
        assert!((c.b.value - 0.0444).abs() < 1e-9);
    }

    #[test]
    fn bad_data_is_an_error() {
        let s = CalibrationSample {
            d_q: 0.0,
            l_q: 0.1,
            force: 0.0,
        };
        assert!(matches!(
            calibrate(&[s; 3]),
            Err(VsmError::TooFewSamples { .. })
        ));
        assert!(matches!(
            calibrate(&[s; 10]),
            Err(VsmError::DegenerateData { .. })
        ));
        let bad = CalibrationSample { d_q: f64::NAN, ..s };
        assert!(matches!(
            calibrate(&[bad; 10]),
            Err(VsmError::NonFinite { .. })
        ));
        let neg = CalibrationSample { l_q: -1.0, ..s };
        assert!(calibrate(&[neg; 10]).is_err());
    }

    proptest::proptest! {
        #[test]
        fn arbitrary_samples_never_panic(v in proptest::collection::vec(proptest::prelude::any::<(f64, f64, f64)>(), 0..12)) {
            let s: Vec<_> = v.into_iter().map(|(d_q, l_q, force)| CalibrationSample { d_q, l_q, force }).collect();
            let _ = calibrate(&s);
        }
    }
}
