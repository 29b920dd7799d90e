//! Set-point mode (protocol v3) on the firmware core, with the simulated plant on a test board and a
//! simulated clock (no wall clock anywhere): the device renders the streamed set-points with its
//! own loop, and the set-point watchdog ramps to the passive state and reports it.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_fw::{
    Board, Encoders, Firmware, FirmwareParams, Motor, PatientModel, Plant, PlantParams,
};
use linarm_proto::{
    DeviceState, Faults, Hello, Message, NackReason, Packet, PacketDecoder, SetpointCmd, Status,
    Switches, PROTOCOL_VERSION,
};
use std::collections::VecDeque;

/// The plant, a µs clock and two byte queues (no wire time).
struct TestBoard {
    t_us: u64,
    plant: Plant,
    params: PlantParams,
    patient: PatientModel,
    rx: VecDeque<u8>,
    tx: Vec<u8>,
    drive: [f32; 2],
}

impl Board for TestBoard {
    fn now_us(&mut self) -> u64 {
        self.t_us
    }
    fn encoders(&mut self) -> Encoders {
        self.plant.encoders()
    }
    fn switches(&mut self) -> Switches {
        self.plant.switches(&self.params)
    }
    fn set_motor(&mut self, m: Motor, d: f32) {
        self.drive[m as usize] = d;
    }
    fn uart_read(&mut self) -> Option<u8> {
        self.rx.pop_front()
    }
    fn uart_write(&mut self, f: &[u8]) -> bool {
        self.tx.extend_from_slice(f);
        true
    }
}

struct Rig {
    b: TestBoard,
    fw: Firmware,
    dec: PacketDecoder,
    seq: u16,
    got: Vec<Packet>,
}

