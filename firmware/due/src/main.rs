//! The LINarm firmware on the Arduino Due (ATSAM3X8E, Cortex-M3 at 64 MHz): the `linarm-fw`
//! core on [`board::DueBoard`] — the VNH5019 motor shield, three quadrature encoders, six
//! microswitches, the programming port's UART at 1 000 000 baud, the 1 kHz SysTick.
//!
//! Pin map and flashing: `firmware/README.md`. Main loop as on the QEMU board: the receive
//! thread on every wake-up (UART interrupt), the core's tick on every SysTick.
#![no_std]
#![no_main]

mod board;
mod clock;
mod clocks;
mod encoders;
mod motors;
mod switches;
mod uart;

use board::DueBoard;
use clock::Clock;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::{entry, exception};
use linarm_fw::{Firmware, FirmwareParams, RX_QUEUE_CAPACITY};
use panic_halt as _;

/// The link's baud rate (the protocol's default, docs/protocol.md §1).
const BAUD: u32 = 1_000_000;

#[entry]
fn main() -> ! {
    let (Some(cp), Some(dp)) = (
        cortex_m::Peripherals::take(),
        atsam3x8e::Peripherals::take(),
    ) else {
        loop {
            cortex_m::asm::wfi();
        }
    };
    let seed = clocks::init(&dp.WDT, &dp.EFC0, &dp.EFC1, &dp.PMC, &dp.TRNG);
    // Motors first: braked, bridges off, before anything else can run.
    let mut motors = motors::Motors::init(&dp.PIOA, &dp.PIOB, &dp.PIOC, &dp.PIOD, &dp.PWM, &dp.TC2);
    encoders::init(&dp.PIOC);
    switches::init(&dp.PIOD);
    let uart = uart::Uart::init(&dp.UART, &dp.PIOA, clocks::MCK_HZ, BAUD);
    let clock = Clock::start(cp.SYST, SystClkSource::Core, clocks::MCK_HZ / 1000);
    // The bridges are enabled; the core keeps them braked (drive 0) until homed and enabled.
    motors.enable();
    let mut board = DueBoard {
        clock,
        uart,
        motors,
    };
    let l_q_max = vsm_core::QuadSpring::linarm_prototype().l_q_max();
    let mut params = FirmwareParams::linarm_prototype(l_q_max);
    params.rx_queue = params.rx_queue.min(RX_QUEUE_CAPACITY);
    let batch = params.rx_queue;
    let boot_id = (seed >> 16) as u16 | 1;
    let mut fw = Firmware::boot(params, boot_id, u64::from(seed), &mut board);
    let mut last_tick = Clock::ticks();
    loop {
        // The tick first: it has priority over the receive thread (as the control thread over
        // the serial thread in the ChibiOS firmware), so a burst of commands cannot hold the
        // servo and the checks back by more than one batch.
        let ticks = Clock::ticks();
        if ticks != last_tick {
            last_tick = ticks;
            fw.tick(&mut board);
        }
        // The receive thread: one batch, at most a queue's worth, then back to the tick check.
        let mut n = 0;
        while n < batch {
            let Some(b) = board.uart.read() else { break };
            fw.isr_rx(b);
            n += 1;
        }
        if n > 0 {
            fw.service_rx(&mut board);
            continue;
        }
        cortex_m::interrupt::free(|_| {
            if Clock::ticks() == last_tick {
                cortex_m::asm::wfi();
            }
        });
    }
}

#[exception]
fn SysTick() {
    clock::on_systick();
}
