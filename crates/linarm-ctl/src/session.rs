//! The session runner: device + controller + safety + log, in the fixed order
//! read → update → safety → write (libfranka `control_loop.cpp`, ros2_control), with every exit
//! path safe: on completion, on a trip, on a link error and on an operator stop the loop sends the
//! safe command and disables the device before it returns.
//!
//! * [`Device`] is the small hardware trait the loop needs; [`Link`] implements it (a real or a
//!   real-time simulated device over a serial port), and so does [`SimDevice`], the lockstep pair of
//!   a [`Simulator`] and a [`Link`] over a real pty, which advances the simulator to the loop's clock
//!   before each read (deterministic tests, and the CLI's embedded simulator).
//! * Timing: [`Clocking::Deadline`] sleeps to absolute deadlines on the loop's [`Clock`];
//!   [`Clocking::DeviceClocked`] waits for each state (the state stream is the clock).
//! * The state-stream watchdog runs on the loop's clock; a link error, a stale link or a safety trip
//!   all end in [`Session::run`] returning a [`SessionSummary`] whose `fault` is set, with the fault
//!   latched in the [`Safety`] supervisor until [`Session::clear_and_enable`].
//! * Logging and the observer callback run after the write, outside the time-critical part.

use crate::controller::{
    Command, Controller, DeviceStatus, Measured, Setpoint, SpringModel, Telemetry, SWITCH_COUNT,
};
use crate::error::{LinarmError, Result};
use crate::exercise::{bilateral_setpoints, Coupling, Exercise, Progress};
use crate::link::{Link, LinkConfig};
use crate::protocol::{DeviceState, MotorTargets, Status, Switches};
use crate::rt_loop::{Clock, DeviceClocked, JitterSummary, Periodic, SimClock};
use crate::safety::{safe_command, Fault, Safety, SafetyCounters, SafetyState};
use crate::session_log::{LogRecord, LogStats, SessionLog};
use crate::sim::{SimConfig, Simulator};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The device as the loop sees it. All positions SI; the implementation owns the wire units.
pub trait Device {
    /// Read what arrived (never blocks) and return the newest state not returned before, if any.
    /// `now` is the loop clock's time. `Err` = the link is down (treated as a disconnect).
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>>;
    /// Send motor targets (also feeds the device's command watchdog).
    fn send_command(&mut self, cmd: &Command) -> Result<()>;
    /// Ask the device to enable its motors (the operator's explicit enable).
    fn enable(&mut self) -> Result<()>;
    /// Disable the motors.
    fn disable(&mut self) -> Result<()>;
    /// Start the device's homing sequence.
    fn home(&mut self) -> Result<()>;
    /// Feed the device watchdog without moving.
    fn heartbeat(&mut self) -> Result<()> {
        Ok(())
    }
    /// Block until bytes are readable or `timeout` passes (device-clocked mode). Default: return.
    fn wait_readable(&mut self, _timeout: Duration) -> Result<bool> {
        Ok(true)
    }
    /// One reconnect step after a disconnect; `Ok(true)` once usable again (handshaken).
    fn reconnect(&mut self, _now: Duration) -> Result<bool> {
        Ok(true)
    }
}

/// The protocol's state, in SI: positions from the encoders, switches and status decoded.
pub fn measured_from_state(s: &DeviceState) -> Measured {
    let bits = [
        Switches::V1_HOME,
        Switches::V2_HOME,
        Switches::HANDLE_MIN,
        Switches::HANDLE_MAX,
        Switches::HANDLE_INDEX,
        Switches::SPRING_END,
    ];
    let mut switches = [false; SWITCH_COUNT];
    for (out, bit) in switches.iter_mut().zip(bits) {
        *out = s.switches.contains(bit);
    }
    Measured {
        t: s.device_time_s(),
        x1: s.x1_m(),
        x2: s.x2_m(),
        x_m: s.handle_m(),
        switches,
        status: DeviceStatus {
            homed: s.status.contains(Status::HOMED),
            enabled: s.status.contains(Status::ENABLED),
            fault: s.status.contains(Status::FAULTED),
            estop: s.status.contains(Status::ESTOP),
            fault_code: s.faults.0,
        },
    }
}

fn switch_bits(m: &Measured) -> u8 {
    m.switches
        .iter()
        .enumerate()
        .fold(0u8, |acc, (i, &on)| if on { acc | (1 << i) } else { acc })
}

