//! The real-time loop's timing: absolute deadlines, skip-on-overrun, jitter statistics, best-effort
//! real-time scheduling, and an injectable clock.
//!
//! * [`Periodic`] sleeps to absolute deadlines t₀ + kP ([`MonotonicClock`]: `clock_nanosleep` with
//!   `TIMER_ABSTIME` on `CLOCK_MONOTONIC`, so sleep errors never accumulate). When the work of a tick
//!   runs past the next deadline, the missed deadlines are skipped, not caught up (ros2_control), and
//!   counted.
//! * [`DeviceClocked`] is the libfranka pattern: the device's state stream is the clock; the loop runs
//!   once per state and counts the states it missed from the device time stamps.
//! * [`JitterStats`] keeps fixed-size histograms (allocated once, never in the loop) of the wake-up
//!   lateness and of the period error |actual period − P|, for p50/p99/max.
//! * [`setup_realtime`] asks for SCHED_FIFO and `mlockall` under a policy ([`RtPolicy`], like
//!   libfranka's enforce/ignore): best effort by default, so the program runs unprivileged too.
//! * [`Clock`] is injectable: tests use [`SimClock`] and run in lockstep on simulated time; they never
//!   assert wall-clock timing (`linarm-link.md`). Real timing is a benchmark.
//!
//! The system calls are in [`sys`] (the crate's `platform` module, which holds all of its `unsafe`
//! code): four libc calls on Linux, each documented; elsewhere `std`'s clock and sleep, and no
//! SCHED_FIFO or `mlockall` (reported as not had by [`setup_realtime`]).

use crate::error::{LinarmError, Result};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Nanoseconds per second.
pub const NS_PER_S: u64 = 1_000_000_000;

/// A monotonic clock the loop can read and sleep on.
pub trait Clock {
    /// Monotonic time now. Unit: \[ns\].
    fn now_ns(&mut self) -> u64;
    /// Sleep until the absolute time `deadline_ns` \[ns\] (return at once if it has passed).
    fn sleep_until(&mut self, deadline_ns: u64);
}

/// The system's `CLOCK_MONOTONIC`, slept on with `clock_nanosleep(TIMER_ABSTIME)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct MonotonicClock;

impl Clock for MonotonicClock {
    fn now_ns(&mut self) -> u64 {
        sys::monotonic_now_ns()
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        sys::sleep_until_ns(deadline_ns);
    }
}

/// Simulated time, shared (cheaply cloned) between the loop and a simulated device: sleeping
/// advances it to the deadline at once, so a loop runs in lockstep and deterministically.
#[derive(Clone, Debug, Default)]
pub struct SimClock {
    now: Arc<AtomicU64>,
}

impl SimClock {
    /// A clock at time 0.
    pub fn new() -> Self {
        Self::default()
    }
    /// Current simulated time. Unit: \[ns\].
    pub fn get(&self) -> u64 {
        self.now.load(Ordering::SeqCst)
    }
    /// Advance by `ns` (simulated work, or a simulated device's time passing).
    pub fn advance(&self, ns: u64) {
        self.now.fetch_add(ns, Ordering::SeqCst);
    }
    /// Set the time to `ns` if it is later than now.
    pub fn advance_to(&self, ns: u64) {
        self.now.fetch_max(ns, Ordering::SeqCst);
    }
}

impl Clock for SimClock {
    fn now_ns(&mut self) -> u64 {
        self.get()
    }
    fn sleep_until(&mut self, deadline_ns: u64) {
        self.advance_to(deadline_ns);
    }
}

/// Fixed-size histogram of durations with 1 µs bins up to [`JitterStats::RANGE_US`], plus an
/// overflow count and the exact maximum.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    overflow: u64,
    count: u64,
    max_ns: u64,
    sum_ns: u128,
}

impl Histogram {
    fn new(range_us: usize) -> Self {
        Self {
            bins: vec![0; range_us],
            overflow: 0,
            count: 0,
            max_ns: 0,
            sum_ns: 0,
        }
    }
    /// Record one duration \[ns\]. No allocation.
    pub fn record(&mut self, ns: u64) {
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
        self.sum_ns += u128::from(ns);
        let us = usize::try_from(ns / 1000).unwrap_or(usize::MAX);
        match self.bins.get_mut(us) {
            Some(b) => *b = b.saturating_add(1),
            None => self.overflow += 1,
        }
    }
    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.count
    }
    /// Largest sample. Unit: \[ns\].
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }
    /// Mean. Unit: \[ns\].
    pub fn mean_ns(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum_ns as f64 / self.count as f64
        }
    }
    /// The `q`-quantile (0..=1), to the upper edge of its 1 µs bin; samples beyond the range report
    /// the maximum. Unit: \[ns\].
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let q = if q.is_finite() {
            q.clamp(0.0, 1.0)
        } else {
            1.0
        };
        let rank = ((q * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (us, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return ((us as u64 + 1) * 1000).min(self.max_ns);
            }
        }
        self.max_ns
    }
}

