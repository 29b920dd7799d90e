//! `linarm`: run LINarm exercises on a device or on the built-in simulator.
//!
//! * `linarm sim` starts a simulated device in real time and prints its port path.
//! * `linarm run` runs an exercise on `--port PATH`, or on an embedded simulator by default
//!   (real time; `--lockstep` runs it on simulated time, as fast as the machine goes). Arguments are
//!   parsed here; the session itself is `linarm_ctl::run_exercise`, the library's one runner.
//! * `linarm home` homes the device; `linarm status` prints its handshake and state.
//! * `linarm estop` latches the device's e-stop; `linarm clear-estop` is the operator's deliberate
//!   action that leaves it (it answers the device's challenge; the device stays disabled).
//!
//! An interrupted `run` (Ctrl-C = SIGINT, or SIGTERM) stops safely: the signal handler only raises
//! the session's stop flag; the loop then sends the safe command (hold the measured carriage
//! positions), disables the device, notes the stop in the log, flushes and fsyncs it, prints the
//! summary and exits with 128 + the signal number (130 for Ctrl-C). A second signal exits at once
//! (status 128 + signal); the device's command watchdog then disables it. `linarm sim` removes the
//! port symlink it published on Ctrl-C.
//!
//! * `linarm ports` lists the machine's serial ports with their USB vendor and product.
//! * `linarm serve` serves the therapy app (the therapist's page `/therapist`, the patient's game
//!   `/`, the JSON and WebSocket API of `docs/app.md`) over the embedded simulator or `--port`;
//!   every session goes through the same runner.
//!
//! Layout: this file parses and dispatches; one module per subcommand (`sim_cmd`, `run_cmd`,
//! `device_cmds`), `serve/` for the app; `common` holds the port arguments and the embedded
//! simulator.
//!
//! `--json` on `run`, `status`, `home`, `estop`, `clear-estop` and `ports` prints one JSON document
//! instead of the human text (field names in `docs/cli.md`).
//!
//! Exit codes: 0 success, 1 error, 2 bad arguments (clap's usage errors, requests outside a limit)
//! or a session that ended with a fault, 128 + signal when interrupted, 141 when standard output is
//! a closed pipe (`| head`).

#![deny(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use clap::{Parser, Subcommand, ValueEnum};
use common::{parse_baud, parse_watchdog_ms, PortArgs};
use linarm_ctl::LinarmError;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, OnceLock};

/// The stop flag the signal handlers raise (shared with the session).
static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// The signal that raised it (0 = none).
pub(crate) static SIGNAL: LazyLock<Arc<AtomicUsize>> =
    LazyLock::new(|| Arc::new(AtomicUsize::new(0)));
/// Standard output was a closed pipe.
pub(crate) static BROKEN_PIPE: AtomicBool = AtomicBool::new(false);

/// `println!` that never panics: a closed standard output (`linarm status | head -c1`) is noted
/// and the rest of the output dropped; the program ends with 141 as if by SIGPIPE.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        if !$crate::BROKEN_PIPE.load(::std::sync::atomic::Ordering::Relaxed) {
            let mut out = ::std::io::stdout().lock();
            if writeln!(out, $($arg)*).and_then(|()| out.flush()).is_err() {
                $crate::BROKEN_PIPE.store(true, ::std::sync::atomic::Ordering::Relaxed);
            }
        }
    }};
}

/// `eprintln!` that never panics (a closed standard error is ignored).
macro_rules! errln {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = writeln!(::std::io::stderr().lock(), $($arg)*);
    }};
}

mod common;
mod device_cmds;
mod json_out;
mod platform;
mod ports_cmd;
mod run_cmd;
mod serve;
mod sim_cmd;

/// Install the SIGINT/SIGTERM handlers once (`signal-hook`); returns the stop flag they raise.
/// The first signal raises the flag and records its number; a second one exits at once with
/// 128 + signal (the device's command watchdog then disables it).
pub(crate) fn stop_on_signals() -> Arc<AtomicBool> {
    static INSTALLED: OnceLock<()> = OnceLock::new();
    let flag = Arc::clone(STOP.get_or_init(|| Arc::new(AtomicBool::new(false))));
    INSTALLED.get_or_init(|| {
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // Order matters: the exit checks the flag before this signal raises it.
            let _ =
                signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&flag));
            let _ = signal_hook::flag::register_usize(
                sig,
                Arc::clone(&SIGNAL),
                usize::try_from(sig).unwrap_or(0),
            );
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
    });
    flag
}

