//! Errors of the sweep crate.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong in a sweep.
#[derive(Debug, Error)]
pub enum SweepError {
    /// Bad input (exit code 2): a malformed shard, an invalid grid, not enough disk.
    #[error("{message}")]
    BadInput {
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A refused operation (exit code 3): a changed job, a locked shard, an incomplete folder.
    #[error("{message}")]
    Refused {
        /// Why it is refused.
        message: String,
    },
    /// Stopped by SIGINT/SIGTERM after the chunks in flight were committed.
    #[error("interrupted by a signal: {chunks_done} chunk(s) committed in this session; run the same command again to resume")]
    Interrupted {
        /// Chunks committed by this process before it stopped.
        chunks_done: u64,
    },
    /// A file system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A chunk or table could not be written or read.
    #[error("table {path}: {message}")]
    Table {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A folder file (manifest, summary) is malformed.
    #[error("{path}: malformed: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl SweepError {
    /// Builds an `Io` error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> SweepError {
        SweepError::Io {
            path: path.into(),
            source,
        }
    }
    /// Builds a `BadInput` error.
    pub fn bad_input(message: impl Into<String>) -> SweepError {
        SweepError::BadInput {
            message: message.into(),
        }
    }
    /// Builds a `Refused` error.
    pub fn refused(message: impl Into<String>) -> SweepError {
        SweepError::Refused {
            message: message.into(),
        }
    }
}
