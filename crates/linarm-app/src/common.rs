//! What the subcommands share: the port arguments, opening a link, the embedded simulator.

use linarm_ctl::{check_baud, LinarmError, Link, LinkConfig, SimConfig, Simulator};
use std::path::PathBuf;
use std::time::Duration;

/// A baud rate that can carry the state stream (1200, which resets an Arduino Due, and rates too
/// slow for the 200 states/s minimum with a 50 % margin are refused).
pub fn parse_baud(s: &str) -> Result<u32, String> {
    let baud: u32 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a baud rate (a positive integer)"))?;
    check_baud(baud).map_err(|e| e.to_string())?;
    Ok(baud)
}

/// The host's state watchdog in ms: finite, within the runner's range.
pub fn parse_watchdog_ms(s: &str) -> Result<f64, String> {
    let ms: f64 = s
        .parse()
        .map_err(|_| format!("{s:?} is not a number of milliseconds"))?;
    let (lo, hi) = linarm_ctl::runner::STATE_WATCHDOG_RANGE_S;
    if ms.is_finite() && (lo * 1e3..=hi * 1e3).contains(&ms) {
        Ok(ms)
    } else {
        Err(format!(
            "{ms} ms is outside [{}, {}] ms (finite; the watchdog cannot be switched off)",
            lo * 1e3,
            hi * 1e3
        ))
    }
}

#[derive(clap::Args, Clone, Debug)]
pub struct PortArgs {
    /// Serial port of the device (e.g. /dev/serial/by-id/...). Default: an embedded simulator.
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Baud rate (≥ 230 400 for the state stream; 1200 is refused: it resets an Arduino Due).
    #[arg(long, default_value = "1000000", value_parser = parse_baud)]
    pub baud: u32,
}

/// Open and handshake a link in real time (firmware-default command watchdog).
pub fn connect(path: PathBuf, baud: u32) -> Result<Link, LinarmError> {
    connect_with_watchdog(path, baud, 0)
}

/// Open and handshake a link in real time, asking for a command watchdog of `watchdog_ms` (0 = the
/// firmware's default; set-point mode asks for one longer than a host stall).
pub fn connect_with_watchdog(
    path: PathBuf,
    baud: u32,
    watchdog_ms: u16,
) -> Result<Link, LinarmError> {
    linarm_ctl::connect_realtime(LinkConfig {
        baud,
        watchdog_ms,
        ..LinkConfig::new(path)
    })
}

pub fn embedded_sim(baud: u32) -> Result<linarm_ctl::sim::RealtimeSim, LinarmError> {
    let sim = Simulator::new(SimConfig {
        baud,
        ..SimConfig::default()
    })?;
    sim.spawn_realtime(Duration::from_micros(250))
}
