//! The device-side control loop of set-point mode (protocol v3): the host streams set-points
//! (x_ref, x_anchor, k_d, mode, admittance parameters) at 50–100 Hz; the device interpolates them
//! and closes the 1 kHz loop itself — force estimate from (d_q, l_q) (Malosio et al. Fig. 10), the
//! stiffness split and the series virtual spring of eq 7, the modes — with the same
//! [`Controller`] and [`Safety`] as the host (`crate::control`). A set-point watchdog ramps the
//! rendered stiffness to zero and leaves the device passive (still enabled) when set-points stop,
//! until the next `ENABLE`.

use crate::control::{Command, Controller, DeviceStatus, Fault, Measured, Mode, Safety, Setpoint};
use crate::params::FirmwareParams;
use linarm_proto::units::{HANDLE_INDEX_M, HANDLE_M_PER_COUNT, MOTOR_M_PER_COUNT, V2_HOME_COUNTS};
use linarm_proto::{SetpointCmd, Switches};

/// What one loop period produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum LoopEvent {
    /// Nothing to report.
    None,
    /// The set-point watchdog expired now: report it (age \[ms\]).
    SetpointTimeout(u32),
    /// A safety limit tripped: latch `LOOP_LIMIT` (the host fault code in the detail).
    Tripped(Fault),
}

/// What one loop period reads.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LoopInput {
    /// Now. Unit: \[µs\].
    pub now: u64,
    /// The boot time. Unit: \[µs\].
    pub boot_us: u64,
    /// Motor 1, motor 2, handle counts (protocol counts, homed).
    pub counts: (i32, i32, i16),
    /// The switches.
    pub switches: Switches,
    /// The set-point watchdog in force. Unit: \[µs\].
    pub setpoint_wd_us: u64,
    /// Largest spring span of a target. Unit: \[count\].
    pub max_span: i32,
}

/// The loop's state.
#[derive(Debug, Clone)]
pub(crate) struct DeviceLoop {
    ctl: Option<Controller>,
    safety: Safety,
    active: bool,
    stale: bool,
    newest_us: Option<u64>,
    from: Setpoint,
    to: Setpoint,
    start_us: u64,
    len_us: u64,
    last_loop_us: Option<u64>,
    /// When the next loop period is due (an absolute schedule, not "a period after the last run").
    next_due_us: u64,
    overruns: u16,
    force: f64,
    k_rendered: f64,
    targets: Option<(i32, i32)>,
}