/// Loop timing statistics.
#[derive(Clone, Debug)]
pub struct JitterStats {
    /// Wake-up lateness behind the absolute deadline (or arrival interval error, device-clocked).
    pub lateness: Histogram,
    /// |actual period − nominal period| between consecutive ticks.
    pub period_error: Histogram,
    /// Deadlines (or device states) missed.
    pub missed: u64,
    /// Ticks run.
    pub ticks: u64,
}

/// A summary of [`JitterStats`] in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JitterSummary {
    /// Ticks run.
    pub ticks: u64,
    /// Deadlines missed (skipped).
    pub missed: u64,
    /// Median period error. Unit: \[s\].
    pub period_error_p50: f64,
    /// 99th percentile period error. Unit: \[s\].
    pub period_error_p99: f64,
    /// Largest period error. Unit: \[s\].
    pub period_error_max: f64,
    /// Median wake-up lateness. Unit: \[s\].
    pub lateness_p50: f64,
    /// 99th percentile lateness. Unit: \[s\].
    pub lateness_p99: f64,
    /// Largest lateness. Unit: \[s\].
    pub lateness_max: f64,
}

impl std::fmt::Display for JitterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ticks, {} missed; period error p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; lateness p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs",
            self.ticks,
            self.missed,
            self.period_error_p50 * 1e6,
            self.period_error_p99 * 1e6,
            self.period_error_max * 1e6,
            self.lateness_p50 * 1e6,
            self.lateness_p99 * 1e6,
            self.lateness_max * 1e6
        )
    }
}

impl JitterStats {
    /// Histogram range: 100 ms in 1 µs bins (400 kB per histogram, allocated once).
    pub const RANGE_US: usize = 100_000;

    /// Empty statistics.
    pub fn new() -> Self {
        Self {
            lateness: Histogram::new(Self::RANGE_US),
            period_error: Histogram::new(Self::RANGE_US),
            missed: 0,
            ticks: 0,
        }
    }
    /// Summary in seconds.
    pub fn summary(&self) -> JitterSummary {
        let s = |ns: u64| ns as f64 * 1e-9;
        JitterSummary {
            ticks: self.ticks,
            missed: self.missed,
            period_error_p50: s(self.period_error.quantile_ns(0.5)),
            period_error_p99: s(self.period_error.quantile_ns(0.99)),
            period_error_max: s(self.period_error.max_ns()),
            lateness_p50: s(self.lateness.quantile_ns(0.5)),
            lateness_p99: s(self.lateness.quantile_ns(0.99)),
            lateness_max: s(self.lateness.max_ns()),
        }
    }
}

impl Default for JitterStats {
    fn default() -> Self {
        Self::new()
    }
}

/// One tick of a loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Tick {
    /// Tick number (0-based; skipped deadlines still count).
    pub index: u64,
    /// The deadline this tick was scheduled for. Unit: \[ns\].
    pub deadline_ns: u64,
    /// When the loop woke. Unit: \[ns\].
    pub woke_ns: u64,
    /// Deadlines skipped just before this tick.
    pub skipped: u64,
    /// Time since the previous tick's deadline (P, or (1 + skipped)·P). Unit: \[ns\].
    pub dt_ns: u64,
}

impl Tick {
    /// `dt_ns` in seconds.
    pub fn dt(&self) -> f64 {
        self.dt_ns as f64 * 1e-9
    }
}

/// A periodic schedule of absolute deadlines with skip-on-overrun.
#[derive(Clone, Debug)]
pub struct Periodic {
    period_ns: u64,
    next_ns: u64,
    index: u64,
    last_wake: Option<u64>,
    started: bool,
    stats: JitterStats,
}

