//! What `linarm` does differently per operating system (the rest of the binary never tests
//! `cfg(unix)` itself). The device side (serial port, pty simulator, real-time calls) is
//! `linarm_ctl`'s.
//!
//! * Private data (`linarm serve`): on Unix the process's umask is 077 and folders are created
//!   0700, and a folder open to other users is warned about. Elsewhere (Windows) new files and
//!   folders get the access list inherited from their parent, which is not checked: a note says so.
//! * Termination: on Unix SIGTERM stops `linarm serve` like Ctrl-C; elsewhere only Ctrl-C does.
//!   (SIGINT and SIGTERM for the device commands go through `signal-hook`, which has both on
//!   Windows too.)

use std::io;
use std::path::Path;

/// Makes every file and folder the process creates from now on private to its user (umask 077 on
/// Unix; nothing to do elsewhere, see [`private_dir_warning`]).
pub(crate) fn private_file_creation() {
    // SAFETY: umask only changes this process's file-creation mask.
    #[cfg(unix)]
    unsafe {
        libc::umask(0o077);
    }
}

/// Creates `dir` and its parents, mode 0700.
#[cfg(unix)]
pub(crate) fn create_private_dir(dir: &Path) -> io::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
}

/// Creates `dir` and its parents (with the access list inherited from the parent).
#[cfg(not(unix))]
pub(crate) fn create_private_dir(dir: &Path) -> io::Result<()> {
    std::fs::DirBuilder::new().recursive(true).create(dir)
}

/// A warning if the existing folder `dir` (with `meta`) may be readable by other users.
#[cfg(unix)]
pub(crate) fn private_dir_warning(dir: &Path, meta: &std::fs::Metadata) -> Option<String> {
    use std::os::unix::fs::PermissionsExt;
    let mode = meta.permissions().mode();
    (mode & 0o077 != 0).then(|| {
        format!(
            "warning: {} is readable by other users (mode {:o}); it holds health data: chmod 700 it",
            dir.display(),
            mode & 0o777
        )
    })
}

/// A note that the folder's access list is not checked on this platform.
#[cfg(not(unix))]
pub(crate) fn private_dir_warning(dir: &Path, _meta: &std::fs::Metadata) -> Option<String> {
    Some(format!(
        "note: who may read {} is not checked on {}; it holds health data: keep it in a folder \
         only you can open",
        dir.display(),
        std::env::consts::OS
    ))
}

/// Resolves when the system asks the process to terminate (SIGTERM on Unix); elsewhere never
/// (Ctrl-C is awaited separately).
pub(crate) async fn terminate_requested() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        if let Ok(mut s) = signal(SignalKind::terminate()) {
            s.recv().await;
            return;
        }
    }
    std::future::pending::<()>().await;
}
