//! The device thread: the one owner of the device. Idle, it polls the device's state (for
//! `/api/status` and the patient's game) and carries out e-stop and e-stop-clear requests; asked to
//! run a session, it calls [`linarm_ctl::run_exercise`] — the library's one runner, with its
//! safety stage and crash-safe log — on this dedicated thread (never a tokio worker), with the
//! session's stop flag for STOP and an `on_tick` that never blocks: telemetry goes to a
//! broadcast channel (dropped for a slow reader), ~50 Hz.
//!
//! An e-stop during a session goes to the device at the next tick ([`AppDevice`]); the session
//! then ends on the device's own answer (it drops ENABLED), a named fault.

use super::db;
use super::state::{DeviceView, Shared};
use linarm_ctl::protocol::Faults;
use linarm_ctl::rt_loop::{setup_realtime, RtPolicy};
use linarm_ctl::sim::RealtimeSim;
use linarm_ctl::{
    run_exercise, Clock, Command, Device, ExerciseSpec, LinarmError, Link, LinkConfig, LinkEvent,
    Measured, MonotonicClock, RealtimeSimDevice, RunOptions, SessionEnd, SimClock, SimDevice,
    Simulator, TickReport,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

/// The device the app drives.
pub enum Dev {
    /// The embedded simulator in real time (the default).
    Realtime {
        /// The simulator, stepping itself on its thread.
        rt: RealtimeSim,
        /// The idle link (reopened per session, as `linarm run` does).
        link: Option<Link>,
        /// Baud rate.
        baud: u32,
    },
    /// The embedded simulator on simulated time, paced at `speed` × real time (deterministic
    /// physics whatever the machine's load: the tests).
    Lockstep {
        /// Simulator and link.
        dev: Box<SimDevice>,
        /// The simulated clock.
        clock: SimClock,
        /// Simulated seconds per wall second.
        speed: f64,
    },
    /// A device (or the QEMU firmware) on a serial port.
    Port {
        /// The link.
        link: Link,
    },
}

impl Dev {
    /// What it is, for `/api/status`.
    pub fn kind(&self) -> String {
        match self {
            Dev::Realtime { baud, .. } => format!("embedded simulator, real time, {baud} baud"),
            Dev::Lockstep { speed, .. } => {
                format!("embedded simulator, lockstep at {speed}× real time")
            }
            Dev::Port { link } => format!("serial port {}", link.config().path.display()),
        }
    }
}

/// Build the device: the embedded simulator (real time or lockstep) or the port.
pub fn open(
    port: Option<PathBuf>,
    baud: u32,
    lockstep: bool,
    speed: f64,
) -> Result<Dev, LinarmError> {
    match (port, lockstep) {
        (Some(p), _) => {
            let link = linarm_ctl::connect_realtime(LinkConfig {
                baud,
                ..LinkConfig::new(p)
            })?;
            Ok(Dev::Port { link })
        }
        (None, true) => {
            let dev = SimDevice::new(
                linarm_ctl::SimConfig {
                    baud,
                    ..linarm_ctl::SimConfig::default()
                },
                |p| LinkConfig {
                    baud,
                    ..LinkConfig::new(p)
                },
            )?;
            let clock = SimClock::new();
            clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(0));
            Ok(Dev::Lockstep {
                dev: Box::new(dev),
                clock,
                speed,
            })
        }
        (None, false) => {
            let sim = Simulator::new(linarm_ctl::SimConfig {
                baud,
                ..linarm_ctl::SimConfig::default()
            })?;
            let rt = sim.spawn_realtime(Duration::from_micros(250))?;
            Ok(Dev::Realtime {
                rt,
                link: None,
                baud,
            })
        }
    }
}

/// What the HTTP side asks of the device thread.
pub enum DevCmd {
    /// Run a session (already validated and recorded as `running`).
    Start(Box<Job>),
    /// Answer the device's e-stop challenge (the operator's explicit clear).
    ClearEstop(mpsc::Sender<Result<(), String>>),
    /// Leave the thread.
    Shutdown,
}

/// A session to run.
pub struct Job {
    /// Its database id.
    pub id: i64,
    /// The exercise.
    pub spec: ExerciseSpec,
    /// Run options (log path, watchdog, patient).
    pub opts: RunOptions,
    /// Raised by STOP (and by the lost-page watchdog).
    pub stop: Arc<AtomicBool>,
}

