//! `linarm`: run LINarm exercises on a device or on the built-in simulator.
//!
//! * `linarm sim` starts a simulated device in real time and prints its port path.
//! * `linarm run` runs an exercise on `--port PATH`, or on an embedded simulator by default
//!   (real time; `--lockstep` runs it on simulated time, as fast as the machine goes).
//! * `linarm home` homes the device; `linarm status` prints its handshake and state.
//!
//! An interrupted `run` (Ctrl-C = SIGINT, or SIGTERM) stops safely: the signal handler only raises
//! the session's stop flag; the loop then sends the safe command (hold the measured carriage
//! positions), disables the device, notes the stop in the log, flushes and fsyncs it, prints the
//! summary and exits with 128 + the signal number (130 for Ctrl-C). A second signal exits at once
//! (status 128 + signal); the device's command watchdog then disables it.

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use linarm_ctl::{
    Clock, Controller, Device, Exercise, ExerciseParams, Limits, LinarmError, Link, LinkConfig,
    LogOptions, Measured, Mode, MonotonicClock, PatientModel, PointToPoint, ReachingProfile,
    RtPolicy, Safety, Session, SessionConfig, SessionEnd, SessionLog, SessionSummary, SimClock,
    SimConfig, SimDevice, Simulator, TickReport,
};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The stop flag the signal handler raises (shared with the session).
static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
/// The signal that raised it (0 = none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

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
enum ExerciseKind {
    Reaching,
    HandToMouth,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum PatientKind {
    /// Hand off the handle.
    Free,
    /// A hand following the exercise's reaching profile through an arm impedance.
    Reaching,
}

#[derive(clap::Args, Clone, Debug)]
struct PortArgs {
    /// Serial port of the device (e.g. /dev/serial/by-id/...). Default: an embedded simulator.
    #[arg(long)]
    port: Option<PathBuf>,
    /// Baud rate (1200 is refused: it resets an Arduino Due).
    #[arg(long, default_value_t = 1_000_000)]
    baud: u32,
}

#[derive(Subcommand)]
enum Cmd {
    /// Start a simulated LINarm in real time and print its port.
    Sim {
        /// Publish the port at this path (a symlink). Default: a temporary directory.
        #[arg(long)]
        link: Option<PathBuf>,
        /// Baud rate emulated on the wire.
        #[arg(long, default_value_t = 1_000_000)]
        baud: u32,
        /// Stop after this many seconds (default: run until killed).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Run an exercise.
    Run {
        #[command(flatten)]
        port: PortArgs,
        /// Exercise.
        #[arg(long, value_enum, default_value_t = ExerciseKind::Reaching)]
        exercise: ExerciseKind,
        /// Mode: passive, assistive, resistive, corrective.
        #[arg(long, default_value = "assistive")]
        mode: Mode,
        /// Desired stiffness k_d (N/m).
        #[arg(long, default_value_t = 200.0)]
        k_d: f64,
        /// Repetitions.
        #[arg(long, default_value_t = 10)]
        reps: u32,
        /// Start of the movement on the rail (m).
        #[arg(long, default_value_t = 0.33)]
        start: f64,
        /// Goal (or mouth) position on the rail (m).
        #[arg(long, default_value_t = 0.48)]
        goal: f64,
        /// Duration of one movement (s).
        #[arg(long, default_value_t = 1.5)]
        t_move: f64,
        /// Corrective corridor half-width (m).
        #[arg(long, default_value_t = 0.02)]
        corridor: f64,
        /// Session log file (default: linarm-UNIXTIME.csv in the current directory).
        #[arg(long)]
        log: Option<PathBuf>,
        /// State watchdog in ms (3 periods detect link loss on a quiet machine; a shared VM needs more).
        #[arg(long, default_value_t = 25.0)]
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
    };
    match r {
        Ok(code) => code,
        Err(e) => {
            eprintln!("linarm: {e}");
            match SIGNAL.load(Ordering::SeqCst) {
                0 => ExitCode::FAILURE,
                sig => ExitCode::from(u8::try_from(128 + sig).unwrap_or(130)),
            }
        }
    }
}

/// Open and handshake a link in real time.
fn connect(path: PathBuf, baud: u32) -> Result<Link, LinarmError> {
    linarm_ctl::connect_realtime(LinkConfig {
        baud,
        ..LinkConfig::new(path)
    })
}

fn embedded_sim(baud: u32, patient: PatientModel) -> Result<linarm_ctl::RealtimeSim, LinarmError> {
    let sim = Simulator::new(SimConfig {
        baud,
        patient,
        ..SimConfig::default()
    })?;
    sim.spawn_realtime(Duration::from_micros(250))
}

fn cmd_sim(
    link: Option<PathBuf>,
    baud: u32,
    duration: Option<f64>,
) -> Result<ExitCode, LinarmError> {
    let sim = Simulator::new(SimConfig {
        link_path: link,
        baud,
        ..SimConfig::default()
    })?;
    let rt = sim.spawn_realtime(Duration::from_micros(250))?;
    println!("{}", rt.port_path().display());
    eprintln!("simulated LINarm running at {baud} baud; open the port above (Ctrl-C to stop)");
    let mut clock = MonotonicClock;
    let start = clock.now_ns();
    loop {
        let t = clock.now_ns() + 200_000_000;
        clock.sleep_until(t);
        if duration.is_some_and(|d| (clock.now_ns() - start) as f64 * 1e-9 >= d) {
            break;
        }
    }
    let _ = rt.stop();
    Ok(ExitCode::SUCCESS)
}

fn print_state(m: &Measured) {
    println!(
        "t {:.3} s  x1 {:.4} m  x2 {:.4} m  handle {:.4} m  l_q {:.1} mm  d_q {:+.1} mm",
        m.t,
        m.x1,
        m.x2,
        m.x_m,
        m.l_q() * 1e3,
        m.d_q() * 1e3
    );
    let s = m.status;
    println!(
        "homed {}  enabled {}  fault {} (code {:#06x})  e-stop {}  switches {:?}",
        s.homed, s.enabled, s.fault, s.fault_code, s.estop, m.switches
    );
}

fn with_device<R>(
    port: &PortArgs,
    f: impl FnOnce(&mut Session<Link>, &mut MonotonicClock) -> Result<R, LinarmError>,
) -> Result<R, LinarmError> {
    let (rt, path) = match &port.port {
        Some(p) => (None, p.clone()),
        None => {
            let rt = embedded_sim(port.baud, PatientModel::Free)?;
            let p = rt.port_path().to_path_buf();
            eprintln!("no --port: using an embedded simulator at {}", p.display());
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
    )?;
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
            println!(
                "protocol v{}  firmware {}  boot id {:#06x}  watchdog {} ms  state period {} µs",
                a.protocol_version, a.firmware_version, a.boot_id, a.watchdog_ms, a.state_period_us
            );
        }
        let m = s.wait_state(clock, 1.0)?;
        print_state(&m);
        println!("link: {:?}", s.device().stats());
        Ok(ExitCode::SUCCESS)
    })
}

