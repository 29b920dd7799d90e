#![doc = include_str!("../README.md")]
//!
//! ## This crate
//!
//! The root package re-exports the workspace crates ([`vsm_core`], [`robot_kin`], [`linarm_ctl`])
//! and holds the end-to-end planner ([`plan`]: task → IK → shaping → VSM carriage positions). The
//! `vsrehab` command line is behind the `cli` feature (on by default); a library user writes
//! `default-features = false` and gets neither clap nor serde_json.

pub use linarm_ctl;
pub use robot_kin;
pub use vsm_core;

pub mod plan;
