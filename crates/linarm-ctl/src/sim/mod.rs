//! The device simulator: the firmware core (`linarm-fw`, the code the MCU runs) on a simulated
//! board — the physics of a LINarm (`linarm_fw::plant`), the patient, fault injection — behind a
//! real pseudo-terminal.
//!
//! The host talks to it exactly as to an Arduino Due: it opens [`Simulator::port_path`] (a stable
//! symlink to the pty slave) with [`crate::Link`]. Two modes:
//!
//! * **Lockstep** (tests): nothing runs on its own. [`Simulator::step`] advances simulated time by `dt`:
//!   it reads what the host wrote since the last step, runs the firmware and physics in sub-steps of
//!   [`SimConfig::physics_dt`], and writes to the pty the device bytes whose wire time has elapsed. On
//!   Linux, bytes written to one side of a pty are readable on the other as soon as `write()` returns, so
//!   a host that polls between steps sees a deterministic byte stream; no wall clock is involved.
//! * **Real time** (CLI, benchmarks): [`Simulator::spawn_realtime`] runs the same steps on a thread
//!   paced by the monotonic clock.
//!
//! Fidelity of each state field: see `docs/protocol.md` (physics / faithful / approximation / stub).

mod board;
mod fault;
mod pty;
mod realtime;
mod wire;

pub use fault::{Direction, Encoder, SimFault};
pub use linarm_fw::{FirmwareParams, FirmwareStats, PatientModel, PlantParams, ReachingProfile};
pub use realtime::{RealtimeSim, RealtimeStats, MAX_CATCH_UP};

use crate::error::{LinarmError, Result};
use crate::protocol::{Faults, Status, Switches};
use board::{FrameFaults, SimBoard, Stuck};
use linarm_fw::Board;
use linarm_fw::{Firmware, Plant};
use pty::Pty;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use wire::Wire;

/// Simulator configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Where to publish the stable symlink to the pty slave; `None` = a fresh temporary directory.
    pub link_path: Option<PathBuf>,
    /// Baud rate used for byte-time emulation. Unit: \[bit/s\].
    pub baud: u32,
    /// Delay bytes by their wire time (10 bits per byte) in both directions.
    pub emulate_byte_time: bool,
    /// Device transmit buffer (USB CDC); whole frames are dropped when full. Unit: \[byte\].
    pub tx_buffer: usize,
    /// Physics and firmware sub-step. Unit: \[s\].
    pub physics_dt: Duration,
    /// The firmware's receive thread services its 16-byte queue this often. Unit: \[s\].
    pub rx_service_period: Duration,
    /// Mechanics.
    pub plant: PlantParams,
    /// Firmware behaviour.
    pub firmware: FirmwareParams,
    /// Power-on carriage positions (x1, x2) and handle position. Unit: \[m\].
    pub power_on: (f64, f64, f64),
    /// Seed for the boot ids (deterministic).
    pub seed: u64,
    /// The patient at start.
    pub patient: PatientModel,
}

impl Default for SimConfig {
    fn default() -> Self {
        let plant = PlantParams::linarm_prototype();
        let l_q_max = 2.0 * plant.spring.l_t_max();
        Self {
            link_path: None,
            baud: 1_000_000,
            emulate_byte_time: true,
            tx_buffer: 512,
            physics_dt: Duration::from_micros(100),
            rx_service_period: Duration::from_micros(100),
            plant,
            firmware: FirmwareParams::linarm_prototype(l_q_max),
            power_on: (0.35, 0.45, 0.40),
            seed: 0x5EED,
            patient: PatientModel::Free,
        }
    }
}

/// The simulator's true physical state (what no sensor shows exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    /// Simulated time. Unit: \[s\].
    pub t_s: f64,
    /// Carriage 1 (V1) position. Unit: \[m\].
    pub x1: f64,
    /// Carriage 2 (V2) position. Unit: \[m\].
    pub x2: f64,
    /// Handle position x_m. Unit: \[m\].
    pub x_m: f64,
    /// Handle velocity. Unit: \[m/s\].
    pub v_m: f64,
    /// d_q = x_m − (x1 + x2)/2. Unit: \[m\].
    pub d_q: f64,
    /// l_q = x2 − x1. Unit: \[m\].
    pub l_q: f64,
    /// Spring force on the handle f_q (from true positions). Unit: \[N\].
    pub f_spring: f64,
    /// Force of the patient's hand on the handle. Unit: \[N\].
    pub f_patient: f64,
    /// Force of mechanical end strokes on the handle. Unit: \[N\].
    pub f_end_stop: f64,
    /// True restoring stiffness k_q,d at the true (d_q, l_q). Unit: \[N/m\].
    pub k_q: f64,
    /// True switch states (before any stuck-switch fault).
    pub switches: Switches,
    /// Firmware status word.
    pub status: Status,
    /// Firmware latched faults.
    pub faults: Faults,
}

