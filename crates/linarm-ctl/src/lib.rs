//! linarm-ctl: the LINarm controller, its serial protocol, and a device simulator (issue 5).
//!
//! * Protocol types ([`Message`], [`DeviceState`], [`MotorTargets`], …) are the contract with
//!   the Arduino Due firmware (`docs/protocol.md`); encoder counts exist only there, with SI accessors.
//! * [`Link`] is the host side of the serial link over `serialport`.
//! * [`Simulator`] is the device (firmware + physics) behind a real pseudo-terminal.
//! * [`Controller`] is the pure per-tick control law (setpoints (x_e, k_d) → carriage targets through
//!   the quadrangular spring, force estimate, eq 7 admittance, the four modes); [`Safety`] the latching
//!   safety stage of pure checks ([`safety`]); [`rt_loop`] the absolute-deadline loop timing and the
//!   injectable [`Clock`]; [`Session`] runs read → update → safety → write on any [`Device`] (a
//!   [`Link`], or the lockstep [`SimDevice`]) with a crash-safe [`SessionLog`]; [`PointToPoint`]
//!   gives the reaching and hand-to-mouth exercises, [`run_bilateral`] couples two devices.
//!
//! ```
//! use linarm_ctl::{Controller, Measured, Setpoint};
//! let mut ctl = Controller::linarm_prototype()?;
//! ctl.set_setpoint(Setpoint::hold(0.40, 300.0)); // equilibrium 0.40 m, k_d = 300 N/m
//! let m = Measured { x1: 0.35, x2: 0.45, x_m: 0.41, ..Default::default() };
//! let cmd = ctl.update(&m, 1e-3); // carriage targets \[m\]
//! assert!(cmd.is_finite() && ctl.telemetry().k_q > 300.0);
//! # Ok::<(), linarm_ctl::LinarmError>(())
//! ```
#![deny(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod controller;
mod error;
mod exercise;
mod link;
mod protocol;
pub mod rt_loop;
pub mod safety;
mod session;
mod session_log;
mod sim;

pub use controller::{
    coil_length, Command, Controller, ControllerConfig, DeviceStatus, Measured, Mode, Setpoint,
    SpringModel, Telemetry, VelocityFilter, SWITCH_COUNT,
};
pub use error::{LinarmError, Result};
pub use exercise::{
    bilateral_setpoints, min_jerk, min_jerk_velocity, Coupling, Exercise, ExerciseParams,
    PointToPoint, Progress, Segment,
};
pub use link::{Link, LinkConfig, LinkEvent, LinkPhase, LinkStats, FORBIDDEN_BAUD};
pub use protocol::units::{
    handle_counts_to_m, m_to_motor_counts, motor_counts_to_m, HANDLE_INDEX_M, HANDLE_M_PER_COUNT,
    HANDLE_STROKE_M, MOTOR_M_PER_COUNT, RAIL_LENGTH_M, V2_HOME_COUNTS,
};
pub use protocol::{
    decode_body, msg_type, DeviceState, EncodedFrame, FaultReport, Faults, FrameDecoder,
    FrameFault, Hello, HelloAck, Message, MotorTargets, Nack, NackReason, Packet, PacketDecoder,
    Status, Switches, DEFAULT_STATE_PERIOD_US, DEFAULT_WATCHDOG_MS, HEADER_LEN, MAX_BODY,
    MAX_FRAME, PROTOCOL_VERSION, WATCHDOG_RANGE_MS,
};
pub use rt_loop::{
    setup_realtime, Clock, DeviceClocked, JitterStats, JitterSummary, MonotonicClock, Periodic,
    RtPolicy, RtReport, SimClock, Tick,
};
pub use safety::{Fault, Limits, Safety, SafetyCounters, SafetyOutcome, SafetyState};
pub use session::{
    measured_from_state, run_bilateral, Clocking, Device, Run, Session, SessionConfig, SessionEnd,
    SessionSummary, SimDevice, TickReport,
};
pub use session_log::{
    read_log, LogData, LogOptions, LogRecord, LogStats, LoggedFault, SessionLog, LOG_MAGIC,
};
pub use sim::{
    Direction, Encoder, FirmwareParams, FirmwareStats, PatientModel, PlantParams, ReachingProfile,
    RealtimeSim, SimConfig, SimFault, SimStats, Simulator, TrueState,
};
/// Framing primitives (COBS, CRC-16/XMODEM), public for test vectors and fuzzing.
pub mod framing {
    pub use crate::protocol::framing::{
        cobs_decode, cobs_encode, crc16, encode_frame, DecoderStats,
    };
}
