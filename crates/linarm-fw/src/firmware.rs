//! The firmware core: protocol, homing, position servo, command watchdog, fault latching, e-stop
//! with its challenge, the fresh-sequence rule and the bounded receive queue (`docs/protocol.md`).
//! Generic over the [`Board`]; no allocation.

use crate::board::{Board, Encoders, Motor};
use crate::device_loop::{DeviceLoop, LoopEvent, LoopInput};
use crate::params::FirmwareParams;
use crate::rx_queue::RxQueue;
use linarm_proto::units::{HANDLE_INDEX_M, MOTOR_M_PER_COUNT, V2_HOME_COUNTS};
use linarm_proto::{
    DeviceState, FaultReport, Faults, HelloAck, Message, MotorTargets, Nack, NackReason, Packet,
    PacketDecoder, Status, Switches, DEFAULT_SETPOINT_WATCHDOG_MS, DEFAULT_STATE_PERIOD_US,
    DEFAULT_WATCHDOG_MS, PROTOCOL_VERSION, SETPOINT_WATCHDOG_RANGE_MS, WATCHDOG_RANGE_MS,
};

/// Handle counts from the index to either end of the 600 mm handle stroke: 300 mm / 0.95 mm.
const HANDLE_END_COUNTS: i16 = 316;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Homing {
    SeekV1,
    SeekV2,
    Park { arrived_us: Option<u64> },
}

#[derive(Debug, Clone, Copy, Default)]
struct Follow {
    last: i32,
    since_us: u64,
}

/// Firmware counters (they survive a reboot in the simulator, which copies them over).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FirmwareStats {
    /// Bytes lost to a full receive queue.
    pub rx_overflow_bytes: u64,
    /// Valid commands accepted.
    pub commands: u64,
    /// Commands refused.
    pub nacks: u64,
    /// State frames produced.
    pub states: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// Frames the receive thread dropped: bad COBS or CRC, overflow, or a body that does not decode
    /// (unknown type, wrong length). None of them is executed.
    pub rx_bad_frames: u64,
    /// Commands refused as replayed (`NACK Replayed`).
    pub replayed: u64,
    /// Device frames dropped whole because the board's transmit buffer was full.
    pub tx_dropped: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Set-point watchdog expiries (v3).
    pub setpoint_timeouts: u64,
}

/// The firmware core's whole state. It holds no reference to the board: every call that touches
/// hardware takes it (`&mut B`), so a simulator can step the plant between calls.
///
/// How a board drives it:
/// * the UART receive interrupt: [`Firmware::isr_rx`] per byte (or [`Firmware::poll_uart`], which
///   drains [`Board::uart_read`] into the bounded queue);
/// * the receive thread: [`Firmware::service_rx`] decodes and executes complete commands;
/// * the periodic tick (1 kHz on the MCU, every physics step in the simulator): [`Firmware::tick`].
#[derive(Debug, Clone)]
pub struct Firmware {
    p: FirmwareParams,
    boot_id: u16,
    boot_us: u64,
    tx_seq: u16,
    /// Newest command `seq` processed since boot (`None` before the first hello): the header `ack`
    /// of every device frame, and the fresh-sequence baseline.
    newest_seq: Option<u16>,
    /// The e-stop challenge in every state; renewed when the e-stop latches and after every
    /// `CLEAR_ESTOP`.
    challenge: u32,
    /// Challenge generator (the firmware's TRNG on the Due; here xorshift64*, seeded per boot).
    rng: u64,
    handshaken: bool,
    watchdog_us: u64,
    state_period_us: u64,
    last_cmd_us: u64,
    next_state_us: u64,
    watchdog_tripped: bool,
    homed: bool,
    homing: Option<Homing>,
    homing_started_us: u64,
    handle_referenced: bool,
    enabled: bool,
    estop: bool,
    faults: Faults,
    targets: MotorTargets,
    /// Raw counter values at the firmware's zeros (power-on, then the home and index switches).
    off1: i32,
    off2: i32,
    off_h: i32,
    rx_overflow: bool,
    decoder: PacketDecoder,
    /// The decoder's bad-frame count already added to `stats`.
    bad_seen: u64,
    rx_queue: RxQueue,
    prev_switches: Switches,
    follow1: Follow,
    follow2: Follow,
    stats: FirmwareStats,
    /// Set-point mode's device loop (protocol v3).
    lp: DeviceLoop,
    setpoint_wd_us: u64,
}

