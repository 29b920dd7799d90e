//! linarm-proto: the LINarm serial protocol, version 2 — message types, fixed little-endian
//! payloads, encode/decode, COBS + CRC-16/XMODEM framing, the status/fault/switch words and the wire
//! units. The one definition of the wire: the host (`linarm-ctl`, which re-exports this crate as
//! `linarm_ctl::protocol`), its simulator and firmware use it. `#![no_std]` without the default `std`
//! feature, and it never allocates (frames are fixed-size arrays); `std` adds the `String`
//! descriptions and `Message::body_bytes`. The byte-exact specification, with test vectors, is
//! `docs/protocol.md` in the repository.
//!
//! ```
//! use linarm_proto::{Message, MotorTargets, PacketDecoder};
//! let frame = Message::Targets(MotorTargets { v1: 17_500, v2: 22_500 }).encode(0x1234, 0x00FF);
//! let mut rx = PacketDecoder::new();
//! let got = frame.as_bytes().iter().find_map(|&b| rx.push(b)).unwrap();
//! assert_eq!((got.seq, got.ack), (0x1234, 0x00FF));
//! ```
//!
//! Every frame body is `header ‖ payload`, framed by [`framing`] (COBS + CRC-16/XMODEM, 0x00 delimiter).
//! Header (5 bytes): `type: u8, seq: u16, ack: u16`. Host frames: `seq` is the host's command sequence,
//! `ack` the newest state sequence the host has received. Device frames: `seq` is the device's frame
//! sequence (restarts at 1 after boot), `ack` the newest command sequence it processed (see
//! `docs/protocol.md` §3 for exactly which). Version 2 adds the e-stop challenge (`STATE.challenge`,
//! `CLEAR_ESTOP`) and the fresh-sequence rule (`NACK Replayed`).

#![cfg_attr(not(feature = "std"), no_std)]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

pub mod flags;
pub mod framing;
pub mod units;

pub use flags::{FaultInfo, Faults, FaultsDescription, Status, Switches};

/// What the wire layer can refuse. It depends on nothing else in the crate (the crate's
/// `LinarmError` converts from it), so the protocol sits on the ground floor.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProtocolError {
    /// A frame body too short or otherwise malformed.
    #[error("bad frame: {reason}")]
    BadBody {
        /// Why it was rejected.
        reason: &'static str,
    },
    /// An unknown message type byte.
    #[error("unknown message type {msg_type:#04x}")]
    UnknownMessage {
        /// The message type byte.
        msg_type: u8,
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
    /// A rail position that cannot be encoded (outside the rail, or not finite).
    #[error("position {value_m} m outside the rail [{min_m}, {max_m}] m")]
    PositionOutOfRange {
        /// The requested position. Unit: \[m\].
        value_m: f64,
        /// Lowest encodable. Unit: \[m\].
        min_m: f64,
        /// Highest encodable. Unit: \[m\].
        max_m: f64,
    },
    /// A set-point field that is not finite or does not fit its wire unit (v3).
    #[error(
        "{name} = {value} cannot be encoded (not finite, negative or too large for its wire unit)"
    )]
    ValueOutOfRange {
        /// Which field.
        name: &'static str,
        /// The value given (SI).
        value: f64,
    },
}

/// Results of the wire layer.
pub type Result<T> = core::result::Result<T, ProtocolError>;
pub use framing::{
    cobs_decode, cobs_encode, crc16, encode_frame, DecoderStats, FrameDecoder, FrameFault,
    MAX_BODY, MAX_ENCODED, MAX_FRAME,
};

