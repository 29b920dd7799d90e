//! The simulated firmware (what the C firmware on the Arduino Due does): protocol, homing, position
//! servo, command watchdog, fault latching, e-stop with its challenge, the fresh-sequence rule, bounded
//! receive queue (protocol v2, `docs/protocol.md`).

use super::physics::Plant;
use crate::protocol::units::{
    HANDLE_INDEX_M, HANDLE_M_PER_COUNT, MOTOR_M_PER_COUNT, V2_HOME_COUNTS,
};
use crate::protocol::{
    DeviceState, EncodedFrame, FaultReport, Faults, HelloAck, Message, MotorTargets, Nack,
    NackReason, Packet, PacketDecoder, Status, Switches, DEFAULT_STATE_PERIOD_US,
    DEFAULT_WATCHDOG_MS, PROTOCOL_VERSION, WATCHDOG_RANGE_MS,
};
use std::collections::VecDeque;

/// Handle counts from the index to either end of the 600 mm handle stroke: 300 mm / 0.95 mm.
const HANDLE_END_COUNTS: i16 = 316;

/// Firmware parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirmwareParams {
    /// Firmware build version reported in the hello-ack.
    pub firmware_version: u16,
    /// Receive queue size (ChibiOS `SERIAL_BUFFERS_SIZE` default: 16). Unit: \[byte\].
    pub rx_queue: usize,
    /// Position servo gain: commanded carriage speed per metre of error. Unit: \[1/s\].
    pub servo_gain: f64,
    /// Homing speed. Unit: \[m/s\].
    pub homing_speed: f64,
    /// Spring pretension at the park pose after homing (l_q). Unit: \[m\].
    pub park_l_q: f64,
    /// Homing must finish within this. Unit: \[s\].
    pub homing_timeout_s: f64,
    /// Following error: a motor commanded faster than 0.02 m/s whose count does not change for this
    /// long latches `FOLLOWING`. Unit: \[s\].
    pub following_timeout_s: f64,
    /// Largest spring span l_q a target may ask for (the coil springs' end strokes). Unit: \[m\].
    pub l_q_max: f64,
    /// Targets whose header `ack` lags the device's frame sequence by more than this are refused
    /// (`NACK StaleState`, previous targets held): the host computed them from old states.
    pub max_ack_lag: u16,
}