/// A clock on simulated time that sleeps in real time at `speed` × real time: a lockstep session
/// runs with the simulator's exact physics, at a pace a browser can watch.
struct PacedClock {
    sim: SimClock,
    wall: MonotonicClock,
    speed: f64,
    origin: Option<(u64, u64)>,
}

impl Clock for PacedClock {
    fn now_ns(&mut self) -> u64 {
        self.sim.get()
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        self.sim.advance_to(deadline_ns);
        let wall_now = self.wall.now_ns();
        let (s0, w0) = *self.origin.get_or_insert((deadline_ns, wall_now));
        let target = w0 + (deadline_ns.saturating_sub(s0) as f64 / self.speed) as u64;
        if wall_now > target + 100_000_000 {
            // The machine fell behind by > 100 ms: catch up from here, no burst.
            self.origin = Some((deadline_ns, wall_now));
        } else {
            self.wall.sleep_until(target);
        }
    }
}

/// A device borrowed for one session.
struct DevRef<'a, D: Device>(&'a mut D);

impl<D: Device> Device for DevRef<'_, D> {
    fn poll_state(&mut self, now: Duration) -> linarm_ctl::Result<Option<Measured>> {
        self.0.poll_state(now)
    }
    fn send_command(&mut self, cmd: &Command) -> linarm_ctl::Result<u16> {
        self.0.send_command(cmd)
    }
    fn enable(&mut self) -> linarm_ctl::Result<u16> {
        self.0.enable()
    }
    fn disable(&mut self) -> linarm_ctl::Result<u16> {
        self.0.disable()
    }
    fn home(&mut self) -> linarm_ctl::Result<u16> {
        self.0.home()
    }
    fn estop(&mut self) -> linarm_ctl::Result<u16> {
        self.0.estop()
    }
    fn clear_estop(&mut self) -> linarm_ctl::Result<u16> {
        self.0.clear_estop()
    }
    fn heartbeat(&mut self) -> linarm_ctl::Result<u16> {
        self.0.heartbeat()
    }
    fn drain_events(&mut self, f: &mut dyn FnMut(&LinkEvent)) {
        self.0.drain_events(f);
    }
    fn state_period(&self) -> Duration {
        self.0.state_period()
    }
    fn wait_readable(&mut self, timeout: Duration) -> linarm_ctl::Result<bool> {
        self.0.wait_readable(timeout)
    }
    fn reconnect(&mut self, now: Duration) -> linarm_ctl::Result<bool> {
        self.0.reconnect(now)
    }
    fn with_simulator(&mut self, f: &mut dyn FnMut(&mut Simulator)) -> bool {
        self.0.with_simulator(f)
    }
    fn describe(&self) -> String {
        self.0.describe()
    }
}

/// The session's device: `inner`, plus the operator's e-stop. When `/api/estop` raises the
/// request, the next poll sends ESTOP to the device before anything else (the safety stage and
/// the answer checks of the session then see the device disabled and stop with a named fault).
struct AppDevice<'s, D: Device> {
    inner: D,
    shared: &'s Shared,
    estopped: bool,
}

impl<D: Device> AppDevice<'_, D> {
    fn check_estop(&mut self) {
        if self.shared.estop_req.swap(false, Ordering::SeqCst) {
            let _ = self.inner.estop();
            self.estopped = true;
            self.shared.estop_sent.fetch_add(1, Ordering::SeqCst);
        }
    }
}

