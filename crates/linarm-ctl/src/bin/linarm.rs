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
//! Exit codes: 0 success, 1 error, 2 bad arguments or a session that ended with a fault,
//! 128 + signal when interrupted, 141 when standard output is a closed pipe (`| head`).

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use linarm_ctl::rt_loop::{setup_realtime, RtPolicy};
use linarm_ctl::{
    check_baud, run_exercise, Clock, Controller, Device, ExerciseKind, ExerciseSpec, Limits,
    LinarmError, Link, LinkConfig, Measured, Mode, MonotonicClock, PatientSpec, RealtimeSimDevice,
    RunOptions, RunOutcome, Safety, Session, SessionConfig, SessionEnd, SessionSummary, SimClock,
    SimConfig, SimDevice, Simulator, TickReport,
};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The stop flag the signal handler raises (shared with the session).
static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// The signal that raised it (0 = none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// Standard output was a closed pipe.
static BROKEN_PIPE: AtomicBool = AtomicBool::new(false);

/// `println!` that never panics: a closed standard output (`linarm status | head -c1`) is noted
/// and the rest of the output dropped; the program ends with 141 as if by SIGPIPE.
macro_rules! outln {
    ($($arg:tt)*) => {{
        if !BROKEN_PIPE.load(Ordering::Relaxed) {
            let mut out = std::io::stdout().lock();
            if writeln!(out, $($arg)*).and_then(|()| out.flush()).is_err() {
                BROKEN_PIPE.store(true, Ordering::Relaxed);
            }
        }
    }};
}

