//! A simulator never reuses or clears a port directory left by another process (a simulator killed
//! with `kill -9` whose pid comes round again): it claims a fresh one.

// Tests: a failed unwrap is a failed test (clippy.toml allows it inside #[test] fns only).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use linarm_ctl::{SimConfig, Simulator};

#[test]
fn a_stale_port_directory_with_our_pid_is_skipped_and_left_alone() {
    // What a killed simulator with this pid would have left: its directory and a dangling link.
    let pid = std::process::id();
    let stale: Vec<_> = (0..4)
        .map(|n| std::env::temp_dir().join(format!("linarm-sim-{pid}-{n}")))
        .collect();
    for d in &stale {
        std::fs::create_dir_all(d).unwrap();
        let link = d.join("ttyLINARM0");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/pts/does-not-exist", &link).unwrap();
    }
    let sim = Simulator::new(SimConfig::default()).unwrap();
    let port = sim.port_path().to_path_buf();
    assert!(!stale.iter().any(|d| port.starts_with(d)), "{port:?}");
    assert!(std::fs::symlink_metadata(&port).is_ok());
    drop(sim);
    assert!(
        std::fs::symlink_metadata(&port).is_err(),
        "its own link is removed"
    );
    // The stale ones are untouched.
    for d in &stale {
        assert!(std::fs::symlink_metadata(d.join("ttyLINARM0")).is_ok());
        std::fs::remove_dir_all(d).unwrap();
    }
}
