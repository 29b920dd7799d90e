//! The serial wire in both directions: byte-time emulation at the configured baud, bounded buffers,
//! and byte-level fault injection.

use std::collections::VecDeque;

/// Byte-level corruption pending on one direction.
#[derive(Debug, Clone, Default)]
pub(crate) struct Corruption {
    pub drop: u32,
    pub flip: u32,
    pub mask: u8,
}

impl Corruption {
    /// Applies pending corruption to one byte; `None` if dropped.
    pub fn apply(&mut self, b: u8) -> Option<u8> {
        if self.drop > 0 {
            self.drop -= 1;
            return None;
        }
        if self.flip > 0 {
            self.flip -= 1;
            return Some(b ^ self.mask);
        }
        Some(b)
    }
}

/// One direction of the wire: bytes with the simulated time at which their last bit has arrived.
#[derive(Debug, Clone)]
pub(crate) struct Wire {
    /// (arrival time \[ns\], byte).
    queue: VecDeque<(u64, u8)>,
    /// When the wire becomes free. Unit: \[ns\].
    free_at: u64,
    /// Time per byte (10 bits, 8N1); 0 disables byte-time emulation. Unit: \[ns\].
    pub byte_ns: u64,
    /// Bound on queued bytes (transmit buffer); 0 = unbounded.
    pub capacity: usize,
    pub corruption: Corruption,
}

impl Wire {
    pub fn new(baud: u32, emulate: bool, capacity: usize) -> Self {
        let byte_ns = if emulate {
            10_000_000_000 / u64::from(baud.max(1))
        } else {
            0
        };
        Self {
            queue: VecDeque::new(),
            free_at: 0,
            byte_ns,
            capacity,
            corruption: Corruption::default(),
        }
    }

    /// Whether a frame of `n` bytes fits.
    pub fn fits(&self, n: usize) -> bool {
        self.capacity == 0 || self.queue.len() + n <= self.capacity
    }

    /// Queues bytes sent at `now` \[ns\], applying byte corruption.
    pub fn send(&mut self, now: u64, bytes: &[u8]) {
        for &b in bytes {
            if let Some(b) = self.corruption.apply(b) {
                self.push_raw(now, b);
            }
        }
    }

    /// Queues one byte without corruption.
    pub fn push_raw(&mut self, now: u64, b: u8) {
        let start = self.free_at.max(now);
        self.free_at = start + self.byte_ns;
        self.queue.push_back((self.free_at, b));
    }

    /// Pops every byte that has arrived by `now` \[ns\] into `out`.
    pub fn arrived(&mut self, now: u64, out: &mut Vec<u8>) {
        while let Some(&(t, b)) = self.queue.front() {
            if t > now {
                break;
            }
            out.push(b);
            self.queue.pop_front();
        }
    }

    /// Pops at most one arrived byte.
    pub fn pop_arrived(&mut self, now: u64) -> Option<u8> {
        match self.queue.front() {
            Some(&(t, b)) if t <= now => {
                self.queue.pop_front();
                Some(b)
            }
            _ => None,
        }
    }

    /// Drops everything queued (cable unplugged).
    pub fn clear(&mut self, now: u64) {
        self.queue.clear();
        self.free_at = now;
    }
}