/// Protocol version spoken by this crate (hello / hello-ack). A device answers a hello of any other
/// version `NACK BadVersion`. v3 adds set-point mode (`SETPOINT`, the set-point watchdog in
/// `HELLO`/`HELLO_ACK`) and the device loop's fields in `STATE`.
pub const PROTOCOL_VERSION: u16 = 3;
/// Header length. Unit: \[byte\].
pub const HEADER_LEN: usize = 5;
/// STATE payload length (v3: v2's 23 bytes + force estimate, rendered stiffness, set-point age and
/// loop overruns, 2 bytes each). Unit: \[byte\].
pub const STATE_PAYLOAD_LEN: usize = 31;
/// A STATE frame on the wire: COBS(5 header + 31 payload + 2 CRC) + 1 delimiter = 40 bytes (COBS adds
/// exactly one byte to any block shorter than 254 bytes). Unit: \[byte\].
pub const STATE_FRAME_BYTES: usize = HEADER_LEN + STATE_PAYLOAD_LEN + 2 + 1 + 1;
/// Firmware's default command watchdog, used when the hello asks for 0. Unit: \[ms\].
pub const DEFAULT_WATCHDOG_MS: u16 = 50;
/// Shortest and longest watchdog the firmware accepts (it clamps; it cannot be disabled). v3 allows
/// up to 5 s, so that a host in set-point mode can outlast its own stalls. Unit: \[ms\].
pub const WATCHDOG_RANGE_MS: (u16, u16) = (5, 5000);
/// Firmware's default set-point watchdog (v3), used when the hello asks for 0. Unit: \[ms\].
pub const DEFAULT_SETPOINT_WATCHDOG_MS: u16 = 500;
/// Shortest and longest set-point watchdog the firmware accepts (it clamps). Unit: \[ms\].
pub const SETPOINT_WATCHDOG_RANGE_MS: (u16, u16) = (20, 5000);
/// Firmware's default state period, used when the hello asks for 0. Unit: \[µs\].
pub const DEFAULT_STATE_PERIOD_US: u16 = 1000;

/// Message type bytes.
pub mod msg_type {
    /// Host → device: hello (handshake).
    pub const HELLO: u8 = 0x01;
    /// Host → device: start homing.
    pub const HOME: u8 = 0x02;
    /// Host → device: clear latched faults (never the e-stop), then enable.
    pub const ENABLE: u8 = 0x03;
    /// Host → device: disable (motors hold nothing, brake).
    pub const DISABLE: u8 = 0x04;
    /// Host → device: motor targets.
    pub const TARGETS: u8 = 0x05;
    /// Host → device: heartbeat (feeds the watchdog without moving).
    pub const HEARTBEAT: u8 = 0x06;
    /// Host → device: e-stop (latched).
    pub const ESTOP: u8 = 0x07;
    /// Host → device: leave a latched e-stop, carrying the device's current challenge (v2).
    pub const CLEAR_ESTOP: u8 = 0x08;
    /// Host → device: set-point for the device's control loop (v3).
    pub const SETPOINT: u8 = 0x09;
    /// Device → host: hello acknowledgement.
    pub const HELLO_ACK: u8 = 0x81;
    /// Device → host: state.
    pub const STATE: u8 = 0x82;
    /// Device → host: fault report (once per newly latched fault).
    pub const FAULT: u8 = 0x83;
    /// Device → host: command refused.
    pub const NACK: u8 = 0x84;
}

/// Hello (host → device), 8-byte payload (v3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hello {
    /// The host's protocol version.
    pub protocol_version: u16,
    /// Requested command watchdog; 0 = firmware default, clamped to [`WATCHDOG_RANGE_MS`]. Unit: \[ms\].
    pub watchdog_ms: u16,
    /// Requested state period; 0 = firmware default. Unit: \[µs\].
    pub state_period_us: u16,
    /// Requested set-point watchdog (v3); 0 = firmware default ([`DEFAULT_SETPOINT_WATCHDOG_MS`]),
    /// clamped to [`SETPOINT_WATCHDOG_RANGE_MS`]. Unit: \[ms\].
    pub setpoint_watchdog_ms: u16,
}

/// Hello acknowledgement (device → host), 12-byte payload (v3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HelloAck {
    /// The device's protocol version.
    pub protocol_version: u16,
    /// Firmware build version.
    pub firmware_version: u16,
    /// Random per boot: a change means the firmware rebooted.
    pub boot_id: u16,
    /// Watchdog in force. Unit: \[ms\].
    pub watchdog_ms: u16,
    /// State period in force. Unit: \[µs\].
    pub state_period_us: u16,
    /// Set-point watchdog in force (v3). Unit: \[ms\].
    pub setpoint_watchdog_ms: u16,
}

/// Motor targets (host → device), 8-byte payload: absolute carriage positions in motor counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MotorTargets {
    /// Carriage 1 (V1) target. Unit: \[count\] (0.02 mm).
    pub v1: i32,
    /// Carriage 2 (V2) target. Unit: \[count\] (0.02 mm).
    pub v2: i32,
}

impl MotorTargets {
    /// Targets from rail positions `x1_m`, `x2_m` \[m\]; `Err` outside the rail or non-finite.
    pub fn from_m(x1_m: f64, x2_m: f64) -> Result<Self> {
        Ok(Self {
            v1: units::m_to_motor_counts(x1_m)?,
            v2: units::m_to_motor_counts(x2_m)?,
        })
    }
    /// Carriage 1 target. Unit: \[m\].
    pub fn x1_m(&self) -> f64 {
        units::motor_counts_to_m(self.v1)
    }
    /// Carriage 2 target. Unit: \[m\].
    pub fn x2_m(&self) -> f64 {
        units::motor_counts_to_m(self.v2)
    }
}

