//! LINarm: `Simulator` (a simulated device on a pseudo-terminal), `Linarm` (a serial connection to
//! a real or simulated device) and `run_exercise` (a controlled session; GIL released).
//!
//! The real-time handshake loop below mirrors the `linarm` CLI's `connect` (linarm-ctl has no
//! library function for it yet): open, hello, poll for the ack for up to 2 s, resend after 0.5 s.

use crate::conv::{Count, Flag, Name, Real};
use crate::errors::{detached, input};
use crate::record::{Record, Val};
use crate::record_class;
use linarm_ctl::{
    Controller, ExerciseParams, Limits, LinarmError, Link, LinkConfig, LogOptions, MonotonicClock,
    PatientModel, PointToPoint, ReachingProfile, RealtimeSim, Safety, Session, SessionConfig,
    SessionLog, SessionSummary, SimClock, SimConfig, SimDevice, Simulator, TickReport,
};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

record_class!(
    PySession,
    "Session",
    "The record of one exercise session: per-tick arrays and the summary.",
    [
        t,
        x1,
        x2,
        x_m,
        position,
        x_ref,
        force,
        stiffness,
        k_requested,
        k_q,
        k_c,
        rep,
        end,
        fault,
        reps,
        duration,
        ticks,
        states,
        ticks_without_state,
        max_force,
        log_path,
        kind,
        mode
    ]
);

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn check_baud(baud: usize) -> PyResult<u32> {
    match u32::try_from(baud) {
        Ok(1200) => Err(input("baud = 1200 is refused: it resets an Arduino Due")),
        Ok(b) if b > 0 => Ok(b),
        _ => Err(input(format!(
            "baud must be a positive 32-bit int, got {baud}"
        ))),
    }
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
        matches!(*lock(&self.inner), SimInner::Closed)
    }

    /// Stops the simulator and removes its pseudo-terminal. Idempotent.
    fn close(&self, py: Python<'_>) {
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
#[derive(Default)]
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

struct Plan {
    kind: &'static str,
    mode: linarm_ctl::Mode,
    params: ExerciseParams,
    start: f64,
    goal: f64,
    t_move: f64,
    log: Option<PathBuf>,
}

impl Plan {
    fn exercise(&self) -> Result<PointToPoint, LinarmError> {
        match self.kind {
            "hand_to_mouth" => {
                PointToPoint::hand_to_mouth(self.start, self.goal, self.t_move, self.params)
            }
            _ => PointToPoint::reaching(self.start, self.goal, self.t_move, 0.3, self.params),
        }
    }

    fn patient(&self, which: Patient, t0: f64) -> PatientModel {
        match which {
            Patient::Free => PatientModel::Free,
            Patient::Reaching => PatientModel::Reaching {
                profile: ReachingProfile {
                    start_m: self.start,
                    end_m: self.goal,
                    duration_s: self.t_move,
                    rest_s: 0.3,
                    t0_s: t0,
                },
                k: 300.0,
                c: 10.0,
            },
        }
    }

    fn meta(&self, device: String) -> Vec<(&'static str, String)> {
        vec![
            (
                "program",
                format!("pyvsrehab {}", env!("CARGO_PKG_VERSION")),
            ),
            ("exercise", self.kind.to_owned()),
            ("mode", self.mode.name().to_owned()),
            ("k_d_npm", self.params.k_d.to_string()),
            ("reps", self.params.reps.to_string()),
            ("start_m", self.start.to_string()),
            ("goal_m", self.goal.to_string()),
            ("t_move_s", self.t_move.to_string()),
            ("device", device),
        ]
    }

    fn session<D: linarm_ctl::Device>(
        &self,
        dev: D,
        watchdog_s: f64,
        device: String,
    ) -> Result<Session<D>, LinarmError> {
        let limits = Limits {
            state_timeout: Some(watchdog_s),
            ..Limits::linarm_prototype()
        };
        let s = Session::new(
            dev,
            Controller::linarm_prototype()?,
            Safety::new(limits),
            SessionConfig::default(),
        )?;
        Ok(match &self.log {
            Some(p) => s.with_log(SessionLog::create(
                p,
                &self.meta(device),
                LogOptions::default(),
            )?),
            None => s,
        })
    }
}

fn run_lockstep(
    dev: SimDevice,
    plan: &Plan,
    who: Patient,
) -> Result<(SessionSummary, Columns), LinarmError> {
    let mut ex = plan.exercise()?;
    let mut clock = SimClock::new();
    clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(0));
    let mut s = plan.session(dev, 0.025, "embedded simulator, lockstep".into())?;
    s.home(&mut clock, 60.0)?;
    let t0 = s.device().now().as_secs_f64() + plan.params.lead_in;
    s.device_mut().sim_mut().set_patient(plan.patient(who, t0));
    let mut cols = Columns::default();
    let summary = s.run(&mut ex, &mut clock, |r, _| cols.push(r))?;
    s.finish_log()?;
    Ok((summary, cols))
}

