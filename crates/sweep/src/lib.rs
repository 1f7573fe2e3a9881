//! The qzs sweep scheduler: chunks of designs, worker pool, checkpoints,
//! resume, shards, locks and progress (docs/guarantees.md "Identity and sharding",
//! "Checkpoint and resume", "Progress and status"). It prints nothing: messages and
//! progress go to the [`Observer`] of [`SweepOptions`].
//!
//! The scheduler is generic over a [`Backend`], which computes and stores one
//! chunk; [`QzsBackend`] is the real one (solver + Parquet tables). The output
//! folder layout:
//!
//! ```text
//! DIR/manifest.json                 format version, job hash and text, engine, grid, chunking
//! DIR/job.toml                      the canonical job text
//! DIR/chunks/chunk-000000.parquet   one committed file per chunk (temp + fsync + rename)
//! DIR/chunks/chunk-000000.summary.json   runs by status of that chunk (for `status`)
//! DIR/locks/shard-I-of-N.lock       flock of the process working on shard I/N (pid inside)
//! DIR/locks/dir.lock                flock for the manifest, the removal of temporary files and reduce
//! DIR/progress-shard-I-of-N.json    progress of shard I/N, rewritten every few seconds
//! DIR/runs.parquet, DIR/designs.parquet, DIR/reduce.json   final tables once complete
//! ```
#![deny(missing_docs)]

pub mod backend;
pub mod engine;
#[cfg(test)]
mod engine_tests;
pub mod error;
pub mod fsutil;
pub mod manifest;
pub mod plan;
pub mod progress;
pub mod qzs;
pub mod shard;
pub mod status;

pub use backend::{Backend, ChunkSummary};
pub use engine::{reduce_dir, run_sweep, SweepOptions, SweepOutcome};
pub use error::SweepError;
pub use manifest::Manifest;
pub use plan::ChunkPlan;
pub use progress::{Level, Observer, ProgressFile, Silent};
pub use qzs::QzsBackend;
pub use shard::Shard;
pub use status::{folder_status, FolderStatus};

/// The engine version written into manifests and tables.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit of this build, or "unknown".
pub const GIT_COMMIT: &str = env!("QZS_GIT_COMMIT");

/// Default target number of runs per chunk (chunks hold whole designs).
pub const DEFAULT_CHUNK_RUNS: u64 = 256;
