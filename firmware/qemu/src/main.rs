//! The LINarm firmware on QEMU's `lm3s6965evb` (Cortex-M3, 12.5 MHz): the `linarm-fw` core on
//! [`board::QemuBoard`] — UART0 to the host (QEMU's `-serial pty`), the 1 kHz SysTick, and the
//! simulated plant inside the image, so the whole device runs in the emulated MCU.
//!
//! Main loop (one thread plus two interrupts, like the ChibiOS firmware of Malosio et al. §IV):
//! * UART0 interrupt: received bytes into a ring (`uart.rs`);
//! * every wake-up, the receive thread: bytes from the ring into the core's bounded receive
//!   queue, at most a queue's worth at a time, each batch serviced (`Firmware::service_rx`);
//! * on each Timer 0A tick (1 ms, `clock.rs`): the core's tick (`Firmware::tick`: watchdogs, homing, servo, checks,
//!   the state stream), the plant advanced to the clock as the core reads its sensors.
//!
//! With the `measure` feature the loop also keeps the worst-case core-clock counts of a tick and
//! of the plant's share and prints them over semihosting (`timing.rs`).
#![no_std]
#![no_main]

mod board;
mod clock;
#[cfg(feature = "measure")]
mod timing;
mod uart;

use board::QemuBoard;
use clock::Clock;
use cortex_m_rt::{entry, exception};
use linarm_fw::{Firmware, FirmwareParams, RX_QUEUE_CAPACITY};
use panic_halt as _;

/// Core clock out of reset (QEMU's model of the LM3S6965). Unit: \[Hz\].
const SYSCLK_HZ: u32 = 12_500_000;
/// The per-boot seed `scripts/firmware.sh` loads (the last 16 bytes of SRAM, outside `RAM`).
const SEED_ADDR: usize = 0x2000_FFF0;
/// The host link's nominal baud rate (QEMU ignores it).
const BAUD: u32 = 1_000_000;

#[entry]
fn main() -> ! {
    #[cfg_attr(not(feature = "measure"), allow(unused_mut))]
    let Some(mut cp) = cortex_m::Peripherals::take() else {
        loop {
            cortex_m::asm::wfi();
        }
    };
    let uart = uart::Uart::init(SYSCLK_HZ, BAUD);
    let clock = Clock::start(cp.SYST);
    let mut board = QemuBoard::new(clock, uart);
    // l_q,max = 2 √(l_s,max² − b²) with the prototype's springs (Malosio et al. §IV; protocol §4).
    let l_q_max = vsm_core::QuadSpring::linarm_prototype().l_q_max();
    let mut params = FirmwareParams::linarm_prototype(l_q_max);
    // The ring in front of the core stands in for the CDC/DMA buffer; the core's queue is the
    // ChibiOS-sized one, filled in batches it can hold.
    params.rx_queue = params.rx_queue.min(RX_QUEUE_CAPACITY);
    let batch = params.rx_queue;
    // A boot id and a challenge seed that differ per boot: QEMU's LM3S6965 has no TRNG, so
    // `scripts/firmware.sh` loads 8 random bytes at SEED_ADDR (outside the linker's RAM); without
    // them (QEMU started by hand) the SysTick phase at start-up.
    // SAFETY: SEED_ADDR is the SRAM word pair `memory.x` keeps out of RAM; nothing else uses it.
    let loaded = unsafe {
        u64::from(core::ptr::read_volatile(SEED_ADDR as *const u32))
            | u64::from(core::ptr::read_volatile((SEED_ADDR + 4) as *const u32)) << 32
    };
    let seed = if loaded != 0 {
        loaded
    } else {
        u64::from(Clock::counts())
    };
    let boot_id = ((seed >> 16) as u16) | 1;
    let mut fw = Firmware::boot(params, boot_id, seed, &mut board);
    let mut last_tick = Clock::ticks();
    #[cfg(feature = "measure")]
    timing::probe_dwt(&mut cp.DCB, &mut cp.DWT);
    #[cfg(feature = "measure")]
    timing::calibrate();
    #[cfg(feature = "measure")]
    cortex_m_semihosting::hprintln!(
        "sizes: Firmware {} B, QemuBoard {} B (on main's stack)",
        core::mem::size_of::<Firmware>(),
        core::mem::size_of::<QemuBoard>()
    );
    #[cfg(feature = "measure")]
    let mut timing = timing::Timing::new();
    loop {
        // The tick first: it has priority over the receive thread (as the control thread over
        // the serial thread in the ChibiOS firmware), so a burst of commands cannot hold the
        // servo and the checks back by more than one batch.
        let ticks = Clock::ticks();
        if ticks != last_tick {
            last_tick = ticks;
            #[cfg(feature = "measure")]
            let t0 = Clock::counts();
            board.advance_plant();
            #[cfg(feature = "measure")]
            let t1 = Clock::counts();
            fw.tick(&mut board);
            #[cfg(feature = "measure")]
            timing.record(t0, t1, Clock::counts(), ticks, &fw, board.skipped_us());
        }
        // The receive thread: one batch, at most a queue's worth, then back to the tick check.
        let mut n = 0;
        while n < batch {
            let Some(b) = board.rx_byte() else { break };
            fw.isr_rx(b);
            n += 1;
        }
        if n > 0 {
            #[cfg(feature = "measure")]
            let r0 = Clock::counts();
            fw.service_rx(&mut board);
            #[cfg(feature = "measure")]
            timing.record_rx(Clock::counts().wrapping_sub(r0));
            continue;
        }
        // Sleep until the next interrupt (a UART byte, the Timer 0A tick); interrupts masked around the
        // check so that one arriving in between still wakes the WFI.
        cortex_m::interrupt::free(|_| {
            if Clock::ticks() == last_tick && !uart::rx_pending() {
                cortex_m::asm::wfi();
            }
        });
    }
}

#[exception]
fn SysTick() {
    clock::on_systick();
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    if irqn == uart::UART0_IRQ as i16 {
        uart::on_interrupt();
    } else if irqn == clock::TIMER0A_IRQ as i16 {
        clock::on_timer0a();
    }
}

/// An interrupt number for `NVIC::unmask` (the board has no PAC).
#[derive(Clone, Copy)]
pub(crate) struct Irq(pub u16);

// SAFETY: `Irq` is only made with LM3S6965 interrupt numbers (`UART0_IRQ`, `TIMER0A_IRQ`).
unsafe impl cortex_m::interrupt::InterruptNumber for Irq {
    fn number(self) -> u16 {
        self.0
    }
}
