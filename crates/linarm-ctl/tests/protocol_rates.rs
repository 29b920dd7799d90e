//! The state rate per baud in `docs/protocol.md` §1: computed from the real v3 state-frame size,
//! checked against what `Link` asks for at each baud (over a real pty) and against the doc's table.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_ctl::protocol::{DeviceState, Message, STATE_FRAME_BYTES};
use linarm_ctl::sim::{SimConfig, Simulator};
use linarm_ctl::{Link, LinkConfig};

/// (baud, requested period µs) — the Link's rule: 1.5 × frame time ≤ 1 ms, else the next whole ms.
const EXPECTED: [(u32, u16); 5] = [
    (115_200, 6000),
    (230_400, 3000),
    (460_800, 2000),
    (921_600, 0),
    (1_000_000, 0),
];

fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

#[test]
fn the_state_frame_is_40_bytes_whatever_its_content() {
    // COBS adds exactly one byte to a 38-byte block, zeros or not.
    for fill in [0u8, 0x55, 0xFF] {
        let f = |v: u8| i32::from_le_bytes([v; 4]);
        let s = DeviceState {
            device_time_us: u32::from_le_bytes([fill; 4]),
            motor1: f(fill),
            motor2: f(fill),
            challenge: u32::from_le_bytes([fill; 4]),
            overruns: u16::from_le_bytes([fill; 2]),
            ..DeviceState::default()
        };
        assert_eq!(
            Message::State(s).encode(0, 0).as_bytes().len(),
            STATE_FRAME_BYTES
        );
    }
    assert_eq!(STATE_FRAME_BYTES, 40);
}

#[test]
fn the_link_asks_for_a_state_period_each_baud_can_carry_and_the_doc_says_so() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/protocol.md"
    ))
    .unwrap();
    let bits = STATE_FRAME_BYTES as u64 * 10;
    for (baud, period) in EXPECTED {
        let sim = Simulator::new(SimConfig {
            baud,
            ..SimConfig::default()
        })
        .unwrap();
        let mut cfg = LinkConfig::new(sim.port_path());
        cfg.baud = baud;
        let link = Link::open(cfg).unwrap();
        assert_eq!(link.requested_state_period_us(), period, "{baud}");
        let frame_us = bits * 1_000_000 / u64::from(baud);
        let in_force = if period == 0 { 1000 } else { u64::from(period) };
        assert!(frame_us * 3 / 2 <= in_force, "{baud}: margin");
        // The doc's row: | baud | frame µs | max rate Hz | asked | load |
        let prefix = format!("| {} |", thousands(u64::from(baud)));
        let row = doc
            .lines()
            .find(|l| l.trim_start().starts_with(&prefix))
            .unwrap_or_else(|| panic!("no row for {baud}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let exact_us = (bits as f64 * 1e6 / f64::from(baud)).round() as u64;
        assert_eq!(cells[2], format!("{} µs", thousands(exact_us)), "{baud}");
        let max_hz = u64::from(baud) / bits;
        assert_eq!(cells[3], format!("{} Hz", thousands(max_hz)), "{baud}");
        assert!(
            cells[4].starts_with(&format!("{} ms", in_force / 1000)),
            "{baud}: {}",
            cells[4]
        );
        let load = (bits as f64 * 1e6 / f64::from(baud) / in_force as f64 * 100.0).round();
        assert_eq!(cells[5], format!("{load} %"), "{baud}");
    }
}
