//! The `vsrehab` binary end to end: the demo prints the paper's tables, bad arguments fail cleanly.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::process::Command;

fn vsrehab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_vsrehab"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn demo_prints_both_line_tracking_tables_with_eleven_rows_each() {
    let out = vsrehab(&["demo"]);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    for fig in ["Fig. 12", "Fig. 13"] {
        let start = text
            .find(fig)
            .unwrap_or_else(|| panic!("{fig} table missing"));
        let rows = text[start..]
            .lines()
            .skip(2)
            .take_while(|l| !l.trim().is_empty())
            .collect::<Vec<_>>();
        assert_eq!(rows.len(), 11, "{fig}: {rows:?}");
        // Each row: index, the waypoint, four angles, cond(J) ≥ 1, the elbow.
        for (k, row) in rows.iter().enumerate() {
            assert!(row.trim_start().starts_with(&k.to_string()));
            let cols: Vec<&str> = row.split(')').nth(1).unwrap().split_whitespace().collect();
            let cond: f64 = cols[4].parse().unwrap();
            assert!((1.0..10.0).contains(&cond), "{fig} row {k}: cond {cond}");
        }
    }
    assert!(
        text.contains("Converged"),
        "the pseudoinverse path reports its status"
    );
}

#[test]
fn unknown_subcommand_fails_with_a_message_not_a_panic() {
    let out = vsrehab(&["no-such-command"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no-such-command") || err.contains("unrecognized"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
}

#[test]
fn a_closed_stdout_ends_the_demo_quietly_not_with_a_panic() {
    use std::io::Read;
    use std::os::unix::process::ExitStatusExt;
    // `vsrehab demo | head -c1`: read one byte, close the pipe.
    let mut child = Command::new(env!("CARGO_BIN_EXE_vsrehab"))
        .arg("demo")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut one = [0u8; 1];
    out.read_exact(&mut one).unwrap();
    drop(out);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    // Killed by SIGPIPE (status 141 in a shell), like any Unix tool.
    assert_eq!(
        o.status.signal(),
        Some(libc::SIGPIPE),
        "{:?} {err}",
        o.status
    );
}
