//! Everything operating-system specific in `linarm-ctl`, and the crate's only `unsafe` code.
//!
//! The rest of the crate calls these functions and never tests `cfg(unix)` or `target_os` itself.
//!
//! | What | Linux | other Unix (macOS) | Windows |
//! |---|---|---|---|
//! | [`rt`] clock | `clock_gettime(CLOCK_MONOTONIC)` | `Instant` | `Instant` |
//! | [`rt`] sleep to a deadline | `clock_nanosleep(TIMER_ABSTIME)` | `thread::sleep` of the rest | `thread::sleep` of the rest |
//! | [`rt`] SCHED_FIFO, `mlockall` | yes | `Err(ENOSYS)`: reported, not had | `Err(ENOSYS)`: reported, not had |
//! | serial port | `TTYPort`, symlinks resolved | `TTYPort`, symlinks resolved | `COMPort`, the name as given |
//! | waiting for input | `poll` | `poll` | `bytes_to_read` every 1 ms |
//! | simulator pty + symlink | yes | yes | [`crate::LinarmError::Unsupported`] |
//!
//! Only Linux is tested and supported for real-time use; macOS and Windows are `cargo check`ed
//! (`scripts/cross-check.sh`) so the libraries build there, and degrade as the table says.

pub mod rt;
pub(crate) mod serial;

#[cfg(not(unix))]
use crate::error::LinarmError;

/// The error for a feature this platform does not have.
#[cfg(not(unix))]
pub(crate) fn unsupported(what: &'static str) -> LinarmError {
    LinarmError::Unsupported {
        what,
        os: std::env::consts::OS,
    }
}
