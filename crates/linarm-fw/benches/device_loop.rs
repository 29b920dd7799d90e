//! Benchmarks of the firmware core on the host (the MCU's cycles are measured under QEMU by the
//! `firmware/` images).
//!
//! * `tick_setpoint_mode`: one 1 ms `Firmware::tick` in set-point mode — the device loop
//!   (interpolation, `Controller::update`, `Safety::step`, targets), the position servo, the checks
//!   and one 40-byte state frame — on a board that reads the simulated plant (the plant is not
//!   stepped: the tick alone is measured).
//! * `tick_servo_only`: the same tick in TARGETS mode (servo, checks, state frame).
//!
//! Run: `cargo bench -p linarm-fw --bench device_loop`.
//!
//! # Results log (newest first)
//! * 2026-12-16 09:40 UTC, v0.1.0 + protocol v3, shared 2-core VM with other engineers compiling,
//!   `cargo bench -p linarm-fw --bench device_loop -- --warm-up-time 1 --measurement-time 3`
//!   (x86-64 host, not the MCU): `tick_setpoint_mode` 1.27 µs (1.15–1.39), `tick_servo_only`
//!   1.02 µs (0.92–1.13): the device loop adds ≈ 0.25 µs to a tick whose cost is mostly the state
//!   frame (COBS + CRC) and the board reads.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic, missing_docs)]

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use linarm_fw::{Board, Encoders, Firmware, FirmwareParams, Motor, Plant, PlantParams};
use linarm_proto::{Hello, Message, MotorTargets, SetpointCmd, Status, Switches, PROTOCOL_VERSION};

#[derive(Clone)]
struct B {
    t_us: u64,
    plant: Plant,
    params: PlantParams,
    rx: Vec<u8>,
    tx_bytes: usize,
    drive: [f32; 2],
}

impl Board for B {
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
        if self.rx.is_empty() {
            None
        } else {
            Some(self.rx.remove(0))
        }
    }
    fn uart_write(&mut self, f: &[u8]) -> bool {
        self.tx_bytes += f.len();
        true
    }
}

/// A homed, enabled device (homing run on the plant), optionally in set-point mode.
fn ready(setpoint: bool) -> (Firmware, B) {
    let params = PlantParams::linarm_prototype();
    let mut b = B {
        t_us: 0,
        plant: Plant::at_rest(0.35, 0.45, 0.40),
        params,
        rx: Vec::new(),
        tx_bytes: 0,
        drive: [0.0; 2],
    };
    let mut fw = Firmware::boot(
        FirmwareParams::linarm_prototype(2.0 * params.spring.l_t_max()),
        1,
        2,
        &mut b,
    );
    let mut seq = 0u16;
    let mut send = |b: &mut B, m: Message| {
        seq += 1;
        b.rx.extend_from_slice(m.encode(seq, 0).as_bytes());
    };
    let run = |fw: &mut Firmware, b: &mut B, ms: u64| {
        for _ in 0..ms * 10 {
            b.t_us += 100;
            while let Some(x) = b.uart_read() {
                fw.isr_rx(x);
                fw.service_rx(b);
            }
            fw.tick(b);
            let d = b.drive;
            b.plant
                .step_drive(&b.params, 1e-4, d, &linarm_fw::PatientModel::Free, 0.0);
        }
    };
    send(
        &mut b,
        Message::Hello(Hello {
            protocol_version: PROTOCOL_VERSION,
            watchdog_ms: 5000,
            state_period_us: 1000,
            setpoint_watchdog_ms: 5000,
        }),
    );
    run(&mut fw, &mut b, 2);
    send(&mut b, Message::Home);
    for _ in 0..300 {
        run(&mut fw, &mut b, 100);
        send(&mut b, Message::Heartbeat);
        if fw.status().contains(Status::HOMED) {
            break;
        }
    }
    assert!(fw.status().contains(Status::HOMED), "{}", fw.status());
    send(&mut b, Message::Enable);
    run(&mut fw, &mut b, 2);
    if setpoint {
        let sp = SetpointCmd::from_si(1, 0.40, 0.40, 200.0, 0.0, 0.0, 0.0).unwrap();
        send(&mut b, Message::Setpoint(sp));
    } else {
        send(
            &mut b,
            Message::Targets(MotorTargets {
                v1: 17_500,
                v2: 22_500,
            }),
        );
    }
    run(&mut fw, &mut b, 2);
    assert!(fw.status().contains(Status::ENABLED));
    assert_eq!(fw.status().contains(Status::SETPOINT_MODE), setpoint);
    (fw, b)
}

fn bench(c: &mut Criterion) {
    for (name, sp) in [("tick_setpoint_mode", true), ("tick_servo_only", false)] {
        let (fw, b) = ready(sp);
        // Every iteration is the next 1 ms tick from the same ready state (no watchdog runs out).
        c.bench_function(name, |bn| {
            bn.iter_batched(
                || (fw.clone(), b.clone()),
                |(mut f, mut bb)| {
                    bb.t_us += 1000;
                    f.tick(&mut bb);
                    (f, bb)
                },
                BatchSize::SmallInput,
            )
        });
        let (mut f, mut bb) = (fw.clone(), b.clone());
        bb.t_us += 1000;
        f.tick(&mut bb);
        assert!(f.faults().is_empty(), "{}", f.faults());
        assert_eq!(f.status().contains(Status::SETPOINT_MODE), sp);
        assert!(bb.tx_bytes > b.tx_bytes, "a state frame per tick");
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
