//! The error type of the crate.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that can go wrong reading or writing a qzs table.
#[derive(Debug, Error)]
pub enum TableError {
    /// An operating-system I/O error on `path`.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The Parquet library rejected `path` (unreadable footer, bad page, ...).
    #[error("{path}: parquet: {source}")]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: parquet::errors::ParquetError,
    },
    /// Arrow rejected a batch built for or read from `path`.
    #[error("{path}: arrow: {source}")]
    Arrow {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: arrow_schema::ArrowError,
    },
    /// A key-value metadata entry is missing or has an unexpected value.
    #[error("{path}: metadata key `{key}`: expected {expected}, found {found}")]
    Metadata {
        /// The file.
        path: PathBuf,
        /// The metadata key.
        key: String,
        /// What was expected.
        expected: String,
        /// What was found (`<missing>` when absent).
        found: String,
    },
    /// The columns of the file do not match the layout of the job.
    #[error("{path}: column {index} should be `{expected}`, found `{found}`")]
    Schema {
        /// The file.
        path: PathBuf,
        /// Column position, counting from 0.
        index: usize,
        /// Expected column name and type.
        expected: String,
        /// Found column name and type (`<missing>` when absent).
        found: String,
    },
    /// The file holds another number of rows than its metadata records.
    #[error("{path}: {found} rows, expected {expected}")]
    RowCount {
        /// The file.
        path: PathBuf,
        /// Rows recorded in the metadata.
        expected: u64,
        /// Rows found.
        found: u64,
    },
    /// The content checksum does not match the one recorded at write time.
    #[error("{path}: checksum {found}, expected {expected}")]
    Checksum {
        /// The file.
        path: PathBuf,
        /// Recorded checksum (hex).
        expected: String,
        /// Checksum of the content read (hex).
        found: String,
    },
    /// A value in the file is impossible for the layout (bad id, unknown status, null where none may be, ...).
    #[error("{path}: row {row}, column `{column}`: {message}")]
    BadValue {
        /// The file.
        path: PathBuf,
        /// Row in the file, counting from 0.
        row: u64,
        /// Column name.
        column: String,
        /// What is wrong.
        message: String,
    },
    /// Designs or runs are not in increasing id order where they must be.
    #[error("{path}: id {id} follows id {previous}: ids must increase")]
    OutOfOrder {
        /// The file being read or written.
        path: PathBuf,
        /// The offending id.
        id: u64,
        /// The id before it.
        previous: u64,
    },
    /// A design to be written has no runs (it would leave no row).
    #[error("design {design_id} has no runs")]
    EmptyDesign {
        /// The design id.
        design_id: u64,
    },
}

impl TableError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> TableError {
        TableError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn parquet(
        path: &std::path::Path,
        source: parquet::errors::ParquetError,
    ) -> TableError {
        TableError::Parquet {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn arrow(path: &std::path::Path, source: arrow_schema::ArrowError) -> TableError {
        TableError::Arrow {
            path: path.to_path_buf(),
            source,
        }
    }
}
