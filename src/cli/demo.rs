//! `vsrehab demo`: every section the project can print, in order.

use super::CliResult;

/// Runs the demo: the robot's line tracking (Nelson Figs. 12–13), then the other models' sections.
pub fn run() -> CliResult {
    println!(
        "vsrehab {} — the papers' tables from the project's own models\n",
        env!("CARGO_PKG_VERSION")
    );
    super::kinematics::demo_section()?;
    super::vsm::demo_section()?;
    super::plan::demo_section()?;
    Ok(())
}
