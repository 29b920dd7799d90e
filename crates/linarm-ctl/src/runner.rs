//! One session runner: everything between "run this exercise on that device" and the summary.
//!
//! The `linarm run` command, the Python `run_exercise` and any integrator call
//! [`run_exercise`]: it validates the request against the device's limits ([`ExerciseSpec::validate`],
//! [`RunOptions::validate`]), sets up the controller, the safety stage (with the state watchdog
//! asked for) and the crash-safe log (created and fsynced *before* homing: an fsync can outlast the
//! device's 50 ms watchdog), homes the device, sets the simulated patient if the device is a
//! simulator, runs the exercise and closes the log. Every exit is a safe stop (the session's run
//! guard), and the stop flag (Ctrl-C) ends homing or the run safely.
//!
//! # Limits on the request (and why)
//! * start and goal in [[`HANDLE_SAFE_MIN_M`], [`HANDLE_SAFE_MAX_M`]] = the handle's 600 mm stroke
//!   [0.1, 0.7] m less 50 mm at each end: room for the handle's deflection under the patient's
//!   force and the corrective corridor, and the handle stays off its end-stroke switches;
//!   |goal − start| ≥ 10 mm.
//! * k_d in [0, [`MAX_K_D`]] N/m: the prototype's spring is at most 0.98 N/mm; requests the device
//!   cannot render are clamped by the controller and reported, but not beyond this.
//! * reps in [1, [`MAX_REPS`]], t_move in [0.3, 30] s, rest in [0, 60] s, lead-in in [0, 10] s,
//!   the corridor in [0, 0.1] m, and the whole exercise at most [`MAX_SESSION_S`] (an hour: a
//!   therapy session, and a bounded record).
//! * the host's state watchdog in [[`STATE_WATCHDOG_RANGE_S`]] (3 ms … 1 s): finite; it cannot be
//!   switched off.
//! * the baud rate must carry [`MIN_STATE_RATE_HZ`] states per second ([`check_baud`]).

use crate::controller::Controller;
use crate::device::Device;
use crate::error::{LinarmError, Result};
use crate::exercise::{Exercise, ExerciseParams, PointToPoint};
use crate::link::FORBIDDEN_BAUD;
use crate::protocol::{msg_type, Message, HEADER_LEN};
use crate::rt_loop::Clock;
use crate::safety::{Limits, Safety};
use crate::session::{Session, SessionConfig, SessionSummary, TickReport};
use crate::session_log::{LogOptions, LogStats, SessionLog};
use crate::sim::{PatientModel, ReachingProfile};
use crate::types::Mode;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Lowest start/goal position of an exercise. Unit: \[m\].
pub const HANDLE_SAFE_MIN_M: f64 = 0.15;
/// Highest start/goal position of an exercise. Unit: \[m\].
pub const HANDLE_SAFE_MAX_M: f64 = 0.65;
/// Highest desired stiffness accepted. Unit: \[N/m\].
pub const MAX_K_D: f64 = 1000.0;
/// Most repetitions in one session.
pub const MAX_REPS: u32 = 1000;
/// Longest exercise. Unit: \[s\].
pub const MAX_SESSION_S: f64 = 3600.0;
/// Shortest and longest host state watchdog. Unit: \[s\].
pub const STATE_WATCHDOG_RANGE_S: (f64, f64) = (0.003, 1.0);
/// The state rate the controller needs at least (a 5 ms period). Unit: \[Hz\].
pub const MIN_STATE_RATE_HZ: f64 = 200.0;
/// Highest baud rate accepted. Unit: \[bit/s\].
pub const MAX_BAUD: u32 = 12_000_000;
/// The usual serial rates, for naming one that works. Unit: \[bit/s\].
const STANDARD_BAUDS: [u32; 6] = [115_200, 230_400, 460_800, 921_600, 1_000_000, 2_000_000];

