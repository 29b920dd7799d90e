//! The session runner: device + controller + safety + log, in the fixed order
//! read → update → safety → write (libfranka `control_loop.cpp`, ros2_control), with every exit
//! path safe: on completion, on a trip, on a link error and on an operator stop the loop sends the
//! safe command and disables the device before it returns.
//!
//! * [`Device`] is the small hardware trait the loop needs ([`crate::device`]); [`crate::Link`]
//!   implements it, and so do [`crate::SimDevice`] (lockstep) and [`crate::RealtimeSimDevice`].
//! * The host checks every answer of the device ([`crate::answers`]): NACKs, the status bits,
//!   the carriages' order, device time and sequence gaps, every tick.
//! * [`Session::begin`] returns an [`ActiveRun`] guard: if it is dropped without
//!   [`ActiveRun::end`] (left by `?` or a panic) it runs the safe stop itself.
//! * Timing: [`Clocking::Deadline`] sleeps to absolute deadlines on the loop's [`Clock`];
//!   [`Clocking::DeviceClocked`] waits for each state (the state stream is the clock).
//! * The state-stream watchdog runs on the loop's clock; a link error, a stale link or a safety trip
//!   all end in [`Session::run`] returning a [`SessionSummary`] whose `fault` is set, with the fault
//!   latched in the [`Safety`] supervisor until [`Session::clear_and_enable`].
//! * Logging and the observer callback run after the write, outside the time-critical part.

use crate::answers::{AnswerMonitor, AnswerStats};
use crate::controller::{Controller, SpringModel};
use crate::device::{switch_bits, Device};
use crate::error::{LinarmError, Result};
use crate::exercise::{Exercise, Progress};
use crate::fault::Fault;
use crate::rt_loop::{Clock, DeviceClocked, JitterSummary, Periodic};
use crate::safety::{safe_command, Safety, SafetyCounters, SafetyOutcome, SafetyState};
use crate::session_log::{LogRecord, LogStats, SessionLog};
use crate::types::{Command, Measured, Setpoint, Telemetry};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// What paces the loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Clocking {
    /// Absolute deadlines on the loop clock, one tick per period; the newest state is read each tick.
    #[default]
    Deadline,
    /// One tick per state: the device's state stream is the clock (libfranka).
    DeviceClocked,
}

/// Session settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SessionConfig {
    /// Control period (and expected state period). Unit: \[s\].
    pub period: f64,
    /// What paces the loop.
    pub clocking: Clocking,
    /// Stop after this long even if the exercise is not over. Unit: \[s\].
    pub max_duration: Option<f64>,
    /// Set-point mode (protocol v3): every tick sends the exercise's set-point (`SETPOINT`) and the
    /// device's own 1 kHz loop renders it; `false` is the host-closed TARGETS mode (research).
    pub setpoint_mode: bool,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            period: 1e-3,
            clocking: Clocking::Deadline,
            max_duration: None,
            setpoint_mode: false,
        }
    }
}

/// One tick, as reported to the observer (after the write).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickReport {
    /// Session time. Unit: \[s\].
    pub t: f64,
    /// Loop clock time. Unit: \[ns\].
    pub now_ns: u64,
    /// The state used (absent if none arrived this tick).
    pub measured: Option<Measured>,
    /// The command sent (after safety).
    pub command: Command,
    /// The controller's view.
    pub telemetry: Telemetry,
    /// Exercise progress.
    pub progress: Progress,
    /// The exercise reference. Unit: \[m\].
    pub x_ref: f64,
    /// The fault that tripped this tick.
    pub tripped: Option<Fault>,
}

/// How a session ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SessionEnd {
    /// The exercise finished.
    Completed,
    /// `max_duration` elapsed.
    TimeLimit,
    /// The stop flag was raised (operator stop).
    Stopped,
    /// A fault tripped; it is latched.
    Faulted(Fault),
}

