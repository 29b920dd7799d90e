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
        text.contains("converged"),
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

#[test]
fn plan_csv_dash_writes_only_the_csv_to_stdout_and_no_file() {
    let dir = std::env::temp_dir().join(format!("vsrehab-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_vsrehab"))
        .args(["plan", "--csv", "-"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("i,x,y,z,theta1"), "{header}");
    let cols = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 11, "the line's 11 waypoints, nothing else");
    assert!(rows.iter().all(|r| r.split(',').count() == cols));
    assert!(
        !dir.join("-").exists(),
        "`-` is standard output, not a file"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn json_output_parses_with_the_documented_fields() {
    let out = vsrehab(&["vsm", "--preset", "fig9", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["preset"]["name"], "fig9");
    assert!(v["rows"].as_array().unwrap().len() > 5);
    assert!(v["rows"][0]["dl_m"].is_number());
    assert!(v["summary"]["all_converged"].is_boolean());

    let out = vsrehab(&["plan", "--json", "--objective", "alignment"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["objective"], "alignment");
    assert_eq!(v["elbow"], "z0");
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 11);
    for key in ["dl_m", "c_rad_per_n_m", "theta_rad"] {
        assert_eq!(rows[0][key].as_array().unwrap().len(), 4, "{key}");
    }
    assert!(rows[0]["status"].is_string());

    let out = vsrehab(&["demo", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["version", "line_tracking", "interference", "vsm", "shaping"] {
        assert!(!v[key].is_null(), "demo --json lacks {key}");
    }
    assert_eq!(v["line_tracking"]["z0"].as_array().unwrap().len(), 11);
    assert_eq!(v["line_tracking"]["pinv_status"], "converged");
}

#[test]
fn a_value_outside_a_closed_set_is_a_usage_error_listing_the_possible_values() {
    for (args, values) in [
        (&["vsm", "--preset", "nope"][..], "fig8, fig9"),
        (&["plan", "--elbow", "up"][..], "z0, pinv, free"),
        (
            &["plan", "--objective", "fast"][..],
            "isotropy, alignment, assistive, resistive, corrective, passive",
        ),
    ] {
        let out = vsrehab(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(values), "{args:?}: {err}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn no_debug_text_reaches_the_user() {
    let out = vsrehab(&["plan", "--elbow", "free", "--path", "line"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for debug in ["Isotropy", "Free", "Converged", "{ ", "Some("] {
        assert!(!text.contains(debug), "Debug text {debug:?} in:\n{text}");
    }
}
