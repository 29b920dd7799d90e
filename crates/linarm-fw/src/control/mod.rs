//! The LINarm control code, no_std, shared by the host (`linarm-ctl` re-exports it: the
//! host-closed TARGETS mode runs it on the host) and the firmware (the device-side 1 kHz loop):
//! the value types ([`types`]), the fault list ([`fault`]), the per-tick controller
//! ([`controller`]: force estimate from (d_q, l_q), stiffness split, the series virtual spring of
//! Malosio et al. eq 7, the modes) and the safety stage ([`safety`]: pure limit checks, latching
//! supervisor).

pub mod controller;
pub mod error;
pub mod fault;
pub mod safety;
pub mod types;

pub use controller::{Controller, ControllerConfig, SpringModel, VelocityFilter};
pub use error::ControlError;
pub use fault::{Fault, Quantity};
pub use safety::{Limits, Safety};
pub use types::{Command, DeviceStatus, Measured, Mode, Setpoint, Telemetry, SWITCH_COUNT};
