//! Progress and messages: `DIR/progress-shard-I-of-N.json` rewritten atomically (one file
//! per shard, so several processes never write the same file), and an [`Observer`] that the
//! sweep hands its messages and progress snapshots to. The library prints nothing itself:
//! the command line turns what the observer gets into a bar, plain lines or silence.

use crate::error::SweepError;
use crate::fsutil::now_unix_s;
use crate::shard::Shard;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The content of a progress file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProgressFile {
    /// Shard, e.g. `2/8`.
    pub shard: String,
    /// Shard index (1-based).
    pub shard_index: u64,
    /// Shard count.
    pub shard_total: u64,
    /// Process id of the sweep.
    pub pid: u32,
    /// The host the sweep runs on (its pid is only checked there). Empty in files of
    /// engines before 0.6.
    #[serde(default)]
    pub host: String,
    /// `running`, `finished`, `interrupted` or `failed`.
    pub state: String,
    /// When this session started, seconds since the Unix epoch.
    pub started_unix_s: f64,
    /// When this file was written, seconds since the Unix epoch.
    pub updated_unix_s: f64,
    /// Chunks of this shard.
    pub chunks_total: u64,
    /// Chunks of this shard committed (before and during this session).
    pub chunks_done: u64,
    /// Runs of this shard.
    pub runs_total: u64,
    /// Runs of this shard committed.
    pub runs_done: u64,
    /// Runs committed by this session.
    pub runs_done_session: u64,
    /// Throughput of this session, runs/s.
    pub runs_per_s: f64,
    /// Estimated seconds to finish this shard (null when unknown).
    pub eta_s: Option<f64>,
}

/// The progress file of a shard.
pub fn progress_path(dir: &Path, shard: Shard) -> PathBuf {
    dir.join(format!("progress-{}.json", shard.tag()))
}

/// Formats seconds as `1h02m03s`, `5m52s` or `7s`.
pub fn format_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let t = s.round().max(0.0) as u64;
    let (h, m, sec) = (t / 3600, (t % 3600) / 60, t % 60);
    if h > 0 {
        format!("{h}h{m:02}m{sec:02}s")
    } else if m > 0 {
        format!("{m}m{sec:02}s")
    } else {
        format!("{sec}s")
    }
}

/// Counters shared between the workers and the reporter.
#[derive(Debug)]
pub struct Counters {
    /// Runs committed by this session.
    pub runs: AtomicU64,
    /// Chunks committed by this session.
    pub chunks: AtomicU64,
}

struct Fixed {
    dir: PathBuf,
    shard: Shard,
    chunks_total: u64,
    chunks_before: u64,
    runs_total: u64,
    runs_before: u64,
    started: Instant,
    started_unix_s: f64,
    host: String,
}

/// Seconds until `left` runs are done at `rate` runs per second: 0 when none are left,
/// `None` when nothing has been measured yet.
pub(crate) fn eta_s(left: u64, rate: f64) -> Option<f64> {
    if left == 0 {
        Some(0.0)
    } else if rate > 0.0 {
        Some(left as f64 / rate)
    } else {
        None
    }
}

impl Fixed {
    fn snapshot(&self, c: &Counters, state: &str) -> ProgressFile {
        let runs_s = c.runs.load(Ordering::SeqCst);
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = if elapsed > 0.0 {
            runs_s as f64 / elapsed
        } else {
            0.0
        };
        let done = self.runs_before + runs_s;
        let left = self.runs_total.saturating_sub(done);
        ProgressFile {
            shard: self.shard.to_string(),
            shard_index: self.shard.index,
            shard_total: self.shard.total,
            pid: std::process::id(),
            host: self.host.clone(),
            state: state.to_string(),
            started_unix_s: self.started_unix_s,
            updated_unix_s: now_unix_s(),
            chunks_total: self.chunks_total,
            chunks_done: self.chunks_before + c.chunks.load(Ordering::SeqCst),
            runs_total: self.runs_total,
            runs_done: done,
            runs_done_session: runs_s,
            runs_per_s: rate,
            eta_s: eta_s(left, rate),
        }
    }

    fn write(&self, c: &Counters, state: &str) -> Result<(), SweepError> {
        let p = self.snapshot(c, state);
        let text = serde_json::to_string_pretty(&p).expect("progress serializes");
        let path = progress_path(&self.dir, self.shard);
        qzs_table::atomic::write_replace(&path, text.as_bytes())
            .map_err(|e| SweepError::io(&path, e))
    }
}

/// How much a message matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// What the sweep is doing: its plan and estimate, the final tables.
    Info,
    /// Something the user should know even when progress is silenced: files removed,
    /// chunks recomputed, a progress file that could not be written.
    Warning,
}

/// Receives what a running sweep tells its user. Every method has a default that does
/// nothing, so an observer implements only what it shows.
pub trait Observer: Send + Sync {
    /// A message (one line, no trailing newline).
    fn message(&self, _level: Level, _text: &str) {}
    /// Whether messages of `level` are shown. The sweep skips work done only for a message
    /// that nobody reads: the time estimate runs a whole design first, which for a sweep of
    /// a few designs is a large part of its time.
    fn shows(&self, _level: Level) -> bool {
        true
    }
    /// The shard's progress: about every 100 ms while chunks are computed, and once with the
    /// final state (`finished`, `interrupted` or `failed`) when they stop.
    fn progress(&self, _p: &ProgressFile) {}
    /// Chunk `chunk` was computed and its file committed (called from a worker thread).
    fn chunk_computed(&self, _chunk: u64) {}
}

