//! File-system helpers: advisory locks, free space, signals (atomic writes are
//! [`qzs_table::atomic`]'s).

use crate::error::SweepError;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// An exclusive advisory lock (flock) held as long as the value lives; the OS
/// releases it when the process dies, so a lock file left by a killed process never blocks.
#[derive(Debug)]
pub struct FileLock {
    file: File,
    path: PathBuf,
}

/// The outcome of a non-blocking lock attempt.
#[derive(Debug)]
pub enum TryLock {
    /// The lock is ours.
    Acquired(FileLock),
    /// Someone else holds it; the text is what the holder wrote into the file (its pid).
    Busy(String),
}

fn open_lock(path: &Path) -> Result<File, SweepError> {
    if let Some(d) = path.parent() {
        fs::create_dir_all(d).map_err(|e| SweepError::io(d, e))?;
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| SweepError::io(path, e))
}

impl FileLock {
    /// Tries to take the lock without waiting; on success writes `pid <pid>` into the file.
    pub fn try_exclusive(path: &Path) -> Result<TryLock, SweepError> {
        let mut file = open_lock(path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Ok(TryLock::Busy(holder.trim().to_string()));
            }
            Err(fs::TryLockError::Error(e)) => return Err(SweepError::io(path, e)),
        }
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = writeln!(file, "pid {}", std::process::id());
        let _ = file.flush();
        Ok(TryLock::Acquired(FileLock {
            file,
            path: path.to_path_buf(),
        }))
    }

    /// Takes the lock, waiting for the holder to release it.
    pub fn exclusive(path: &Path) -> Result<FileLock, SweepError> {
        let file = open_lock(path)?;
        loop {
            match file.lock() {
                Ok(()) => break,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(SweepError::io(path, e)),
            }
        }
        Ok(FileLock {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Opens the lock file and tries to take it exclusively without waiting: returns the
    /// open lock and whether it is held exclusively (no other process holds it at all).
    /// Follow with [`share`](Self::share) to hold it shared.
    pub fn try_exclusive_or_open(path: &Path) -> Result<(FileLock, bool), SweepError> {
        let file = open_lock(path)?;
        let alone = match file.try_lock() {
            Ok(()) => true,
            Err(fs::TryLockError::WouldBlock) => false,
            Err(fs::TryLockError::Error(e)) => return Err(SweepError::io(path, e)),
        };
        let lock = FileLock {
            file,
            path: path.to_path_buf(),
        };
        Ok((lock, alone))
    }

    /// Holds the lock shared (from exclusive, or from none), waiting for an exclusive holder.
    pub fn share(&self) -> Result<(), SweepError> {
        self.file
            .lock_shared()
            .map_err(|e| SweepError::io(&self.path, e))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // Closing the file would release it too.
        let _ = self.file.unlock();
    }
}

/// Free bytes available to this user on the file system holding `path` (statvfs).
pub fn free_bytes(path: &Path) -> Result<u64, SweepError> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = CString::new(path.as_os_str().as_bytes()).map_err(|_| {
        SweepError::bad_input(format!("{}: path contains a NUL byte", path.display()))
    })?;
    // SAFETY: statvfs writes into a zeroed struct we own; c is NUL-terminated.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    if rc != 0 {
        return Err(SweepError::io(path, std::io::Error::last_os_error()));
    }
    Ok((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

/// Whether a process with this pid exists (kill(pid, 0)).
pub fn pid_alive(pid: u32) -> bool {
    if pid == 0 || pid > i32::MAX as u32 {
        return false;
    }
    // SAFETY: signal 0 only checks for existence.
    let rc = unsafe { libc::kill(pid as libc::pid_t, 0) };
    rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_sig: libc::c_int) {
    if STOP.swap(true, Ordering::SeqCst) {
        // Second signal: stop now.
        // SAFETY: _exit is async-signal-safe.
        unsafe { libc::_exit(130) };
    }
}

/// Installs SIGINT/SIGTERM handlers that ask the sweep to stop after the chunks in flight
/// (a second signal exits at once with code 130).
pub fn install_stop_handlers() {
    // SAFETY: installing a handler that only touches an atomic (async-signal-safe).
    unsafe {
        let h = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        libc::signal(libc::SIGINT, h);
        libc::signal(libc::SIGTERM, h);
    }
}

/// Whether a stop was requested (by a signal or [`request_stop`]).
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Asks the sweep to stop after the chunks in flight (as SIGINT does).
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Peak resident memory of this process (VmHWM), bytes, if known.
pub fn peak_rss_bytes() -> Option<u64> {
    let s = fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Seconds since the Unix epoch.
pub fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locks_free_space_and_processes() {
        let d = tempfile::tempdir().unwrap();
        let lp = d.path().join("locks/x.lock");
        let held = match FileLock::try_exclusive(&lp).unwrap() {
            TryLock::Acquired(l) => l,
            TryLock::Busy(_) => panic!("fresh lock busy"),
        };
        // flock locks belong to the open file description: a second open conflicts.
        match FileLock::try_exclusive(&lp).unwrap() {
            TryLock::Busy(holder) => assert_eq!(holder, format!("pid {}", std::process::id())),
            TryLock::Acquired(_) => panic!("lock taken twice"),
        }
        drop(held);
        assert!(matches!(
            FileLock::try_exclusive(&lp).unwrap(),
            TryLock::Acquired(_)
        ));
        assert!(free_bytes(d.path()).unwrap() > 0);
        assert!(pid_alive(std::process::id()));
        assert!(peak_rss_bytes().unwrap() > 0);
    }
}
