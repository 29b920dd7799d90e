//! The bounded receive queue between the UART interrupt and the receive thread.

/// Largest receive queue the firmware core supports. Unit: \[byte\].
pub const RX_QUEUE_CAPACITY: usize = 256;

/// A fixed-capacity FIFO of bytes (no allocation). Its usable size is set at construction (ChibiOS's
/// `SERIAL_BUFFERS_SIZE` default is 16 bytes); a byte pushed into a full queue is refused.
#[derive(Debug, Clone)]
pub struct RxQueue {
    buf: [u8; RX_QUEUE_CAPACITY],
    head: usize,
    len: usize,
    size: usize,
}

impl RxQueue {
    /// An empty queue holding at most `size` bytes, clamped to \[1, [`RX_QUEUE_CAPACITY`]\].
    pub fn new(size: usize) -> Self {
        Self {
            buf: [0; RX_QUEUE_CAPACITY],
            head: 0,
            len: 0,
            size: size.clamp(1, RX_QUEUE_CAPACITY),
        }
    }

    /// Appends `b`; `false` (and nothing stored) if the queue is full.
    pub fn push(&mut self, b: u8) -> bool {
        if self.len >= self.size {
            return false;
        }
        let i = (self.head + self.len) % RX_QUEUE_CAPACITY;
        if let Some(slot) = self.buf.get_mut(i) {
            *slot = b;
            self.len += 1;
            true
        } else {
            false
        }
    }

    /// Removes and returns the oldest byte.
    pub fn pop(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let b = self.buf.get(self.head).copied();
        self.head = (self.head + 1) % RX_QUEUE_CAPACITY;
        self.len -= 1;
        b
    }

    /// Bytes waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether the next push would be refused.
    pub fn is_full(&self) -> bool {
        self.len >= self.size
    }

    /// The usable size. Unit: \[byte\].
    pub fn size(&self) -> usize {
        self.size
    }

    /// Drops everything waiting.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_order_bounded_size_and_wrap_around() {
        let mut q = RxQueue::new(16);
        for round in 0..40u8 {
            for k in 0..16u8 {
                assert!(q.push(round.wrapping_mul(16).wrapping_add(k)));
            }
            assert!(q.is_full());
            assert!(!q.push(0xFF), "17th byte refused");
            assert_eq!(q.len(), 16);
            for k in 0..16u8 {
                assert_eq!(q.pop(), Some(round.wrapping_mul(16).wrapping_add(k)));
            }
            assert!(q.is_empty() && q.pop().is_none());
        }
        assert_eq!(RxQueue::new(0).size(), 1);
        assert_eq!(RxQueue::new(10_000).size(), RX_QUEUE_CAPACITY);
    }
}
