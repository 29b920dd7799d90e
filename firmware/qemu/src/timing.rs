//! Loop timing (the `measure` feature only): worst-case SysTick counts of one tick, split into
//! the plant's share (the simulated device, which a real board does not run) and the firmware
//! core's, reported over semihosting every 2 s of device time.
//!
//! Under `-icount shift=S` QEMU advances its virtual clock by 2^S ns per instruction and the
//! SysTick's external reference counts 12.5 per µs of it (`clock.rs`), so `counts · 80 / 2^S` is
//! the number of instructions executed (`scripts/firmware.sh measure`, firmware/README.md). In
//! this build the plant is advanced only at the start of each tick (`QemuBoard::advance_on_access`).

use cortex_m::peripheral::{DCB, DWT};
use cortex_m_semihosting::hprintln;
use linarm_fw::Firmware;

/// Whether QEMU emulates the DWT cycle counter: enables it, reads it around some work, prints
/// both readings (it does not on QEMU 7.2's `lm3s6965evb`: firmware/README.md).
pub fn probe_dwt(dcb: &mut DCB, dwt: &mut DWT) {
    dcb.enable_trace();
    dwt.enable_cycle_counter();
    let a = DWT::cycle_count();
    let mut x = 0u32;
    for i in 0..1000u32 {
        x = core::hint::black_box(x.wrapping_mul(31).wrapping_add(i));
    }
    let b = DWT::cycle_count();
    hprintln!(
        "dwt: CYCCNT {} then {} around 1000 loop iterations (has_cycle_counter {})",
        a,
        b,
        DWT::has_cycle_counter()
    );
    let _ = x;
}

/// Calibration of counts against instructions: a loop of exactly two instructions per iteration
/// (`subs`, `bne`), 100 000 iterations, timed in SysTick counts (expected under `-icount shift=S`:
/// 200 000 · 2^S / 80 counts).
pub fn calibrate() {
    let c0 = crate::clock::Clock::counts();
    // SAFETY: a register-only countdown loop.
    unsafe {
        core::arch::asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) 100_000u32 => _,
            options(nomem, nostack),
        );
    }
    let c1 = crate::clock::Clock::counts();
    hprintln!(
        "calibration: 200000 instructions took {} SysTick counts",
        c1.wrapping_sub(c0)
    );
}

/// Worst cases so far.
pub struct Timing {
    worst_rx: u32,
    worst_plant: u32,
    worst_core: u32,
    worst_total: u32,
    ticks_seen: u32,
    missed: u32,
    last_tick: Option<u32>,
    next_report: u32,
}

impl Timing {
    /// Nothing measured yet.
    pub fn new() -> Self {
        Self {
            worst_rx: 0,
            worst_plant: 0,
            worst_core: 0,
            worst_total: 0,
            ticks_seen: 0,
            missed: 0,
            last_tick: None,
            next_report: 2000,
        }
    }

    /// One receive-thread batch (at most a queue's worth of bytes decoded and executed) took
    /// `counts`.
    pub fn record_rx(&mut self, counts: u32) {
        self.worst_rx = self.worst_rx.max(counts);
    }

    /// One loop tick: `t0` before the plant, `t1` after it, `t2` after the core's tick (SysTick
    /// counts), at SysTick tick `tick`.
    pub fn record(&mut self, t0: u32, t1: u32, t2: u32, tick: u32, fw: &Firmware, skipped_us: u64) {
        let plant = t1.wrapping_sub(t0);
        let core = t2.wrapping_sub(t1);
        self.worst_plant = self.worst_plant.max(plant);
        self.worst_core = self.worst_core.max(core);
        self.worst_total = self.worst_total.max(plant + core);
        self.ticks_seen += 1;
        if let Some(last) = self.last_tick {
            self.missed += tick.wrapping_sub(last).saturating_sub(1);
        }
        self.last_tick = Some(tick);
        if tick >= self.next_report {
            self.next_report = tick + 2000;
            let s = fw.stats();
            hprintln!(
                "timing tick={} loops={} missed={} skipped_us={} worst_counts core={} rx_batch={} plant={} total={} status=0x{:04x} states={} commands={}",
                tick,
                self.ticks_seen,
                self.missed,
                skipped_us,
                self.worst_core,
                self.worst_rx,
                self.worst_plant,
                self.worst_total,
                fw.status().0,
                s.states,
                s.commands
            );
        }
    }
}
