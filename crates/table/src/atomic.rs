//! Atomic file writes: the one implementation every crate of qzs uses (chunks and tables,
//! manifests, checkpoints, progress files, pages).
//!
//! The bytes go to a temporary file beside the target, `.NAME.tmp-PID` (the process id keeps
//! two processes writing the same file apart), which is fsynced and renamed over the target;
//! then the folder is fsynced, so that the rename survives a power cut. A reader sees the old
//! file or the new one, never a part of one; a write that fails removes its temporary file
//! and leaves the old file as it was. A process killed mid-write leaves the temporary file,
//! which [`is_temp_name`] recognizes, so that the folder's owner can remove it.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The temporary file that a write of `path` goes to: `.NAME.tmp-PID` in the same folder.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Whether a file name is a temporary file of an atomic write: this one's (`.NAME.tmp-PID`)
/// or those of earlier engine versions (`.NAME.tmp` of the table writer, `NAME.tmp` of the
/// optimizer). A name that merely contains `.tmp` (`notes.tmpl`, `a.tmp.csv`) is not one.
pub fn is_temp_name(name: &str) -> bool {
    name.ends_with(".tmp") || pid_digits(name).is_some()
}

/// The digits after `.tmp-` of a name `.NAME.tmp-DIGITS`.
fn pid_digits(name: &str) -> Option<&str> {
    let (head, pid) = name.rsplit_once(".tmp-")?;
    let digits =
        head.starts_with('.') && !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit());
    digits.then_some(pid)
}

/// The process id in a temporary file's name (`.NAME.tmp-PID`), if it has one: whoever
/// cleans up can leave alone the file of a writer that still runs.
fn temp_writer_pid(name: &str) -> Option<u32> {
    pid_digits(name)?.parse().ok()
}

/// Whether `name` is the temporary file of a write that another process on this machine is
/// still making (the pid in its name runs): whoever cleans up a folder that processes which
/// take no lock write into (`qzs report` writes its page so) leaves it alone.
pub fn temp_writer_runs(name: &str) -> bool {
    temp_writer_pid(name)
        .is_some_and(|pid| pid != std::process::id() && crate::lock::process_runs(pid))
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename, fsync of the folder).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temp_path(path);
    let res = File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.sync_all()))
        .and_then(|()| rename_into_place(&tmp, path));
    if res.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    res
}

/// Writes `bytes` to `path` by temporary file and rename, without fsync: for caches and
/// reports (chunk summaries, progress files), where a write lost in a power cut is harmless.
pub fn write_replace(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = temp_path(path);
    let res = fs::write(&tmp, bytes).and_then(|()| fs::rename(&tmp, path));
    if res.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    res
}

/// Renames the written and fsynced temporary file `tmp` over `path` and fsyncs the folder
/// (the last step of every atomic write; the Parquet writer calls it itself).
pub fn rename_into_place(tmp: &Path, path: &Path) -> io::Result<()> {
    fs::rename(tmp, path)?;
    sync_folder_of(path);
    Ok(())
}

/// Fsyncs the folder that holds `path` (best effort: it makes a rename into the folder
/// durable on POSIX file systems).
pub fn sync_folder_of(path: &Path) {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_write_replaces_the_file_whole_and_leaves_no_temporary_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "two");
        write_replace(&p, b"three").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "three");
        let names: Vec<String> = fs::read_dir(d.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.json"]);
        assert!(is_temp_name(
            &temp_path(&p).file_name().unwrap().to_string_lossy()
        ));
        assert!(!is_temp_name("a.json"));
        for old in [
            ".a.json.tmp",
            "a.json.tmp",
            ".reduce.tmp-12",
            ".reduce-spill.tmp",
        ] {
            assert!(is_temp_name(old), "{old}");
        }
        for real in ["notes.tmpl", "a.tmp.csv", "run.tmp-x", "a.tmp-12"] {
            assert!(!is_temp_name(real), "{real}");
            assert_eq!(temp_writer_pid(real), None, "{real}");
        }
        assert_eq!(temp_writer_pid(".reduce.tmp-12"), Some(12));
        assert_eq!(temp_writer_pid(".a.json.tmp"), None);
        let mine = temp_path(&p);
        let mine = mine.file_name().unwrap().to_string_lossy();
        assert_eq!(temp_writer_pid(&mine), Some(std::process::id()));
    }

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_atomic(&p, b"old").unwrap();
        // The temporary file cannot be created where a folder of its name stands.
        fs::create_dir(temp_path(&p)).unwrap();
        assert!(write_atomic(&p, b"new").is_err());
        assert_eq!(fs::read_to_string(&p).unwrap(), "old");
    }
}