impl Device for Link {
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>> {
        match self.latest_state(now) {
            Ok(s) => Ok(s.map(|s| measured_from_state(&s))),
            // Staleness is the loop's own watchdog's business (on the loop clock).
            Err(LinarmError::Stale { .. }) => {
                Ok(self.take_state().map(|s| measured_from_state(&s)))
            }
            Err(e) => Err(e),
        }
    }
    fn send_command(&mut self, cmd: &Command) -> Result<()> {
        let t = MotorTargets::from_m(cmd.x1, cmd.x2)?;
        self.send_targets(t).map(|_| ())
    }
    fn enable(&mut self) -> Result<()> {
        Link::enable(self).map(|_| ())
    }
    fn disable(&mut self) -> Result<()> {
        Link::disable(self).map(|_| ())
    }
    fn home(&mut self) -> Result<()> {
        Link::home(self).map(|_| ())
    }
    fn heartbeat(&mut self) -> Result<()> {
        Link::heartbeat(self).map(|_| ())
    }
    fn wait_readable(&mut self, timeout: Duration) -> Result<bool> {
        Link::wait_readable(self, timeout)
    }
    fn reconnect(&mut self, now: Duration) -> Result<bool> {
        Link::reconnect(self, now)?;
        Ok(self.is_handshaken())
    }
}

/// A [`Simulator`] and a [`Link`] over its pty, stepped in lockstep with the loop's clock: each
/// [`Device::poll_state`] first advances the simulator to `now`. Deterministic; no wall clock.
pub struct SimDevice {
    sim: Simulator,
    link: Link,
    max_step: Duration,
    clock: Option<SimClock>,
}

impl std::fmt::Debug for SimDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimDevice")
            .field("sim", &self.sim)
            .field("link", &self.link)
            .finish()
    }
}

impl SimDevice {
    /// Start a simulator with `sim_cfg`, open a link on its port (`link_cfg` gets the port path), and
    /// handshake in lockstep. The simulator's time starts at 0, like a fresh [`crate::SimClock`]; the
    /// handshake advances it (by a few ms): advance the loop's clock to [`SimDevice::now`] before running.
    pub fn new(sim_cfg: SimConfig, link_cfg: impl FnOnce(PathBuf) -> LinkConfig) -> Result<Self> {
        let sim = Simulator::new(sim_cfg)?;
        let cfg = link_cfg(sim.port_path().to_path_buf());
        let link = Link::connect(cfg, sim.now())?;
        let mut dev = Self {
            sim,
            link,
            max_step: Duration::from_micros(500),
            clock: None,
        };
        dev.handshake(Duration::from_millis(200))?;
        Ok(dev)
    }
    /// The default simulator and link (1 Mbaud, 1 kHz states).
    pub fn linarm_prototype() -> Result<Self> {
        Self::new(SimConfig::default(), LinkConfig::new)
    }
    fn handshake(&mut self, timeout: Duration) -> Result<()> {
        let end = self.sim.now() + timeout;
        while self.sim.now() < end {
            let t = self.sim.now() + Duration::from_millis(1);
            self.sim.run_until(t, self.max_step)?;
            let _ = self.link.poll(t);
            if self.link.is_handshaken() {
                return Ok(());
            }
            if !self.link.is_handshaken()
                && self.link.phase() != crate::link::LinkPhase::Handshaking
            {
                let _ = self.link.reconnect(t);
            }
        }
        Err(LinarmError::HandshakeTimeout {
            waited_s: timeout.as_secs_f64(),
        })
    }
    /// Device-clocked lockstep: let [`Device::wait_readable`] advance `clock` (and the simulator)
    /// in 100 µs steps until a state arrives, as time passes for a host blocked on a read.
    pub fn attach_clock(&mut self, clock: SimClock) {
        clock.advance_to(u64::try_from(self.sim.now().as_nanos()).unwrap_or(u64::MAX));
        self.clock = Some(clock);
    }
    /// The simulator's time.
    pub fn now(&self) -> Duration {
        self.sim.now()
    }
    /// The simulator.
    pub fn sim(&self) -> &Simulator {
        &self.sim
    }
    /// The simulator, mutably (fault injection, patient model).
    pub fn sim_mut(&mut self) -> &mut Simulator {
        &mut self.sim
    }
    /// The link.
    pub fn link(&self) -> &Link {
        &self.link
    }
    /// The link, mutably.
    pub fn link_mut(&mut self) -> &mut Link {
        &mut self.link
    }
    /// Advance the simulator to `now` without reading.
    pub fn advance(&mut self, now: Duration) -> Result<()> {
        self.sim.run_until(now, self.max_step)
    }
}