/// `eprintln!` that never panics (a closed standard error is ignored).
macro_rules! errln {
    ($($arg:tt)*) => {{
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

extern "C" fn on_signal(sig: libc::c_int) {
    // Async-signal-safe: atomics only, and `_exit` on the second signal.
    if SIGNAL.swap(sig, Ordering::SeqCst) != 0 {
        // SAFETY: `_exit` is async-signal-safe; the device's watchdog disables it.
        unsafe { libc::_exit(128 + sig) };
    }
    if let Some(flag) = STOP.get() {
        flag.store(true, Ordering::SeqCst);
    }
}

/// Install the SIGINT/SIGTERM handler once; returns the stop flag it raises.
fn stop_on_signals() -> Arc<AtomicBool> {
    let flag = Arc::clone(STOP.get_or_init(|| Arc::new(AtomicBool::new(false))));
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: installing a handler that only touches atomics (and `_exit`).
        unsafe { libc::signal(sig, handler) };
    }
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

/// A baud rate that can carry the state stream (1200, which resets an Arduino Due, and rates too
/// slow for 250 states/s are refused).
fn parse_baud(s: &str) -> Result<u32, String> {
    let baud: u32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a baud rate (a positive integer)"))?;
    check_baud(baud).map_err(|e| e.to_string())?;
    Ok(baud)
}

/// The host's state watchdog in ms: finite, within the runner's range.
fn parse_watchdog_ms(s: &str) -> Result<f64, String> {
    let ms: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of milliseconds"))?;
    let (lo, hi) = linarm_ctl::runner::STATE_WATCHDOG_RANGE_S;
    if ms.is_finite() && (lo * 1e3..=hi * 1e3).contains(&ms) {
        Ok(ms)
    } else {
        Err(format!(
            "{ms} ms is outside [{}, {}] ms (finite; the watchdog cannot be switched off)",
            lo * 1e3,
            hi * 1e3
        ))
    }
}

#[derive(clap::Args, Clone, Debug)]
struct PortArgs {
    /// Serial port of the device (e.g. /dev/serial/by-id/...). Default: an embedded simulator.
    #[arg(long)]
    port: Option<PathBuf>,
    /// Baud rate (≥ 115 200 for the state stream; 1200 is refused: it resets an Arduino Due).
    #[arg(long, default_value = "1000000", value_parser = parse_baud)]
    baud: u32,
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
    },
    /// Home the device.
    Home {
        #[command(flatten)]
        port: PortArgs,
    },
    /// Print the device's handshake and state.
    Status {
        #[command(flatten)]
        port: PortArgs,
    },
    /// Latch the device's e-stop (motors disabled until cleared and re-enabled).
    Estop {
        #[command(flatten)]
        port: PortArgs,
    },
    /// Leave a latched e-stop: the operator's deliberate action (answers the device's challenge;
    /// the device stays disabled).
    ClearEstop {
        #[command(flatten)]
        port: PortArgs,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let r = match args.command {
        Cmd::Sim {
            link,
            baud,
            duration,
        } => cmd_sim(link, baud, duration),
        Cmd::Run { .. } => cmd_run(&args.command),
        Cmd::Home { port } => cmd_home(&port),
        Cmd::Status { port } => cmd_status(&port),
        Cmd::Estop { port } => cmd_estop(&port, false),
        Cmd::ClearEstop { port } => cmd_estop(&port, true),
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

/// Open and handshake a link in real time.
fn connect(path: PathBuf, baud: u32) -> Result<Link, LinarmError> {
    linarm_ctl::connect_realtime(LinkConfig {
        baud,
        ..LinkConfig::new(path)
    })
}

fn embedded_sim(baud: u32) -> Result<linarm_ctl::sim::RealtimeSim, LinarmError> {
    let sim = Simulator::new(SimConfig {
        baud,
        ..SimConfig::default()
    })?;
    sim.spawn_realtime(Duration::from_micros(250))
}

fn cmd_sim(
    link: Option<PathBuf>,
    baud: u32,
    duration: Option<f64>,
) -> Result<ExitCode, LinarmError> {
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(LinarmError::OutOfRange {
                name: "duration",
                value: d,
                min: 0.0,
                max: f64::MAX,
                unit: "s",
                why: "a positive number of seconds",
            });
        }
    }
    if let Some(p) = &link {
        if std::fs::symlink_metadata(p).is_ok() {
            return Err(LinarmError::PathExists { path: p.clone() });
        }
    }
    let stop = stop_on_signals();
    let sim = Simulator::new(SimConfig {
        link_path: link,
        baud,
        ..SimConfig::default()
    })?;
    let rt = sim.spawn_realtime(Duration::from_micros(250))?;
    outln!("{}", rt.port_path().display());
    errln!("simulated LINarm running at {baud} baud; open the port above (Ctrl-C to stop)");
    let mut clock = MonotonicClock;
    let start = clock.now_ns();
    while !stop.load(Ordering::SeqCst) {
        let t = clock.now_ns() + 50_000_000;
        clock.sleep_until(t);
        if duration.is_some_and(|d| (clock.now_ns() - start) as f64 * 1e-9 >= d) {
            break;
        }
    }
    // Dropping the simulator removes the symlink it published.
    drop(rt.stop());
    Ok(match SIGNAL.load(Ordering::SeqCst) {
        0 => ExitCode::SUCCESS,
        sig => ExitCode::from(u8::try_from(128 + sig).unwrap_or(130)),
    })
}

fn print_state(m: &Measured) {
    outln!(
        "t {:.3} s  x1 {:.4} m  x2 {:.4} m  handle {:.4} m  l_q {:.1} mm  d_q {:+.1} mm",
        m.t,
        m.x1,
        m.x2,
        m.x_m,
        m.l_q() * 1e3,
        m.d_q() * 1e3
    );
    let s = m.status;
    let yes = |b: bool| if b { "yes" } else { "no" };
    outln!(
        "homed {}  enabled {}  e-stop {}",
        yes(s.homed),
        yes(s.enabled),
        yes(s.estop)
    );
    if s.fault {
        outln!("{}", linarm_ctl::Fault::DeviceFault { code: s.fault_code });
    }
    let names = [
        "V1_HOME",
        "V2_HOME",
        "HANDLE_MIN",
        "HANDLE_MAX",
        "HANDLE_INDEX",
        "SPRING_END",
    ];
    let closed: Vec<&str> = names
        .iter()
        .zip(m.switches)
        .filter_map(|(n, on)| on.then_some(*n))
        .collect();
    outln!(
        "switches closed: {}",
        if closed.is_empty() {
            "none".to_owned()
        } else {
            closed.join(", ")
        }
    );
}

fn with_device<R>(
    port: &PortArgs,
    f: impl FnOnce(&mut Session<Link>, &mut MonotonicClock) -> Result<R, LinarmError>,
) -> Result<R, LinarmError> {
    let (rt, path) = match &port.port {
        Some(p) => (None, p.clone()),
        None => {
            let rt = embedded_sim(port.baud)?;
            let p = rt.port_path().to_path_buf();
            errln!("no --port: using an embedded simulator at {}", p.display());
            (Some(rt), p)
        }
    };
    let link = connect(path, port.baud)?;
    let limits = Limits {
        state_timeout: Some(0.025),
        ..Limits::linarm_prototype()
    };
    let mut s = Session::new(
        link,
        Controller::linarm_prototype()?,
        Safety::new(limits),
        SessionConfig::default(),
    )?
    .with_stop_flag(stop_on_signals());
    let mut clock = MonotonicClock;
    let r = f(&mut s, &mut clock);
    drop(s);
    if let Some(rt) = rt {
        let _ = rt.stop();
    }
    r
}

fn cmd_status(port: &PortArgs) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        if let Some(a) = s.device().hello_ack() {
            outln!(
                "protocol v{}  firmware {}.{}  boot id {:#06x}  watchdog {} ms  state period {} µs",
                a.protocol_version,
                a.firmware_version >> 8,
                a.firmware_version & 0xFF,
                a.boot_id,
                a.watchdog_ms,
                a.state_period_us
            );
        }
        let m = s.wait_state(clock, 1.0)?;
        print_state(&m);
        let st = s.device().stats();
        outln!(
            "link: {} states received, {} lost, {} bad frames, {} reopens",
            st.states_rx,
            st.states_lost,
            st.bad_frames,
            st.reopens
        );
        Ok(ExitCode::SUCCESS)
    })
}