/// One state frame (device → host), 31-byte payload (v3), in wire units; SI accessors below.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DeviceState {
    /// The frame's sequence number (header `seq`).
    pub seq: u16,
    /// Newest command sequence the device accepted (header `ack`).
    pub ack: u16,
    /// Device clock since boot, wraps after ~71.6 min. Unit: \[µs\].
    pub device_time_us: u32,
    /// Carriage 1 encoder. Unit: \[count\] (0.02 mm).
    pub motor1: i32,
    /// Carriage 2 encoder. Unit: \[count\] (0.02 mm).
    pub motor2: i32,
    /// Handle encoder, 0 at the index switch. Unit: \[count\] (0.95 mm).
    pub handle: i16,
    /// The six microswitches.
    pub switches: Switches,
    /// Status word.
    pub status: Status,
    /// Latched faults.
    pub faults: Faults,
    /// The device's current e-stop challenge (v2): a random nonce, renewed whenever the e-stop latches
    /// and after every `CLEAR_ESTOP`; a `CLEAR_ESTOP` must carry it.
    pub challenge: u32,
    /// The device loop's force estimate f_m = −f_q(d_q, l_q) (v3; 0 outside set-point mode).
    /// Unit: \[0.01 N\], saturated to ±327.67 N.
    pub force_cn: i16,
    /// The stiffness the device loop renders, k_d of eq 7 (v3; 0 outside set-point mode).
    /// Unit: \[0.1 N/m\].
    pub k_rendered_dnm: u16,
    /// Age of the newest set-point when the state was sampled (v3; 0xFFFF = none yet or ≥ 65.5 s).
    /// Unit: \[ms\].
    pub setpoint_age_ms: u16,
    /// Device control-loop ticks that overran their period since boot (v3; saturates).
    pub overruns: u16,
}

impl DeviceState {
    /// Carriage 1 (V1) position x1. Unit: \[m\].
    pub fn x1_m(&self) -> f64 {
        units::motor_counts_to_m(self.motor1)
    }
    /// Carriage 2 (V2) position x2. Unit: \[m\].
    pub fn x2_m(&self) -> f64 {
        units::motor_counts_to_m(self.motor2)
    }
    /// Handle position x_m. Unit: \[m\].
    pub fn handle_m(&self) -> f64 {
        units::handle_counts_to_m(self.handle)
    }
    /// Device time. Unit: \[s\].
    pub fn device_time_s(&self) -> f64 {
        f64::from(self.device_time_us) * 1e-6
    }
    /// The device loop's force estimate (v3). Unit: \[N\].
    pub fn force_n(&self) -> f64 {
        f64::from(self.force_cn) * 0.01
    }
    /// The stiffness the device loop renders (v3). Unit: \[N/m\].
    pub fn k_rendered(&self) -> f64 {
        f64::from(self.k_rendered_dnm) * 0.1
    }
    /// Age of the newest set-point (v3); `None` if none yet. Unit: \[s\].
    pub fn setpoint_age_s(&self) -> Option<f64> {
        (self.setpoint_age_ms != u16::MAX).then(|| f64::from(self.setpoint_age_ms) * 1e-3)
    }
}

/// A set-point for the device's control loop (host → device, v3), 17-byte payload, in wire units.
/// Build it from SI with [`SetpointCmd::from_si`]; the device renders it (Malosio et al. eq 7, the
/// modes of `linarm_fw::control`), interpolating between consecutive set-points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SetpointCmd {
    /// Mode code: 0 passive, 1 assistive, 2 resistive, 3 corrective (others: `NACK OutOfRange`).
    pub mode: u8,
    /// Exercise reference position x_ref (assistive anchor, corrective corridor centre), rail
    /// frame. Unit: \[µm\].
    pub x_ref_um: i32,
    /// Start of the movement (passive/resistive anchor). Unit: \[µm\].
    pub x_anchor_um: i32,
    /// Desired stiffness k_d. Unit: \[0.1 N/m\].
    pub k_d_dnm: u16,
    /// Corrective mode's corridor half-width. Unit: \[µm\].
    pub corridor_um: u16,
    /// Admittance time constant τ_a (b_v = τ_a (k_q + k_c)); 0 = the device's default.
    /// Unit: \[0.1 ms\].
    pub admittance_tau_dms: u16,
    /// Lowest admittance damping b_min; 0 = the device's default. Unit: \[0.1 N·s/m\].
    pub min_damping_dns: u16,
}

