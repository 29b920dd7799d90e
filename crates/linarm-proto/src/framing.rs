//! Framing: COBS (Cheshire & Baker 1999) over `body ‖ CRC-16/XMODEM(body)`, 0x00-terminated.
//!
//! A frame on the wire is `COBS(body ‖ crc_lo ‖ crc_hi) ‖ 0x00`. The decoder is incremental, uses a fixed
//! buffer, never panics, and resynchronises at the next 0x00 after any garbage, overflow or bad CRC.

use crc::{Crc, CRC_16_XMODEM};

/// CRC-16/XMODEM (poly 0x1021, init 0, no reflection); check value 0x31C3 for `b"123456789"`.
pub const CRC16: Crc<u16> = Crc::<u16>::new(&CRC_16_XMODEM);

/// Largest body (header + payload, without the CRC). Unit: \[byte\].
pub const MAX_BODY: usize = 48;
/// Largest encoded frame without the delimiter: COBS adds exactly one byte to the 50-byte
/// `body ‖ crc` (any block shorter than 254 bytes). The decoder buffers at most this many non-zero
/// bytes; one more without a 0x00 is an overflow. Unit: \[byte\].
pub const MAX_ENCODED: usize = MAX_BODY + 2 + 1;
/// Largest encoded frame including the 0x00 delimiter (51 + 1 = 52). Unit: \[byte\].
pub const MAX_FRAME: usize = MAX_ENCODED + 1;

/// CRC-16/XMODEM of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// COBS-encodes `input` into `out`, returning the encoded length (no delimiter), or `None` if `out` is
/// too small. Output never contains 0x00.
pub fn cobs_encode(input: &[u8], out: &mut [u8]) -> Option<usize> {
    let mut code_idx = 0usize;
    let mut write = 1usize;
    let mut code: u8 = 1;
    *out.get_mut(code_idx)? = 0;
    for &b in input {
        if b == 0 {
            *out.get_mut(code_idx)? = code;
            code_idx = write;
            *out.get_mut(code_idx)? = 0;
            write += 1;
            code = 1;
        } else {
            *out.get_mut(write)? = b;
            write += 1;
            code += 1;
            if code == 0xFF {
                *out.get_mut(code_idx)? = code;
                code_idx = write;
                *out.get_mut(code_idx)? = 0;
                write += 1;
                code = 1;
            }
        }
    }
    *out.get_mut(code_idx)? = code;
    Some(write)
}

/// COBS-decodes `input` (no delimiter) into `out`, returning the decoded length, or `None` if the input
/// is malformed (a 0x00 inside, a code running past the end) or `out` is too small.
pub fn cobs_decode(input: &[u8], out: &mut [u8]) -> Option<usize> {
    let mut read = 0usize;
    let mut write = 0usize;
    while read < input.len() {
        let code = *input.get(read)?;
        if code == 0 {
            return None;
        }
        read += 1;
        for _ in 1..code {
            let b = *input.get(read)?;
            if b == 0 {
                return None;
            }
            *out.get_mut(write)? = b;
            write += 1;
            read += 1;
        }
        if code != 0xFF && read < input.len() {
            *out.get_mut(write)? = 0;
            write += 1;
        }
    }
    Some(write)
}

/// Encodes `body` as one complete frame (COBS, CRC, delimiter) into `out`; returns the length or
/// `None` if `body` exceeds [`MAX_BODY`].
pub fn encode_frame(body: &[u8], out: &mut [u8; MAX_FRAME]) -> Option<usize> {
    if body.len() > MAX_BODY {
        return None;
    }
    let mut raw = [0u8; MAX_BODY + 2];
    raw.get_mut(..body.len())?.copy_from_slice(body);
    let crc = crc16(body).to_le_bytes();
    raw.get_mut(body.len()..body.len() + 2)?
        .copy_from_slice(&crc);
    let n = cobs_encode(raw.get(..body.len() + 2)?, out.as_mut_slice())?;
    *out.get_mut(n)? = 0;
    Some(n + 1)
}

/// Why the decoder dropped bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameFault {
    /// More than [`MAX_ENCODED`] (51) non-zero bytes without a delimiter: discarded up to the next 0x00.
    Overflow,
    /// Invalid COBS encoding.
    Cobs,
    /// The CRC did not match.
    Crc,
    /// Decoded body shorter than a CRC.
    TooShort,
}

/// Counters kept by the decoder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Frames with a valid CRC.
    pub frames: u64,
    /// Frames dropped for bad COBS, CRC or length.
    pub bad_frames: u64,
    /// Buffer overflows (runs of more than [`MAX_ENCODED`] non-zero bytes without a delimiter).
    pub overflows: u64,
    /// Bytes consumed in total. Unit: \[byte\].
    pub bytes: u64,
}

/// Incremental frame decoder with a bounded buffer.
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    buf: [u8; MAX_ENCODED],
    len: usize,
    overflowed: bool,
    body: [u8; MAX_BODY + 2],
    body_len: usize,
    stats: DecoderStats,
}

impl Default for FrameDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameDecoder {
    /// An empty decoder.
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_ENCODED],
            len: 0,
            overflowed: false,
            body: [0; MAX_BODY + 2],
            body_len: 0,
            stats: DecoderStats {
                frames: 0,
                bad_frames: 0,
                overflows: 0,
                bytes: 0,
            },
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Drops any partial frame (e.g. after a reconnect).
    pub fn reset(&mut self) {
        self.len = 0;
        self.overflowed = false;
    }

    /// Feeds one byte. Returns `Some(Ok(body))` (CRC checked and stripped) when a frame completes,
    /// `Some(Err(_))` when a delimiter ends a bad frame or the buffer overflows, `None` otherwise.
    pub fn push(&mut self, byte: u8) -> Option<Result<&[u8], FrameFault>> {
        self.stats.bytes = self.stats.bytes.wrapping_add(1);
        if byte != 0 {
            if self.overflowed {
                return None;
            }
            match self.buf.get_mut(self.len) {
                Some(slot) => {
                    *slot = byte;
                    self.len += 1;
                    None
                }
                None => {
                    self.overflowed = true;
                    self.len = 0;
                    self.stats.overflows += 1;
                    Some(Err(FrameFault::Overflow))
                }
            }
        } else {
            let len = self.len;
            let overflowed = self.overflowed;
            self.len = 0;
            self.overflowed = false;
            if overflowed || len == 0 {
                return None;
            }
            match self.finish(len) {
                Ok(n) => {
                    self.stats.frames += 1;
                    self.body.get(..n).map(Ok)
                }
                Err(e) => {
                    self.stats.bad_frames += 1;
                    Some(Err(e))
                }
            }
        }
    }

    fn finish(&mut self, len: usize) -> Result<usize, FrameFault> {
        let enc = self.buf.get(..len).ok_or(FrameFault::Cobs)?;
        let n = cobs_decode(enc, &mut self.body).ok_or(FrameFault::Cobs)?;
        if n < 3 {
            return Err(FrameFault::TooShort);
        }
        let body_len = n - 2;
        let body = self.body.get(..body_len).ok_or(FrameFault::TooShort)?;
        let lo = *self.body.get(body_len).ok_or(FrameFault::TooShort)?;
        let hi = *self.body.get(body_len + 1).ok_or(FrameFault::TooShort)?;
        if crc16(body) != u16::from_le_bytes([lo, hi]) {
            return Err(FrameFault::Crc);
        }
        self.body_len = body_len;
        Ok(body_len)
    }
}