impl Device for SimDevice {
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>> {
        self.sim.run_until(now, self.max_step)?;
        self.link.poll_state(now)
    }
    fn send_command(&mut self, cmd: &Command) -> Result<()> {
        self.link.send_command(cmd)
    }
    fn enable(&mut self) -> Result<()> {
        Device::enable(&mut self.link)
    }
    fn disable(&mut self) -> Result<()> {
        Device::disable(&mut self.link)
    }
    fn home(&mut self) -> Result<()> {
        Device::home(&mut self.link)
    }
    fn heartbeat(&mut self) -> Result<()> {
        Device::heartbeat(&mut self.link)
    }
    fn wait_readable(&mut self, timeout: Duration) -> Result<bool> {
        let Some(clock) = self.clock.clone() else {
            return Ok(true);
        };
        let end = clock
            .get()
            .saturating_add(u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX));
        loop {
            clock.advance(100_000);
            let now = Duration::from_nanos(clock.get());
            self.sim.run_until(now, self.max_step)?;
            match self.link.poll(now) {
                Ok(n) if n > 0 => return Ok(true),
                Ok(_) | Err(LinarmError::Stale { .. }) => {}
                Err(e) => return Err(e),
            }
            if clock.get() >= end {
                return Ok(false);
            }
        }
    }
    fn reconnect(&mut self, now: Duration) -> Result<bool> {
        self.sim.run_until(now, self.max_step)?;
        let _ = self.link.poll(now);
        if self.link.is_handshaken() && self.link.is_connected() {
            return Ok(true);
        }
        match self.link.reconnect(now) {
            Ok(_) => Ok(self.link.is_handshaken()),
            Err(LinarmError::Open { .. }) | Err(LinarmError::Disconnected { .. }) => Ok(false),
            Err(e) => Err(e),
        }
    }
}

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
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            period: 1e-3,
            clocking: Clocking::Deadline,
            max_duration: None,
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

    /// Start a run: enable the safety stage and the device (refused while a fault is latched:
    /// call [`Session::clear_and_enable`]). Drive it with [`Session::tick`] and close it with
    /// [`Session::end`]; [`Session::run`] does all three.
    pub fn begin<C: Clock>(&mut self, clock: &mut C) -> Result<Run> {
        if let Err(fault) = self.safety.enable() {
            return Err(LinarmError::FaultLatched { fault });
        }
        self.controller.reset();
        if let Err(e) = self.device.enable() {
            self.safe_stop(0.0, Some(Fault::Link));
            return Err(e);
        }
        let period = self.cfg.period;
        Ok(Run {
            sched: Periodic::new(period)?,
            devclk: DeviceClocked::new(period)?,
            summary: SessionSummary {
                end: SessionEnd::Completed,
                ticks: 0,
                states: 0,
                ticks_without_state: 0,
                duration: 0.0,
                reps: 0,
                jitter: JitterSummary::default(),
                safety: SafetyCounters::default(),
                stiffness_clamped_ticks: 0,
                reach_clamped_ticks: 0,
                max_force: 0.0,
                log_path: self.log.as_ref().map(|l| l.path().to_path_buf()),
                fault_at_ns: None,
            },
            last_state_ns: clock.now_ns(),
            t: 0.0,
            first: true,
        })
    }

    /// Wait for the next tick of `run` (a deadline, or the next state when device-clocked).
    /// Returns the loop clock time and the tick's dt \[s\], or the end if the wait failed.
    pub fn wait<C: Clock>(
        &mut self,
        run: &mut Run,
        clock: &mut C,
    ) -> std::result::Result<(u64, f64), SessionEnd> {
        let period = self.cfg.period;
        let dt = match self.cfg.clocking {
            Clocking::Deadline => run.sched.wait(clock).dt(),
            Clocking::DeviceClocked => {
                let timeout = self.safety.limits().state_timeout.unwrap_or(1.0);
                let wait = Duration::from_secs_f64(timeout.min(1.0).max(period));
                if self.device.wait_readable(wait).is_err() {
                    return Err(SessionEnd::Faulted(Fault::Link));
                }
                period
            }
        };
        Ok((clock.now_ns(), dt))
    }

    /// One tick at loop time `now` \[ns\]: read → setpoint → update → safety → write, then log and
    /// observe. `setpoint` gives the exercise's setpoint at session time t \[s\] for the state (and
    /// the progress to report), or `None` when the exercise is over. Returns the end, if this tick
    /// ended the run.
    pub fn tick(
        &mut self,
        run: &mut Run,
        now: u64,
        dt_clock: f64,
        setpoint: impl FnOnce(f64, &Measured) -> Option<(Setpoint, Progress)>,
        mut observer: impl FnMut(&TickReport, &D),
    ) -> Option<SessionEnd> {
        let summary = &mut run.summary;
        summary.ticks += 1;
        if self.stop.load(Ordering::Relaxed) {
            return Some(SessionEnd::Stopped);
        }
        // ---- read ----
        let m = match self.device.poll_state(Duration::from_nanos(now)) {
            Ok(Some(m)) => m,
            Ok(None) => {
                let device_clocked = self.cfg.clocking == Clocking::DeviceClocked;
                if device_clocked {
                    // Woken by part of a frame: not a tick (the state stream is the clock).
                    summary.ticks -= 1;
                } else {
                    summary.ticks_without_state += 1;
                }
                let age = now.saturating_sub(run.last_state_ns) as f64 * 1e-9;
                if let Some(f) = self.safety.watch_state_age(age) {
                    return Some(SessionEnd::Faulted(f));
                }
                if device_clocked {
                    return None;
                }
                if let Some(log) = self.log.as_mut() {
                    log.record(&LogRecord {
                        t: run.t,
                        target1: self.last_command.x1,
                        target2: self.last_command.x2,
                        enable: self.last_command.enable,
                        flags: 1 << 4,
                        ..LogRecord::default()
                    });
                }
                return None;
            }
            Err(_) => return Some(SessionEnd::Faulted(Fault::Link)),
        };
        summary.states += 1;
        run.last_state_ns = now;
        let dt = match self.cfg.clocking {
            Clocking::Deadline => dt_clock,
            Clocking::DeviceClocked => run.devclk.on_state(m.t, now),
        };
        if run.first {
            run.first = false;
        } else {
            run.t += dt;
        }
        let t = run.t;
        self.last_state = Some(m);
        // ---- exercise + update ----
        let Some((sp, progress)) = setpoint(t, &m) else {
            return Some(SessionEnd::Completed);
        };
        self.controller.set_setpoint(sp);
        let proposed = self.controller.update(&m, dt);
        let tel = *self.controller.telemetry();
        // ---- safety ----
        let out = self.safety.step(&m, &tel, &proposed, dt);
        // ---- write ----
        let write_failed = self.device.send_command(&out.command).is_err();
        self.last_command = out.command;
        // ---- outside the time-critical part ----
        summary.reps = summary.reps.max(progress.rep);
        summary.max_force = summary.max_force.max(tel.force.abs());
        summary.stiffness_clamped_ticks += u64::from(tel.stiffness_clamped);
        summary.reach_clamped_ticks += u64::from(tel.reach_clamped);
        let fault_code = out
            .tripped
            .or(self.safety.latched())
            .map_or(0, |f| f.code());
        if let Some(log) = self.log.as_mut() {
            let flags = u8::from(tel.stiffness_clamped)
                | (u8::from(tel.reach_clamped) << 1)
                | (u8::from(out.position_clamped) << 2)
                | (u8::from(out.rate_limited) << 3);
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
            measured: Some(m),
            command: out.command,
            telemetry: tel,
            progress,
            x_ref: sp.x_ref,
            tripped: out.tripped,
        };
        observer(&report, &self.device);
        if let Some(f) = out.tripped {
            return Some(SessionEnd::Faulted(f));
        }
        if write_failed {
            return Some(SessionEnd::Faulted(Fault::Link));
        }
        if let SafetyState::Faulted(f) = self.safety.state() {
            return Some(SessionEnd::Faulted(f));
        }
        if self.cfg.max_duration.is_some_and(|d| t >= d) {
            return Some(SessionEnd::TimeLimit);
        }
        None
    }

    /// Close a run: the safe stop (safe command, disable, fault latched and logged), then the
    /// summary.
    pub fn end<C: Clock>(&mut self, run: Run, end: SessionEnd, clock: &mut C) -> SessionSummary {
        let fault = match end {
            SessionEnd::Faulted(f) => Some(f),
            _ => None,
        };
        self.safe_stop(run.t, fault);
        let mut summary = run.summary;
        if fault.is_some() {
            summary.fault_at_ns = Some(clock.now_ns());
        }
        summary.end = end;
        summary.duration = run.t;
        summary.jitter = match self.cfg.clocking {
            Clocking::Deadline => run.sched.stats().summary(),
            Clocking::DeviceClocked => run.devclk.stats().summary(),
        };
        summary.safety = self.safety.counters();
        summary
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
            let (now, dt) = match self.wait(&mut run, clock) {
                Ok(x) => x,
                Err(end) => break end,
            };
            let setpoint =
                |t: f64, m: &Measured| exercise.setpoint(t, m).map(|sp| (sp, exercise.progress()));
            if let Some(end) = self.tick(&mut run, now, dt, setpoint, &mut observer) {
                break end;
            }
        };
        Ok(self.end(run, end, clock))
    }
}

