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
    assert!(stdout.contains("end: Completed"), "{stdout}");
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
