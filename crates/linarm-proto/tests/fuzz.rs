//! The decoder under random and corrupted input: never panics, bounded, resynchronises within one
//! frame after garbage. `LINARM_FUZZ_INPUTS` scales the long run (default 1 000 000 corrupted inputs,
//! about 10⁸ bytes, a few seconds).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use linarm_proto::{
    DeviceState, Faults, Message, MotorTargets, Packet, PacketDecoder, Status, Switches,
};
use proptest::prelude::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

fn random_message(r: &mut Rng) -> Message {
    match r.below(6) {
        0 => Message::Targets(MotorTargets {
            v1: r.next() as i32,
            v2: r.next() as i32,
        }),
        1 => Message::State(DeviceState {
            seq: 0,
            ack: 0,
            device_time_us: r.next() as u32,
            motor1: r.next() as i32,
            motor2: r.next() as i32,
            handle: r.next() as i16,
            switches: Switches(r.next() as u8),
            status: Status(r.next() as u16),
            faults: Faults(r.next() as u16),
            challenge: r.next() as u32,
            force_cn: r.next() as i16,
            k_rendered_dnm: r.next() as u16,
            setpoint_age_ms: r.next() as u16,
            overruns: r.next() as u16,
        }),
        2 => Message::Heartbeat,
        3 => Message::ClearEStop {
            challenge: r.next() as u32,
        },
        4 => Message::Setpoint(linarm_proto::SetpointCmd {
            mode: r.next() as u8,
            x_ref_um: r.next() as i32,
            x_anchor_um: r.next() as i32,
            k_d_dnm: r.next() as u16,
            corridor_um: r.next() as u16,
            admittance_tau_dms: r.next() as u16,
            min_damping_dns: r.next() as u16,
        }),
        _ => Message::Home,
    }
}

fn with_header(m: Message, seq: u16, ack: u16) -> Message {
    match m {
        Message::State(mut s) => {
            s.seq = seq;
            s.ack = ack;
            Message::State(s)
        }
        m => m,
    }
}

fn feed(d: &mut PacketDecoder, bytes: &[u8]) -> Vec<Packet> {
    bytes.iter().filter_map(|&b| d.push(b)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let mut d = PacketDecoder::new();
        let _ = feed(&mut d, &bytes);
    }

    #[test]
    fn resync_within_one_frame_after_garbage(
        garbage in proptest::collection::vec(any::<u8>(), 0..600),
        seed in any::<u64>(),
    ) {
        let mut r = Rng(seed | 1);
        let mut d = PacketDecoder::new();
        let _ = feed(&mut d, &garbage);
        let msgs: Vec<_> = (0..3u16).map(|i| (with_header(random_message(&mut r), 100 + i, 7), 100 + i)).collect();
        let mut got = Vec::new();
        for (m, seq) in &msgs {
            got.extend(feed(&mut d, m.encode(*seq, 7).as_bytes()));
        }
        // The first frame may merge with the garbage; every later frame decodes exactly.
        let tail: Vec<_> = got.iter().filter(|p| p.seq >= 101).collect();
        prop_assert_eq!(tail.len(), 2);
        prop_assert_eq!(tail[0].msg, msgs[1].0);
        prop_assert_eq!(tail[1].msg, msgs[2].0);
    }
}

/// A long deterministic run of corrupted inputs, each one of: random garbage (with or without
/// delimiters), a frame with a flipped bit, a dropped or inserted byte, a truncated frame, a duplicated
/// frame, or a clean frame; each followed by two clean frames. Valid frames interleaved with garbage, flips, drops, insertions,
/// truncations and duplicates. Every decoded packet must be one that was sent (CRC-16 false positives
/// on garbage are possible at ~2⁻¹⁶ per bad frame, and are counted, not failed, below a bound), and
/// the frame right after any corruption's following delimiter must decode.
#[test]
fn a_million_corrupted_inputs() {
    let inputs: u64 = std::env::var("LINARM_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1_000_000);
    let mut r = Rng(0x1234_5678_9ABC_DEF1);
    let mut d = PacketDecoder::new();
    let mut fed = 0u64;
    let mut seq = 0u16;
    let (mut sent_clean, mut got_clean, mut bogus, mut resync_checks) = (0u64, 0u64, 0u64, 0u64);
    let mut stream = Vec::with_capacity(256);
    while resync_checks < inputs {
        stream.clear();
        let kind = r.below(10);
        // Some corruption.
        match kind {
            0 => (0..r.below(300)).for_each(|_| stream.push(r.next() as u8)),
            1 => (0..r.below(300)).for_each(|_| stream.push(r.next() as u8 | 1)), // no delimiter at all
            _ => {}
        }
        seq = seq.wrapping_add(1);
        let m = with_header(random_message(&mut r), seq, 0);
        let mut f = m.encode(seq, 0).as_bytes().to_vec();
        let corrupted = match kind {
            2 => {
                let i = r.below(f.len() as u64) as usize;
                f[i] ^= 1 << r.below(8);
                true
            }
            3 => {
                let i = r.below(f.len() as u64 - 1) as usize;
                f.remove(i);
                true
            }
            4 => {
                let i = r.below(f.len() as u64) as usize;
                f.insert(i, r.next() as u8);
                true
            }
            5 => {
                f.truncate(r.below(f.len() as u64 - 1) as usize);
                true
            }
            _ => false,
        };
        stream.extend_from_slice(&f);
        if kind == 6 {
            stream.extend_from_slice(&f); // duplicate: decodes twice, same seq
        }
        // Two clean frames follow: the first may merge with a corrupted frame that lost its
        // delimiter; the second must always decode (resynchronisation within one frame).
        let first_seq = seq.wrapping_add(1);
        let first = with_header(random_message(&mut r), first_seq, 0);
        stream.extend_from_slice(first.encode(first_seq, 0).as_bytes());
        seq = seq.wrapping_add(2);
        let check = with_header(random_message(&mut r), seq, 0);
        stream.extend_from_slice(check.encode(seq, 0).as_bytes());
        let got = feed(&mut d, &stream);
        fed += stream.len() as u64;
        let found_check = got.iter().any(|p| p.seq == seq && p.msg == check);
        assert!(
            found_check,
            "no resync after corruption kind {kind} at byte {fed}"
        );
        resync_checks += 1;
        for p in &got {
            let ok = (p.seq == seq && p.msg == check)
                || (p.seq == first_seq && p.msg == first)
                || (p.seq == seq.wrapping_sub(2) && p.msg == m);
            if !ok {
                bogus += 1;
            } else if p.seq == seq.wrapping_sub(2) {
                got_clean += 1;
            }
        }
        // A clean frame right after garbage without a trailing delimiter merges with it (by design).
        if !corrupted && kind >= 6 {
            sent_clean += if kind == 6 { 2 } else { 1 };
        }
    }
    assert!(fed >= 1_000_000 || inputs < 10_000, "only {fed} bytes");
    // Every clean frame not preceded by garbage decodes (duplicates twice).
    assert!(got_clean >= sent_clean, "clean {got_clean} < {sent_clean}");
    assert!(bogus <= 2 + fed / 1_000_000, "bogus packets {bogus}");
    let st = d.frame_stats();
    eprintln!("{inputs} corrupted inputs, {fed} bytes, {bogus} bogus packets, {st:?}");
    assert!(st.overflows > 0 && st.bad_frames > 0);
}
