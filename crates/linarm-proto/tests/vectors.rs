//! Test vectors: exact frame bytes, as listed in `docs/protocol.md` ("Test vectors"), protocol v3. A C
//! firmware checks the same bytes. Three independent sources agree: the hand-packed bodies and the
//! CRC/COBS computed by a reference implementation in this file (a transcription of the doc's C
//! receiver's arithmetic, not the crate's code), the crate's encoder/decoder, and the doc's table.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_proto::{
    decode_body, DeviceState, FaultReport, Faults, Hello, HelloAck, Message, MotorTargets, Nack,
    NackReason, PacketDecoder, SetpointCmd, Status, Switches, PROTOCOL_VERSION, STATE_FRAME_BYTES,
};
use linarm_proto::{MAX_BODY, MAX_FRAME};

mod framing {
    pub use linarm_proto::crc16;
}

fn vectors() -> Vec<(&'static str, Message, u16, u16)> {
    vec![
        (
            "hello",
            Message::Hello(Hello {
                protocol_version: 3,
                watchdog_ms: 0,
                state_period_us: 0,
                setpoint_watchdog_ms: 0,
            }),
            1,
            0,
        ),
        ("home", Message::Home, 2, 5),
        ("enable", Message::Enable, 3, 0x0102),
        ("disable", Message::Disable, 4, 0x0102),
        (
            "targets",
            Message::Targets(MotorTargets {
                v1: 17_500,
                v2: 22_500,
            }),
            0x1234,
            0x00FF,
        ),
        ("heartbeat", Message::Heartbeat, 0xFFFF, 0),
        ("estop", Message::EStop, 7, 7),
        (
            "clear_estop",
            Message::ClearEStop {
                challenge: 0x1234_5678,
            },
            9,
            0x2A,
        ),
        (
            "hello_ack",
            Message::HelloAck(HelloAck {
                protocol_version: 3,
                firmware_version: 0x0100,
                boot_id: 0xBEEF,
                watchdog_ms: 50,
                state_period_us: 1000,
                setpoint_watchdog_ms: 500,
            }),
            1,
            1,
        ),
        (
            "state",
            Message::State(DeviceState {
                seq: 42,
                ack: 41,
                device_time_us: 1_000_000,
                motor1: 17_500,
                motor2: 22_500,
                handle: -3,
                switches: Switches::HANDLE_INDEX,
                status: Status(0x014D),
                faults: Faults::EMPTY,
                challenge: 0x1234_5678,
                force_cn: -1234,
                k_rendered_dnm: 3000,
                setpoint_age_ms: 12,
                overruns: 0,
            }),
            42,
            41,
        ),
        (
            "setpoint",
            Message::Setpoint(SetpointCmd {
                mode: 1,
                x_ref_um: 400_000,
                x_anchor_um: 330_000,
                k_d_dnm: 2000,
                corridor_um: 0,
                admittance_tau_dms: 300,
                min_damping_dns: 100,
            }),
            0x0100,
            0x0029,
        ),
        (
            "fault",
            Message::Fault(FaultReport {
                faults: Faults::WATCHDOG,
                latched: Faults::WATCHDOG,
                detail: 51,
                device_time_ms: 1234,
            }),
            43,
            41,
        ),
        (
            "nack",
            Message::Nack(Nack {
                rejected_type: 0x05,
                reason: NackReason::NotEnabled,
            }),
            44,
            41,
        ),
        (
            "nack_not_homed",
            Message::Nack(Nack {
                rejected_type: 0x03,
                reason: NackReason::NotHomed,
            }),
            45,
            41,
        ),
        (
            "nack_replayed",
            Message::Nack(Nack {
                rejected_type: 0x03,
                reason: NackReason::Replayed,
            }),
            46,
            41,
        ),
        (
            "nack_estop_latched",
            Message::Nack(Nack {
                rejected_type: 0x03,
                reason: NackReason::EStopLatched,
            }),
            47,
            41,
        ),
        (
            "nack_bad_challenge",
            Message::Nack(Nack {
                rejected_type: 0x08,
                reason: NackReason::BadChallenge,
            }),
            48,
            41,
        ),
        (
            "nack_no_estop",
            Message::Nack(Nack {
                rejected_type: 0x08,
                reason: NackReason::NoEStop,
            }),
            49,
            41,
        ),
    ]
}

