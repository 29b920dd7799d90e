//! The session log survives a real crash: a child process writes records, syncs, writes more, and
//! aborts; everything up to the last sync (and a fault line) is read back, the torn tail ignored.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::session_log::{LogOptions, LogRecord};
use linarm_ctl::{read_log, Fault, SessionLog};
use std::process::Command;

const CHILD_ENV: &str = "LINARM_LOG_CRASH_CHILD";

fn record(i: u32) -> LogRecord {
    LogRecord {
        t: f64::from(i) * 1e-3,
        x_m: 0.4 + f64::from(i) * 1e-6,
        rep: 1,
        k_d: 300.0,
        ..Default::default()
    }
}

/// The child's part: runs only when spawned by `log_survives_abort`.
#[test]
fn crash_child() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    // Never flush on its own: only the explicit sync and the fault make data durable.
    let opts = LogOptions {
        flush_every: u32::MAX,
        sync_every: u32::MAX,
        capacity: 100_000,
    };
    let mut log = SessionLog::create(&path, &[("child", "yes".into())], opts).unwrap();
    for i in 0..500 {
        log.record(&record(i));
    }
    log.sync();
    for i in 500..700 {
        log.record(&record(i));
    }
    // A fault flushes and fsyncs everything before it.
    log.fault(0.7, Fault::EStop);
    for i in 700..720 {
        log.record(&record(i)); // after the fault, never flushed
    }
    std::process::abort();
}

#[test]
fn log_survives_abort() {
    let path = std::env::temp_dir().join(format!("linarm-crash-{}.csv", std::process::id()));
    let exe = std::env::current_exe().unwrap();
    let status = Command::new(exe)
        .args(["--exact", "crash_child", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, &path)
        .status()
        .unwrap();
    assert!(!status.success(), "the child aborts");
    let d = read_log(&path).unwrap();
    assert!(!d.complete, "no end line after a crash");
    assert_eq!(d.meta("child"), Some("yes"));
    // Everything up to the fault is there, in order, bit for bit.
    assert!(d.records.len() >= 700, "{} records", d.records.len());
    for (i, r) in d.records.iter().take(700).enumerate() {
        assert_eq!(*r, record(u32::try_from(i).unwrap()));
    }
    assert_eq!(d.faults.len(), 1);
    assert_eq!(d.faults[0].after_record, 700);
    let _ = std::fs::remove_file(&path);
}