impl SetpointCmd {
    /// From SI: positions \[m\] within the rail, `k_d` \[N/m\] in \[0, 6553.5\], `corridor` \[m\] in
    /// \[0, 65.535 mm\], `admittance_tau` \[s\] in \[0, 6.5535 s\], `min_damping` \[N·s/m\] in
    /// \[0, 6553.5\]; rounded to the wire units. `Err` for non-finite or out-of-range values.
    #[allow(clippy::too_many_arguments)]
    pub fn from_si(
        mode: u8,
        x_ref: f64,
        x_anchor: f64,
        k_d: f64,
        corridor: f64,
        admittance_tau: f64,
        min_damping: f64,
    ) -> Result<Self> {
        let pos = |v: f64| -> Result<i32> {
            units::m_to_motor_counts(v)?; // the rail check, with its error
            #[allow(clippy::cast_possible_truncation)]
            Ok((v * 1e6 + 0.5) as i32)
        };
        let word = |name: &'static str, v: f64, scale: f64| -> Result<u16> {
            let w = v * scale;
            if w.is_finite() && (0.0..=65_535.0).contains(&w) {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                Ok((w + 0.5).min(65_535.0) as u16)
            } else {
                Err(ProtocolError::ValueOutOfRange { name, value: v })
            }
        };
        Ok(Self {
            mode,
            x_ref_um: pos(x_ref)?,
            x_anchor_um: pos(x_anchor)?,
            k_d_dnm: word("k_d", k_d, 10.0)?,
            corridor_um: word("corridor", corridor, 1e6)?,
            admittance_tau_dms: word("admittance_tau", admittance_tau, 1e4)?,
            min_damping_dns: word("min_damping", min_damping, 10.0)?,
        })
    }
    /// x_ref. Unit: \[m\].
    pub fn x_ref_m(&self) -> f64 {
        f64::from(self.x_ref_um) * 1e-6
    }
    /// x_anchor. Unit: \[m\].
    pub fn x_anchor_m(&self) -> f64 {
        f64::from(self.x_anchor_um) * 1e-6
    }
    /// k_d. Unit: \[N/m\].
    pub fn k_d(&self) -> f64 {
        f64::from(self.k_d_dnm) * 0.1
    }
    /// Corridor half-width. Unit: \[m\].
    pub fn corridor_m(&self) -> f64 {
        f64::from(self.corridor_um) * 1e-6
    }
    /// τ_a; `None` = the device's default. Unit: \[s\].
    pub fn admittance_tau_s(&self) -> Option<f64> {
        (self.admittance_tau_dms != 0).then(|| f64::from(self.admittance_tau_dms) * 1e-4)
    }
    /// b_min; `None` = the device's default. Unit: \[N·s/m\].
    pub fn min_damping(&self) -> Option<f64> {
        (self.min_damping_dns != 0).then(|| f64::from(self.min_damping_dns) * 0.1)
    }
}

/// Fault report (device → host), 10-byte payload: sent once when faults latch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultReport {
    /// The newly latched faults.
    pub faults: Faults,
    /// All latched faults after this one.
    pub latched: Faults,
    /// The offending value (fault-specific: counts, ms; see docs/protocol.md).
    pub detail: i32,
    /// Wrapping low 16 bits of device time when latched. Unit: \[ms\].
    pub device_time_ms: u16,
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NackReason {
    /// No hello yet on this connection.
    NotHandshaken = 1,
    /// Motion needs homing first.
    NotHomed = 2,
    /// Targets while disabled.
    NotEnabled = 3,
    /// A fault is latched and its cause persists.
    Faulted = 4,
    /// Protocol version not supported.
    BadVersion = 5,
    /// A target outside the stroke.
    OutOfRange = 6,
    /// Unknown message type.
    UnknownType = 7,
    /// Payload length wrong for the type.
    BadLength = 8,
    /// Busy (homing in progress).
    Busy = 9,
    /// Targets computed from a state too old: the command's `ack` lags the device's frame sequence by
    /// more than the firmware's limit (the host is behind; the previous targets are held).
    StaleState = 10,
    /// The command's `seq` is not newer than the newest command of this session (v2): a replayed or
    /// duplicated frame; not executed, does not feed the watchdog.
    Replayed = 11,
    /// `ENABLE` or `HOME` while the e-stop is latched (v2): only `CLEAR_ESTOP` leaves it.
    EStopLatched = 12,
    /// `CLEAR_ESTOP` whose challenge is not the device's current one (v2); the e-stop stays latched
    /// and the challenge is renewed.
    BadChallenge = 13,
    /// `CLEAR_ESTOP` while no e-stop is latched (v2); the challenge is renewed.
    NoEStop = 14,
}

