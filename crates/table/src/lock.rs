//! Advisory file locks: the one lock every crate of qzs uses (a sweep folder's shard, run
//! and folder locks, an optimizer folder's lock).
//!
//! The lock is the operating system's (`flock`, through std's [`File::lock`]): it belongs to
//! the open file, is released when the value is dropped, and is released by the system
//! when the process dies, so a lock file left behind by a killed process never blocks.
//! The holder writes `pid N` into the file, so that a refused second process can say who
//! holds it.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Seek, Write};
use std::path::Path;

/// A lock on a file, held (exclusively or shared) as long as the value lives.
#[derive(Debug)]
pub struct FileLock {
    file: File,
}

/// The outcome of a lock attempt that does not wait.
#[derive(Debug)]
pub enum TryLock {
    /// The lock is ours.
    Acquired(FileLock),
    /// Someone else holds it; the text is what the holder wrote into the file (`pid N`).
    Busy(String),
}

fn open_lock(path: &Path) -> io::Result<File> {
    if let Some(d) = path.parent() {
        fs::create_dir_all(d)?;
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
}

impl FileLock {
    /// Tries to take the lock exclusively without waiting; on success writes `pid <pid>`
    /// into the file. Creates the file (and its folder) when missing.
    pub fn try_exclusive(path: &Path) -> io::Result<TryLock> {
        let mut file = open_lock(path)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Ok(TryLock::Busy(holder.trim().to_string()));
            }
            Err(fs::TryLockError::Error(e)) => return Err(e),
        }
        // The pid is for messages only: failing to write it does not lose the lock.
        let _ = file.set_len(0);
        let _ = file.rewind();
        let _ = writeln!(file, "pid {}", std::process::id());
        let _ = file.flush();
        Ok(TryLock::Acquired(FileLock { file }))
    }

    /// Takes the lock exclusively, waiting for its holder to release it.
    pub fn exclusive(path: &Path) -> io::Result<FileLock> {
        let file = open_lock(path)?;
        loop {
            match file.lock() {
                Ok(()) => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            }
        }
        Ok(FileLock { file })
    }

    /// Opens the lock file and tries to take it exclusively without waiting: returns the
    /// open lock and whether it is held exclusively (no other process holds it at all).
    /// Follow with [`share`](Self::share) to hold it shared.
    pub fn try_exclusive_or_open(path: &Path) -> io::Result<(FileLock, bool)> {
        let file = open_lock(path)?;
        let alone = match file.try_lock() {
            Ok(()) => true,
            Err(fs::TryLockError::WouldBlock) => false,
            Err(fs::TryLockError::Error(e)) => return Err(e),
        };
        Ok((FileLock { file }, alone))
    }

    /// Takes the lock shared, waiting for an exclusive holder. Creates the file (and its
    /// folder) when missing.
    pub fn shared(path: &Path) -> io::Result<FileLock> {
        let lock = FileLock {
            file: open_lock(path)?,
        };
        lock.share()?;
        Ok(lock)
    }

    /// Whether another process holds the lock (shared or exclusive), found by taking it
    /// exclusively for an instant without waiting. A missing file is not held.
    pub fn is_held(path: &Path) -> io::Result<bool> {
        let file = match OpenOptions::new().read(true).write(true).open(path) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(e),
        };
        match file.try_lock() {
            Ok(()) => {
                let _ = file.unlock();
                Ok(false)
            }
            Err(fs::TryLockError::WouldBlock) => Ok(true),
            Err(fs::TryLockError::Error(e)) => Err(e),
        }
    }

    /// Holds the lock shared (from exclusive, or from none), waiting for an exclusive holder.
    pub fn share(&self) -> io::Result<()> {
        self.file.lock_shared()
    }
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // Closing the file would release it too.
        let _ = self.file.unlock();
    }
}

/// This machine's host name (`uname -n`), recorded beside a pid: a pid only means
/// something on the host that wrote it.
pub fn host_name() -> String {
    rustix::system::uname()
        .nodename()
        .to_string_lossy()
        .into_owned()
}

/// Whether a process with this pid runs on this machine (`kill(pid, 0)`: it exists, whether
/// or not we may signal it).
pub fn process_runs(pid: u32) -> bool {
    let Some(pid) = i32::try_from(pid)
        .ok()
        .and_then(rustix::process::Pid::from_raw)
    else {
        return false;
    };
    match rustix::process::test_kill_process(pid) {
        Ok(()) => true,
        Err(e) => e == rustix::io::Errno::PERM,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lock_is_held_once_names_its_holder_and_is_free_again_when_dropped() {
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
        let (other, alone) = FileLock::try_exclusive_or_open(&lp).unwrap();
        assert!(!alone, "an exclusive holder leaves no one alone");
        drop(other);
        drop(held);
        assert!(matches!(
            FileLock::try_exclusive(&lp).unwrap(),
            TryLock::Acquired(_)
        ));
    }

    #[test]
    fn this_process_and_init_run_and_no_pid_beyond_pid_max_does() {
        assert!(process_runs(std::process::id()));
        assert!(process_runs(1));
        assert!(!process_runs(0));
        assert!(!process_runs(4_194_999));
        assert!(!process_runs(u32::MAX));
    }

    #[test]
    fn shared_holders_keep_an_exclusive_one_out() {
        let d = tempfile::tempdir().unwrap();
        let lp = d.path().join("running.lock");
        let (a, alone) = FileLock::try_exclusive_or_open(&lp).unwrap();
        assert!(alone);
        a.share().unwrap();
        let (b, alone) = FileLock::try_exclusive_or_open(&lp).unwrap();
        assert!(!alone, "a shared holder is another process's sweep");
        b.share().unwrap();
        assert!(matches!(
            FileLock::try_exclusive(&lp).unwrap(),
            TryLock::Busy(_)
        ));
        drop((a, b));
        assert!(matches!(
            FileLock::try_exclusive(&lp).unwrap(),
            TryLock::Acquired(_)
        ));
    }
}