impl FirmwareParams {
    /// Defaults for the prototype.
    pub fn linarm_prototype(l_q_max: f64) -> Self {
        Self {
            firmware_version: 0x0100,
            rx_queue: 16,
            servo_gain: 60.0,
            homing_speed: 0.2,
            park_l_q: 0.1,
            homing_timeout_s: 20.0,
            following_timeout_s: 0.1,
            l_q_max,
            max_ack_lag: 50,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Homing {
    SeekV1,
    SeekV2,
    Park { arrived_ns: Option<u64> },
}

#[derive(Debug, Clone, Copy, Default)]
struct Follow {
    last: i32,
    since_ns: u64,
}

/// Sensor-level faults the simulator injects.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct SensorFaults {
    pub frozen_m1: Option<i32>,
    pub frozen_m2: Option<i32>,
    pub frozen_handle: Option<i16>,
}

/// Firmware state.
#[derive(Debug, Clone)]
pub(crate) struct Firmware {
    p: FirmwareParams,
    pub boot_id: u16,
    boot_ns: u64,
    tx_seq: u16,
    /// Newest command `seq` processed since boot (`None` before the first hello): the header `ack`
    /// of every device frame, and the fresh-sequence baseline.
    newest_seq: Option<u16>,
    /// The e-stop challenge in every state; renewed when the e-stop latches and after every
    /// `CLEAR_ESTOP`.
    challenge: u32,
    /// Challenge generator (the firmware's TRNG; here xorshift64*, seeded per boot).
    rng: u64,
    handshaken: bool,
    watchdog_ns: u64,
    state_period_ns: u64,
    last_cmd_ns: u64,
    next_state_ns: u64,
    watchdog_tripped: bool,
    homed: bool,
    homing: Option<Homing>,
    homing_started_ns: u64,
    handle_referenced: bool,
    enabled: bool,
    estop: bool,
    faults: Faults,
    targets: MotorTargets,
    off1: f64,
    off2: f64,
    off_h: f64,
    rx_overflow: bool,
    decoder: PacketDecoder,
    /// The decoder's bad-frame count already added to `stats` (the stats survive a reboot).
    bad_seen: u64,
    rx_queue: VecDeque<u8>,
    prev_switches: Switches,
    follow1: Follow,
    follow2: Follow,
    pub sensors: SensorFaults,
    pub outbox: Vec<EncodedFrame>,
    pub stats: FirmwareStats,
}

/// Firmware counters.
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
}

impl Firmware {
    /// Power-on / reboot at `now` with the carriages and handle at the plant's positions (counts 0 there).
    /// `rng_seed` seeds the challenge generator (a TRNG on the Due).
    pub fn boot(
        p: FirmwareParams,
        boot_id: u16,
        rng_seed: u64,
        now_ns: u64,
        plant: &Plant,
    ) -> Self {
        // Decorrelated from the simulator's boot-id stream; xorshift must not start at 0.
        let mut rng = (rng_seed ^ 0xA076_1D64_78BD_642F) | 1;
        let challenge = next_challenge(&mut rng);
        Self {
            p,
            boot_id,
            boot_ns: now_ns,
            tx_seq: 0,
            newest_seq: None,
            challenge,
            rng,
            handshaken: false,
            watchdog_ns: u64::from(DEFAULT_WATCHDOG_MS) * 1_000_000,
            state_period_ns: u64::from(DEFAULT_STATE_PERIOD_US) * 1000,
            last_cmd_ns: now_ns,
            next_state_ns: now_ns,
            watchdog_tripped: false,
            homed: false,
            homing: None,
            homing_started_ns: 0,
            handle_referenced: false,
            enabled: false,
            estop: false,
            faults: Faults::EMPTY,
            targets: MotorTargets::default(),
            off1: plant.x1,
            off2: plant.x2,
            off_h: plant.xm,
            rx_overflow: false,
            decoder: PacketDecoder::new(),
            bad_seen: 0,
            rx_queue: VecDeque::with_capacity(p.rx_queue),
            prev_switches: Switches::EMPTY,
            follow1: Follow::default(),
            follow2: Follow::default(),
            sensors: SensorFaults::default(),
            outbox: Vec::new(),
            stats: FirmwareStats::default(),
        }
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
        let c = (self.p.l_q_max / MOTOR_M_PER_COUNT).floor();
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

    /// The UART ISR: one byte arrives. Dropped (and flagged) if the queue is full.
    pub fn isr_rx(&mut self, b: u8) {
        if self.rx_queue.len() >= self.p.rx_queue.max(1) {
            self.rx_overflow = true;
            self.stats.rx_overflow_bytes += 1;
        } else {
            self.rx_queue.push_back(b);
        }
    }

    /// The receive thread: drains the queue and executes complete commands.
    pub fn service_rx(&mut self, now_ns: u64, plant: &Plant) {
        while let Some(b) = self.rx_queue.pop_front() {
            if let Some(p) = self.decoder.push(b) {
                self.on_packet(p, now_ns, plant);
            }
        }
        let f = self.decoder.frame_stats();
        let bad = f.bad_frames + f.overflows + self.decoder.bad_bodies;
        self.stats.rx_bad_frames += bad.saturating_sub(self.bad_seen);
        self.bad_seen = bad;
    }

    fn counts(&self, plant: &Plant) -> (i32, i32, i16) {
        let m = |x: f64, off: f64, base: i32| -> i32 {
            let c = ((x - off) / MOTOR_M_PER_COUNT).round();
            #[allow(clippy::cast_possible_truncation)]
            let c = c.clamp(-1e9, 1e9) as i32;
            c.saturating_add(base)
        };
        let m1 = self
            .sensors
            .frozen_m1
            .unwrap_or_else(|| m(plant.x1, self.off1, 0));
        let v2_base = if self.homed || matches!(self.homing, Some(Homing::Park { .. })) {
            V2_HOME_COUNTS
        } else {
            0
        };
        let m2 = self
            .sensors
            .frozen_m2
            .unwrap_or_else(|| m(plant.x2, self.off2, v2_base));
        let h = self.sensors.frozen_handle.unwrap_or_else(|| {
            let c = ((plant.xm - self.off_h) / HANDLE_M_PER_COUNT).round();
            #[allow(clippy::cast_possible_truncation)]
            let c = c.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16;
            c
        });
        (m1, m2, h)
    }

    /// Current encoder counts (as the firmware reads them).
    pub fn encoder_counts(&self, plant: &Plant) -> (i32, i32, i16) {
        self.counts(plant)
    }

    fn send(&mut self, msg: Message) {
        self.tx_seq = self.tx_seq.wrapping_add(1);
        self.outbox
            .push(msg.encode(self.tx_seq, self.newest_seq.unwrap_or(0)));
    }

    fn nack(&mut self, rejected_type: u8, reason: NackReason) {
        self.stats.nacks += 1;
        self.send(Message::Nack(Nack {
            rejected_type,
            reason,
        }));
    }

    fn latch(&mut self, f: Faults, detail: i32, now_ns: u64) {
        let new = Faults(f.0 & !self.faults.0);
        self.faults.insert(f);
        self.enabled = false;
        if self.homing.take().is_some() {
            self.homed = false;
        }
        if !new.is_empty() {
            let ms = (now_ns.saturating_sub(self.boot_ns) / 1_000_000) & 0xFFFF;
            #[allow(clippy::cast_possible_truncation)]
            let device_time_ms = ms as u16;
            self.send(Message::Fault(FaultReport {
                faults: new,
                latched: self.faults,
                detail,
                device_time_ms,
            }));
        }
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

    fn on_packet(&mut self, p: Packet, now_ns: u64, plant: &Plant) {
        self.execute(p, now_ns, plant);
        // Every CLEAR_ESTOP attempt the device decodes, whatever the outcome, consumes the challenge:
        // a recorded CLEAR_ESTOP never matches again.
        if matches!(p.msg, Message::ClearEStop { .. }) {
            self.renew_challenge();
        }
    }

    fn execute(&mut self, p: Packet, now_ns: u64, plant: &Plant) {
        let t = p.msg.msg_type();
        if !p.msg.is_host_to_device() {
            self.nack(t, NackReason::UnknownType);
            return;
        }
        if let Message::Hello(h) = p.msg {
            if h.protocol_version != PROTOCOL_VERSION {
                self.nack(t, NackReason::BadVersion);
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
            self.watchdog_ns = u64::from(wd) * 1_000_000;
            self.state_period_ns = u64::from(sp) * 1000;
            self.handshaken = true;
            self.enabled = false; // a new session always starts disabled
            if self.homing.take().is_some() {
                self.homed = false;
            }
            self.last_cmd_ns = now_ns;
            self.watchdog_tripped = false;
            self.next_state_ns = now_ns + self.state_period_ns;
            self.stats.commands += 1;
            self.send(Message::HelloAck(HelloAck {
                protocol_version: PROTOCOL_VERSION,
                firmware_version: self.p.firmware_version,
                boot_id: self.boot_id,
                watchdog_ms: wd,
                state_period_us: sp,
            }));
            return;
        }
        if !self.handshaken {
            self.nack(t, NackReason::NotHandshaken);
            return;
        }
        if !self.is_fresh(p.seq) {
            // Replayed or duplicated: no watchdog feed, `ack` unchanged. A stop is never refused: a
            // replayed ESTOP still latches the e-stop (it can only make the device safer).
            if matches!(p.msg, Message::EStop) {
                self.estop = true;
                self.renew_challenge();
                self.latch(Faults::ESTOP, 0, now_ns);
            } else {
                self.stats.replayed += 1;
                self.nack(t, NackReason::Replayed);
            }
            return;
        }
        // Every fresh command of the session is processed: it becomes the `ack` and feeds the
        // watchdog, whether it is executed or refused below.
        self.newest_seq = Some(p.seq);
        self.last_cmd_ns = now_ns;
        self.watchdog_tripped = false;
        self.stats.commands += 1;
        match p.msg {
            Message::Heartbeat => {}
            Message::EStop => {
                self.estop = true;
                self.renew_challenge();
                self.latch(Faults::ESTOP, 0, now_ns);
            }
            Message::ClearEStop { challenge } => {
                if !self.estop {
                    self.nack(t, NackReason::NoEStop);
                } else if challenge != self.challenge {
                    self.nack(t, NackReason::BadChallenge);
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
                if self.homing.take().is_some() {
                    self.homed = false;
                }
            }
            Message::Home => {
                if self.estop {
                    self.nack(t, NackReason::EStopLatched);
                    return;
                }
                if self.homing.is_some() {
                    self.nack(t, NackReason::Busy);
                    return;
                }
                self.clear_faults();
                self.enabled = false;
                self.homed = false;
                self.handle_referenced = false;
                self.homing = Some(Homing::SeekV1);
                self.homing_started_ns = now_ns;
                self.reset_follow(plant, now_ns);
            }
            Message::Enable => {
                if self.estop {
                    self.nack(t, NackReason::EStopLatched);
                    return;
                }
                if self.homing.is_some() {
                    self.nack(t, NackReason::Busy);
                    return;
                }
                if !self.homed {
                    // No motion before homing: refused, and nothing changes (latched faults stay;
                    // `HOME` is what clears them on an unhomed device).
                    self.nack(t, NackReason::NotHomed);
                    return;
                }
                self.clear_faults();
                // Switch checks are edge-triggered against `prev_switches`; clearing it makes every
                // switch already closed at enable count as a closing edge at the next tick (a level
                // check): END_STROKE / SPRING_LIMIT latch again if their cause persists.
                let (m1, m2, _) = self.counts(plant);
                self.targets = MotorTargets { v1: m1, v2: m2 };
                self.enabled = true;
                self.prev_switches = Switches::EMPTY;
                self.reset_follow(plant, now_ns);
            }
            Message::Targets(tg) => {
                if self.homing.is_some() {
                    self.nack(t, NackReason::Busy);
                } else if !self.faults.is_empty() {
                    self.nack(t, NackReason::Faulted);
                } else if !self.homed {
                    self.nack(t, NackReason::NotHomed);
                } else if !self.enabled {
                    self.nack(t, NackReason::NotEnabled);
                } else {
                    let span_max = i64::from(self.max_span_counts());
                    let span = i64::from(tg.v2) - i64::from(tg.v1);
                    let in_rail = |v: i32| (0..=V2_HOME_COUNTS).contains(&v);
                    if !in_rail(tg.v1) || !in_rail(tg.v2) || span < 0 || span > span_max {
                        self.nack(t, NackReason::OutOfRange);
                        let detail = if in_rail(tg.v1) { tg.v2 } else { tg.v1 };
                        self.latch(Faults::TARGET_RANGE, detail, now_ns);
                    } else if self.tx_seq.wrapping_sub(p.ack) > self.p.max_ack_lag {
                        self.nack(t, NackReason::StaleState);
                    } else {
                        self.targets = tg;
                    }
                }
            }
            _ => self.nack(t, NackReason::UnknownType),
        }
    }

    fn reset_follow(&mut self, plant: &Plant, now_ns: u64) {
        let (m1, m2, _) = self.counts(plant);
        self.follow1 = Follow {
            last: m1,
            since_ns: now_ns,
        };
        self.follow2 = Follow {
            last: m2,
            since_ns: now_ns,
        };
    }

    /// One control tick at `now`: watchdog, homing, servo, checks, state stream. Returns the carriage
    /// velocity commands \[m/s\] (0 = braked). `switches` are the switch readings (possibly stuck).
    pub fn tick(&mut self, now_ns: u64, plant: &Plant, switches: Switches) -> (f64, f64) {
        // Watchdog.
        let armed = self.handshaken || self.motors_active();
        if armed
            && !self.watchdog_tripped
            && now_ns.saturating_sub(self.last_cmd_ns) > self.watchdog_ns
        {
            self.watchdog_tripped = true;
            self.stats.watchdog_trips += 1;
            let ms = now_ns.saturating_sub(self.last_cmd_ns) / 1_000_000;
            self.latch(
                Faults::WATCHDOG,
                i32::try_from(ms).unwrap_or(i32::MAX),
                now_ns,
            );
        }
        let (m1, m2, h) = self.counts(plant);
        let rising = Switches(switches.0 & !self.prev_switches.0);
        self.prev_switches = switches;
        let res = MOTOR_M_PER_COUNT;
        let servo = |target: i32, count: i32, gain: f64| {
            gain * f64::from(target.saturating_sub(count)) * res
        };
        let (mut u1, mut u2) = (0.0, 0.0);

        // Handle reference (any time during homing), and its plausibility check once homed.
        if rising.contains(Switches::HANDLE_INDEX) {
            let genuine = (plant.xm - HANDLE_INDEX_M).abs() <= 0.5e-3;
            if self.homing.is_some() && !self.handle_referenced {
                self.off_h = if genuine { HANDLE_INDEX_M } else { plant.xm };
                self.handle_referenced = true;
            } else if self.homed && h.abs() > 2 {
                self.latch(Faults::ENCODER, i32::from(h), now_ns);
            }
        }

        match self.homing {
            Some(Homing::SeekV1) => {
                let v = -self.p.homing_speed;
                (u1, u2) = (v, v);
                if switches.contains(Switches::V1_HOME) {
                    self.off1 = plant.x1; // count 0 at the switch edge
                    self.homing = Some(Homing::SeekV2);
                    self.reset_follow(plant, now_ns);
                }
            }
            Some(Homing::SeekV2) => {
                let v = self.p.homing_speed;
                (u1, u2) = (v, v);
                if switches.contains(Switches::V2_HOME) {
                    self.off2 = plant.x2; // count V2_HOME_COUNTS at the switch edge
                    self.homing = Some(Homing::Park { arrived_ns: None });
                    self.reset_follow(plant, now_ns);
                }
            }
            Some(Homing::Park { arrived_ns }) => {
                let c = HANDLE_INDEX_M / res;
                let half = 0.5 * self.p.park_l_q / res;
                #[allow(clippy::cast_possible_truncation)]
                let (t1, t2) = ((c - half).round() as i32, (c + half).round() as i32);
                u1 = servo(t1, m1, self.p.servo_gain);
                u2 = servo(t2, m2, self.p.servo_gain);
                let there = (t1 - m1).abs() <= 2 && (t2 - m2).abs() <= 2;
                match (there, arrived_ns) {
                    (true, None) => {
                        self.homing = Some(Homing::Park {
                            arrived_ns: Some(now_ns),
                        })
                    }
                    (true, Some(_)) if self.handle_referenced => {
                        self.homing = None;
                        self.homed = true;
                        self.targets = MotorTargets { v1: t1, v2: t2 };
                    }
                    (true, Some(at)) if now_ns.saturating_sub(at) > 2_000_000_000 => {
                        self.latch(Faults::HOMING, i32::from(h), now_ns);
                    }
                    _ => {}
                }
            }
            None => {
                if self.enabled && self.homed {
                    u1 = servo(self.targets.v1, m1, self.p.servo_gain);
                    u2 = servo(self.targets.v2, m2, self.p.servo_gain);
                }
            }
        }
        if self.homing.is_some()
            && now_ns.saturating_sub(self.homing_started_ns) as f64 * 1e-9 > self.p.homing_timeout_s
        {
            self.latch(Faults::HOMING, 0, now_ns);
            (u1, u2) = (0.0, 0.0);
        }

        // Checks while the motors are under power outside homing.
        if self.enabled && self.homing.is_none() {
            if rising.intersects(Switches::V1_HOME | Switches::V2_HOME) {
                self.latch(Faults::END_STROKE, i32::from(switches.0), now_ns);
            }
            if rising.contains(Switches::SPRING_END) {
                self.latch(Faults::SPRING_LIMIT, m2.saturating_sub(m1), now_ns);
            }
        }
        if self.homed && self.homing.is_none() {
            let margin = 500; // 10 mm
            if switches.contains(Switches::V1_HOME) && m1 > margin {
                self.latch(Faults::SWITCH, m1, now_ns);
            }
            if switches.contains(Switches::V2_HOME) && m2 < V2_HOME_COUNTS - margin {
                self.latch(Faults::SWITCH, m2, now_ns);
            }
            if switches.contains(Switches::HANDLE_INDEX) && h.abs() > 20 {
                self.latch(Faults::SWITCH, i32::from(h), now_ns);
            }
            // The handle stroke's end switches sit ±300 mm from the index (±316 counts).
            let end = HANDLE_END_COUNTS - 20;
            if switches.contains(Switches::HANDLE_MIN) && h > -end {
                self.latch(Faults::SWITCH, i32::from(h), now_ns);
            }
            if switches.contains(Switches::HANDLE_MAX) && h < end {
                self.latch(Faults::SWITCH, i32::from(h), now_ns);
            }
        }
        // Following error (stall or frozen motor encoder).
        if self.motors_active() {
            let to = (self.p.following_timeout_s * 1e9) as u64;
            let mut trip = None;
            for (f, (u, c), idx) in [
                (&mut self.follow1, (u1, m1), 1),
                (&mut self.follow2, (u2, m2), 2),
            ] {
                if c != f.last || u.abs() < 0.02 {
                    *f = Follow {
                        last: c,
                        since_ns: now_ns,
                    };
                } else if now_ns.saturating_sub(f.since_ns) > to {
                    trip = Some(idx);
                }
            }
            if let Some(idx) = trip {
                self.latch(Faults::FOLLOWING, idx, now_ns);
            }
        }
        if !self.motors_active() {
            (u1, u2) = (0.0, 0.0);
        }

        // State stream.
        if self.handshaken && now_ns >= self.next_state_ns {
            self.next_state_ns = self
                .next_state_ns
                .saturating_add(self.state_period_ns)
                .max(now_ns);
            let (m1, m2, h) = self.counts(plant);
            #[allow(clippy::cast_possible_truncation)]
            let device_time_us = (now_ns.saturating_sub(self.boot_ns) / 1000) as u32;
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
            };
            self.rx_overflow = false;
            self.stats.states += 1;
            self.send(Message::State(st));
        }
        (u1, u2)
    }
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
