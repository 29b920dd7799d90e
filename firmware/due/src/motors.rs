//! The two carriage motors on a Pololu Dual VNH5019 Motor Driver Shield (its default Arduino
//! pins): direction on INA/INB, speed as 20 kHz PWM, EN/DIAG as an open-drain enable.
//!
//! | signal | Arduino pin | SAM3X | how |
//! |---|---|---|---|
//! | M1INA / M1INB | D2 / D4 | PB25 / PC26 | outputs (D4 also wires PA29: left an input) |
//! | M1EN/DIAG | D6 | PC24 | open drain: released = enabled (shield pull-up), low = off |
//! | M1PWM | D9 | PC21 | PWM channel 4 (PWML4, peripheral B), 64 MHz / 3200 = 20 kHz |
//! | M2INA / M2INB | D7 / D8 | PC23 / PC22 | outputs |
//! | M2EN/DIAG | D12 | PD8 | open drain, as M1 |
//! | M2PWM | D10 | PC29 | TC7 (TC2 channel 1) TIOB7, peripheral B, 32 MHz / 1600 = 20 kHz (D10 also wires PA28: left an input) |
//!
//! The VNH5019 (ST data sheet, truth table): INA = 1, INB = 0 drives one way, INA = 0, INB = 1
//! the other, INA = INB = 0 brakes to ground; its logic inputs read 3.3 V as high (V_IH ≥ 2.1 V).
//! Positive drive is toward +x along the rail; if a motor runs the wrong way, swap its two motor
//! leads (or its INA/INB) — the firmware's following-error check latches `FOLLOWING` meanwhile.

use atsam3x8e::{PIOA, PIOB, PIOC, PIOD, PWM, TC2};
use linarm_fw::Motor;

/// PWM period of channel 4 in MCK counts (20 kHz at 64 MHz).
const PWM_PERIOD: u32 = 3200;
/// TC7 period in TIMER_CLOCK1 (MCK/2 = 32 MHz) counts (20 kHz).
const TC_PERIOD: u32 = 1600;

const PB25: u32 = 1 << 25;
const PC21: u32 = 1 << 21;
const PC22: u32 = 1 << 22;
const PC23: u32 = 1 << 23;
const PC24: u32 = 1 << 24;
const PC26: u32 = 1 << 26;
const PC29: u32 = 1 << 29;
const PD8: u32 = 1 << 8;
const PA28: u32 = 1 << 28;
const PA29: u32 = 1 << 29;

/// TC7 mode (TC_CMR in waveform mode, data sheet §36.7.11): TCCLKS = TIMER_CLOCK1 (bits 2:0 = 0),
/// EEVT = XC0 (bits 11:10 = 1, so TIOB is an output), WAVSEL = UP_RC (bits 14:13 = 2), WAVE
/// (bit 15); BCPB (bits 25:24) = clear: the RB compare clears TIOB; BCPC (bits 27:26) = set: the RC
/// compare (period start) sets it — or clears it too for 0 duty.
const TC_CMR_BASE: u32 = (1 << 15) | (2 << 13) | (1 << 10) | (2 << 24);
const TC_CMR_BCPC_SET: u32 = 1 << 26;
const TC_CMR_BCPC_CLEAR: u32 = 2 << 26;

/// The motor outputs (made by [`Motors::init`], braked and disabled until [`Motors::enable`]).
pub struct Motors {
    _private: (),
}

