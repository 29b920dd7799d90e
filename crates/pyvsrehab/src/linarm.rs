//! LINarm: `Simulator` (a simulated device on a pseudo-terminal), `Linarm` (a serial connection to
//! a real or simulated device) and `run_exercise` (a controlled session through
//! `linarm_ctl::run_exercise`, the library's one runner; GIL released, Ctrl-C stops it safely).

use crate::conv::{Count, Flag, Name, Real};
use crate::errors::{detached, input, ToPyErr};
use crate::result_class;
use linarm_ctl::sim::RealtimeSim;
use linarm_ctl::{
    ExerciseKind, ExerciseSpec, LinarmError, Link, LinkConfig, MonotonicClock, PatientSpec,
    RealtimeSimDevice, RunOptions, RunOutcome, SimClock, SimConfig, SimDevice, Simulator,
    TickReport,
};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

result_class!(
    PySession,
    "Session",
    SessionRecord,
    "The record of one exercise session: per-tick arrays and the summary.",
    |s| [
        t = s.columns.t.as_slice()
            => "Session time of each tick, shape (N,) [s].",
        x1 = s.columns.x1.as_slice()
            => "Motor carriage 1 (vertex V1) position at each tick, shape (N,) [m]; NaN on ticks without a state.",
        x2 = s.columns.x2.as_slice()
            => "Motor carriage 2 (vertex V2) position at each tick, shape (N,) [m]; NaN on ticks without a state.",
        x_m = s.columns.x_m.as_slice()
            => "Handle position x_m at each tick, shape (N,) [m]; NaN on ticks without a state.",
        position = s.columns.x_m.as_slice()
            => "The handle position: the same values as `x_m`, shape (N,) [m].",
        x_ref = s.columns.x_ref.as_slice()
            => "The exercise's reference position at each tick, shape (N,) [m].",
        force = s.columns.force.as_slice()
            => "Estimated external force on the handle f_m at each tick, shape (N,) [N].",
        stiffness = s.columns.k_d.as_slice()
            => "Stiffness rendered (after clamping), k_d of eq 7, at each tick, shape (N,) [N/m].",
        k_requested = s.columns.k_req.as_slice()
            => "Stiffness requested by the exercise at each tick, shape (N,) [N/m].",
        k_q = s.columns.k_q.as_slice()
            => "Mechanical stiffness targeted through the pretension, k_q, at each tick, shape (N,) [N/m].",
        k_c = s.columns.k_c.as_slice()
            => "Virtual series stiffness k_c (eq 7; 0 = pure damper) at each tick, shape (N,) [N/m].",
        rep = s.columns.rep.as_slice()
            => "Current repetition at each tick, 1-based (0 before the start), as float64, shape (N,).",
        end = s.end.name()
            => "How the session ended: \"Completed\", \"TimeLimit\", \"Stopped\" or \"Faulted\".",
        fault = s.fault.as_str()
            => "The fault that ended the session, as text; \"\" unless `end` is \"Faulted\".",
        reps = s.reps
            => "Repetitions reached.",
        duration = s.duration
            => "Session time at the end [s].",
        ticks = s.ticks
            => "Control-loop ticks run.",
        states = s.states
            => "Device states received.",
        ticks_without_state = s.ticks_without_state
            => "Ticks without a new device state.",
        nacks = s.nacks
            => "NACKs (refusals) received from the device, all reasons together.",
        seq_gaps = s.seq_gaps
            => "Sequence gaps seen in the device's frames (each one or more frames lost).",
        frames_lost = s.frames_lost
            => "Device frames lost in all sequence gaps.",
        late_states = s.late_states
            => "States that arrived more than 1.5 state periods after the previous one.",
        worst_state_age = s.worst_state_age
            => "Longest time the host went without a new state [s].",
        link_error = s.link_error.as_str()
            => "The link error behind a link fault, as the OS or the link said it; \"\" otherwise.",
        max_force = s.max_force
            => "Largest |estimated force| on the handle [N].",
        missed_ticks = s.missed_ticks
            => "Control-loop deadlines missed (ticks skipped after a stall).",
        period_error_p99 = s.period_error_p99
            => "99th percentile of the loop's period error [s].",
        period_error_max = s.period_error_max
            => "Largest period error of the loop [s].",
        lateness_max = s.lateness_max
            => "Largest wake-up lateness of the loop [s].",
        safety_trips = s.safety_trips
            => "Faults the host's safety supervisor tripped.",
        position_clamps = s.position_clamps
            => "Ticks whose motor targets the safety supervisor clamped to the travel limits.",
        rate_limits = s.rate_limits
            => "Ticks whose motor targets the safety supervisor rate limited.",
        stiffness_clamped_ticks = s.stiffness_clamped_ticks
            => "Ticks where the requested stiffness was clamped to what the mechanism can render.",
        reach_clamped_ticks = s.reach_clamped_ticks
            => "Ticks where the requested equilibrium was beyond the handle's reach.",
        setpoints_sent = s.setpoints_sent
            => "Set-point mode: set-points written to the device (0 in TARGETS mode).",
        max_setpoint_gap = s.max_setpoint_gap
            => "Set-point mode: longest interval between two set-point writes [s].",
        fault_reports = s.fault_reports
            => "FAULT frames received from the device.",
        log_path = s.log_path.as_str()
            => "Path of the session log file; \"\" without `log`.",
        kind = s.kind.as_str()
            => "The exercise: \"reaching\" or \"hand_to_mouth\".",
        mode = s.mode.as_str()
            => "The mode: \"passive\", \"assistive\", \"resistive\" or \"corrective\".",
    ]
);

