//! Host side of the serial link: open by path over `serialport`, framed writes, accumulating reads,
//! liveness from sequence numbers, reconnect with back-off.
//!
//! The link never reads a clock: every call that needs time takes `now` from the caller's clock (the
//! simulated clock in lockstep, a monotonic clock in real time), so tests are deterministic.
//! It never sends `Enable` on its own: after a reconnect or reboot the device stays disabled until the
//! operator re-enables.

use crate::error::{LinarmError, Result};
use crate::platform::serial::{self, NativePort};
use crate::protocol::{
    DeviceState, FaultReport, Hello, HelloAck, Message, MotorTargets, Nack, NackReason,
    PacketDecoder, DEFAULT_STATE_PERIOD_US, PROTOCOL_VERSION, STATE_FRAME_BYTES,
};
use serialport::SerialPort;
use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The baud rate that resets/erases an Arduino Due ("1200 bps touch"). Unit: \[bit/s\].
pub const FORBIDDEN_BAUD: u32 = 1200;
/// Largest number of undelivered events kept; older ones are dropped (and counted).
const EVENT_CAPACITY: usize = 64;

/// How to open and run a [`Link`].
#[derive(Debug, Clone, PartialEq)]
pub struct LinkConfig {
    /// Port path; may be a symlink (re-resolved on every (re)connect, like `/dev/serial/by-id/…`).
    pub path: PathBuf,
    /// Baud rate; 1200 is refused. Unit: \[bit/s\].
    pub baud: u32,
    /// Device command watchdog requested in the hello; 0 = firmware default. Unit: \[ms\].
    pub watchdog_ms: u16,
    /// State period requested in the hello; 0 = firmware default (1 ms), lengthened automatically when
    /// the baud rate cannot carry it (see [`Link::requested_state_period_us`]). Unit: \[µs\].
    pub state_period_us: u16,
    /// Set-point watchdog requested in the hello (protocol v3); 0 = firmware default (500 ms).
    /// Unit: \[ms\].
    pub setpoint_watchdog_ms: u16,
    /// The link is stale after this many state periods without a new state sequence.
    pub liveness_periods: u32,
    /// First reconnect back-off. Unit: \[s\].
    pub backoff_initial: Duration,
    /// Longest reconnect back-off (doubling from `backoff_initial`). Unit: \[s\].
    pub backoff_max: Duration,
}

impl LinkConfig {
    /// Defaults for `path`: 1 Mbaud, firmware-default watchdog (50 ms) and state period (1 ms), stale
    /// after 3 periods, back-off 20 ms doubling to 1 s.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            baud: 1_000_000,
            watchdog_ms: 0,
            state_period_us: 0,
            setpoint_watchdog_ms: 0,
            liveness_periods: 3,
            backoff_initial: Duration::from_millis(20),
            backoff_max: Duration::from_secs(1),
        }
    }
}

/// Something the link saw besides state frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkEvent {
    /// The device answered a hello.
    Handshaken(HelloAck),
    /// A hello-ack with a different boot id than before: the firmware rebooted (unhomed, disabled).
    Rebooted {
        /// Previous boot id.
        old_boot_id: u16,
        /// New boot id.
        new_boot_id: u16,
    },
    /// The device latched a fault.
    Fault(FaultReport),
    /// The device refused a command: the NACK and the refused command's sequence number (the
    /// NACK frame's header `ack`: the device sets it to every command it processes).
    Nack(Nack, u16),
    /// State sequence numbers skipped (frames lost or corrupted on the way).
    SeqGap {
        /// The sequence expected.
        expected: u16,
        /// The sequence received.
        got: u16,
    },
    /// The link went stale (no new state for `liveness_periods` periods).
    Stale {
        /// Silence so far. Unit: \[s\].
        silent_s: f64,
    },
    /// The port was reopened after a disconnect (handshake pending).
    Reopened,
}

