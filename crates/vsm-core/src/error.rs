//! The crate's one error type and the solver status shared by every iterative solve.

/// Why a model call refused its input.
///
/// Every variant carries the offending value and the limit it broke. Bad input is found before any
/// iteration starts; a solve that ran but did not converge is *not* an error, it is a
/// [`SolveStatus`] inside an `Ok` result.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VsmError {
    /// An input was NaN or infinite.
    #[error("{name} must be finite, got {value}")]
    NonFinite {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// An input had to be strictly positive.
    #[error("{name} must be > 0, got {value}")]
    NotPositive {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// An input had to be non-negative.
    #[error("{name} must be >= 0, got {value}")]
    Negative {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// An input was outside its admissible interval.
    #[error("{name} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Which input.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Lower limit (inclusive).
        min: f64,
        /// Upper limit (inclusive).
        max: f64,
    },
    /// A coil spring of a LINarm triangular spring would be longer than its maximum length.
    #[error("coil spring length {length} m exceeds its maximum length {max} m")]
    SpringOverExtended {
        /// The coil spring length the input implies. Unit: \[m\].
        length: f64,
        /// The maximum admissible length l_s,max. Unit: \[m\].
        max: f64,
    },
    /// A LINarm stiffness set-point the quadrangular spring cannot produce at d_q = 0.
    #[error("stiffness {k_q} N/m is outside the reachable range [{min}, {max}] N/m")]
    StiffnessOutOfRange {
        /// The requested stiffness. Unit: \[N/m\].
        k_q: f64,
        /// The smallest reachable stiffness (l_q = 0). Unit: \[N/m\].
        min: f64,
        /// The largest reachable stiffness (coil springs at l_s,max). Unit: \[N/m\].
        max: f64,
    },
    /// The external force on the LINarm handle exceeds what the springs can balance within their stroke.
    #[error("external force {force} N is outside the balanceable range [{min}, {max}] N")]
    ForceBeyondStroke {
        /// The external force given. Unit: \[N\].
        force: f64,
        /// The most negative balanceable force. Unit: \[N\].
        min: f64,
        /// The most positive balanceable force. Unit: \[N\].
        max: f64,
    },
    /// Too few samples for a calibration (the fit needs more samples than parameters).
    #[error("calibration needs at least {need} samples, got {got}")]
    TooFewSamples {
        /// Samples given.
        got: usize,
        /// Samples needed.
        need: usize,
    },
    /// The calibration samples do not excite the model (for example every d_q is zero).
    #[error("calibration data are degenerate: {reason}")]
    DegenerateData {
        /// What is missing from the data.
        reason: &'static str,
    },
    /// The beam-tip circle (PRBM) or the elastica tip path does not meet the belt ellipse at this
    /// carriage position.
    #[error("carriage position dl = {dl}: the beam tip cannot reach the belt ellipse (semi-axes {a_e} x {b_e}); admissible dl is about [{dl_min}, {dl_max}]")]
    NoIntersection {
        /// The carriage position. Unit: \[m\].
        dl: f64,
        /// Semi-major axis of the belt ellipse. Unit: \[m\].
        a_e: f64,
        /// Semi-minor axis of the belt ellipse. Unit: \[m\].
        b_e: f64,
        /// A conservative lower limit of dl (tip circle of radius L_b). Unit: \[m\].
        dl_min: f64,
        /// A conservative upper limit of dl. Unit: \[m\].
        dl_max: f64,
    },
    /// A target joint stiffness outside what the admissible carriage range can produce.
    #[error("joint stiffness {k} N·m/rad is outside the reachable range [{min}, {max}] N·m/rad")]
    JointStiffnessOutOfRange {
        /// The requested stiffness. Unit: \[N·m/rad\].
        k: f64,
        /// The smallest reachable stiffness. Unit: \[N·m/rad\].
        min: f64,
        /// The largest reachable stiffness. Unit: \[N·m/rad\].
        max: f64,
    },
    /// The sampled joint stiffness is not monotone between its extremes, so the inverse map would
    /// not be single-valued there.
    #[error("joint stiffness is not monotone on the carriage branch [{dl_min}, {dl_max}] (turns near dl = {dl_turn})")]
    NonMonotoneBranch {
        /// Lower end of the branch. Unit: \[m\].
        dl_min: f64,
        /// Upper end of the branch. Unit: \[m\].
        dl_max: f64,
        /// A sample where the monotonicity breaks. Unit: \[m\].
        dl_turn: f64,
    },
    /// An interval whose lower end is not below its upper end.
    #[error("{name}: empty interval [{min}, {max}]")]
    EmptyInterval {
        /// Which interval.
        name: &'static str,
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
}

/// How an iterative solve ended. Carried inside `Ok` results: check it before trusting the numbers.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum SolveStatus {
    /// The tolerance was met.
    Converged,
    /// The iteration limit was reached before the tolerance; the result is the last iterate.
    MaxIterations,
    /// The iteration stopped on a numerical failure (singular matrix, non-finite iterate); the result is
    /// the last good iterate.
    NumericalFailure,
}

impl SolveStatus {
    /// `true` for [`SolveStatus::Converged`].
    #[must_use]
    pub fn is_converged(self) -> bool {
        matches!(self, SolveStatus::Converged)
    }
}

impl core::fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let s = match self {
            SolveStatus::Converged => "converged",
            SolveStatus::MaxIterations => "max-iterations",
            SolveStatus::NumericalFailure => "numerical-failure",
        };
        f.write_str(s)
    }
}

/// `Err(NonFinite)` unless `value` is finite.
#[inline]
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, VsmError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(VsmError::NonFinite { name, value })
    }
}

/// `Err` unless `value` is finite and > 0.
#[inline]
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, VsmError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(VsmError::NotPositive { name, value })
    }
}

/// `Err` unless `value` is finite and >= 0.
#[inline]
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, VsmError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(VsmError::Negative { name, value })
    }
}

#[cfg(feature = "std")]
/// A finite, non-empty carriage interval \[`dl_min`, `dl_max`\] (`dl_min` < `dl_max`).
pub(crate) fn dl_interval(dl_min: f64, dl_max: f64) -> Result<(), VsmError> {
    finite("dl_min", dl_min)?;
    finite("dl_max", dl_max)?;
    if dl_min >= dl_max {
        return Err(VsmError::EmptyInterval {
            name: "dl",
            min: dl_min,
            max: dl_max,
        });
    }
    Ok(())
}
