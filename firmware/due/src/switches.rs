//! The six microswitches (Malosio et al. §IV): normally open to ground, inputs with pull-ups
//! and the glitch filter on port D, so a closed switch reads low.
//!
//! | switch | Arduino pin | SAM3X |
//! |---|---|---|
//! | `V1_HOME` (carriage 1's end stroke, x = 0) | D25 | PD0 |
//! | `V2_HOME` (carriage 2's end stroke, x = 0.8 m) | D26 | PD1 |
//! | `HANDLE_MIN` (handle stroke end, −x) | D27 | PD2 |
//! | `HANDLE_MAX` (handle stroke end, +x) | D28 | PD3 |
//! | `HANDLE_INDEX` (handle encoder reset, rail centre) | D29 | PD6 |
//! | `SPRING_END` (a coil spring at its end stroke) | D30 | PD9 |

use atsam3x8e::PIOD;
use linarm_proto::Switches;

const MAP: [(u32, Switches); 6] = [
    (1 << 0, Switches::V1_HOME),
    (1 << 1, Switches::V2_HOME),
    (1 << 2, Switches::HANDLE_MIN),
    (1 << 3, Switches::HANDLE_MAX),
    (1 << 6, Switches::HANDLE_INDEX),
    (1 << 9, Switches::SPRING_END),
];

/// Inputs with pull-ups and glitch filter.
pub fn init(piod: &PIOD) {
    let all = MAP.iter().fold(0, |m, (pin, _)| m | pin);
    // SAFETY: PIO configuration registers for pins this module owns (data sheet §31).
    unsafe {
        piod.odr().write_with_zero(|w| w.bits(all));
        piod.puer().write_with_zero(|w| w.bits(all));
        piod.ifer().write_with_zero(|w| w.bits(all));
        piod.per().write_with_zero(|w| w.bits(all));
    }
}

/// The switches now (closed = set).
pub fn read() -> Switches {
    // SAFETY: PDSR is read-only.
    let pdsr = unsafe { PIOD::steal() }.pdsr().read().bits();
    let mut s = Switches::EMPTY;
    for (pin, sw) in MAP {
        s.set(sw, pdsr & pin == 0);
    }
    s
}
