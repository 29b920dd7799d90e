//! Subcommands of the `vsrehab` CLI, one module each.

pub mod demo;
pub mod kinematics;
pub mod plan;
pub mod vsm;

/// The error every subcommand returns: a message for the user (the library errors carry the details).
pub type CliResult = Result<(), Box<dyn std::error::Error>>;