impl<D: Device> Device for AppDevice<'_, D> {
    fn poll_state(&mut self, now: Duration) -> linarm_ctl::Result<Option<Measured>> {
        self.check_estop();
        self.inner.poll_state(now)
    }
    fn send_command(&mut self, cmd: &Command) -> linarm_ctl::Result<u16> {
        self.check_estop();
        self.inner.send_command(cmd)
    }
    fn enable(&mut self) -> linarm_ctl::Result<u16> {
        self.check_estop();
        self.inner.enable()
    }
    fn disable(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.disable()
    }
    fn home(&mut self) -> linarm_ctl::Result<u16> {
        self.check_estop();
        self.inner.home()
    }
    fn estop(&mut self) -> linarm_ctl::Result<u16> {
        self.estopped = true;
        self.inner.estop()
    }
    fn clear_estop(&mut self) -> linarm_ctl::Result<u16> {
        self.inner.clear_estop()
    }
    fn heartbeat(&mut self) -> linarm_ctl::Result<u16> {
        self.check_estop();
        self.inner.heartbeat()
    }
    fn drain_events(&mut self, f: &mut dyn FnMut(&LinkEvent)) {
        self.inner.drain_events(f);
    }
    fn state_period(&self) -> Duration {
        self.inner.state_period()
    }
    fn wait_readable(&mut self, timeout: Duration) -> linarm_ctl::Result<bool> {
        self.inner.wait_readable(timeout)
    }
    fn reconnect(&mut self, now: Duration) -> linarm_ctl::Result<bool> {
        self.inner.reconnect(now)
    }
    fn with_simulator(&mut self, f: &mut dyn FnMut(&mut Simulator)) -> bool {
        self.inner.with_simulator(f)
    }
    fn describe(&self) -> String {
        self.inner.describe()
    }
}

/// Running statistics of a session, from its ticks.
#[derive(Default)]
struct Stats {
    n: u64,
    sum_abs_force: f64,
    x_min: f64,
    x_max: f64,
    last_sent_t: f64,
}

fn telemetry_json(id: i64, r: &TickReport) -> String {
    let t = &r.telemetry;
    let x = r.measured.map_or(t.position, |m| m.x_m);
    let num = |v: f64| {
        if v.is_finite() {
            format!("{v:.5}")
        } else {
            "null".to_owned()
        }
    };
    format!(
        "{{\"type\":\"telemetry\",\"session\":{id},\"t\":{},\"x\":{},\"x_ref\":{},\"x_e\":{},\"force\":{},\"k\":{},\"k_q\":{},\"rep\":{},\"reps\":{},\"fraction\":{},\"mode\":\"{}\"}}",
        num(r.t),
        num(x),
        num(r.x_ref),
        num(t.x_e),
        num(t.force),
        num(t.k_d),
        num(t.k_q),
        r.progress.rep,
        r.progress.reps,
        num(r.progress.fraction),
        t.mode.name()
    )
}

fn view_from(m: &Measured, view: &mut DeviceView) {
    view.connected = true;
    view.homed = m.status.homed;
    view.enabled = m.status.enabled;
    view.estop = m.status.estop;
    view.fault_code = if m.status.fault {
        m.status.fault_code
    } else {
        0
    };
    view.x_m = Some(m.x_m);
    view.t_device = m.t;
}

/// The device thread's body: idle polling and commands until [`DevCmd::Shutdown`].
pub fn run(mut dev: Dev, shared: Arc<Shared>, rx: mpsc::Receiver<DevCmd>) {
    let mut n: u64 = 0;
    loop {
        match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(DevCmd::Start(job)) => run_job(&mut dev, &shared, *job),
            Ok(DevCmd::ClearEstop(reply)) => {
                let r = idle_device(&mut dev).and_then(|d| {
                    d.clear_estop()
                        .map(|_| ())
                        .map_err(|e| format!("the device refused the clear: {e}"))
                });
                let _ = reply.send(r);
            }
            Ok(DevCmd::Shutdown) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if shared.estop_req.swap(false, Ordering::SeqCst) {
            if let Ok(d) = idle_device(&mut dev) {
                let _ = d.estop();
            }
            shared.estop_sent.fetch_add(1, Ordering::SeqCst);
        }
        let x = idle_poll(&mut dev, &shared).1;
        n += 1;
        if n % 2 == 0 {
            if let Some(x) = x {
                let _ = shared
                    .events
                    .send(Arc::from(format!("{{\"type\":\"handle\",\"x\":{x:.5}}}")));
            }
        }
    }
    if let Dev::Realtime { rt, link, .. } = dev {
        drop(link);
        let _ = rt.stop();
    }
}

