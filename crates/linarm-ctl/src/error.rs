//! The crate's one error type.

use std::path::PathBuf;

/// Every error `linarm-ctl` returns.
///
/// Struct variants carry the offending value and, where there is one, the limit.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinarmError {
    /// 1200 baud resets (and can erase) an Arduino Due: the host refuses it.
    #[error("baud rate {baud} refused: opening an Arduino Due at 1200 baud resets/erases it")]
    ForbiddenBaud {
        /// The requested baud rate. Unit: \[bit/s\].
        baud: u32,
    },
    /// A baud rate outside what the link supports.
    #[error("baud rate {baud} outside [{min}, {max}]")]
    BaudOutOfRange {
        /// The requested baud rate. Unit: \[bit/s\].
        baud: u32,
        /// Lowest accepted. Unit: \[bit/s\].
        min: u32,
        /// Highest accepted. Unit: \[bit/s\].
        max: u32,
    },
    /// The serial port could not be opened.
    #[error("cannot open serial port {path:?}: {reason}")]
    Open {
        /// The path that was resolved and opened.
        path: PathBuf,
        /// What the OS or `serialport` said.
        reason: String,
    },
    /// The link is down (any I/O error, or liveness lost). Reconnect with `Link::reconnect`.
    #[error("link disconnected: {reason}")]
    Disconnected {
        /// What happened.
        reason: String,
    },
    /// No new state for too long: the link is stale (device silent, stalled or rebooted).
    #[error("link stale: no new state for {silent_s} s (limit {limit_s} s)")]
    Stale {
        /// Silence so far. Unit: \[s\].
        silent_s: f64,
        /// The liveness limit (state periods × period). Unit: \[s\].
        limit_s: f64,
    },
    /// The device did not answer the hello in time.
    #[error("handshake timed out after {waited_s} s")]
    HandshakeTimeout {
        /// How long the host waited. Unit: \[s\].
        waited_s: f64,
    },
    /// The device speaks another protocol version.
    #[error("protocol version mismatch: host {host}, device {device}")]
    VersionMismatch {
        /// The host's protocol version.
        host: u16,
        /// The device's protocol version.
        device: u16,
    },
    /// A frame or payload could not be decoded.
    #[error("bad frame: {reason}")]
    BadFrame {
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A payload of the wrong length for its message type.
    #[error("message type {msg_type:#04x}: payload {len} bytes, expected {expected}")]
    PayloadLength {
        /// The message type byte.
        msg_type: u8,
        /// The received payload length. Unit: \[byte\].
        len: usize,
        /// The length this type needs. Unit: \[byte\].
        expected: usize,
    },
    /// An unknown message type byte.
    #[error("unknown message type {msg_type:#04x}")]
    UnknownMessage {
        /// The message type byte.
        msg_type: u8,
    },
    /// A frame larger than the protocol's maximum.
    #[error("frame of {len} bytes exceeds the maximum of {max}")]
    FrameTooLong {
        /// The frame length. Unit: \[byte\].
        len: usize,
        /// The maximum. Unit: \[byte\].
        max: usize,
    },
    /// A position that does not fit the wire's encoder range, or is not finite.
    #[error("position {value_m} m cannot be encoded (range [{min_m}, {max_m}] m)")]
    PositionOutOfRange {
        /// The requested position. Unit: \[m\].
        value_m: f64,
        /// Lowest encodable. Unit: \[m\].
        min_m: f64,
        /// Highest encodable. Unit: \[m\].
        max_m: f64,
    },
    /// A simulator parameter is invalid.
    #[error("invalid simulator parameter {name}: {value}")]
    SimParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The simulator's pseudo-terminal or symlink could not be set up.
    #[error("simulator pty: {reason}")]
    Pty {
        /// What failed.
        reason: String,
    },
    /// A controller configuration value is invalid (controller.rs).
    #[error("invalid controller parameter {name}: {value}")]
    ControllerParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An exercise or session parameter is invalid (exercise.rs, session.rs).
    #[error("invalid exercise parameter {name}: {value}")]
    ExerciseParameter {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter outside its documented range (the runner's, the CLI's and Python's input
    /// validation): names the value and the limits.
    #[error("{name} = {value} {unit} is outside [{min}, {max}] {unit}: {why}")]
    OutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Lowest accepted.
        min: f64,
        /// Highest accepted.
        max: f64,
        /// The unit of all three.
        unit: &'static str,
        /// Why the range is what it is.
        why: &'static str,
    },
    /// A baud rate too low for the state stream the controller needs.
    #[error(
        "baud rate {baud} carries at most {max_rate_hz:.0} states/s of {frame_bytes} bytes; the \
         controller needs {needed_hz:.0} states/s: use {min_baud} baud or more"
    )]
    BaudTooLow {
        /// The requested baud rate. Unit: \[bit/s\].
        baud: u32,
        /// A state frame on the wire. Unit: \[byte\].
        frame_bytes: u32,
        /// The most states per second it carries (8N1, 50 % margin). Unit: \[Hz\].
        max_rate_hz: f64,
        /// The state rate needed. Unit: \[Hz\].
        needed_hz: f64,
        /// The lowest baud rate that carries it. Unit: \[bit/s\].
        min_baud: u32,
    },
    /// A path the program would have to replace is already there (it never deletes a file it did
    /// not create).
    #[error("{path:?} already exists: remove it or choose another path")]
    PathExists {
        /// The path.
        path: PathBuf,
    },
    /// Clearing the e-stop needs the device's current challenge, from a state of this session.
    #[error(
        "cannot clear the e-stop yet: no state received on this connection (the challenge to \
         answer comes in the state stream); wait for a state and retry"
    )]
    NoChallenge,
    /// Another error of the wire layer (`linarm_proto::ProtocolError`).
    #[error("protocol: {reason}")]
    Protocol {
        /// What the protocol layer said.
        reason: String,
    },
    /// An unknown exercise name.
    #[error("unknown exercise {name:?}: expected reaching or hand_to_mouth")]
    UnknownExercise {
        /// The name given.
        name: String,
    },
    /// An unknown exercise mode name.
    #[error("unknown mode {name:?} (passive, assistive, resistive, corrective)")]
    UnknownMode {
        /// The name given.
        name: String,
    },
    /// The safety stage tripped: the device was stopped and disabled, the fault is latched.
    #[error("safety stop: {fault}")]
    SafetyTrip {
        /// The fault.
        fault: crate::fault::Fault,
    },
    /// Enable refused: a fault is latched until the operator re-enables explicitly.
    #[error("fault latched ({fault}): explicit re-enable required")]
    FaultLatched {
        /// The latched fault.
        fault: crate::fault::Fault,
    },
    /// The session log could not be written or read.
    #[error("session log {path:?}: {reason}")]
    Log {
        /// The log file.
        path: PathBuf,
        /// What failed.
        reason: String,
    },
    /// A session log line could not be parsed.
    #[error("session log line {line}: {reason}")]
    LogParse {
        /// Line number (1-based).
        line: usize,
        /// Why.
        reason: String,
    },
    /// Homing did not finish in time (session.rs).
    #[error("homing did not finish within {waited_s} s")]
    HomingTimeout {
        /// How long the host waited. Unit: \[s\].
        waited_s: f64,
    },
    /// The operator stopped the session (its stop flag, e.g. from Ctrl-C) before a run started
    /// (session.rs: homing); the device was left disabled.
    #[error("stopped by the operator during {during} (device disabled)")]
    Stopped {
        /// What was interrupted.
        during: &'static str,
    },
    /// A feature this platform does not have (the pty simulator off Unix).
    #[error("{what} (this is {os})")]
    Unsupported {
        /// What is missing, and where it is available.
        what: &'static str,
        /// This platform (`std::env::consts::OS`).
        os: &'static str,
    },
    /// Real-time set-up (SCHED_FIFO, mlockall) failed under an enforcing policy.
    #[error("real-time set-up: {what} failed (errno {errno})")]
    Realtime {
        /// What was attempted.
        what: &'static str,
        /// The OS error number.
        errno: i32,
    },
}