fn in_range(
    name: &'static str,
    value: f64,
    (min, max): (f64, f64),
    unit: &'static str,
    why: &'static str,
) -> Result<()> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(LinarmError::OutOfRange {
            name,
            value,
            min,
            max,
            unit,
            why,
        })
    }
}

/// The largest state frame on the wire (header, payload, CRC, one COBS code byte per 254 and the
/// delimiter). Unit: \[byte\].
pub fn state_frame_bytes() -> u32 {
    let body = HEADER_LEN + Message::payload_len(msg_type::STATE).unwrap_or(0) + 2;
    u32::try_from(body + body.div_ceil(254) + 1).unwrap_or(u32::MAX)
}

/// Whether `baud` can carry the [`MIN_STATE_RATE_HZ`] state stream (8N1: 10 bits per byte, with
/// the 50 % margin the link keeps): refuses 1200 (it resets an Arduino Due), 0, rates above
/// [`MAX_BAUD`], and rates too low, naming the lowest that works.
pub fn check_baud(baud: u32) -> Result<()> {
    if baud == FORBIDDEN_BAUD {
        return Err(LinarmError::ForbiddenBaud { baud });
    }
    if baud > MAX_BAUD {
        return Err(LinarmError::BaudOutOfRange {
            baud,
            min: 1,
            max: MAX_BAUD,
        });
    }
    let frame = state_frame_bytes();
    let bits_per_state = f64::from(frame) * 10.0 * 1.5;
    let max_rate_hz = f64::from(baud) / bits_per_state;
    if max_rate_hz < MIN_STATE_RATE_HZ {
        // The lowest standard rate that carries it (the exact bound, if none does).
        let exact = (MIN_STATE_RATE_HZ * bits_per_state).ceil() as u32;
        let min_baud = STANDARD_BAUDS
            .into_iter()
            .find(|&b| b >= exact)
            .unwrap_or(exact);
        return Err(LinarmError::BaudTooLow {
            baud,
            frame_bytes: frame,
            max_rate_hz,
            needed_hz: MIN_STATE_RATE_HZ,
            min_baud,
        });
    }
    Ok(())
}

/// The exercises LINarm runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ExerciseKind {
    /// Start → goal, hold 0.3 s, back, rest.
    #[default]
    Reaching,
    /// Table → mouth (1.2 t_move), hold 1 s, back (t_move), rest.
    HandToMouth,
}

impl ExerciseKind {
    /// The name in logs, on the command line and in Python (`hand_to_mouth`).
    pub fn name(self) -> &'static str {
        match self {
            ExerciseKind::Reaching => "reaching",
            ExerciseKind::HandToMouth => "hand_to_mouth",
        }
    }
}

impl std::str::FromStr for ExerciseKind {
    type Err = LinarmError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "reaching" => Ok(Self::Reaching),
            "hand_to_mouth" | "hand-to-mouth" => Ok(Self::HandToMouth),
            _ => Err(LinarmError::UnknownExercise { name: s.to_owned() }),
        }
    }
}

/// What to run: an exercise, in SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExerciseSpec {
    /// Which exercise.
    pub kind: ExerciseKind,
    /// Mode (Nelson §5 along LINarm's axis).
    pub mode: Mode,
    /// Desired stiffness. Unit: \[N/m\].
    pub k_d: f64,
    /// Repetitions.
    pub reps: u32,
    /// Start of the movement on the rail (the table, for hand-to-mouth). Unit: \[m\].
    pub start: f64,
    /// Goal of the movement (the mouth). Unit: \[m\].
    pub goal: f64,
    /// Duration of one movement. Unit: \[s\].
    pub t_move: f64,
    /// Corrective mode's corridor half-width. Unit: \[m\].
    pub corridor: f64,
    /// Rest at the start after each repetition. Unit: \[s\].
    pub rest: f64,
    /// Hold before the first movement. Unit: \[s\].
    pub lead_in: f64,
}

