//! vsm-core: variable-stiffness elements and their nonlinear equilibrium (work in progress, issue 3).
#![forbid(unsafe_code)]

mod belt_idler;
mod calibration;
mod design;
mod elastica;
mod error;
mod prbm;
mod presets;
mod quad_spring;
mod roots;
mod triangular;

pub use belt_idler::{
    BeltIdlerVsm, DlSolution, ExactState, JointStiffness, JointStiffnessRange, PrbmError, VsmState,
};
pub use calibration::{calibrate, Calibration, CalibrationSample, Estimate};
pub use design::{DesignPoint, DesignSweep};
pub use elastica::{
    elastica_shooting, elastica_tip_for_angle, elastica_tip_for_load, ElasticaSolution, ElasticaTip,
};
pub use error::{SolveStatus, VsmError};
pub use prbm::{
    gamma, gamma_slope, howell_load_ratio, k_theta, k_theta_slope, n_in_fit_range, theta_max,
};
pub use presets::{PaperClaims, PresetSummary, VsmPreset, VsmRow};
pub use quad_spring::{EncoderResolution, EstimateError, HandleEquilibrium, QuadEval, QuadSpring};
pub use triangular::TriangularSpring;
