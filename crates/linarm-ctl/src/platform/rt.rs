//! The real-time loop's system calls ([`crate::rt_loop::sys`]): the monotonic clock, the
//! absolute-deadline sleep, SCHED_FIFO and `mlockall`.
//!
//! On Linux these are four libc calls, each documented. Elsewhere (macOS, Windows) the clock is
//! [`std::time::Instant`], the sleep a relative [`std::thread::sleep`] to the deadline, and
//! SCHED_FIFO and `mlockall` are not attempted: they return `Err(ENOSYS)`, so
//! [`crate::rt_loop::setup_realtime`] reports them as not had (and
//! [`crate::rt_loop::RtPolicy::Enforce`] refuses to run).

#[cfg(target_os = "linux")]
pub use linux::*;
#[cfg(not(target_os = "linux"))]
pub use portable::*;

#[cfg(target_os = "linux")]
mod linux {
    use crate::rt_loop::NS_PER_S;

    fn errno() -> i32 {
        std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
    }

    /// `clock_gettime(CLOCK_MONOTONIC)`. Unit: \[ns\].
    pub fn monotonic_now_ns() -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable `timespec` for the duration of the call, and
        // CLOCK_MONOTONIC is always supported on Linux; the call writes only `ts`.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        if rc != 0 {
            return 0;
        }
        u64::try_from(ts.tv_sec).unwrap_or(0) * NS_PER_S + u64::try_from(ts.tv_nsec).unwrap_or(0)
    }

    /// `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` to `deadline_ns`, resumed after signals.
    pub fn sleep_until_ns(deadline_ns: u64) {
        let ts = libc::timespec {
            tv_sec: libc::time_t::try_from(deadline_ns / NS_PER_S).unwrap_or(libc::time_t::MAX),
            tv_nsec: libc::c_long::try_from(deadline_ns % NS_PER_S).unwrap_or(0),
        };
        loop {
            // SAFETY: `ts` is a valid `timespec` with tv_nsec < 1e9; with TIMER_ABSTIME the
            // `remain` pointer is not used and may be null. The call has no other side effects.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // Returns the error number directly; EINTR = interrupted by a signal: sleep again
            // (the deadline is absolute, so nothing drifts).
            if rc != libc::EINTR {
                break;
            }
        }
    }

    /// SCHED_FIFO at `priority` for the calling thread; `Err(errno)` (EPERM when unprivileged).
    pub fn set_fifo(priority: i32) -> Result<(), i32> {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: `param` is a valid `sched_param` read by the call; pid 0 is the calling thread.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            Ok(())
        } else {
            Err(errno())
        }
    }

    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`; `Err(errno)` (EPERM/ENOMEM when unprivileged).
    pub fn lock_memory() -> Result<(), i32> {
        // SAFETY: mlockall takes only flags and touches no memory of ours.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            Ok(())
        } else {
            Err(errno())
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod portable {
    use std::sync::OnceLock;
    use std::time::{Duration, Instant};

    /// ENOSYS: the call does not exist here (this platform's number, as `errno` would carry it).
    const ENOSYS: i32 = libc::ENOSYS;

    fn origin() -> Instant {
        static T0: OnceLock<Instant> = OnceLock::new();
        *T0.get_or_init(Instant::now)
    }

    /// Nanoseconds since the first call (monotonic: [`Instant`]).
    pub fn monotonic_now_ns() -> u64 {
        u64::try_from(origin().elapsed().as_nanos()).unwrap_or(u64::MAX)
    }

    /// Sleeps until `deadline_ns` on [`monotonic_now_ns`]'s clock: a relative sleep of what is
    /// left, so each wake-up is late by the OS's sleep granularity (no drift: the loop's deadlines
    /// stay absolute).
    pub fn sleep_until_ns(deadline_ns: u64) {
        let now = monotonic_now_ns();
        if deadline_ns > now {
            std::thread::sleep(Duration::from_nanos(deadline_ns - now));
        }
    }

    /// SCHED_FIFO is Linux-only here: `Err(ENOSYS)`, with a warning.
    pub fn set_fifo(_priority: i32) -> Result<(), i32> {
        tracing::warn!(
            os = std::env::consts::OS,
            "SCHED_FIFO is not available on this platform: timing is best effort"
        );
        Err(ENOSYS)
    }

    /// Memory locking is Linux-only here: `Err(ENOSYS)`, with a warning.
    pub fn lock_memory() -> Result<(), i32> {
        tracing::warn!(
            os = std::env::consts::OS,
            "mlockall is not available on this platform: memory is not locked"
        );
        Err(ENOSYS)
    }
}
