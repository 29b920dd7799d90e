//! `vsrehab demo`: every section the project can print, in order.

use super::{CliResult, Section};
use serde_json::json;

/// The sections in order: the robot's line tracking (Nelson Figs. 12–13), the Fig. 16
/// interference check, the VSM and LINarm springs, the stiffness shaping.
type SectionFn = fn() -> Result<Section, Box<dyn std::error::Error>>;

fn sections() -> [(&'static str, SectionFn); 4] {
    [
        ("line_tracking", || {
            Ok(super::kinematics::line_tracking_tables()?)
        }),
        ("interference", || {
            Ok(super::kinematics::interference_table()?)
        }),
        ("vsm", super::vsm::demo_section),
        ("shaping", super::plan::demo_section),
    ]
}

/// Runs the demo. As text, each section is printed as soon as it is computed (a reader sees the
/// first table at once). With `json`, one document `{"version", "line_tracking", "interference",
/// "vsm", "shaping"}` (`docs/cli.md`).
pub fn run(as_json: bool) -> CliResult {
    if as_json {
        let mut doc = serde_json::Map::new();
        doc.insert("version".into(), json!(env!("CARGO_PKG_VERSION")));
        for (name, section) in sections() {
            doc.insert(name.into(), section()?.json);
        }
        return super::print_json(&doc.into());
    }
    println!(
        "vsrehab {} — the papers' tables from the project's own models\n",
        env!("CARGO_PKG_VERSION")
    );
    for (name, section) in sections() {
        let text = section()?.text;
        match name {
            "line_tracking" | "interference" => println!("{text}"),
            _ => print!("{text}"),
        }
    }
    Ok(())
}
