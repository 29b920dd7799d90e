//! The hardware the firmware core runs on: what one board (the Arduino Due, QEMU's `lm3s6965evb`
//! with a simulated plant, the host simulator) must provide.

use linarm_proto::Switches;

/// One of the two belt carriages (the vertices V1, V2 of the quadrangular spring; Malosio et al.
/// §II, Fig. 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motor {
    /// Carriage 1 (V1, the one homed against x = 0).
    V1,
    /// Carriage 2 (V2, the one homed against x = 0.8 m).
    V2,
}

/// The raw encoder counters, sampled together.
///
/// Raw means as the hardware counts: free-running since reset, any origin (the firmware takes its
/// own zero at power-on and at the home and index switches), **positive toward +x** along the rail.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Encoders {
    /// Carriage 1's motor encoder, 0.02 mm per count ([`linarm_proto::units::MOTOR_M_PER_COUNT`]).
    pub motor1: i32,
    /// Carriage 2's motor encoder, 0.02 mm per count.
    pub motor2: i32,
    /// The handle encoder (80 mm pulley / 84 cpr ≈ 0.95 mm per count,
    /// [`linarm_proto::units::HANDLE_M_PER_COUNT`]).
    pub handle: i32,
}

/// A board: motor outputs, the two carriage encoders and the handle encoder, the six switches, a
/// monotonic microsecond clock and the UART.
///
/// Every method is infallible and must return quickly (it is called from the 1 kHz tick): a board
/// reports what its hardware shows and never blocks. The firmware core ([`crate::Firmware`]) is
/// generic over it; it never allocates and holds no reference to the board between calls.
///
/// Conventions (the protocol's, `docs/protocol.md`): +x along the rail from carriage 1's home
/// switch toward carriage 2's; SI units except the raw counters and the microsecond clock.
pub trait Board {
    /// Monotonic time since the board's reset. Unit: \[µs\]. Never decreases; a 64-bit count
    /// never wraps in practice.
    fn now_us(&mut self) -> u64;

    /// The three raw encoder counters, sampled as close together as the hardware allows.
    fn encoders(&mut self) -> Encoders;

    /// The six microswitches (closed = bit set): the carriages' home switches, the handle's stroke
    /// ends and index, the spring end stroke ([`Switches`]). Raw readings: the firmware does the
    /// edge detection and plausibility checks.
    fn switches(&mut self) -> Switches;

    /// Drives one carriage motor: a signed fraction of full speed in \[−1, 1\] (the firmware
    /// clamps), positive toward +x; 0 brakes. On the Due it is the VNH5019's PWM duty and
    /// direction (INA/INB); the firmware's full speed is
    /// [`FirmwareParams::carriage_speed_max`](crate::FirmwareParams::carriage_speed_max).
    fn set_motor(&mut self, motor: Motor, drive: f32);

    /// The next received UART byte, if any (the board's receive register or its driver's buffer).
    fn uart_read(&mut self) -> Option<u8>;

    /// Queues one whole frame for transmission. `false` if it does not fit in the transmit buffer
    /// now: the frame is dropped whole (never a partial frame), and the firmware counts it.
    fn uart_write(&mut self, frame: &[u8]) -> bool;
}
