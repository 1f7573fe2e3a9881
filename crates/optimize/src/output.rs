//! The evaluation tables of a search folder (Parquet, written and read through
//! [`qzs_table`], which owns the on-disk formats and the atomic writes).

use crate::de::Record;
use crate::error::OptimizeError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array};
use std::path::Path;
use std::sync::Arc;

/// Version of the layout of `evaluations.parquet` (bumped on any change of its columns).
pub const EVALUATIONS_SCHEMA_VERSION: u32 = 3;

/// Column names of the evaluation table for these variable and derived names:
/// derived names equal to a variable's column are left out (same value).
pub fn derived_columns(
    variable_columns: &[String],
    derived_names: &[String],
) -> Vec<(usize, String)> {
    derived_names
        .iter()
        .enumerate()
        .filter(|(_, d)| !variable_columns.contains(d))
        .map(|(i, d)| (i, d.clone()))
        .collect()
}

/// Writes evaluation records: `generation`, `index`, one column per variable,
/// the derived columns, `objective`, `violation`, `feasible`, `status`.
pub fn write_records(
    path: &Path,
    variable_columns: &[String],
    derived_names: &[String],
    records: &[Record],
    metadata: &[(String, String)],
) -> Result<(), OptimizeError> {
    let mut cols: Vec<(String, ArrayRef, bool)> = vec![
        (
            "generation".into(),
            Arc::new(UInt32Array::from_iter_values(
                records.iter().map(|r| r.generation as u32),
            )),
            false,
        ),
        (
            "index".into(),
            Arc::new(UInt32Array::from_iter_values(
                records.iter().map(|r| r.index as u32),
            )),
            false,
        ),
    ];
    for (j, name) in variable_columns.iter().enumerate() {
        cols.push((
            name.clone(),
            Arc::new(Float64Array::from_iter_values(
                records.iter().map(|r| r.x[j]),
            )),
            false,
        ));
    }
    for (i, name) in derived_columns(variable_columns, derived_names) {
        let v = records
            .iter()
            .map(|r| r.eval.derived.get(i).copied().unwrap_or(f64::NAN));
        cols.push((name, Arc::new(Float64Array::from_iter_values(v)), false));
    }
    cols.push((
        "objective".into(),
        Arc::new(Float64Array::from_iter_values(
            records.iter().map(|r| r.eval.objective),
        )),
        false,
    ));
    cols.push((
        "violation".into(),
        Arc::new(Float64Array::from_iter_values(
            records.iter().map(|r| r.eval.violation),
        )),
        false,
    ));
    cols.push((
        "feasible".into(),
        Arc::new(BooleanArray::from(
            records.iter().map(|r| r.eval.feasible).collect::<Vec<_>>(),
        )),
        false,
    ));
    cols.push((
        "status".into(),
        Arc::new(StringArray::from_iter_values(
            records.iter().map(|r| r.eval.status.as_str()),
        )),
        false,
    ));
    Ok(qzs_table::write_columns(
        path,
        cols,
        &with_variables(metadata, variable_columns),
    )?)
}

/// `metadata` with the key `variables`: the variable columns by name (JSON), so that a
/// reader need not guess them from the column order (a variable may be `k_v_n_per_m`).
pub fn with_variables(
    metadata: &[(String, String)],
    variable_columns: &[String],
) -> Vec<(String, String)> {
    let mut m = metadata.to_vec();
    m.retain(|(k, _)| k != "variables");
    m.push((
        "variables".into(),
        serde_json::to_string(variable_columns).expect("strings serialize"),
    ));
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Evaluation;

    #[test]
    fn records_roundtrip_and_merge() {
        let dir = tempfile::tempdir().unwrap();
        let rec = |g: usize, i: usize| Record {
            generation: g,
            index: i,
            x: vec![g as f64, i as f64],
            eval: Evaluation {
                derived: vec![1.0, 2.0],
                ..Evaluation::feasible(0.5)
            },
        };
        let vars = vec!["a".to_string(), "b".to_string()];
        let derived = vec!["b".to_string(), "c".to_string()];
        assert_eq!(derived_columns(&vars, &derived), vec![(1, "c".to_string())]);
        let p1 = dir.path().join("g1.parquet");
        let p2 = dir.path().join("g2.parquet");
        write_records(&p1, &vars, &derived, &[rec(0, 0), rec(0, 1)], &[]).unwrap();
        write_records(&p2, &vars, &derived, &[rec(1, 0)], &[]).unwrap();
        assert!(!qzs_table::atomic::temp_path(&p1).exists());
        let out = dir.path().join("all.parquet");
        let meta = vec![("k".to_string(), "v".to_string())];
        assert_eq!(
            qzs_table::concat_frames(&out, &[p1, p2], Vec::new(), &meta).unwrap(),
            3
        );
        assert_eq!(qzs_table::row_count(&out).unwrap(), 3);
        let frame = qzs_table::read_frame(&out).unwrap();
        assert_eq!(
            frame.column_names(),
            [
                "generation",
                "index",
                "a",
                "b",
                "c",
                "objective",
                "violation",
                "feasible",
                "status"
            ]
        );
        assert_eq!(frame.meta("k"), Some("v"));
        std::fs::write(dir.path().join("bad.parquet"), b"PAR1xx").unwrap();
        assert!(qzs_table::row_count(&dir.path().join("bad.parquet")).is_err());
    }
}
