//! The lockstep simulator relies on one kernel property of Linux pseudo-terminals: once `write()` on
//! one side has returned, a non-blocking read on the other side sees the bytes (n_tty flushes the pending
//! buffer work before reporting "no data"). This test checks it, many times, in both directions.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::time::Duration;

#[test]
fn written_bytes_are_immediately_readable_both_ways() {
    let (mut master, slave) = TTYPort::pair().unwrap();
    let path = slave.name().unwrap();
    let mut host = serialport::new(&path, 1_000_000)
        .timeout(Duration::ZERO)
        .open_native()
        .unwrap();
    master.set_timeout(Duration::ZERO).unwrap();
    let mut buf = [0u8; 64];
    let mut misses = 0;
    for i in 0..20_000u32 {
        let frame = [1u8, 2, 3, (i & 0xFF) as u8 | 1, 0];
        master.write_all(&frame).unwrap();
        let n = host.read(&mut buf).unwrap_or(0);
        if n != frame.len() {
            misses += 1;
        }
        host.write_all(&frame[..3]).unwrap();
        let n = master.read(&mut buf).unwrap_or(0);
        if n != 3 {
            misses += 1;
        }
    }
    drop(slave);
    assert_eq!(misses, 0);
}