/// How a session ended, as Python sees it (stable names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
enum End {
    Completed,
    TimeLimit,
    Stopped,
    Faulted,
}

impl End {
    fn of(end: &linarm_ctl::SessionEnd) -> Self {
        match end {
            linarm_ctl::SessionEnd::Completed => End::Completed,
            linarm_ctl::SessionEnd::TimeLimit => End::TimeLimit,
            linarm_ctl::SessionEnd::Stopped => End::Stopped,
            linarm_ctl::SessionEnd::Faulted(_) => End::Faulted,
        }
    }

    fn name(self) -> &'static str {
        match self {
            End::Completed => "Completed",
            End::TimeLimit => "TimeLimit",
            End::Stopped => "Stopped",
            End::Faulted => "Faulted",
        }
    }
}

/// The record of one session: the per-tick columns the binding's observer collected and the parts
/// of `linarm_ctl::SessionSummary` the `Session` class reports (faults and paths as their text,
/// so the record pickles without the controller's types).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SessionRecord {
    columns: Columns,
    end: End,
    fault: String,
    reps: u32,
    duration: f64,
    ticks: u64,
    states: u64,
    ticks_without_state: u64,
    nacks: u64,
    seq_gaps: u64,
    frames_lost: u64,
    late_states: u64,
    worst_state_age: f64,
    link_error: String,
    max_force: f64,
    missed_ticks: u64,
    period_error_p99: f64,
    period_error_max: f64,
    lateness_max: f64,
    safety_trips: u64,
    position_clamps: u64,
    rate_limits: u64,
    stiffness_clamped_ticks: u64,
    reach_clamped_ticks: u64,
    setpoints_sent: u64,
    max_setpoint_gap: f64,
    fault_reports: u64,
    log_path: String,
    kind: String,
    mode: String,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn check_baud(baud: usize) -> PyResult<u32> {
    let b =
        u32::try_from(baud).map_err(|_| input(format!("baud must be a 32-bit int, got {baud}")))?;
    linarm_ctl::check_baud(b).map_err(ToPyErr::to_py)?;
    Ok(b)
}

