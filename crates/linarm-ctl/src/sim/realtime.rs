//! Real-time mode: the simulator on its own thread, paced by the monotonic clock: one step per `tick`
//! to absolute deadlines (no drift), skipping rather than catching up after a pause.
//!
//! The thread itself can be starved (a loaded machine, a CPU quota): it then steps the simulated
//! time it missed in one call — at most [`MAX_CATCH_UP`], the rest is skipped, so simulated time
//! lags the wall clock instead of jumping ahead of what the firmware actually ran. A step reads the
//! host's bytes first, so set-points the host wrote during the starvation reach the firmware at the
//! start of the catch-up (never after device time that the host's gap would not show).
//! [`RealtimeSim::stats`] counts these starvations.

use super::{SimFault, Simulator, TrueState};
use crate::error::{LinarmError, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The longest simulated time one step catches up after the thread was starved; the rest is skipped.
pub const MAX_CATCH_UP: Duration = Duration::from_millis(50);

/// How the simulator thread kept up with the wall clock.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RealtimeStats {
    /// Steps run.
    pub steps: u64,
    /// The longest simulated time one step advanced (the thread's longest starvation, up to
    /// [`MAX_CATCH_UP`]).
    pub max_step: Duration,
    /// Simulated time skipped (not simulated) after starvations longer than [`MAX_CATCH_UP`].
    pub skipped: Duration,
    /// Steps that skipped time.
    pub skips: u64,
}

#[derive(Debug, Default)]
struct Counters {
    steps: AtomicU64,
    max_step_ns: AtomicU64,
    skipped_ns: AtomicU64,
    skips: AtomicU64,
}

/// A simulator stepping itself in real time on a thread. Dropping it stops the thread.
pub struct RealtimeSim {
    shared: Option<Arc<Mutex<Simulator>>>,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    port_path: PathBuf,
}

impl std::fmt::Debug for RealtimeSim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RealtimeSim")
            .field("port_path", &self.port_path)
            .finish_non_exhaustive()
    }
}

fn dur_ns(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

fn lock(m: &Mutex<Simulator>) -> MutexGuard<'_, Simulator> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl RealtimeSim {
    pub(crate) fn spawn(sim: Simulator, tick: Duration) -> Result<Self> {
        let tick = tick.clamp(Duration::from_micros(100), Duration::from_millis(10));
        let port_path = sim.port_path().to_path_buf();
        let shared = Arc::new(Mutex::new(sim));
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(Counters::default());
        let (s2, st2, c2) = (
            Arc::clone(&shared),
            Arc::clone(&stop),
            Arc::clone(&counters),
        );
        let thread = std::thread::Builder::new()
            .name("linarm-sim".into())
            .spawn(move || {
                let start = Instant::now();
                // Simulated time continues from where the simulator is (it may have run in lockstep).
                let mut offset = lock(&s2).now();
                let mut next = start + tick;
                while !st2.load(Ordering::Relaxed) {
                    let now = Instant::now();
                    if now < next {
                        std::thread::sleep(next - now);
                    }
                    let target = offset + Instant::now().saturating_duration_since(start);
                    {
                        let mut sim = lock(&s2);
                        let behind = target.saturating_sub(sim.now());
                        // After a long pause (> 50 ms) skip the lost time instead of catching up:
                        // simulated time then lags the wall clock by the skipped amount.
                        let dt = behind.min(MAX_CATCH_UP);
                        let skipped = behind.saturating_sub(MAX_CATCH_UP);
                        offset = offset.saturating_sub(skipped);
                        if !skipped.is_zero() {
                            c2.skips.fetch_add(1, Ordering::Relaxed);
                            c2.skipped_ns.fetch_add(dur_ns(skipped), Ordering::Relaxed);
                        }
                        if !dt.is_zero() {
                            c2.steps.fetch_add(1, Ordering::Relaxed);
                            c2.max_step_ns.fetch_max(dur_ns(dt), Ordering::Relaxed);
                            if sim.step(dt).is_err() {
                                break;
                            }
                        }
                    }
                    next += tick;
                    let now = Instant::now();
                    if next < now {
                        next = now + tick;
                    }
                }
            })
            .map_err(|e| LinarmError::Pty {
                reason: format!("spawn simulator thread: {e}"),
            })?;
        Ok(Self {
            shared: Some(shared),
            counters,
            stop,
            thread: Some(thread),
            port_path,
        })
    }

    /// The stable path the host opens.
    pub fn port_path(&self) -> &std::path::Path {
        &self.port_path
    }

    /// How the thread kept up so far (its starvations).
    pub fn stats(&self) -> RealtimeStats {
        let c = &self.counters;
        RealtimeStats {
            steps: c.steps.load(Ordering::Relaxed),
            max_step: Duration::from_nanos(c.max_step_ns.load(Ordering::Relaxed)),
            skipped: Duration::from_nanos(c.skipped_ns.load(Ordering::Relaxed)),
            skips: c.skips.load(Ordering::Relaxed),
        }
    }

    /// Runs `f` with the simulator locked (inject faults, read the truth, change the patient).
    /// `None` only after [`RealtimeSim::stop`].
    pub fn with<R>(&self, f: impl FnOnce(&mut Simulator) -> R) -> Option<R> {
        self.shared.as_ref().map(|s| f(&mut lock(s)))
    }

    /// Applies a fault now.
    pub fn inject(&self, fault: SimFault) {
        let _ = self.with(|s| s.inject(fault));
    }

    /// The true state now.
    pub fn truth(&self) -> Option<TrueState> {
        self.with(|s| s.truth())
    }

    /// Stops the thread and returns the simulator.
    pub fn stop(mut self) -> Option<Simulator> {
        self.halt();
        let shared = self.shared.take()?;
        Arc::try_unwrap(shared).ok().map(|m| {
            m.into_inner()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        })
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for RealtimeSim {
    fn drop(&mut self) {
        self.halt();
    }
}
