//! The on-disk contract of qzs: the Parquet schema of chunk files and of the
//! `runs.parquet` / `designs.parquet` tables, their key-value metadata, and the
//! streaming reducer from chunks to tables (ENGINE.md "Outputs").
//!
//! The schema is documented for analysts in `README.md` ("Output tables"); any change
//! of it bumps [`SCHEMA_VERSION`].
//!
//! ```
//! use qzs_job::{Axis, AxisValue, Grid};
//! use qzs_table::Layout;
//! let grid = Grid { axes: vec![
//!     Axis { key: "support.theta0_deg".into(), values: vec![AxisValue::Number(30.0)] },
//!     Axis { key: "pedestrian.fp_hz".into(), values: vec![AxisValue::Number(2.0)] },
//! ] };
//! let layout = Layout::new(&grid);
//! assert_eq!(layout.axis_columns(), [("support.theta0_deg", "theta0_deg")]);
//! assert!(layout.runs_schema().field_with_name("fp_hz").is_ok());
//! ```
#![deny(missing_docs)]

mod chunk;
mod error;
mod frame;
mod history;
mod layout;
pub mod pareto;
mod reduce;
mod rows;

pub use chunk::{chunk_is_valid, read_chunk, temp_path, write_chunk};
pub use error::TableError;
pub use frame::{concat_frames, mark_pareto, read_frame, write_frame, Frame, PARETO_COLUMN};
pub use history::write_history;
pub use layout::{Layout, RESPONSES, WORST};
pub use reduce::{reduce, ReduceSummary};

use parquet::file::metadata::KeyValue;

/// Version of the table schema (columns, types, metadata keys); bumped on any change.
/// 4: the optional `pareto` column of `designs.parquet` (`[reduce] pareto`).
pub const SCHEMA_VERSION: u32 = 4;

/// Key-value metadata written into every file (chunks, runs, designs, history).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Metadata {
    /// The canonical job text (TOML).
    pub job_text: String,
    /// SHA-256 hex of the canonical job text.
    pub job_hash: String,
    /// Engine version (crate version of qzs).
    pub engine_version: String,
    /// Git commit the engine was built from (`unknown` if not known).
    pub git_commit: String,
    /// Further keys, written after the fixed ones in this order (model defaults in force, ...).
    pub extra: Vec<(String, String)>,
}

/// The key-value pairs of `meta` for a file of kind `table` (`chunk`, `runs`, `designs`, `history`).
pub(crate) fn meta_kv(meta: &Metadata, table: &str) -> Vec<KeyValue> {
    let mut kv = vec![
        KeyValue::new("job_text".to_string(), meta.job_text.clone()),
        KeyValue::new("job_hash".to_string(), meta.job_hash.clone()),
        KeyValue::new("engine_version".to_string(), meta.engine_version.clone()),
        KeyValue::new("git_commit".to_string(), meta.git_commit.clone()),
        KeyValue::new("schema_version".to_string(), SCHEMA_VERSION.to_string()),
        KeyValue::new("table".to_string(), table.to_string()),
    ];
    kv.extend(
        meta.extra
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone())),
    );
    kv
}

/// One run of a design as stored: its id, pacing frequency and result.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// Run id (mixed-radix index over all axes in declared order, counting from 0).
    pub run_id: u64,
    /// Pacing frequency f_p, Hz.
    pub fp_hz: f64,
    /// What the solver returned.
    pub result: qzs_solver::RunResult,
}

/// One design as stored: id, axis values, static results and all its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignOutput {
    /// Design id (mixed-radix index over the non-f_p axes in declared order, counting from 0).
    pub design_id: u64,
    /// Values of the design axes, in declared order.
    pub axis_values: Vec<qzs_job::AxisValue>,
    /// Static results of the design.
    pub statics: qzs_solver::Statics,
    /// Its runs (one per f_p); stored in run-id order.
    pub runs: Vec<RunOutput>,
}

#[cfg(test)]
pub(crate) mod test_data;
#[cfg(test)]
mod tests;
