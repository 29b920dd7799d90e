//! The framing's own COBS against the `cobs` crate (0.5, `default-features = false`), on the frames
//! the link carries: a v3 state (36-byte body + CRC = 38 bytes, 40 on the wire) and a 14-byte set-point-sized body; the state
//! with and without zero bytes. Both encoders give the same bytes (`tests/cobs_reference.rs`).
//!
//! `cargo bench -p linarm-proto --bench cobs -- --warm-up-time 1 --measurement-time 3`. Figures on
//! this machine kind (2 cores, load ≈ 1, 2026-12-16), per call (set-point: two runs):
//!
//! | case | ours encode | `cobs` encode | ours decode | `cobs` decode |
//! |---|---|---|---|---|
//! | state 38 B, every third byte 0 | 62 ns | 120 ns | 99 ns | 140 ns |
//! | state 38 B, no zero | 68 ns | 96 ns | 44 ns | 90 ns |
//! | set-point 14 B | 25–32 ns | 37–56 ns | 25–28 ns | 45–74 ns |
//!
//! Ours is 1.4–1.9× faster to encode and 1.4–2.3× faster to decode (the crate's decoder is a
//! general streaming state machine; ours decodes a buffered frame in one pass), and needs no
//! dependency (`cobs` 0.5 pulls `heapless`): so the framing keeps its own, as `docs/protocol.md` says.
#![allow(clippy::expect_used, missing_docs)]
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn cases() -> Vec<(&'static str, Vec<u8>)> {
    // A state-like body: small integers (many zero bytes) …
    let mut state: Vec<u8> = (0u8..38).map(|i| if i % 3 == 0 { 0 } else { i }).collect();
    state[0] = 0x82;
    // … and the worst case for branch prediction: no zero at all.
    let dense: Vec<u8> = (1u8..=38).collect();
    let setpoint: Vec<u8> = (0u8..14).map(|i| i.wrapping_mul(37)).collect();
    vec![
        ("state38_zeros", state),
        ("state38_dense", dense),
        ("setpoint14", setpoint),
    ]
}

fn bench(c: &mut Criterion) {
    for (name, raw) in cases() {
        let mut enc = [0u8; 64];
        let n = linarm_proto::framing::cobs_encode(&raw, &mut enc).expect("fits");
        let encoded = enc[..n].to_vec();
        let mut g = c.benchmark_group(format!("cobs/{name}"));
        g.bench_function("encode/ours", |b| {
            let mut out = [0u8; 64];
            b.iter(|| linarm_proto::framing::cobs_encode(black_box(&raw), &mut out))
        });
        g.bench_function("encode/cobs-crate", |b| {
            let mut out = [0u8; 64];
            b.iter(|| cobs::try_encode(black_box(&raw), &mut out).ok())
        });
        g.bench_function("decode/ours", |b| {
            let mut out = [0u8; 64];
            b.iter(|| linarm_proto::framing::cobs_decode(black_box(&encoded), &mut out))
        });
        g.bench_function("decode/cobs-crate", |b| {
            let mut out = [0u8; 64];
            b.iter(|| cobs::decode(black_box(&encoded), &mut out).ok())
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