/// The state of a run between [`Session::begin`] and [`Session::end`].
#[derive(Debug)]
pub struct Run {
    sched: Periodic,
    devclk: DeviceClocked,
    summary: SessionSummary,
    last_state_ns: u64,
    t: f64,
    first: bool,
}

impl Run {
    /// Session time so far. Unit: \[s\].
    pub fn t(&self) -> f64 {
        self.t
    }
    /// The summary so far.
    pub fn summary(&self) -> &SessionSummary {
        &self.summary
    }
}

/// Run a bilateral exercise on two devices (Malosio §IV: "the coordinate motion of two distinct
/// devices … to perform assisted bilateral exercises using both upper limbs"). Device `a` leads:
/// it gets the exercise's setpoint; device `b` gets the coupled one ([`bilateral_setpoints`]: the
/// same target, the mirror of `a`'s handle, or `a`'s handle itself). Both run on one schedule
/// (`a`'s period, on `clock`); a fault on either safe-stops both (the other one with
/// [`Fault::Aborted`]).
pub fn run_bilateral<
    DA: Device,
    DB: Device,
    SA: SpringModel,
    SB: SpringModel,
    C: Clock,
    E: Exercise,
>(
    a: &mut Session<DA, SA>,
    b: &mut Session<DB, SB>,
    coupling: Coupling,
    exercise: &mut E,
    clock: &mut C,
    mut observer: impl FnMut(&TickReport, Option<&TickReport>),
) -> Result<(SessionSummary, SessionSummary)> {
    let mut ra = a.begin(clock)?;
    let mut rb = match b.begin(clock) {
        Ok(r) => r,
        Err(e) => {
            let _ = a.end(ra, SessionEnd::Faulted(Fault::Aborted), clock);
            return Err(e);
        }
    };
    let (ea, eb) = loop {
        let (now, dt) = match a.wait(&mut ra, clock) {
            Ok(x) => x,
            Err(end) => break (end, SessionEnd::Faulted(Fault::Aborted)),
        };
        let mut sp_a: Option<(Setpoint, Progress)> = None;
        let mut rep_a: Option<TickReport> = None;
        let end_a = a.tick(
            &mut ra,
            now,
            dt,
            |t, m| {
                let r = exercise.setpoint(t, m).map(|sp| (sp, exercise.progress()));
                sp_a = r;
                r
            },
            |r, _| rep_a = Some(*r),
        );
        if let Some(end) = end_a {
            let partner = match end {
                SessionEnd::Faulted(_) => SessionEnd::Faulted(Fault::Aborted),
                other => other,
            };
            break (end, partner);
        }
        let leader_x = a.controller().telemetry().position;
        let coupled = sp_a.map(|(sp, p)| (bilateral_setpoints(coupling, &sp, leader_x).1, p));
        let mut rep_b: Option<TickReport> = None;
        let end_b = b.tick(&mut rb, now, dt, |_, _| coupled, |r, _| rep_b = Some(*r));
        if let Some(r) = rep_a.as_ref() {
            observer(r, rep_b.as_ref());
        }
        if let Some(end) = end_b {
            let partner = match end {
                SessionEnd::Faulted(_) => SessionEnd::Faulted(Fault::Aborted),
                other => other,
            };
            break (partner, end);
        }
    };
    let sa = a.end(ra, ea, clock);
    let sb = b.end(rb, eb, clock);
    Ok((sa, sb))
}
