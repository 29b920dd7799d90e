//! `DueBoard`: the Arduino Due's peripherals behind `linarm_fw::Board`.

use crate::clock::Clock;
use crate::motors::Motors;
use crate::uart::Uart;
use crate::{encoders, switches};
use linarm_fw::{Board, Encoders, Motor};
use linarm_proto::Switches;

/// The Due board.
pub struct DueBoard {
    /// The 1 kHz SysTick clock.
    pub clock: Clock,
    /// The programming port's UART.
    pub uart: Uart,
    /// The VNH5019 shield's two channels.
    pub motors: Motors,
}

impl Board for DueBoard {
    fn now_us(&mut self) -> u64 {
        self.clock.now_us()
    }

    fn encoders(&mut self) -> Encoders {
        encoders::sample()
    }

    fn switches(&mut self) -> Switches {
        switches::read()
    }

    fn set_motor(&mut self, motor: Motor, drive: f32) {
        self.motors.set(motor, drive);
    }

    fn uart_read(&mut self) -> Option<u8> {
        self.uart.read()
    }

    fn uart_write(&mut self, frame: &[u8]) -> bool {
        self.uart.write_frame(frame)
    }
}