/// Opens and handshakes a link in real time (`linarm_ctl::connect_realtime`).
fn connect(path: PathBuf, baud: u32) -> Result<Link, LinarmError> {
    linarm_ctl::connect_realtime(LinkConfig {
        baud,
        ..LinkConfig::new(path)
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Patient {
    Free,
    Reaching,
}

fn patient(s: &str) -> PyResult<Patient> {
    match s {
        "free" => Ok(Patient::Free),
        "reaching" => Ok(Patient::Reaching),
        o => Err(input(format!(
            "patient must be \"free\" or \"reaching\", got {o:?}"
        ))),
    }
}

enum SimInner {
    Realtime(RealtimeSim),
    Lockstep(Box<SimDevice>),
    Closed,
}

/// A simulated LINarm (firmware and physics) behind a real pseudo-terminal.
///
/// With `realtime=True` the simulator steps itself on a thread in real time and any serial client
/// (`Linarm(sim.port)`, the `linarm` CLI) can talk to `.port`. With `realtime=False` it waits for
/// `run_exercise`, which then runs it in lockstep on simulated time: deterministic and as fast as
/// the machine goes.
///
/// Args:
///     baud: baud rate emulated on the wire (1200 is refused).
///     patient: the simulated hand during `run_exercise`: "reaching" (follows the exercise's
///         reaching profile through an arm impedance) or "free" (hand off the handle).
///     realtime: real-time thread (True) or lockstep on simulated time (False).
///     seed: seed of the simulator's boot ids.
///
/// Raises:
///     InputError: bad baud or patient.
///     LinarmError: the pseudo-terminal or the simulator could not start.
#[pyclass(name = "Simulator", module = "pyvsrehab", frozen)]
pub struct PySimulator {
    inner: Mutex<SimInner>,
    /// `close()` was called (also while a run had the device).
    closed: AtomicBool,
    /// The stop flag of the run using this simulator, if one is running.
    running: Mutex<Option<Arc<AtomicBool>>>,
    port: String,
    baud: u32,
    patient: Patient,
    realtime: bool,
    seed: u64,
}

fn sim_config(baud: u32, seed: u64) -> SimConfig {
    SimConfig {
        baud,
        seed,
        ..SimConfig::default()
    }
}

fn lockstep_device(baud: u32, seed: u64) -> Result<SimDevice, LinarmError> {
    SimDevice::new(sim_config(baud, seed), |p| LinkConfig {
        baud,
        ..LinkConfig::new(p)
    })
}

#[pymethods]
impl PySimulator {
    #[new]
    #[pyo3(
        signature = (baud = Count(1_000_000), patient = Name("reaching".into()), realtime = Flag(true), seed = Count(0x5EED)),
        text_signature = "(baud=1000000, patient='reaching', realtime=True, seed=24301)"
    )]
    fn new(
        py: Python<'_>,
        baud: Count,
        patient: Name,
        realtime: Flag,
        seed: Count,
    ) -> PyResult<Self> {
        let b = check_baud(baud.0)?;
        let p = self::patient(&patient.0)?;
        let seed = seed.0 as u64;
        let realtime = realtime.0;
        let inner = detached(py, move || -> Result<SimInner, LinarmError> {
            if realtime {
                let sim = Simulator::new(sim_config(b, seed))?;
                Ok(SimInner::Realtime(
                    sim.spawn_realtime(Duration::from_micros(250))?,
                ))
            } else {
                Ok(SimInner::Lockstep(Box::new(lockstep_device(b, seed)?)))
            }
        })?;
        let port = match &inner {
            SimInner::Realtime(rt) => rt.port_path().display().to_string(),
            SimInner::Lockstep(d) => d.sim().port_path().display().to_string(),
            SimInner::Closed => String::new(),
        };
        Ok(Self {
            inner: Mutex::new(inner),
            closed: AtomicBool::new(false),
            running: Mutex::new(None),
            port,
            baud: b,
            patient: p,
            realtime,
            seed,
        })
    }

    /// Path of the pseudo-terminal (the device's serial port).
    #[getter]
    fn port(&self) -> String {
        self.port.clone()
    }

    /// Emulated baud rate.
    #[getter]
    fn baud(&self) -> u32 {
        self.baud
    }

    /// Whether the simulator runs in real time on its own thread.
    #[getter]
    fn realtime(&self) -> bool {
        self.realtime
    }

    /// Whether `close()` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.closed.load(Ordering::SeqCst)
    }

    /// Stops the simulator and removes its pseudo-terminal. Idempotent. During a `run_exercise`
    /// on this simulator it stops the run safely first (the run returns with `end` "Stopped").
    fn close(&self, py: Python<'_>) {
        self.closed.store(true, Ordering::SeqCst);
        if let Some(stop) = lock(&self.running).as_ref() {
            stop.store(true, Ordering::SeqCst);
        }
        let old = std::mem::replace(&mut *lock(&self.inner), SimInner::Closed);
        py.detach(move || {
            if let SimInner::Realtime(rt) = old {
                let _ = rt.stop();
            }
        });
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, py: Python<'_>, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close(py);
        false
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulator(port={:?}, baud={}, realtime={}, closed={})",
            self.port,
            self.baud,
            if self.realtime { "True" } else { "False" },
            if self.closed() { "True" } else { "False" }
        )
    }
}