impl Default for ExerciseSpec {
    /// Reaching 0.33 → 0.48 m in 1.5 s, assistive at 200 N/m, 3 repetitions.
    fn default() -> Self {
        Self {
            kind: ExerciseKind::Reaching,
            mode: Mode::Assistive,
            k_d: 200.0,
            reps: 3,
            start: 0.33,
            goal: 0.48,
            t_move: 1.5,
            corridor: 0.02,
            rest: 0.3,
            lead_in: 1.0,
        }
    }
}

impl ExerciseSpec {
    /// Checks every field against the limits of the module docs; the error names the value and
    /// the limit.
    pub fn validate(&self) -> Result<()> {
        let rail = (HANDLE_SAFE_MIN_M, HANDLE_SAFE_MAX_M);
        let why_rail = "the handle stroke [0.1, 0.7] m less a 50 mm margin at each end";
        in_range("start", self.start, rail, "m", why_rail)?;
        in_range("goal", self.goal, rail, "m", why_rail)?;
        in_range(
            "|goal - start|",
            (self.goal - self.start).abs(),
            (0.01, HANDLE_SAFE_MAX_M - HANDLE_SAFE_MIN_M),
            "m",
            "a movement of at least 10 mm",
        )?;
        in_range(
            "k_d",
            self.k_d,
            (0.0, MAX_K_D),
            "N/m",
            "the prototype's spring is at most 0.98 N/mm",
        )?;
        in_range(
            "reps",
            f64::from(self.reps),
            (1.0, f64::from(MAX_REPS)),
            "",
            "a bounded session",
        )?;
        in_range(
            "t_move",
            self.t_move,
            (0.3, 30.0),
            "s",
            "a movement a patient can follow",
        )?;
        in_range(
            "corridor",
            self.corridor,
            (0.0, 0.1),
            "m",
            "within the handle's reach",
        )?;
        in_range("rest", self.rest, (0.0, 60.0), "s", "a bounded session")?;
        in_range(
            "lead_in",
            self.lead_in,
            (0.0, 10.0),
            "s",
            "a bounded session",
        )?;
        in_range(
            "exercise duration",
            self.duration(),
            (0.0, MAX_SESSION_S),
            "s",
            "an hour at most per session",
        )?;
        Ok(())
    }

    /// The whole exercise's duration (lead-in included). Unit: \[s\].
    pub fn duration(&self) -> f64 {
        let rep = match self.kind {
            ExerciseKind::Reaching => 2.0 * self.t_move + 0.3 + self.rest,
            ExerciseKind::HandToMouth => 2.2 * self.t_move + 1.0 + self.rest,
        };
        self.lead_in + f64::from(self.reps) * rep
    }

    /// The exercise's parameters.
    pub fn params(&self) -> ExerciseParams {
        ExerciseParams {
            mode: self.mode,
            k_d: self.k_d,
            corridor: self.corridor,
            reps: self.reps,
            rest: self.rest,
            lead_in: self.lead_in,
        }
    }

    /// Validates and builds the exercise.
    pub fn build(&self) -> Result<PointToPoint> {
        self.validate()?;
        match self.kind {
            ExerciseKind::Reaching => {
                PointToPoint::reaching(self.start, self.goal, self.t_move, 0.3, self.params())
            }
            ExerciseKind::HandToMouth => {
                PointToPoint::hand_to_mouth(self.start, self.goal, self.t_move, self.params())
            }
        }
    }
}

/// The hand on a simulated device's handle (ignored on real hardware).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PatientSpec {
    /// Hand off the handle.
    Free,
    /// A hand following the exercise's movement profile through an arm impedance.
    Reaching {
        /// Arm stiffness. Unit: \[N/m\].
        k: f64,
        /// Arm damping. Unit: \[N·s/m\].
        c: f64,
    },
}

impl Default for PatientSpec {
    /// A reaching hand with a 300 N/m, 10 N·s/m arm.
    fn default() -> Self {
        PatientSpec::Reaching { k: 300.0, c: 10.0 }
    }
}