/// The summary of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionSummary {
    /// How it ended.
    pub end: SessionEnd,
    /// Ticks run.
    pub ticks: u64,
    /// States received.
    pub states: u64,
    /// Ticks without a new state.
    pub ticks_without_state: u64,
    /// Set-point mode: set-points written (one per tick, a new state or not).
    pub setpoints_sent: u64,
    /// Set-point mode: the longest interval between two set-point writes, measured at the
    /// writes on the loop clock. Unit: \[s\].
    pub max_setpoint_gap: f64,
    /// Session time at the end. Unit: \[s\].
    pub duration: f64,
    /// Repetitions reached.
    pub reps: u32,
    /// Loop timing.
    pub jitter: JitterSummary,
    /// Safety counters.
    pub safety: SafetyCounters,
    /// Ticks where the stiffness request was clamped.
    pub stiffness_clamped_ticks: u64,
    /// Ticks where the equilibrium was beyond reach.
    pub reach_clamped_ticks: u64,
    /// Largest |estimated force|. Unit: \[N\].
    pub max_force: f64,
    /// The log file, if any.
    pub log_path: Option<PathBuf>,
    /// Loop clock time at which the fault was detected. Unit: \[ns\].
    pub fault_at_ns: Option<u64>,
    /// What the device answered: NACKs by reason, fault reports, sequence gaps, late states and
    /// the worst state age.
    pub answers: AnswerStats,
    /// The link error behind a [`Fault::Link`] end, as the OS or the link said it.
    pub link_error: Option<String>,
}

impl SessionSummary {
    /// The fault that ended the session, if any.
    pub fn fault(&self) -> Option<Fault> {
        match self.end {
            SessionEnd::Faulted(f) => Some(f),
            _ => None,
        }
    }
}

/// The runner. Owns the device, the controller, the safety supervisor and the log.
pub struct Session<D: Device, S: SpringModel = vsm_core::QuadSpring> {
    device: D,
    controller: Controller<S>,
    safety: Safety,
    log: Option<SessionLog>,
    cfg: SessionConfig,
    stop: Arc<AtomicBool>,
    last_command: Command,
    last_state: Option<Measured>,
}

impl<D: Device, S: SpringModel> std::fmt::Debug for Session<D, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("cfg", &self.cfg)
            .field("safety", &self.safety.state())
            .finish()
    }
}

