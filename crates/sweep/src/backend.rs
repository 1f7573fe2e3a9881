//! What the scheduler needs from the physics and the tables: compute one
//! chunk and commit it, check a committed chunk, reduce. [`QzsBackend`](crate::QzsBackend) is
//! the real one; tests use cheap fakes.

use crate::error::SweepError;
use crate::manifest::AxisInfo;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Runs by status of one committed chunk (`DIR/chunks/chunk-NNNNNN.summary.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ChunkSummary {
    /// Chunk index.
    pub chunk: u64,
    /// Number of runs in the chunk.
    pub runs: u64,
    /// Runs by status name (`ok`, `unstable`, ..., `diverged`).
    pub by_status: BTreeMap<String, u64>,
    /// Runs that failed in a way `--retry-failed` re-runs (diverged or panicked).
    pub failed: u64,
}

impl ChunkSummary {
    /// Adds one run of status `name`; `failed` marks a retryable failure.
    pub fn add(&mut self, name: &str, failed: bool) {
        self.runs += 1;
        *self.by_status.entry(name.to_string()).or_insert(0) += 1;
        if failed {
            self.failed += 1;
        }
    }
}

/// The per-chunk work of a sweep and the job identity behind it.
pub trait Backend: Sync {
    /// The canonical job text.
    fn job_text(&self) -> String;
    /// The job's canonical hash.
    fn job_hash(&self) -> String;
    /// Schema version of the chunk files.
    fn schema_version(&self) -> u32;
    /// Grid axes in declared order.
    fn axes(&self) -> Vec<AxisInfo>;
    /// Number of designs.
    fn design_count(&self) -> u64;
    /// Runs per design (number of f_p values).
    fn fp_count(&self) -> u64;
    /// Checks the whole grid before anything is computed or written (bad input otherwise).
    fn validate(&self) -> Result<(), SweepError>;
    /// Single-thread throughput measured on design `design_id`, runs/s (None if unknown).
    fn calibrate_runs_per_s(&self, design_id: u64) -> Option<f64>;
    /// Estimated bytes on disk per run (chunk file; the final tables take about as much again).
    fn bytes_per_run(&self) -> f64;
    /// Estimated fixed bytes on disk per chunk file (footer, metadata, its summary file).
    fn bytes_per_chunk(&self) -> f64 {
        0.0
    }
    /// Computes designs `designs` as chunk `chunk` and commits it atomically at `path`.
    /// Must be deterministic: the content depends on the job and the chunk only.
    fn compute_chunk(
        &self,
        chunk: u64,
        designs: Range<u64>,
        path: &Path,
    ) -> Result<ChunkSummary, SweepError>;
    /// Whether the committed file at `path` is a complete chunk whose content matches its
    /// checksum (called for every committed chunk of a resumed shard, on the worker pool).
    fn chunk_is_valid(&self, path: &Path, designs: Range<u64>) -> bool;
    /// The job hash recorded in the committed chunk at `path` (None when the backend
    /// records none, or the file has none): a chunk of another job than the folder's is
    /// recomputed on resume and refused by reduce.
    fn chunk_job_hash(&self, _path: &Path) -> Option<String> {
        None
    }
    /// Runs by status of a committed chunk, read from the file itself.
    fn summarize_chunk(&self, chunk: u64, path: &Path) -> Result<ChunkSummary, SweepError>;
    /// Writes the final tables from `chunks` (ordered by ids) into `out_dir`; returns a one-line summary.
    fn reduce(
        &self,
        chunks: &[PathBuf],
        out_dir: &Path,
        partial: bool,
    ) -> Result<String, SweepError>;
}
