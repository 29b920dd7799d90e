//! linarm-ctl: the LINarm host — its session runner, controller, safety stage, serial link and
//! protocol, and a device simulator behind a real pseudo-terminal.
//!
//! What a controller integrator uses (the crate root):
//! * [`run_exercise`] — the one session runner: an [`ExerciseSpec`] and [`RunOptions`] in
//!   (validated against the device's limits), a [`RunOutcome`] out. The `linarm` CLI, the
//!   `linarm serve` app (crate `linarm-app`) and the Python binding only parse requests and call it.
//! * [`Session`] — the loop itself (read → check every answer → update → safety → write), for
//!   custom exercises ([`Exercise`]); [`Session::begin`] returns an [`ActiveRun`] guard whose
//!   `Drop` runs the safe stop if a run is left by `?` or a panic.
//! * [`Device`] — the hardware trait, implemented by [`Link`] (a serial port), [`SimDevice`]
//!   (lockstep simulator) and [`RealtimeSimDevice`].
//! * [`Controller`] (the pure per-tick control law), [`Limits`] and [`Safety`] (limits as data,
//!   latching faults), [`Fault`] (every stop, named, with the offending values and what to do) —
//!   no_std code of the firmware core (`linarm_fw::control`), re-exported: the device runs the same
//!   controller and safety stage in set-point mode.
//! * Two ways to close the loop ([`RunOptions::setpoint_rate_hz`]): **set-point mode** (protocol v3:
//!   the host streams set-points at 50–100 Hz, [`Device::send_setpoint`]; the device's own 1 kHz loop
//!   renders them and reports what it did, [`DeviceLoopReport`]; host stalls shorter than the
//!   device's set-point watchdog do not fault the session) and the host-closed **TARGETS mode**
//!   (research; the default of [`RunOptions`]).
//! * The modules hold the rest: [`protocol`] (the wire, `docs/protocol.md`), [`sim`] (the
//!   simulator, its faults and patient models), [`answers`] (what the host checks of the device's
//!   answers), [`safety`] (the pure checks), [`rt_loop`] (clocks and the absolute-deadline loop),
//!   [`exercise`], [`session_log`], [`link`], [`runner`] (the request limits).
//!
//! # Model (Malosio et al., §II–IV)
//! Two belt carriages carry the vertices V1, V2 of the quadrangular variable-stiffness spring at
//! x1 ≤ x2; the handle sits between them at x_m. The equilibrium is x_e = (x1 + x2)/2, the
//! pretension l_q = x2 − x1, the handle's deflection d_q = x_m − x_e. The spring's stiffness k_q
//! grows with l_q (Fig. 8); a desired stiffness k_d < k_q is rendered by a virtual spring k_c in
//! series (eq 7: 1/k_d = 1/k_c + 1/k_q), moving x_e from the force estimate f_m = −f_q(d_q, l_q)
//! (Fig. 10). Details and the modes: [`Controller`].
//!
//! # Frames, units and signs
//! * SI everywhere (m, s, N, N/m); each physical field's doc says its unit.
//! * The rail frame: x along the rail, x = 0 at carriage 1's home switch, x = 0.8 m at carriage
//!   2's; the handle's 600 mm stroke is [0.1, 0.7] m, its encoder index at 0.4 m.
//! * Forces are positive toward +x; f_m is the force the patient applies to the handle.
//! * Encoder counts (0.02 mm per motor count, 0.95 mm per handle count) exist only in the protocol
//!   types ([`protocol::DeviceState::x1_m`], [`protocol::MotorTargets::from_m`], the [`protocol units`](MOTOR_M_PER_COUNT)).
//! * Times: the loop's clock in ns ([`Clock`]), session and device time in s.
//!
//! # Examples
//! The pure controller, one tick:
//! ```
//! use linarm_ctl::{Controller, Measured, Setpoint};
//! let mut ctl = Controller::linarm_prototype()?;
//! ctl.set_setpoint(Setpoint::hold(0.40, 300.0)); // equilibrium 0.40 m, k_d = 300 N/m
//! let m = Measured { x1: 0.35, x2: 0.45, x_m: 0.41, ..Default::default() };
//! let cmd = ctl.update(&m, 1e-3); // carriage targets [m]
//! assert!(cmd.is_finite() && ctl.telemetry().k_q > 300.0);
//! # Ok::<(), linarm_ctl::LinarmError>(())
//! ```
//!
//! A whole session through the runner, on the simulated device in lockstep over a real pty
//! (what the tests do): homing, then one reaching repetition in assistive mode, on a simulated
//! clock, every answer of the device checked.
//! ```
//! use linarm_ctl::{run_exercise, ExerciseSpec, RunOptions, SessionEnd, SimClock, SimDevice};
//! use std::sync::{atomic::AtomicBool, Arc};
//! let dev = SimDevice::linarm_prototype()?; // simulator + Link over a pty, handshaken
//! let mut clock = SimClock::new();
//! clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(u64::MAX));
//! let spec = ExerciseSpec { reps: 1, ..ExerciseSpec::default() }; // 0.33 → 0.48 m, 200 N/m
//! let stop = Arc::new(AtomicBool::new(false)); // raise it (Ctrl-C) to stop safely
//! let out = run_exercise(dev, &mut clock, &spec, &RunOptions::default(), stop, &mut |_| {})?;
//! assert_eq!(out.summary.end, SessionEnd::Completed);
//! assert_eq!(out.summary.reps, 1);
//! assert_eq!(out.summary.answers.nacks(), 0); // the device refused nothing
//! // A goal off the rail is refused before anything moves, naming the limit:
//! let bad = ExerciseSpec { goal: 5.0, ..spec };
//! assert!(bad.validate().unwrap_err().to_string().contains("[0.15, 0.65] m"));
//! # Ok::<(), linarm_ctl::LinarmError>(())
//! ```
//!
//! # Testing (`TESTING.md` levels)
//! * **Pure**: the controller, the safety checks (inside, at and beyond each bound), framing and
//!   the protocol vectors of `docs/protocol.md` (and the firmware core itself: `cargo test -p
//!   linarm-fw`): `cargo test -p linarm-ctl --test controller_pure
//!   --test safety_limits` and `cargo test -p linarm-proto` (framing, fuzz, the documented test vectors).
//! * **Simulated device, lockstep** (simulated clock, no wall-clock assertion; the simulator runs
//!   the firmware core `linarm-fw` on a simulated board): `sim_*.rs`, `e2e_pty.rs`, `session_*.rs`,
//!   `setpoint_mode.rs` (host stalls in set-point mode).
//! * **Pseudo-terminal**: real serial I/O through `serialport` over a pty — `link_*.rs`,
//!   `fault_link.rs`, the fault campaign `campaign_faults.rs` (the `linarm` CLI's own tests live
//!   with it in `crates/linarm-app`). All of the
//!   above: `cargo test -p linarm-ctl` (any Linux machine; no privileges).
//! * **Real device**, behind the `hardware-tests` feature, port from the environment (no motion:
//!   handshake and state stream only):
//!   `LINARM_PORT=/dev/serial/by-id/... cargo test -p linarm-ctl --features hardware-tests --test link_hardware`
//!   (optional `LINARM_BAUD`, default 1 000 000; 1200 is refused).
//! * Timing is measured by benchmarks, never asserted: `cargo bench -p linarm-ctl`.
#![deny(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]
#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

