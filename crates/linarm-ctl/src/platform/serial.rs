//! The serial port and the simulator's pseudo-terminal, per platform.
//!
//! * Unix: `serialport`'s `TTYPort`; paths are resolved through symlinks (`/dev/serial/by-id/…`);
//!   waiting for input is `poll(2)`; the simulator opens a pty pair and publishes a symlink to its
//!   slave.
//! * Windows: `COMPort`; a port name (`COM3`) is used as given (there are no symlinks to follow, and
//!   `canonicalize` would turn it into a `\\?\` path `serialport` cannot open); waiting for input
//!   polls `bytes_to_read` every millisecond; the simulator's pty link is
//!   [`crate::LinarmError::Unsupported`].

use std::io;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The platform's serial port type.
#[cfg(unix)]
pub(crate) type NativePort = serialport::TTYPort;
/// The platform's serial port type.
#[cfg(windows)]
pub(crate) type NativePort = serialport::COMPort;

/// The device path to open for `path`: symlinks resolved (Unix), or the name as given (Windows).
pub(crate) fn resolve_port_path(path: &Path) -> io::Result<PathBuf> {
    #[cfg(unix)]
    return std::fs::canonicalize(path);
    #[cfg(not(unix))]
    return Ok(path.to_path_buf());
}

/// Blocks until `port` has bytes to read (or a hang-up / error the next read will report) or
/// `timeout` passes. Returns whether the next read will not block.
#[cfg(unix)]
pub(crate) fn wait_readable(port: &NativePort, timeout: Duration) -> bool {
    use std::os::fd::AsRawFd;
    let mut fds = libc::pollfd {
        fd: port.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
    // SAFETY: one valid pollfd for the duration of the call.
    let r = unsafe { libc::poll(&mut fds, 1, ms) };
    r > 0
}

/// Blocks until `port` has bytes to read (or an error the next read will report) or `timeout`
/// passes, checking every millisecond. Returns whether the next read will not block.
#[cfg(windows)]
pub(crate) fn wait_readable(port: &NativePort, timeout: Duration) -> bool {
    use serialport::SerialPort;
    let start = std::time::Instant::now();
    loop {
        match port.bytes_to_read() {
            Ok(0) => {}
            // Bytes, or an error (a vanished device): either way the next read returns at once.
            Ok(_) | Err(_) => return true,
        }
        if start.elapsed() >= timeout {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A pseudo-terminal pair (master, slave).
#[cfg(unix)]
pub(crate) fn pty_pair() -> crate::Result<(NativePort, NativePort)> {
    serialport::TTYPort::pair().map_err(|e| crate::LinarmError::Pty {
        reason: format!("openpty: {e}"),
    })
}

/// Pseudo-terminals are Unix-only: [`crate::LinarmError::Unsupported`].
#[cfg(not(unix))]
pub(crate) fn pty_pair() -> crate::Result<(NativePort, NativePort)> {
    Err(super::unsupported(
        "pseudo-terminal simulator links are available on Unix only",
    ))
}

/// Creates the symlink `link` → `target`.
#[cfg(unix)]
pub(crate) fn symlink(target: &Path, link: &Path) -> io::Result<()> {
    std::os::unix::fs::symlink(target, link)
}

/// Symlinks to a pty are Unix-only (and [`pty_pair`] has already refused).
#[cfg(not(unix))]
pub(crate) fn symlink(_target: &Path, _link: &Path) -> io::Result<()> {
    Err(io::Error::new(
        io::ErrorKind::Unsupported,
        "pseudo-terminal simulator links are available on Unix only",
    ))
}
