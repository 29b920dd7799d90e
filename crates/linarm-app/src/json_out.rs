//! `--json` output of the `linarm` commands: one document per command, stable field names
//! (`docs/cli.md`), SI units in the names, non-finite numbers as `null`.

use linarm_ctl::link::LinkStats;
use linarm_ctl::protocol::{HelloAck, NackReason};
use linarm_ctl::{Measured, SessionEnd, SessionSummary};
use serde_json::{json, Value};

/// The device's limit switches, in the order of `Measured::switches`.
pub const SWITCH_NAMES: [&str; 6] = [
    "V1_HOME",
    "V2_HOME",
    "HANDLE_MIN",
    "HANDLE_MAX",
    "HANDLE_INDEX",
    "SPRING_END",
];

/// Prints a document on standard output (pretty).
pub fn print(v: &Value) {
    outln!(
        "{}",
        serde_json::to_string_pretty(v).unwrap_or_else(|_| "null".to_owned())
    );
}

/// A device state.
pub fn measured(m: &Measured) -> Value {
    let s = m.status;
    json!({
        "t_s": m.t,
        "x1_m": m.x1,
        "x2_m": m.x2,
        "handle_m": m.x_m,
        "l_q_m": m.l_q(),
        "d_q_m": m.d_q(),
        "homed": s.homed,
        "enabled": s.enabled,
        "estop": s.estop,
        "fault": s.fault.then(|| linarm_ctl::Fault::DeviceFault { code: s.fault_code }.to_string()),
        "fault_code": s.fault_code,
        "switches_closed": SWITCH_NAMES
            .iter()
            .zip(m.switches)
            .filter_map(|(n, on)| on.then_some(*n))
            .collect::<Vec<_>>(),
    })
}

/// The device's handshake answer.
pub fn hello(a: &HelloAck) -> Value {
    json!({
        "protocol_version": a.protocol_version,
        "firmware_version": format!("{}.{}", a.firmware_version >> 8, a.firmware_version & 0xFF),
        "boot_id": a.boot_id,
        "watchdog_s": f64::from(a.watchdog_ms) * 1e-3,
        "state_period_s": f64::from(a.state_period_us) * 1e-6,
    })
}

/// The link's counters.
pub fn link_stats(st: &LinkStats) -> Value {
    json!({
        "states_received": st.states_rx,
        "states_lost": st.states_lost,
        "bad_frames": st.bad_frames,
        "reopens": st.reopens,
    })
}

/// How a session ended, as a word.
pub fn end_name(end: &SessionEnd) -> &'static str {
    match end {
        SessionEnd::Completed => "completed",
        SessionEnd::TimeLimit => "time_limit",
        SessionEnd::Stopped => "stopped",
        SessionEnd::Faulted(_) => "fault",
    }
}

/// The NACK counts by reason name (reasons that occurred only).
pub fn nacks_by_reason(counts: &[u64]) -> Vec<(String, u64)> {
    counts
        .iter()
        .enumerate()
        .filter(|(_, n)| **n > 0)
        .map(|(code, n)| {
            let name = u8::try_from(code)
                .ok()
                .and_then(NackReason::from_u8)
                .map_or_else(|| format!("reason {code}"), |r| r.name().to_owned());
            (name, *n)
        })
        .collect()
}

/// A session's summary.
pub fn summary(s: &SessionSummary) -> Value {
    let a = &s.answers;
    let j = &s.jitter;
    json!({
        "end": end_name(&s.end),
        "fault": s.fault().map(|f| json!({"name": f.name(), "text": f.to_string()})),
        "link_error": s.link_error,
        "reps": s.reps,
        "duration_s": s.duration,
        "ticks": s.ticks,
        "states": s.states,
        "ticks_without_state": s.ticks_without_state,
        "max_force_n": s.max_force,
        "stiffness_clamped_ticks": s.stiffness_clamped_ticks,
        "reach_clamped_ticks": s.reach_clamped_ticks,
        "safety": {
            "trips": s.safety.trips,
            "position_clamps": s.safety.position_clamps,
            "rate_limits": s.safety.rate_limits,
        },
        "answers": {
            "nacks": a.nacks(),
            "nacks_by_reason": nacks_by_reason(&a.nacks_by_reason)
                .into_iter()
                .map(|(n, c)| (n, Value::from(c)))
                .collect::<serde_json::Map<_, _>>(),
            "fault_reports": a.fault_reports,
            "sequence_gaps": a.seq_gaps,
            "frames_lost": a.frames_lost,
            "late_states": a.late_states,
            "worst_state_age_s": a.worst_state_age,
        },
        "timing": {
            "ticks": j.ticks,
            "missed": j.missed,
            "period_error_p50_s": j.period_error_p50,
            "period_error_p99_s": j.period_error_p99,
            "period_error_max_s": j.period_error_max,
            "lateness_p50_s": j.lateness_p50,
            "lateness_p99_s": j.lateness_p99,
            "lateness_max_s": j.lateness_max,
        },
        "log": s.log_path.as_ref().map(|p| p.display().to_string()),
    })
}