pub mod answers;
mod bilateral;
mod connect;
mod device;
mod error;
pub mod exercise;
pub mod link;
mod platform;
pub mod rt_loop;
pub mod runner;
mod session;
pub mod session_log;
pub mod sim;
mod sim_device;

// The controller, the safety stage, the fault list and the shared value types are no_std code in
// the firmware core (`linarm_fw::control`): the host runs the same code as the device.
/// The safety stage: `linarm_fw::control::safety` (pure limit checks, the latching supervisor).
pub use linarm_fw::control::safety;
use linarm_fw::control::{controller, fault, types};

/// The wire: the `linarm-proto` crate (messages, framing, words, units; `docs/protocol.md`).
pub use linarm_proto as protocol;

pub use bilateral::run_bilateral;
pub use connect::{connect_realtime, HANDSHAKE_TIMEOUT_S};
pub use controller::{Controller, ControllerConfig, SpringModel, VelocityFilter};
pub use device::{measured_from_state, Device, DeviceLoopReport};
pub use error::{LinarmError, Result};
pub use exercise::{Exercise, ExerciseParams, PointToPoint};
pub use fault::Fault;
pub use link::{Link, LinkConfig, LinkEvent};
pub use protocol::units::{
    HANDLE_INDEX_M, HANDLE_M_PER_COUNT, HANDLE_STROKE_M, MOTOR_M_PER_COUNT, RAIL_LENGTH_M,
};
pub use rt_loop::{Clock, MonotonicClock, SimClock};
pub use runner::{
    check_baud, run_exercise, ExerciseKind, ExerciseSpec, PatientSpec, RunOptions, RunOutcome,
};
pub use safety::{Limits, Safety};
pub use session::{
    ActiveRun, Clocking, Session, SessionConfig, SessionEnd, SessionSummary, TickReport,
};
pub use session_log::{read_log, SessionLog};
pub use sim::{SimConfig, Simulator};
pub use sim_device::{RealtimeSimDevice, SimDevice};
pub use types::{Command, DeviceStatus, Measured, Mode, Setpoint, Telemetry, SWITCH_COUNT};
