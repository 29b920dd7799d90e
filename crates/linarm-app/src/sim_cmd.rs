//! `linarm sim`: a simulated LINarm in real time behind a pseudo-terminal.

use crate::{stop_on_signals, SIGNAL};
use linarm_ctl::{Clock, LinarmError, MonotonicClock, SimConfig, Simulator};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::Duration;

pub fn cmd_sim(
    link: Option<PathBuf>,
    baud: u32,
    duration: Option<f64>,
) -> Result<ExitCode, LinarmError> {
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(LinarmError::OutOfRange {
                name: "duration",
                value: d,
                min: 0.0,
                max: f64::MAX,
                unit: "s",
                why: "a positive number of seconds",
            });
        }
    }
    if let Some(p) = &link {
        if std::fs::symlink_metadata(p).is_ok() {
            return Err(LinarmError::PathExists { path: p.clone() });
        }
    }
    let stop = stop_on_signals();
    let sim = Simulator::new(SimConfig {
        link_path: link,
        baud,
        ..SimConfig::default()
    })?;
    let rt = sim.spawn_realtime(Duration::from_micros(250))?;
    outln!("{}", rt.port_path().display());
    errln!("simulated LINarm running at {baud} baud; open the port above (Ctrl-C to stop)");
    let mut clock = MonotonicClock;
    let start = clock.now_ns();
    while !stop.load(Ordering::SeqCst) {
        let t = clock.now_ns() + 50_000_000;
        clock.sleep_until(t);
        if duration.is_some_and(|d| (clock.now_ns() - start) as f64 * 1e-9 >= d) {
            break;
        }
    }
    // Dropping the simulator removes the symlink it published.
    drop(rt.stop());
    Ok(match SIGNAL.load(Ordering::SeqCst) {
        0 => ExitCode::SUCCESS,
        sig => ExitCode::from(u8::try_from(128 + sig).unwrap_or(130)),
    })
}
