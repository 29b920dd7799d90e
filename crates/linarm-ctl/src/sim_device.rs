//! [`SimDevice`]: a [`Simulator`] and a [`Link`] over its real pty, stepped in lockstep with the
//! loop's simulated clock (deterministic tests, the CLI's `--lockstep`).

use crate::device::Device;
use crate::error::{LinarmError, Result};
use crate::link::{Link, LinkConfig, LinkEvent};
use crate::rt_loop::SimClock;
use crate::sim::{RealtimeSim, SimConfig, Simulator};
use crate::types::{Command, Measured};
use std::path::PathBuf;
use std::time::Duration;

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

/// The commands of a simulated device go straight to its link (only reading and time differ).
macro_rules! commands_via_link {
    () => {
        fn send_command(&mut self, cmd: &Command) -> Result<u16> {
            self.link.send_command(cmd)
        }
        fn enable(&mut self) -> Result<u16> {
            Device::enable(&mut self.link)
        }
        fn disable(&mut self) -> Result<u16> {
            Device::disable(&mut self.link)
        }
        fn home(&mut self) -> Result<u16> {
            Device::home(&mut self.link)
        }
        fn estop(&mut self) -> Result<u16> {
            Device::estop(&mut self.link)
        }
        fn clear_estop(&mut self) -> Result<u16> {
            Device::clear_estop(&mut self.link)
        }
        fn heartbeat(&mut self) -> Result<u16> {
            Device::heartbeat(&mut self.link)
        }
        fn send_setpoint(&mut self, sp: &crate::protocol::SetpointCmd) -> Result<u16> {
            Device::send_setpoint(&mut self.link, sp)
        }
        fn loop_report(&self) -> Option<crate::device::DeviceLoopReport> {
            Device::loop_report(&self.link)
        }
        fn drain_events(&mut self, f: &mut dyn FnMut(&LinkEvent)) {
            self.link.drain_events(f);
        }
        fn state_period(&self) -> Duration {
            self.link.state_period()
        }
    };
}

impl Device for SimDevice {
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>> {
        self.sim.run_until(now, self.max_step)?;
        self.link.poll_state(now)
    }
    commands_via_link!();
    fn with_simulator(&mut self, f: &mut dyn FnMut(&mut Simulator)) -> bool {
        f(&mut self.sim);
        true
    }
    fn describe(&self) -> String {
        String::from("embedded simulator, lockstep")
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

/// A [`Link`] to a [`RealtimeSim`] (the simulator stepping itself on its thread in real time),
/// with the simulator at hand for its patient model: the CLI's and Python's real-time embedded
/// simulator.
pub struct RealtimeSimDevice<'a> {
    link: Link,
    sim: &'a RealtimeSim,
}

impl std::fmt::Debug for RealtimeSimDevice<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RealtimeSimDevice")
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

impl<'a> RealtimeSimDevice<'a> {
    /// Pair an open (handshaken) `link` to `sim`'s port with `sim`.
    pub fn new(link: Link, sim: &'a RealtimeSim) -> Self {
        Self { link, sim }
    }
    /// The link.
    pub fn link(&self) -> &Link {
        &self.link
    }
}

impl Device for RealtimeSimDevice<'_> {
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>> {
        self.link.poll_state(now)
    }
    commands_via_link!();
    fn wait_readable(&mut self, timeout: Duration) -> Result<bool> {
        Device::wait_readable(&mut self.link, timeout)
    }
    fn reconnect(&mut self, now: Duration) -> Result<bool> {
        Device::reconnect(&mut self.link, now)
    }
    fn with_simulator(&mut self, f: &mut dyn FnMut(&mut Simulator)) -> bool {
        self.sim.with(|s| f(s)).is_some()
    }
    fn describe(&self) -> String {
        format!(
            "embedded simulator, real time, {} baud",
            self.link.config().baud
        )
    }
}