impl Rig {
    fn new() -> Self {
        let params = PlantParams::linarm_prototype();
        let mut b = TestBoard {
            t_us: 0,
            plant: Plant::at_rest(0.35, 0.45, 0.40),
            params,
            patient: PatientModel::Free,
            rx: VecDeque::new(),
            tx: Vec::new(),
            drive: [0.0; 2],
        };
        let fw = Firmware::boot(
            FirmwareParams::linarm_prototype(2.0 * params.spring.l_t_max()),
            1,
            2,
            &mut b,
        );
        Self {
            b,
            fw,
            dec: PacketDecoder::new(),
            seq: 0,
            got: Vec::new(),
        }
    }
    fn send(&mut self, m: Message) {
        self.seq += 1;
        let ack = self.last_state().map_or(0, |s| s.seq);
        self.b.rx.extend(m.encode(self.seq, ack).as_bytes());
    }
    /// Runs the device for `ms` milliseconds in 100 µs steps (firmware tick + plant step).
    fn run_ms(&mut self, ms: u64) {
        for _ in 0..ms * 10 {
            self.b.t_us += 100;
            // The receive thread keeps up with the interrupt (the queue holds 16 bytes).
            while let Some(x) = self.b.uart_read() {
                self.fw.isr_rx(x);
                self.fw.service_rx(&mut self.b);
            }
            self.fw.tick(&mut self.b);
            let t = self.b.t_us as f64 * 1e-6;
            let (d, pat) = (self.b.drive, self.b.patient);
            self.b.plant.step_drive(&self.b.params, 1e-4, d, &pat, t);
        }
        let bytes = std::mem::take(&mut self.b.tx);
        for x in bytes {
            if let Some(p) = self.dec.push(x) {
                self.got.push(p);
            }
        }
    }
    /// Runs the device for `periods` board ticks of 1 ms each plus `jitter_us(i)` (a SysTick's
    /// jitter, or a gap), the plant stepped in 100 µs substeps in between.
    fn run_ticks(&mut self, periods: u64, mut jitter_us: impl FnMut(u64) -> i64) {
        for i in 0..periods {
            let step = u64::try_from(1000 + jitter_us(i)).unwrap();
            let t0 = self.b.t_us;
            let mut done = 0;
            while done < step {
                let h = (step - done).min(100);
                done += h;
                let t = (t0 + done) as f64 * 1e-6;
                let (d, pat) = (self.b.drive, self.b.patient);
                self.b
                    .plant
                    .step_drive(&self.b.params, h as f64 * 1e-6, d, &pat, t);
            }
            self.b.t_us = t0 + step;
            while let Some(x) = self.b.uart_read() {
                self.fw.isr_rx(x);
                self.fw.service_rx(&mut self.b);
            }
            self.fw.tick(&mut self.b);
        }
        let bytes = std::mem::take(&mut self.b.tx);
        for x in bytes {
            if let Some(p) = self.dec.push(x) {
                self.got.push(p);
            }
        }
    }
    fn last_state(&self) -> Option<DeviceState> {
        self.got.iter().rev().find_map(|p| match p.msg {
            Message::State(s) => Some(s),
            _ => None,
        })
    }
    fn nacks(&self) -> Vec<NackReason> {
        self.got
            .iter()
            .filter_map(|p| match p.msg {
                Message::Nack(n) => Some(n.reason),
                _ => None,
            })
            .collect()
    }
    /// Handshake (command watchdog 2 s, set-point watchdog 500 ms), home, enable.
    fn ready(&mut self) {
        self.send(Message::Hello(Hello {
            protocol_version: PROTOCOL_VERSION,
            watchdog_ms: 2000,
            state_period_us: 1000,
            setpoint_watchdog_ms: 0,
        }));
        self.run_ms(5);
        let ack = self.got.iter().find_map(|p| match p.msg {
            Message::HelloAck(a) => Some(a),
            _ => None,
        });
        assert_eq!(
            ack.unwrap().setpoint_watchdog_ms,
            500,
            "the default is announced"
        );
        self.send(Message::Home);
        for _ in 0..100 {
            self.run_ms(100);
            self.send(Message::Heartbeat);
            if self.last_state().unwrap().status.contains(Status::HOMED) {
                break;
            }
        }
        assert!(self.last_state().unwrap().status.contains(Status::HOMED));
        self.send(Message::Enable);
        self.run_ms(5);
        assert!(self.last_state().unwrap().status.contains(Status::ENABLED));
    }
    fn setpoint(&mut self, x: f64, k_d: f64) {
        let sp = SetpointCmd::from_si(1, x, x, k_d, 0.0, 0.0, 0.0).unwrap();
        self.send(Message::Setpoint(sp));
    }
}

#[test]
fn setpoints_are_rendered_by_the_device_loop() {
    let mut r = Rig::new();
    r.ready();
    r.b.patient = PatientModel::Push { force_n: 4.0 };
    // 2 s of set-points at 50 Hz: hold 0.40 m at 200 N/m against a 4 N push.
    for _ in 0..100 {
        r.setpoint(0.40, 200.0);
        r.run_ms(20);
    }
    let s = r.last_state().unwrap();
    assert!(
        s.status.contains(Status::SETPOINT_MODE | Status::ENABLED),
        "{}",
        s.status
    );
    assert!(
        s.faults.is_empty() && r.nacks().is_empty(),
        "{} {:?}",
        s.faults,
        r.nacks()
    );
    assert!(s.setpoint_age_ms <= 20, "age {}", s.setpoint_age_ms);
    assert!((s.k_rendered() - 200.0).abs() < 0.1, "k {}", s.k_rendered());
    // The device's force estimate sees the push (±the Fig. 15 quantisation bound, ~1 N here).
    assert!((s.force_n() - 4.0).abs() < 1.0, "force {}", s.force_n());
    // Eq 7 rendered: the handle sits f/k_d = 20 mm beyond the anchor (quantisation: one count).
    let x_m = s.handle_m();
    assert!((x_m - 0.42).abs() < 2.0e-3, "x_m {x_m}");
    assert!(
        (r.b.plant.xm - 0.42).abs() < 2.0e-3,
        "true x_m {}",
        r.b.plant.xm
    );
    assert_eq!(s.overruns, 0);
}

