//! Device time for a board whose CPU can stall while its clock runs on: an emulator (QEMU runs the
//! emulated MCU's timers on the host's clock, but a loaded host deschedules the emulated CPU for
//! tens of milliseconds at a time).
//!
//! Real silicon reads its clock at least once a tick (1 ms). Under an emulator the firmware may see
//! its clock jump by 50–100 ms between two readings although nothing on the device ran, and a
//! simulated plant advanced to that time has moved 50–100 ms on the old motor drive unobserved:
//! the handle passes the index switch beyond its plausibility window (`ENCODER`), homing overshoots
//! (`HOMING`), a stall the firmware never had the chance to correct reads as a following error
//! (`FOLLOWING`) — faults nothing on a real device could produce. So a gap of more than
//! [`StallSkip::max_gap_us`] between two readings advances the device's time by that much only and
//! the rest is counted as skipped: the stall is made invisible to the firmware and its plant, as
//! if the emulator had been paused. Device time then lags the host's clock by
//! [`StallSkip::skipped_us`]. The cap is two control periods ([`StallSkip::EMULATOR_MAX_GAP_US`]): a
//! late tick is still seen as one (the device loop counts it as an overrun), a stall is not.
//! `tests/emulator_stalls.rs` shows the faults a 50 ms cap lets through and that the 2 ms cap has none.

/// Device time from a raw clock that can jump (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StallSkip {
    max_gap_us: u64,
    last_raw_us: u64,
    skipped_us: u64,
}

impl StallSkip {
    /// The cap for an emulated 1 kHz device: two control periods. Unit: \[µs\].
    pub const EMULATOR_MAX_GAP_US: u64 = 2_000;

    /// Device time starting at raw time 0; gaps longer than `max_gap_us` (≥ 1) are cut to it.
    pub const fn new(max_gap_us: u64) -> Self {
        Self {
            max_gap_us: if max_gap_us == 0 { 1 } else { max_gap_us },
            last_raw_us: 0,
            skipped_us: 0,
        }
    }

    /// The device's time for the raw reading `raw_us`: the raw time less the skipped stalls; never
    /// decreases (a raw reading below the previous one counts as no time). Unit: \[µs\].
    pub fn device_us(&mut self, raw_us: u64) -> u64 {
        let gap = raw_us.saturating_sub(self.last_raw_us);
        if gap > self.max_gap_us {
            self.skipped_us += gap - self.max_gap_us;
        }
        self.last_raw_us = raw_us.max(self.last_raw_us);
        self.last_raw_us - self.skipped_us
    }

    /// The longest advance of device time between two readings. Unit: \[µs\].
    pub const fn max_gap_us(&self) -> u64 {
        self.max_gap_us
    }

    /// Raw time skipped so far (stalls beyond the cap). Unit: \[µs\].
    pub const fn skipped_us(&self) -> u64 {
        self.skipped_us
    }
}

#[cfg(test)]
mod tests {
    use super::StallSkip;

    #[test]
    fn gaps_beyond_the_cap_are_skipped_and_time_never_decreases() {
        let mut s = StallSkip::new(2_000);
        assert_eq!(s.device_us(1_000), 1_000);
        assert_eq!(s.device_us(1_500), 1_500);
        // A 100 ms stall: 2 ms of it pass, 98 ms are skipped.
        assert_eq!(s.device_us(101_500), 3_500);
        assert_eq!(s.skipped_us(), 98_000);
        // The raw clock reading lower (a racy read) does not turn time back.
        assert_eq!(s.device_us(101_000), 3_500);
        assert_eq!(s.device_us(102_500), 4_500);
        assert_eq!(StallSkip::new(0).max_gap_us(), 1);
    }
}