/// Counters of a [`Link`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Bytes written. Unit: \[byte\].
    pub bytes_tx: u64,
    /// Bytes read. Unit: \[byte\].
    pub bytes_rx: u64,
    /// Frames written.
    pub frames_tx: u64,
    /// State frames received.
    pub states_rx: u64,
    /// Device frames missing according to sequence numbers.
    pub states_lost: u64,
    /// Frames dropped by the decoder (COBS, CRC, overflow) or with an undecodable body.
    pub bad_frames: u64,
    /// Successful reopenings of the port.
    pub reopens: u64,
    /// Failed reopen attempts.
    pub reopen_failures: u64,
    /// Firmware reboots seen (boot id changes).
    pub reboots: u64,
    /// Events dropped because nobody took them.
    pub events_dropped: u64,
    /// States dropped by `latest_state` draining to the newest.
    pub states_skipped: u64,
    /// Device frames received twice (same sequence number as the previous frame); duplicated states
    /// are dropped, other duplicated frames are delivered again.
    pub duplicates: u64,
}

/// Connection state of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkPhase {
    /// No open port (I/O error or never opened): call [`Link::reconnect`].
    Disconnected,
    /// Port open, hello sent, no answer yet.
    Handshaking,
    /// Hello acknowledged, states flowing.
    Live,
    /// Hello acknowledged, but no new state for `liveness_periods` periods.
    Stale,
}

/// The host end of the serial link to a LINarm device (real or simulated).
pub struct Link {
    cfg: LinkConfig,
    port: Option<NativePort>,
    resolved: Option<PathBuf>,
    decoder: PacketDecoder,
    tx_seq: u16,
    newest_state: Option<DeviceState>,
    unread_state: bool,
    last_state_at: Option<Duration>,
    hello_sent_at: Option<Duration>,
    hello_ack: Option<HelloAck>,
    boot_id: Option<u16>,
    handshaken: bool,
    stale: bool,
    last_rx_seq: Option<u16>,
    events: VecDeque<LinkEvent>,
    stats: LinkStats,
    next_attempt: Duration,
    backoff: Duration,
}

impl std::fmt::Debug for Link {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Link")
            .field("path", &self.cfg.path)
            .field("resolved", &self.resolved)
            .field("phase", &self.phase())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

fn check_baud(baud: u32) -> Result<()> {
    if baud == FORBIDDEN_BAUD {
        return Err(LinarmError::ForbiddenBaud { baud });
    }
    let (min, max) = (9_600, 12_000_000);
    if !(min..=max).contains(&baud) {
        return Err(LinarmError::BaudOutOfRange { baud, min, max });
    }
    Ok(())
}

impl Link {
    /// Opens the port (resolving a symlink) without handshaking. `Err` for 1200 baud
    /// ([`LinarmError::ForbiddenBaud`]) before anything is opened, or if the port cannot be opened.
    pub fn open(cfg: LinkConfig) -> Result<Self> {
        check_baud(cfg.baud)?;
        let backoff = cfg.backoff_initial;
        let mut link = Self {
            cfg,
            port: None,
            resolved: None,
            decoder: PacketDecoder::new(),
            tx_seq: 0,
            newest_state: None,
            unread_state: false,
            last_state_at: None,
            hello_sent_at: None,
            hello_ack: None,
            boot_id: None,
            handshaken: false,
            stale: false,
            last_rx_seq: None,
            events: VecDeque::with_capacity(EVENT_CAPACITY),
            stats: LinkStats::default(),
            next_attempt: Duration::ZERO,
            backoff,
        };
        link.open_port()?;
        Ok(link)
    }

    /// Opens and sends the hello; the handshake completes on a later [`Link::poll`]
    /// (see [`Link::is_handshaken`]).
    pub fn connect(cfg: LinkConfig, now: Duration) -> Result<Self> {
        let mut link = Self::open(cfg)?;
        link.send_hello(now)?;
        Ok(link)
    }

