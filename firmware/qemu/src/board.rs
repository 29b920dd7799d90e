//! `QemuBoard`: the LM3S6965's UART0 and clock, and the simulated plant in place of motors,
//! encoders and switches: `linarm_fw::Plant`, the same model (and code) as the host simulator's
//! board (`docs/protocol.md` §9), with the patient's hand off the handle, integrated in sub-steps
//! of at most 100 µs as the host simulator does.
//!
//! The plant is advanced to the board's clock whenever the firmware reads a sensor, so what the
//! firmware sees is the plant at the time it asks (a real encoder, not a per-tick snapshot); the
//! motor drive the firmware sets holds until its next `set_motor`, like a PWM register.

use crate::clock::Clock;
use crate::uart::Uart;
use linarm_fw::{Board, Encoders, Motor, PatientModel, Plant, PlantParams};
use linarm_proto::Switches;

/// Longest integration step. Unit: \[µs\].
const MAX_STEP_US: u64 = 100;
/// Power-on pose (x1, x2, x_m), the host simulator's default. Unit: \[m\].
const POWER_ON: (f64, f64, f64) = (0.35, 0.45, 0.40);

/// The QEMU board.
pub struct QemuBoard {
    clock: Clock,
    uart: Uart,
    plant: Plant,
    params: PlantParams,
    /// The motor drives (fractions of full speed) since the last `set_motor`.
    drive: [f32; 2],
    /// Board time the plant is at. Unit: \[µs\].
    plant_us: u64,
    /// Simulated time the plant has integrated (the patient model's time). Unit: \[s\].
    plant_t_s: f64,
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
            plant: Plant::at_rest(POWER_ON.0, POWER_ON.1, POWER_ON.2),
            params: PlantParams::linarm_prototype(),
            drive: [0.0; 2],
            plant_us,
            plant_t_s: 0.0,
            tx_dropped: 0,
        }
    }

    /// Advances the plant to now.
    pub fn advance_plant(&mut self) {
        let now = self.clock.now_us();
        let dt_us = now.saturating_sub(self.plant_us);
        if dt_us == 0 {
            return;
        }
        // The clock never advances by more than this between readings (`clock.rs`).
        let dt_us = dt_us.min(crate::clock::MAX_GAP_US);
        let n = dt_us.div_ceil(MAX_STEP_US);
        let h = dt_us as f64 * 1e-6 / n as f64;
        for _ in 0..n {
            self.plant.step_drive(
                &self.params,
                h,
                self.drive,
                &PatientModel::Free,
                self.plant_t_s,
            );
            self.plant_t_s += h;
        }
        self.plant_us = now;
    }

    /// The received byte, if any, without going through the firmware (the main loop feeds the
    /// firmware's bounded queue itself, in chunks the receive thread keeps up with).
    pub fn rx_byte(&mut self) -> Option<u8> {
        self.uart.read()
    }
}

impl QemuBoard {
    /// The plant to now before the core reads a sensor or sets a drive — except in the timing
    /// build, where the main loop advances it once per tick outside the core's measured time, so
    /// the core's figure is the firmware's own work (a real board has no plant to integrate).
    fn advance_on_access(&mut self) {
        if !cfg!(feature = "measure") {
            self.advance_plant();
        }
    }

    /// Emulated time the clock skipped because QEMU stalled. Unit: \[µs\].
    #[cfg_attr(not(feature = "measure"), allow(dead_code))]
    pub fn skipped_us(&self) -> u64 {
        self.clock.skipped_us()
    }
}

impl Board for QemuBoard {
    fn now_us(&mut self) -> u64 {
        self.clock.now_us()
    }

    fn encoders(&mut self) -> Encoders {
        self.advance_on_access();
        self.plant.encoders()
    }

    fn switches(&mut self) -> Switches {
        self.advance_on_access();
        self.plant.switches(&self.params)
    }

    fn set_motor(&mut self, motor: Motor, drive: f32) {
        // The drive so far acted until now; the new one from here on.
        self.advance_on_access();
        let d = if drive.is_finite() {
            drive.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        self.drive[motor as usize] = d;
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