/// Simulator counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimStats {
    /// Bytes read from the host. Unit: \[byte\].
    pub bytes_from_host: u64,
    /// Bytes written to the host. Unit: \[byte\].
    pub bytes_to_host: u64,
    /// Device frames dropped because the transmit buffer was full.
    pub frames_dropped: u64,
    /// Replugs (new ptys).
    pub replugs: u64,
    /// Firmware reboots.
    pub reboots: u64,
    /// Firmware counters (current boot).
    pub firmware: FirmwareStats,
}

static SIM_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A simulated LINarm behind a pseudo-terminal.
///
/// Lockstep use (what tests do): the device runs for one host period, then the host reads and answers.
///
/// ```
/// use linarm_ctl::protocol::Status;
/// use linarm_ctl::sim::SimFault;
/// use linarm_ctl::{Link, LinkConfig, SimConfig, Simulator};
/// use std::time::Duration;
///
/// # fn main() -> linarm_ctl::Result<()> {
/// let mut sim = Simulator::new(SimConfig::default())?;
/// let mut link = Link::connect(LinkConfig::new(sim.port_path()), sim.now())?;
/// for _ in 0..5 {
///     sim.step(Duration::from_millis(1))?; // device: 1 ms of firmware + physics + wire
///     let _ = link.latest_state(sim.now())?; // host: newest state, if any
///     link.heartbeat()?; // host: feed the device watchdog
/// }
/// assert!(link.is_handshaken());
/// assert!(link.last_state().is_some_and(|s| s.status.contains(Status::HANDSHAKEN)));
/// // Scripted faults, at a simulated time or now:
/// sim.schedule(Duration::from_millis(10), SimFault::Unplug { replug_after: Some(Duration::from_millis(100)) });
/// let truth = sim.truth(); // true positions and forces, for checking estimates
/// assert!(truth.l_q > 0.0);
/// # Ok(())
/// # }
/// ```
pub struct Simulator {
    cfg: SimConfig,
    pty: Option<Pty>,
    link_path: PathBuf,
    tmp_dir: Option<PathBuf>,
    pending_out: Vec<u8>,
    /// The firmware core, exactly as on the MCU.
    fw: Firmware,
    /// Its board: the plant, the patient, the wires, the clock, the injected faults.
    board: SimBoard,
    schedule: Vec<(u64, SimFault)>,
    stall_until_ns: u64,
    replug_at_ns: Option<u64>,
    frozen_until: [Option<u64>; 3],
    next_rx_service_ns: u64,
    rx_service_ns: u64,
    rng: u64,
    stats: SimStats,
    scratch: Vec<u8>,
}

impl std::fmt::Debug for Simulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulator")
            .field("link_path", &self.link_path)
            .field("t_s", &self.now_s())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

