//! The one error type of robot-kin: bad input, named with its value.

use thiserror::Error;

/// Why a kinematic computation refused its input.
///
/// Every variant carries the offending value and, where one exists, the limit it broke. A failed
/// call leaves its inputs untouched. "Did not converge" is never an error: iterative solvers report
/// it as a status in their `Ok` result.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KinError {
    /// A number that must be finite is NaN or infinite.
    #[error("{what}[{index}] must be finite, got {value}")]
    NonFinite {
        /// Which argument.
        what: &'static str,
        /// Index of the component inside it (0 for a scalar).
        index: usize,
        /// The value received.
        value: f64,
    },
    /// A link length (or another length) that must be strictly positive is not.
    #[error("{name} must be > 0 m, got {value}")]
    NonPositiveLength {
        /// Which length.
        name: &'static str,
        /// The value received. Unit: \[m\].
        value: f64,
    },
    /// The target is outside the workspace shell |L1 − L2| ≤ |OP| ≤ L1 + L2.
    #[error(
        "target at |OP| = {distance} m is unreachable: the workspace is {min} m ≤ |OP| ≤ {max} m"
    )]
    Unreachable {
        /// |OP|. Unit: \[m\].
        distance: f64,
        /// |L1 − L2|. Unit: \[m\].
        min: f64,
        /// L1 + L2. Unit: \[m\].
        max: f64,
    },
    /// Fixing one elbow coordinate to `value` has no real root on the elbow circle.
    #[error(
        "no elbow on the circle has {axis} = {value} m: that coordinate spans [{min}, {max}] m"
    )]
    NoElbowRoot {
        /// The fixed coordinate, `'x'`, `'y'` or `'z'`.
        axis: char,
        /// The requested value. Unit: \[m\].
        value: f64,
        /// Smallest value of that coordinate on the circle. Unit: \[m\].
        min: f64,
        /// Largest value of that coordinate on the circle. Unit: \[m\].
        max: f64,
    },
    /// An explicit elbow point is not at distance L1 from O and L2 from P.
    #[error("elbow {elbow:?} is off the elbow circle: |OP1| − L1 = {upper_error} m, |P1P| − L2 = {fore_error} m")]
    ElbowOffCircle {
        /// The elbow received. Unit: \[m\].
        elbow: [f64; 3],
        /// |OP1| − L1. Unit: \[m\].
        upper_error: f64,
        /// |P1P| − L2. Unit: \[m\].
        fore_error: f64,
    },
    /// A solve needs an inverse that does not exist here (the configuration is singular).
    #[error("{what} is singular here (condition number {condition:e})")]
    Singular {
        /// What could not be inverted.
        what: &'static str,
        /// Its condition number (infinite when exactly singular).
        condition: f64,
    },
    /// An argument outside its documented domain (a count, a tolerance, a direction).
    #[error("{name} = {value}: {reason}")]
    InvalidArgument {
        /// Which argument.
        name: &'static str,
        /// The value received.
        value: f64,
        /// What the argument must satisfy.
        reason: &'static str,
    },
}

/// Checks every component of `v` is finite; names the first that is not.
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), KinError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(KinError::NonFinite {
            what,
            index,
            value: v[index],
        }),
    }
}
