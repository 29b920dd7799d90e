//! Real-time mode: the simulator on its own thread, paced by the monotonic clock: one step per `tick`
//! to absolute deadlines (no drift), skipping rather than catching up after a pause.

use super::{SimFault, Simulator, TrueState};
use crate::error::{LinarmError, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A simulator stepping itself in real time on a thread. Dropping it stops the thread.
pub struct RealtimeSim {
    shared: Option<Arc<Mutex<Simulator>>>,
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

fn lock(m: &Mutex<Simulator>) -> MutexGuard<'_, Simulator> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl RealtimeSim {
    pub(crate) fn spawn(sim: Simulator, tick: Duration) -> Result<Self> {
        let tick = tick.clamp(Duration::from_micros(100), Duration::from_millis(10));
        let port_path = sim.port_path().to_path_buf();
        let shared = Arc::new(Mutex::new(sim));
        let stop = Arc::new(AtomicBool::new(false));
        let (s2, st2) = (Arc::clone(&shared), Arc::clone(&stop));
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
                        let max = Duration::from_millis(50);
                        let dt = behind.min(max);
                        offset = offset.saturating_sub(behind.saturating_sub(max));
                        if !dt.is_zero() && sim.step(dt).is_err() {
                            break;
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
            stop,
            thread: Some(thread),
            port_path,
        })
    }

    /// The stable path the host opens.
    pub fn port_path(&self) -> &std::path::Path {
        &self.port_path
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