/// `Result` with [`LinarmError`].
pub type Result<T> = std::result::Result<T, LinarmError>;

impl From<linarm_fw::control::ControlError> for LinarmError {
    fn from(e: linarm_fw::control::ControlError) -> Self {
        use linarm_fw::control::ControlError as C;
        match e {
            C::Parameter { name, value } => LinarmError::ControllerParameter { name, value },
            C::UnknownMode => LinarmError::UnknownMode {
                name: String::new(),
            },
            // A variant added later: its message is kept.
            other => LinarmError::Protocol {
                reason: other.to_string(),
            },
        }
    }
}

impl From<crate::protocol::ProtocolError> for LinarmError {
    fn from(e: crate::protocol::ProtocolError) -> Self {
        use crate::protocol::ProtocolError as P;
        match e {
            P::BadBody { reason } => LinarmError::BadFrame { reason },
            P::UnknownMessage { msg_type } => LinarmError::UnknownMessage { msg_type },
            P::PayloadLength {
                msg_type,
                len,
                expected,
            } => LinarmError::PayloadLength {
                msg_type,
                len,
                expected,
            },
            P::PositionOutOfRange {
                value_m,
                min_m,
                max_m,
            } => LinarmError::PositionOutOfRange {
                value_m,
                min_m,
                max_m,
            },
            // A variant added by a newer protocol crate: its message is kept.
            other => LinarmError::Protocol {
                reason: other.to_string(),
            },
        }
    }
}