impl PatientSpec {
    /// The simulator's patient model for `spec`, the movement starting at simulated time `t0` \[s\].
    pub fn model(&self, spec: &ExerciseSpec, t0: f64) -> PatientModel {
        match *self {
            PatientSpec::Free => PatientModel::Free,
            PatientSpec::Reaching { k, c } => PatientModel::Reaching {
                profile: ReachingProfile {
                    start_m: spec.start,
                    end_m: spec.goal,
                    duration_s: spec.t_move,
                    rest_s: 0.3,
                    t0_s: t0,
                },
                k,
                c,
            },
        }
    }
}

/// How to run it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// The host's state watchdog: the session stops when no state arrived for this long. Within
    /// [`STATE_WATCHDOG_RANGE_S`]. Unit: \[s\].
    pub state_watchdog: f64,
    /// Homing must finish within this. Unit: \[s\].
    pub homing_timeout: f64,
    /// The session log (a crash-safe CSV), if any.
    pub log: Option<PathBuf>,
    /// Who runs it, for the log (e.g. "linarm 0.1.0").
    pub program: String,
    /// The simulated patient (simulated devices only).
    pub patient: PatientSpec,
    /// Set-point mode (protocol v3): stream set-points at this rate and let the device's own loop
    /// render them — within [`SETPOINT_RATE_RANGE_HZ`]; `None` is the host-closed TARGETS mode at the
    /// state rate (research). In set-point mode the host's state watchdog is at least
    /// [`SETPOINT_STATE_WATCHDOG_S`], the session tolerates lost state frames and the device-time
    /// jump across them (the device closes the loop), and the device must have been connected with a command watchdog longer than the
    /// host's stalls ([`SETPOINT_COMMAND_WATCHDOG_MS`]).
    pub setpoint_rate_hz: Option<f64>,
}

/// Set-point rates the runner accepts (the host streams at 50–100 Hz). Unit: \[Hz\].
pub const SETPOINT_RATE_RANGE_HZ: (f64, f64) = (50.0, 100.0);
/// The host's smallest state watchdog in set-point mode: longer than the device's set-point
/// watchdog (500 ms), so a stalled host learns of a long stall from the device. Unit: \[s\].
pub const SETPOINT_STATE_WATCHDOG_S: f64 = 1.0;
/// The command watchdog a host in set-point mode asks for in its hello (`LinkConfig::watchdog_ms`):
/// longer than its stalls, so a stall ramps the device to passive instead of disabling it.
/// Unit: \[ms\].
pub const SETPOINT_COMMAND_WATCHDOG_MS: u16 = 2000;

impl Default for RunOptions {
    /// A 25 ms state watchdog, 60 s homing, no log, a reaching patient.
    fn default() -> Self {
        Self {
            state_watchdog: 0.025,
            homing_timeout: 60.0,
            log: None,
            program: format!("linarm-ctl {}", env!("CARGO_PKG_VERSION")),
            patient: PatientSpec::default(),
            setpoint_rate_hz: None,
        }
    }
}

impl RunOptions {
    /// Checks the watchdog and the homing timeout.
    pub fn validate(&self) -> Result<()> {
        in_range(
            "state watchdog",
            self.state_watchdog,
            STATE_WATCHDOG_RANGE_S,
            "s",
            "finite, and it cannot be switched off",
        )?;
        in_range(
            "homing timeout",
            self.homing_timeout,
            (1.0, 600.0),
            "s",
            "homing takes about 7 s",
        )?;
        if let PatientSpec::Reaching { k, c } = self.patient {
            in_range("patient k", k, (0.0, 1e5), "N/m", "a human arm")?;
            in_range("patient c", c, (0.0, 1e4), "N·s/m", "a human arm")?;
        }
        if let Some(rate) = self.setpoint_rate_hz {
            in_range(
                "set-point rate",
                rate,
                SETPOINT_RATE_RANGE_HZ,
                "Hz",
                "the host streams set-points at 50–100 Hz",
            )?;
        }
        Ok(())
    }
}

