//! `qzs status DIR`: completion, runs by status, throughput, ETA and shards,
//! from the folder alone (manifest, chunk names, per-chunk summaries, progress
//! files). Cheap on a 20k-chunk folder and safe while sweeps are running.

use crate::backend::ChunkSummary;
use crate::engine::{chunk_index_of_name, TablesOnDisk};
use crate::error::SweepError;
use crate::fsutil::now_unix_s;
use crate::manifest::Manifest;
use crate::progress::{format_duration, ProgressFile};
use crate::shard::Shard;
use qzs_table::lock::process_runs;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::Path;

/// Progress older than this (seconds) is not counted as running.
const STALE_S: f64 = 60.0;

/// One shard in a status report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShardStatus {
    /// Shard, e.g. `2/3`.
    pub shard: String,
    /// Chunks of this shard.
    pub chunks_total: u64,
    /// Chunks of this shard committed.
    pub chunks_done: u64,
    /// `running`, `finished`, `interrupted`, `failed`, `stopped` (a process that died) or
    /// `not_started` (a shard of a split seen in the folder that has no progress file: it
    /// never ran, e.g. cancelled while pending, or was refused before computing).
    pub state: String,
    /// Process id of the last process on this shard (0 for one that never started).
    pub pid: u32,
    /// The host it ran on (empty if unknown).
    pub host: String,
    /// Its throughput, runs/s.
    pub runs_per_s: f64,
    /// Seconds since its progress file was written.
    pub updated_s_ago: f64,
}

/// The status of a sweep folder.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FolderStatus {
    /// The folder.
    pub dir: String,
    /// Job hash.
    pub job_hash: String,
    /// Engine version that made the folder.
    pub engine_version: String,
    /// Number of chunks.
    pub chunks_total: u64,
    /// Chunks committed.
    pub chunks_done: u64,
    /// Number of designs.
    pub designs_total: u64,
    /// Number of runs.
    pub runs_total: u64,
    /// Runs committed.
    pub runs_done: u64,
    /// Committed runs by status (`unsummarized` for chunks committed without a summary yet).
    pub runs_by_status: BTreeMap<String, u64>,
    /// Committed runs that failed (diverged or panicked; what `--retry-failed` re-runs).
    pub runs_failed: u64,
    /// Fraction of runs committed, 0..1.
    pub fraction_done: f64,
    /// Sum of the throughput of running shards, runs/s.
    pub runs_per_s: f64,
    /// Estimated seconds to completion at that throughput (null when nothing runs).
    pub eta_s: Option<f64>,
    /// Whether any sweep process is running now.
    pub running: bool,
    /// Every chunk is committed.
    pub complete: bool,
    /// The final tables are written and current.
    pub reduced: bool,
    /// The final tables on disk: `current`, `stale` (a complete reduce whose chunks have
    /// changed since; the sweep that changed them writes them again), `partial` (written
    /// by `reduce --partial`) or `none`.
    pub tables: String,
    /// Chunks a partial reduce read (null unless `tables` is `partial`).
    pub tables_partial_chunks: Option<u64>,
    /// Shards seen in progress files.
    pub shards: Vec<ShardStatus>,
}

/// All progress files of a folder (unreadable ones skipped).
pub fn read_progress_files(dir: &Path) -> Vec<ProgressFile> {
    let mut out = vec![];
    if let Ok(rd) = fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with("progress-") && name.ends_with(".json") {
                if let Ok(t) = fs::read_to_string(e.path()) {
                    if let Ok(p) = serde_json::from_str::<ProgressFile>(&t) {
                        out.push(p);
                    }
                }
            }
        }
    }
    out.sort_by_key(|p| (p.shard_total, p.shard_index));
    out
}