fn dur_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl Simulator {
    /// Creates the pty, publishes the symlink, powers the device on at t = 0.
    pub fn new(cfg: SimConfig) -> Result<Self> {
        let check = |name: &'static str, v: f64, ok: bool| {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(LinarmError::SimParameter { name, value: v })
            }
        };
        let dt = cfg.physics_dt.as_secs_f64();
        check("physics_dt", dt, dt > 0.0 && dt <= 1e-3)?;
        check("baud", f64::from(cfg.baud), cfg.baud >= 300)?;
        let (x1, x2, xm) = cfg.power_on;
        check(
            "power_on.x1",
            x1,
            (0.0..=crate::RAIL_LENGTH_M).contains(&x1),
        )?;
        check("power_on.x2", x2, (x1..=crate::RAIL_LENGTH_M).contains(&x2))?;
        check("power_on.xm", xm, (x1..=x2).contains(&xm))?;
        check(
            "handle_mass",
            cfg.plant.handle_mass,
            cfg.plant.handle_mass > 0.0,
        )?;
        // The pty first: where there is none (off Unix) nothing is created on disk.
        let pty = Pty::open()?;
        let (link_path, tmp_dir) = match &cfg.link_path {
            Some(p) => (p.clone(), None),
            None => {
                let dir = claim_temp_dir()?;
                (dir.join("ttyLINARM0"), Some(dir))
            }
        };
        pty::create_symlink(&link_path, pty.slave_path())?;
        let mut rng = cfg.seed ^ 0x9E37_79B9_7F4A_7C15;
        let boot_id = next_rand(&mut rng);
        let mut board = SimBoard {
            now_ns: 0,
            plant: Plant::at_rest(x1, x2, xm),
            params: cfg.plant,
            patient: cfg.patient,
            to_device: Wire::new(cfg.baud, cfg.emulate_byte_time, 0),
            to_host: Wire::new(cfg.baud, cfg.emulate_byte_time, cfg.tx_buffer),
            frame_faults: FrameFaults::default(),
            stuck: Stuck::default(),
            frozen: [None; 3],
            plugged: true,
            frames_dropped: 0,
            drive: [0.0; 2],
        };
        let fw = Firmware::boot(cfg.firmware, boot_id, rng, &mut board);
        let rx_service_ns = dur_ns(cfg.rx_service_period).max(1);
        Ok(Self {
            cfg,
            pty: Some(pty),
            link_path,
            tmp_dir,
            pending_out: Vec::new(),
            fw,
            board,
            schedule: Vec::new(),
            stall_until_ns: 0,
            replug_at_ns: None,
            frozen_until: [None; 3],
            next_rx_service_ns: 0,
            rx_service_ns,
            rng,
            stats: SimStats::default(),
            scratch: Vec::with_capacity(256),
        })
    }

    /// The stable path the host opens (a symlink, re-pointed on replug).
    pub fn port_path(&self) -> &Path {
        &self.link_path
    }

    /// The current pty slave device, if plugged in.
    pub fn device_path(&self) -> Option<&Path> {
        self.pty.as_ref().map(Pty::slave_path)
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Simulated time. Unit: \[s\].
    pub fn now(&self) -> Duration {
        Duration::from_nanos(self.board.now_ns)
    }

    fn now_s(&self) -> f64 {
        self.board.now_ns as f64 * 1e-9
    }

    /// Counters.
    pub fn stats(&self) -> SimStats {
        SimStats {
            firmware: self.fw.stats(),
            frames_dropped: self.board.frames_dropped,
            ..self.stats
        }
    }

    /// Replaces the patient model.
    pub fn set_patient(&mut self, patient: PatientModel) {
        self.board.patient = patient;
    }

    /// Whether the cable is plugged in.
    pub fn is_plugged(&self) -> bool {
        self.pty.is_some()
    }

    /// The firmware's status word now.
    pub fn status(&self) -> Status {
        self.fw.status()
    }

    /// The firmware's latched faults now.
    pub fn faults(&self) -> Faults {
        self.fw.faults()
    }

    /// The firmware's current e-stop challenge (the value its next state carries).
    pub fn estop_challenge(&self) -> u32 {
        self.fw.challenge()
    }

    /// The true physical state.
    pub fn truth(&self) -> TrueState {
        let p = &self.board.plant;
        TrueState {
            t_s: self.now_s(),
            x1: p.x1,
            x2: p.x2,
            x_m: p.xm,
            v_m: p.vm,
            d_q: p.xm - 0.5 * (p.x1 + p.x2),
            l_q: p.x2 - p.x1,
            f_spring: p.f_spring,
            f_patient: p.f_patient,
            f_end_stop: p.f_end_stop,
            k_q: p.stiffness_now(&self.cfg.plant),
            switches: p.switches(&self.cfg.plant),
            status: self.fw.status(),
            faults: self.fw.faults(),
        }
    }

    /// Applies a fault now.
    pub fn inject(&mut self, fault: SimFault) {
        self.apply(fault);
    }

    /// Schedules a fault at simulated time `at` (applied at the first sub-step at or after it).
    pub fn schedule(&mut self, at: Duration, fault: SimFault) {
        let at = dur_ns(at);
        let idx = self.schedule.partition_point(|(t, _)| *t <= at);
        self.schedule.insert(idx, (at, fault));
    }

    fn apply(&mut self, fault: SimFault) {
        let now = self.board.now_ns;
        match fault {
            SimFault::DropBytes { dir, count } => self.wire(dir).corruption.drop += count,
            SimFault::FlipBits { dir, count, mask } => {
                let c = &mut self.wire(dir).corruption;
                c.flip += count;
                c.mask = if mask == 0 { 0x01 } else { mask };
            }
            SimFault::InsertBytes { dir, bytes } => {
                let w = self.wire(dir);
                for b in bytes {
                    w.push_raw(now, b);
                }
            }
            SimFault::DuplicateFrame => self.board.frame_faults.duplicate += 1,
            SimFault::TruncateFrame { keep } => self.board.frame_faults.truncate = Some(keep),
            SimFault::Stall { duration } => {
                self.stall_until_ns = self.stall_until_ns.max(now + dur_ns(duration))
            }
            SimFault::Unplug { replug_after } => {
                self.unplug();
                self.replug_at_ns = replug_after.map(|d| now + dur_ns(d));
            }
            SimFault::Replug => {
                self.replug_at_ns = None;
                if self.pty.is_none() {
                    // A failure to create a pty leaves the device unplugged; the next replug retries.
                    if self.replug().is_err() {
                        self.replug_at_ns = Some(now + 1_000_000);
                    }
                }
            }
            SimFault::Reboot => {
                let boot_id = next_rand(&mut self.rng);
                let stats = self.fw.stats();
                self.fw = Firmware::boot(self.cfg.firmware, boot_id, self.rng, &mut self.board);
                self.fw.set_stats(stats);
                self.board.to_host.clear(now);
                self.pending_out.clear();
                self.stats.reboots += 1;
            }
            SimFault::StuckSwitch {
                switch,
                closed,
                duration,
            } => {
                let stuck = &mut self.board.stuck;
                stuck.mask |= switch.0;
                if closed {
                    stuck.value |= switch.0;
                } else {
                    stuck.value &= !switch.0;
                }
                stuck.until_ns = duration.map(|d| now + dur_ns(d));
            }
            SimFault::FrozenEncoder { encoder, duration } => {
                let e = self.board.read_encoders();
                let until = Some(duration.map_or(u64::MAX, |d| now + dur_ns(d)));
                let (i, raw) = match encoder {
                    Encoder::Motor1 => (0, e.motor1),
                    Encoder::Motor2 => (1, e.motor2),
                    Encoder::Handle => (2, e.handle),
                };
                if let (Some(f), Some(u)) =
                    (self.board.frozen.get_mut(i), self.frozen_until.get_mut(i))
                {
                    *f = Some(raw);
                    *u = until;
                }
            }
            SimFault::RxServicePeriod { period } => {
                let p = if period.is_zero() {
                    self.cfg.rx_service_period
                } else {
                    period
                };
                self.rx_service_ns = dur_ns(p).max(1);
            }
        }
    }

    fn wire(&mut self, dir: Direction) -> &mut Wire {
        match dir {
            Direction::ToDevice => &mut self.board.to_device,
            Direction::ToHost => &mut self.board.to_host,
        }
    }

    fn unplug(&mut self) {
        self.pty = None;
        self.board.plugged = false;
        let now = self.board.now_ns;
        self.board.to_device.clear(now);
        self.board.to_host.clear(now);
        self.pending_out.clear();
    }

    fn replug(&mut self) -> Result<()> {
        let pty = Pty::open()?;
        pty::point_symlink(&self.link_path, pty.slave_path())?;
        self.pty = Some(pty);
        self.board.plugged = true;
        self.fw.usb_reset();
        self.stats.replugs += 1;
        Ok(())
    }

    fn stalled(&self) -> bool {
        self.board.now_ns < self.stall_until_ns
    }

    /// Advances simulated time by `dt` (lockstep). Reads the host's bytes first, writes the device's
    /// bytes whose wire time has elapsed last. `Err` only if the pty itself fails.
    pub fn step(&mut self, dt: Duration) -> Result<()> {
        let end = self.board.now_ns.saturating_add(dur_ns(dt));
        self.pump_in()?;
        let h = dur_ns(self.cfg.physics_dt).max(1);
        while self.board.now_ns < end {
            let sub = h.min(end - self.board.now_ns);
            self.board.now_ns += sub;
            self.substep(sub);
        }
        self.pump_out()
    }

    /// Advances to simulated time `t` in steps of at most `max_step`.
    pub fn run_until(&mut self, t: Duration, max_step: Duration) -> Result<()> {
        let t = dur_ns(t);
        let m = dur_ns(max_step).max(1);
        while self.board.now_ns < t {
            self.step(Duration::from_nanos(m.min(t - self.board.now_ns)))?;
        }
        Ok(())
    }

    fn pump_in(&mut self) -> Result<()> {
        if self.stalled() {
            return Ok(());
        }
        let Some(pty) = self.pty.as_mut() else {
            return Ok(());
        };
        self.scratch.clear();
        if pty.read_into(&mut self.scratch).is_err() {
            self.unplug();
            return Ok(());
        }
        self.stats.bytes_from_host += self.scratch.len() as u64;
        let now = self.board.now_ns;
        let bytes = std::mem::take(&mut self.scratch);
        self.board.to_device.send(now, &bytes);
        self.scratch = bytes;
        Ok(())
    }

    fn pump_out(&mut self) -> Result<()> {
        if self.stalled() {
            return Ok(());
        }
        if self.pty.is_none() {
            return Ok(());
        }
        let mut out = std::mem::take(&mut self.pending_out);
        self.board.to_host.arrived(self.board.now_ns, &mut out);
        if let Some(pty) = self.pty.as_mut() {
            match pty.write_some(&out) {
                Ok(n) => {
                    self.stats.bytes_to_host += n as u64;
                    out.drain(..n.min(out.len()));
                    // Bound what waits for the pty (host not reading): keep at most the tx buffer.
                    let excess = out.len().saturating_sub(self.cfg.tx_buffer);
                    out.drain(..excess);
                }
                Err(_) => {
                    self.unplug();
                    out.clear();
                }
            }
        }
        self.pending_out = out;
        Ok(())
    }

    fn substep(&mut self, h_ns: u64) {
        let now = self.board.now_ns;
        while self.schedule.first().is_some_and(|(t, _)| *t <= now) {
            let (_, f) = self.schedule.remove(0);
            self.apply(f);
        }
        if let Some(at) = self.replug_at_ns {
            if now >= at {
                self.apply(SimFault::Replug);
            }
        }
        if self.board.stuck.until_ns.is_some_and(|u| now >= u) {
            self.board.stuck = Stuck::default();
        }
        for (u, f) in self
            .frozen_until
            .iter_mut()
            .zip(self.board.frozen.iter_mut())
        {
            if u.is_some_and(|u| now >= u) {
                *u = None;
                *f = None;
            }
        }
        // UART ISR: each byte whose last bit has arrived enters the bounded queue (or is lost if
        // the receive thread let it fill: `RX_OVERFLOW`, as on the MCU).
        if self.cfg.emulate_byte_time {
            while let Some(b) = self.board.uart_read() {
                self.fw.isr_rx(b);
            }
            if now >= self.next_rx_service_ns {
                self.next_rx_service_ns = now + self.rx_service_ns;
                self.fw.service_rx(&mut self.board);
            }
        } else {
            // No wire time: the receive thread keeps up byte by byte.
            while let Some(b) = self.board.uart_read() {
                self.fw.isr_rx(b);
                self.fw.service_rx(&mut self.board);
            }
        }
        self.fw.tick(&mut self.board);
        let h = h_ns as f64 * 1e-9;
        let t_s = now as f64 * 1e-9;
        let b = &mut self.board;
        b.plant
            .step_drive(&self.cfg.plant, h, b.drive, &b.patient, t_s);
    }

    /// Moves the simulator onto a thread that steps it in real time (see [`RealtimeSim`]).
    pub fn spawn_realtime(self, tick: Duration) -> Result<RealtimeSim> {
        RealtimeSim::spawn(self, tick)
    }
}