/// One idle period: the newest state (into the view), a heartbeat (inside the device's command
/// watchdog). Returns whether a state arrived, and the handle's position.
fn idle_poll(dev: &mut Dev, shared: &Shared) -> (bool, Option<f64>) {
    if let Dev::Lockstep { clock, .. } = &*dev {
        clock.advance(20_000_000);
    }
    let now_wall = MonotonicClock.now_ns();
    let poll = idle_device(dev).map(|d| {
        let now = match d.1 {
            Some(t) => t,
            None => Duration::from_nanos(now_wall),
        };
        let r = d.0.poll_state(now);
        let _ = d.0.heartbeat();
        r
    });
    let mut view = shared.view();
    let mut fresh = false;
    match poll {
        Ok(Ok(Some(m))) => {
            view_from(&m, &mut view);
            view.link_error = None;
            fresh = true;
        }
        Ok(Ok(None)) => {}
        Ok(Err(e)) => {
            view.connected = false;
            view.link_error = Some(e.to_string());
            if let Dev::Realtime { link, .. } = dev {
                *link = None; // reopened at the next poll
            }
        }
        Err(e) => {
            view.connected = false;
            view.link_error = Some(e);
        }
    }
    let x = view.x_m;
    shared.set_view(view);
    (fresh, x)
}
/// The idle device and the time to poll it at (lockstep: the simulated clock).
struct Idle<'a>(&'a mut dyn Device, Option<Duration>);

impl Idle<'_> {
    fn estop(self) -> linarm_ctl::Result<u16> {
        self.0.estop()
    }
    fn clear_estop(self) -> linarm_ctl::Result<u16> {
        self.0.clear_estop()
    }
}

fn idle_device(dev: &mut Dev) -> Result<Idle<'_>, String> {
    match dev {
        Dev::Realtime { rt, link, baud } => {
            if link.is_none() {
                let l = linarm_ctl::connect_realtime(LinkConfig {
                    baud: *baud,
                    ..LinkConfig::new(rt.port_path().to_path_buf())
                })
                .map_err(|e| format!("the embedded simulator does not answer: {e}"))?;
                *link = Some(l);
            }
            match link.as_mut() {
                Some(l) => Ok(Idle(l, None)),
                None => Err("no link".to_owned()),
            }
        }
        Dev::Lockstep { dev, clock, .. } => {
            let t = Duration::from_nanos(clock.get());
            Ok(Idle(dev.as_mut(), Some(t)))
        }
        Dev::Port { link } => {
            let now = Duration::from_nanos(MonotonicClock.now_ns());
            if !link.is_connected() || !link.is_handshaken() {
                let _ = link.reconnect(now);
            }
            Ok(Idle(link, None))
        }
    }
}

/// One session through the runner on `inner`, wrapped so the operator's e-stop reaches it; notes in
/// `estopped` whether the e-stop was sent during the run.
fn run_app<D: Device, C: Clock>(
    inner: D,
    clock: &mut C,
    shared: &Shared,
    job: &Job,
    on_tick: &mut dyn FnMut(&TickReport),
    estopped: &mut bool,
) -> linarm_ctl::Result<linarm_ctl::RunOutcome> {
    let mut d = AppDevice {
        inner,
        shared,
        estopped: false,
    };
    let r = run_exercise(
        DevRef(&mut d),
        clock,
        &job.spec,
        &job.opts,
        job.stop.clone(),
        on_tick,
    );
    *estopped = d.estopped;
    r
}