/// A connection to a LINarm device (real or simulated) on a serial port, handshaken in real time.
///
/// Args:
///     port: serial port path (e.g. `Simulator(...).port` or /dev/serial/by-id/...).
///     baud: baud rate (1200 is refused: it resets an Arduino Due).
///
/// Raises:
///     InputError: bad baud.
///     LinarmError: the port cannot be opened or the device does not answer the handshake.
#[pyclass(name = "Linarm", module = "pyvsrehab", frozen)]
pub struct PyLinarm {
    link: Mutex<Option<Link>>,
    port: String,
    baud: u32,
}

#[pymethods]
impl PyLinarm {
    #[new]
    #[pyo3(signature = (port, baud = Count(1_000_000)), text_signature = "(port, baud=1000000)")]
    fn new(py: Python<'_>, port: &Bound<'_, PyAny>, baud: Count) -> PyResult<Self> {
        let b = check_baud(baud.0)?;
        let path: PathBuf = port
            .extract::<PathBuf>()
            .map_err(|_| input("port: expected a path (str or os.PathLike)"))?;
        let shown = path.display().to_string();
        let link = detached(py, move || connect(path, b))?;
        Ok(Self {
            link: Mutex::new(Some(link)),
            port: shown,
            baud: b,
        })
    }

    /// The serial port path.
    #[getter]
    fn port(&self) -> String {
        self.port.clone()
    }

    /// The baud rate.
    #[getter]
    fn baud(&self) -> u32 {
        self.baud
    }

    /// Whether the link is open and handshaken.
    #[getter]
    fn connected(&self) -> bool {
        lock(&self.link).as_ref().is_some_and(|l| l.is_handshaken())
    }

    /// Closes the port. Idempotent.
    fn close(&self) {
        lock(&self.link).take();
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close();
        false
    }

    fn __repr__(&self) -> String {
        format!(
            "Linarm(port={:?}, baud={}, connected={})",
            self.port,
            self.baud,
            if self.connected() { "True" } else { "False" }
        )
    }
}

/// The per-tick columns an observer collects.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
struct Columns {
    t: Vec<f64>,
    x1: Vec<f64>,
    x2: Vec<f64>,
    x_m: Vec<f64>,
    x_ref: Vec<f64>,
    force: Vec<f64>,
    k_d: Vec<f64>,
    k_req: Vec<f64>,
    k_q: Vec<f64>,
    k_c: Vec<f64>,
    rep: Vec<f64>,
}

impl Columns {
    fn push(&mut self, r: &TickReport) {
        let (x1, x2, xm) = r
            .measured
            .map_or((f64::NAN, f64::NAN, f64::NAN), |m| (m.x1, m.x2, m.x_m));
        self.t.push(r.t);
        self.x1.push(x1);
        self.x2.push(x2);
        self.x_m.push(xm);
        self.x_ref.push(r.x_ref);
        self.force.push(r.telemetry.force);
        self.k_d.push(r.telemetry.k_d);
        self.k_req.push(r.telemetry.k_requested);
        self.k_q.push(r.telemetry.k_q);
        self.k_c.push(r.telemetry.k_c);
        self.rep.push(f64::from(r.progress.rep));
    }
}

