//! UART0 of the LM3S6965 (a PL011 at 0x4000_C000, IRQ 5): receive interrupt into a ring buffer,
//! transmit by polling the FIFO flag, whole frames or nothing.
//!
//! Register offsets and bits are the Stellaris LM3S6965 data sheet's (§13, "UART"), which QEMU
//! emulates as its `pl011_luminary` model. QEMU ignores the baud rate (the bytes go to the pty as
//! fast as the host reads them), so the divisor below only documents what real silicon would get.

use core::cell::RefCell;
use core::ptr::{read_volatile, write_volatile};
use cortex_m::interrupt::Mutex;

const UART0: usize = 0x4000_C000;
const DR: usize = 0x000;
const FR: usize = 0x018;
const IBRD: usize = 0x024;
const FBRD: usize = 0x028;
const LCRH: usize = 0x02C;
const CTL: usize = 0x030;
const IM: usize = 0x038;
const ICR: usize = 0x044;

const FR_RXFE: u32 = 1 << 4;
const FR_TXFF: u32 = 1 << 5;
const LCRH_FEN: u32 = 1 << 4;
const LCRH_WLEN_8: u32 = 0b11 << 5;
const CTL_UARTEN: u32 = 1 << 0;
const CTL_TXE: u32 = 1 << 8;
const CTL_RXE: u32 = 1 << 9;
const IM_RXIM: u32 = 1 << 4;
const IM_RTIM: u32 = 1 << 6;

/// System control: run-mode clock gating (RCGC1 bit 0 = UART0, RCGC2 bit 0 = GPIO port A).
const RCGC1: usize = 0x400F_E104;
const RCGC2: usize = 0x400F_E108;
/// GPIO port A: PA0 = U0Rx, PA1 = U0Tx as alternate functions, digital enable.
const GPIOA_AFSEL: usize = 0x4000_4420;
const GPIOA_DEN: usize = 0x4000_451C;

/// The NVIC number of UART0 on the LM3S6965.
pub const UART0_IRQ: u16 = 5;

/// Receive ring buffer size (the core's own bounded receive queue sits behind it). When it is
/// full the receive interrupt is masked until the main loop has taken bytes out, so the FIFO
/// fills and QEMU leaves further bytes in the pty: nothing is lost here.
const RX_RING: usize = 1024;

struct Ring {
    buf: [u8; RX_RING],
    head: usize,
    len: usize,
}

static RX: Mutex<RefCell<Ring>> = Mutex::new(RefCell::new(Ring {
    buf: [0; RX_RING],
    head: 0,
    len: 0,
}));

fn reg(off: usize) -> *mut u32 {
    (UART0 + off) as *mut u32
}

fn rd(addr: *mut u32) -> u32 {
    // SAFETY: a memory-mapped register of the LM3S6965 (addresses from the data sheet).
    unsafe { read_volatile(addr) }
}

fn wr(addr: *mut u32, v: u32) {
    // SAFETY: as `rd`.
    unsafe { write_volatile(addr, v) }
}

/// The UART0 driver. One exists (made by [`Uart::init`]).
pub struct Uart {
    _private: (),
}

impl Uart {
    /// Clocks, pins, 8N1 with the FIFOs on, receive (and receive-timeout) interrupts; unmasks the
    /// interrupt in the NVIC. `sysclk_hz` and `baud` set the divisor (ignored by QEMU).
    pub fn init(sysclk_hz: u32, baud: u32) -> Self {
        wr(RCGC1 as *mut u32, rd(RCGC1 as *mut u32) | 1);
        wr(RCGC2 as *mut u32, rd(RCGC2 as *mut u32) | 1);
        wr(GPIOA_AFSEL as *mut u32, rd(GPIOA_AFSEL as *mut u32) | 0b11);
        wr(GPIOA_DEN as *mut u32, rd(GPIOA_DEN as *mut u32) | 0b11);
        wr(reg(CTL), 0);
        // Divisor = sysclk / (16 · baud), in 1/64ths (data sheet §13.3.2).
        let div64 = (u64::from(sysclk_hz) * 4 + u64::from(baud) / 2) / u64::from(baud.max(1));
        wr(reg(IBRD), (div64 >> 6) as u32);
        wr(reg(FBRD), (div64 & 0x3F) as u32);
        wr(reg(LCRH), LCRH_WLEN_8 | LCRH_FEN);
        wr(reg(IM), IM_RXIM | IM_RTIM);
        wr(reg(CTL), CTL_UARTEN | CTL_TXE | CTL_RXE);
        // SAFETY: the handler (`on_interrupt`) only touches the ring through its mutex.
        unsafe { cortex_m::peripheral::NVIC::unmask(crate::Irq(UART0_IRQ)) };
        Self { _private: () }
    }

    /// The oldest received byte, if any.
    pub fn read(&mut self) -> Option<u8> {
        cortex_m::interrupt::free(|cs| {
            let mut r = RX.borrow(cs).borrow_mut();
            if r.len == 0 {
                return None;
            }
            let b = r.buf[r.head];
            r.head = (r.head + 1) % RX_RING;
            r.len -= 1;
            // Room again: take interrupts (a no-op unless the handler masked them).
            wr(reg(IM), IM_RXIM | IM_RTIM);
            Some(b)
        })
    }

    /// Writes one whole frame, or nothing if the transmit FIFO is full now (never a partial frame:
    /// QEMU's PL011 takes each byte at once, so a full FIFO means the host end is not draining).
    pub fn write_frame(&mut self, frame: &[u8]) -> bool {
        if rd(reg(FR)) & FR_TXFF != 0 {
            return false;
        }
        for &b in frame {
            while rd(reg(FR)) & FR_TXFF != 0 {}
            wr(reg(DR), u32::from(b));
        }
        true
    }
}

/// Whether received bytes wait in the ring (called with interrupts masked, before sleeping).
pub fn rx_pending() -> bool {
    cortex_m::interrupt::free(|cs| RX.borrow(cs).borrow().len > 0)
}

/// The UART0 interrupt: drain the receive FIFO into the ring.
pub fn on_interrupt() {
    cortex_m::interrupt::free(|cs| {
        let mut r = RX.borrow(cs).borrow_mut();
        while r.len < RX_RING && rd(reg(FR)) & FR_RXFE == 0 {
            let tail = (r.head + r.len) % RX_RING;
            r.buf[tail] = (rd(reg(DR)) & 0xFF) as u8;
            r.len += 1;
        }
        if r.len == RX_RING {
            // Full: leave the rest in the FIFO (and the pty) until `read` makes room.
            wr(reg(IM), 0);
        }
        wr(reg(ICR), IM_RXIM | IM_RTIM);
    });
}
