//! Against a real device (no motion: handshake and state stream only). Run with
//! `LINARM_PORT=/dev/serial/by-id/... cargo test -p linarm-ctl --features hardware-tests --test link_hardware`.
//! Optional `LINARM_BAUD` (default 1 000 000).

#![cfg(feature = "hardware-tests")]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::Status;
use linarm_ctl::{Link, LinkConfig};
use std::time::{Duration, Instant};

#[test]
fn real_device_handshakes_and_streams_states() {
    let port = std::env::var("LINARM_PORT").expect("set LINARM_PORT to the device path");
    let mut cfg = LinkConfig::new(port);
    if let Some(b) = std::env::var("LINARM_BAUD")
        .ok()
        .and_then(|b| b.parse().ok())
    {
        cfg.baud = b;
    }
    let start = Instant::now();
    let mut link = Link::connect(cfg, start.elapsed()).unwrap();
    let mut states = 0;
    while states < 100 && start.elapsed() < Duration::from_secs(5) {
        let _ = link.wait_readable(Duration::from_millis(10));
        if let Ok(Some(s)) = link.latest_state(start.elapsed()) {
            assert!(s.status.contains(Status::HANDSHAKEN));
            assert!(
                !s.status.contains(Status::ENABLED),
                "a new session starts disabled"
            );
            states += 1;
        }
        let _ = link.heartbeat();
    }
    assert!(states >= 100, "{states} states in 5 s");
    link.disable().unwrap();
}
