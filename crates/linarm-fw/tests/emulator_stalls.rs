//! The firmware core on a host-side model of the QEMU board (`firmware/qemu`): the plant inside the
//! image, advanced to the board's clock whenever the firmware reads a sensor or sets a drive, and an
//! emulated CPU that stalls while its clock runs on (a loaded host descheduling QEMU). Seeded stalls
//! at random clock readings, inside ticks as between them; a host streaming set-points every 10 ms.
//! With the stall cap of `StallSkip::EMULATOR_MAX_GAP_US` no run latches a fault; with a 50 ms cap
//! (the QEMU board's earlier one) the plant moves up to 50 ms unobserved and some runs latch faults
//! no real device could have (the reason for the cap; `firmware/README.md`).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]
use linarm_fw::{
    Board, Encoders, Firmware, FirmwareParams, Motor, PatientModel, Plant, PlantParams, StallSkip,
};
use linarm_proto::{
    DeviceState, Hello, Message, Packet, PacketDecoder, SetpointCmd, Status, Switches,
    PROTOCOL_VERSION,
};
use std::collections::VecDeque;

/// The emulated board: raw (host) time, the device's time through `skip`, the plant, two byte
/// queues, and the stall model (one clock reading in `stall_per` stalls up to `stall_max_us`).
struct Q {
    raw_us: u64,
    skip: StallSkip,
    plant: Plant,
    params: PlantParams,
    drive: [f32; 2],
    plant_us: u64,
    plant_t: f64,
    rx: VecDeque<u8>,
    tx: Vec<u8>,
    rng: u64,
    stall_per: u64,
    stall_max_us: u64,
}
impl Q {
    fn rnd(&mut self) -> u64 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 7;
        self.rng ^= self.rng << 17;
        self.rng
    }
    fn read_clock(&mut self) -> u64 {
        // each reading costs a little emulated time; sometimes the emulator stalls right here
        let r = self.rnd();
        self.raw_us += 3;
        if r % self.stall_per == 0 {
            self.raw_us += 1 + (r >> 20) % self.stall_max_us;
        }
        self.skip.device_us(self.raw_us)
    }
    fn advance_plant(&mut self) {
        let now = self.read_clock();
        let dt = now.saturating_sub(self.plant_us);
        if dt == 0 {
            return;
        }
        let dt = dt.min(self.skip.max_gap_us());
        let n = dt.div_ceil(100);
        let h = dt as f64 * 1e-6 / n as f64;
        for _ in 0..n {
            self.plant.step_drive(
                &self.params,
                h,
                self.drive,
                &PatientModel::Free,
                self.plant_t,
            );
            self.plant_t += h;
        }
        self.plant_us = now;
    }
}
impl Board for Q {
    fn now_us(&mut self) -> u64 {
        self.read_clock()
    }
    fn encoders(&mut self) -> Encoders {
        self.advance_plant();
        self.plant.encoders()
    }
    fn switches(&mut self) -> Switches {
        self.advance_plant();
        self.plant.switches(&self.params)
    }
    fn set_motor(&mut self, m: Motor, d: f32) {
        self.advance_plant();
        self.drive[m as usize] = if d.is_finite() {
            d.clamp(-1.0, 1.0)
        } else {
            0.0
        };
    }
    fn uart_read(&mut self) -> Option<u8> {
        self.rx.pop_front()
    }
    fn uart_write(&mut self, f: &[u8]) -> bool {
        self.tx.extend_from_slice(f);
        true
    }
}

