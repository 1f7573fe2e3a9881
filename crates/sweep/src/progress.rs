//! Progress: a bar on a terminal, a plain line every few seconds otherwise,
//! and `DIR/progress-shard-I-of-N.json` rewritten atomically (one file per
//! shard, so several processes never write the same file).

use crate::error::SweepError;
use crate::fsutil::{now_unix_s, write_replace};
use crate::shard::Shard;
use serde::{Deserialize, Serialize};
use std::io::IsTerminal;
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
        write_replace(&progress_path(&self.dir, self.shard), text.as_bytes())
    }
}

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Display {
    /// A bar if stderr is a terminal, else plain lines.
    Auto,
    /// Plain lines every `line_interval` (also on a terminal).
    Lines,
    /// Nothing on stderr (the progress file is still kept current).
    Quiet,
}

/// Reports progress from a background thread until [`Reporter::finish`].
pub struct Reporter {
    fixed: Arc<Fixed>,
    counters: Arc<Counters>,
    done: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    bar: Option<indicatif::ProgressBar>,
    last_error: Arc<Mutex<Option<SweepError>>>,
}

impl Reporter {
    /// Starts reporting for a shard with the given totals and what was committed before.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        dir: &Path,
        shard: Shard,
        chunks_total: u64,
        chunks_before: u64,
        runs_total: u64,
        runs_before: u64,
        display: Display,
        line_interval: Duration,
    ) -> Result<Reporter, SweepError> {
        let fixed = Arc::new(Fixed {
            dir: dir.to_path_buf(),
            shard,
            chunks_total,
            chunks_before,
            runs_total,
            runs_before,
            started: Instant::now(),
            started_unix_s: now_unix_s(),
        });
        let counters = Arc::new(Counters {
            runs: AtomicU64::new(0),
            chunks: AtomicU64::new(0),
        });
        fixed.write(&counters, "running")?;
        let bar = if display == Display::Auto && std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(runs_total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {pos}/{len} runs ({percent}%) {msg} ETA {eta}",
                )
                .expect("valid template"),
            );
            b.set_position(runs_before);
            Some(b)
        } else {
            None
        };
        let done = Arc::new(AtomicBool::new(false));
        let last_error = Arc::new(Mutex::new(None));
        let thread = {
            let (fixed, counters, done, bar, last_error) = (
                fixed.clone(),
                counters.clone(),
                done.clone(),
                bar.clone(),
                last_error.clone(),
            );
            let lines = display == Display::Lines || (display == Display::Auto && bar.is_none());
            std::thread::spawn(move || {
                let file_interval = Duration::from_secs(2).min(line_interval);
                let (mut last_file, mut last_line) = (Instant::now(), Instant::now());
                while !done.load(Ordering::SeqCst) {
                    std::thread::sleep(Duration::from_millis(100));
                    let p = fixed.snapshot(&counters, "running");
                    if let Some(b) = &bar {
                        b.set_position(p.runs_done);
                        b.set_message(format!("{:.0} runs/s", p.runs_per_s));
                    }
                    if lines && last_line.elapsed() >= line_interval {
                        last_line = Instant::now();
                        eprintln!("{}", progress_line(&p));
                    }
                    if last_file.elapsed() >= file_interval {
                        last_file = Instant::now();
                        if let Err(e) = fixed.write(&counters, "running") {
                            *last_error.lock().expect("not poisoned") = Some(e);
                        }
                    }
                }
            })
        };
        Ok(Reporter {
            fixed,
            counters,
            done,
            thread: Some(thread),
            bar,
            last_error,
        })
    }

    /// The counters the workers increment.
    pub fn counters(&self) -> Arc<Counters> {
        self.counters.clone()
    }

    /// Stops the reporter and writes the final state (`finished`, `interrupted`, `failed`).
    pub fn finish(mut self, state: &str) -> Result<ProgressFile, SweepError> {
        self.done.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        self.fixed.write(&self.counters, state)?;
        if let Some(e) = self.last_error.lock().expect("not poisoned").take() {
            eprintln!("warning: progress file: {e}");
        }
        Ok(self.fixed.snapshot(&self.counters, state))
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
        let r = Reporter::start(
            d.path(),
            Shard::ALL,
            10,
            2,
            1_200_000,
            0,
            Display::Quiet,
            Duration::from_secs(5),
        )
        .unwrap();
        r.counters().runs.store(12_000, Ordering::SeqCst);
        r.counters().chunks.store(3, Ordering::SeqCst);
        let p = r.finish("interrupted").unwrap();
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
    }
}
