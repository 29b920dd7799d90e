//! COBS and CRC-16 primitives and the frame decoder, byte level.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_proto::framing::{cobs_decode, cobs_encode, crc16, encode_frame};
use linarm_proto::{FrameDecoder, FrameFault, MAX_FRAME};

#[test]
fn crc_check_value() {
    assert_eq!(crc16(b"123456789"), 0x31C3);
}

#[test]
fn cobs_round_trip_with_zeros_and_long_runs() {
    for input in [
        vec![],
        vec![0],
        vec![0, 0],
        vec![1, 2, 0, 3],
        (1..=254u8).collect::<Vec<_>>(),
        (0..=255u8).cycle().take(600).collect::<Vec<_>>(),
    ] {
        let mut enc = vec![0u8; input.len() + input.len() / 254 + 2];
        let n = cobs_encode(&input, &mut enc).unwrap();
        assert!(!enc[..n].contains(&0));
        let mut dec = vec![0u8; input.len() + 1];
        let m = cobs_decode(&enc[..n], &mut dec).unwrap();
        assert_eq!(&dec[..m], &input[..]);
    }
}

#[test]
fn frame_round_trip() {
    let mut out = [0u8; MAX_FRAME];
    let n = encode_frame(&[0x05, 0, 0, 1, 2], &mut out).unwrap();
    let mut d = FrameDecoder::new();
    let mut got = None;
    for &b in &out[..n] {
        if let Some(r) = d.push(b) {
            got = Some(r.unwrap().to_vec());
        }
    }
    assert_eq!(got.unwrap(), vec![0x05, 0, 0, 1, 2]);
}

#[test]
fn overflow_without_delimiter_is_bounded_and_resyncs() {
    let mut d = FrameDecoder::new();
    let mut overflow = 0;
    for _ in 0..1000 {
        if let Some(Err(FrameFault::Overflow)) = d.push(0x55) {
            overflow += 1;
        }
    }
    assert_eq!(overflow, 1, "reported once per run");
    assert!(
        d.push(0).is_none(),
        "the delimiter ends the discarded run silently"
    );
    let mut out = [0u8; MAX_FRAME];
    let n = encode_frame(&[0x06, 1, 0, 0, 0], &mut out).unwrap();
    let got: Vec<_> = out[..n]
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.map(<[u8]>::to_vec)))
        .collect();
    assert_eq!(got, vec![Ok(vec![0x06, 1, 0, 0, 0])]);
}

#[test]
fn bad_crc_and_bad_cobs_are_reported_not_delivered() {
    let mut d = FrameDecoder::new();
    let mut out = [0u8; MAX_FRAME];
    let n = encode_frame(&[0x06, 1, 0, 0, 0], &mut out).unwrap();
    out[1] ^= 0x80; // the type byte: stays non-zero, breaks the CRC
    let got: Vec<_> = out[..n]
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.is_ok()))
        .collect();
    assert_eq!(got, vec![false]);
    // A COBS code that runs past the end.
    let got: Vec<_> = [0x09u8, 1, 2, 0]
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.err()))
        .collect();
    assert_eq!(got, vec![Some(FrameFault::Cobs)]);
    assert_eq!(d.stats().bad_frames, 2);
}

/// COBS(body ‖ crc) ‖ 0x00 for any body length (the crate's encoder refuses bodies > MAX_BODY).
fn frame_any(body: &[u8]) -> Vec<u8> {
    let mut raw = body.to_vec();
    raw.extend_from_slice(&crc16(body).to_le_bytes());
    let mut enc = vec![0u8; raw.len() + 2];
    let n = cobs_encode(&raw, &mut enc).unwrap();
    enc.truncate(n);
    enc.push(0);
    enc
}

#[test]
fn the_longest_frame_is_52_bytes_with_its_delimiter_and_one_more_is_an_overflow() {
    use linarm_proto::{MAX_BODY, MAX_ENCODED};
    assert_eq!((MAX_BODY, MAX_ENCODED, MAX_FRAME), (48, 51, 52));
    // A 48-byte body (no zero byte): 50 bytes with the CRC, 51 after COBS, 52 with the 0x00.
    let body: Vec<u8> = (1..=48u8).collect();
    let wire = frame_any(&body);
    assert_eq!(wire.len(), MAX_FRAME);
    let mut out = [0u8; MAX_FRAME];
    assert_eq!(encode_frame(&body, &mut out), Some(MAX_FRAME));
    assert_eq!(&out[..], &wire[..]);
    let mut d = FrameDecoder::new();
    let got: Vec<_> = wire
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.map(<[u8]>::to_vec)))
        .collect();
    assert_eq!(got, vec![Ok(body.clone())]);
    // A 49-byte body: 52 non-zero bytes before the 0x00 — the 52nd is an overflow, nothing delivered.
    let long: Vec<u8> = (1..=49u8).collect();
    assert!(encode_frame(&long, &mut out).is_none());
    let wire = frame_any(&long);
    assert_eq!(wire.len(), MAX_FRAME + 1);
    let got: Vec<_> = wire
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.map(<[u8]>::to_vec)))
        .collect();
    assert_eq!(got, vec![Err(FrameFault::Overflow)]);
    assert_eq!(d.stats().overflows, 1);
    // The decoder is in sync again right after: the 48-byte frame decodes.
    let got: Vec<_> = frame_any(&body)
        .iter()
        .filter_map(|&b| d.push(b).map(|r| r.map(<[u8]>::to_vec)))
        .collect();
    assert_eq!(got, vec![Ok(body)]);
}