impl<D: Device, S: SpringModel> Session<D, S> {
    /// A session; `safety` starts disabled.
    pub fn new(
        device: D,
        controller: Controller<S>,
        safety: Safety,
        cfg: SessionConfig,
    ) -> Result<Self> {
        if !(cfg.period.is_finite() && cfg.period > 0.0) {
            return Err(LinarmError::ExerciseParameter {
                name: "period",
                value: cfg.period,
            });
        }
        Ok(Self {
            device,
            controller,
            safety,
            log: None,
            cfg,
            stop: Arc::new(AtomicBool::new(false)),
            last_command: Command::default(),
            last_state: None,
        })
    }
    /// Log every tick to `log`.
    pub fn with_log(mut self, log: SessionLog) -> Self {
        self.log = Some(log);
        self
    }
    /// The device.
    pub fn device(&self) -> &D {
        &self.device
    }
    /// The device, mutably.
    pub fn device_mut(&mut self) -> &mut D {
        &mut self.device
    }
    /// The device back (the session ends; a run guard cannot outlive it).
    pub fn into_device(self) -> D {
        self.device
    }
    /// The controller.
    pub fn controller(&self) -> &Controller<S> {
        &self.controller
    }
    /// The safety supervisor.
    pub fn safety(&self) -> &Safety {
        &self.safety
    }
    /// The newest state seen.
    pub fn last_state(&self) -> Option<Measured> {
        self.last_state
    }
    /// A flag that stops [`Session::run`] safely at the next tick when set (e.g. from Ctrl-C), and
    /// [`Session::home`] with [`LinarmError::Stopped`].
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }
    /// Use `flag` as the stop flag (one flag shared by several sessions, or set by a signal
    /// handler that exists before the session does).
    pub fn with_stop_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.stop = flag;
        self
    }
    /// Finish the log (end line, fsync) and return its statistics.
    pub fn finish_log(&mut self) -> Result<Option<LogStats>> {
        match self.log.take() {
            Some(log) => log.finish().map(Some),
            None => Ok(None),
        }
    }

    /// The operator's explicit re-enable after a fault: clears the latch and enables the device.
    /// Returns the fault that was cleared.
    pub fn clear_and_enable(&mut self) -> Result<Option<Fault>> {
        let cleared = self.safety.clear_and_enable();
        if let Some(log) = self.log.as_mut() {
            log.note(format!(
                "re-enable cleared={}",
                cleared.map_or("none", |f| f.name())
            ));
        }
        self.controller.reset();
        self.device.enable()?;
        Ok(cleared)
    }

    /// Wait for a state, feeding the watchdog with heartbeats; returns the newest state.
    /// Runs `period` ticks on `clock` for at most `timeout` \[s\].
    pub fn wait_state<C: Clock>(&mut self, clock: &mut C, timeout: f64) -> Result<Measured> {
        let mut sched = Periodic::new(self.cfg.period)?;
        let n = (timeout / self.cfg.period).ceil().max(1.0) as u64;
        for _ in 0..n {
            let tick = sched.wait(clock);
            if let Some(m) = self.device.poll_state(Duration::from_nanos(tick.woke_ns))? {
                self.last_state = Some(m);
                return Ok(m);
            }
            self.device.heartbeat()?;
        }
        Err(LinarmError::HandshakeTimeout { waited_s: timeout })
    }

    /// After a link loss: step the device's reconnect (re-resolving the port path, backing off,
    /// handshaking) every period on `clock` for at most `timeout` \[s\]. The device stays disabled and
    /// a latched fault stays latched: re-enabling is [`Session::clear_and_enable`], the operator's call.
    pub fn reconnect<C: Clock>(&mut self, clock: &mut C, timeout: f64) -> Result<()> {
        let mut sched = Periodic::new(self.cfg.period)?;
        let n = (timeout / self.cfg.period).ceil().max(1.0) as u64;
        for _ in 0..n {
            let tick = sched.wait(clock);
            match self.device.reconnect(Duration::from_nanos(tick.woke_ns)) {
                Ok(true) => return Ok(()),
                Ok(false) => {}
                Err(LinarmError::Open { .. }) | Err(LinarmError::Disconnected { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Err(LinarmError::HandshakeTimeout { waited_s: timeout })
    }

    /// Home the device: send the home command and tick until it reports homed, for at most
    /// `timeout` \[s\] on `clock`. Returns the state once homed.
    pub fn home<C: Clock>(&mut self, clock: &mut C, timeout: f64) -> Result<Measured> {
        let r = self.home_inner(clock, timeout);
        if r.is_err() {
            // Whatever went wrong, leave the motors off (errors ignored: the link may be down).
            let _ = self.device.disable();
        }
        r
    }

    fn home_inner<C: Clock>(&mut self, clock: &mut C, timeout: f64) -> Result<Measured> {
        let mut sched = Periodic::new(self.cfg.period)?;
        self.device.home()?;
        let n = (timeout / self.cfg.period).ceil().max(1.0) as u64;
        for _ in 0..n {
            let tick = sched.wait(clock);
            if self.stop.load(Ordering::Relaxed) {
                return Err(LinarmError::Stopped { during: "homing" });
            }
            if let Some(m) = self.device.poll_state(Duration::from_nanos(tick.woke_ns))? {
                self.last_state = Some(m);
                if m.status.fault || m.status.estop {
                    return Err(LinarmError::SafetyTrip {
                        fault: if m.status.estop {
                            Fault::EStop
                        } else {
                            Fault::DeviceFault {
                                code: m.status.fault_code,
                            }
                        },
                    });
                }
                if m.status.homed {
                    return Ok(m);
                }
            }
            self.device.heartbeat()?;
        }
        Err(LinarmError::HomingTimeout { waited_s: timeout })
    }

    /// The safe stop every exit path takes: safe command, disable (errors ignored: the link may be
    /// down, and the device's own watchdog then stops it), log the fault and fsync.
    fn safe_stop(&mut self, t: f64, fault: Option<Fault>) {
        let safe = safe_command(self.last_state.as_ref(), &self.last_command);
        let _ = self.device.send_command(&safe);
        let _ = self.device.disable();
        self.last_command = safe;
        match fault {
            Some(f) => self.safety.trip(f),
            None => self.safety.disable(),
        }
        self.controller.reset();
        if let Some(log) = self.log.as_mut() {
            match fault {
                Some(f) => log.fault(t, f),
                None => {
                    let why = if self.stop.load(Ordering::Relaxed) {
                        "operator stop"
                    } else {
                        "end of run"
                    };
                    log.note(format!(
                        "safe stop ({why}) at t={t}: hold x1={} x2={}, disable sent",
                        safe.x1, safe.x2
                    ));
                    log.sync();
                }
            }
        }
    }

    /// Latch the device's e-stop and the session's safety stage ([`Fault::EStop`]). Leaving it
    /// takes [`Session::clear_estop`] (the device's challenge) and then
    /// [`Session::clear_and_enable`]: two deliberate operator actions.
    pub fn estop(&mut self) -> Result<()> {
        self.safety.trip(Fault::EStop);
        if let Some(log) = self.log.as_mut() {
            log.note("e-stop commanded by the operator".to_owned());
            log.sync();
        }
        self.device.estop().map(|_| ())
    }

    /// The operator's deliberate action to leave a latched e-stop: answers the device's current
    /// challenge (never by ENABLE or HOME). The device stays disabled; re-enabling is
    /// [`Session::clear_and_enable`].
    pub fn clear_estop(&mut self) -> Result<()> {
        if let Some(log) = self.log.as_mut() {
            log.note("e-stop clear requested by the operator".to_owned());
        }
        self.device.clear_estop().map(|_| ())
    }

    /// Start a run: enable the safety stage and the device (refused while a fault is latched:
    /// call [`Session::clear_and_enable`]). Drive the returned guard with [`ActiveRun::wait`] and
    /// [`ActiveRun::tick`] and close it with [`ActiveRun::end`]; [`Session::run`] does all three.
    /// A guard dropped without `end` (an early return, a panic) runs the safe stop itself.
    pub fn begin<C: Clock>(&mut self, clock: &mut C) -> Result<ActiveRun<'_, D, S>> {
        if let Err(fault) = self.safety.enable() {
            return Err(LinarmError::FaultLatched { fault });
        }
        self.controller.reset();
        let mut monitor = AnswerMonitor::new();
        // Answers from before the run (homing) are not this run's.
        self.device.drain_events(&mut |_| {});
        match self.device.enable() {
            Ok(seq) => monitor.on_enable_sent(seq),
            Err(e) => {
                self.safe_stop(0.0, Some(Fault::Link));
                return Err(e);
            }
        }
        let period = self.cfg.period;
        let now = clock.now_ns();
        let run = Run {
            sched: Periodic::new(period)?,
            devclk: DeviceClocked::new(period)?,
            summary: SessionSummary {
                end: SessionEnd::Completed,
                ticks: 0,
                states: 0,
                ticks_without_state: 0,
                setpoints_sent: 0,
                max_setpoint_gap: 0.0,
                duration: 0.0,
                reps: 0,
                jitter: JitterSummary::default(),
                safety: SafetyCounters::default(),
                stiffness_clamped_ticks: 0,
                reach_clamped_ticks: 0,
                max_force: 0.0,
                log_path: self.log.as_ref().map(|l| l.path().to_path_buf()),
                fault_at_ns: None,
                answers: AnswerStats::default(),
                link_error: None,
            },
            monitor,
            last_state_ns: now,
            last_update_ns: None,
            t: 0.0,
            first: true,
            last_setpoint_ns: None,
            max_setpoint_gap: 0.0,
        };
        Ok(ActiveRun {
            session: self,
            run,
            ended: false,
        })
    }

    /// Run `exercise` until it ends, a fault trips, the time limit passes, or the stop flag is set.
    /// Enables the safety stage and the device first (refused while a fault is latched: call
    /// [`Session::clear_and_enable`]). `observer` sees every tick after the write, with the device.
    /// Every exit is a safe stop.
    pub fn run<C: Clock, E: Exercise>(
        &mut self,
        exercise: &mut E,
        clock: &mut C,
        mut observer: impl FnMut(&TickReport, &D),
    ) -> Result<SessionSummary> {
        let mut run = self.begin(clock)?;
        let end = loop {
            let (now, dt) = match run.wait(clock) {
                Ok(x) => x,
                Err(end) => break end,
            };
            let setpoint =
                |t: f64, m: &Measured| exercise.setpoint(t, m).map(|sp| (sp, exercise.progress()));
            if let Some(end) = run.tick(clock, now, dt, setpoint, &mut observer) {
                break end;
            }
        };
        Ok(run.end(end, clock))
    }
}

/// The bookkeeping of a run between [`Session::begin`] and [`ActiveRun::end`].
#[derive(Debug)]
struct Run {
    sched: Periodic,
    devclk: DeviceClocked,
    summary: SessionSummary,
    monitor: AnswerMonitor,
    last_state_ns: u64,
    last_update_ns: Option<u64>,
    t: f64,
    first: bool,
    /// Set-point mode: when the previous set-point was sent, and the longest gap so far.
    last_setpoint_ns: Option<u64>,
    max_setpoint_gap: f64,
}

/// A running session (from [`Session::begin`]): drive it with [`ActiveRun::wait`] and
/// [`ActiveRun::tick`], close it with [`ActiveRun::end`]. Dropped without `end` — left by `?` or a
/// panic — it runs the safe stop (safe command, disable, [`Fault::Aborted`] latched and logged),
/// like libfranka's active-control guard.
pub struct ActiveRun<'s, D: Device, S: SpringModel> {
    session: &'s mut Session<D, S>,
    run: Run,
    ended: bool,
}

impl<D: Device, S: SpringModel> std::fmt::Debug for ActiveRun<'_, D, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ActiveRun")
            .field("t", &self.run.t)
            .field("summary", &self.run.summary)
            .finish_non_exhaustive()
    }
}