/// What [`run_exercise`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// The session's summary (how it ended, counters, answers, timing).
    pub summary: SessionSummary,
    /// The log's statistics, if a log was written.
    pub log: Option<LogStats>,
}

/// Runs `spec` on `device`: validate, log (before homing), home, patient (simulators), run, close
/// the log. `clock` paces it (a `MonotonicClock` in real time, a `SimClock` in lockstep);
/// `stop` stops homing or the run safely when raised (Ctrl-C); `on_tick` sees every tick after
/// the write (outside the time-critical part).
///
/// # Errors
/// Invalid `spec` or `opts` before anything moves; the log's creation; homing (timeout, a fault,
/// the stop flag: [`LinarmError::Stopped`]). A fault during the run is not an error: it is the
/// summary's `end`.
pub fn run_exercise<D: Device, C: Clock>(
    device: D,
    clock: &mut C,
    spec: &ExerciseSpec,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
    on_tick: &mut dyn FnMut(&TickReport),
) -> Result<RunOutcome> {
    spec.validate()?;
    opts.validate()?;
    let mut ex = spec.build()?;
    let period = device.state_period().as_secs_f64();
    let limits = match opts.setpoint_rate_hz {
        None => Limits {
            state_timeout: Some(opts.state_watchdog),
            ..Limits::linarm_prototype()
        },
        Some(_) => Limits {
            state_timeout: Some(opts.state_watchdog.max(SETPOINT_STATE_WATCHDOG_S)),
            // The device closes the loop: states lost while the host stalls (its transmit buffer
            // and the pty drop what the host does not read) are counted, not fatal, and so is the
            // forward jump of device time across them (it must still strictly increase).
            max_seq_gap: None,
            max_device_time_skew: None,
            ..Limits::linarm_prototype()
        },
    };
    let session_cfg = match opts.setpoint_rate_hz {
        None => SessionConfig::default(),
        Some(rate) => SessionConfig {
            period: 1.0 / rate,
            setpoint_mode: true,
            ..SessionConfig::default()
        },
    };
    let ctl = Controller::linarm_prototype()?;
    let log = match &opts.log {
        Some(path) => {
            let unix = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let meta = [
                ("program", opts.program.clone()),
                ("exercise", spec.kind.name().to_owned()),
                ("mode", spec.mode.name().to_owned()),
                ("k_d_npm", spec.k_d.to_string()),
                ("reps", spec.reps.to_string()),
                ("start_m", spec.start.to_string()),
                ("goal_m", spec.goal.to_string()),
                ("t_move_s", spec.t_move.to_string()),
                ("state_watchdog_s", opts.state_watchdog.to_string()),
                ("state_period_s", period.to_string()),
                (
                    "control",
                    opts.setpoint_rate_hz.map_or_else(
                        || "targets (host-closed loop)".to_owned(),
                        |r| format!("set-point mode at {r} Hz (device-closed loop)"),
                    ),
                ),
                ("device", device.describe()),
                ("controller", format!("{:?}", ctl.config())),
                ("limits", format!("{limits:?}")),
                ("unix_time_s", unix.to_string()),
            ];
            Some(SessionLog::create(path, &meta, LogOptions::default())?)
        }
        None => None,
    };
    let mut s = Session::new(device, ctl, Safety::new(limits), session_cfg)?.with_stop_flag(stop);
    if let Some(log) = log {
        s = s.with_log(log);
    }
    if let Err(e) = s.home(clock, opts.homing_timeout) {
        // The log says why the session never started, and is closed.
        let _ = s.finish_log();
        return Err(e);
    }
    let lead_in = spec.lead_in;
    let patient = opts.patient;
    s.device_mut().with_simulator(&mut |sim| {
        let t0 = sim.now().as_secs_f64() + lead_in;
        sim.set_patient(patient.model(spec, t0));
    });
    let summary = s.run(&mut ex, clock, |r, _| on_tick(r));
    let log = s.finish_log();
    let summary = summary?;
    Ok(RunOutcome { summary, log: log? })
}