impl NackReason {
    /// Every reason, in code order.
    pub const ALL: [Self; 14] = [
        Self::NotHandshaken,
        Self::NotHomed,
        Self::NotEnabled,
        Self::Faulted,
        Self::BadVersion,
        Self::OutOfRange,
        Self::UnknownType,
        Self::BadLength,
        Self::Busy,
        Self::StaleState,
        Self::Replayed,
        Self::EStopLatched,
        Self::BadChallenge,
        Self::NoEStop,
    ];

    /// The reason's name (as in `docs/protocol.md` §4: `StaleState`, …).
    pub fn name(self) -> &'static str {
        match self {
            Self::NotHandshaken => "NotHandshaken",
            Self::NotHomed => "NotHomed",
            Self::NotEnabled => "NotEnabled",
            Self::Faulted => "Faulted",
            Self::BadVersion => "BadVersion",
            Self::OutOfRange => "OutOfRange",
            Self::UnknownType => "UnknownType",
            Self::BadLength => "BadLength",
            Self::Busy => "Busy",
            Self::StaleState => "StaleState",
            Self::Replayed => "Replayed",
            Self::EStopLatched => "EStopLatched",
            Self::BadChallenge => "BadChallenge",
            Self::NoEStop => "NoEStop",
        }
    }

    /// What the refusal means for the host, and what to do.
    pub fn meaning(self) -> &'static str {
        match self {
            Self::NotHandshaken => {
                "the device has no session (it rebooted or the USB link was reset): send HELLO; the device is disabled, and unhomed after a reboot"
            }
            Self::NotHomed => "motion before homing: send HOME and wait for HOMED",
            Self::NotEnabled => "targets while the motors are disabled: the operator must ENABLE",
            Self::Faulted => {
                "a fault is latched (see the state's fault word): nothing moves until it is cleared by ENABLE (or HOME; the e-stop only by CLEAR_ESTOP)"
            }
            Self::BadVersion => {
                "the hello's protocol version is not the device's: update the host or the firmware"
            }
            Self::OutOfRange => {
                "a target outside the stroke (0 ≤ v1 ≤ v2 ≤ 40 000, v2 − v1 ≤ 14 369 counts); TARGET_RANGE latched — a host bug"
            }
            Self::UnknownType => {
                "a message type the device does not execute (e.g. a device→host type): a host bug or line noise"
            }
            Self::BadLength => "payload length wrong for the type (reserved, not sent)",
            Self::Busy => "homing is in progress: wait for it to finish",
            Self::StaleState => {
                "targets computed from a state more than 50 device frames old (the host fell behind reading): the previous targets are held; read the newest state first"
            }
            Self::Replayed => {
                "the command's sequence number is not newer than the newest the device processed this session: a replayed or duplicated frame; not executed, the watchdog not fed"
            }
            Self::EStopLatched => {
                "ENABLE or HOME while the e-stop is latched: leave it first with CLEAR_ESTOP (the current challenge), then ENABLE"
            }
            Self::BadChallenge => {
                "CLEAR_ESTOP with a challenge that is not the device's current one (old, recorded or already used): the e-stop stays latched and a new challenge is issued; read a newer state and retry"
            }
            Self::NoEStop => "CLEAR_ESTOP while no e-stop is latched: nothing to clear",
        }
    }

    /// `"StaleState (10): targets computed from …"`.
    #[cfg(feature = "std")]
    pub fn describe(self) -> String {
        format!("{} ({}): {}", self.name(), self as u8, self.meaning())
    }

    /// The reason from its wire code; `None` for an unknown code.
    pub fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            1 => Self::NotHandshaken,
            2 => Self::NotHomed,
            3 => Self::NotEnabled,
            4 => Self::Faulted,
            5 => Self::BadVersion,
            6 => Self::OutOfRange,
            7 => Self::UnknownType,
            8 => Self::BadLength,
            9 => Self::Busy,
            10 => Self::StaleState,
            11 => Self::Replayed,
            12 => Self::EStopLatched,
            13 => Self::BadChallenge,
            14 => Self::NoEStop,
            _ => return None,
        })
    }
}

