//! The on-disk contract of qzs: the Parquet schema of chunk files and of the
//! `runs.parquet` / `designs.parquet` tables, their key-value metadata, and the
//! streaming reducer from chunks to tables (docs/guarantees.md, "Outputs").
//!
//! The schema is documented for analysts in `docs/output-schema.md`; any change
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
#![forbid(unsafe_code)]

pub mod atomic;
mod chunk;
mod error;
mod frame;
mod history;
mod layout;
pub mod lock;
pub mod pareto;
mod reduce;
mod rows;

pub use chunk::{chunk_is_valid, chunk_metadata, read_chunk, write_chunk};
pub use error::TableError;
pub use frame::{
    concat_frames, mark_pareto, read_frame, row_count, write_columns, write_frame, Frame,
    PARETO_COLUMN,
};
pub use history::write_history;
pub use layout::{Layout, RESPONSES, WORST};
pub use reduce::{reduce, ReduceSummary};

use parquet::file::metadata::KeyValue;

/// Version of the table schema (columns, types, metadata keys); bumped on any change.
/// 3: error control's columns (`steps_per_period`, `est_rel_err`, `tolerance_met`) and
/// the status `tolerance_not_met`; 4: the crowd check's `crowd_*` columns and the optional
/// `pareto` column of `designs.parquet` (`[reduce] pareto`).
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
    /// Its crowd check (docs/model.md §4b), when the job has one.
    pub crowd: Option<CrowdRow>,
}

/// The design-level results of the crowd check as stored (the `crowd_*` columns of
/// `designs.parquet`; NaN where not computed).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CrowdRow {
    /// Traffic class (`"TC1"` … `"TC5"`), or `None` when given by a density.
    pub traffic_class: Option<String>,
    /// Density d, pedestrians/m².
    pub density_p_per_m2: f64,
    /// What the crowd's weight does to the supports, and whether the check ran (`ok`,
    /// `stiffened`, `softened`, `unstable`, `no_equilibrium`, `stroke_exceeded`, `diverged`).
    pub design_status: String,
    /// The largest peak |w_tt| over the loaded modes, m/s².
    pub max_acc_m_s2: f64,
    /// The governing mode, counting from 1.
    pub mode: Option<u32>,
    /// Its frequency on the loaded deck, Hz.
    pub f_hz: f64,
    /// Where its peak occurs, m.
    pub at_x_m: f64,
    /// Comfort class of the peak (`"CL1"` … `"CL4"`), `None` unless the check ran to the end.
    pub comfort_class: Option<String>,
    /// k_lin of each support under the crowd (left, right), N/m.
    pub k_lin_n_per_m: [f64; 2],
    /// z_s of each support under the crowd (left, right), m.
    pub z_s_m: [f64; 2],
}

impl CrowdRow {
    /// The stored row of a crowd check.
    pub fn of(r: &qzs_solver::crowd::CrowdResult) -> CrowdRow {
        CrowdRow {
            traffic_class: r.traffic_class.map(|c| c.name().to_string()),
            density_p_per_m2: r.density_p_per_m2,
            design_status: r.status.name().to_string(),
            max_acc_m_s2: r.max_acc_m_s2,
            mode: r.mode.map(|m| m as u32),
            f_hz: r.f_hz,
            at_x_m: r.at_x_m,
            comfort_class: r.comfort_class().map(str::to_string),
            k_lin_n_per_m: [r.statics.left.k_lin_n_per_m, r.statics.right.k_lin_n_per_m],
            z_s_m: [r.statics.left.z_s_m, r.statics.right.z_s_m],
        }
    }

    /// The row as chunk text (JSON with every number as the string of its shortest
    /// round-tripping decimal, so that it reads back bit for bit, NaN and ±inf included:
    /// serde_json's own float parsing may be off by an ulp).
    pub(crate) fn to_text(&self) -> String {
        let n = |x: f64| serde_json::json!(format!("{x}"));
        serde_json::json!({
            "traffic_class": self.traffic_class,
            "density_p_per_m2": n(self.density_p_per_m2),
            "design_status": self.design_status,
            "max_acc_m_s2": n(self.max_acc_m_s2),
            "mode": self.mode,
            "f_hz": n(self.f_hz),
            "at_x_m": n(self.at_x_m),
            "comfort_class": self.comfort_class,
            "k_lin_n_per_m": [n(self.k_lin_n_per_m[0]), n(self.k_lin_n_per_m[1])],
            "z_s_m": [n(self.z_s_m[0]), n(self.z_s_m[1])],
        })
        .to_string()
    }

    /// Parses [`CrowdRow::to_text`].
    pub(crate) fn from_text(s: &str) -> Option<CrowdRow> {
        let v: serde_json::Value = serde_json::from_str(s).ok()?;
        let n = |v: &serde_json::Value| -> Option<f64> {
            match v {
                serde_json::Value::Number(x) => x.as_f64(),
                serde_json::Value::String(t) => t.parse().ok(),
                _ => None,
            }
        };
        let text = |v: &serde_json::Value| v.as_str().map(str::to_string);
        Some(CrowdRow {
            traffic_class: text(&v["traffic_class"]),
            density_p_per_m2: n(&v["density_p_per_m2"])?,
            design_status: text(&v["design_status"])?,
            max_acc_m_s2: n(&v["max_acc_m_s2"])?,
            mode: v["mode"].as_u64().map(|m| m as u32),
            f_hz: n(&v["f_hz"])?,
            at_x_m: n(&v["at_x_m"])?,
            comfort_class: text(&v["comfort_class"]),
            k_lin_n_per_m: [n(&v["k_lin_n_per_m"][0])?, n(&v["k_lin_n_per_m"][1])?],
            z_s_m: [n(&v["z_s_m"][0])?, n(&v["z_s_m"][1])?],
        })
    }
}

#[cfg(test)]
pub(crate) mod test_data;
#[cfg(test)]
mod tests;
