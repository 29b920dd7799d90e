//! The simulated board: what `linarm_fw::Firmware` runs on inside the simulator — the plant's
//! encoders and switches (with the injected sensor faults), its motor drives, the simulated clock,
//! and the UART as the two simulated wires (with the injected frame faults).

use super::wire::Wire;
use crate::protocol::Switches;
use linarm_fw::{Board, Encoders, Motor, PatientModel, Plant, PlantParams};

/// Device-frame faults pending (applied by the board's UART as frames leave).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameFaults {
    pub duplicate: u32,
    pub truncate: Option<u32>,
}

/// Switches stuck by fault injection.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Stuck {
    pub mask: u8,
    pub value: u8,
    pub until_ns: Option<u64>,
}

/// The board of the simulator.
#[derive(Debug, Clone)]
pub(crate) struct SimBoard {
    /// Simulated time. Unit: \[ns\].
    pub now_ns: u64,
    pub plant: Plant,
    pub params: PlantParams,
    pub patient: PatientModel,
    /// Host → device wire (the UART's receive side).
    pub to_device: Wire,
    /// Device → host wire (the UART's transmit side, bounded: the USB CDC buffer).
    pub to_host: Wire,
    pub frame_faults: FrameFaults,
    pub stuck: Stuck,
    /// Frozen raw counters (motor 1, motor 2, handle).
    pub frozen: [Option<i32>; 3],
    /// Whether the cable is plugged in (unplugged: the CDC driver discards what is written).
    pub plugged: bool,
    /// Device frames dropped because the transmit buffer was full.
    pub frames_dropped: u64,
    /// The motor drives the firmware set last (fractions of full speed).
    pub drive: [f32; 2],
}

impl SimBoard {
    /// The switches as the firmware reads them (stuck ones overridden).
    pub fn read_switches(&self) -> Switches {
        let s = self.plant.switches(&self.params);
        Switches((s.0 & !self.stuck.mask) | (self.stuck.value & self.stuck.mask))
    }

    /// The raw counters as the firmware reads them (frozen ones overridden).
    pub fn read_encoders(&self) -> Encoders {
        let e = self.plant.encoders();
        let [f1, f2, fh] = self.frozen;
        Encoders {
            motor1: f1.unwrap_or(e.motor1),
            motor2: f2.unwrap_or(e.motor2),
            handle: fh.unwrap_or(e.handle),
        }
    }
}

impl Board for SimBoard {
    fn now_us(&mut self) -> u64 {
        self.now_ns / 1000
    }

    fn encoders(&mut self) -> Encoders {
        self.read_encoders()
    }

    fn switches(&mut self) -> Switches {
        self.read_switches()
    }

    fn set_motor(&mut self, motor: Motor, drive: f32) {
        let d = if drive.is_finite() {
            drive.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        match motor {
            Motor::V1 => self.drive[0] = d,
            Motor::V2 => self.drive[1] = d,
        }
    }

    fn uart_read(&mut self) -> Option<u8> {
        self.to_device.pop_arrived(self.now_ns)
    }

    fn uart_write(&mut self, frame: &[u8]) -> bool {
        if !self.plugged {
            return true; // nobody on the cable: the CDC driver discards
        }
        let copies = if self.frame_faults.duplicate > 0 {
            self.frame_faults.duplicate -= 1;
            2
        } else {
            1
        };
        let bytes = match self.frame_faults.truncate.take() {
            Some(keep) => frame
                .get(..(keep as usize).min(frame.len().saturating_sub(1)))
                .unwrap_or(frame),
            None => frame,
        };
        let mut all = true;
        for _ in 0..copies {
            if self.to_host.fits(bytes.len()) {
                self.to_host.send(self.now_ns, bytes);
            } else {
                self.frames_dropped += 1;
                all = false;
            }
        }
        all
    }
}