impl core::fmt::Display for NackReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Command refused (device → host), 2-byte payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Nack {
    /// The refused message's type byte.
    pub rejected_type: u8,
    /// Why.
    pub reason: NackReason,
}

/// Every message, both directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// Host → device: handshake.
    Hello(Hello),
    /// Host → device: start homing.
    Home,
    /// Host → device: clear latched faults (not the e-stop) and enable.
    Enable,
    /// Host → device: disable.
    Disable,
    /// Host → device: motor targets.
    Targets(MotorTargets),
    /// Host → device: heartbeat.
    Heartbeat,
    /// Host → device: e-stop.
    EStop,
    /// Host → device: leave the latched e-stop (v2); ends disabled.
    ClearEStop {
        /// The device's current challenge (from the newest `STATE`).
        challenge: u32,
    },
    /// Host → device: a set-point for the device's control loop (v3, set-point mode).
    Setpoint(SetpointCmd),
    /// Device → host: handshake answer.
    HelloAck(HelloAck),
    /// Device → host: state (its `seq`/`ack` fields are filled from the header on decode).
    State(DeviceState),
    /// Device → host: fault latched.
    Fault(FaultReport),
    /// Device → host: command refused.
    Nack(Nack),
}

/// A decoded frame: header and message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    /// Header sequence number.
    pub seq: u16,
    /// Header acknowledged sequence.
    pub ack: u16,
    /// The message.
    pub msg: Message,
}

/// One encoded frame, ready for a single `write_all`.
#[derive(Clone, Copy)]
pub struct EncodedFrame {
    bytes: [u8; MAX_FRAME],
    len: usize,
}

impl EncodedFrame {
    /// The wire bytes, delimiter included.
    pub fn as_bytes(&self) -> &[u8] {
        self.bytes.get(..self.len).unwrap_or(&[])
    }
}

impl core::fmt::Debug for EncodedFrame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "EncodedFrame({:02X?})", self.as_bytes())
    }
}

struct W {
    buf: [u8; MAX_BODY],
    len: usize,
}

impl W {
    fn put(&mut self, b: &[u8]) {
        if let Some(dst) = self.buf.get_mut(self.len..self.len + b.len()) {
            dst.copy_from_slice(b);
            self.len += b.len();
        }
    }
}

struct R<'a> {
    b: &'a [u8],
    at: usize,
}

impl R<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        if let Some(src) = self.b.get(self.at..self.at + N) {
            out.copy_from_slice(src);
        }
        self.at += N;
        out
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn i32(&mut self) -> i32 {
        i32::from_le_bytes(self.take())
    }
}

impl Message {
    /// The type byte.
    pub fn msg_type(&self) -> u8 {
        use msg_type::*;
        match self {
            Self::Hello(_) => HELLO,
            Self::Home => HOME,
            Self::Enable => ENABLE,
            Self::Disable => DISABLE,
            Self::Targets(_) => TARGETS,
            Self::Heartbeat => HEARTBEAT,
            Self::EStop => ESTOP,
            Self::ClearEStop { .. } => CLEAR_ESTOP,
            Self::Setpoint(_) => SETPOINT,
            Self::HelloAck(_) => HELLO_ACK,
            Self::State(_) => STATE,
            Self::Fault(_) => FAULT,
            Self::Nack(_) => NACK,
        }
    }

    /// Payload length of a type, `None` for unknown types. Unit: \[byte\].
    pub fn payload_len(msg_type: u8) -> Option<usize> {
        use msg_type::*;
        Some(match msg_type {
            HELLO => 8,
            HOME | ENABLE | DISABLE | HEARTBEAT | ESTOP => 0,
            TARGETS => 8,
            CLEAR_ESTOP => 4,
            SETPOINT => 17,
            HELLO_ACK => 12,
            STATE => STATE_PAYLOAD_LEN,
            FAULT => 10,
            NACK => 2,
            _ => return None,
        })
    }

    /// Whether the host sends this message (else the device does).
    pub fn is_host_to_device(&self) -> bool {
        self.msg_type() < 0x80
    }