#[test]
fn the_setpoint_watchdog_ramps_to_passive_reports_it_and_stays_passive_until_enable() {
    let mut r = Rig::new();
    r.ready();
    for _ in 0..50 {
        r.setpoint(0.40, 300.0);
        r.run_ms(20);
    }
    assert!((r.last_state().unwrap().k_rendered() - 300.0).abs() < 0.1);
    // The host stops sending set-points; it still feeds the command watchdog.
    let fault_frames = |r: &Rig| {
        r.got
            .iter()
            .filter(|p| matches!(p.msg, Message::Fault(f) if f.faults == Faults::SETPOINT_WATCHDOG))
            .count()
    };
    let mut t_stale = None;
    let mut k_at = Vec::new();
    for ms in (10..=1500).step_by(10) {
        r.run_ms(10);
        if ms % 200 == 0 {
            r.send(Message::Heartbeat);
        }
        let s = r.last_state().unwrap();
        if t_stale.is_none() && s.status.contains(Status::SETPOINT_STALE) {
            t_stale = Some(ms);
        }
        // (the last set-point arrived 20 ms before this loop started)
        k_at.push((ms, s.k_rendered()));
    }
    let t_stale = t_stale.expect("SETPOINT_STALE set");
    let age = t_stale + 20;
    assert!(
        (500..=520).contains(&age),
        "stale {age} ms after the last set-point"
    );
    assert_eq!(fault_frames(&r), 1, "the event is reported once");
    let f = r
        .got
        .iter()
        .find_map(|p| match p.msg {
            Message::Fault(f) if f.faults == Faults::SETPOINT_WATCHDOG => Some(f),
            _ => None,
        })
        .unwrap();
    assert!(f.latched.is_empty(), "never latched");
    assert!((500..=520).contains(&f.detail), "detail {}", f.detail);
    // The stiffness ramps down (monotone) to 0 within the 0.5 s ramp; the device stays enabled.
    let after: Vec<f64> = k_at
        .iter()
        .filter(|(t, _)| *t >= t_stale)
        .map(|x| x.1)
        .collect();
    assert!(after.windows(2).all(|w| w[1] <= w[0] + 1e-9), "{after:?}");
    let at_half = k_at.iter().find(|(t, _)| *t == t_stale + 250).unwrap().1;
    assert!(at_half > 100.0 && at_half < 200.0, "half-way {at_half}");
    let s = r.last_state().unwrap();
    assert_eq!(s.k_rendered(), 0.0);
    assert!(s
        .status
        .contains(Status::ENABLED | Status::SETPOINT_MODE | Status::SETPOINT_STALE));
    assert!(s.faults.is_empty(), "{}", s.faults);
    assert_eq!(r.fw.stats().setpoint_timeouts, 1);
    // Passive: a push moves the handle freely (no spring pulls it back).
    let x0 = r.b.plant.xm;
    r.b.patient = PatientModel::Push { force_n: 5.0 };
    for _ in 0..5 {
        r.run_ms(100);
        r.send(Message::Heartbeat);
    }
    assert!(r.b.plant.xm - x0 > 0.03, "moved {} m", r.b.plant.xm - x0);
    r.b.patient = PatientModel::Free;
    // A returning host's set-points are taken but not rendered: still passive, still reported.
    r.setpoint(0.40, 250.0);
    r.run_ms(5);
    let s = r.last_state().unwrap();
    assert!(s.status.contains(Status::SETPOINT_STALE), "{}", s.status);
    assert_eq!(s.k_rendered(), 0.0);
    assert!(s.setpoint_age_ms <= 5 && r.nacks().is_empty());
    // The operator's ENABLE, then set-points render again.
    r.send(Message::Enable);
    r.setpoint(0.40, 250.0);
    r.run_ms(5);
    let s = r.last_state().unwrap();
    assert!(!s.status.contains(Status::SETPOINT_STALE));
    assert!((s.k_rendered() - 250.0).abs() < 0.1, "{}", s.k_rendered());
}