    fn open_port(&mut self) -> Result<()> {
        // Exclusive open: the old handle must be gone first.
        self.port = None;
        let resolved =
            serial::resolve_port_path(&self.cfg.path).map_err(|e| LinarmError::Open {
                path: self.cfg.path.clone(),
                reason: e.to_string(),
            })?;
        let port = serialport::new(resolved.to_string_lossy(), self.cfg.baud)
            .timeout(Duration::ZERO)
            .open_native()
            .map_err(|e| LinarmError::Open {
                path: resolved.clone(),
                reason: e.to_string(),
            })?;
        self.port = Some(port);
        self.resolved = Some(resolved);
        self.decoder.reset();
        self.last_rx_seq = None;
        self.handshaken = false;
        self.stale = false;
        self.hello_sent_at = None;
        self.last_state_at = None;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &LinkConfig {
        &self.cfg
    }

    /// The device path the configured path resolved to at the last (re)open.
    pub fn resolved_path(&self) -> Option<&Path> {
        self.resolved.as_deref()
    }

    /// Connection phase.
    pub fn phase(&self) -> LinkPhase {
        match (&self.port, self.handshaken, self.stale) {
            (None, _, _) => LinkPhase::Disconnected,
            (Some(_), false, _) => LinkPhase::Handshaking,
            (Some(_), true, false) => LinkPhase::Live,
            (Some(_), true, true) => LinkPhase::Stale,
        }
    }

    /// Whether the port is open.
    pub fn is_connected(&self) -> bool {
        self.port.is_some()
    }

    /// Whether a hello-ack arrived on this connection.
    pub fn is_handshaken(&self) -> bool {
        self.handshaken && self.port.is_some()
    }

    /// The last hello-ack (protocol version, boot id, watchdog and state period in force).
    pub fn hello_ack(&self) -> Option<HelloAck> {
        self.hello_ack
    }

    /// State period in force (from the hello-ack, else the default). Unit: \[s\].
    pub fn state_period(&self) -> Duration {
        let us = self
            .hello_ack
            .map_or(DEFAULT_STATE_PERIOD_US, |a| a.state_period_us);
        Duration::from_micros(u64::from(us.max(1)))
    }

    /// Counters.
    pub fn stats(&self) -> LinkStats {
        let mut s = self.stats;
        s.bad_frames = self.decoder.frame_stats().bad_frames
            + self.decoder.frame_stats().overflows
            + self.decoder.bad_bodies;
        s
    }

    /// Sequence number of the last command sent.
    pub fn last_command_seq(&self) -> u16 {
        self.tx_seq
    }

    fn disconnect(&mut self, reason: String) -> LinarmError {
        tracing::warn!(%reason, "serial link disconnected");
        self.port = None;
        self.handshaken = false;
        self.stale = false;
        LinarmError::Disconnected { reason }
    }

    fn push_event(&mut self, e: LinkEvent) {
        if self.events.len() >= EVENT_CAPACITY {
            self.events.pop_front();
            self.stats.events_dropped += 1;
        }
        self.events.push_back(e);
    }

    /// Takes the events seen since the last call, oldest first.
    pub fn take_events(&mut self) -> impl Iterator<Item = LinkEvent> + '_ {
        self.events.drain(..)
    }

    /// Sends one message as one frame in a single `write_all` (the Due's native USB loses bytes on
    /// byte-wise writes). Its header carries the next command sequence and the newest state sequence
    /// received. Returns the command sequence. Any I/O error closes the port: `Disconnected`.
    pub fn send(&mut self, msg: Message) -> Result<u16> {
        let seq = self.tx_seq.wrapping_add(1);
        let ack = self.newest_state.map_or(0, |s| s.seq);
        let frame = msg.encode(seq, ack);
        let Some(port) = self.port.as_mut() else {
            return Err(LinarmError::Disconnected {
                reason: "port not open".into(),
            });
        };
        let r = port.write_all(frame.as_bytes());
        match r {
            Ok(()) => {
                self.tx_seq = seq;
                self.stats.frames_tx += 1;
                self.stats.bytes_tx += frame.as_bytes().len() as u64;
                Ok(seq)
            }
            Err(e) => Err(self.disconnect(format!("write: {e}"))),
        }
    }