    /// Encodes the frame body (header + payload, no CRC) into `buf`; returns its length.
    fn body(&self, seq: u16, ack: u16) -> W {
        let mut w = W {
            buf: [0; MAX_BODY],
            len: 0,
        };
        w.put(&[self.msg_type()]);
        w.put(&seq.to_le_bytes());
        w.put(&ack.to_le_bytes());
        match self {
            Self::Hello(h) => {
                w.put(&h.protocol_version.to_le_bytes());
                w.put(&h.watchdog_ms.to_le_bytes());
                w.put(&h.state_period_us.to_le_bytes());
                w.put(&h.setpoint_watchdog_ms.to_le_bytes());
            }
            Self::Home | Self::Enable | Self::Disable | Self::Heartbeat | Self::EStop => {}
            Self::Targets(t) => {
                w.put(&t.v1.to_le_bytes());
                w.put(&t.v2.to_le_bytes());
            }
            Self::ClearEStop { challenge } => w.put(&challenge.to_le_bytes()),
            Self::Setpoint(s) => {
                w.put(&[s.mode]);
                w.put(&s.x_ref_um.to_le_bytes());
                w.put(&s.x_anchor_um.to_le_bytes());
                w.put(&s.k_d_dnm.to_le_bytes());
                w.put(&s.corridor_um.to_le_bytes());
                w.put(&s.admittance_tau_dms.to_le_bytes());
                w.put(&s.min_damping_dns.to_le_bytes());
            }
            Self::HelloAck(a) => {
                w.put(&a.protocol_version.to_le_bytes());
                w.put(&a.firmware_version.to_le_bytes());
                w.put(&a.boot_id.to_le_bytes());
                w.put(&a.watchdog_ms.to_le_bytes());
                w.put(&a.state_period_us.to_le_bytes());
                w.put(&a.setpoint_watchdog_ms.to_le_bytes());
            }
            Self::State(s) => {
                w.put(&s.device_time_us.to_le_bytes());
                w.put(&s.motor1.to_le_bytes());
                w.put(&s.motor2.to_le_bytes());
                w.put(&s.handle.to_le_bytes());
                w.put(&[s.switches.0]);
                w.put(&s.status.0.to_le_bytes());
                w.put(&s.faults.0.to_le_bytes());
                w.put(&s.challenge.to_le_bytes());
                w.put(&s.force_cn.to_le_bytes());
                w.put(&s.k_rendered_dnm.to_le_bytes());
                w.put(&s.setpoint_age_ms.to_le_bytes());
                w.put(&s.overruns.to_le_bytes());
            }
            Self::Fault(f) => {
                w.put(&f.faults.0.to_le_bytes());
                w.put(&f.latched.0.to_le_bytes());
                w.put(&f.detail.to_le_bytes());
                w.put(&f.device_time_ms.to_le_bytes());
            }
            Self::Nack(n) => w.put(&[n.rejected_type, n.reason as u8]),
        }
        w
    }

    /// Encodes a complete frame (header, payload, CRC, COBS, 0x00) with header `seq` and `ack`.
    pub fn encode(&self, seq: u16, ack: u16) -> EncodedFrame {
        let w = self.body(seq, ack);
        let mut out = EncodedFrame {
            bytes: [0; MAX_FRAME],
            len: 0,
        };
        // Every body is ≤ 5 + 23 bytes < MAX_BODY, so encoding cannot fail; len 0 otherwise.
        out.len = w
            .buf
            .get(..w.len)
            .and_then(|b| framing::encode_frame(b, &mut out.bytes))
            .unwrap_or(0);
        out
    }

    /// The unframed body bytes (header ‖ payload), for test vectors.
    #[cfg(feature = "std")]
    pub fn body_bytes(&self, seq: u16, ack: u16) -> Vec<u8> {
        let w = self.body(seq, ack);
        w.buf.get(..w.len).map(<[u8]>::to_vec).unwrap_or_default()
    }
}