impl<D: Device, S: SpringModel> Drop for ActiveRun<'_, D, S> {
    fn drop(&mut self) {
        if !self.ended {
            self.ended = true;
            self.session.safe_stop(self.run.t, Some(Fault::Aborted));
        }
    }
}

impl<D: Device, S: SpringModel> ActiveRun<'_, D, S> {
    /// Session time so far. Unit: \[s\].
    pub fn t(&self) -> f64 {
        self.run.t
    }
    /// The summary so far.
    pub fn summary(&self) -> &SessionSummary {
        &self.run.summary
    }
    /// The session.
    pub fn session(&self) -> &Session<D, S> {
        self.session
    }

    /// Wait for the next tick (a deadline, or the next state when device-clocked). Returns the
    /// loop clock time and the time since the previous tick \[s\], or the end if the wait failed.
    pub fn wait<C: Clock>(&mut self, clock: &mut C) -> std::result::Result<(u64, f64), SessionEnd> {
        let s = &mut *self.session;
        let period = s.cfg.period;
        let dt = match s.cfg.clocking {
            Clocking::Deadline => self.run.sched.wait(clock).dt(),
            Clocking::DeviceClocked => {
                let timeout = s.safety.limits().state_timeout.unwrap_or(1.0);
                let wait = Duration::from_secs_f64(timeout.min(1.0).max(period));
                if let Err(e) = s.device.wait_readable(wait) {
                    self.run.summary.link_error = Some(e.to_string());
                    return Err(SessionEnd::Faulted(Fault::Link));
                }
                period
            }
        };
        Ok((clock.now_ns(), dt))
    }

    /// One tick at loop time `now` \[ns\]: read (and check every answer) → setpoint → update →
    /// safety → write, then log and observe. `setpoint` gives the exercise's setpoint at session
    /// time t \[s\] for the state (and the progress to report), or `None` when the exercise is over.
    /// The controller and the rate limit get the real time elapsed since the previous update
    /// (whatever `_dt_clock` says: a long tick after a stall is not a licence for a long step).
    /// `clock` times the set-point writes (set-point mode).
    ///
    /// In set-point mode the host streams on its own schedule: a tick without a new state still
    /// sends the exercise's set-point (for the newest state it has), so a stalled state stream does
    /// not starve the device of set-points; only the checks of a new state wait for one.
    /// Returns the end, if this tick ended the run.
    pub fn tick<C: Clock>(
        &mut self,
        clock: &mut C,
        now: u64,
        _dt_clock: f64,
        setpoint: impl FnOnce(f64, &Measured) -> Option<(Setpoint, Progress)>,
        mut observer: impl FnMut(&TickReport, &D),
    ) -> Option<SessionEnd> {
        let s = &mut *self.session;
        let run = &mut self.run;
        run.summary.ticks += 1;
        if s.stop.load(Ordering::Relaxed) {
            return Some(SessionEnd::Stopped);
        }
        // ---- read ----
        let polled = s.device.poll_state(Duration::from_nanos(now));
        // Every answer the device gave, before the state it precedes.
        let limits = *s.safety.limits();
        let mut answer_fault = None;
        let monitor = &mut run.monitor;
        s.device.drain_events(&mut |e| {
            if let Err(f) = monitor.on_event(e, &limits) {
                answer_fault.get_or_insert(f);
            }
        });
        let age = now.saturating_sub(run.last_state_ns) as f64 * 1e-9;
        let (m, fresh) = match polled {
            Ok(Some(m)) => (m, true),
            Ok(None) => {
                let device_clocked = s.cfg.clocking == Clocking::DeviceClocked;
                if device_clocked {
                    // Woken by part of a frame: not a tick (the state stream is the clock).
                    run.summary.ticks -= 1;
                } else {
                    run.summary.ticks_without_state += 1;
                }
                run.monitor.on_no_state(age);
                run.summary.answers = run.monitor.stats();
                if let Some(f) = answer_fault {
                    return Some(SessionEnd::Faulted(f));
                }
                if let Some(f) = s.safety.watch_state_age(age) {
                    return Some(SessionEnd::Faulted(f));
                }
                if device_clocked {
                    return None;
                }
                match (s.cfg.setpoint_mode, s.last_state) {
                    // Set-point mode: stream anyway, for the newest state there is.
                    (true, Some(m)) => (m, false),
                    _ => {
                        if let Some(log) = s.log.as_mut() {
                            log.record(&LogRecord {
                                t: run.t,
                                target1: s.last_command.x1,
                                target2: s.last_command.x2,
                                enable: s.last_command.enable,
                                flags: 1 << 4,
                                ..LogRecord::default()
                            });
                        }
                        return None;
                    }
                }
            }
            Err(e) => {
                run.summary.link_error = Some(e.to_string());
                return Some(SessionEnd::Faulted(Fault::Link));
            }
        };
        if fresh {
            run.summary.states += 1;
            let state_period = s.device.state_period().as_secs_f64();
            let checked = run.monitor.on_state(&m, now, age, state_period, &limits);
            run.summary.answers = run.monitor.stats();
            run.last_state_ns = now;
            s.last_state = Some(m);
            if let Some(f) = answer_fault.or(checked.err()) {
                return Some(SessionEnd::Faulted(f));
            }
        }
        // The real time since the previous update (device time when device-clocked).
        let dt = match s.cfg.clocking {
            Clocking::Deadline => match run.last_update_ns {
                Some(prev) => now.saturating_sub(prev) as f64 * 1e-9,
                None => s.cfg.period,
            },
            Clocking::DeviceClocked => run.devclk.on_state(m.t, now),
        };
        run.last_update_ns = Some(now);
        if run.first {
            run.first = false;
        } else {
            run.t += dt;
        }
        let t = run.t;
        // ---- exercise + update ----
        let Some((sp, progress)) = setpoint(t, &m) else {
            return Some(SessionEnd::Completed);
        };
        let (tel, out, written) = if s.cfg.setpoint_mode {
            // ---- set-point mode: the device renders; the host checks and streams ----
            let lr = s.device.loop_report().unwrap_or_default();
            let tel = Telemetry {
                mode: sp.mode,
                force: lr.force,
                position: m.x_m,
                d_q: m.d_q(),
                l_q: m.l_q(),
                k_requested: sp.k_d,
                k_d: lr.k_rendered,
                x_d: sp.x_ref,
                x_e: m.x_e(),
                ..Telemetry::default()
            };
            let hold = Command {
                enable: true,
                ..Command::hold(&m)
            };
            let mut out = SafetyOutcome {
                command: hold,
                tripped: None,
                position_clamped: false,
                rate_limited: false,
            };
            let check = if !fresh {
                // Checked when it arrived.
                Ok(())
            } else if lr.setpoint_stale {
                // The gap that is ending now counts too (the stall this tick wakes from).
                let current = run
                    .last_setpoint_ns
                    .map_or(0.0, |prev| now.saturating_sub(prev) as f64 * 1e-9);
                Err(Fault::SetpointTimeout {
                    gap: run.max_setpoint_gap.max(current),
                })
            } else {
                s.safety.check_state(&m, &tel, true)
            };
            if let Err(f) = check {
                s.safety.trip(f);
                out.tripped = Some(f);
                out.command = Command::hold(&m);
            }
            let cfg = *s.controller.config();
            let written = match setpoint_cmd(&sp, cfg.admittance_tau, cfg.min_damping) {
                Some(cmd) if out.tripped.is_none() => {
                    let sent = s.device.send_setpoint(&cmd);
                    // The gap the device sees: timed at the write, not at the tick's start.
                    let at = clock.now_ns().max(now);
                    if let Some(prev) = run.last_setpoint_ns {
                        let gap = at.saturating_sub(prev) as f64 * 1e-9;
                        run.max_setpoint_gap = run.max_setpoint_gap.max(gap);
                    }
                    run.last_setpoint_ns = Some(at);
                    run.summary.setpoints_sent += 1;
                    run.summary.max_setpoint_gap = run.max_setpoint_gap;
                    sent
                }
                Some(_) => Ok(0),
                None => {
                    let f = Fault::NonFinite {
                        quantity: crate::fault::Quantity::Target1,
                    };
                    s.safety.trip(f);
                    out.tripped = Some(f);
                    Ok(0)
                }
            };
            (tel, out, written)
        } else {
            s.controller.set_setpoint(sp);
            let proposed = s.controller.update(&m, dt);
            let tel = *s.controller.telemetry();
            // ---- safety ----
            let out = s.safety.step(&m, &tel, &proposed, dt);
            // ---- write ----
            let written = s.device.send_command(&out.command);
            if let Ok(seq) = written {
                run.monitor.on_targets_sent(seq);
            }
            (tel, out, written)
        };
        s.last_command = out.command;
        // ---- outside the time-critical part ----
        let summary = &mut run.summary;
        summary.reps = summary.reps.max(progress.rep);
        summary.max_force = summary.max_force.max(tel.force.abs());
        summary.stiffness_clamped_ticks += u64::from(tel.stiffness_clamped);
        summary.reach_clamped_ticks += u64::from(tel.reach_clamped);
        let fault_code = out.tripped.or(s.safety.latched()).map_or(0, |f| f.code());
        if let Some(log) = s.log.as_mut() {
            let flags = u8::from(tel.stiffness_clamped)
                | (u8::from(tel.reach_clamped) << 1)
                | (u8::from(out.position_clamped) << 2)
                | (u8::from(out.rate_limited) << 3)
                | (u8::from(!fresh) << 4);
            log.record(&LogRecord {
                t,
                x1: m.x1,
                x2: m.x2,
                x_m: m.x_m,
                target1: out.command.x1,
                target2: out.command.x2,
                enable: out.command.enable,
                force: tel.force,
                velocity: tel.velocity,
                k_d: tel.k_d,
                k_q: tel.k_q,
                k_c: tel.k_c,
                x_ref: sp.x_ref,
                mode: tel.mode.code(),
                rep: progress.rep,
                fault: fault_code,
                flags,
                switches: switch_bits(&m),
            });
        }
        let report = TickReport {
            t,
            now_ns: now,
            measured: fresh.then_some(m),
            command: out.command,
            telemetry: tel,
            progress,
            x_ref: sp.x_ref,
            tripped: out.tripped,
        };
        observer(&report, &s.device);
        if let Some(f) = out.tripped {
            return Some(SessionEnd::Faulted(f));
        }
        if let Err(e) = written {
            summary.link_error = Some(e.to_string());
            return Some(SessionEnd::Faulted(Fault::Link));
        }
        if let SafetyState::Faulted(f) = s.safety.state() {
            return Some(SessionEnd::Faulted(f));
        }
        if s.cfg.max_duration.is_some_and(|d| t >= d) {
            return Some(SessionEnd::TimeLimit);
        }
        None
    }

    /// Close the run: the safe stop (safe command, disable, fault latched and logged), then the
    /// summary.
    pub fn end<C: Clock>(mut self, end: SessionEnd, clock: &mut C) -> SessionSummary {
        self.ended = true;
        let fault = match end {
            SessionEnd::Faulted(f) => Some(f),
            _ => None,
        };
        self.session.safe_stop(self.run.t, fault);
        let cfg = self.session.cfg;
        let counters = self.session.safety.counters();
        let run = &mut self.run;
        let mut summary = run.summary.clone();
        if fault.is_some() {
            summary.fault_at_ns = Some(clock.now_ns());
        }
        summary.end = end;
        summary.duration = run.t;
        summary.jitter = match cfg.clocking {
            Clocking::Deadline => run.sched.stats().summary(),
            Clocking::DeviceClocked => run.devclk.stats().summary(),
        };
        summary.safety = counters;
        summary.answers = run.monitor.stats();
        summary
    }
}

/// The wire set-point for an exercise set-point (protocol v3): positions clamped to the rail,
/// k_d to what the wire carries; `None` if a value is not finite.
fn setpoint_cmd(
    sp: &Setpoint,
    admittance_tau: f64,
    min_damping: f64,
) -> Option<crate::protocol::SetpointCmd> {
    let rail = |x: f64| x.clamp(0.0, crate::RAIL_LENGTH_M);
    crate::protocol::SetpointCmd::from_si(
        sp.mode.code(),
        rail(sp.x_ref),
        rail(sp.x_anchor),
        sp.k_d.clamp(0.0, 6553.0),
        sp.corridor.abs().min(0.065),
        admittance_tau.clamp(0.0, 6.5),
        min_damping.clamp(0.1, 6553.0),
    )
    .ok()
}
