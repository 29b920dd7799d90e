//! Start-up of the SAM3X8E: watchdog off, flash wait states, the 12 MHz crystal, PLLA at 192 MHz
//! and the master clock at 192 / 3 = **64 MHz**, the peripheral clocks.
//!
//! Why 64 MHz rather than the Arduino core's 84 MHz: the programming port's UART has an integer
//! divisor only (baud = MCK / (16 · CD), SAM3X data sheet §34.5.1), and its USB bridge (the
//! ATmega16U2) runs 1 000 000 baud exactly (16 MHz / 16). At 64 MHz CD = 4 gives exactly
//! 1 000 000 baud (the protocol's default, docs/protocol.md §1); at 84 MHz the nearest rates are
//! 1.05 M and 875 k (5 % and 12.5 % off). The 1 kHz loop has 64 000 cycles per tick.
//! Register names and bit positions: SAM3X/A data sheet (Atmel 11057), §28 (PMC), §18 (EEFC),
//! §15 (WDT).

use atsam3x8e::{EFC0, EFC1, PMC, TRNG, WDT};

/// Master clock after [`init`]. Unit: \[Hz\].
pub const MCK_HZ: u32 = 64_000_000;

/// Peripheral identifiers (data sheet §9.1) whose clocks [`init`] enables.
const PID_UART: u32 = 8;
const PID_PIOA: u32 = 11;
const PID_PIOB: u32 = 12;
const PID_PIOC: u32 = 13;
const PID_PIOD: u32 = 14;
const PID_TC7: u32 = 34;
const PID_PWM: u32 = 36;
const PID_TRNG: u32 = 41;

fn wait(mut ready: impl FnMut() -> bool) {
    // Each wait is bounded by the hardware's start-up time (crystal ≤ 2 ms, PLL lock ≤ 200 µs
    // at the 4 MHz RC the core runs on meanwhile); a dead crystal would hang here before any
    // motor output is configured, which is the safe place to hang.
    while !ready() {}
}

/// Clocks up; returns a 32-bit random seed from the TRNG (boot id and e-stop challenges).
pub fn init(wdt: &WDT, efc0: &EFC0, efc1: &EFC1, pmc: &PMC, trng: &TRNG) -> u32 {
    // SAFETY (all `bits` writes below): values composed from the data sheet's fields for these
    // registers; reserved bits are written 0.
    unsafe {
        // Watchdog: enabled out of reset with a 16 s period; the firmware's own watchdogs guard
        // the link, so disable it (WDT_MR is write-once after reset).
        wdt.mr().write_with_zero(|w| w.bits(1 << 15)); // WDDIS
                                                       // Flash: 4 wait states (FWS = 4, 5 cycles) is safe up to 84 MHz.
        efc0.fmr().write_with_zero(|w| w.bits(4 << 8));
        efc1.fmr().write_with_zero(|w| w.bits(4 << 8));
        // Main oscillator: enable the 12 MHz crystal (KEY 0x37, MOSCXTEN, start-up 8 × 8 slow
        // clocks), keep the RC on until the switch, then select the crystal (MOSCSEL).
        let key = 0x37 << 16;
        pmc.ckgr_mor()
            .write_with_zero(|w| w.bits(key | (8 << 8) | (1 << 3) | 1));
        wait(|| pmc.pmc_sr().read().bits() & 1 != 0); // MOSCXTS
        pmc.ckgr_mor()
            .write_with_zero(|w| w.bits(key | (1 << 24) | (8 << 8) | (1 << 3) | 1));
        wait(|| pmc.pmc_sr().read().bits() & (1 << 16) != 0); // MOSCSELS
                                                              // PLLA = 12 MHz × (MULA + 1) / DIVA = 12 × 16 / 1 = 192 MHz (ONE must be written 1).
        pmc.ckgr_pllar()
            .write_with_zero(|w| w.bits((1 << 29) | (15 << 16) | (0x3F << 8) | 1));
        wait(|| pmc.pmc_sr().read().bits() & (1 << 1) != 0); // LOCKA
                                                             // Master clock: first the prescaler (PRES = CLK_3) on the main clock, then switch to PLLA.
        pmc.pmc_mckr().write_with_zero(|w| w.bits((7 << 4) | 1));
        wait(|| pmc.pmc_sr().read().bits() & (1 << 3) != 0); // MCKRDY
        pmc.pmc_mckr().write_with_zero(|w| w.bits((7 << 4) | 2));
        wait(|| pmc.pmc_sr().read().bits() & (1 << 3) != 0);
        // Peripheral clocks.
        let pcer0 = [PID_UART, PID_PIOA, PID_PIOB, PID_PIOC, PID_PIOD]
            .iter()
            .fold(0u32, |m, &p| m | 1 << p);
        pmc.pmc_pcer0().write_with_zero(|w| w.bits(pcer0));
        let pcer1 = [PID_TC7, PID_PWM, PID_TRNG]
            .iter()
            .fold(0u32, |m, &p| m | 1 << (p - 32));
        pmc.pmc_pcer1().write_with_zero(|w| w.bits(pcer1));
        // TRNG: KEY "RNG" (0x524E47) and ENABLE; one 32-bit word every 84 clock cycles.
        trng.cr().write_with_zero(|w| w.bits((0x52_4E47 << 8) | 1));
    }
    wait(|| trng.isr().read().bits() & 1 != 0); // DATRDY
    trng.odata().read().bits()
}