impl Periodic {
    /// A schedule with period `period` \[s\] (from 10 µs to 10 s).
    pub fn new(period: f64) -> Result<Self> {
        if !(period.is_finite() && (1e-5..=10.0).contains(&period)) {
            return Err(LinarmError::ExerciseParameter {
                name: "period",
                value: period,
            });
        }
        let period_ns = (period * NS_PER_S as f64).round() as u64;
        Ok(Self {
            period_ns,
            next_ns: 0,
            index: 0,
            last_wake: None,
            started: false,
            stats: JitterStats::new(),
        })
    }
    /// The period. Unit: \[ns\].
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }
    /// Statistics so far.
    pub fn stats(&self) -> &JitterStats {
        &self.stats
    }
    /// Sleep to the next deadline and return the tick. The first call starts the schedule one
    /// period from now. If the previous tick's work ran past one or more deadlines, those are
    /// skipped (counted in `missed`) and the loop sleeps to the first deadline still ahead.
    pub fn wait(&mut self, clock: &mut impl Clock) -> Tick {
        let now = clock.now_ns();
        if !self.started {
            self.started = true;
            self.next_ns = now + self.period_ns;
        }
        let mut skipped = 0;
        if now > self.next_ns {
            skipped = (now - self.next_ns) / self.period_ns + 1;
            self.next_ns += skipped * self.period_ns;
            self.stats.missed += skipped;
            self.index += skipped;
        }
        clock.sleep_until(self.next_ns);
        let woke = clock.now_ns();
        let deadline = self.next_ns;
        self.stats.lateness.record(woke.saturating_sub(deadline));
        if let Some(prev) = self.last_wake {
            let actual = woke.saturating_sub(prev);
            self.stats
                .period_error
                .record(actual.abs_diff(self.period_ns));
        }
        self.last_wake = Some(woke);
        self.stats.ticks += 1;
        let tick = Tick {
            index: self.index,
            deadline_ns: deadline,
            woke_ns: woke,
            skipped,
            dt_ns: self.period_ns * (1 + skipped),
        };
        self.index += 1;
        self.next_ns += self.period_ns;
        tick
    }
}

/// Timing of a device-clocked loop: one tick per state; misses from the device time stamps.
#[derive(Clone, Debug)]
pub struct DeviceClocked {
    period: f64,
    last_device_t: Option<f64>,
    last_arrival: Option<u64>,
    stats: JitterStats,
}

impl DeviceClocked {
    /// Expect a state every `period` \[s\].
    pub fn new(period: f64) -> Result<Self> {
        if !(period.is_finite() && period > 0.0) {
            return Err(LinarmError::ExerciseParameter {
                name: "period",
                value: period,
            });
        }
        Ok(Self {
            period,
            last_device_t: None,
            last_arrival: None,
            stats: JitterStats::new(),
        })
    }
    /// The expected period. Unit: \[s\].
    pub fn period(&self) -> f64 {
        self.period
    }
    /// Statistics so far (`lateness` holds |arrival interval − P|, `period_error` |device Δt − P|).
    pub fn stats(&self) -> &JitterStats {
        &self.stats
    }
    /// Account for a state with device time `device_t` \[s\] that arrived at `arrival_ns` \[ns\];
    /// returns the tick's dt \[s\] from the device clock (the nominal period on the first state or if
    /// the device time went backwards, e.g. after a firmware reboot).
    pub fn on_state(&mut self, device_t: f64, arrival_ns: u64) -> f64 {
        let p_ns = (self.period * 1e9) as u64;
        if let Some(prev) = self.last_arrival {
            self.stats
                .lateness
                .record(arrival_ns.saturating_sub(prev).abs_diff(p_ns));
        }
        self.last_arrival = Some(arrival_ns);
        let mut dt = self.period;
        if let Some(prev) = self.last_device_t {
            let d = device_t - prev;
            if d.is_finite() && d > 0.0 {
                dt = d;
                let periods = (d / self.period).round();
                if periods > 1.0 {
                    self.stats.missed += (periods - 1.0) as u64;
                }
                self.stats
                    .period_error
                    .record(((d - self.period).abs() * 1e9) as u64);
            }
        }
        self.last_device_t = Some(device_t);
        self.stats.ticks += 1;
        dt
    }
}

/// What to do when real-time scheduling is not available (libfranka's `RealtimeConfig`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RtPolicy {
    /// Fail if SCHED_FIFO or mlockall cannot be had.
    Enforce,
    /// Try, and carry on without (the default: runs unprivileged).
    #[default]
    BestEffort,
    /// Do not try.
    Ignore,
}

/// What [`setup_realtime`] obtained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RtReport {
    /// SCHED_FIFO was set on the calling thread.
    pub sched_fifo: bool,
    /// All pages are locked in memory.
    pub mlockall: bool,
    /// errno of a failed SCHED_FIFO request (0 = none).
    pub fifo_errno: i32,
    /// errno of a failed mlockall (0 = none).
    pub mlock_errno: i32,
}