/// A session: handshake, homing, enable, then 20 s of set-points sweeping ±80 mm; the first fault
/// the host sees in a state is the error.
fn run(seed: u64, max_gap_us: u64, stall_per: u64, stall_max_us: u64) -> Result<(), String> {
    let params = PlantParams::linarm_prototype();
    let mut b = Q {
        raw_us: 0,
        skip: StallSkip::new(max_gap_us),
        plant: Plant::at_rest(0.35, 0.45, 0.40),
        params,
        drive: [0.0; 2],
        plant_us: 0,
        plant_t: 0.0,
        rx: VecDeque::new(),
        tx: Vec::new(),
        rng: seed | 1,
        stall_per,
        stall_max_us,
    };
    let mut fw = Firmware::boot(
        FirmwareParams::linarm_prototype(2.0 * params.spring.l_t_max()),
        1,
        2,
        &mut b,
    );
    let mut dec = PacketDecoder::new();
    let mut seq: u16 = 0;
    let mut last: Option<DeviceState> = None;
    let mut last_tick = 0u64;
    let mut next_host_us = 0u64;
    let mut phase = 0; // 0 hello,1 homing,2 enable,3 exercise
    let mut t_ex = 0.0f64;
    let mut sent_hello = false;
    while b.raw_us < 60_000_000 {
        let ticks = b.raw_us / 1000;
        if ticks != last_tick {
            last_tick = ticks;
            b.advance_plant();
            fw.tick(&mut b);
        }
        // host: every 10 ms of raw (host) time
        if b.raw_us >= next_host_us {
            next_host_us = b.raw_us + 10_000;
            for x in std::mem::take(&mut b.tx) {
                if let Some(p) = dec.push(x) {
                    let p: Packet = p;
                    if let Message::State(s) = p.msg {
                        last = Some(s);
                    }
                }
            }
            if let Some(s) = last {
                if !s.faults.is_empty() {
                    return Err(format!(
                        "faults {} status {} phase {phase} t_ex {t_ex:.2} raw {} skipped {}",
                        s.faults,
                        s.status,
                        b.raw_us,
                        b.skip.skipped_us()
                    ));
                }
            }
            let ack = last.map_or(0, |s| s.seq);
            let msg = match phase {
                0 => {
                    if !sent_hello {
                        sent_hello = true;
                        Some(Message::Hello(Hello {
                            protocol_version: PROTOCOL_VERSION,
                            watchdog_ms: 2000,
                            state_period_us: 1000,
                            setpoint_watchdog_ms: 0,
                        }))
                    } else if last.is_some() {
                        phase = 1;
                        Some(Message::Home)
                    } else {
                        None
                    }
                }
                1 => {
                    if last.is_some_and(|s| s.status.contains(Status::HOMED)) {
                        phase = 2;
                        Some(Message::Enable)
                    } else {
                        Some(Message::Heartbeat)
                    }
                }
                2 => {
                    if last.is_some_and(|s| s.status.contains(Status::ENABLED)) {
                        phase = 3;
                    }
                    Some(Message::Heartbeat)
                }
                _ => {
                    t_ex += 0.01;
                    if t_ex > 20.0 {
                        return Ok(());
                    }
                    let x = 0.40 + 0.08 * (t_ex * 2.5).sin();
                    Some(Message::Setpoint(
                        SetpointCmd::from_si(1, x, x, 200.0, 0.0, 0.0, 0.0).unwrap(),
                    ))
                }
            };
            if let Some(m) = msg {
                seq = seq.wrapping_add(1);
                b.rx.extend(m.encode(seq, ack).as_bytes());
            }
        }
        let mut n = 0;
        while n < 16 {
            let Some(x) = b.rx.pop_front() else { break };
            fw.isr_rx(x);
            n += 1;
        }
        if n > 0 {
            fw.service_rx(&mut b);
            continue;
        }
        // wfi: to the next ms or host event
        let next = ((b.raw_us / 1000) + 1) * 1000;
        b.raw_us = next.min(next_host_us).max(b.raw_us + 1);
    }
    Err("timeout".into())
}

/// The seeds that latched a fault with stall cap `max_gap_us` (20 sessions, stalls of up to 120 ms
/// at one clock reading in 400).
fn faulted(max_gap_us: u64) -> Vec<(u64, String)> {
    (1..=20u64)
        .filter_map(|seed| {
            run(seed * 7919, max_gap_us, 400, 120_000)
                .err()
                .map(|e| (seed, e))
        })
        .collect()
}

#[test]
fn emulator_stalls_skipped_beyond_two_periods_latch_no_fault() {
    let bad = faulted(StallSkip::EMULATOR_MAX_GAP_US);
    assert!(bad.is_empty(), "{bad:?}");
}

#[test]
fn emulator_stalls_caught_up_to_50_ms_latch_faults_no_real_device_could() {
    // The same sessions with the QEMU board's earlier 50 ms cap: the check above can fail.
    let bad = faulted(50_000);
    eprintln!("50 ms cap: {} of 20 sessions faulted: {bad:?}", bad.len());
    assert!(!bad.is_empty(), "no session faulted with a 50 ms cap");
    for (_, e) in &bad {
        assert!(
            ["ENCODER", "HOMING", "FOLLOWING"]
                .iter()
                .any(|f| e.contains(f)),
            "{e}"
        );
    }
}