fn run_job(dev: &mut Dev, shared: &Arc<Shared>, job: Job) {
    let id = job.id;
    shared.event(&format!(
        "{{\"type\":\"session_started\",\"session\":{id},\"reps\":{}}}",
        job.spec.reps
    ));
    let mut stats = Stats {
        x_min: f64::INFINITY,
        x_max: f64::NEG_INFINITY,
        last_sent_t: f64::NEG_INFINITY,
        ..Stats::default()
    };
    let sh: &Shared = shared;
    let mut on_tick = |r: &TickReport| {
        if let Some(m) = r.measured {
            stats.n += 1;
            stats.sum_abs_force += r.telemetry.force.abs();
            stats.x_min = stats.x_min.min(m.x_m);
            stats.x_max = stats.x_max.max(m.x_m);
        }
        if r.t - stats.last_sent_t >= 0.02 {
            stats.last_sent_t = r.t;
            // Non-blocking: a reader that lags loses frames, the loop never waits.
            let _ = sh.events.send(Arc::from(telemetry_json(id, r)));
            sh.note_progress(id, r.t, r.progress.rep);
            if let (Some(m), Ok(mut v)) = (r.measured, sh.view.try_lock()) {
                view_from(&m, &mut v);
            }
        }
    };
    // The operator's e-stop requested before the session begins still counts.
    let mut estopped = false;
    let result = match dev {
        Dev::Realtime { rt, link, baud } => {
            *link = None;
            match linarm_ctl::connect_realtime(LinkConfig {
                baud: *baud,
                ..LinkConfig::new(rt.port_path().to_path_buf())
            }) {
                Ok(l) => {
                    let _ = setup_realtime(RtPolicy::BestEffort, 80);
                    let device = RealtimeSimDevice::new(l, rt);
                    run_app(
                        device,
                        &mut MonotonicClock,
                        sh,
                        &job,
                        &mut on_tick,
                        &mut estopped,
                    )
                }
                Err(e) => Err(e),
            }
        }
        Dev::Lockstep { dev, clock, speed } => {
            clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(0));
            let mut paced = PacedClock {
                sim: clock.clone(),
                wall: MonotonicClock,
                speed: *speed,
                origin: None,
            };
            let device = DevRef(dev.as_mut());
            run_app(device, &mut paced, sh, &job, &mut on_tick, &mut estopped)
        }
        Dev::Port { link } => {
            let _ = setup_realtime(RtPolicy::BestEffort, 80);
            let device = DevRef(link);
            run_app(
                device,
                &mut MonotonicClock,
                sh,
                &job,
                &mut on_tick,
                &mut estopped,
            )
        }
    };
    let mut res = db::SessionResult::default();
    match result {
        Ok(out) => {
            let s = out.summary;
            res.reps = i64::from(s.reps);
            res.duration_s = s.duration;
            res.max_force_n = s.max_force;
            res.status = match s.end {
                SessionEnd::Completed => "completed".to_owned(),
                SessionEnd::TimeLimit => "time_limit".to_owned(),
                SessionEnd::Stopped => "stopped".to_owned(),
                SessionEnd::Faulted(_) if estopped => "estop".to_owned(),
                SessionEnd::Faulted(_) => "faulted".to_owned(),
            };
            if let SessionEnd::Faulted(f) = s.end {
                res.fault = Some(format!("{}: {f}", f.name()));
            }
        }
        Err(LinarmError::Stopped { .. }) => {
            res.status = "stopped".to_owned();
            res.fault = Some("stopped before the exercise began (during homing)".to_owned());
        }
        Err(e) => {
            res.status = if estopped { "estop" } else { "failed" }.to_owned();
            res.fault = Some(e.to_string());
        }
    }
    if stats.n > 0 {
        res.mean_force_n = Some(stats.sum_abs_force / stats.n as f64);
        res.rom_m = Some(stats.x_max - stats.x_min);
    }
    let db_err = shared
        .with_db(|c| db::finish_session(c, id, &res, Some(db::unix_now())))
        .err();
    // The device as the session left it (disabled) before the session is reported over.
    for _ in 0..10 {
        if idle_poll(dev, shared).0 {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    shared.end_session(id);
    let fault = res.fault.as_deref().map_or("null".to_owned(), json_str);
    shared.event(&format!(
        "{{\"type\":\"session_ended\",\"session\":{id},\"status\":\"{}\",\"reps\":{},\"fault\":{fault}{}}}",
        res.status,
        res.reps,
        db_err.map_or(String::new(), |e| format!(",\"db_error\":{}", json_str(&e)))
    ));
}

/// A JSON string literal.
pub fn json_str(s: &str) -> String {
    serde_json::Value::String(s.to_owned()).to_string()
}

/// The device's fault word, each bit by name with what to do.
pub fn device_faults(code: u16) -> Vec<serde_json::Value> {
    Faults(code)
        .infos()
        .map(|i| {
            serde_json::json!({
                "name": i.name,
                "meaning": i.meaning,
                "action": i.action,
            })
        })
        .chain((!Faults(code).unknown_bits().is_empty()).then(|| {
            serde_json::json!({
                "name": "UNKNOWN",
                "meaning": Faults(Faults(code).unknown_bits().0).describe(),
                "action": "update the host software (newer firmware?)",
            })
        }))
        .collect()
}
