//! The programming port's UART (URXD = PA8, UTXD = PA9, wired to the ATmega16U2 USB bridge):
//! 8N1 at 1 000 000 baud, receive and transmit by interrupt through two rings.
//!
//! Data sheet §34 (UART). The transmit ring holds whole frames: a frame that does not fit now is
//! refused whole (`Board::uart_write` → false), never cut.

use atsam3x8e::{Interrupt, PIOA, UART};
use core::cell::RefCell;
use cortex_m::interrupt::Mutex;

const RX_RING: usize = 256;
/// The transmit buffer: 512 bytes, as the host simulator's (docs/protocol.md §1).
const TX_RING: usize = 512;

struct Ring<const N: usize> {
    buf: [u8; N],
    head: usize,
    len: usize,
}

impl<const N: usize> Ring<N> {
    const fn new() -> Self {
        Self {
            buf: [0; N],
            head: 0,
            len: 0,
        }
    }
    fn push(&mut self, b: u8) -> bool {
        if self.len == N {
            return false;
        }
        let tail = (self.head + self.len) % N;
        if let Some(slot) = self.buf.get_mut(tail) {
            *slot = b;
        }
        self.len += 1;
        true
    }
    fn pop(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let b = self.buf.get(self.head).copied();
        self.head = (self.head + 1) % N;
        self.len -= 1;
        b
    }
}

static RX: Mutex<RefCell<Ring<RX_RING>>> = Mutex::new(RefCell::new(Ring::new()));
static TX: Mutex<RefCell<Ring<TX_RING>>> = Mutex::new(RefCell::new(Ring::new()));

const SR_RXRDY: u32 = 1 << 0;
const SR_TXRDY: u32 = 1 << 1;
const SR_OVRE: u32 = 1 << 5;

/// The UART driver (one, made by [`Uart::init`]).
pub struct Uart {
    /// Frames refused because the transmit ring was full.
    pub tx_dropped: u32,
}

impl Uart {
    /// Pins to peripheral A, 8N1, `baud` from `mck_hz`, receive interrupt on, NVIC unmasked.
    pub fn init(uart: &UART, pioa: &PIOA, mck_hz: u32, baud: u32) -> Self {
        // SAFETY: field values from the data sheet (§31 PIO, §34 UART).
        unsafe {
            let pins = (1 << 8) | (1 << 9);
            pioa.absr().modify(|r, w| w.bits(r.bits() & !pins)); // peripheral A
            pioa.pdr().write_with_zero(|w| w.bits(pins));
            pioa.puer().write_with_zero(|w| w.bits(1 << 8)); // idle-high RX while the bridge is off
                                                             // RSTRX | RSTTX | RXDIS | TXDIS
            uart.cr()
                .write_with_zero(|w| w.bits((1 << 2) | (1 << 3) | (1 << 5) | (1 << 7)));
            uart.mr().write_with_zero(|w| w.bits(4 << 9)); // PAR = no parity, normal mode
            let cd = (mck_hz + 8 * baud) / (16 * baud.max(1));
            uart.brgr().write_with_zero(|w| w.bits(cd.clamp(1, 0xFFFF)));
            uart.ier().write_with_zero(|w| w.bits(SR_RXRDY));
            uart.cr().write_with_zero(|w| w.bits((1 << 4) | (1 << 6))); // RXEN | TXEN
            cortex_m::peripheral::NVIC::unmask(Interrupt::UART);
        }
        Self { tx_dropped: 0 }
    }

    /// The oldest received byte.
    pub fn read(&mut self) -> Option<u8> {
        cortex_m::interrupt::free(|cs| RX.borrow(cs).borrow_mut().pop())
    }

    /// Queues a whole frame, or nothing if it does not fit.
    pub fn write_frame(&mut self, frame: &[u8]) -> bool {
        let ok = cortex_m::interrupt::free(|cs| {
            let mut tx = TX.borrow(cs).borrow_mut();
            if TX_RING - tx.len < frame.len() {
                return false;
            }
            for &b in frame {
                tx.push(b);
            }
            true
        });
        if ok {
            // SAFETY: steal for a write-only register (IER); the handler uses IDR and THR only.
            let uart = unsafe { UART::steal() };
            unsafe { uart.ier().write_with_zero(|w| w.bits(SR_TXRDY)) };
        } else {
            self.tx_dropped = self.tx_dropped.saturating_add(1);
        }
        ok
    }
}

/// The UART interrupt: received bytes into the receive ring (a full ring or a hardware overrun
/// drops bytes: the core's framing then drops the frame and the host's sequence checks see it),
/// the transmit ring out while the transmitter is ready.
#[no_mangle]
extern "C" fn UART() {
    // SAFETY: the only code touching these registers at interrupt level.
    let uart = unsafe { UART::steal() };
    let sr = uart.sr().read().bits();
    cortex_m::interrupt::free(|cs| {
        if sr & SR_RXRDY != 0 {
            let b = (uart.rhr().read().bits() & 0xFF) as u8;
            let _ = RX.borrow(cs).borrow_mut().push(b);
        }
        if sr & SR_OVRE != 0 {
            // SAFETY: RSTSTA clears the overrun flag.
            unsafe { uart.cr().write_with_zero(|w| w.bits(1 << 8)) };
        }
        if sr & SR_TXRDY != 0 {
            match TX.borrow(cs).borrow_mut().pop() {
                // SAFETY: one byte into the transmit holding register.
                Some(b) => unsafe { uart.thr().write_with_zero(|w| w.bits(u32::from(b))) },
                // SAFETY: stop TXRDY interrupts until the next frame.
                None => unsafe { uart.idr().write_with_zero(|w| w.bits(SR_TXRDY)) },
            }
        }
    });
}