/// A fresh, empty directory of our own for the port symlink: `create_dir` claims it atomically, and a
/// name already taken (another simulator, or one left by a process killed with the same pid) is
/// skipped, never reused or cleared.
fn claim_temp_dir() -> Result<PathBuf> {
    let base = std::env::temp_dir();
    let pid = std::process::id();
    let mut last = None;
    for _ in 0..1000 {
        let n = SIM_COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir = base.join(format!("linarm-sim-{pid}-{n}"));
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => {
                return Err(LinarmError::Pty {
                    reason: format!("temp dir {}: {e}", dir.display()),
                })
            }
        }
    }
    Err(LinarmError::Pty {
        reason: format!(
            "temp dir: no free linarm-sim-{pid}-N name in {} ({:?})",
            base.display(),
            last
        ),
    })
}

impl Drop for Simulator {
    fn drop(&mut self) {
        self.pty = None;
        // Remove the symlink we published (only if it is still a symlink), and our temporary dir.
        if std::fs::symlink_metadata(&self.link_path).is_ok_and(|m| m.file_type().is_symlink()) {
            let _ = std::fs::remove_file(&self.link_path);
        }
        if let Some(dir) = &self.tmp_dir {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

fn next_rand(state: &mut u64) -> u16 {
    // xorshift64*: deterministic boot ids.
    let mut x = *state;
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    *state = x;
    let v = x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 48;
    #[allow(clippy::cast_possible_truncation)]
    let v = v as u16;
    v
}
