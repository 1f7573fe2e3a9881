//! Time histories of one run (`simulate --out`).

use crate::chunk::{write_atomic, writer_props};
use crate::{meta_kv, Metadata, TableError};
use arrow_array::{ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use qzs_solver::History;
use std::path::Path;
use std::sync::Arc;

/// Columns of a history file, in order (all f64 SI: s, m, m/s², N).
pub const HISTORY_COLUMNS: [&str; 7] = [
    "t_s",
    "w_mid_m",
    "acc_mid_m_s2",
    "u_left_m",
    "u_right_m",
    "x_p_m",
    "load_n",
];

/// Writes a sampled time history atomically as Parquet (zstd), with `meta` and `table = history`.
pub fn write_history(path: &Path, history: &History, meta: &Metadata) -> Result<(), TableError> {
    let schema = Arc::new(Schema::new(
        HISTORY_COLUMNS
            .iter()
            .map(|c| Field::new(*c, DataType::Float64, false))
            .collect::<Vec<_>>(),
    ));
    let cols: Vec<ArrayRef> = [
        &history.t_s,
        &history.w_mid_m,
        &history.acc_mid_m_s2,
        &history.u_left_m,
        &history.u_right_m,
        &history.x_p_m,
        &history.load_n,
    ]
    .into_iter()
    .map(|v| Arc::new(Float64Array::from(v.clone())) as ArrayRef)
    .collect();
    let batch =
        RecordBatch::try_new(schema.clone(), cols).map_err(|e| TableError::arrow(path, e))?;
    let mut kv = meta_kv(meta, "history");
    kv.push(parquet::file::metadata::KeyValue::new(
        "row_count".to_string(),
        history.t_s.len().to_string(),
    ));
    write_atomic(path, schema, writer_props(kv, 1 << 20), |w| w.write(&batch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

    #[test]
    fn history_round_trips_with_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("h.parquet");
        let n = 5;
        let v = |k: f64| (0..n).map(|i| i as f64 * k).collect::<Vec<_>>();
        let h = History {
            t_s: v(0.1),
            w_mid_m: v(1e-3),
            acc_mid_m_s2: v(0.5),
            u_left_m: v(-1e-4),
            u_right_m: v(2e-4),
            x_p_m: v(1.5),
            load_n: v(700.0),
        };
        let meta = Metadata {
            job_text: "[bridge]\n".into(),
            job_hash: "abc".into(),
            engine_version: "0.1.0".into(),
            git_commit: "deadbeef".into(),
            extra: vec![("model_defaults".into(), "{}".into())],
        };
        write_history(&path, &h, &meta).unwrap();
        assert!(!crate::atomic::temp_path(&path).exists());
        let b =
            ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&path).unwrap()).unwrap();
        let kv = b
            .metadata()
            .file_metadata()
            .key_value_metadata()
            .unwrap()
            .clone();
        let get = |k: &str| kv.iter().find(|x| x.key == k).and_then(|x| x.value.clone());
        assert_eq!(get("table").as_deref(), Some("history"));
        assert_eq!(get("git_commit").as_deref(), Some("deadbeef"));
        assert_eq!(get("model_defaults").as_deref(), Some("{}"));
        assert_eq!(
            crate::read_frame(&path).unwrap().column_names(),
            HISTORY_COLUMNS
        );
        let batch = b.build().unwrap().next().unwrap().unwrap();
        let w = batch
            .column(1)
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap();
        assert_eq!(w.values().to_vec(), h.w_mid_m);
    }
}