fn mode_from_code(code: u8) -> Option<Mode> {
    Mode::from_code(code)
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

impl DeviceLoop {
    pub fn new(p: &FirmwareParams) -> Self {
        Self {
            ctl: Controller::new(p.spring, p.controller).ok(),
            safety: Safety::new(p.limits),
            active: false,
            stale: false,
            newest_us: None,
            from: Setpoint::hold(0.0, 0.0),
            to: Setpoint::hold(0.0, 0.0),
            start_us: 0,
            len_us: 0,
            last_loop_us: None,
            next_due_us: 0,
            overruns: 0,
            force: 0.0,
            k_rendered: 0.0,
            targets: None,
        }
    }

    /// Whether set-point mode is on.
    pub fn active(&self) -> bool {
        self.active
    }

    /// Whether the set-point watchdog has expired (ramping or passive).
    pub fn stale(&self) -> bool {
        self.active && self.stale
    }

    /// Loop periods missed since boot.
    pub fn overruns(&self) -> u16 {
        self.overruns
    }

    /// The loop's last force estimate \[N\] and rendered stiffness \[N/m\] (0 when inactive).
    pub fn telemetry(&self) -> (f64, f64) {
        if self.active {
            (self.force, self.k_rendered)
        } else {
            (0.0, 0.0)
        }
    }

    /// Age of the newest set-point \[ms\], 0xFFFF if none (or older than 65.5 s).
    pub fn setpoint_age_ms(&self, now: u64) -> u16 {
        self.newest_us.map_or(u16::MAX, |t| {
            u16::try_from(now.saturating_sub(t) / 1000)
                .unwrap_or(u16::MAX - 1)
                .min(u16::MAX - 1)
        })
    }

    /// Leaves set-point mode (TARGETS, ENABLE, DISABLE, HELLO, any latched fault).
    pub fn leave(&mut self) {
        self.active = false;
        self.stale = false;
        self.targets = None;
        self.last_loop_us = None;
        self.safety.disable();
        if let Some(c) = self.ctl.as_mut() {
            c.reset();
        }
    }

    /// The set-point rendered at `now`: linear interpolation from where the previous one was.
    fn rendered(&self, now: u64) -> Setpoint {
        let s = if self.len_us == 0 {
            1.0
        } else {
            (now.saturating_sub(self.start_us) as f64 / self.len_us as f64).clamp(0.0, 1.0)
        };
        Setpoint {
            mode: self.to.mode,
            x_ref: lerp(self.from.x_ref, self.to.x_ref, s),
            x_anchor: lerp(self.from.x_anchor, self.to.x_anchor, s),
            k_d: lerp(self.from.k_d, self.to.k_d, s),
            corridor: self.to.corridor,
        }
    }

    /// A fresh `SETPOINT` for an enabled, homed, fault-free device. `Err(())` = refuse it
    /// (`NACK OutOfRange`: unknown mode, a position off the rail, bad admittance parameters, or no
    /// controller).
    pub fn accept(&mut self, sp: SetpointCmd, now: u64, p: &FirmwareParams) -> Result<(), ()> {
        let mode = mode_from_code(sp.mode).ok_or(())?;
        let rail = 0..=V2_HOME_COUNTS * 20; // µm: 0 … 0.8 m
        if !rail.contains(&sp.x_ref_um) || !rail.contains(&sp.x_anchor_um) {
            return Err(());
        }
        if self.active && self.stale {
            // After a set-point watchdog the device stays passive until the operator's ENABLE:
            // set-points are taken (they feed the command watchdog; the age restarts) but not
            // rendered, so a host that comes back cannot miss the stall, nor jerk the patient.
            self.newest_us = Some(now);
            return Ok(());
        }
        let ctl = self.ctl.as_mut().ok_or(())?;
        let tau = sp.admittance_tau_s().unwrap_or(p.controller.admittance_tau);
        let damping = sp.min_damping().unwrap_or(p.controller.min_damping);
        ctl.set_admittance(tau, damping).map_err(|_| ())?;
        let new = Setpoint {
            mode,
            x_ref: sp.x_ref_m(),
            x_anchor: sp.x_anchor_m(),
            k_d: sp.k_d(),
            corridor: sp.corridor_m(),
        };
        if self.active && !self.stale {
            // Interpolate from what is rendered now over the gap between the last two set-points.
            self.from = self.rendered(now);
            let gap = self.newest_us.map_or(0, |t| now.saturating_sub(t));
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let max = (p.max_interpolation_s * 1e6) as u64;
            self.len_us = gap.min(max);
        } else {
            if !self.active {
                ctl.reset();
                let _ = self.safety.clear_and_enable();
                self.last_loop_us = None;
            }
            self.from = new;
            self.len_us = 0;
        }
        self.to = new;
        self.start_us = now;
        self.newest_us = Some(now);
        self.active = true;
        self.stale = false;
        Ok(())
    }

    /// The carriage targets the loop wants (motor counts), once it has run.
    pub fn targets(&self) -> Option<(i32, i32)> {
        if self.active {
            self.targets
        } else {
            None
        }
    }

    /// Whether a loop period is due at `now`, on the absolute schedule `next_due_us`, `next_due_us
    /// + period`, …: due from half a period before its time, so a board tick that comes µs early
    /// (SysTick or a simulated clock's jitter) still runs the period, never a skip and then a
    /// counted overrun. A period that starts a whole period or more after its due time is late: one
    /// overrun, and the schedule restarts from `now` (no burst of catch-up periods). Returns the
    /// time since the previous period \[µs\] (the controller's dt), `None` if not due.
    fn due(&mut self, now: u64, period: u64) -> Option<u64> {
        let dt = match self.last_loop_us {
            Some(last) => {
                if now.saturating_add(period / 2) < self.next_due_us {
                    return None;
                }
                if now >= self.next_due_us.saturating_add(period) {
                    self.overruns = self.overruns.saturating_add(1);
                    self.next_due_us = now;
                }
                now.saturating_sub(last)
            }
            None => {
                self.next_due_us = now;
                period
            }
        };
        self.next_due_us = self.next_due_us.saturating_add(period);
        self.last_loop_us = Some(now);
        Some(dt)
    }

    /// One loop period, if due at `now`: set-point watchdog, controller, safety, new targets.
    pub fn run(&mut self, input: LoopInput, p: &FirmwareParams) -> LoopEvent {
        let LoopInput {
            now,
            boot_us,
            counts,
            switches,
            setpoint_wd_us,
            max_span,
        } = input;
        if !self.active {
            return LoopEvent::None;
        }
        let period = u64::from(p.control_period_us.max(1));
        let Some(dt_us) = self.due(now, period) else {
            return LoopEvent::None;
        };
        let mut event = LoopEvent::None;
        // Set-point watchdog: ramp the stiffness to 0, then passive.
        let age = self.newest_us.map_or(0, |t| now.saturating_sub(t));
        if !self.stale && age > setpoint_wd_us {
            self.stale = true;
            self.from = self.rendered(now);
            self.to = Setpoint {
                k_d: 0.0,
                ..self.from
            };
            self.start_us = now;
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let ramp = (p.passive_ramp_s.max(0.0) * 1e6) as u64;
            self.len_us = ramp;
            event = LoopEvent::SetpointTimeout(u32::try_from(age / 1000).unwrap_or(u32::MAX));
        }
        let mut sp = self.rendered(now);
        if self.stale && now.saturating_sub(self.start_us) >= self.len_us {
            sp.mode = Mode::Passive;
            sp.k_d = 0.0;
        }
        let Some(ctl) = self.ctl.as_mut() else {
            return event;
        };
        let (m1, m2, h) = counts;
        let sw = switches.pressed();
        let m = Measured {
            t: now.saturating_sub(boot_us) as f64 * 1e-6,
            x1: f64::from(m1) * MOTOR_M_PER_COUNT,
            x2: f64::from(m2) * MOTOR_M_PER_COUNT,
            x_m: HANDLE_INDEX_M + f64::from(h) * HANDLE_M_PER_COUNT,
            switches: sw,
            status: DeviceStatus {
                homed: true,
                enabled: true,
                fault: false,
                estop: false,
                fault_code: 0,
            },
            seq: 0,
            ack: 0,
        };
        let dt = dt_us as f64 * 1e-6;
        ctl.set_setpoint(sp);
        let cmd = ctl.update(&m, dt);
        let tel = *ctl.telemetry();
        let out = self.safety.step(&m, &tel, &cmd, dt);
        self.force = tel.force;
        self.k_rendered = tel.k_d;
        if let Some(f) = out.tripped {
            self.leave();
            return LoopEvent::Tripped(f);
        }
        self.targets = Some(to_counts(&out.command, max_span));
        event
    }
}

/// Carriage targets \[m\] → motor counts inside the rail and the spring span.
fn to_counts(c: &Command, max_span: i32) -> (i32, i32) {
    let count = |x: f64| {
        let v = libm::round(x / MOTOR_M_PER_COUNT).clamp(0.0, f64::from(V2_HOME_COUNTS));
        #[allow(clippy::cast_possible_truncation)]
        let v = v as i32;
        v
    };
    let (v1, mut v2) = (count(c.x1), count(c.x2));
    v2 = v2.clamp(v1, v1.saturating_add(max_span.max(0)));
    (v1, v2.min(V2_HOME_COUNTS))
}
