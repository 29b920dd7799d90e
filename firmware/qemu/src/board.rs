//! `QemuBoard`: the LM3S6965's UART0 and SysTick, and the simulated plant in place of motors,
//! encoders and switches.
//!
//! The plant is advanced to the board's clock whenever the firmware reads a sensor, so what the
//! firmware sees is the plant at the time it asks (a real encoder, not a per-tick snapshot); the
//! motor drive the firmware sets holds until its next `set_motor`, like a PWM register.

use crate::clock::Clock;
use crate::plant::Plant;
use crate::uart::Uart;
use linarm_fw::{Board, Encoders, Motor};
use linarm_proto::Switches;

/// Longest interval the plant is advanced in one go: a longer gap (the emulator descheduled by
/// the host) is skipped, not integrated, as the host simulator does after a 50 ms pause.
const MAX_CATCH_UP_US: u64 = 50_000;

/// The QEMU board.
pub struct QemuBoard {
    clock: Clock,
    uart: Uart,
    plant: Plant,
    /// Board time the plant is at. Unit: \[µs\].
    plant_us: u64,
    /// Frames dropped because the transmit side was full.
    pub tx_dropped: u32,
}

impl QemuBoard {
    /// The board at power-on, the plant at its power-on pose at the current time.
    pub fn new(mut clock: Clock, uart: Uart) -> Self {
        let plant_us = clock.now_us();
        Self {
            clock,
            uart,
            plant: Plant::power_on(),
            plant_us,
            tx_dropped: 0,
        }
    }

    /// Advances the plant to now.
    pub fn advance_plant(&mut self) {
        let now = self.clock.now_us();
        let dt_us = now.saturating_sub(self.plant_us);
        if dt_us > 0 {
            let dt_us = dt_us.min(MAX_CATCH_UP_US);
            self.plant.advance(dt_us as f64 * 1e-6);
            self.plant_us = now;
        }
    }

    /// The received byte, if any, without going through the firmware (the main loop feeds the
    /// firmware's bounded queue itself, in chunks the receive thread keeps up with).
    pub fn rx_byte(&mut self) -> Option<u8> {
        self.uart.read()
    }
}

impl Board for QemuBoard {
    fn now_us(&mut self) -> u64 {
        self.clock.now_us()
    }

    fn encoders(&mut self) -> Encoders {
        self.advance_plant();
        let (motor1, motor2, handle) = self.plant.encoders();
        Encoders {
            motor1,
            motor2,
            handle,
        }
    }

    fn switches(&mut self) -> Switches {
        self.advance_plant();
        self.plant.switches()
    }

    fn set_motor(&mut self, motor: Motor, drive: f32) {
        // The drive so far acted until now; the new one from here on.
        self.advance_plant();
        self.plant.set_drive(matches!(motor, Motor::V2), drive);
    }

    fn uart_read(&mut self) -> Option<u8> {
        self.uart.read()
    }

    fn uart_write(&mut self, frame: &[u8]) -> bool {
        let ok = self.uart.write_frame(frame);
        if !ok {
            self.tx_dropped = self.tx_dropped.saturating_add(1);
        }
        ok
    }
}