    /// Writes `bytes` to the port as they are, in one `write_all`, without touching the command
    /// sequence: for tests and diagnostic tools that replay captured traffic (e.g. to check that the
    /// device refuses a replayed frame with `NACK Replayed`). Any I/O error closes the port.
    pub fn write_raw(&mut self, bytes: &[u8]) -> Result<()> {
        let Some(port) = self.port.as_mut() else {
            return Err(LinarmError::Disconnected {
                reason: "port not open".into(),
            });
        };
        match port.write_all(bytes) {
            Ok(()) => {
                self.stats.bytes_tx += bytes.len() as u64;
                Ok(())
            }
            Err(e) => Err(self.disconnect(format!("write: {e}"))),
        }
    }

    /// Sends the hello (protocol version, watchdog, state period from the config).
    pub fn send_hello(&mut self, now: Duration) -> Result<u16> {
        let hello = Hello {
            protocol_version: PROTOCOL_VERSION,
            watchdog_ms: self.cfg.watchdog_ms,
            state_period_us: self.requested_state_period_us(),
            setpoint_watchdog_ms: self.cfg.setpoint_watchdog_ms,
        };
        let seq = self.send(Message::Hello(hello))?;
        self.hello_sent_at = Some(now);
        Ok(seq)
    }

    /// The state period the hello asks for: the configured one, or — when it is 0 (firmware default,
    /// 1 ms) but the wire cannot carry a 32-byte v2 state per millisecond with 50 % margin at this
    /// baud — the next whole millisecond that fits (5 ms = 200 Hz at 115 200 baud, 3 ms at 230 400).
    /// Unit: \[µs\].
    pub fn requested_state_period_us(&self) -> u16 {
        if self.cfg.state_period_us != 0 {
            return self.cfg.state_period_us;
        }
        let frame_us = STATE_FRAME_BYTES as u64 * 10 * 1_000_000 / u64::from(self.cfg.baud.max(1));
        let needed = frame_us * 3 / 2;
        if needed <= u64::from(DEFAULT_STATE_PERIOD_US) {
            0
        } else {
            u16::try_from(needed.div_ceil(1000) * 1000).unwrap_or(u16::MAX)
        }
    }

    /// Sends motor targets (absolute carriage positions, counts).
    pub fn send_targets(&mut self, targets: MotorTargets) -> Result<u16> {
        self.send(Message::Targets(targets))
    }

    /// Sends a set-point for the device's own control loop (protocol v3, set-point mode).
    pub fn send_setpoint(&mut self, sp: crate::protocol::SetpointCmd) -> Result<u16> {
        self.send(Message::Setpoint(sp))
    }

    /// Starts homing on the device.
    pub fn home(&mut self) -> Result<u16> {
        self.send(Message::Home)
    }

    /// Asks the device to clear faults whose cause is gone and enable (the operator's explicit re-enable).
    pub fn enable(&mut self) -> Result<u16> {
        self.send(Message::Enable)
    }

    /// Disables the motors.
    pub fn disable(&mut self) -> Result<u16> {
        self.send(Message::Disable)
    }

    /// Latches the device e-stop.
    pub fn estop(&mut self) -> Result<u16> {
        self.send(Message::EStop)
    }

    /// The operator's deliberate exit from a latched e-stop (protocol v2): sends `CLEAR_ESTOP` with the
    /// challenge of the newest state this link received. The device ends **disabled** (send
    /// [`Link::enable`] next); a challenge that is no longer current is answered `NACK BadChallenge`
    /// (the e-stop stays latched; read a newer state and retry). `Err(NoChallenge)` when no state has
    /// been received on this session yet (nothing to answer).
    pub fn clear_estop(&mut self) -> Result<u16> {
        let Some(s) = self.newest_state else {
            return Err(LinarmError::NoChallenge);
        };
        self.send(Message::ClearEStop {
            challenge: s.challenge,
        })
    }

    /// Feeds the device watchdog without moving.
    pub fn heartbeat(&mut self) -> Result<u16> {
        self.send(Message::Heartbeat)
    }