fn hex(b: &[u8]) -> String {
    b.iter()
        .map(|x| format!("{x:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The frames as documented: (name, body = header ‖ payload, CRC-16/XMODEM of the body, wire bytes).
const EXPECTED: &[(&str, &str, u16, &str)] = &[
    ("hello", "01 01 00 00 00 03 00 00 00 00 00 00 00", 0x8E63, "03 01 01 01 01 02 03 01 01 01 01 01 01 03 63 8E 00"),
    ("home", "02 02 00 05 00", 0x561E, "03 02 02 02 05 03 1E 56 00"),
    ("enable", "03 03 00 02 01", 0x034D, "03 03 03 05 02 01 4D 03 00"),
    ("disable", "04 04 00 02 01", 0x35B4, "03 04 04 05 02 01 B4 35 00"),
    ("targets", "05 34 12 FF 00 5C 44 00 00 E4 57 00 00", 0xDFDC, "05 05 34 12 FF 03 5C 44 01 03 E4 57 01 03 DC DF 00"),
    ("heartbeat", "06 FF FF 00 00", 0x4945, "04 06 FF FF 01 03 45 49 00"),
    ("estop", "07 07 00 07 00", 0xAF6E, "03 07 07 02 07 03 6E AF 00"),
    ("clear_estop", "08 09 00 2A 00 78 56 34 12", 0x1306, "03 08 09 02 2A 07 78 56 34 12 06 13 00"),
    ("hello_ack", "81 01 00 01 00 03 00 00 01 EF BE 32 00 E8 03 F4 01", 0x8785, "03 81 01 02 01 02 03 01 05 01 EF BE 32 07 E8 03 F4 01 85 87 00"),
    ("state", "82 2A 00 29 00 40 42 0F 00 5C 44 00 00 E4 57 00 00 FD FF 10 4D 01 00 00 78 56 34 12 2E FB B8 0B 0C 00 00 00", 0xF210, "03 82 2A 02 29 04 40 42 0F 03 5C 44 01 03 E4 57 01 06 FD FF 10 4D 01 01 0A 78 56 34 12 2E FB B8 0B 0C 01 01 03 10 F2 00"),
    ("setpoint", "09 00 01 29 00 01 80 1A 06 00 10 09 05 00 D0 07 00 00 2C 01 64 00", 0x3755, "02 09 03 01 29 05 01 80 1A 06 04 10 09 05 03 D0 07 01 04 2C 01 64 03 55 37 00"),
    ("fault", "83 2B 00 29 00 01 00 01 00 33 00 00 00 D2 04", 0xC076, "03 83 2B 02 29 02 01 02 01 02 33 01 01 05 D2 04 76 C0 00"),
    ("nack", "84 2C 00 29 00 05 03", 0x5F7B, "03 84 2C 02 29 05 05 03 7B 5F 00"),
    ("nack_not_homed", "84 2D 00 29 00 03 02", 0xA05C, "03 84 2D 02 29 05 03 02 5C A0 00"),
    ("nack_replayed", "84 2E 00 29 00 03 0B", 0xFF95, "03 84 2E 02 29 05 03 0B 95 FF 00"),
    ("nack_estop_latched", "84 2F 00 29 00 03 0C", 0xCAD2, "03 84 2F 02 29 05 03 0C D2 CA 00"),
    ("nack_bad_challenge", "84 30 00 29 00 08 0D", 0xD98E, "03 84 30 02 29 05 08 0D 8E D9 00"),
    ("nack_no_estop", "84 31 00 29 00 08 0E", 0xAC4D, "03 84 31 02 29 05 08 0E 4D AC 00"),
];

fn unhex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).unwrap())
        .collect()
}

