//! The device as the session loop sees it ([`Device`]: poll the newest state, send targets, the
//! lifecycle commands, and the device's answers as events), and its implementation for a serial
//! [`Link`] to a real or real-time simulated device.

use crate::error::{LinarmError, Result};
use crate::link::{Link, LinkEvent};
use crate::protocol::{DeviceState, MotorTargets, SetpointCmd, Status};
use crate::sim::Simulator;
use crate::types::{Command, DeviceStatus, Measured};
use std::time::Duration;

/// The device as the loop sees it. All positions SI; the implementation owns the wire units.
///
/// Commands return the sequence number they were sent with (the device echoes the newest command
/// it processed in every state's `ack`), so the session can tell which states already reflect a
/// command. Devices without a wire return 0.
pub trait Device {
    /// Read what arrived (never blocks) and return the newest state not returned before, if any.
    /// `now` is the loop clock's time. `Err` = the link is down (treated as a disconnect).
    fn poll_state(&mut self, now: Duration) -> Result<Option<Measured>>;
    /// Send motor targets (also feeds the device's command watchdog).
    fn send_command(&mut self, cmd: &Command) -> Result<u16>;
    /// Ask the device to enable its motors (the operator's explicit enable).
    fn enable(&mut self) -> Result<u16>;
    /// Disable the motors.
    fn disable(&mut self) -> Result<u16>;
    /// Start the device's homing sequence.
    fn home(&mut self) -> Result<u16>;
    /// Latch the device's e-stop.
    fn estop(&mut self) -> Result<u16>;
    /// Leave a latched e-stop: the operator's deliberate action, answering the device's current
    /// challenge (protocol v2). The device stays disabled.
    fn clear_estop(&mut self) -> Result<u16>;
    /// Feed the device watchdog without moving.
    fn heartbeat(&mut self) -> Result<u16> {
        Ok(0)
    }
    /// Sends a set-point for the device's own control loop (protocol v3, set-point mode); the
    /// device renders it. Devices without a device-side loop refuse (`Err`).
    fn send_setpoint(&mut self, _sp: &SetpointCmd) -> Result<u16> {
        Err(LinarmError::Protocol {
            reason: "this device has no set-point mode".into(),
        })
    }
    /// What the device's own loop reported in the newest state (protocol v3), if anything.
    fn loop_report(&self) -> Option<DeviceLoopReport> {
        None
    }
    /// Hand every answer of the device received since the last call (NACKs, fault reports,
    /// sequence gaps, reboots) to `f`, oldest first. Default: none.
    fn drain_events(&mut self, _f: &mut dyn FnMut(&LinkEvent)) {}
    /// The state period in force. Unit: \[s\].
    fn state_period(&self) -> Duration {
        Duration::from_millis(1)
    }
    /// Block until bytes are readable or `timeout` passes (device-clocked mode). Default: return.
    fn wait_readable(&mut self, _timeout: Duration) -> Result<bool> {
        Ok(true)
    }
    /// One reconnect step after a disconnect; `Ok(true)` once usable again (handshaken).
    fn reconnect(&mut self, _now: Duration) -> Result<bool> {
        Ok(true)
    }
    /// Run `f` on the simulator behind this device, if it is a simulated one (to set the simulated
    /// patient); `false` for real hardware.
    fn with_simulator(&mut self, _f: &mut dyn FnMut(&mut Simulator)) -> bool {
        false
    }
    /// A short description for logs ("simulator, lockstep", the port path …).
    fn describe(&self) -> String {
        String::from("device")
    }
}

/// What the device's own control loop reports in each state (protocol v3, set-point mode), in SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceLoopReport {
    /// The device renders set-points (`SETPOINT_MODE`).
    pub setpoint_mode: bool,
    /// The set-point watchdog expired: ramping to, or in, the passive state (`SETPOINT_STALE`).
    pub setpoint_stale: bool,
    /// The device loop's force estimate f_m. Unit: \[N\].
    pub force: f64,
    /// The stiffness the device renders (k_d of eq 7). Unit: \[N/m\].
    pub k_rendered: f64,
    /// Age of the newest set-point at the device, if any. Unit: \[s\].
    pub setpoint_age: Option<f64>,
    /// Device loop periods missed since boot.
    pub overruns: u16,
}

impl DeviceLoopReport {
    /// From a state frame.
    pub fn from_state(s: &DeviceState) -> Self {
        Self {
            setpoint_mode: s.status.contains(Status::SETPOINT_MODE),
            setpoint_stale: s.status.contains(Status::SETPOINT_STALE),
            force: s.force_n(),
            k_rendered: s.k_rendered(),
            setpoint_age: s.setpoint_age_s(),
            overruns: s.overruns,
        }
    }
}

/// The protocol's state, in SI: positions from the encoders, switches and status decoded.
pub fn measured_from_state(s: &DeviceState) -> Measured {
    let switches = s.switches.pressed();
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
        seq: s.seq,
        ack: s.ack,
    }
}

/// The switches as the log's bit field (bit i = `Measured::switches[i]`).
pub(crate) fn switch_bits(m: &Measured) -> u8 {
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
    fn send_command(&mut self, cmd: &Command) -> Result<u16> {
        let t = MotorTargets::from_m(cmd.x1, cmd.x2)?;
        self.send_targets(t)
    }
    fn enable(&mut self) -> Result<u16> {
        Link::enable(self)
    }
    fn disable(&mut self) -> Result<u16> {
        Link::disable(self)
    }
    fn home(&mut self) -> Result<u16> {
        Link::home(self)
    }
    fn estop(&mut self) -> Result<u16> {
        Link::estop(self)
    }
    fn clear_estop(&mut self) -> Result<u16> {
        Link::clear_estop(self)
    }
    fn heartbeat(&mut self) -> Result<u16> {
        Link::heartbeat(self)
    }
    fn send_setpoint(&mut self, sp: &SetpointCmd) -> Result<u16> {
        Link::send_setpoint(self, *sp)
    }
    fn loop_report(&self) -> Option<DeviceLoopReport> {
        self.last_state().map(|s| DeviceLoopReport::from_state(&s))
    }
    fn drain_events(&mut self, f: &mut dyn FnMut(&LinkEvent)) {
        for e in self.take_events() {
            f(&e);
        }
    }
    fn state_period(&self) -> Duration {
        Link::state_period(self)
    }
    fn wait_readable(&mut self, timeout: Duration) -> Result<bool> {
        Link::wait_readable(self, timeout)
    }
    fn reconnect(&mut self, now: Duration) -> Result<bool> {
        Link::reconnect(self, now)?;
        Ok(self.is_handshaken())
    }
    fn describe(&self) -> String {
        format!(
            "{} at {} baud",
            self.config().path.display(),
            self.config().baud
        )
    }
}