    /// Reads every byte available now (never blocks), decodes frames, updates the newest state and the
    /// events, then checks liveness against `now`. Returns the number of new state frames.
    ///
    /// `Err(Disconnected)` on any I/O error (the port is closed); `Err(Stale)` when no new state arrived
    /// for `liveness_periods` state periods after the handshake (the port stays open; polling on is fine).
    pub fn poll(&mut self, now: Duration) -> Result<usize> {
        /// Bounds one poll's work when a device streams faster than it is read (256 KiB).
        const MAX_READS_PER_POLL: usize = 512;
        let mut new_states = 0usize;
        let mut buf = [0u8; 512];
        let mut reads = 0usize;
        loop {
            let Some(port) = self.port.as_mut() else {
                return Err(LinarmError::Disconnected {
                    reason: "port not open".into(),
                });
            };
            match port.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    self.stats.bytes_rx += n as u64;
                    for &b in buf.get(..n).unwrap_or(&[]) {
                        if let Some(p) = self.decoder.push(b) {
                            if self.on_packet(p, now) {
                                new_states += 1;
                            }
                        }
                    }
                    // No early exit on a short read: on a pty the rest of a burst may still sit in
                    // the kernel's flip buffer, and only a further poll/read (finding the line
                    // discipline empty) flushes it through. Read until the port says "nothing".
                    reads += 1;
                    if reads >= MAX_READS_PER_POLL {
                        break;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    break
                }
                Err(e) => return Err(self.disconnect(format!("read: {e}"))),
            }
        }
        self.check_liveness(now)?;
        Ok(new_states)
    }

    fn check_liveness(&mut self, now: Duration) -> Result<()> {
        if !self.handshaken {
            return Ok(());
        }
        let limit = self.state_period() * self.cfg.liveness_periods.max(1);
        let since = self.last_state_at.or(self.hello_sent_at).unwrap_or(now);
        let silent = now.saturating_sub(since);
        if silent > limit {
            if !self.stale {
                self.stale = true;
                self.push_event(LinkEvent::Stale {
                    silent_s: silent.as_secs_f64(),
                });
            }
            return Err(LinarmError::Stale {
                silent_s: silent.as_secs_f64(),
                limit_s: limit.as_secs_f64(),
            });
        }
        Ok(())
    }

    /// Returns true for a new state.
    fn on_packet(&mut self, p: crate::protocol::Packet, now: Duration) -> bool {
        // All device frames share one sequence counter: gaps are counted over every frame. A state
        // that is not newer than the newest one is a duplicate (or stale) and is dropped; other frames
        // are always delivered (after a reboot the sequence restarts, and the Nack saying so must pass).
        if let (Some(prev), true) = (self.last_rx_seq, self.handshaken) {
            let delta = p.seq.wrapping_sub(prev);
            if delta == 0 {
                self.stats.duplicates += 1;
            }
            if delta == 0 || delta > 0x8000 {
                if matches!(p.msg, Message::State(_)) {
                    return false;
                }
            } else if delta > 1 {
                self.stats.states_lost += u64::from(delta - 1);
                tracing::debug!(expected = prev.wrapping_add(1), got = p.seq, "sequence gap");
                self.push_event(LinkEvent::SeqGap {
                    expected: prev.wrapping_add(1),
                    got: p.seq,
                });
            }
        }
        self.last_rx_seq = Some(p.seq);
        match p.msg {
            Message::State(s) => {
                if !self.handshaken {
                    return false;
                }
                if self.unread_state {
                    self.stats.states_skipped += 1;
                }
                self.newest_state = Some(s);
                self.unread_state = true;
                self.last_state_at = Some(now);
                self.stale = false;
                self.stats.states_rx += 1;
                true
            }
            Message::HelloAck(a) => {
                // The header `ack` is the device's fresh-sequence baseline: continue after it if it
                // is ahead of us (another host, or an earlier process, used the device since its
                // boot), else our next command would be refused `NACK Replayed`.
                let ahead = p.ack.wrapping_sub(self.tx_seq);
                if (1..=0x8000).contains(&ahead) {
                    self.tx_seq = p.ack;
                }
                if let Some(old) = self.boot_id {
                    if old != a.boot_id {
                        self.stats.reboots += 1;
                        tracing::warn!(
                            old_boot_id = old,
                            new_boot_id = a.boot_id,
                            "device rebooted"
                        );
                        self.push_event(LinkEvent::Rebooted {
                            old_boot_id: old,
                            new_boot_id: a.boot_id,
                        });
                    }
                }
                self.boot_id = Some(a.boot_id);
                self.hello_ack = Some(a);
                self.handshaken = a.protocol_version == PROTOCOL_VERSION;
                self.newest_state = None; // device sequence restarts per session
                self.unread_state = false;
                self.last_state_at = Some(now);
                self.stale = false;
                tracing::info!(
                    protocol = a.protocol_version,
                    firmware = a.firmware_version,
                    boot_id = a.boot_id,
                    "handshake answered"
                );
                self.push_event(LinkEvent::Handshaken(a));
                false
            }
            Message::Fault(f) => {
                tracing::warn!(fault = ?f, "device reported a fault");
                self.push_event(LinkEvent::Fault(f));
                false
            }
            Message::Nack(n) => {
                if n.reason == NackReason::NotHandshaken {
                    // The device lost our session (reboot, replug): a new hello is needed.
                    self.handshaken = false;
                }
                tracing::debug!(
                    reason = n.reason.name(),
                    ack = p.ack,
                    "device refused a command"
                );
                self.push_event(LinkEvent::Nack(n, p.ack));
                false
            }
            _ => false,
        }
    }