#[test]
fn setpoints_are_refused_unless_enabled_and_in_range_and_targets_end_setpoint_mode() {
    let mut r = Rig::new();
    r.send(Message::Hello(Hello {
        protocol_version: PROTOCOL_VERSION,
        watchdog_ms: 2000,
        state_period_us: 1000,
        setpoint_watchdog_ms: 7, // below the minimum: clamped
    }));
    r.run_ms(2);
    assert!(r
        .got
        .iter()
        .any(|p| matches!(p.msg, Message::HelloAck(a) if a.setpoint_watchdog_ms == 20)));
    r.setpoint(0.4, 100.0);
    r.run_ms(2);
    assert_eq!(r.nacks(), vec![NackReason::NotHomed]);
    let mut r = Rig::new();
    r.ready();
    let mut bad = SetpointCmd::from_si(1, 0.4, 0.4, 100.0, 0.0, 0.0, 0.0).unwrap();
    bad.mode = 9;
    r.send(Message::Setpoint(bad));
    bad.mode = 1;
    bad.x_ref_um = 900_000;
    r.send(Message::Setpoint(bad));
    r.run_ms(2);
    assert_eq!(
        r.nacks(),
        vec![NackReason::OutOfRange, NackReason::OutOfRange]
    );
    assert!(
        r.last_state().unwrap().faults.is_empty(),
        "a refused set-point latches nothing"
    );
    r.setpoint(0.4, 100.0);
    r.run_ms(10);
    assert!(r
        .last_state()
        .unwrap()
        .status
        .contains(Status::SETPOINT_MODE));
    let s = r.last_state().unwrap();
    r.send(Message::Targets(linarm_proto::MotorTargets {
        v1: s.motor1,
        v2: s.motor2,
    }));
    r.run_ms(2);
    let s = r.last_state().unwrap();
    assert!(!s.status.contains(Status::SETPOINT_MODE) && s.status.contains(Status::ENABLED));
    assert_eq!(s.k_rendered_dnm, 0);
}

#[test]
fn tick_jitter_counts_no_overrun_and_a_real_gap_counts_one() {
    let mut r = Rig::new();
    r.ready();
    // A 1 kHz board tick with ±40 µs of jitter (early and late alternately, as QEMU's SysTick
    // comes): 3 s of set-points at 100 Hz, not one overrun.
    let jitter = |i: u64| [-40, 35, -25, 40, -10, 0, 20, -35][(i % 8) as usize];
    for _ in 0..300 {
        r.setpoint(0.40, 200.0);
        r.run_ticks(10, jitter);
    }
    let s = r.last_state().unwrap();
    assert!(s.status.contains(Status::SETPOINT_MODE), "{}", s.status);
    assert_eq!(s.overruns, 0, "jitter is not an overrun");
    assert!((s.k_rendered() - 200.0).abs() < 0.1);
    // One board tick 3 periods long (the loop could not run for two periods): one overrun.
    r.setpoint(0.40, 200.0);
    r.run_ticks(10, |i| if i == 4 { 2000 } else { 0 });
    assert_eq!(r.last_state().unwrap().overruns, 1);
    // And the schedule restarts after it: jitter again, no more overruns.
    for _ in 0..50 {
        r.setpoint(0.40, 200.0);
        r.run_ticks(10, jitter);
    }
    let s = r.last_state().unwrap();
    assert_eq!(s.overruns, 1);
    assert!(s.faults.is_empty(), "{}", s.faults);
}