/// Reads the status of a sweep folder.
pub fn folder_status(dir: &Path) -> Result<FolderStatus, SweepError> {
    let m = Manifest::require(dir)?;
    let plan = m.plan();
    let chunks_dir = dir.join("chunks");
    let (mut committed, mut summarized) = (BTreeSet::new(), BTreeSet::new());
    if let Ok(rd) = fs::read_dir(&chunks_dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') || qzs_table::atomic::is_temp_name(&name) {
                continue;
            }
            if let Some(c) = chunk_index_of_name(&name) {
                if c >= plan.chunk_count {
                    continue;
                }
                if name.ends_with(".parquet") {
                    committed.insert(c);
                } else if name.ends_with(".summary.json") {
                    summarized.insert(c);
                }
            }
        }
    }
    let mut by_status: BTreeMap<String, u64> = BTreeMap::new();
    let (mut runs_done, mut failed) = (0u64, 0u64);
    for &c in &committed {
        let runs = plan.runs_in(c);
        runs_done += runs;
        let summary = if summarized.contains(&c) {
            fs::read_to_string(chunks_dir.join(format!("chunk-{c:06}.summary.json")))
                .ok()
                .and_then(|t| serde_json::from_str::<ChunkSummary>(&t).ok())
        } else {
            None
        };
        match summary {
            Some(s) => {
                for (k, v) in s.by_status {
                    *by_status.entry(k).or_insert(0) += v;
                }
                failed += s.failed;
            }
            None => *by_status.entry("unsummarized".into()).or_insert(0) += runs,
        }
    }
    let now = now_unix_s();
    let mut shards = vec![];
    let mut rate = 0.0;
    let this_host = qzs_table::lock::host_name();
    let progress = read_progress_files(dir);
    for p in &progress {
        let ago = (now - p.updated_unix_s).max(0.0);
        let mut state = p.state.clone();
        // The pid is only checked on the host that wrote it (`qzs status` on a login node
        // watches shards on compute nodes); elsewhere a stale file says it died.
        let local = p.host.is_empty() || p.host == this_host;
        if state == "running" && ((local && !process_runs(p.pid)) || ago > STALE_S) {
            state = "stopped".into();
        }
        if state == "running" {
            rate += p.runs_per_s;
        }
        let total = p.shard_total.max(1);
        let s = Shard {
            index: p.shard_index.clamp(1, total),
            total,
        };
        shards.push((
            (s.total, s.index),
            ShardStatus {
                shard: s.to_string(),
                chunks_total: s.chunks(plan.chunk_count).count() as u64,
                chunks_done: committed.iter().filter(|&&c| s.owns(c)).count() as u64,
                state,
                pid: p.pid,
                host: p.host.clone(),
                runs_per_s: p.runs_per_s,
                updated_s_ago: ago,
            },
        ));
    }
    // The shards of each split seen that never wrote a progress file but own missing
    // chunks: the ones to resubmit are listed too.
    for total in crate::engine::shard_totals_seen(dir) {
        for index in 1..=total {
            let s = Shard { index, total };
            let seen = progress
                .iter()
                .any(|p| (p.shard_index, p.shard_total) == (index, total));
            let chunks_total = s.chunks(plan.chunk_count).count() as u64;
            let chunks_done = committed.iter().filter(|&&c| s.owns(c)).count() as u64;
            if !seen && chunks_done < chunks_total {
                shards.push((
                    (total, index),
                    ShardStatus {
                        shard: s.to_string(),
                        chunks_total,
                        chunks_done,
                        state: "not_started".into(),
                        pid: 0,
                        host: String::new(),
                        runs_per_s: 0.0,
                        updated_s_ago: 0.0,
                    },
                ));
            }
        }
    }
    // By split, then shard index (stable: a shard's own order of progress files kept).
    shards.sort_by_key(|(key, _)| *key);
    let shards: Vec<ShardStatus> = shards.into_iter().map(|(_, s)| s).collect();
    let running = shards.iter().any(|s| s.state == "running");
    let left = plan.run_count().saturating_sub(runs_done);
    let complete = committed.len() as u64 == plan.chunk_count;
    let reduced = complete && crate::engine::reduce_is_current(dir, &m.job_hash, plan.chunk_count);
    let on_disk = crate::engine::tables_on_disk(dir);
    let tables = match on_disk {
        _ if reduced => "current",
        TablesOnDisk::Complete => "stale",
        TablesOnDisk::Partial(_) => "partial",
        TablesOnDisk::None => "none",
    };
    let tables_partial_chunks = match on_disk {
        TablesOnDisk::Partial(n) if !reduced => Some(n),
        _ => None,
    };
    Ok(FolderStatus {
        dir: dir.display().to_string(),
        job_hash: m.job_hash,
        engine_version: m.engine_version,
        chunks_total: plan.chunk_count,
        chunks_done: committed.len() as u64,
        designs_total: plan.design_count,
        runs_total: plan.run_count(),
        runs_done,
        runs_by_status: by_status,
        runs_failed: failed,
        fraction_done: if plan.run_count() > 0 {
            runs_done as f64 / plan.run_count() as f64
        } else {
            1.0
        },
        runs_per_s: rate,
        eta_s: crate::progress::eta_s(left, rate),
        running,
        complete,
        reduced,
        tables: tables.to_string(),
        tables_partial_chunks,
        shards,
    })
}

impl FolderStatus {
    /// A human-readable report.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "{}: chunks {}/{} ({:.1}%), runs {}/{}\n",
            self.dir,
            self.chunks_done,
            self.chunks_total,
            100.0 * self.fraction_done,
            self.runs_done,
            self.runs_total
        );
        let st: Vec<String> = self
            .runs_by_status
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        s += &format!(
            "runs by status: {}\n",
            if st.is_empty() {
                "none yet".into()
            } else {
                st.join(", ")
            }
        );
        s += &format!(
            "failed (diverged or panicked, --retry-failed re-runs them): {}\n",
            self.runs_failed
        );
        if self.running {
            s += &format!(
                "running: {:.0} runs/s, ETA {}\n",
                self.runs_per_s,
                self.eta_s
                    .map(format_duration)
                    .unwrap_or_else(|| "?".into())
            );
        } else {
            s += "no sweep running\n";
        }
        for sh in &self.shards {
            if sh.state == "not_started" {
                s += &format!(
                    "shard {}: chunks {}/{} not started (no process has run it: submit it again)\n",
                    sh.shard, sh.chunks_done, sh.chunks_total
                );
                continue;
            }
            let host = if sh.host.is_empty() {
                String::new()
            } else {
                format!(" on {}", sh.host)
            };
            s += &format!(
                "shard {}: chunks {}/{} {} (pid {}{host}, {:.0} runs/s, updated {} ago)\n",
                sh.shard,
                sh.chunks_done,
                sh.chunks_total,
                sh.state,
                sh.pid,
                sh.runs_per_s,
                format_duration(sh.updated_s_ago)
            );
        }
        s += &match (self.tables.as_str(), self.tables_partial_chunks) {
            ("current", _) => "final tables: runs.parquet, designs.parquet (current)\n".to_string(),
            ("partial", Some(n)) => format!(
                "final tables: partial, from {n} of {} chunks (`qzs reduce --partial`); {}\n",
                self.chunks_total,
                if self.complete {
                    "run `qzs reduce DIR` for the complete ones"
                } else {
                    "the sweep writes the complete ones when every chunk is in"
                }
            ),
            _ if self.complete => "final tables: not current (run `qzs reduce DIR`)\n".to_string(),
            _ => "final tables: not yet (incomplete)\n".to_string(),
        };
        s
    }
}
