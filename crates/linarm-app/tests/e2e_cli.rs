//! The `linarm` binary end to end on its embedded lockstep simulator (no wall-clock assertion).

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::process::Command;

fn linarm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_linarm"))
}

#[test]
fn run_lockstep_prints_a_summary_and_the_log_path_and_the_log_reads_back() {
    let log = std::env::temp_dir().join(format!("linarm-cli-{}.csv", std::process::id()));
    let out = linarm()
        .args([
            "run",
            "--lockstep",
            "--reps",
            "2",
            "--mode",
            "corrective",
            "--log",
        ])
        .arg(&log)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("end: completed"), "{stdout}");
    assert!(stdout.contains("reps 2"), "{stdout}");
    assert!(
        stdout.contains(&format!("log: {}", log.display())),
        "{stdout}"
    );
    let d = linarm_ctl::read_log(&log).unwrap();
    assert!(d.complete);
    assert_eq!(d.meta("mode"), Some("corrective"));
    assert_eq!(d.meta("exercise"), Some("reaching"));
    assert!(d.records.iter().any(|r| r.rep == 2));
    assert!(d
        .records
        .iter()
        .all(|r| r.mode == linarm_ctl::Mode::Corrective.code()));
    let _ = std::fs::remove_file(&log);
}

#[test]
fn bad_arguments_are_refused_with_a_message() {
    let out = linarm()
        .args(["run", "--lockstep", "--baud", "1200"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("1200"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = linarm()
        .args(["run", "--lockstep", "--mode", "sideways"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let out = linarm()
        .args(["run", "--lockstep", "--reps", "0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("reps"));
}

/// Start `linarm run` on its embedded lockstep simulator, wait until it reports the run started,
/// send `sig`, and return (exit status, stdout, stderr, log path).
fn interrupt_a_run(
    sig: libc::c_int,
    tag: &str,
) -> (std::process::ExitStatus, String, String, std::path::PathBuf) {
    use std::io::{BufRead, BufReader, Read};
    use std::process::Stdio;
    let log = std::env::temp_dir().join(format!("linarm-cli-{tag}-{}.csv", std::process::id()));
    let mut child = linarm()
        .args(["run", "--lockstep", "--reps", "10", "--log"])
        .arg(&log)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut err = String::new();
    // Event-driven, no timing: the run has started once this line is out (homing is over).
    loop {
        let mut line = String::new();
        if stderr.read_line(&mut line).unwrap() == 0 {
            break;
        }
        err.push_str(&line);
        if line.starts_with("running ") {
            break;
        }
    }
    // Wait (event, not time: the log's own content) until the run has logged a few hundred ticks,
    // so that the stop lands mid-exercise; stop waiting if the child is gone.
    let mut exited = child.try_wait().unwrap();
    while exited.is_none() && linarm_ctl::read_log(&log).map_or(true, |d| d.records.len() < 200) {
        std::thread::sleep(std::time::Duration::from_millis(5));
        exited = child.try_wait().unwrap();
    }
    assert!(
        exited.is_none(),
        "linarm exited before the signal: {exited:?}\n{err}"
    );
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: signalling our own child process, which has not been reaped.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
    let status = child.wait().unwrap();
    stderr.read_to_string(&mut err).unwrap();
    let mut out = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    (status, out, err, log)
}

fn check_interrupted_run(sig: libc::c_int, tag: &str) {
    let (status, out, err, log) = interrupt_a_run(sig, tag);
    assert!(err.contains("running "), "the run never started:\n{err}");
    assert_eq!(status.code(), Some(128 + sig), "{status:?}\n{out}\n{err}");
    // The summary is printed, with the log path.
    assert!(out.contains("end: stopped by the operator"), "{out}\n{err}");
    assert!(out.contains(&format!("log: {}", log.display())), "{out}");
    assert!(err.contains("interrupted (signal"), "{err}");
    // The log is complete (end line after an fsync), has the ticks up to the stop, no fault, and
    // its last note is the safe stop: hold and disable sent.
    let d = linarm_ctl::read_log(&log).unwrap();
    assert!(d.complete && !d.torn_tail);
    assert!(d.faults.is_empty(), "{:?}", d.faults);
    assert!(d.records.len() >= 200, "{} records", d.records.len());
    assert!(d
        .records
        .iter()
        .rev()
        .take(10)
        .all(|r| r.enable && r.fault == 0));
    let last_note = d.notes.last().unwrap();
    assert!(
        last_note.contains("safe stop (operator stop)") && last_note.contains("disable sent"),
        "{:?}",
        d.notes
    );
    // Stopped early: fewer reps than asked.
    assert!(d.records.iter().all(|r| r.rep < 10));
    let _ = std::fs::remove_file(&log);
}

#[test]
fn ctrl_c_stops_a_run_safely_prints_the_summary_and_syncs_the_log() {
    check_interrupted_run(libc::SIGINT, "sigint");
}

#[test]
fn sigterm_stops_a_run_safely_too() {
    check_interrupted_run(libc::SIGTERM, "sigterm");
}

#[test]
fn a_closed_stdout_ends_status_quietly_with_141() {
    // `linarm status | true` on the embedded simulator: the reader is gone before the first write
    // (the status needs the device's answer first), so that write always meets a closed pipe. (Reading
    // a byte first raced: the whole status can fit one write made before the reader closes.)
    let mut child = linarm()
        .arg("status")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(141), "{err}");
}

#[test]
fn watchdog_nan_and_too_slow_bauds_exit_2_with_a_message() {
    for args in [
        ["run", "--lockstep", "--watchdog-ms", "nan"],
        ["run", "--lockstep", "--watchdog-ms", "inf"],
        ["run", "--lockstep", "--watchdog-ms", "0"],
        ["run", "--lockstep", "--watchdog-ms", "-1"],
        ["run", "--lockstep", "--baud", "9600"],
        ["run", "--lockstep", "--goal", "5"],
        ["run", "--lockstep", "--goal", "1e308"],
    ] {
        let out = linarm().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains("watchdog")
                || err.contains("ms")
                || err.contains("baud")
                || err.contains("goal"),
            "{args:?}: {err}"
        );
    }
    // The refusal names the limit.
    let out = linarm()
        .args(["run", "--lockstep", "--goal", "5"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("[0.15, 0.65] m"));
}

#[test]
fn sim_never_replaces_an_existing_file_and_removes_its_link_on_ctrl_c() {
    let dir = std::env::temp_dir().join(format!("linarm-sim-link-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("precious.txt");
    std::fs::write(&file, "do not delete").unwrap();
    let out = linarm()
        .args(["sim", "--duration", "1", "--link"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("already exists"));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "do not delete");

    // A fresh link path: published, then removed on SIGINT.
    let link = dir.join("linarm-port");
    let mut child = linarm()
        .args(["sim", "--link"])
        .arg(&link)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufRead::read_line(
        &mut std::io::BufReader::new(child.stdout.as_mut().unwrap()),
        &mut line,
    )
    .unwrap();
    assert!(std::fs::symlink_metadata(&link).is_ok(), "{line}");
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(
        std::fs::symlink_metadata(&link).is_err(),
        "link left behind"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ports_lists_the_serial_ports_as_text_and_json() {
    let out = linarm().arg("ports").output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let text = String::from_utf8(out.stdout).unwrap();
    let out = linarm().args(["ports", "--json"]).output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ports = v["ports"].as_array().unwrap();
    // The same ports both ways; each entry has the documented fields.
    assert_eq!(ports.len(), text.lines().count());
    for p in ports {
        assert!(p["port"].as_str().unwrap().starts_with("/dev/"), "{p}");
        let kind = p["type"].as_str().unwrap();
        assert!(
            ["usb", "pci", "bluetooth", "unknown"].contains(&kind),
            "{p}"
        );
        assert_eq!(p["vid"].is_u64(), kind == "usb", "{p}");
        assert!(text.contains(p["port"].as_str().unwrap()));
    }
}

#[test]
fn status_and_run_print_json_with_the_documented_fields() {
    let out = linarm().args(["status", "--json"]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        v["hello"]["protocol_version"],
        linarm_ctl::protocol::PROTOCOL_VERSION
    );
    assert!(v["state"]["x1_m"].is_number());
    assert!(v["state"]["enabled"].is_boolean());
    assert!(v["link"]["states_received"].as_u64().unwrap() >= 1);

    let log = std::env::temp_dir().join(format!("linarm-json-{}.csv", std::process::id()));
    let out = linarm()
        .args(["run", "--lockstep", "--reps", "1", "--json", "--log"])
        .arg(&log)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["end"], "completed");
    assert_eq!(v["reps"], 1);
    assert_eq!(v["safety"]["trips"], 0);
    assert!(v["fault"].is_null());
    assert_eq!(v["log"], log.display().to_string());
    let text = String::from_utf8_lossy(&out.stdout);
    for debug in ["Completed", "SafetyCounters", "Some("] {
        assert!(!text.contains(debug), "Debug text {debug:?}");
    }
    let _ = std::fs::remove_file(&log);
}
