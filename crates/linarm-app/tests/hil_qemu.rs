//! Hardware in the loop: the firmware image (`firmware/qemu`: the `linarm-fw` core and the simulated
//! plant on QEMU's emulated Cortex-M3) against the `linarm` binary over QEMU's pty.
//!
//! Runs only with `LINARM_HIL_TEST=1` (`scripts/hil-test.sh`, called by `scripts/test.sh`, builds
//! the image first and sets it); without it each test says so and passes, because a plain
//! `cargo test` has no QEMU or image. The host is a child `linarm run` process, so it can be
//! stopped (SIGSTOP) like a descheduled program; QEMU is `scripts/firmware.sh qemu` in its own
//! process group, killed whole. Assertions are on the session summary's counters, the states and
//! the named faults, never on wall-clock tolerances.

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

#[test]
fn a_three_rep_exercise_completes_against_the_qemu_firmware() {
    if !enabled("a_three_rep_exercise_completes_against_the_qemu_firmware") {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, _log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let out = cmd.output().unwrap();
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("end: completed"), "{stdout}");
    assert_eq!(field(&stdout, "reps"), Some(3), "{stdout}");
    assert!(!stdout.contains("fault:"), "{stdout}");
    // 3 × (2 × 0.8 s + rests) of 1 kHz states at the least a few thousand states arrived.
    let states = field(&stdout, "states").unwrap();
    assert!(states > 2000, "states {states}\n{stdout}");
    assert_eq!(count_before(&stdout, "NACKs"), Some(0), "{stdout}");
    assert_eq!(count_before(&stdout, "fault reports"), Some(0), "{stdout}");
}

#[test]
fn killing_qemu_mid_run_ends_the_host_safely_with_the_link_fault_named() {
    if !enabled("killing_qemu_mid_run_ends_the_host_safely_with_the_link_fault_named") {
        return;
    }
    let mut qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
    let mut host = cmd.spawn().unwrap();
    wait_exercising(&mut host, &log, 500);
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
    if !enabled("in_targets_mode_a_300_ms_host_stop_trips_the_device_command_watchdog") {
        return;
    }
    let qemu = Qemu::start();
    let (mut cmd, log) = linarm_run(&qemu.pty, &["--watchdog-ms", "500"]);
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