#[test]
fn frames_match_the_documented_bytes() {
    let v = vectors();
    assert_eq!(v.len(), EXPECTED.len());
    for ((name, msg, seq, ack), (ename, body, crc, wire)) in v.into_iter().zip(EXPECTED) {
        assert_eq!(name, *ename);
        assert_eq!(hex(&msg.body_bytes(seq, ack)), *body, "{name}: body");
        assert_eq!(framing::crc16(&unhex(body)), *crc, "{name}: crc");
        assert_eq!(hex(msg.encode(seq, ack).as_bytes()), *wire, "{name}: wire");
    }
}

#[test]
fn documented_bytes_decode_to_the_messages() {
    for ((name, msg, seq, ack), (_, _, _, wire)) in vectors().into_iter().zip(EXPECTED) {
        let mut d = PacketDecoder::new();
        let got: Vec<_> = unhex(wire).into_iter().filter_map(|b| d.push(b)).collect();
        assert_eq!(got.len(), 1, "{name}");
        assert_eq!(got[0].seq, seq);
        assert_eq!(got[0].ack, ack);
        assert_eq!(got[0].msg, msg, "{name}");
    }
}

#[test]
fn wrong_lengths_and_unknown_types_are_errors_not_panics() {
    assert!(decode_body(&[]).is_err());
    assert!(decode_body(&[0x05, 1, 0, 0, 0, 1, 2, 3]).is_err()); // targets too short
    assert!(decode_body(&[0x02, 1, 0, 0, 0, 9]).is_err()); // home with a payload
    assert!(decode_body(&[0x42, 1, 0, 0, 0]).is_err()); // unknown type
    assert!(decode_body(&[0x84, 1, 0, 0, 0, 5, 99]).is_err()); // unknown nack reason
}

#[test]
fn crc_is_crc16_xmodem() {
    assert_eq!(framing::crc16(b"123456789"), 0x31C3);
}

#[test]
fn si_conversions_live_in_the_protocol() {
    let t = MotorTargets::from_m(0.35, 0.45).unwrap();
    assert_eq!((t.v1, t.v2), (17_500, 22_500));
    assert!((t.x1_m() - 0.35).abs() < 1e-12);
    assert!(MotorTargets::from_m(-0.001, 0.4).is_err());
    assert!(MotorTargets::from_m(0.3, f64::NAN).is_err());
    assert!(MotorTargets::from_m(0.3, 0.8001).is_err());
    let s = DeviceState {
        handle: -3,
        motor1: 100,
        ..DeviceState::default()
    };
    assert!((s.handle_m() - (0.4 - 3.0 * 0.95e-3)).abs() < 1e-12);
    assert!((s.x1_m() - 0.002).abs() < 1e-12);
}

/// The table in `docs/protocol.md` §8 is the one the firmware developers read: it must be these bytes.
#[test]
fn the_documented_table_is_checked_byte_for_byte() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/protocol.md"
    ))
    .unwrap();
    let mut rows = 0;
    for (name, msg, seq, ack) in vectors() {
        let prefix = format!("| `{name}` |");
        let line = doc
            .lines()
            .find(|l| l.starts_with(&prefix))
            .unwrap_or_else(|| panic!("{name} not in docs"));
        let cells: Vec<&str> = line
            .split('|')
            .map(|c| c.trim().trim_matches('`'))
            .collect();
        // | name | seq | ack | body | crc | wire |
        assert_eq!(cells[2], format!("0x{seq:04X}"), "{name}: seq");
        assert_eq!(cells[3], format!("0x{ack:04X}"), "{name}: ack");
        assert_eq!(cells[4], hex(&msg.body_bytes(seq, ack)), "{name}: body");
        assert_eq!(
            cells[5],
            format!("{:04X}", framing::crc16(&msg.body_bytes(seq, ack))),
            "{name}: crc"
        );
        assert_eq!(
            cells[6],
            hex(msg.encode(seq, ack).as_bytes()),
            "{name}: wire"
        );
        rows += 1;
    }
    assert_eq!(rows, EXPECTED.len());
}

