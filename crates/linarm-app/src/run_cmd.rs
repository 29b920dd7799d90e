//! `linarm run`: one exercise through the session runner, with a progress bar.

use crate::common::{connect_with_watchdog, embedded_sim};
use linarm_ctl::runner::SETPOINT_COMMAND_WATCHDOG_MS;

/// The rate at which `linarm run` streams set-points in set-point mode. Unit: \[Hz\].
const SETPOINT_RATE_HZ: f64 = 100.0;
use crate::{stop_on_signals, Cmd, KindArg, ModeArg, PatientKind, SIGNAL};
use indicatif::{ProgressBar, ProgressStyle};
use linarm_ctl::rt_loop::{setup_realtime, RtPolicy};
use linarm_ctl::{
    run_exercise, ExerciseKind, ExerciseSpec, LinarmError, LinkConfig, Mode, MonotonicClock,
    PatientSpec, RealtimeSimDevice, RunOptions, RunOutcome, SessionEnd, SessionSummary, SimClock,
    SimConfig, SimDevice, TickReport,
};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;

struct Live {
    bar: ProgressBar,
    every: u64,
    n: u64,
    reps: u32,
}

impl Live {
    fn new(duration_s: f64, reps: u32) -> Self {
        let bar = ProgressBar::new((duration_s * 10.0).ceil() as u64);
        let style = ProgressStyle::with_template("{bar:30} {percent:>3}% {elapsed_precise} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        Self {
            bar,
            every: 50,
            n: 0,
            reps,
        }
    }
    fn tick(&mut self, r: &TickReport) {
        self.n += 1;
        if self.n % self.every != 0 {
            return;
        }
        self.bar.set_position((r.t * 10.0) as u64);
        let x = r.measured.map_or(f64::NAN, |m| m.x_m);
        self.bar.set_message(format!(
            "rep {}/{}  x {:.3} m  f {:+5.1} N  k {:5.0} N/m (k_q {:4.0}, k_c {:5.0})",
            r.progress.rep,
            self.reps,
            x,
            r.telemetry.force,
            r.telemetry.k_d,
            r.telemetry.k_q,
            r.telemetry.k_c
        ));
    }
}

fn end_text(end: &SessionEnd) -> &'static str {
    match end {
        SessionEnd::Completed => "completed",
        SessionEnd::TimeLimit => "time limit reached",
        SessionEnd::Stopped => "stopped by the operator",
        SessionEnd::Faulted(_) => "fault",
    }
}

fn print_summary(s: &SessionSummary) {
    outln!("end: {}", end_text(&s.end));
    if let Some(f) = s.fault() {
        outln!("fault: {} — {f} (latched: re-enable explicitly)", f.name());
        if let Some(e) = &s.link_error {
            outln!("link error: {e}");
        }
    }
    outln!(
        "reps {}  duration {:.2} s  ticks {}  states {}  ticks without state {}",
        s.reps,
        s.duration,
        s.ticks,
        s.states,
        s.ticks_without_state
    );
    outln!(
        "max |force| {:.1} N  stiffness clamped {} ticks  reach clamped {} ticks",
        s.max_force,
        s.stiffness_clamped_ticks,
        s.reach_clamped_ticks
    );
    outln!(
        "safety: {} trips, {} position clamps, {} rate limits",
        s.safety.trips,
        s.safety.position_clamps,
        s.safety.rate_limits
    );
    let a = &s.answers;
    let nacks: Vec<String> = a
        .nacks_by_reason
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(code, n)| {
            let name = u8::try_from(code)
                .ok()
                .and_then(linarm_ctl::protocol::NackReason::from_u8)
                .map_or_else(|| format!("reason {code}"), |r| format!("{r:?}"));
            format!("{name} {n}")
        })
        .collect();
    outln!(
        "device answers: {} NACKs{}  {} fault reports  {} sequence gaps ({} frames lost)  {} late states  worst state age {:.1} ms",
        a.nacks(),
        if nacks.is_empty() {
            String::new()
        } else {
            format!(" ({})", nacks.join(", "))
        },
        a.fault_reports,
        a.seq_gaps,
        a.frames_lost,
        a.late_states,
        a.worst_state_age * 1e3
    );
    outln!("timing: {}", s.jitter);
    if let Some(p) = &s.log_path {
        outln!("log: {}", p.display());
    }
}

