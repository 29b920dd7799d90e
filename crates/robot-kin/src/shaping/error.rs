//! Bad input to the stiffness-shaping optimiser, named with its value.

use crate::error::KinError;
use thiserror::Error;

/// Why a shaping call refused its input.
///
/// Found before any iteration; a failed call changes nothing. Infeasible or non-converged solves are
/// not errors: they are a [`Status`](super::Status) in the `Ok` result.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ShapingError {
    /// A Jacobian entry is NaN or infinite.
    #[error("jacobian[({row}, {col})] must be finite, got {value}")]
    NonFiniteJacobian {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The value received.
        value: f64,
    },
    /// The Jacobian does not have full row rank 3: no compliance choice makes C_g invertible.
    #[error(
        "jacobian is rank deficient: σmin/σmax = {ratio:e} (smallest singular value {sigma_min:e})"
    )]
    RankDeficient {
        /// Smallest singular value of J.
        sigma_min: f64,
        /// σmin/σmax.
        ratio: f64,
    },
    /// The compliance bounds are not 0 < c_min ≤ c_max < ∞.
    #[error("compliance bounds must satisfy 0 < c_min ≤ c_max < ∞, got c_min = {c_min}, c_max = {c_max}")]
    InvalidBounds {
        /// Lower bound received. Unit: \[rad/(N·m)\].
        c_min: f64,
        /// Upper bound received. Unit: \[rad/(N·m)\].
        c_max: f64,
    },
    /// The path tangent is zero or not finite.
    #[error("tangent must be a finite non-zero vector, got {tangent:?}")]
    InvalidTangent {
        /// The tangent received.
        tangent: [f64; 3],
    },
    /// An option (a weight, a grid size, a count) is outside its domain.
    #[error("{name} = {value}: {reason}")]
    InvalidOption {
        /// Which option.
        name: &'static str,
        /// The value received.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// A name (objective, mode, elbow placement) that is not one of the known ones.
    #[error("unknown {what} '{name}' (expected {expected})")]
    UnknownName {
        /// What was being named.
        what: &'static str,
        /// The name received.
        name: String,
        /// The names accepted.
        expected: &'static str,
    },
    /// The kinematics refused a waypoint (unreachable, non-finite, singular).
    #[error("waypoint {index}: {source}")]
    Kinematics {
        /// Index of the waypoint.
        index: usize,
        /// The kinematic error.
        source: KinError,
    },
}