/// CRC-16/XMODEM, bit by bit, as in the doc's C reference.
fn ref_crc(b: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &x in b {
        crc ^= u16::from(x) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// COBS as Cheshire & Baker define it (blocks of ≤ 254 non-zero bytes), then the 0x00 delimiter.
fn ref_frame(body: &[u8]) -> Vec<u8> {
    let mut raw = body.to_vec();
    raw.extend_from_slice(&ref_crc(body).to_le_bytes());
    let mut out = Vec::new();
    let mut block = Vec::new();
    for b in raw {
        if b == 0 {
            out.push(u8::try_from(block.len() + 1).unwrap());
            out.append(&mut block);
        } else {
            block.push(b);
            if block.len() == 254 {
                out.push(0xFF);
                out.append(&mut block);
            }
        }
    }
    out.push(u8::try_from(block.len() + 1).unwrap());
    out.append(&mut block);
    out.push(0);
    out
}

#[test]
fn an_independent_reference_frames_the_documented_bodies() {
    assert_eq!(ref_crc(b"123456789"), 0x31C3);
    for (name, body, crc, wire) in EXPECTED {
        let b = unhex(body);
        assert_eq!(ref_crc(&b), *crc, "{name}: crc");
        assert_eq!(hex(&ref_frame(&b)), *wire, "{name}: wire");
    }
}

#[test]
fn v3_layouts_and_sizes() {
    assert_eq!(PROTOCOL_VERSION, 3);
    // The challenge follows v2's fields; v3's four device-loop fields close the payload.
    let state = EXPECTED.iter().find(|e| e.0 == "state").unwrap();
    let b = unhex(state.1);
    assert_eq!(b.len(), 5 + 31);
    assert_eq!(&b[24..28], &0x1234_5678u32.to_le_bytes());
    assert_eq!(&b[28..30], &(-1234i16).to_le_bytes());
    assert_eq!(unhex(state.3).len(), STATE_FRAME_BYTES);
    assert_eq!(STATE_FRAME_BYTES, 40);
    assert_eq!(Message::payload_len(0x08), Some(4));
    assert_eq!(Message::payload_len(0x09), Some(17));
    assert_eq!(Message::payload_len(0x82), Some(31));
    // The SI accessors of the v3 fields.
    let Message::State(st) = vectors().into_iter().find(|v| v.0 == "state").unwrap().1 else {
        panic!()
    };
    assert!((st.force_n() + 12.34).abs() < 1e-12 && (st.k_rendered() - 300.0).abs() < 1e-9);
    assert_eq!(st.setpoint_age_s(), Some(0.012));
    let sp = SetpointCmd::from_si(1, 0.4, 0.33, 200.0, 0.0, 0.03, 10.0).unwrap();
    let Message::Setpoint(doc) = vectors().into_iter().find(|v| v.0 == "setpoint").unwrap().1
    else {
        panic!()
    };
    assert_eq!(sp, doc);
    assert!(SetpointCmd::from_si(1, 0.9, 0.33, 200.0, 0.0, 0.03, 10.0).is_err());
    assert!(SetpointCmd::from_si(1, 0.4, 0.33, -1.0, 0.0, 0.03, 10.0).is_err());
    assert!(SetpointCmd::from_si(1, 0.4, 0.33, f64::NAN, 0.0, 0.03, 10.0).is_err());
    assert!(SetpointCmd::from_si(1, 0.4, 0.33, 200.0, 0.1, 0.03, 10.0).is_err());
    // Every type's largest frame fits the decoder's bounds.
    for t in 0u8..=0xFF {
        if let Some(n) = Message::payload_len(t) {
            assert!(5 + n <= MAX_BODY, "type {t:#x}");
            assert!(5 + n + 2 + 2 <= MAX_FRAME, "type {t:#x}");
        }
    }
    // Every reason code round-trips; 0 and 15 are unknown.
    for r in NackReason::ALL {
        assert_eq!(NackReason::from_u8(r as u8), Some(r));
    }
    assert_eq!(NackReason::from_u8(0), None);
    assert_eq!(NackReason::from_u8(15), None);
}
