//! Hardware in the loop: the firmware image (`firmware/qemu`: the `linarm-fw` core and the simulated
//! plant on QEMU's emulated Cortex-M3) against the `linarm` binary over QEMU's pty.
//!
//! Runs only with `LINARM_HIL_TEST=1` (`scripts/hil-test.sh`, called by `scripts/test.sh`, builds
//! the image first and sets it); without it each test says so and passes, because a plain
//! `cargo test` has no QEMU or image. The host is a child `linarm run` process, so it can be
//! stopped (SIGSTOP) like a descheduled program; QEMU is `scripts/firmware.sh qemu` in its own
//! process group, killed whole. Assertions are on the session summary's counters, the states and
//! the named faults, never on wall-clock tolerances.
//!
//! `linarm run` runs set-point mode by default (100 Hz set-points, the device closes the loop) and
//! the host-closed TARGETS mode with `--targets`; both are tested, TARGETS mode only with
//! `LINARM_HIL_TARGETS=1` as well (see `enabled_targets`). A set-point-mode test through the
//! host's `Link` in this process watches the device's own state words during the host's stops.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant};

fn enabled(test: &str) -> bool {
    let on = std::env::var_os("LINARM_HIL_TEST").is_some_and(|v| v == "1");
    if !on {
        eprintln!("{test}: skipped (set LINARM_HIL_TEST=1, as scripts/hil-test.sh does)");
    }
    on
}

/// The TARGETS-mode tests (the host closes the 1 kHz loop across the pty, the device's command
/// watchdog 50 ms): also `LINARM_HIL_TARGETS=1`. On this shared 2-core machine kind a loaded host
/// stalls past 50 ms often enough that they fail by design (measured: both failed at load 10, both
/// passed at load 8) — the reason set-point mode exists — so `scripts/hil-test.sh` leaves them out.
fn enabled_targets(test: &str) -> bool {
    if !enabled(test) {
        return false;
    }
    let on = std::env::var_os("LINARM_HIL_TARGETS").is_some_and(|v| v == "1");
    if !on {
        eprintln!("{test}: skipped (TARGETS mode on a loaded machine: set LINARM_HIL_TARGETS=1)");
    }
    on
}

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The QEMU device: `scripts/firmware.sh qemu` in its own process group; killed (whole group)
/// on drop.
struct Qemu {
    child: Child,
    pty: PathBuf,
}

impl Qemu {
    fn start() -> Self {
        let mut child = Command::new("bash")
            .arg(repo_root().join("scripts/firmware.sh"))
            .arg("qemu")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .process_group(0)
            .spawn()
            .expect("bash scripts/firmware.sh qemu");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let pty = PathBuf::from(line.trim());
        assert!(
            pty.starts_with("/dev/pts/"),
            "first line of `firmware.sh qemu` is not a pty: {line:?}"
        );
        Self { child, pty }
    }

    /// SIGKILL to QEMU and the script (the whole process group), as a power cut.
    fn kill(&mut self) {
        let pgid = self.child.id() as libc::pid_t;
        // SAFETY: signals a process group this test created.
        unsafe { libc::kill(-pgid, libc::SIGKILL) };
        let _ = self.child.wait();
    }
}

impl Drop for Qemu {
    fn drop(&mut self) {
        self.kill();
    }
}

/// `linarm run --port PTY` with a short reaching exercise (3 reps of 0.8 s movements) and its
/// session log's path.
fn linarm_run(pty: &Path, extra: &[&str]) -> (Command, PathBuf) {
    let log = std::env::temp_dir().join(format!(
        "linarm-hil-{}-{}.csv",
        std::process::id(),
        LOG_N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let _ = std::fs::remove_file(&log);
    let mut c = Command::new(env!("CARGO_BIN_EXE_linarm"));
    c.arg("run")
        .arg("--port")
        .arg(pty)
        .args(["--reps", "3", "--t-move", "0.8", "--mode", "assistive"])
        .arg("--log")
        .arg(&log)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    (c, log)
}

/// Waits until the session log holds `rows` tick records (the exercise is running, homing is
/// over); panics if the run ends first or after 120 s.
fn wait_exercising(child: &mut Child, log: &Path, rows: usize) {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut out = String::new();
            if let Some(mut o) = child.stdout.take() {
                let _ = std::io::Read::read_to_string(&mut o, &mut out);
            }
            if let Some(mut e) = child.stderr.take() {
                let _ = std::io::Read::read_to_string(&mut e, &mut out);
            }
            panic!("linarm run ended before its exercise ran: {st}\n{out}");
        }
        let n = std::fs::read_to_string(log)
            .map(|s| {
                s.lines()
                    .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
                    .count()
            })
            .unwrap_or(0);
        if n >= rows {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no exercise after 120 s"
        );
        sleep(Duration::from_millis(20));
    }
}

