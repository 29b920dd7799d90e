//! Time and tick on QEMU's LM3S6965: SysTick free-running as the clock, general-purpose Timer 0A
//! at 1 kHz as the tick.
//!
//! Why not one 1 kHz SysTick as on the Due: QEMU runs its timers on the host's clock, but when
//! the host is loaded the emulated CPU runs in bursts and several SysTick wraps coalesce into one
//! pending interrupt, so a clock that counts wraps loses time (measured: 0.54 s of device time in
//! 2.2 s with both host cores busy). Here the SysTick counts its full 2²⁴ range (1.34 s at the
//! reference clock's 12.5 MHz) and time is read from its counter, so only a stall longer than
//! 1.34 s loses time; Timer 0A only wakes the loop once per millisecond, and a coalesced tick
//! just means the next tick sees more time elapsed.
//!
//! **Stalls of the emulator are skipped, not caught up** (`linarm_fw::StallSkip`). On real silicon
//! the loop reads the clock at least once a millisecond. Under QEMU the whole emulated CPU can be
//! descheduled by the host (a loaded machine) for tens or hundreds of milliseconds: the firmware
//! would see time jump between two readings though nothing on the device ran, and the plant would
//! move that long on the old drive unobserved. So a gap of more than [`MAX_GAP_US`] (two control
//! periods) between two readings advances the device's time by [`MAX_GAP_US`] only; the rest is
//! counted in [`Clock::skipped_us`]. Device time then lags the host's clock by the skipped time.
//!
//! QEMU 7.2's `lm3s6965evb` SysTick never counts on the core clock ("Timer with period zero");
//! on its external reference it counts 12.5 per µs (measured against the host clock,
//! firmware/README.md). Timer registers: LM3S6965 data sheet §9 (GPTM).

use core::ptr::{read_volatile, write_volatile};
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{SCB, SYST};

/// SysTick (and Timer 0) counts per microsecond. Unit: \[1/µs\] as a rational 25/2.
const COUNTS_PER_US_NUM: u64 = 25;
const COUNTS_PER_US_DEN: u64 = 2;
/// Counts per millisecond (12 500).
pub const COUNTS_PER_MS: u32 = 12_500;
/// Longest advance of the device's time between two readings of the clock. Unit: \[µs\].
pub const MAX_GAP_US: u64 = 50_000;
/// SysTick's full 24-bit range.
const SYST_SPAN: u32 = 1 << 24;

/// SysTick wraps (each 2²⁴ counts).
static WRAPS: AtomicU32 = AtomicU32::new(0);
/// Timer 0A time-outs (milliseconds, possibly coalesced).
static TICKS: AtomicU32 = AtomicU32::new(0);

const RCGC1: usize = 0x400F_E104;
const RCGC1_TIMER0: u32 = 1 << 16;
const TIMER0: usize = 0x4003_0000;
const GPTMCFG: usize = 0x000;
const GPTMTAMR: usize = 0x004;
const GPTMCTL: usize = 0x00C;
const GPTMIMR: usize = 0x018;
const GPTMICR: usize = 0x024;
const GPTMTAILR: usize = 0x028;
/// The NVIC number of Timer 0A.
pub const TIMER0A_IRQ: u16 = 19;

fn wr(addr: usize, v: u32) {
    // SAFETY: a memory-mapped register of the LM3S6965 (data sheet addresses).
    unsafe { write_volatile(addr as *mut u32, v) }
}

fn rd(addr: usize) -> u32 {
    // SAFETY: as `wr`.
    unsafe { read_volatile(addr as *const u32) }
}

/// SysTick's wrap interrupt.
pub fn on_systick() {
    WRAPS.fetch_add(1, Ordering::Release);
}

/// Timer 0A's time-out interrupt: one more tick.
pub fn on_timer0a() {
    wr(TIMER0 + GPTMICR, 1);
    TICKS.fetch_add(1, Ordering::Release);
}

/// The clock (one, made by [`Clock::start`]).
pub struct Clock {
    high: u64,
    last_wraps: u32,
    /// Emulated time to device time, stalls beyond [`MAX_GAP_US`] skipped.
    skip: linarm_fw::StallSkip,
}

impl Clock {
    /// SysTick free-running on the external reference with its wrap interrupt; Timer 0A
    /// periodic at 1 kHz with its interrupt unmasked.
    pub fn start(mut syst: SYST) -> Self {
        syst.set_clock_source(SystClkSource::External);
        syst.set_reload(SYST_SPAN - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        wr(RCGC1, rd(RCGC1) | RCGC1_TIMER0);
        wr(TIMER0 + GPTMCTL, 0);
        wr(TIMER0 + GPTMCFG, 0); // 32-bit timer
        wr(TIMER0 + GPTMTAMR, 0x2); // periodic
        wr(TIMER0 + GPTMTAILR, COUNTS_PER_MS - 1);
        wr(TIMER0 + GPTMIMR, 1); // time-out interrupt
        wr(TIMER0 + GPTMCTL, 1); // enable
                                 // SAFETY: the handler only bumps an atomic and clears the timer's flag.
        unsafe { cortex_m::peripheral::NVIC::unmask(crate::Irq(TIMER0A_IRQ)) };
        Self {
            high: 0,
            last_wraps: 0,
            skip: linarm_fw::StallSkip::new(MAX_GAP_US),
        }
    }

    /// Ticks so far (what the main loop waits for).
    pub fn ticks() -> u32 {
        TICKS.load(Ordering::Acquire)
    }

    /// SysTick counts since start-up modulo 2³² (timing measurements difference two).
    pub fn counts() -> u32 {
        let (w, into) = sample();
        w.wrapping_mul(SYST_SPAN).wrapping_add(into)
    }

    /// The device's microseconds since start-up (emulated time less the skipped stalls); never
    /// decreases.
    pub fn now_us(&mut self) -> u64 {
        let (w, into) = sample();
        if w < self.last_wraps {
            self.high += 1u64 << 32;
        }
        self.last_wraps = w;
        let counts = (self.high + u64::from(w)) * u64::from(SYST_SPAN) + u64::from(into);
        let raw = counts * COUNTS_PER_US_DEN / COUNTS_PER_US_NUM;
        self.skip.device_us(raw)
    }

    /// Emulated time skipped so far because the emulator stalled. Unit: \[µs\].
    #[cfg_attr(not(feature = "measure"), allow(dead_code))]
    pub fn skipped_us(&self) -> u64 {
        self.skip.skipped_us()
    }
}

/// (wraps, counts into the current wrap), consistent with each other.
fn sample() -> (u32, u32) {
    let reload = SYST_SPAN - 1;
    loop {
        let w0 = WRAPS.load(Ordering::Acquire);
        let cvr = SYST::get_current();
        let pending = SCB::is_pendst_pending();
        let w1 = WRAPS.load(Ordering::Acquire);
        if w0 != w1 {
            continue;
        }
        let into = reload - cvr.min(reload);
        // A wrap whose interrupt has not run yet: the counter restarted, the span is over.
        if pending && into < SYST_SPAN / 2 {
            return (w0.wrapping_add(1), into);
        }
        return (w0, into);
    }
}