impl Motors {
    /// Pins, PWM channel 4 and TC7 configured; both bridges braked with 0 duty and held off.
    pub fn init(pioa: &PIOA, piob: &PIOB, pioc: &PIOC, piod: &PIOD, pwm: &PWM, tc2: &TC2) -> Self {
        // SAFETY (all `bits` writes): values from the SAM3X data sheet (§31 PIO, §38 PWM, §36 TC).
        unsafe {
            // The second SAM3X pin on D4 and D10 stays an input without pull-up.
            pioa.odr().write_with_zero(|w| w.bits(PA28 | PA29));
            pioa.pudr().write_with_zero(|w| w.bits(PA28 | PA29));
            // INA/INB: push-pull outputs, low (brake).
            piob.codr().write_with_zero(|w| w.bits(PB25));
            piob.oer().write_with_zero(|w| w.bits(PB25));
            piob.per().write_with_zero(|w| w.bits(PB25));
            pioc.codr().write_with_zero(|w| w.bits(PC26 | PC23 | PC22));
            pioc.oer().write_with_zero(|w| w.bits(PC26 | PC23 | PC22));
            pioc.per().write_with_zero(|w| w.bits(PC26 | PC23 | PC22));
            // EN/DIAG: open drain (multi-drive), driven low = bridges off.
            pioc.mder().write_with_zero(|w| w.bits(PC24));
            pioc.codr().write_with_zero(|w| w.bits(PC24));
            pioc.oer().write_with_zero(|w| w.bits(PC24));
            pioc.per().write_with_zero(|w| w.bits(PC24));
            piod.mder().write_with_zero(|w| w.bits(PD8));
            piod.codr().write_with_zero(|w| w.bits(PD8));
            piod.oer().write_with_zero(|w| w.bits(PD8));
            piod.per().write_with_zero(|w| w.bits(PD8));
            // M1PWM: PWML4 on PC21 (peripheral B); CPRE = MCK, CPOL = 0 (PWML is high for CDTY).
            pioc.absr().modify(|r, w| w.bits(r.bits() | PC21 | PC29));
            pioc.pdr().write_with_zero(|w| w.bits(PC21 | PC29));
            pwm.dis().write_with_zero(|w| w.bits(1 << 4));
            pwm.cmr4().write_with_zero(|w| w.bits(0));
            pwm.cprd4().write_with_zero(|w| w.bits(PWM_PERIOD));
            pwm.cdty4().write_with_zero(|w| w.bits(0));
            pwm.ena().write_with_zero(|w| w.bits(1 << 4));
            // M2PWM: TC7 waveform on TIOB7 (PC29, peripheral B).
            tc2.ccr1().write_with_zero(|w| w.bits(1 << 1)); // CLKDIS
            tc2.cmr1()
                .write_with_zero(|w| w.bits(TC_CMR_BASE | TC_CMR_BCPC_CLEAR));
            tc2.rc1().write_with_zero(|w| w.bits(TC_PERIOD));
            tc2.rb1().write_with_zero(|w| w.bits(0));
            tc2.ccr1().write_with_zero(|w| w.bits((1 << 0) | (1 << 2))); // CLKEN | SWTRG
        }
        Self { _private: () }
    }

    /// Releases both EN/DIAG lines (the shield's pull-ups enable the bridges).
    pub fn enable(&mut self) {
        // SAFETY: SODR sets the open-drain outputs high, i.e. releases them.
        unsafe {
            PIOC::steal().sodr().write_with_zero(|w| w.bits(PC24));
            PIOD::steal().sodr().write_with_zero(|w| w.bits(PD8));
        }
    }

    /// `drive` in \[−1, 1\] of full speed (clamped; NaN or 0 brakes): direction on INA/INB, the
    /// magnitude as PWM duty.
    pub fn set(&mut self, motor: Motor, drive: f32) {
        let d = if drive.is_finite() {
            drive.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let mag = if d < 0.0 { -d } else { d };
        // SAFETY: output set/clear and duty registers of pins and channels this driver owns.
        unsafe {
            let (piob, pioc) = (PIOB::steal(), PIOC::steal());
            match motor {
                Motor::V1 => {
                    let duty = (mag * PWM_PERIOD as f32) as u32;
                    // INA = PB25, INB = PC26.
                    if d > 0.0 {
                        piob.sodr().write_with_zero(|w| w.bits(PB25));
                        pioc.codr().write_with_zero(|w| w.bits(PC26));
                    } else if d < 0.0 {
                        piob.codr().write_with_zero(|w| w.bits(PB25));
                        pioc.sodr().write_with_zero(|w| w.bits(PC26));
                    } else {
                        piob.codr().write_with_zero(|w| w.bits(PB25));
                        pioc.codr().write_with_zero(|w| w.bits(PC26));
                    }
                    PWM::steal()
                        .cdtyupd4()
                        .write_with_zero(|w| w.bits(duty.min(PWM_PERIOD)));
                }
                Motor::V2 => {
                    let duty = (mag * TC_PERIOD as f32) as u32;
                    // INA = PC23, INB = PC22.
                    if d > 0.0 {
                        pioc.sodr().write_with_zero(|w| w.bits(PC23));
                        pioc.codr().write_with_zero(|w| w.bits(PC22));
                    } else if d < 0.0 {
                        pioc.codr().write_with_zero(|w| w.bits(PC23));
                        pioc.sodr().write_with_zero(|w| w.bits(PC22));
                    } else {
                        pioc.codr().write_with_zero(|w| w.bits(PC23 | PC22));
                    }
                    let tc2 = TC2::steal();
                    let bcpc = if duty == 0 {
                        TC_CMR_BCPC_CLEAR
                    } else {
                        TC_CMR_BCPC_SET
                    };
                    tc2.cmr1().write_with_zero(|w| w.bits(TC_CMR_BASE | bcpc));
                    tc2.rb1().write_with_zero(|w| w.bits(duty.min(TC_PERIOD)));
                }
            }
        }
    }
}
