//! Scripted fault injection.

use crate::protocol::Switches;
use std::time::Duration;

/// Which way bytes travel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Host → device (commands).
    ToDevice,
    /// Device → host (states, reports).
    ToHost,
}

/// Which encoder a fault affects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoder {
    /// Carriage 1's motor encoder.
    Motor1,
    /// Carriage 2's motor encoder.
    Motor2,
    /// The handle encoder.
    Handle,
}

/// One injectable fault. Schedule with [`super::Simulator::schedule`] (at a simulated time) or apply
/// now with [`super::Simulator::inject`].
#[derive(Debug, Clone, PartialEq)]
pub enum SimFault {
    /// Drop the next `count` bytes travelling `dir`.
    DropBytes {
        /// Direction.
        dir: Direction,
        /// How many bytes.
        count: u32,
    },
    /// XOR the next `count` bytes travelling `dir` with `mask` (bit flips).
    FlipBits {
        /// Direction.
        dir: Direction,
        /// How many bytes.
        count: u32,
        /// XOR mask (non-zero).
        mask: u8,
    },
    /// Insert `bytes` into the stream travelling `dir`, now (between or inside frames).
    InsertBytes {
        /// Direction.
        dir: Direction,
        /// The garbage.
        bytes: Vec<u8>,
    },
    /// Send the next device frame twice.
    DuplicateFrame,
    /// Send only the first `keep` bytes of the next device frame (its delimiter is lost, so the next
    /// frame is corrupted too).
    TruncateFrame {
        /// Bytes kept.
        keep: u32,
    },
    /// The USB link stalls for `duration`: nothing is read or written on the pty (bytes wait, and the
    /// device's bounded transmit buffer drops whole frames), while firmware and physics run on.
    Stall {
        /// How long. Unit: \[s\].
        duration: Duration,
    },
    /// Unplug the cable: the pty master is closed (the host's I/O fails). With `replug_after`, a new
    /// pty appears after that time and the stable symlink is re-pointed to it.
    Unplug {
        /// When to replug, if ever. Unit: \[s\].
        replug_after: Option<Duration>,
    },
    /// Replug now (new pty, symlink re-pointed), if unplugged.
    Replug,
    /// The firmware reboots: sequence numbers restart at 0, new boot id, unhomed, disabled, faults
    /// cleared, encoders relative to the current positions, no stream until a new hello.
    Reboot,
    /// A switch reads `closed` regardless of the mechanics, for `duration` (forever if `None`).
    StuckSwitch {
        /// The switch (one bit of [`Switches`]).
        switch: Switches,
        /// The stuck reading.
        closed: bool,
        /// For how long. Unit: \[s\].
        duration: Option<Duration>,
    },
    /// An encoder reading freezes at its current value for `duration` (forever if `None`).
    FrozenEncoder {
        /// Which encoder.
        encoder: Encoder,
        /// For how long. Unit: \[s\].
        duration: Option<Duration>,
    },
    /// The firmware's receive thread services its queue only every `period` (models a busy firmware;
    /// bursts then overflow the 16-byte queue). `Duration::ZERO` restores the default.
    RxServicePeriod {
        /// Service period. Unit: \[s\].
        period: Duration,
    },
}