/// The device a run uses, taken out of its Python object for the run.
enum RunDevice<'a> {
    Lockstep(Box<SimDevice>),
    Realtime(&'a RealtimeSim, PathBuf, u32),
    Port(PathBuf, u32),
}

/// One run through the library's runner, on this thread (the caller runs it on a worker).
fn run_on(
    dev: RunDevice<'_>,
    spec: &ExerciseSpec,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<(RunOutcome, Columns), LinarmError> {
    let mut cols = Columns::default();
    let mut rec = |r: &TickReport| cols.push(r);
    let out = match dev {
        RunDevice::Lockstep(d) => {
            let mut clock = SimClock::new();
            clock.advance_to(u64::try_from(d.now().as_nanos()).unwrap_or(0));
            linarm_ctl::run_exercise(*d, &mut clock, spec, opts, stop, &mut rec)?
        }
        RunDevice::Realtime(rt, port, baud) => {
            let link = connect(port, baud)?;
            let d = RealtimeSimDevice::new(link, rt);
            linarm_ctl::run_exercise(d, &mut MonotonicClock, spec, opts, stop, &mut rec)?
        }
        RunDevice::Port(port, baud) => {
            let link: Link = connect(port, baud)?;
            linarm_ctl::run_exercise(link, &mut MonotonicClock, spec, opts, stop, &mut rec)?
        }
    };
    Ok((out, cols))
}

/// Runs `job` on a worker thread with the GIL released, checking for Python signals every
/// millisecond on this (the calling) thread: on Ctrl-C the stop flag is raised, the run stops safely
/// (safe command, disable, log note and fsync) and the `KeyboardInterrupt` is raised once it has.
fn run_interruptible<T: Send>(
    py: Python<'_>,
    stop: &Arc<AtomicBool>,
    job: impl FnOnce() -> Result<T, LinarmError> + Send,
) -> PyResult<T> {
    let mut interrupted: Option<PyErr> = None;
    let joined = std::thread::scope(|scope| {
        let worker =
            scope.spawn(move || std::panic::catch_unwind(std::panic::AssertUnwindSafe(job)));
        loop {
            py.detach(|| std::thread::sleep(Duration::from_millis(1)));
            if worker.is_finished() {
                break;
            }
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    stop.store(true, Ordering::SeqCst);
                    interrupted = Some(e);
                }
            }
        }
        worker.join()
    });
    let r = match joined {
        Ok(r) => r,
        Err(p) => Err(p),
    };
    let out = crate::errors::finish_pub(r);
    match interrupted {
        Some(e) => Err(e),
        None => out,
    }
}