fn cmd_home(port: &PortArgs) -> Result<ExitCode, LinarmError> {
    with_device(port, |s, clock| {
        eprintln!("homing…");
        let m = s.home(clock, 60.0)?;
        println!("homed");
        print_state(&m);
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

fn print_summary(s: &SessionSummary) {
    println!("end: {:?}", s.end);
    if let Some(f) = s.fault() {
        println!("fault: {f} (latched: re-enable explicitly)");
    }
    println!(
        "reps {}  duration {:.2} s  ticks {}  states {}  ticks without state {}",
        s.reps, s.duration, s.ticks, s.states, s.ticks_without_state
    );
    println!(
        "max |force| {:.1} N  stiffness clamped {} ticks  reach clamped {} ticks  safety {:?}",
        s.max_force, s.stiffness_clamped_ticks, s.reach_clamped_ticks, s.safety
    );
    println!("timing: {}", s.jitter);
    if let Some(p) = &s.log_path {
        println!("log: {}", p.display());
    }
}

/// The session log, created (header fsynced) before homing: an fsync can take longer than the
/// device's 50 ms command watchdog on a busy disk, so it must not sit between homing and the run.
fn create_log(path: &PathBuf, meta: &[(&str, String)]) -> Result<SessionLog, LinarmError> {
    SessionLog::create(path, meta, LogOptions::default())
}

fn run_session<D: Device, C: Clock>(
    s: Session<D>,
    clock: &mut C,
    ex: &mut PointToPoint,
    log: SessionLog,
) -> Result<SessionSummary, LinarmError> {
    let log_path = log.path().to_path_buf();
    let mut s = s.with_log(log);
    let mut live = Live::new(ex.duration(), ex.params().reps);
    eprintln!(
        "running {} ({} reps, log {}); Ctrl-C stops safely",
        ex.name(),
        ex.params().reps,
        log_path.display()
    );
    let summary = s.run(ex, clock, |r, _| live.tick(r));
    live.bar.finish_and_clear();
    let stats = s.finish_log()?;
    if let Some(st) = stats {
        if st.dropped > 0 {
            eprintln!("warning: {} log records dropped", st.dropped);
        }
    }
    summary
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
    let params = ExerciseParams {
        mode: *mode,
        k_d: *k_d,
        corridor: *corridor,
        reps: *reps,
        rest: 0.3,
        lead_in: 1.0,
    };
    let mut ex = match exercise {
        ExerciseKind::Reaching => PointToPoint::reaching(*start, *goal, *t_move, 0.3, params)?,
        ExerciseKind::HandToMouth => PointToPoint::hand_to_mouth(*start, *goal, *t_move, params)?,
    };
    let log_path = log.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("linarm-{t}.csv"))
    });
    let limits = Limits {
        state_timeout: Some(watchdog_ms * 1e-3),
        ..Limits::linarm_prototype()
    };
    let ctl = Controller::linarm_prototype()?;
    let mut meta = vec![
        ("program", format!("linarm {}", env!("CARGO_PKG_VERSION"))),
        ("exercise", ex.name().to_owned()),
        ("mode", mode.name().to_owned()),
        ("k_d_npm", k_d.to_string()),
        ("reps", reps.to_string()),
        ("start_m", start.to_string()),
        ("goal_m", goal.to_string()),
        ("t_move_s", t_move.to_string()),
        ("controller", format!("{:?}", ctl.config())),
        ("limits", format!("{limits:?}")),
        (
            "unix_time_s",
            format!(
                "{:?}",
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs())
            ),
        ),
    ];
    let patient_model = |t0: f64| match patient {
        PatientKind::Free => PatientModel::Free,
        PatientKind::Reaching => PatientModel::Reaching {
            profile: ReachingProfile {
                start_m: *start,
                end_m: *goal,
                duration_s: *t_move,
                rest_s: 0.3,
                t0_s: t0,
            },
            k: 300.0,
            c: 10.0,
        },
    };
    let stop = stop_on_signals();
    let rt = linarm_ctl::setup_realtime(RtPolicy::BestEffort, 80)?;
    let summary = match (&port.port, lockstep) {
        (None, true) => {
            meta.push(("device", "embedded simulator, lockstep".into()));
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
            let mut s = Session::new(dev, ctl, Safety::new(limits), SessionConfig::default())?
                .with_stop_flag(Arc::clone(&stop));
            let log = create_log(&log_path, &meta)?;
            s.home(&mut clock, 60.0)?;
            let t0 = s.device().now().as_secs_f64() + params.lead_in;
            s.device_mut().sim_mut().set_patient(patient_model(t0));
            run_session(s, &mut clock, &mut ex, log)?
        }
        (None, false) => {
            meta.push((
                "device",
                format!("embedded simulator, real time, {} baud", port.baud),
            ));
            let rt_sim = embedded_sim(port.baud, PatientModel::Free)?;
            eprintln!("embedded simulator at {}", rt_sim.port_path().display());
            let link = connect(rt_sim.port_path().to_path_buf(), port.baud)?;
            let mut clock = MonotonicClock;
            let mut s = Session::new(link, ctl, Safety::new(limits), SessionConfig::default())?
                .with_stop_flag(Arc::clone(&stop));
            eprintln!("homing…");
            let log = create_log(&log_path, &meta)?;
            s.home(&mut clock, 60.0)?;
            let t0 = rt_sim.with(|sim| sim.now().as_secs_f64()).unwrap_or(0.0) + params.lead_in;
            let _ = rt_sim.with(|sim| sim.set_patient(patient_model(t0)));
            let r = run_session(s, &mut clock, &mut ex, log);
            let _ = rt_sim.stop();
            r?
        }
        (Some(p), _) => {
            meta.push(("device", format!("{} at {} baud", p.display(), port.baud)));
            let link = connect(p.clone(), port.baud)?;
            let mut clock = MonotonicClock;
            let mut s = Session::new(link, ctl, Safety::new(limits), SessionConfig::default())?
                .with_stop_flag(Arc::clone(&stop));
            eprintln!("homing…");
            let log = create_log(&log_path, &meta)?;
            s.home(&mut clock, 60.0)?;
            run_session(s, &mut clock, &mut ex, log)?
        }
    };
    if !rt.sched_fifo {
        eprintln!(
            "note: running without SCHED_FIFO (errno {}); timing is best effort",
            rt.fifo_errno
        );
    }
    print_summary(&summary);
    let sig = SIGNAL.load(Ordering::SeqCst);
    Ok(if summary.fault().is_some() {
        ExitCode::from(2)
    } else if summary.end == SessionEnd::Stopped || sig != 0 {
        eprintln!("interrupted (signal {sig}): safe command sent, device disabled, log synced");
        ExitCode::from(u8::try_from(128 + sig).unwrap_or(130))
    } else {
        ExitCode::SUCCESS
    })
}