fn run_link(
    link: Link,
    plan: &Plan,
    sim: Option<(&RealtimeSim, Patient)>,
    device: String,
) -> Result<(SessionSummary, Columns), LinarmError> {
    let mut ex = plan.exercise()?;
    let mut clock = MonotonicClock;
    // A shared VM needs a looser state watchdog than the 3 periods of a quiet machine.
    let mut s = plan.session(link, 0.1, device)?;
    s.home(&mut clock, 60.0)?;
    if let Some((rt, who)) = sim {
        let t0 = rt.with(|x| x.now().as_secs_f64()).unwrap_or(0.0) + plan.params.lead_in;
        let _ = rt.with(|x| x.set_patient(plan.patient(who, t0)));
    }
    let mut cols = Columns::default();
    let summary = s.run(&mut ex, &mut clock, |r, _| cols.push(r))?;
    s.finish_log()?;
    Ok((summary, cols))
}

/// Runs an exercise on a device with the LINarm controller and safety supervisor (read → update →
/// safety → write at 1 kHz), homing it first; the GIL is released for the whole run.
///
/// On a `Simulator(realtime=False)` the run is in lockstep on simulated time (fast,
/// deterministic); on a real-time `Simulator` or a `Linarm` it runs in real time.
///
/// Args:
///     device: a `Simulator` or a `Linarm`.
///     kind: "reaching" (start → goal, hold, back) or "hand_to_mouth".
///     mode: "passive", "assistive", "resistive" or "corrective".
///     stiffness: desired stiffness k_d [N/m].
///     reps: repetitions, ≥ 1.
///     log: path of a session log file to write (CSV with a header), or None.
///     start: start of the movement on the rail [m].
///     goal: goal (or mouth) position on the rail [m].
///     t_move: duration of one movement [s].
///     corridor: corrective corridor half-width [m].
///
/// Returns:
///     Session: per-tick numpy arrays `.t`, `.x1`, `.x2`, `.x_m` (= `.position`), `.x_ref`,
///     `.force` (estimate), `.stiffness` (rendered k_d), `.k_q`, `.k_c`, `.rep`, and the summary
///     (`.end`, `.fault`, `.reps`, `.duration`, `.max_force`, `.log_path`, …).
///
/// Raises:
///     InputError: bad argument types or names, a closed device.
///     LinarmError: the link, the homing or the exercise parameters failed.
#[pyfunction]
#[pyo3(
    signature = (device, kind = Name("reaching".into()), mode = Name("assistive".into()), stiffness = Real(200.0), reps = Count(3), log = None, start = Real(0.33), goal = Real(0.48), t_move = Real(1.5), corridor = Real(0.02)),
    text_signature = "(device, kind='reaching', mode='assistive', stiffness=200.0, reps=3, log=None, start=0.33, goal=0.48, t_move=1.5, corridor=0.02)"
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
) -> PyResult<PySession> {
    let kind: &'static str = match kind.0.as_str() {
        "reaching" => "reaching",
        "hand_to_mouth" | "hand-to-mouth" => "hand_to_mouth",
        o => {
            return Err(input(format!(
                "kind must be \"reaching\" or \"hand_to_mouth\", got {o:?}"
            )))
        }
    };
    let m: linarm_ctl::Mode = mode.0.parse().map_err(|_| {
        input(format!(
            "mode must be passive, assistive, resistive or corrective, got {:?}",
            mode.0
        ))
    })?;
    let reps = u32::try_from(reps.0)
        .ok()
        .filter(|&r| r >= 1)
        .ok_or_else(|| input("reps must be an int ≥ 1"))?;
    let log: Option<PathBuf> = match log {
        None => None,
        Some(l) if l.is_none() => None,
        Some(l) => Some(
            l.extract::<PathBuf>()
                .map_err(|_| input("log: expected a path (str or os.PathLike) or None"))?,
        ),
    };
    let plan = Plan {
        kind,
        mode: m,
        params: ExerciseParams {
            mode: m,
            k_d: stiffness.0,
            corridor: corridor.0,
            reps,
            rest: 0.3,
            lead_in: 1.0,
        },
        start: start.0,
        goal: goal.0,
        t_move: t_move.0,
        log,
    };
    // The device is taken out of its mutex for the run (so no lock is held while detached) and put
    // back afterwards, unless the object was closed meanwhile.
    let (summary, cols) = if let Ok(sim) = device.cast::<PySimulator>() {
        let sim = sim.get();
        let (b, seed, who) = (sim.baud, sim.seed, sim.patient);
        let taken = std::mem::replace(&mut *lock(&sim.inner), SimInner::Closed);
        match taken {
            SimInner::Closed => return Err(input("the Simulator is closed")),
            SimInner::Lockstep(dev) => {
                let (out, fresh) = py.detach(|| {
                    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run_lockstep(*dev, &plan, who)
                    }));
                    // The session consumed the device: a fresh one (new pty) takes its place.
                    (out, lockstep_device(b, seed))
                });
                if let Ok(d) = fresh {
                    *lock(&sim.inner) = SimInner::Lockstep(Box::new(d));
                }
                crate::errors::finish_pub(out)?
            }
            SimInner::Realtime(rt) => {
                let port = PathBuf::from(&sim.port);
                let r = detached(py, || {
                    let link = connect(port.clone(), b)?;
                    run_link(
                        link,
                        &plan,
                        Some((&rt, who)),
                        format!("simulator at {}, real time", port.display()),
                    )
                });
                *lock(&sim.inner) = SimInner::Realtime(rt);
                r?
            }
        }
    } else if let Ok(dev) = device.cast::<PyLinarm>() {
        let dev = dev.get();
        let link = lock(&dev.link)
            .take()
            .ok_or_else(|| input("the Linarm connection is closed"))?;
        let (port, b) = (PathBuf::from(&dev.port), dev.baud);
        let r = detached(py, || {
            run_link(
                link,
                &plan,
                None,
                format!("{} at {} baud", port.display(), b),
            )
        });
        // The session consumed the link: reconnect for the next run (best effort).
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
    let fault = summary.fault().map(|f| f.to_string()).unwrap_or_default();
    let rec = Record::default()
        .with("t", Val::a1(cols.t))
        .with("x1", Val::a1(cols.x1))
        .with("x2", Val::a1(cols.x2))
        .with("x_m", Val::a1(cols.x_m.clone()))
        .with("position", Val::a1(cols.x_m))
        .with("x_ref", Val::a1(cols.x_ref))
        .with("force", Val::a1(cols.force))
        .with("stiffness", Val::a1(cols.k_d))
        .with("k_requested", Val::a1(cols.k_req))
        .with("k_q", Val::a1(cols.k_q))
        .with("k_c", Val::a1(cols.k_c))
        .with("rep", Val::a1(cols.rep))
        .with("end", Val::S(format!("{:?}", summary.end)))
        .with("fault", Val::S(fault))
        .with("reps", Val::I(i64::from(summary.reps)))
        .with("duration", Val::F(summary.duration))
        .with(
            "ticks",
            Val::I(i64::try_from(summary.ticks).unwrap_or(i64::MAX)),
        )
        .with(
            "states",
            Val::I(i64::try_from(summary.states).unwrap_or(i64::MAX)),
        )
        .with(
            "ticks_without_state",
            Val::I(i64::try_from(summary.ticks_without_state).unwrap_or(i64::MAX)),
        )
        .with("max_force", Val::F(summary.max_force))
        .with(
            "log_path",
            Val::S(
                summary
                    .log_path
                    .map(|p| p.display().to_string())
                    .unwrap_or_default(),
            ),
        )
        .with("kind", Val::S(kind.to_owned()))
        .with("mode", Val::S(m.name().to_owned()));
    Ok(PySession { rec })
}

/// Registers the LINarm classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySimulator>()?;
    m.add_class::<PyLinarm>()?;
    m.add_class::<PySession>()?;
    m.add_function(wrap_pyfunction!(run_exercise, m)?)?;
    Ok(())
}