#[derive(Parser)]
#[command(
    name = "linarm",
    version,
    about = "LINarm variable-stiffness rehabilitation device: control, exercises, simulator"
)]
struct Args {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum KindArg {
    Reaching,
    HandToMouth,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ModeArg {
    /// Zero stiffness: the device yields to the patient.
    Passive,
    /// The spring's anchor follows the reference, pulling the patient along.
    Assistive,
    /// The anchor stays at the movement's start: the patient stretches the spring.
    Resistive,
    /// Zero stiffness inside a corridor around the reference, k_d outside.
    Corrective,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum PatientKind {
    /// Hand off the handle.
    Free,
    /// A hand following the exercise's reaching profile through an arm impedance.
    Reaching,
}

#[derive(Subcommand)]
enum Cmd {
    /// Start a simulated LINarm in real time and print its port.
    Sim {
        /// Publish the port at this path (a symlink; refused if anything exists there). Default: a
        /// temporary directory.
        #[arg(long)]
        link: Option<PathBuf>,
        /// Baud rate emulated on the wire.
        #[arg(long, default_value = "1000000", value_parser = parse_baud)]
        baud: u32,
        /// Stop after this many seconds (default: run until Ctrl-C).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Run an exercise.
    #[command(allow_negative_numbers = true)]
    Run {
        #[command(flatten)]
        port: PortArgs,
        /// Exercise.
        #[arg(long, value_enum, default_value_t = KindArg::Reaching)]
        exercise: KindArg,
        /// Mode.
        #[arg(long, value_enum, default_value_t = ModeArg::Assistive)]
        mode: ModeArg,
        /// Desired stiffness k_d (N/m), 0 to 1000.
        #[arg(long, default_value_t = 200.0)]
        k_d: f64,
        /// Repetitions, 1 to 1000.
        #[arg(long, default_value_t = 10)]
        reps: u32,
        /// Start of the movement on the rail (m), within [0.15, 0.65].
        #[arg(long, default_value_t = 0.33)]
        start: f64,
        /// Goal (or mouth) position on the rail (m), within [0.15, 0.65].
        #[arg(long, default_value_t = 0.48)]
        goal: f64,
        /// Duration of one movement (s), 0.3 to 30.
        #[arg(long, default_value_t = 1.5)]
        t_move: f64,
        /// Corrective corridor half-width (m), 0 to 0.1.
        #[arg(long, default_value_t = 0.02)]
        corridor: f64,
        /// Session log file (default: linarm-UNIXTIME.csv in the current directory).
        #[arg(long)]
        log: Option<PathBuf>,
        /// Host state watchdog in ms, 3 to 1000 (3 periods detect link loss on a quiet machine;
        /// a shared VM needs more).
        #[arg(long, default_value = "25", value_parser = parse_watchdog_ms)]
        watchdog_ms: f64,
        /// Embedded simulator: the simulated patient.
        #[arg(long, value_enum, default_value_t = PatientKind::Reaching)]
        patient: PatientKind,
        /// Embedded simulator on simulated time (fast, deterministic) instead of real time.
        #[arg(long)]
        lockstep: bool,
        /// Print the session's summary as one JSON document instead of the text.
        #[arg(long)]
        json: bool,
        /// Research mode: the host closes the 1 kHz loop across the link (protocol TARGETS).
        /// Default: set-point mode — the host streams set-points at 100 Hz and the device's own loop
        /// renders them (a stalled host does not fault the session).
        #[arg(long)]
        targets: bool,
    },
    /// Home the device.
    Home {
        #[command(flatten)]
        port: PortArgs,
        /// Print one JSON document instead of the text.
        #[arg(long)]
        json: bool,
    },
    /// Print the device's handshake and state.
    Status {
        #[command(flatten)]
        port: PortArgs,
        /// Print one JSON document instead of the text.
        #[arg(long)]
        json: bool,
    },
    /// Latch the device's e-stop (motors disabled until cleared and re-enabled).
    Estop {
        #[command(flatten)]
        port: PortArgs,
        /// Print one JSON document instead of the text.
        #[arg(long)]
        json: bool,
    },
    /// Leave a latched e-stop: the operator's deliberate action (answers the device's challenge;
    /// the device stays disabled).
    ClearEstop {
        #[command(flatten)]
        port: PortArgs,
        /// Print one JSON document instead of the text.
        #[arg(long)]
        json: bool,
    },
    /// List the serial ports, with the USB vendor and product of USB devices.
    Ports {
        /// Print one JSON document instead of the list.
        #[arg(long)]
        json: bool,
    },
    /// Serve the therapy app in the browser: the therapist's page, the patient's game and the
    /// JSON/WebSocket API, over the embedded simulator or a device.
    Serve(serve::ServeArgs),
}

fn main() -> ExitCode {
    let args = Args::parse();
    let r = match args.command {
        Cmd::Sim {
            link,
            baud,
            duration,
        } => sim_cmd::cmd_sim(link, baud, duration),
        Cmd::Run { .. } => run_cmd::cmd_run(&args.command),
        Cmd::Home { port, json } => device_cmds::cmd_home(&port, json),
        Cmd::Status { port, json } => device_cmds::cmd_status(&port, json),
        Cmd::Estop { port, json } => device_cmds::cmd_estop(&port, false, json),
        Cmd::ClearEstop { port, json } => device_cmds::cmd_estop(&port, true, json),
        Cmd::Ports { json } => ports_cmd::cmd_ports(json),
        Cmd::Serve(a) => serve::cmd_serve(a),
    };
    let code = match r {
        Ok(code) => code,
        Err(e) => {
            errln!("linarm: {e}");
            match SIGNAL.load(Ordering::SeqCst) {
                0 if is_usage(&e) => ExitCode::from(2),
                0 => ExitCode::FAILURE,
                sig => ExitCode::from(u8::try_from(128 + sig).unwrap_or(130)),
            }
        }
    };
    if BROKEN_PIPE.load(Ordering::Relaxed) {
        return ExitCode::from(141);
    }
    code
}

/// Errors that are the caller's arguments (exit 2, like clap's own).
fn is_usage(e: &LinarmError) -> bool {
    matches!(
        e,
        LinarmError::OutOfRange { .. }
            | LinarmError::ExerciseParameter { .. }
            | LinarmError::BaudTooLow { .. }
            | LinarmError::ForbiddenBaud { .. }
            | LinarmError::BaudOutOfRange { .. }
            | LinarmError::PathExists { .. }
    )
}