impl Firmware {
    /// Power-on / reboot: counts are zero at the encoders' current readings, unhomed, disabled, no
    /// fault, no stream until a hello. `rng_seed` seeds the e-stop challenge generator.
    pub fn boot<B: Board>(p: FirmwareParams, boot_id: u16, rng_seed: u64, board: &mut B) -> Self {
        let now = board.now_us();
        let enc = board.encoders();
        // Decorrelated from the simulator's boot-id stream; xorshift must not start at 0.
        let mut rng = (rng_seed ^ 0xA076_1D64_78BD_642F) | 1;
        let challenge = next_challenge(&mut rng);
        Self {
            p,
            boot_id,
            boot_us: now,
            tx_seq: 0,
            newest_seq: None,
            challenge,
            rng,
            handshaken: false,
            watchdog_us: u64::from(DEFAULT_WATCHDOG_MS) * 1000,
            state_period_us: u64::from(DEFAULT_STATE_PERIOD_US),
            last_cmd_us: now,
            next_state_us: now,
            watchdog_tripped: false,
            homed: false,
            homing: None,
            homing_started_us: 0,
            handle_referenced: false,
            enabled: false,
            estop: false,
            faults: Faults::EMPTY,
            targets: MotorTargets::default(),
            off1: enc.motor1,
            off2: enc.motor2,
            off_h: enc.handle,
            rx_overflow: false,
            decoder: PacketDecoder::new(),
            bad_seen: 0,
            rx_queue: RxQueue::new(p.rx_queue),
            prev_switches: Switches::EMPTY,
            follow1: Follow::default(),
            follow2: Follow::default(),
            stats: FirmwareStats::default(),
            lp: DeviceLoop::new(&p),
            setpoint_wd_us: u64::from(DEFAULT_SETPOINT_WATCHDOG_MS) * 1000,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &FirmwareParams {
        &self.p
    }

    /// This boot's id (in the hello-ack).
    pub fn boot_id(&self) -> u16 {
        self.boot_id
    }

    /// Counters.
    pub fn stats(&self) -> FirmwareStats {
        self.stats
    }

    /// Replaces the counters (a simulator keeps them across a reboot).
    pub fn set_stats(&mut self, stats: FirmwareStats) {
        self.stats = stats;
    }

    /// Status word now.
    pub fn status(&self) -> Status {
        let mut s = Status::EMPTY;
        s.set(Status::HANDSHAKEN, self.handshaken);
        s.set(Status::HOMING, self.homing.is_some());
        s.set(Status::HOMED, self.homed);
        s.set(Status::ENABLED, self.enabled);
        s.set(Status::FAULTED, !self.faults.is_empty());
        s.set(Status::ESTOP, self.estop);
        s.set(
            Status::WATCHDOG_ARMED,
            self.handshaken || self.motors_active(),
        );
        s.set(Status::RX_OVERFLOW, self.rx_overflow);
        s.set(Status::SETPOINT_MODE, self.lp.active());
        s.set(Status::SETPOINT_STALE, self.lp.stale());
        s
    }

    /// Latched faults now.
    pub fn faults(&self) -> Faults {
        self.faults
    }

    /// The current e-stop challenge.
    pub fn challenge(&self) -> u32 {
        self.challenge
    }

    /// Largest accepted spring span `v2 − v1` of a target: floor(l_q,max / 0.02 mm). Unit: \[count\].
    pub fn max_span_counts(&self) -> i32 {
        let c = libm::floor(self.p.l_q_max / MOTOR_M_PER_COUNT);
        #[allow(clippy::cast_possible_truncation)]
        let c = c.clamp(0.0, f64::from(V2_HOME_COUNTS)) as i32;
        c
    }

    fn renew_challenge(&mut self) {
        self.challenge = next_challenge(&mut self.rng);
    }

    fn motors_active(&self) -> bool {
        self.enabled || self.homing.is_some()
    }

    /// The USB link was reset (replug): the host session is over; a new hello is needed.
    pub fn usb_reset(&mut self) {
        self.handshaken = false;
        self.decoder.reset();
        self.rx_queue.clear();
    }

    /// The UART receive interrupt: one byte arrives. Dropped (and flagged in the next state's
    /// `RX_OVERFLOW`) if the bounded queue is full.
    pub fn isr_rx(&mut self, b: u8) {
        if !self.rx_queue.push(b) {
            self.rx_overflow = true;
            self.stats.rx_overflow_bytes += 1;
        }
    }

    /// Moves bytes from [`Board::uart_read`] into the bounded queue, only as many as fit: the
    /// rest stays in the board (its receive FIFO or driver buffer) for the next call, after
    /// [`Firmware::service_rx`] has made room — a board holding several frames loses none. Returns
    /// the bytes moved. (A board whose bytes arrive by interrupt calls [`Firmware::isr_rx`] per
    /// byte instead: a byte that finds the queue full is lost, as on the MCU.)
    pub fn poll_uart<B: Board>(&mut self, board: &mut B) -> usize {
        let mut moved = 0;
        while !self.rx_queue.is_full() {
            let Some(b) = board.uart_read() else { break };
            let _ = self.rx_queue.push(b);
            moved += 1;
        }
        moved
    }

    /// The receive thread: drains the queue and executes complete commands.
    pub fn service_rx<B: Board>(&mut self, board: &mut B) {
        let now = board.now_us();
        while let Some(b) = self.rx_queue.pop() {
            if let Some(p) = self.decoder.push(b) {
                self.on_packet(p, now, board);
            }
        }
        let f = self.decoder.frame_stats();
        let bad = f.bad_frames + f.overflows + self.decoder.bad_bodies;
        self.stats.rx_bad_frames += bad.saturating_sub(self.bad_seen);
        self.bad_seen = bad;
    }

    /// The protocol's counts from the raw counters: motors absolute in the rail frame once homed,
    /// handle zero at the index once referenced (relative to power-on before).
    pub fn counts(&self, enc: Encoders) -> (i32, i32, i16) {
        let m1 = enc.motor1.wrapping_sub(self.off1);
        let v2_base = if self.homed || matches!(self.homing, Some(Homing::Park { .. })) {
            V2_HOME_COUNTS
        } else {
            0
        };
        let m2 = enc.motor2.wrapping_sub(self.off2).wrapping_add(v2_base);
        let h = enc.handle.wrapping_sub(self.off_h);
        #[allow(clippy::cast_possible_truncation)]
        let h = h.clamp(i32::from(i16::MIN), i32::from(i16::MAX)) as i16;
        (m1, m2, h)
    }

    fn send<B: Board>(&mut self, msg: Message, board: &mut B) {
        self.tx_seq = self.tx_seq.wrapping_add(1);
        let frame = msg.encode(self.tx_seq, self.newest_seq.unwrap_or(0));
        if !board.uart_write(frame.as_bytes()) {
            self.stats.tx_dropped += 1;
        }
    }

    /// Why a motion command (`TARGETS`, `SETPOINT`) is refused now, in the order the host should
    /// fix it: homing in progress, a latched fault, not homed, not enabled.
    fn motion_refusal(&self) -> Option<NackReason> {
        if self.homing.is_some() {
            Some(NackReason::Busy)
        } else if !self.faults.is_empty() {
            Some(NackReason::Faulted)
        } else if !self.homed {
            Some(NackReason::NotHomed)
        } else if !self.enabled {
            Some(NackReason::NotEnabled)
        } else {
            None
        }
    }

    fn nack<B: Board>(&mut self, rejected_type: u8, reason: NackReason, board: &mut B) {
        self.stats.nacks += 1;
        self.send(
            Message::Nack(Nack {
                rejected_type,
                reason,
            }),
            board,
        );
    }

    fn latch<B: Board>(&mut self, f: Faults, detail: i32, now: u64, board: &mut B) {
        let new = Faults(f.0 & !self.faults.0);
        self.faults.insert(f);
        self.enabled = false;
        self.lp.leave();
        if self.homing.take().is_some() {
            self.homed = false;
        }
        if !new.is_empty() {
            let ms = (now.saturating_sub(self.boot_us) / 1000) & 0xFFFF;
            #[allow(clippy::cast_possible_truncation)]
            let device_time_ms = ms as u16;
            self.send(
                Message::Fault(FaultReport {
                    faults: new,
                    latched: self.faults,
                    detail,
                    device_time_ms,
                }),
                board,
            );
        }
    }

    /// A `FAULT` frame for an event that does not latch (v3: `SETPOINT_WATCHDOG`).
    fn report_event<B: Board>(&mut self, f: Faults, detail: u32, now: u64, board: &mut B) {
        let ms = (now.saturating_sub(self.boot_us) / 1000) & 0xFFFF;
        #[allow(clippy::cast_possible_truncation)]
        let device_time_ms = ms as u16;
        self.stats.setpoint_timeouts += 1;
        self.send(
            Message::Fault(FaultReport {
                faults: f,
                latched: self.faults,
                detail: i32::try_from(detail).unwrap_or(i32::MAX),
                device_time_ms,
            }),
            board,
        );
    }

    /// Explicit operator action (Enable, Home, never while the e-stop is latched): clears the latched
    /// faults. The e-stop (and its fault bit) is left only by `CLEAR_ESTOP`.
    fn clear_faults(&mut self) {
        let keep = if self.estop {
            Faults::ESTOP
        } else {
            Faults::EMPTY
        };
        self.faults = Faults(self.faults.0 & keep.0);
        self.watchdog_tripped = false;
    }

    /// Whether `seq` is newer than the newest processed command (`docs/protocol.md` §3: newer iff
    /// `(seq − newest) mod 2¹⁶ ∈ [1, 0x8000]`); always true before the first hello since boot.
    fn is_fresh(&self, seq: u16) -> bool {
        self.newest_seq
            .is_none_or(|n| (1..=0x8000).contains(&seq.wrapping_sub(n)))
    }

    fn on_packet<B: Board>(&mut self, p: Packet, now: u64, board: &mut B) {
        self.execute(p, now, board);
        // Every CLEAR_ESTOP attempt the device decodes, whatever the outcome, consumes the challenge:
        // a recorded CLEAR_ESTOP never matches again.
        if matches!(p.msg, Message::ClearEStop { .. }) {
            self.renew_challenge();
        }
    }

    fn estop_now<B: Board>(&mut self, now: u64, board: &mut B) {
        self.estop = true;
        self.renew_challenge();
        self.latch(Faults::ESTOP, 0, now, board);
    }

    fn execute<B: Board>(&mut self, p: Packet, now: u64, board: &mut B) {
        let t = p.msg.msg_type();
        if !p.msg.is_host_to_device() {
            self.nack(t, NackReason::UnknownType, board);
            return;
        }
        if let Message::Hello(h) = p.msg {
            if h.protocol_version != PROTOCOL_VERSION {
                self.nack(t, NackReason::BadVersion, board);
                return;
            }
            // A hello always (re)starts the session, disabled, faults and e-stop kept. It moves the
            // fresh-sequence baseline only forwards: a replayed (old) hello leaves it where it is, so
            // the frames recorded after it stay refused; the hello-ack's header `ack` tells the host
            // the baseline to continue from.
            if self.is_fresh(p.seq) {
                self.newest_seq = Some(p.seq);
            }
            let wd = if h.watchdog_ms == 0 {
                DEFAULT_WATCHDOG_MS
            } else {
                h.watchdog_ms
            };
            let wd = wd.clamp(WATCHDOG_RANGE_MS.0, WATCHDOG_RANGE_MS.1);
            let sp = if h.state_period_us == 0 {
                DEFAULT_STATE_PERIOD_US
            } else {
                h.state_period_us.max(100)
            };
            let spwd = if h.setpoint_watchdog_ms == 0 {
                DEFAULT_SETPOINT_WATCHDOG_MS
            } else {
                h.setpoint_watchdog_ms
            };
            let spwd = spwd.clamp(SETPOINT_WATCHDOG_RANGE_MS.0, SETPOINT_WATCHDOG_RANGE_MS.1);
            self.watchdog_us = u64::from(wd) * 1000;
            self.state_period_us = u64::from(sp);
            self.setpoint_wd_us = u64::from(spwd) * 1000;
            self.handshaken = true;
            self.enabled = false; // a new session always starts disabled
            self.lp.leave();
            if self.homing.take().is_some() {
                self.homed = false;
            }
            self.last_cmd_us = now;
            self.watchdog_tripped = false;
            self.next_state_us = now + self.state_period_us;
            self.stats.commands += 1;
            self.send(
                Message::HelloAck(HelloAck {
                    protocol_version: PROTOCOL_VERSION,
                    firmware_version: self.p.firmware_version,
                    boot_id: self.boot_id,
                    watchdog_ms: wd,
                    state_period_us: sp,
                    setpoint_watchdog_ms: spwd,
                }),
                board,
            );
            return;
        }
        if !self.handshaken {
            self.nack(t, NackReason::NotHandshaken, board);
            return;
        }
        if !self.is_fresh(p.seq) {
            // Replayed or duplicated: no watchdog feed, `ack` unchanged. A stop is never refused: a
            // replayed ESTOP still latches the e-stop (it can only make the device safer).
            if matches!(p.msg, Message::EStop) {
                self.estop_now(now, board);
            } else {
                self.stats.replayed += 1;
                self.nack(t, NackReason::Replayed, board);
            }
            return;
        }
        // Every fresh command of the session is processed: it becomes the `ack` and feeds the
        // watchdog, whether it is executed or refused below.
        self.newest_seq = Some(p.seq);
        self.last_cmd_us = now;
        self.watchdog_tripped = false;
        self.stats.commands += 1;
        match p.msg {
            Message::Heartbeat => {}
            Message::EStop => self.estop_now(now, board),
            Message::ClearEStop { challenge } => {
                if !self.estop {
                    self.nack(t, NackReason::NoEStop, board);
                } else if challenge != self.challenge {
                    self.nack(t, NackReason::BadChallenge, board);
                } else {
                    // Leaves the e-stop only: other latched faults stay, and the device stays
                    // disabled until a (fresh) ENABLE.
                    self.estop = false;
                    self.faults.remove(Faults::ESTOP);
                    self.enabled = false;
                }
            }
            Message::Disable => {
                self.enabled = false;
                self.lp.leave();
                if self.homing.take().is_some() {
                    self.homed = false;
                }
            }
            Message::Home => {
                if self.estop {
                    self.nack(t, NackReason::EStopLatched, board);
                    return;
                }
                if self.homing.is_some() {
                    self.nack(t, NackReason::Busy, board);
                    return;
                }
                self.clear_faults();
                self.enabled = false;
                self.homed = false;
                self.handle_referenced = false;
                self.homing = Some(Homing::SeekV1);
                self.homing_started_us = now;
                let enc = board.encoders();
                self.reset_follow(enc, now);
            }
            Message::Enable => {
                if self.estop {
                    self.nack(t, NackReason::EStopLatched, board);
                    return;
                }
                if self.homing.is_some() {
                    self.nack(t, NackReason::Busy, board);
                    return;
                }
                if !self.homed {
                    // No motion before homing: refused, and nothing changes (latched faults stay;
                    // `HOME` is what clears them on an unhomed device).
                    self.nack(t, NackReason::NotHomed, board);
                    return;
                }
                self.clear_faults();
                // Switch checks are edge-triggered against `prev_switches`; clearing it makes every
                // switch already closed at enable count as a closing edge at the next tick (a level
                // check): END_STROKE / SPRING_LIMIT latch again if their cause persists.
                let enc = board.encoders();
                let (m1, m2, _) = self.counts(enc);
                self.targets = MotorTargets { v1: m1, v2: m2 };
                self.enabled = true;
                self.lp.leave();
                self.prev_switches = Switches::EMPTY;
                self.reset_follow(enc, now);
            }
            Message::Targets(tg) => {
                if let Some(why) = self.motion_refusal() {
                    self.nack(t, why, board);
                } else {
                    let span_max = i64::from(self.max_span_counts());
                    let span = i64::from(tg.v2) - i64::from(tg.v1);
                    let in_rail = |v: i32| (0..=V2_HOME_COUNTS).contains(&v);
                    if !in_rail(tg.v1) || !in_rail(tg.v2) || span < 0 || span > span_max {
                        self.nack(t, NackReason::OutOfRange, board);
                        let detail = if in_rail(tg.v1) { tg.v2 } else { tg.v1 };
                        self.latch(Faults::TARGET_RANGE, detail, now, board);
                    } else if self.tx_seq.wrapping_sub(p.ack) > self.p.max_ack_lag {
                        self.nack(t, NackReason::StaleState, board);
                    } else {
                        // TARGETS is the host-closed (research) mode: it ends set-point mode.
                        self.lp.leave();
                        self.targets = tg;
                    }
                }
            }
            Message::Setpoint(sp) => {
                if let Some(why) = self.motion_refusal() {
                    self.nack(t, why, board);
                } else if self.lp.accept(sp, now, &self.p).is_err() {
                    self.nack(t, NackReason::OutOfRange, board);
                }
            }
            _ => self.nack(t, NackReason::UnknownType, board),
        }
    }

    fn reset_follow(&mut self, enc: Encoders, now: u64) {
        let (m1, m2, _) = self.counts(enc);
        self.follow1 = Follow {
            last: m1,
            since_us: now,
        };
        self.follow2 = Follow {
            last: m2,
            since_us: now,
        };
    }

    /// One tick: watchdog, homing, servo, checks, state stream; drives the motors
    /// ([`Board::set_motor`], 0 = braked) and queues the frames due.
    pub fn tick<B: Board>(&mut self, board: &mut B) {
        let now = board.now_us();
        let enc = board.encoders();
        let switches = board.switches();
        self.stats.ticks += 1;
        let (u1, u2) = self.control(now, enc, switches, board);
        let vmax = self.p.carriage_speed_max.max(1e-9);
        let drive = |u: f64| {
            #[allow(clippy::cast_possible_truncation)]
            let d = (u / vmax).clamp(-1.0, 1.0) as f32;
            if d.is_finite() {
                d
            } else {
                0.0
            }
        };
        board.set_motor(Motor::V1, drive(u1));
        board.set_motor(Motor::V2, drive(u2));
        self.stream(now, enc, switches, board);
    }

    /// Watchdog, homing, servo and checks: the carriage velocity commands \[m/s\].
    fn control<B: Board>(
        &mut self,
        now: u64,
        enc: Encoders,
        switches: Switches,
        board: &mut B,
    ) -> (f64, f64) {
        // Watchdog.
        let armed = self.handshaken || self.motors_active();
        if armed
            && !self.watchdog_tripped
            && now.saturating_sub(self.last_cmd_us) > self.watchdog_us
        {
            self.watchdog_tripped = true;
            self.stats.watchdog_trips += 1;
            let ms = now.saturating_sub(self.last_cmd_us) / 1000;
            self.latch(
                Faults::WATCHDOG,
                i32::try_from(ms).unwrap_or(i32::MAX),
                now,
                board,
            );
        }
        let (m1, m2, h) = self.counts(enc);
        let rising = Switches(switches.0 & !self.prev_switches.0);
        self.prev_switches = switches;
        let res = MOTOR_M_PER_COUNT;
        let servo = |target: i32, count: i32, gain: f64| {
            gain * f64::from(target.saturating_sub(count)) * res
        };
        let (mut u1, mut u2) = (0.0, 0.0);

        // Handle reference (any time during homing), and its plausibility check once homed.
        if rising.contains(Switches::HANDLE_INDEX) {
            if self.homing.is_some() && !self.handle_referenced {
                self.off_h = enc.handle; // count 0 at the index edge
                self.handle_referenced = true;
            } else if self.homed && h.abs() > 2 {
                self.latch(Faults::ENCODER, i32::from(h), now, board);
            }
        }

        match self.homing {
            Some(Homing::SeekV1) => {
                let v = -self.p.homing_speed;
                (u1, u2) = (v, v);
                if switches.contains(Switches::V1_HOME) {
                    self.off1 = enc.motor1; // count 0 at the switch edge
                    self.homing = Some(Homing::SeekV2);
                    self.reset_follow(enc, now);
                }
            }
            Some(Homing::SeekV2) => {
                let v = self.p.homing_speed;
                (u1, u2) = (v, v);
                if switches.contains(Switches::V2_HOME) {
                    self.off2 = enc.motor2; // count V2_HOME_COUNTS at the switch edge
                    self.homing = Some(Homing::Park { arrived_us: None });
                    self.reset_follow(enc, now);
                }
            }
            Some(Homing::Park { arrived_us }) => {
                let c = HANDLE_INDEX_M / res;
                let half = 0.5 * self.p.park_l_q / res;
                #[allow(clippy::cast_possible_truncation)]
                let (t1, t2) = (libm::round(c - half) as i32, libm::round(c + half) as i32);
                u1 = servo(t1, m1, self.p.servo_gain);
                u2 = servo(t2, m2, self.p.servo_gain);
                let there = (t1 - m1).abs() <= 2 && (t2 - m2).abs() <= 2;
                match (there, arrived_us) {
                    (true, None) => {
                        self.homing = Some(Homing::Park {
                            arrived_us: Some(now),
                        })
                    }
                    (true, Some(_)) if self.handle_referenced => {
                        self.homing = None;
                        self.homed = true;
                        self.targets = MotorTargets { v1: t1, v2: t2 };
                    }
                    (true, Some(at)) if now.saturating_sub(at) > 2_000_000 => {
                        self.latch(Faults::HOMING, i32::from(h), now, board);
                    }
                    _ => {}
                }
            }
            None => {
                if self.enabled && self.homed && self.lp.active() {
                    let input = LoopInput {
                        now,
                        boot_us: self.boot_us,
                        counts: (m1, m2, h),
                        switches,
                        setpoint_wd_us: self.setpoint_wd_us,
                        max_span: self.max_span_counts(),
                    };
                    let ev = self.lp.run(input, &self.p);
                    match ev {
                        LoopEvent::None => {}
                        LoopEvent::SetpointTimeout(ms) => {
                            self.report_event(Faults::SETPOINT_WATCHDOG, ms, now, board)
                        }
                        LoopEvent::Tripped(f) => {
                            self.latch(Faults::LOOP_LIMIT, i32::from(f.code()), now, board)
                        }
                    }
                    if let Some((v1, v2)) = self.lp.targets() {
                        self.targets = MotorTargets { v1, v2 };
                    }
                }
                if self.enabled && self.homed {
                    u1 = servo(self.targets.v1, m1, self.p.servo_gain);
                    u2 = servo(self.targets.v2, m2, self.p.servo_gain);
                }
            }
        }
        if self.homing.is_some()
            && now.saturating_sub(self.homing_started_us) as f64 * 1e-6 > self.p.homing_timeout_s
        {
            self.latch(Faults::HOMING, 0, now, board);
            (u1, u2) = (0.0, 0.0);
        }

        // Checks while the motors are under power outside homing.
        if self.enabled && self.homing.is_none() {
            if rising.intersects(Switches::V1_HOME | Switches::V2_HOME) {
                self.latch(Faults::END_STROKE, i32::from(switches.0), now, board);
            }
            if rising.contains(Switches::SPRING_END) {
                self.latch(Faults::SPRING_LIMIT, m2.saturating_sub(m1), now, board);
            }
        }
        if self.homed && self.homing.is_none() {
            let margin = 500; // 10 mm
            if switches.contains(Switches::V1_HOME) && m1 > margin {
                self.latch(Faults::SWITCH, m1, now, board);
            }
            if switches.contains(Switches::V2_HOME) && m2 < V2_HOME_COUNTS - margin {
                self.latch(Faults::SWITCH, m2, now, board);
            }
            if switches.contains(Switches::HANDLE_INDEX) && h.abs() > 20 {
                self.latch(Faults::SWITCH, i32::from(h), now, board);
            }
            // The handle stroke's end switches sit ±300 mm from the index (±316 counts).
            let end = HANDLE_END_COUNTS - 20;
            if switches.contains(Switches::HANDLE_MIN) && h > -end {
                self.latch(Faults::SWITCH, i32::from(h), now, board);
            }
            if switches.contains(Switches::HANDLE_MAX) && h < end {
                self.latch(Faults::SWITCH, i32::from(h), now, board);
            }
        }
        // Following error (stall or frozen motor encoder).
        if self.motors_active() {
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let to = (self.p.following_timeout_s * 1e6) as u64;
            let mut trip = None;
            for (f, (u, c), idx) in [
                (&mut self.follow1, (u1, m1), 1),
                (&mut self.follow2, (u2, m2), 2),
            ] {
                if c != f.last || u.abs() < 0.02 {
                    *f = Follow {
                        last: c,
                        since_us: now,
                    };
                } else if now.saturating_sub(f.since_us) > to {
                    trip = Some(idx);
                }
            }
            if let Some(idx) = trip {
                self.latch(Faults::FOLLOWING, idx, now, board);
            }
        }
        if !self.motors_active() {
            (u1, u2) = (0.0, 0.0);
        }
        (u1, u2)
    }

    /// The state stream: one `STATE` per state period once handshaken.
    fn stream<B: Board>(&mut self, now: u64, enc: Encoders, switches: Switches, board: &mut B) {
        if !(self.handshaken && now >= self.next_state_us) {
            return;
        }
        self.next_state_us = self
            .next_state_us
            .saturating_add(self.state_period_us)
            .max(now);
        let (m1, m2, h) = self.counts(enc);
        let (force, k) = self.lp.telemetry();
        #[allow(clippy::cast_possible_truncation)]
        let device_time_us = now.saturating_sub(self.boot_us) as u32;
        let st = DeviceState {
            seq: 0,
            ack: 0,
            device_time_us,
            motor1: m1,
            motor2: m2,
            handle: h,
            switches,
            status: self.status(),
            faults: self.faults,
            challenge: self.challenge,
            force_cn: force_cn(force),
            k_rendered_dnm: k_dnm(k),
            setpoint_age_ms: self.lp.setpoint_age_ms(now),
            overruns: self.lp.overruns(),
        };
        self.rx_overflow = false;
        self.stats.states += 1;
        self.send(Message::State(st), board);
    }
}

/// Force \[N\] → 0.01 N, saturated.
fn force_cn(f: f64) -> i16 {
    let v = libm::round(f * 100.0).clamp(f64::from(i16::MIN), f64::from(i16::MAX));
    #[allow(clippy::cast_possible_truncation)]
    let v = if v.is_finite() { v as i16 } else { 0 };
    v
}

/// Stiffness \[N/m\] → 0.1 N/m, saturated.
fn k_dnm(k: f64) -> u16 {
    let v = libm::round(k * 10.0).clamp(0.0, f64::from(u16::MAX));
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let v = if v.is_finite() { v as u16 } else { 0 };
    v
}

fn next_challenge(state: &mut u64) -> u32 {
    // xorshift64*, upper 32 bits.
    let mut x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    let v = x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 32;
    #[allow(clippy::cast_possible_truncation)]
    let v = v as u32;
    v
}