/// The exercise's reference total (for progress bars): [`Exercise::duration`].
pub fn exercise_duration(spec: &ExerciseSpec) -> f64 {
    spec.build().map_or(spec.duration(), |e| e.duration())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goals_off_the_rail_are_refused_with_the_limit() {
        for goal in [5.0, -0.5, 1e308, f64::NAN, 0.66, 0.14] {
            let spec = ExerciseSpec {
                goal,
                ..ExerciseSpec::default()
            };
            match spec.validate() {
                Err(LinarmError::OutOfRange { name, min, max, .. }) => {
                    assert_eq!(name, "goal");
                    assert_eq!((min, max), (HANDLE_SAFE_MIN_M, HANDLE_SAFE_MAX_M));
                }
                other => panic!("goal {goal}: {other:?}"),
            }
        }
        assert!(ExerciseSpec::default().validate().is_ok());
    }

    #[test]
    fn reps_and_duration_are_bounded() {
        let spec = ExerciseSpec {
            reps: 1_000_000,
            ..ExerciseSpec::default()
        };
        assert!(matches!(
            spec.validate(),
            Err(LinarmError::OutOfRange { name: "reps", .. })
        ));
        let spec = ExerciseSpec {
            reps: 1000,
            t_move: 30.0,
            ..ExerciseSpec::default()
        };
        assert!(matches!(
            spec.validate(),
            Err(LinarmError::OutOfRange {
                name: "exercise duration",
                ..
            })
        ));
        for k_d in [1e9, -1.0, f64::INFINITY] {
            let spec = ExerciseSpec {
                k_d,
                ..ExerciseSpec::default()
            };
            assert!(spec.validate().is_err(), "k_d {k_d}");
        }
    }

    #[test]
    fn watchdogs_must_be_finite_and_in_range() {
        for w in [f64::NAN, f64::INFINITY, 0.0, -1.0, 0.002, 1.5] {
            let o = RunOptions {
                state_watchdog: w,
                ..RunOptions::default()
            };
            assert!(
                matches!(
                    o.validate(),
                    Err(LinarmError::OutOfRange {
                        name: "state watchdog",
                        ..
                    })
                ),
                "watchdog {w}"
            );
        }
        assert!(RunOptions::default().validate().is_ok());
    }

    #[test]
    fn bauds_must_carry_the_state_stream() {
        assert!(matches!(
            check_baud(9600),
            Err(LinarmError::BaudTooLow { .. })
        ));
        assert!(matches!(
            check_baud(1200),
            Err(LinarmError::ForbiddenBaud { .. })
        ));
        assert!(check_baud(0).is_err());
        for ok in [230_400, 460_800, 1_000_000] {
            assert!(check_baud(ok).is_ok(), "{ok}");
        }
        // v3's 40-byte state frames at 200 Hz with 50 % margin need 120 000 baud.
        assert!(check_baud(115_200).is_err());
        // The refusal names a standard baud rate that is accepted.
        if let Err(LinarmError::BaudTooLow { min_baud, .. }) = check_baud(57_600) {
            assert_eq!(min_baud, 230_400);
            assert!(check_baud(min_baud).is_ok());
        } else {
            panic!("57 600 baud should be too low");
        }
        // The exact bound: 200 states/s of the state frame with 50 % margin, 10 bits per byte.
        let exact = (MIN_STATE_RATE_HZ * f64::from(state_frame_bytes()) * 15.0).ceil() as u32;
        assert!(check_baud(exact).is_ok());
        assert!(check_baud(exact - 1).is_err());
    }
}