static LOG_N: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

/// The summary's numbers: `states N` and the like.
fn field(stdout: &str, key: &str) -> Option<u64> {
    let i = stdout.find(&format!("{key} "))?;
    stdout[i + key.len() + 1..]
        .split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// The number before `what` in `stdout` (`"0 NACKs"`, `"0 sequence gaps"`).
fn count_before(stdout: &str, what: &str) -> Option<u64> {
    let i = stdout.find(what)?;
    stdout[..i].trim_end().rsplit(' ').next()?.parse().ok()
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A whole 3-rep session's summary: completed, 3 reps, no fault, no NACK, no fault report.
fn assert_completed(out: &Output, min_states: u64) {
    let (stdout, stderr) = text(out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("end: completed"), "{stdout}");
    assert_eq!(field(&stdout, "reps"), Some(3), "{stdout}");
    assert!(!stdout.contains("fault:"), "{stdout}");
    let states = field(&stdout, "states").unwrap();
    assert!(states >= min_states, "states {states}\n{stdout}");
    assert_eq!(count_before(&stdout, "NACKs"), Some(0), "{stdout}");
    assert_eq!(count_before(&stdout, "fault reports"), Some(0), "{stdout}");
}

#[test]
fn a_three_rep_exercise_completes_in_set_point_mode_against_the_qemu_firmware() {
    if !enabled("a_three_rep_exercise_completes_in_set_point_mode_against_the_qemu_firmware") {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, _log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let out = cmd.output().unwrap();
    // 3 × (2 × 0.8 s + rests) ≈ 7.6 s at the host's 100 Hz.
    assert_completed(&out, 500);
}

#[test]
fn a_three_rep_exercise_completes_in_targets_mode_against_the_qemu_firmware() {
    if !enabled_targets("a_three_rep_exercise_completes_in_targets_mode_against_the_qemu_firmware")
    {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, _log) = linarm_run(&qemu.pty, &["--targets", "--watchdog-ms", "500"]);
    let out = cmd.output().unwrap();
    // ≈ 7.6 s of states at up to 1 kHz, whatever the host's scheduling lets through.
    assert_completed(&out, 2000);
}

#[test]
fn stopping_the_host_twice_for_300_ms_in_set_point_mode_still_completes_with_zero_faults() {
    if !enabled(
        "stopping_the_host_twice_for_300_ms_in_set_point_mode_still_completes_with_zero_faults",
    ) {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let mut host = cmd.spawn().unwrap();
    // Log rows come at the host's 100 Hz: stop 1.5 s and 4 s into the exercise.
    wait_exercising(&mut host, &log, 150);
    stop_host(&host, 300);
    wait_exercising(&mut host, &log, 400);
    stop_host(&host, 300);
    let out = host.wait_with_output().unwrap();
    // The device kept rendering: the session completes with no fault of either side.
    assert_completed(&out, 300);
}

#[test]
fn stopping_the_host_for_1_s_in_set_point_mode_ramps_the_device_to_passive_and_is_reported() {
    if !enabled(
        "stopping_the_host_for_1_s_in_set_point_mode_ramps_the_device_to_passive_and_is_reported",
    ) {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let mut host = cmd.spawn().unwrap();
    wait_exercising(&mut host, &log, 150);
    stop_host(&host, 1000);
    let out = host.wait_with_output().unwrap();
    let (stdout, stderr) = text(&out);
    // Past the device's 500 ms set-point watchdog: the device went passive (not a latched device
    // fault), the host names the set-point watchdog and ends the session safely.
    assert!(!out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("end: fault"), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("fault: setpoint_timeout"),
        "{stdout}\n{stderr}"
    );
}

#[test]
fn killing_qemu_mid_run_ends_the_host_safely_with_the_link_fault_named() {
    if !enabled("killing_qemu_mid_run_ends_the_host_safely_with_the_link_fault_named") {
        return;
    }
    let mut qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let mut host = cmd.spawn().unwrap();
    wait_exercising(&mut host, &log, 200);
    qemu.kill();
    let out = host.wait_with_output().unwrap();
    let (stdout, stderr) = text(&out);
    assert!(!out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("end: fault"), "{stdout}\n{stderr}");
    // The link fault, named, with the I/O error that caused it (EOF/EIO on the pty).
    assert!(stdout.contains("fault: link"), "{stdout}\n{stderr}");
    assert!(stdout.contains("link error:"), "{stdout}\n{stderr}");
}

/// SIGSTOP, `ms` milliseconds, SIGCONT to the host process.
fn stop_host(host: &Child, ms: u64) {
    let pid = host.id() as libc::pid_t;
    // SAFETY: signals a child this test spawned.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGSTOP) }, 0);
    sleep(Duration::from_millis(ms));
    // SAFETY: as above.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGCONT) }, 0);
}

#[test]
fn in_targets_mode_a_300_ms_host_stop_trips_the_device_command_watchdog() {
    // The host closes the loop over the link (protocol §4 TARGETS, the research mode): a host that
    // stops for longer than the device's 50 ms command watchdog loses the session, named.
    if !enabled_targets("in_targets_mode_a_300_ms_host_stop_trips_the_device_command_watchdog") {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--targets", "--watchdog-ms", "500"]);
    let mut host = cmd.spawn().unwrap();
    wait_exercising(&mut host, &log, 500);
    stop_host(&host, 300);
    let out = host.wait_with_output().unwrap();
    let (stdout, stderr) = text(&out);
    assert!(!out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("end: fault"), "{stdout}\n{stderr}");
    assert!(stdout.contains("fault: device_fault"), "{stdout}\n{stderr}");
    assert!(stdout.contains("WATCHDOG"), "{stdout}\n{stderr}");
}

// ---------------------------------------------------------------------------------------------
// Set-point mode (protocol v3), driven through the host's own `linarm_ctl::Link` in this process:
// the device's loop renders the set-points; "the host stopped" is this process sending nothing
// (it keeps reading, to watch the device). (`linarm run` drives TARGETS mode above.)

use linarm_ctl::protocol::{DeviceState, Faults, SetpointCmd, Status};
use linarm_ctl::{connect_realtime, Link, LinkConfig, LinkEvent};

/// What the set-point session saw.
#[derive(Debug, Default)]
struct SpReport {
    /// States received (newest per poll).
    states: u64,
    /// Sequence gaps the link counted, and device faults reported (FAULT frames).
    seq_gaps: u64,
    fault_events: Vec<Faults>,
    nacks: u64,
    /// Largest set-point age seen and whether SETPOINT_STALE was seen, per pause.
    pauses: Vec<(u16, bool)>,
    /// A latched fault or the loss of ENABLED/SETPOINT_MODE while set-points flowed.
    trouble: Vec<String>,
    /// The last state before the re-enable after the 1 s stop (set-points flowing again).
    before_reenable: Option<DeviceState>,
    /// The last state.
    last: Option<DeviceState>,
}

struct SpHost {
    link: Link,
    t0: Instant,
    rep: SpReport,
}

impl SpHost {
    fn now(&self) -> Duration {
        self.t0.elapsed()
    }

    /// Reads everything available; returns the newest new state.
    fn pump(&mut self) -> Option<DeviceState> {
        let now = self.now();
        // A stale link (no state for a few periods: QEMU descheduled) is not an error here; the
        // assertions are on the states and counters.
        let st = match self.link.latest_state(now) {
            Ok(s) => s,
            Err(linarm_ctl::LinarmError::Stale { .. }) => None,
            Err(e) => panic!("link: {e}"),
        };
        for e in self.link.take_events() {
            match e {
                LinkEvent::SeqGap { .. } => self.rep.seq_gaps += 1,
                LinkEvent::Fault(f) => self.rep.fault_events.push(f.faults),
                LinkEvent::Nack(..) => self.rep.nacks += 1,
                _ => {}
            }
        }
        if let Some(s) = st {
            self.rep.states += 1;
            self.rep.last = Some(s);
        }
        st
    }

    /// Polls for `d`, sending `tick` every `every` (or nothing), calling `watch` on each state.
    fn run_for(
        &mut self,
        d: Duration,
        every: Option<Duration>,
        mut tick: impl FnMut(&mut Link, f64),
        mut watch: impl FnMut(&DeviceState),
    ) {
        let end = Instant::now() + d;
        let mut next = Instant::now();
        while Instant::now() < end {
            if let Some(s) = self.pump() {
                watch(&s);
            }
            if let Some(every) = every {
                if Instant::now() >= next {
                    next += every;
                    let t = self.now().as_secs_f64();
                    tick(&mut self.link, t);
                }
            }
            sleep(Duration::from_millis(1));
        }
    }

    /// Waits (heartbeats every 10 ms) until a state satisfies `ok`, at most `limit`.
    fn wait_for(&mut self, limit: Duration, what: &str, ok: impl Fn(&DeviceState) -> bool) {
        let end = Instant::now() + limit;
        while Instant::now() < end {
            if let Some(s) = self.pump() {
                if ok(&s) {
                    return;
                }
                assert!(
                    s.faults.is_empty(),
                    "fault while waiting for {what}: {}",
                    s.faults.describe()
                );
            }
            self.link.heartbeat().unwrap();
            sleep(Duration::from_millis(10));
        }
        panic!("no {what} within {limit:?}; last state {:?}", self.rep.last);
    }
}

/// The exercise's set-point at host time `t`: assistive, k_d 200 N/m, the reference a
/// minimum-jerk reach 0.33 → 0.48 m and back in 0.8 s each, rests 0.3 s.
fn exercise_setpoint(t: f64) -> SetpointCmd {
    let (a, b, d, r) = (0.33, 0.48, 0.8, 0.3);
    let tau = t % (2.0 * (d + r));
    let mj = |s: f64| {
        let s = s.clamp(0.0, 1.0);
        s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
    };
    let x = if tau < d {
        a + (b - a) * mj(tau / d)
    } else if tau < d + r {
        b
    } else if tau < 2.0 * d + r {
        b + (a - b) * mj((tau - d - r) / d)
    } else {
        a
    };
    SetpointCmd::from_si(1, x, a, 200.0, 0.02, 0.0, 0.0).unwrap()
}

/// A set-point session on the device at `pty`: home, enable, 50 Hz set-points; after 1.5 s two
/// 300 ms pauses (1.5 s apart), then a 1 s pause, 1.5 s more set-points, ENABLE, 1 s more.
fn setpoint_session(pty: &Path) -> SpReport {
    // This thread is the host: real-time where allowed, as `linarm run` asks (best effort), so its
    // own scheduling on a loaded machine is not what the test measures.
    let _ = linarm_ctl::rt_loop::setup_realtime(linarm_ctl::rt_loop::RtPolicy::BestEffort, 80);
    let link = connect_realtime(LinkConfig {
        // The command watchdog still guards the link, longer than any pause here; the set-point
        // watchdog is the device's default (500 ms).
        watchdog_ms: 2000,
        setpoint_watchdog_ms: 0,
        liveness_periods: 1000,
        ..LinkConfig::new(pty)
    })
    .unwrap();
    let ack = link.hello_ack().unwrap();
    assert_eq!(ack.setpoint_watchdog_ms, 500, "{ack:?}");
    let mut h = SpHost {
        link,
        t0: Instant::now(),
        rep: SpReport::default(),
    };
    h.link.home().unwrap();
    h.wait_for(Duration::from_secs(90), "HOMED", |s| {
        s.status.contains(Status::HOMED) && !s.status.contains(Status::HOMING)
    });
    h.link.enable().unwrap();
    h.wait_for(Duration::from_secs(10), "ENABLED", |s| {
        s.status.contains(Status::ENABLED)
    });
    let send = |l: &mut Link, t: f64| {
        l.send_setpoint(exercise_setpoint(t)).unwrap();
    };
    let every = Some(Duration::from_millis(20));
    let mut trouble = Vec::new();
    // `fresh`: no set-point watchdog expected so far (before the 1 s stop).
    let flowing = |s: &DeviceState, trouble: &mut Vec<String>, fresh: bool| {
        if !s.faults.is_empty() {
            trouble.push(format!("fault {}", s.faults.describe()));
        }
        if !s.status.contains(Status::ENABLED) {
            trouble.push(format!("not enabled: status {:#06x}", s.status.0));
        }
        if fresh && s.status.contains(Status::SETPOINT_STALE) {
            trouble.push(format!(
                "stale while set-points flowed: age {} ms",
                s.setpoint_age_ms
            ));
        }
    };
    h.run_for(Duration::from_millis(1500), every, send, |s| {
        flowing(s, &mut trouble, true)
    });
    let in_mode = h
        .rep
        .last
        .is_some_and(|s| s.status.contains(Status::SETPOINT_MODE));
    assert!(in_mode, "not in set-point mode: {:?}", h.rep.last);
    for (i, pause_ms) in [300, 300, 1000].into_iter().enumerate() {
        let mut age = 0u16;
        let mut stale = false;
        h.run_for(
            Duration::from_millis(pause_ms),
            None,
            |_, _| {},
            |s| {
                if s.setpoint_age_ms != u16::MAX {
                    age = age.max(s.setpoint_age_ms);
                }
                stale |= s.status.contains(Status::SETPOINT_STALE);
                if !s.faults.is_empty() {
                    trouble.push(format!("fault in a pause {}", s.faults.describe()));
                }
            },
        );
        h.rep.pauses.push((age, stale));
        h.run_for(Duration::from_millis(1500), every, send, |s| {
            flowing(s, &mut trouble, i < 2)
        });
    }
    // After the 1 s stop the device stays passive until the operator's ENABLE (protocol §4
    // SETPOINT): set-points are accepted meanwhile but not rendered.
    h.rep.before_reenable = h.rep.last;
    h.link.enable().unwrap();
    h.run_for(Duration::from_millis(1000), every, send, |s| {
        flowing(s, &mut trouble, false)
    });
    h.rep.trouble = trouble;
    h.link.disable().unwrap();
    h.rep
}

/// The device: `LINARM_HIL_PORT` if set (e.g. the timing image of `scripts/firmware.sh measure`),
/// else a fresh QEMU.
fn device() -> (Option<Qemu>, PathBuf) {
    match std::env::var_os("LINARM_HIL_PORT") {
        Some(p) => (None, PathBuf::from(p)),
        None => {
            let q = Qemu::start();
            let p = q.pty.clone();
            (Some(q), p)
        }
    }
}

#[test]
fn set_point_mode_rides_out_two_300_ms_host_stops_and_ramps_to_passive_after_1_s() {
    if !enabled("set_point_mode_rides_out_two_300_ms_host_stops_and_ramps_to_passive_after_1_s") {
        return;
    }
    let (_qemu, pty) = device();
    let r = setpoint_session(&pty);
    eprintln!(
        "set-point session: {} states, {} seq gaps, {} NACKs, pauses (max set-point age ms, stale) {:?}, fault events {:?}, last overruns {:?}",
        r.states,
        r.seq_gaps,
        r.nacks,
        r.pauses,
        r.fault_events,
        r.last.map(|s| s.overruns)
    );
    // The device kept rendering through both 300 ms stops: no fault, enabled, in set-point mode,
    // never stale; its set-point age shows each stop (≥ 250 ms, on device time).
    assert!(r.trouble.is_empty(), "{:?}", r.trouble);
    assert_eq!(r.nacks, 0, "{r:?}");
    for (i, (age, stale)) in r.pauses[..2].iter().enumerate() {
        assert!(!stale, "stop {i}: went stale: {r:?}");
        assert!(*age >= 250, "stop {i}: set-point age only {age} ms: {r:?}");
    }
    // Stopped 1 s: past the 500 ms set-point watchdog the device ramps to passive and says so
    // (SETPOINT_STALE, and the SETPOINT_WATCHDOG event in a FAULT frame), without latching a
    // fault; it stays passive while set-points flow again, until the operator's ENABLE, after
    // which set-points are rendered again.
    let (age, stale) = r.pauses[2];
    assert!(stale, "1 s stop: no SETPOINT_STALE (age {age} ms): {r:?}");
    assert!(age >= 500, "{r:?}");
    assert!(
        r.fault_events
            .iter()
            .any(|f| f.contains(Faults::SETPOINT_WATCHDOG)),
        "{r:?}"
    );
    let before = r.before_reenable.unwrap();
    assert!(before.faults.is_empty(), "{before:?}");
    assert!(before.status.contains(Status::ENABLED), "{before:?}");
    assert!(before.status.contains(Status::SETPOINT_STALE), "{before:?}");
    let last = r.last.unwrap();
    assert!(last.faults.is_empty(), "{last:?}");
    assert!(last.status.contains(Status::SETPOINT_MODE), "{last:?}");
    assert!(!last.status.contains(Status::SETPOINT_STALE), "{last:?}");
    assert_eq!(r.seq_gaps, 0, "{r:?}");
    assert!(r.states > 3000, "{r:?}");
}
