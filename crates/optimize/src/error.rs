//! Errors of the optimizer crate.

use thiserror::Error;

/// Everything that can go wrong in a design search.
#[derive(Debug, Error)]
pub enum OptimizeError {
    /// A value of the `[optimize]` section is invalid (bad input, exit 2).
    #[error("optimize.{key} = {value}: {allowed}")]
    Invalid {
        /// Key inside `[optimize]` (dotted, e.g. `variables."support.theta0_deg"`).
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The output folder holds a search of a different job or settings (refused, exit 3).
    #[error("{dir}: refusing to resume: the {what} differs (stored {stored}, now {current}); use a new --out folder")]
    Changed {
        /// The output folder.
        dir: String,
        /// What differs (`job hash`, `settings`, `problem`, `format version`).
        what: String,
        /// The stored value.
        stored: String,
        /// The current value.
        current: String,
    },
    /// Another process is running a search in the output folder (refused, exit 3).
    #[error("{dir}: another process runs a search in this folder ({holder}); wait for it, or use a new --out folder")]
    Busy {
        /// The output folder.
        dir: String,
        /// What the holder of `DIR/optimize.lock` wrote into it (`pid N`), or `pid unknown`.
        holder: String,
    },
    /// The checkpoint cannot be read.
    #[error("{path}: unreadable checkpoint: {reason}")]
    Checkpoint {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A table (Parquet file) could not be written or read.
    #[error(transparent)]
    Table(#[from] qzs_table::TableError),
    /// The job could not be turned into a model.
    #[error(transparent)]
    Job(#[from] qzs_job::JobError),
    /// The solver refused a model.
    #[error(transparent)]
    Solver(#[from] qzs_solver::SolverError),
}

impl OptimizeError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, source: std::io::Error) -> OptimizeError {
        OptimizeError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}
