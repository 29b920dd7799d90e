//! The simulator's end of the "USB cable": a pty pair and a stable symlink to the slave.

use crate::error::{LinarmError, Result};
use crate::platform::serial::{self, NativePort};
use serialport::SerialPort;
use std::io::{ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// An open pty: the master (the simulator reads/writes it) and the simulator's own slave handle (kept
/// so the master never sees EIO when the host closes; the simulator therefore cannot see the host leave
/// and relies on its watchdog, like firmware).
pub(crate) struct Pty {
    master: NativePort,
    _slave: NativePort,
    slave_path: PathBuf,
}

fn pty_err(what: &str, e: impl std::fmt::Display) -> LinarmError {
    LinarmError::Pty {
        reason: format!("{what}: {e}"),
    }
}

impl Pty {
    pub fn open() -> Result<Self> {
        let (mut master, slave) = serial::pty_pair()?;
        master
            .set_timeout(Duration::ZERO)
            .map_err(|e| pty_err("timeout", e))?;
        let slave_path = slave
            .name()
            .map(PathBuf::from)
            .ok_or_else(|| pty_err("ptsname", "no name"))?;
        Ok(Self {
            master,
            _slave: slave,
            slave_path,
        })
    }

    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// Reads what the host wrote (non-blocking).
    pub fn read_into(&mut self, out: &mut Vec<u8>) -> Result<()> {
        let mut buf = [0u8; 256];
        let mut reads = 0usize;
        loop {
            match self.master.read(&mut buf) {
                Ok(0) => return Ok(()),
                Ok(n) => {
                    out.extend_from_slice(buf.get(..n).unwrap_or(&[]));
                    // Read on after a short read: the rest of what the host wrote may still be in the
                    // kernel's flip buffer, flushed only by a read that finds the line discipline
                    // empty (the next iteration, which then ends on WouldBlock/TimedOut).
                    reads += 1;
                    if reads >= 1024 {
                        return Ok(());
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    return Ok(())
                }
                Err(e) => return Err(pty_err("read", e)),
            }
        }
    }

    /// Writes as much of `bytes` as the pty takes now; returns how many.
    pub fn write_some(&mut self, bytes: &[u8]) -> Result<usize> {
        if bytes.is_empty() {
            return Ok(0);
        }
        match self.master.write(bytes) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(pty_err("write", e)),
        }
    }
}

/// Publishes a new symlink `link` → `target`; refuses if anything already exists at `link`
/// (the simulator never replaces or deletes a file it did not create).
pub(crate) fn create_symlink(link: &Path, target: &Path) -> Result<()> {
    if std::fs::symlink_metadata(link).is_ok() {
        return Err(LinarmError::PathExists {
            path: link.to_path_buf(),
        });
    }
    serial::symlink(target, link).map_err(|e| pty_err("symlink", e))
}

/// Re-points our symlink `link` at `target` atomically (symlink to a temporary name, then rename
/// over). Refuses if `link` is there but is not a symlink (never replaces a regular file).
pub(crate) fn point_symlink(link: &Path, target: &Path) -> Result<()> {
    if std::fs::symlink_metadata(link).is_ok_and(|m| !m.file_type().is_symlink()) {
        return Err(LinarmError::PathExists {
            path: link.to_path_buf(),
        });
    }
    let tmp = link.with_extension("tmp-relink");
    if std::fs::symlink_metadata(&tmp).is_ok_and(|m| m.file_type().is_symlink()) {
        let _ = std::fs::remove_file(&tmp);
    }
    serial::symlink(target, &tmp).map_err(|e| pty_err("symlink", e))?;
    std::fs::rename(&tmp, link).map_err(|e| pty_err("rename symlink", e))
}