    /// Polls, then returns the newest state not returned before (draining older ones), or `None`.
    pub fn latest_state(&mut self, now: Duration) -> Result<Option<DeviceState>> {
        self.poll(now)?;
        Ok(self.take_state())
    }

    /// The newest state not yet taken, without reading the port.
    pub fn take_state(&mut self) -> Option<DeviceState> {
        if self.unread_state {
            self.unread_state = false;
            self.newest_state
        } else {
            None
        }
    }

    /// The newest state ever received on this session, taken or not.
    pub fn last_state(&self) -> Option<DeviceState> {
        self.newest_state
    }

    /// One reconnect step, to call repeatedly while not live: respects the back-off, drops the old
    /// handle, re-resolves the path (a symlink may now point at a new device), reopens, and sends a
    /// hello. Also re-sends the hello when the port is open but the handshake is lost or overdue.
    /// Returns `Ok(true)` when an attempt was made. The device comes back disabled; the link never
    /// enables it.
    pub fn reconnect(&mut self, now: Duration) -> Result<bool> {
        if now < self.next_attempt {
            return Ok(false);
        }
        self.next_attempt = now + self.backoff;
        self.backoff = (self.backoff * 2).min(self.cfg.backoff_max);
        if self.port.is_none() {
            match self.open_port() {
                Ok(()) => {
                    self.stats.reopens += 1;
                    tracing::info!(path = %self.cfg.path.display(), "serial port reopened");
                    self.push_event(LinkEvent::Reopened);
                }
                Err(e) => {
                    self.stats.reopen_failures += 1;
                    tracing::debug!(error = %e, "reopen failed; retrying after the back-off");
                    return Err(e);
                }
            }
        }
        self.handshaken = false;
        self.send_hello(now)?;
        Ok(true)
    }

    /// Resets the reconnect back-off (call once the link is live again).
    pub fn reset_backoff(&mut self) {
        self.backoff = self.cfg.backoff_initial;
        self.next_attempt = Duration::ZERO;
    }

    /// Blocks until bytes are readable or `timeout` passes (real-time mode only; lockstep never waits).
    /// Returns whether bytes are readable.
    pub fn wait_readable(&self, timeout: Duration) -> Result<bool> {
        let Some(port) = self.port.as_ref() else {
            return Err(LinarmError::Disconnected {
                reason: "port not open".into(),
            });
        };
        Ok(serial::wait_readable(port, timeout))
    }

    /// Drops the port (e.g. before handing the path to another process).
    pub fn close(&mut self) {
        self.port = None;
        self.handshaken = false;
    }

    /// The port's name as `serialport` reports it.
    pub fn port_name(&self) -> Option<String> {
        self.port.as_ref().and_then(SerialPort::name)
    }
}