fn cmd_home(port: &PortArgs) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        errln!("homing…");
        let m = s.home(clock, 60.0)?;
        outln!("homed");
        print_state(&m);
        Ok(ExitCode::SUCCESS)
    })
}

fn cmd_estop(port: &PortArgs, clear: bool) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        // A state first: the clear answers the challenge in the newest one.
        s.wait_state(clock, 1.0)?;
        if clear {
            s.clear_estop()?;
        } else {
            s.estop()?;
        }
        // Let the device answer, then show where it stands.
        let until = clock.now_ns() + 50_000_000;
        clock.sleep_until(until);
        let m = s.wait_state(clock, 1.0)?;
        let mut refused = Vec::new();
        s.device_mut().drain_events(&mut |e| {
            if let linarm_ctl::LinkEvent::Nack(n, _) = e {
                refused.push(format!("{:?}", n.reason));
            }
        });
        print_state(&m);
        if !refused.is_empty() {
            outln!("the device refused: {}", refused.join(", "));
            return Ok(ExitCode::FAILURE);
        }
        if clear && m.status.estop {
            outln!("the e-stop is still latched");
            return Ok(ExitCode::FAILURE);
        }
        Ok(ExitCode::SUCCESS)
    })
}

struct Live {
    bar: ProgressBar,
    every: u64,
    n: u64,
    reps: u32,
}

impl Live {
    fn new(duration_s: f64, reps: u32) -> Self {
        let bar = ProgressBar::new((duration_s * 10.0).ceil() as u64);
        let style = ProgressStyle::with_template("{bar:30} {percent:>3}% {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        Self {
            bar,
            every: 50,
            n: 0,
            reps,
        }
    }
    fn tick(&mut self, r: &TickReport) {
        self.n += 1;
        if self.n % self.every != 0 {
            return;
        }
        self.bar.set_position((r.t * 10.0) as u64);
        let x = r.measured.map_or(f64::NAN, |m| m.x_m);
        self.bar.set_message(format!(
            "rep {}/{}  x {:.3} m  f {:+5.1} N  k {:5.0} N/m (k_q {:4.0}, k_c {:5.0})",
            r.progress.rep,
            self.reps,
            x,
            r.telemetry.force,
            r.telemetry.k_d,
            r.telemetry.k_q,
            r.telemetry.k_c
        ));
    }
}

fn end_text(end: &SessionEnd) -> &'static str {
    match end {
        SessionEnd::Completed => "completed",
        SessionEnd::TimeLimit => "time limit reached",
        SessionEnd::Stopped => "stopped by the operator",
        SessionEnd::Faulted(_) => "fault",
    }
}

fn print_summary(s: &SessionSummary) {
    outln!("end: {}", end_text(&s.end));
    if let Some(f) = s.fault() {
        outln!("fault: {} — {f} (latched: re-enable explicitly)", f.name());
        if let Some(e) = &s.link_error {
            outln!("link error: {e}");
        }
    }
    outln!(
        "reps {}  duration {:.2} s  ticks {}  states {}  ticks without state {}",
        s.reps,
        s.duration,
        s.ticks,
        s.states,
        s.ticks_without_state
    );
    outln!(
        "max |force| {:.1} N  stiffness clamped {} ticks  reach clamped {} ticks",
        s.max_force,
        s.stiffness_clamped_ticks,
        s.reach_clamped_ticks
    );
    outln!(
        "safety: {} trips, {} position clamps, {} rate limits",
        s.safety.trips,
        s.safety.position_clamps,
        s.safety.rate_limits
    );
    let a = &s.answers;
    let nacks: Vec<String> = a
        .nacks_by_reason
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(code, n)| {
            let name = u8::try_from(code)
                .ok()
                .and_then(linarm_ctl::protocol::NackReason::from_u8)
                .map_or_else(|| format!("reason {code}"), |r| format!("{r:?}"));
            format!("{name} {n}")
        })
        .collect();
    outln!(
        "device answers: {} NACKs{}  {} fault reports  {} sequence gaps ({} frames lost)  {} late states  worst state age {:.1} ms",
        a.nacks(),
        if nacks.is_empty() {
            String::new()
        } else {
            format!(" ({})", nacks.join(", "))
        },
        a.fault_reports,
        a.seq_gaps,
        a.frames_lost,
        a.late_states,
        a.worst_state_age * 1e3
    );
    outln!("timing: {}", s.jitter);
    if let Some(p) = &s.log_path {
        outln!("log: {}", p.display());
    }
}

