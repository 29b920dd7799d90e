//! vsrehab: variable-stiffness rehabilitation robotics, from model to machine.
//!
//! The root package re-exports the workspace crates and holds the end-to-end planner and the `vsrehab` CLI.

pub use linarm_ctl;
pub use robot_kin;
pub use vsm_core;

pub mod plan;