pub fn cmd_run(cmd: &Cmd) -> Result<ExitCode, LinarmError> {
    let Cmd::Run {
        port,
        exercise,
        mode,
        k_d,
        reps,
        start,
        goal,
        t_move,
        corridor,
        log,
        watchdog_ms,
        patient,
        lockstep,
        targets,
    } = cmd
    else {
        return Ok(ExitCode::FAILURE);
    };
    let spec = ExerciseSpec {
        kind: match exercise {
            KindArg::Reaching => ExerciseKind::Reaching,
            KindArg::HandToMouth => ExerciseKind::HandToMouth,
        },
        mode: match mode {
            ModeArg::Passive => Mode::Passive,
            ModeArg::Assistive => Mode::Assistive,
            ModeArg::Resistive => Mode::Resistive,
            ModeArg::Corrective => Mode::Corrective,
        },
        k_d: *k_d,
        reps: *reps,
        start: *start,
        goal: *goal,
        t_move: *t_move,
        corridor: *corridor,
        ..ExerciseSpec::default()
    };
    let log_path = log.clone().unwrap_or_else(|| {
        let t = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        PathBuf::from(format!("linarm-{t}.csv"))
    });
    let opts = RunOptions {
        state_watchdog: watchdog_ms * 1e-3,
        log: Some(log_path.clone()),
        program: format!("linarm {}", env!("CARGO_PKG_VERSION")),
        patient: match patient {
            PatientKind::Free => PatientSpec::Free,
            PatientKind::Reaching => PatientSpec::default(),
        },
        setpoint_rate_hz: (!*targets).then_some(SETPOINT_RATE_HZ),
        ..RunOptions::default()
    };
    // Set-point mode asks the device for a command watchdog longer than a host stall.
    let cmd_watchdog_ms = if *targets {
        0
    } else {
        SETPOINT_COMMAND_WATCHDOG_MS
    };
    // Bad requests are refused before anything is opened or moves.
    spec.validate()?;
    opts.validate()?;
    let stop = stop_on_signals();
    let rt = setup_realtime(RtPolicy::BestEffort, 80)?;
    let mut live = Live::new(spec.duration(), spec.reps);
    errln!(
        "running {} ({} reps, log {}); Ctrl-C stops safely",
        spec.kind.name(),
        spec.reps,
        log_path.display()
    );
    let mut on_tick = |r: &TickReport| live.tick(r);
    let outcome: RunOutcome = match (&port.port, lockstep) {
        (None, true) => {
            let dev = SimDevice::new(
                SimConfig {
                    baud: port.baud,
                    ..SimConfig::default()
                },
                |p| LinkConfig {
                    baud: port.baud,
                    watchdog_ms: cmd_watchdog_ms,
                    ..LinkConfig::new(p)
                },
            )?;
            let mut clock = SimClock::new();
            clock.advance_to(u64::try_from(dev.now().as_nanos()).unwrap_or(0));
            run_exercise(dev, &mut clock, &spec, &opts, stop, &mut on_tick)?
        }
        (None, false) => {
            let rt_sim = embedded_sim(port.baud)?;
            errln!("embedded simulator at {}", rt_sim.port_path().display());
            let link = connect_with_watchdog(
                rt_sim.port_path().to_path_buf(),
                port.baud,
                cmd_watchdog_ms,
            )?;
            let dev = RealtimeSimDevice::new(link, &rt_sim);
            let r = run_exercise(dev, &mut MonotonicClock, &spec, &opts, stop, &mut on_tick);
            let _ = rt_sim.stop();
            r?
        }
        (Some(p), _) => {
            let link = connect_with_watchdog(p.clone(), port.baud, cmd_watchdog_ms)?;
            run_exercise(link, &mut MonotonicClock, &spec, &opts, stop, &mut on_tick)?
        }
    };
    live.bar.finish_and_clear();
    if let Some(st) = outcome.log {
        if st.dropped > 0 {
            errln!("warning: {} log records dropped", st.dropped);
        }
    }
    if !rt.sched_fifo {
        errln!(
            "note: running without SCHED_FIFO (errno {}); timing is best effort",
            rt.fifo_errno
        );
    }
    let summary = outcome.summary;
    print_summary(&summary);
    let sig = SIGNAL.load(Ordering::SeqCst);
    Ok(if summary.fault().is_some() {
        ExitCode::from(2)
    } else if summary.end == SessionEnd::Stopped || sig != 0 {
        errln!("interrupted (signal {sig}): safe command sent, device disabled, log synced");
        ExitCode::from(u8::try_from(128 + sig).unwrap_or(130))
    } else {
        ExitCode::SUCCESS
    })
}
