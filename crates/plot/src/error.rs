//! Errors of the plot crate.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong while reading inputs or drawing a figure.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlotError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        message: String,
    },
    /// A file is not a readable Parquet file.
    #[error("{path}: not a readable Parquet file: {message}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// What the reader said.
        message: String,
    },
    /// A column the figure needs is not in the file.
    #[error("{path}: no column `{column}` (columns: {available})")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The missing column.
        column: String,
        /// The columns the file has, comma separated.
        available: String,
    },
    /// A column exists but has the wrong type for its use.
    #[error("{path}: column `{column}` is {found}, expected {expected}")]
    ColumnType {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// Its type.
        found: String,
        /// The type needed.
        expected: String,
    },
    /// A requested design id has no rows in the file.
    #[error("{path}: no rows for design {design_id} (design ids present: {available})")]
    UnknownDesign {
        /// The file.
        path: PathBuf,
        /// The requested id.
        design_id: u64,
        /// A summary of the ids that are present.
        available: String,
    },
    /// The output file's extension is neither `.svg` nor `.png`.
    #[error("{path}: unknown output format; use a file name ending in .svg or .png")]
    UnknownExtension {
        /// The requested output.
        path: PathBuf,
    },
    /// An argument is out of its allowed range or inconsistent.
    #[error("{name} = {value}: {allowed}")]
    InvalidArgument {
        /// The argument (e.g. `--width`, `--fix`).
        name: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// There is nothing to draw.
    #[error("nothing to plot: {what}")]
    NoData {
        /// What is empty.
        what: String,
    },
    /// The solver refused a model (for `frequencies`).
    #[error(transparent)]
    Solver(#[from] qzs_solver::SolverError),
    /// The drawing backend failed.
    #[error("drawing failed: {message}")]
    Draw {
        /// What the backend said.
        message: String,
    },
}

impl PlotError {
    /// True when the error is the user's input (exit code 2), false for
    /// failures of the machine (writing the file, the drawing backend).
    pub fn is_bad_input(&self) -> bool {
        match self {
            PlotError::Draw { .. } => false,
            PlotError::Solver(e) => matches!(e, qzs_solver::SolverError::InvalidInput { .. }),
            _ => true,
        }
    }

    pub(crate) fn draw(e: impl std::fmt::Display) -> PlotError {
        PlotError::Draw {
            message: e.to_string(),
        }
    }
}
