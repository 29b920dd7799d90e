//! The three quadrature encoders, decoded ×4 in the PIOC edge interrupt.
//!
//! | encoder | channel A | channel B | counts |
//! |---|---|---|---|
//! | carriage 1 (motor 1) | D33 = PC1 | D34 = PC2 | 0.02 mm (8400 per output revolution) |
//! | carriage 2 (motor 2) | D35 = PC3 | D36 = PC4 | 0.02 mm |
//! | handle | D37 = PC5 | D38 = PC6 | 0.95 mm (84 cpr on the 80 mm pulley) |
//!
//! Inputs with pull-ups and the PIO glitch filter; every edge of either channel interrupts and
//! the (previous, new) 2-bit state pair steps the count by −1, 0 or +1 (an impossible jump of
//! both bits counts nothing). Counting up must be toward +x: swap A and B of an encoder that
//! counts the wrong way (the firmware's following check and homing show it). Worst-case edge
//! rate: 0.24 m/s / 0.02 mm = 12 000 edges/s per carriage, well inside the interrupt budget.

use atsam3x8e::{Interrupt, PIOC};
use core::sync::atomic::{AtomicI32, AtomicU32, Ordering};
use linarm_fw::Encoders;

/// (A, B) pin masks of the three encoders on port C.
const PINS: [(u32, u32); 3] = [(1 << 1, 1 << 2), (1 << 3, 1 << 4), (1 << 5, 1 << 6)];
const ALL: u32 = (1 << 1) | (1 << 2) | (1 << 3) | (1 << 4) | (1 << 5) | (1 << 6);

/// Count step for (previous state << 2 | new state), state = A << 1 | B (Gray order 00 → 01 →
/// 11 → 10 counts up).
const STEP: [i8; 16] = [0, 1, -1, 0, -1, 0, 0, 1, 1, 0, 0, -1, 0, -1, 1, 0];

static COUNT: [AtomicI32; 3] = [AtomicI32::new(0), AtomicI32::new(0), AtomicI32::new(0)];
static LAST_PDSR: AtomicU32 = AtomicU32::new(0);

fn state(pdsr: u32, (a, b): (u32, u32)) -> usize {
    usize::from(pdsr & a != 0) << 1 | usize::from(pdsr & b != 0)
}

/// Inputs, pull-ups, glitch filter and edge interrupts on; the current levels are the origin.
pub fn init(pioc: &PIOC) {
    // SAFETY: PIO configuration registers for pins this module owns (data sheet §31).
    unsafe {
        pioc.odr().write_with_zero(|w| w.bits(ALL));
        pioc.puer().write_with_zero(|w| w.bits(ALL));
        pioc.ifer().write_with_zero(|w| w.bits(ALL));
        pioc.per().write_with_zero(|w| w.bits(ALL));
        LAST_PDSR.store(pioc.pdsr().read().bits(), Ordering::Relaxed);
        let _ = pioc.isr().read().bits(); // clear stale edges
        pioc.ier().write_with_zero(|w| w.bits(ALL));
        cortex_m::peripheral::NVIC::unmask(Interrupt::PIOC);
    }
}

/// The three counters, read together (interrupts masked).
pub fn sample() -> Encoders {
    cortex_m::interrupt::free(|_| Encoders {
        motor1: COUNT[0].load(Ordering::Relaxed),
        motor2: COUNT[1].load(Ordering::Relaxed),
        handle: COUNT[2].load(Ordering::Relaxed),
    })
}

/// The PIOC interrupt: one decoder step per encoder whose pins changed.
#[no_mangle]
extern "C" fn PIOC() {
    // SAFETY: the interrupt only reads ISR (which clears it) and PDSR of its own port.
    let pioc = unsafe { PIOC::steal() };
    let _ = pioc.isr().read().bits();
    let now = pioc.pdsr().read().bits();
    let before = LAST_PDSR.swap(now, Ordering::Relaxed);
    for (i, pins) in PINS.iter().enumerate() {
        let idx = state(before, *pins) << 2 | state(now, *pins);
        let step = STEP.get(idx).copied().unwrap_or(0);
        if step != 0 {
            if let Some(c) = COUNT.get(i) {
                c.fetch_add(i32::from(step), Ordering::Relaxed);
            }
        }
    }
}