/// Decodes a frame body (as returned by [`FrameDecoder::push`]): header and payload.
pub fn decode_body(body: &[u8]) -> Result<Packet> {
    let (&t, rest) = body.split_first().ok_or(ProtocolError::BadBody {
        reason: "empty body",
    })?;
    let expected = Message::payload_len(t).ok_or(ProtocolError::UnknownMessage { msg_type: t })?;
    if rest.len() != HEADER_LEN - 1 + expected {
        return Err(ProtocolError::PayloadLength {
            msg_type: t,
            len: rest.len().saturating_sub(HEADER_LEN - 1),
            expected,
        });
    }
    let mut r = R { b: rest, at: 0 };
    let seq = r.u16();
    let ack = r.u16();
    use msg_type::*;
    let msg = match t {
        HELLO => Message::Hello(Hello {
            protocol_version: r.u16(),
            watchdog_ms: r.u16(),
            state_period_us: r.u16(),
            setpoint_watchdog_ms: r.u16(),
        }),
        HOME => Message::Home,
        ENABLE => Message::Enable,
        DISABLE => Message::Disable,
        HEARTBEAT => Message::Heartbeat,
        ESTOP => Message::EStop,
        CLEAR_ESTOP => Message::ClearEStop { challenge: r.u32() },
        SETPOINT => Message::Setpoint(SetpointCmd {
            mode: r.u8(),
            x_ref_um: r.i32(),
            x_anchor_um: r.i32(),
            k_d_dnm: r.u16(),
            corridor_um: r.u16(),
            admittance_tau_dms: r.u16(),
            min_damping_dns: r.u16(),
        }),
        TARGETS => Message::Targets(MotorTargets {
            v1: r.i32(),
            v2: r.i32(),
        }),
        HELLO_ACK => Message::HelloAck(HelloAck {
            protocol_version: r.u16(),
            firmware_version: r.u16(),
            boot_id: r.u16(),
            watchdog_ms: r.u16(),
            state_period_us: r.u16(),
            setpoint_watchdog_ms: r.u16(),
        }),
        STATE => Message::State(DeviceState {
            seq,
            ack,
            device_time_us: r.u32(),
            motor1: r.i32(),
            motor2: r.i32(),
            handle: r.i16(),
            switches: Switches(r.u8()),
            status: Status(r.u16()),
            faults: Faults(r.u16()),
            challenge: r.u32(),
            force_cn: r.i16(),
            k_rendered_dnm: r.u16(),
            setpoint_age_ms: r.u16(),
            overruns: r.u16(),
        }),
        FAULT => Message::Fault(FaultReport {
            faults: Faults(r.u16()),
            latched: Faults(r.u16()),
            detail: r.i32(),
            device_time_ms: r.u16(),
        }),
        NACK => {
            let rejected_type = r.u8();
            let code = r.u8();
            let reason = NackReason::from_u8(code).ok_or(ProtocolError::BadBody {
                reason: "unknown nack reason",
            })?;
            Message::Nack(Nack {
                rejected_type,
                reason,
            })
        }
        _ => return Err(ProtocolError::UnknownMessage { msg_type: t }),
    };
    Ok(Packet { seq, ack, msg })
}

/// Incremental decoder from bytes to packets: framing plus [`decode_body`].
#[derive(Debug, Clone, Default)]
pub struct PacketDecoder {
    frames: FrameDecoder,
    /// Frames with a good CRC whose body did not decode.
    pub bad_bodies: u64,
}

impl PacketDecoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one byte; `Some(packet)` when a valid frame completes. Bad frames are counted and skipped.
    pub fn push(&mut self, byte: u8) -> Option<Packet> {
        match self.frames.push(byte)? {
            Ok(body) => match decode_body(body) {
                Ok(p) => Some(p),
                Err(_) => {
                    self.bad_bodies += 1;
                    None
                }
            },
            Err(_) => None,
        }
    }

    /// Framing counters.
    pub fn frame_stats(&self) -> framing::DecoderStats {
        self.frames.stats()
    }

    /// Drops any partial frame.
    pub fn reset(&mut self) {
        self.frames.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn every_fault_bit_has_a_distinct_name_and_a_description() {
        let mut names = HashSet::new();
        let mut all = Faults::EMPTY;
        for b in Faults::ALL {
            assert_eq!(b.0.count_ones(), 1);
            let i = b.info().unwrap();
            assert_eq!(i.bit, b);
            assert!(names.insert(i.name), "{}", i.name);
            assert_eq!(Some(i.name), b.names().next(), "same name as the bit word");
            assert!(i.meaning.len() > 20 && i.action.len() > 10, "{}", i.name);
            assert!(!b.describe().contains("  "), "{}", i.name);
            assert!(b.describe().contains(i.name));
            all.insert(b);
        }
        assert_eq!(all.0, 0x07FF);
        assert_eq!(Faults::EMPTY.describe(), "no fault");
        assert!(Faults(0x0801).describe().contains("WATCHDOG"));
        assert!(Faults(0x0801).describe().contains("0x0800 unknown"));
        assert!(Faults(0x0003).info().is_none());
        assert!(Faults::WATCHDOG.describe().contains("50 ms"));
    }

    #[test]
    fn every_nack_reason_has_a_distinct_name_and_a_description() {
        let mut names = HashSet::new();
        for (k, r) in NackReason::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(r as u8), k + 1);
            assert!(names.insert(r.name()), "{}", r.name());
            assert!(r.meaning().len() > 20, "{}", r.name());
            assert!(!r.meaning().contains("  "), "{}", r.name());
            assert_eq!(r.to_string(), r.name());
            assert!(r.describe().starts_with(r.name()));
        }
    }
}