/// An observer that shows nothing (the progress file is still kept current).
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {
    fn shows(&self, _level: Level) -> bool {
        false
    }
}

/// Reports progress from a background thread until [`Reporter::finish`].
pub struct Reporter {
    fixed: Arc<Fixed>,
    counters: Arc<Counters>,
    done: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    observer: Arc<dyn Observer>,
    last_error: Arc<Mutex<Option<SweepError>>>,
}

impl Reporter {
    /// Starts reporting for a shard with the given totals and what was committed before:
    /// the progress file every 2 s, snapshots to `observer` every 100 ms.
    pub fn start(
        dir: &Path,
        shard: Shard,
        chunks: (u64, u64),
        runs: (u64, u64),
        observer: Arc<dyn Observer>,
    ) -> Reporter {
        let ((chunks_total, chunks_before), (runs_total, runs_before)) = (chunks, runs);
        let fixed = Arc::new(Fixed {
            dir: dir.to_path_buf(),
            shard,
            chunks_total,
            chunks_before,
            runs_total,
            runs_before,
            started: Instant::now(),
            started_unix_s: now_unix_s(),
            host: qzs_table::lock::host_name(),
        });
        let counters = Arc::new(Counters {
            runs: AtomicU64::new(0),
            chunks: AtomicU64::new(0),
        });
        // A progress file that cannot be written is a warning, not a failed sweep: the
        // chunks are what matters (docs/guarantees.md).
        if let Err(e) = fixed.write(&counters, "running") {
            observer.message(Level::Warning, &format!("warning: progress file: {e}"));
        }
        let done = Arc::new(AtomicBool::new(false));
        let last_error = Arc::new(Mutex::new(None));
        let thread = {
            let (fixed, counters, done, observer, last_error) = (
                fixed.clone(),
                counters.clone(),
                done.clone(),
                observer.clone(),
                last_error.clone(),
            );
            std::thread::spawn(move || {
                let file_interval = Duration::from_secs(2);
                let mut last_file = Instant::now();
                while !done.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(100));
                    observer.progress(&fixed.snapshot(&counters, "running"));
                    if last_file.elapsed() >= file_interval {
                        last_file = Instant::now();
                        if let Err(e) = fixed.write(&counters, "running") {
                            *last_error.lock().expect("not poisoned") = Some(e);
                        }
                    }
                }
            })
        };
        Reporter {
            fixed,
            counters,
            done,
            thread: Some(thread),
            observer,
            last_error,
        }
    }

    /// The counters the workers increment.
    pub fn counters(&self) -> Arc<Counters> {
        self.counters.clone()
    }

    /// Stops the reporter and writes the final state (`finished`, `interrupted`, `failed`).
    /// A file that cannot be written is a warning to the observer.
    pub fn finish(mut self, state: &str) -> ProgressFile {
        self.done.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let last_error = self.last_error.lock().expect("not poisoned").take();
        if let Some(e) = self.fixed.write(&self.counters, state).err().or(last_error) {
            self.observer
                .message(Level::Warning, &format!("warning: progress file: {e}"));
        }
        let last = self.fixed.snapshot(&self.counters, state);
        self.observer.progress(&last);
        last
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.done.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The plain progress line, e.g. `runs 12000/1200000 (1.0%) 3400 runs/s ETA 5m52s`.
pub fn progress_line(p: &ProgressFile) -> String {
    let pct = if p.runs_total > 0 {
        100.0 * p.runs_done as f64 / p.runs_total as f64
    } else {
        100.0
    };
    let shard = if p.shard_total > 1 {
        format!("shard {} ", p.shard)
    } else {
        String::new()
    };
    format!(
        "{shard}runs {}/{} ({pct:.1}%) {:.0} runs/s ETA {}",
        p.runs_done,
        p.runs_total,
        p.runs_per_s,
        p.eta_s.map(format_duration).unwrap_or_else(|| "?".into())
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_and_lines() {
        assert_eq!(format_duration(352.0), "5m52s");
        assert_eq!(format_duration(7.2), "7s");
        assert_eq!(format_duration(3723.0), "1h02m03s");
        let d = tempfile::tempdir().unwrap();
        /// Keeps the states of the snapshots it is given.
        #[derive(Default)]
        struct Recorder(Mutex<Vec<String>>);
        impl Observer for Recorder {
            fn progress(&self, p: &ProgressFile) {
                self.0.lock().unwrap().push(p.state.clone());
            }
        }
        let seen = Arc::new(Recorder::default());
        let r = Reporter::start(d.path(), Shard::ALL, (10, 2), (1_200_000, 0), seen.clone());
        r.counters().runs.store(12_000, Ordering::SeqCst);
        r.counters().chunks.store(3, Ordering::SeqCst);
        let p = r.finish("interrupted");
        assert_eq!(
            (p.chunks_done, p.runs_done, p.state.as_str()),
            (5, 12_000, "interrupted")
        );
        let line = progress_line(&p);
        assert!(line.starts_with("runs 12000/1200000 (1.0%) "), "{line}");
        let stored: ProgressFile = serde_json::from_str(
            &std::fs::read_to_string(progress_path(d.path(), Shard::ALL)).unwrap(),
        )
        .unwrap();
        assert_eq!(stored.chunks_done, 5);
        // The observer's last snapshot is the final state, and it comes once.
        let states = seen.0.lock().unwrap();
        assert_eq!(states.last().map(String::as_str), Some("interrupted"));
        assert_eq!(states.iter().filter(|s| *s != "running").count(), 1);
    }
}