#[test]
fn a_safety_limit_in_the_device_loop_latches_loop_limit_and_disables() {
    let mut r = Rig::new();
    r.ready();
    for _ in 0..20 {
        r.setpoint(0.40, 200.0);
        r.run_ms(10);
    }
    assert!(r.last_state().unwrap().faults.is_empty());
    // A hand pushing far harder than the device's 50 N force limit.
    r.b.patient = PatientModel::Push { force_n: 90.0 };
    for _ in 0..100 {
        r.setpoint(0.40, 200.0);
        r.run_ms(10);
        if !r.last_state().unwrap().faults.is_empty() {
            break;
        }
    }
    let s = r.last_state().unwrap();
    assert!(s.faults.contains(Faults::LOOP_LIMIT), "{}", s.faults);
    assert!(!s.status.contains(Status::ENABLED), "{}", s.status);
    assert!(!s.status.contains(Status::SETPOINT_MODE), "{}", s.status);
    let f = r
        .got
        .iter()
        .find_map(|p| match p.msg {
            Message::Fault(f) if f.faults.contains(Faults::LOOP_LIMIT) => Some(f),
            _ => None,
        })
        .expect("a FAULT frame names it");
    assert!(f.latched.contains(Faults::LOOP_LIMIT));
    assert!(f.detail > 0, "the host fault code in the detail");
    // Latched: set-points are refused until the operator's ENABLE.
    r.b.patient = PatientModel::Free;
    r.setpoint(0.40, 200.0);
    r.run_ms(5);
    assert!(!r.nacks().is_empty());
}

#[test]
fn poll_uart_takes_only_what_fits_and_a_board_holding_several_frames_loses_none() {
    let mut r = Rig::new();
    r.ready();
    let before = r.fw.stats();
    // Eight set-points at once in the board's buffer: far more than the 16-byte queue.
    for k in 0..8 {
        r.setpoint(0.40, 100.0 + 10.0 * f64::from(k));
    }
    let held = r.b.rx.len();
    assert!(held > 8 * 16, "{held} bytes waiting");
    let mut polls = 0;
    loop {
        let moved = r.fw.poll_uart(&mut r.b);
        assert!(moved <= 16, "at most the queue's size: {moved}");
        if moved == 0 {
            break;
        }
        polls += 1;
        r.fw.service_rx(&mut r.b);
    }
    assert!(r.b.rx.is_empty());
    assert!(polls >= held / 16, "{polls} polls");
    let after = r.fw.stats();
    assert_eq!(
        after.rx_overflow_bytes, before.rx_overflow_bytes,
        "none lost"
    );
    assert_eq!(after.rx_bad_frames, before.rx_bad_frames);
    assert_eq!(after.commands - before.commands, 8, "every frame executed");
    r.run_ms(5);
    let s = r.last_state().unwrap();
    assert!(!s.status.contains(Status::RX_OVERFLOW), "{}", s.status);
    assert!(
        (s.k_rendered() - 170.0).abs() < 0.1,
        "the newest: {}",
        s.k_rendered()
    );
    assert!(r.nacks().is_empty(), "{:?}", r.nacks());
}

#[test]
fn ticks_held_back_up_to_49_ms_latch_no_fault_in_setpoint_mode() {
    // Ticks held back by up to 49 ms, between ticks only (the plant moving on the old drive
    // meanwhile): one 10 ms set-point period in 20 holds such a gap (xorshift seeded: the same gaps
    // every run) while the set-point sweeps ±50 mm at 2 rad/s. Set-point mode rides them out.
    // (Stalls inside a tick and at any clock reading, as an emulator has them: emulator_stalls.rs.)
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut gaps = 0;
    for run in 0..5 {
        let mut r = Rig::new();
        r.ready();
        let overruns0 = r.last_state().unwrap().overruns;
        for k in 0..800 {
            let t = f64::from(k) * 0.01;
            r.setpoint(0.40 + 0.05 * (t * 2.0).sin(), 200.0);
            let g = rnd();
            let gap_at = g % 10;
            let gap = if (g >> 8) % 20 == 0 {
                gaps += 1;
                i64::try_from((g >> 16) % 49_000).unwrap()
            } else {
                0
            };
            r.run_ticks(10, |i| if i == gap_at { gap } else { 0 });
            let st = r.last_state().unwrap();
            assert!(
                st.faults.is_empty(),
                "run {run}, set-point {k}: faults {}, status {}",
                st.faults,
                st.status
            );
        }
        let st = r.last_state().unwrap();
        assert!(st.status.contains(Status::SETPOINT_MODE), "{}", st.status);
        assert!(st.overruns > overruns0, "the gaps were overruns");
    }
    assert!(gaps > 100, "{gaps} gaps");
}
