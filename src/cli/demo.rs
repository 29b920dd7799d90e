//! `vsrehab demo`: every section the project can print, in order.

use super::CliResult;

/// Runs the demo.
pub fn run() -> CliResult {
    Ok(())
}