fn cmd_run(cmd: &Cmd) -> Result<ExitCode, LinarmError> {
    let Cmd::Run {
        port,
        exercise,
        mode,
        k_d,
        reps,
        start,
        goal,
        t_move,
        corridor,
        log,
        watchdog_ms,
        patient,
        lockstep,
    } = cmd
    else {
        return Ok(ExitCode::FAILURE);
    };
    let spec = ExerciseSpec {
        kind: match exercise {
            KindArg::Reaching => ExerciseKind::Reaching,
            KindArg::HandToMouth => ExerciseKind::HandToMouth,
        },
        mode: match mode {
            ModeArg::Passive => Mode::Passive,
            ModeArg::Assistive => Mode::Assistive,
            ModeArg::Resistive => Mode::Resistive,
            ModeArg::Corrective => Mode::Corrective,
        },
        k_d: *k_d,
        reps: *reps,
        start: *start,
        goal: *goal,
        t_move: *t_move,
        corridor: *corridor,
        ..ExerciseSpec::default()
    };
    let log_path = log.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("linarm-{t}.csv"))
    });
    let opts = RunOptions {
        state_watchdog: watchdog_ms * 1e-3,
        log: Some(log_path.clone()),
        program: format!("linarm {}", env!("CARGO_PKG_VERSION")),
        patient: match patient {
            PatientKind::Free => PatientSpec::Free,
            PatientKind::Reaching => PatientSpec::default(),
        },
        ..RunOptions::default()
    };
    // Bad requests are refused before anything is opened or moves.
    spec.validate()?;
    opts.validate()?;
    let stop = stop_on_signals();
    let rt = setup_realtime(RtPolicy::BestEffort, 80)?;
    let mut live = Live::new(spec.duration(), spec.reps);
    errln!(
        "running {} ({} reps, log {}); Ctrl-C stops safely",
        spec.kind.name(),
        spec.reps,
        log_path.display()
    );
    let mut on_tick = |r: &TickReport| live.tick(r);
    let outcome: RunOutcome = match (&port.port, lockstep) {
        (None, true) => {
            let dev = SimDevice::new(
                SimConfig {
                    baud: port.baud,
                    ..SimConfig::default()
                },
                |p| LinkConfig {
                    baud: port.baud,
                    ..LinkConfig::new(p)
                },
            )?;
            let mut clock = SimClock::new();
            clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(0));
            run_exercise(dev, &mut clock, &spec, &opts, stop, &mut on_tick)?
        }
        (None, false) => {
            let rt_sim = embedded_sim(port.baud)?;
            errln!("embedded simulator at {}", rt_sim.port_path().display());
            let link = connect(rt_sim.port_path().to_path_buf(), port.baud)?;
            let dev = RealtimeSimDevice::new(link, &rt_sim);
            let r = run_exercise(dev, &mut MonotonicClock, &spec, &opts, stop, &mut on_tick);
            let _ = rt_sim.stop();
            r?
        }
        (Some(p), _) => {
            let link = connect(p.clone(), port.baud)?;
            run_exercise(link, &mut MonotonicClock, &spec, &opts, stop, &mut on_tick)?
        }
    };
    live.bar.finish_and_clear();
    if let Some(st) = outcome.log {
        if st.dropped > 0 {
            errln!("warning: {} log records dropped", st.dropped);
        }
    }
    if !rt.sched_fifo {
        errln!(
            "note: running without SCHED_FIFO (errno {}); timing is best effort",
            rt.fifo_errno
        );
    }
    let summary = outcome.summary;
    print_summary(&summary);
    let sig = SIGNAL.load(Ordering::SeqCst);
    Ok(if summary.fault().is_some() {
        ExitCode::from(2)
    } else if summary.end == SessionEnd::Stopped || sig != 0 {
        errln!("interrupted (signal {sig}): safe command sent, device disabled, log synced");
        ExitCode::from(u8::try_from(128 + sig).unwrap_or(130))
    } else {
        ExitCode::SUCCESS
    })
}