/// Runs an exercise on a device with the LINarm controller and safety supervisor (read → update →
/// safety → write at 1 kHz, every answer of the device checked), homing it first; the GIL is
/// released for the whole run, and Ctrl-C stops it safely (safe command, motors disabled, a note
/// in the log, fsync) before `KeyboardInterrupt` is raised.
///
/// On a `Simulator(realtime=False)` the run is in lockstep on simulated time (fast,
/// deterministic); on a real-time `Simulator` or a `Linarm` it runs in real time.
///
/// Args:
///     device: a `Simulator` or a `Linarm`.
///     kind: "reaching" (start → goal, hold, back) or "hand_to_mouth".
///     mode: "passive", "assistive", "resistive" or "corrective".
///     stiffness: desired stiffness k_d [N/m], 0 to 1000.
///     reps: repetitions, 1 to 1000 (the whole exercise at most an hour).
///     log: path of a session log file to write (CSV with a header), or None.
///     start: start of the movement on the rail [m], within [0.15, 0.65].
///     goal: goal (or mouth) position on the rail [m], within [0.15, 0.65].
///     t_move: duration of one movement [s], 0.3 to 30.
///     corridor: corrective corridor half-width [m], 0 to 0.1.
///     state_watchdog: the host's state watchdog [s], 0.003 to 1 (default 0.025 in lockstep,
///         0.1 in real time, where a shared machine stalls).
///
/// Returns:
///     Session: per-tick numpy arrays `.t`, `.x1`, `.x2`, `.x_m` (= `.position`), `.x_ref`,
///     `.force` (estimate), `.stiffness` (rendered k_d), `.k_q`, `.k_c`, `.rep`, and the summary
///     (`.end`, `.fault`, `.reps`, `.duration`, `.max_force`, `.nacks`, `.seq_gaps`,
///     `.frames_lost`, `.late_states`, `.worst_state_age`, `.link_error`, `.log_path`, …).
///
/// Raises:
///     InputError: bad argument types, names or ranges, a closed device.
///     LinarmError: the link or the homing failed.
///     KeyboardInterrupt: Ctrl-C (after the safe stop).
#[pyfunction]
#[pyo3(
    signature = (device, kind = Name("reaching".into()), mode = Name("assistive".into()), stiffness = Real(200.0), reps = Count(3), log = None, start = Real(0.33), goal = Real(0.48), t_move = Real(1.5), corridor = Real(0.02), state_watchdog = None),
    text_signature = "(device, kind='reaching', mode='assistive', stiffness=200.0, reps=3, log=None, start=0.33, goal=0.48, t_move=1.5, corridor=0.02, state_watchdog=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn run_exercise(
    py: Python<'_>,
    device: &Bound<'_, PyAny>,
    kind: Name,
    mode: Name,
    stiffness: Real,
    reps: Count,
    log: Option<&Bound<'_, PyAny>>,
    start: Real,
    goal: Real,
    t_move: Real,
    corridor: Real,
    state_watchdog: Option<Real>,
) -> PyResult<PySession> {
    let kind: ExerciseKind = kind.0.parse().map_err(ToPyErr::to_py)?;
    let m: linarm_ctl::Mode = mode.0.parse().map_err(|_| {
        input(format!(
            "mode must be passive, assistive, resistive or corrective, got {:?}",
            mode.0
        ))
    })?;
    let reps = u32::try_from(reps.0).unwrap_or(u32::MAX);
    let log: Option<PathBuf> = match log {
        None => None,
        Some(l) if l.is_none() => None,
        Some(l) => Some(
            l.extract::<PathBuf>()
                .map_err(|_| input("log: expected a path (str or os.PathLike) or None"))?,
        ),
    };
    let spec = ExerciseSpec {
        kind,
        mode: m,
        k_d: stiffness.0,
        reps,
        start: start.0,
        goal: goal.0,
        t_move: t_move.0,
        corridor: corridor.0,
        ..ExerciseSpec::default()
    };
    spec.validate().map_err(ToPyErr::to_py)?;
    let opts = |watchdog: f64, patient: PatientSpec| {
        let o = RunOptions {
            state_watchdog: state_watchdog.map_or(watchdog, |w| w.0),
            log: log.clone(),
            program: format!("pyvsrehab {}", env!("CARGO_PKG_VERSION")),
            patient,
            ..RunOptions::default()
        };
        o.validate().map(|()| o).map_err(ToPyErr::to_py)
    };
    let stop = Arc::new(AtomicBool::new(false));
    // The device is taken out of its mutex for the run (so no lock is held while detached) and put
    // back afterwards, unless the object was closed meanwhile.
    let (outcome, cols) = if let Ok(sim) = device.cast::<PySimulator>() {
        let sim = sim.get();
        let (b, seed) = (sim.baud, sim.seed);
        let patient = match sim.patient {
            Patient::Free => PatientSpec::Free,
            Patient::Reaching => PatientSpec::default(),
        };
        // Every argument is checked before the device leaves its object: a refusal loses nothing.
        let o = opts(if sim.realtime { 0.1 } else { 0.025 }, patient)?;
        let taken = std::mem::replace(&mut *lock(&sim.inner), SimInner::Closed);
        *lock(&sim.running) = Some(Arc::clone(&stop));
        let r = match taken {
            SimInner::Closed => Err(input("the Simulator is closed")),
            SimInner::Lockstep(dev) => {
                let r = run_interruptible(py, &stop, || {
                    run_on(RunDevice::Lockstep(dev), &spec, &o, Arc::clone(&stop))
                });
                // The session consumed the device: a fresh one (new pty) takes its place.
                if !sim.closed.load(Ordering::SeqCst) {
                    if let Ok(d) = py.detach(|| lockstep_device(b, seed)) {
                        *lock(&sim.inner) = SimInner::Lockstep(Box::new(d));
                    }
                }
                r
            }
            SimInner::Realtime(rt) => {
                let port = PathBuf::from(&sim.port);
                let r = run_interruptible(py, &stop, || {
                    run_on(
                        RunDevice::Realtime(&rt, port, b),
                        &spec,
                        &o,
                        Arc::clone(&stop),
                    )
                });
                if sim.closed.load(Ordering::SeqCst) {
                    py.detach(move || drop(rt.stop()));
                } else {
                    *lock(&sim.inner) = SimInner::Realtime(rt);
                }
                r
            }
        };
        *lock(&sim.running) = None;
        r?
    } else if let Ok(dev) = device.cast::<PyLinarm>() {
        let dev = dev.get();
        let o = opts(0.1, PatientSpec::Free)?;
        let link = lock(&dev.link)
            .take()
            .ok_or_else(|| input("the Linarm connection is closed"))?;
        drop(link); // the runner opens its own (an exclusive open)
        let (port, b) = (PathBuf::from(&dev.port), dev.baud);
        let r = run_interruptible(py, &stop, || {
            run_on(
                RunDevice::Port(port.clone(), b),
                &spec,
                &o,
                Arc::clone(&stop),
            )
        });
        // Reconnect for the next run (best effort).
        let again = py.detach(|| connect(port.clone(), b).ok());
        *lock(&dev.link) = again;
        r?
    } else {
        return Err(input(format!(
            "device: expected a Simulator or a Linarm, got {}",
            device
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default()
        )));
    };
    let summary = outcome.summary;
    let fault = summary.fault().map(|f| f.to_string()).unwrap_or_default();
    let a = summary.answers;
    Ok(PySession {
        inner: SessionRecord {
            columns: cols,
            end: End::of(&summary.end),
            fault,
            reps: summary.reps,
            duration: summary.duration,
            ticks: summary.ticks,
            states: summary.states,
            ticks_without_state: summary.ticks_without_state,
            nacks: a.nacks(),
            seq_gaps: a.seq_gaps,
            frames_lost: a.frames_lost,
            late_states: a.late_states,
            worst_state_age: a.worst_state_age,
            link_error: summary.link_error.clone().unwrap_or_default(),
            max_force: summary.max_force,
            missed_ticks: summary.jitter.missed,
            period_error_p99: summary.jitter.period_error_p99,
            period_error_max: summary.jitter.period_error_max,
            lateness_max: summary.jitter.lateness_max,
            safety_trips: summary.safety.trips,
            position_clamps: summary.safety.position_clamps,
            rate_limits: summary.safety.rate_limits,
            stiffness_clamped_ticks: summary.stiffness_clamped_ticks,
            reach_clamped_ticks: summary.reach_clamped_ticks,
            setpoints_sent: summary.setpoints_sent,
            max_setpoint_gap: summary.max_setpoint_gap,
            fault_reports: a.fault_reports,
            log_path: summary
                .log_path
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            kind: kind.name().to_owned(),
            mode: m.name().to_owned(),
        },
    })
}

/// Registers the LINarm classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulator>()?;
    m.add_class::<PyLinarm>()?;
    m.add_class::<PySession>()?;
    m.add_function(wrap_pyfunction!(run_exercise, m)?)?;
    Ok(())
}
