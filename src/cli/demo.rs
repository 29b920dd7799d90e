//! `vsrehab demo`: every section the project can print, in order.

use super::CliResult;
use serde_json::json;

/// Runs the demo: the robot's line tracking (Nelson Figs. 12–13), then the other models' sections.
/// With `json`, one document `{"version", "line_tracking", "interference", "vsm", "shaping"}`
/// (`docs/cli.md`).
pub fn run(as_json: bool) -> CliResult {
    let line = super::kinematics::line_tracking_tables()?;
    let interference = super::kinematics::interference_table()?;
    let vsm = super::vsm::demo_section()?;
    let shaping = super::plan::demo_section()?;
    if as_json {
        return super::print_json(&json!({
            "version": env!("CARGO_PKG_VERSION"),
            "line_tracking": line.json,
            "interference": interference.json,
            "vsm": vsm.json,
            "shaping": shaping.json,
        }));
    }
    println!(
        "vsrehab {} — the papers' tables from the project's own models\n",
        env!("CARGO_PKG_VERSION")
    );
    println!("{}", line.text);
    println!("{}", interference.text);
    print!("{}", vsm.text);
    print!("{}", shaping.text);
    Ok(())
}
