//! linarm-fw: the LINarm firmware core — `#![no_std]`, no allocation, generic over a [`Board`].
//!
//! Malosio et al. §IV: the Arduino Due (Cortex-M3) "is in charge of closing control loops in real
//! time"; the Linux computer runs the exercises over a serial link. This crate is that firmware's
//! logic, written once: the host simulator (`linarm_ctl::sim`) runs it on a simulated board, and
//! the MCU images (the repository's `firmware/` folder: QEMU's `lm3s6965evb`, the Arduino Due) run
//! it on real (or emulated) hardware. The wire is `linarm-proto` (`docs/protocol.md`).
//!
//! # The board
//! A [`Board`] provides: the two carriage motor outputs ([`Board::set_motor`], a signed fraction
//! of full speed), the three raw encoder counters ([`Board::encoders`]: carriage 1, carriage 2,
//! handle), the six microswitches ([`Board::switches`]), a monotonic microsecond clock
//! ([`Board::now_us`]) and the UART ([`Board::uart_read`], [`Board::uart_write`] — whole frames).
//!
//! # Running the core
//! [`Firmware`] holds no reference to the board; each call that touches hardware takes `&mut B`:
//! * power-on: [`Firmware::boot`] (counts are zero at the current encoder readings);
//! * UART receive interrupt: [`Firmware::isr_rx`] per byte into the bounded receive queue
//!   ([`RxQueue`], [`FirmwareParams::rx_queue`] bytes; overflow is counted and flagged, never
//!   blocks); or, on a board that buffers received bytes itself, [`Firmware::poll_uart`], which takes
//!   only what fits in the queue and leaves the rest in the board;
//! * receive thread: [`Firmware::service_rx`] (frame decode, the commands);
//! * periodic tick (1 kHz SysTick on the MCU; every physics step in the simulator):
//!   [`Firmware::tick`] — command watchdog, homing, position servo, switch and following checks,
//!   fault latching, the state stream.
//!
//! # Set-point mode (protocol v3)
//! A `SETPOINT` (mode, x_ref, x_anchor, k_d, corridor, admittance τ_a and b_min) puts the device in
//! set-point mode: every [`FirmwareParams::control_period_us`] (1 ms) the tick runs the device loop —
//! the set-point interpolated from the previous one, [`control::Controller::update`] (force estimate
//! from (d_q, l_q), stiffness split, the series virtual spring of Malosio et al. eq 7, the modes),
//! [`control::Safety::step`] (the host's limits), then carriage targets for the position servo. The
//! set-point watchdog (`HELLO.setpoint_watchdog_ms`, default 500 ms) ramps the rendered stiffness to
//! 0 over [`FirmwareParams::passive_ramp_s`] and leaves the device passive and enabled until the next
//! `ENABLE`, reporting it (status `SETPOINT_STALE`, a `FAULT` frame with the event bit
//! `SETPOINT_WATCHDOG`). The state stream carries the loop's force estimate, the rendered stiffness,
//! the set-point age and the loop overruns. `TARGETS` (the host-closed research mode) ends set-point
//! mode.
//!
//! ```
//! use linarm_fw::{Board, Encoders, Firmware, FirmwareParams, Motor};
//! use linarm_proto::{Hello, Message, PacketDecoder, Status, Switches, PROTOCOL_VERSION};
//!
//! /// A board whose plant does not move: a clock, counters at rest, a loopback UART.
//! #[derive(Default)]
//! struct Bench { t_us: u64, rx: Vec<u8>, tx: Vec<u8>, drive: [f32; 2] }
//! impl Board for Bench {
//!     fn now_us(&mut self) -> u64 { self.t_us }
//!     fn encoders(&mut self) -> Encoders { Encoders::default() }
//!     fn switches(&mut self) -> Switches { Switches::EMPTY }
//!     fn set_motor(&mut self, m: Motor, d: f32) { self.drive[m as usize] = d; }
//!     fn uart_read(&mut self) -> Option<u8> { (!self.rx.is_empty()).then(|| self.rx.remove(0)) }
//!     fn uart_write(&mut self, f: &[u8]) -> bool { self.tx.extend_from_slice(f); true }
//! }
//!
//! let mut b = Bench::default();
//! let mut fw = Firmware::boot(FirmwareParams::linarm_prototype(0.2), 7, 1, &mut b);
//! let hello = Hello {
//!     protocol_version: PROTOCOL_VERSION, watchdog_ms: 50, state_period_us: 1000, setpoint_watchdog_ms: 0,
//! };
//! b.rx.extend_from_slice(Message::Hello(hello).encode(1, 0).as_bytes());
//! for _ in 0..3 {
//!     // The receive interrupt and thread, byte by byte (the queue holds 16 bytes).
//!     while let Some(x) = b.uart_read() {
//!         fw.isr_rx(x);
//!         fw.service_rx(&mut b);
//!     }
//!     fw.tick(&mut b);
//!     b.t_us += 1000;
//! }
//! assert!(fw.status().contains(Status::HANDSHAKEN));
//! let mut dec = PacketDecoder::new();
//! let got: Vec<_> = b.tx.iter().filter_map(|&x| dec.push(x)).collect();
//! assert!(matches!(got[0].msg, Message::HelloAck(a) if a.boot_id == 7));
//! assert!(got[1..].iter().all(|p| matches!(p.msg, Message::State(_))));
//! assert_eq!(b.drive, [0.0, 0.0]); // never homed, never enabled: braked
//! ```
//!
//! # The simulated plant
//! [`plant`] and [`patient`] model the device's mechanics (carriages, the quadrangular spring of
//! Malosio et al. §II, the handle, the switches, the raw encoder counters) and the patient's hand:
//! the host simulator's board and the QEMU image's board step the same model
//! ([`Plant::step_drive`] with the drives the firmware set, [`Plant::encoders`], [`Plant::switches`]).
//!
//! # Units
//! SI (m, s, N, N/m) inside and in [`FirmwareParams`]; encoder counts only at the board and on the
//! wire (`linarm_proto::units`); time in µs from the board's clock.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod board;
pub mod control;
mod device_loop;
mod firmware;
mod params;
pub mod patient;
pub mod plant;
mod rx_queue;
mod stall_skip;

pub use board::{Board, Encoders, Motor};
pub use firmware::{Firmware, FirmwareStats};
pub use params::FirmwareParams;
pub use patient::{PatientModel, ReachingProfile};
pub use plant::{Plant, PlantParams};
pub use rx_queue::{RxQueue, RX_QUEUE_CAPACITY};
pub use stall_skip::StallSkip;
