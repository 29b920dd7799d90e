//! Firmware parameters (the prototype's defaults).

use crate::control::{ControllerConfig, Limits};
use vsm_core::QuadSpring;

/// Firmware parameters. SI units except where a field says otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirmwareParams {
    /// Firmware build version reported in the hello-ack.
    pub firmware_version: u16,
    /// Receive queue size (ChibiOS `SERIAL_BUFFERS_SIZE` default: 16), at most
    /// [`RX_QUEUE_CAPACITY`](crate::RX_QUEUE_CAPACITY). Unit: \[byte\].
    pub rx_queue: usize,
    /// Position servo gain: commanded carriage speed per metre of error. Unit: \[1/s\].
    pub servo_gain: f64,
    /// Homing speed. Unit: \[m/s\].
    pub homing_speed: f64,
    /// Carriage speed at full drive (`Board::set_motor(_, ±1.0)`): 80 RPM × 0.18 m/rev = 0.24 m/s
    /// (Pololu 131.25:1 gearmotor, Malosio et al. §IV). Unit: \[m/s\].
    pub carriage_speed_max: f64,
    /// Spring pretension at the park pose after homing (l_q). Unit: \[m\].
    pub park_l_q: f64,
    /// Homing must finish within this. Unit: \[s\].
    pub homing_timeout_s: f64,
    /// Following error: a motor commanded faster than 0.02 m/s whose count does not change for this
    /// long latches `FOLLOWING`. Unit: \[s\].
    pub following_timeout_s: f64,
    /// Largest spring span l_q a target may ask for (the coil springs' end strokes). Unit: \[m\].
    pub l_q_max: f64,
    /// Targets whose header `ack` lags the device's frame sequence by more than this are refused
    /// (`NACK StaleState`, previous targets held): the host computed them from old states.
    pub max_ack_lag: u16,
    /// The device control loop's period (set-point mode). Unit: \[µs\].
    pub control_period_us: u32,
    /// When the set-point watchdog expires, the rendered stiffness ramps to 0 over this (then
    /// passive). Unit: \[s\].
    pub passive_ramp_s: f64,
    /// Longest interpolation between two set-points (a longer gap holds the newest). Unit: \[s\].
    pub max_interpolation_s: f64,
    /// The springs the device loop models (Malosio et al. eqs 1–7).
    pub spring: QuadSpring,
    /// The device loop's controller tuning (the same `Controller` as the host's).
    pub controller: ControllerConfig,
    /// The device loop's safety limits (the same `Safety` as the host's).
    pub limits: Limits,
}

impl FirmwareParams {
    /// Defaults for the prototype; `l_q_max` from the springs (`2 · QuadSpring::l_t_max()`).
    pub fn linarm_prototype(l_q_max: f64) -> Self {
        Self {
            firmware_version: 0x0100,
            rx_queue: 16,
            servo_gain: 60.0,
            homing_speed: 0.2,
            carriage_speed_max: 80.0 / 60.0 * 0.18,
            park_l_q: 0.1,
            homing_timeout_s: 20.0,
            following_timeout_s: 0.1,
            l_q_max,
            max_ack_lag: 50,
            control_period_us: 1000,
            passive_ramp_s: 0.5,
            max_interpolation_s: 0.1,
            spring: QuadSpring::linarm_prototype(),
            controller: ControllerConfig::default(),
            limits: Limits::linarm_prototype(),
        }
    }
}
