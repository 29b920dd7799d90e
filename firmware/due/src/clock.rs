//! The 1 kHz SysTick: the firmware's tick and its monotonic microsecond clock.
//!
//! SysTick counts the 64 MHz core clock down from `counts_per_tick − 1`; each wrap is one
//! millisecond and bumps a tick counter (the `SysTick` handler calls [`on_systick`]). Time is
//! ticks · 1000 µs plus the fraction of the current period already counted.

use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::{SCB, SYST};

/// SysTick wraps since start-up (milliseconds).
static TICKS: AtomicU32 = AtomicU32::new(0);
/// SysTick counts per millisecond (set once by [`Clock::start`]).
static PER_TICK: AtomicU32 = AtomicU32::new(1);

/// The SysTick handler's work: one more millisecond.
pub fn on_systick() {
    TICKS.fetch_add(1, Ordering::Release);
}

/// The SysTick clock. Extends the 32-bit millisecond count to 64 bits (needs a call at least once
/// per 49 days, which the 1 kHz loop makes).
pub struct Clock {
    high: u64,
    last_ms: u32,
}

impl Clock {
    /// Starts SysTick with a 1 ms period of `counts_per_tick` counts of `source` (≤ 2²⁴), with its
    /// interrupt. Takes the peripheral: nothing else may reprogram it.
    pub fn start(mut syst: SYST, source: SystClkSource, counts_per_tick: u32) -> Self {
        let n = counts_per_tick.clamp(2, 1 << 24);
        PER_TICK.store(n, Ordering::Release);
        syst.set_clock_source(source);
        syst.set_reload(n - 1);
        syst.clear_current();
        syst.enable_interrupt();
        syst.enable_counter();
        // `syst` ends here: from now on the registers are only read (`SYST::get_current`).
        Self {
            high: 0,
            last_ms: 0,
        }
    }

    /// SysTick wraps so far (the tick the main loop waits for).
    pub fn ticks() -> u32 {
        TICKS.load(Ordering::Acquire)
    }

    /// Microseconds since start-up; never decreases.
    pub fn now_us(&mut self) -> u64 {
        let (ms, into) = sample();
        if ms < self.last_ms {
            self.high += 1u64 << 32;
        }
        self.last_ms = ms;
        let per = u64::from(PER_TICK.load(Ordering::Relaxed));
        (self.high + u64::from(ms)) * 1000 + u64::from(into) * 1000 / per
    }
}

/// (milliseconds, counts into the current millisecond), consistent with each other.
fn sample() -> (u32, u32) {
    let per = PER_TICK.load(Ordering::Relaxed);
    let reload = per - 1;
    loop {
        let t0 = TICKS.load(Ordering::Acquire);
        let cvr = SYST::get_current();
        let pending = SCB::is_pendst_pending();
        let t1 = TICKS.load(Ordering::Acquire);
        if t0 != t1 {
            continue;
        }
        let into = reload - cvr.min(reload);
        // A wrap whose interrupt has not run yet (interrupts masked, or the wrap fell between
        // the reads): the counter restarted near the reload value, the millisecond is over.
        if pending && into < per / 2 {
            return (t0.wrapping_add(1), into);
        }
        return (t0, into);
    }
}
