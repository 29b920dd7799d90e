//! vsm-core: variable-stiffness elements and their nonlinear equilibrium (work in progress, issue 3).
#![forbid(unsafe_code)]

mod calibration;
mod error;
mod quad_spring;
mod triangular;

pub use calibration::{calibrate, Calibration, CalibrationSample, Estimate};
pub use error::{SolveStatus, VsmError};
pub use quad_spring::{EncoderResolution, EstimateError, HandleEquilibrium, QuadEval, QuadSpring};
pub use triangular::TriangularSpring;