/// Ask for SCHED_FIFO at `priority` (1..=99) on the calling thread and lock memory, under `policy`.
pub fn setup_realtime(policy: RtPolicy, priority: i32) -> Result<RtReport> {
    let mut r = RtReport::default();
    if policy == RtPolicy::Ignore {
        return Ok(r);
    }
    match sys::set_fifo(priority.clamp(1, 99)) {
        Ok(()) => r.sched_fifo = true,
        Err(e) => r.fifo_errno = e,
    }
    match sys::lock_memory() {
        Ok(()) => r.mlockall = true,
        Err(e) => r.mlock_errno = e,
    }
    if policy == RtPolicy::Enforce {
        if !r.sched_fifo {
            return Err(LinarmError::Realtime {
                what: "SCHED_FIFO",
                errno: r.fifo_errno,
            });
        }
        if !r.mlockall {
            return Err(LinarmError::Realtime {
                what: "mlockall",
                errno: r.mlock_errno,
            });
        }
    }
    Ok(r)
}

/// The system calls of the real-time loop, each wrapped safely: Linux's, or a portable fallback
/// elsewhere (the clock and sleep of `std`; no SCHED_FIFO or `mlockall`).
pub use crate::platform::rt as sys;

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_schedule_has_no_jitter_and_no_misses() {
        let mut clock = SimClock::new();
        let mut p = Periodic::new(1e-3).unwrap();
        for k in 0..100u64 {
            let t = p.wait(&mut clock);
            assert_eq!(t.index, k);
            assert_eq!(t.deadline_ns, (k + 1) * 1_000_000);
            assert_eq!(t.skipped, 0);
        }
        let s = p.stats().summary();
        assert_eq!(s.missed, 0);
        assert_eq!(s.period_error_max, 0.0);
    }

    #[test]
    fn overrun_skips_missed_deadlines_and_counts_them() {
        let mut clock = SimClock::new();
        let mut p = Periodic::new(1e-3).unwrap();
        p.wait(&mut clock); // deadline 1 ms
        clock.advance(2_500_000); // work takes 2.5 periods: now 3.5 ms
        let t = p.wait(&mut clock);
        // Deadlines at 2 and 3 ms were missed; the next one ahead is 4 ms.
        assert_eq!(t.skipped, 2);
        assert_eq!(t.deadline_ns, 4_000_000);
        assert_eq!(t.index, 3);
        assert_eq!(t.dt_ns, 3_000_000);
        assert_eq!(p.stats().missed, 2);
        // And the schedule stays on the grid afterwards.
        assert_eq!(p.wait(&mut clock).deadline_ns, 5_000_000);
    }

    #[test]
    fn histogram_quantiles() {
        let mut h = Histogram::new(1000);
        for us in 1..=100u64 {
            h.record(us * 1000 - 500);
        }
        assert_eq!(h.quantile_ns(0.5), 50_000);
        assert_eq!(h.quantile_ns(0.99), 99_000);
        assert_eq!(h.max_ns(), 99_500);
        h.record(5_000_000); // beyond range
        assert_eq!(h.quantile_ns(1.0), 5_000_000);
    }

    #[test]
    fn device_clocked_counts_gaps_in_device_time() {
        let mut d = DeviceClocked::new(1e-3).unwrap();
        assert_eq!(d.on_state(0.010, 0), 1e-3);
        assert!((d.on_state(0.011, 1_000_000) - 1e-3).abs() < 1e-12);
        assert!((d.on_state(0.014, 4_000_000) - 3e-3).abs() < 1e-12);
        assert_eq!(d.stats().missed, 2);
        // A reboot (time going backwards) is not a gap.
        assert_eq!(d.on_state(0.0, 5_000_000), 1e-3);
    }

    #[test]
    fn best_effort_realtime_never_fails() {
        assert!(setup_realtime(RtPolicy::Ignore, 80).is_ok());
        // Unprivileged this reports EPERM and carries on; privileged it succeeds. Either way Ok.
        // (Not called with BestEffort here: mlockall on a test runner would pin its memory.)
    }

    #[test]
    fn monotonic_clock_moves_forward() {
        let mut c = MonotonicClock;
        let a = c.now_ns();
        c.sleep_until(a + 100_000);
        assert!(c.now_ns() >= a + 100_000);
    }
}
