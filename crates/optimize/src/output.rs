//! Files of a search folder: atomic writes, the evaluation tables (Parquet,
//! zstd) and their merge.

use crate::de::Record;
use crate::error::OptimizeError;
use arrow_array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Version of the layout of `evaluations.parquet` (bumped on any change of its columns).
pub const EVALUATIONS_SCHEMA_VERSION: u32 = 1;

/// Suffix of temporary files (removed at start).
pub const TMP_SUFFIX: &str = ".tmp";

fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(TMP_SUFFIX);
    PathBuf::from(s)
}

/// Writes `path` atomically: to a temporary file, fsync, rename, fsync the folder.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&mut File) -> Result<(), OptimizeError>,
) -> Result<(), OptimizeError> {
    let tmp = tmp_path(path);
    let mut f = File::create(&tmp).map_err(|e| OptimizeError::io(&tmp, e))?;
    write(&mut f)?;
    f.sync_all().map_err(|e| OptimizeError::io(&tmp, e))?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(|e| OptimizeError::io(path, e))?;
    if let Some(dir) = path.parent() {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Writes text atomically.
pub fn atomic_write_text(path: &Path, text: &str) -> Result<(), OptimizeError> {
    atomic_write(path, |f| {
        f.write_all(text.as_bytes())
            .map_err(|e| OptimizeError::io(path, e))
    })
}

fn pq_err(path: &Path, e: impl std::fmt::Display) -> OptimizeError {
    OptimizeError::Parquet {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn props(metadata: &[(String, String)]) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_key_value_metadata(Some(
            metadata
                .iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ))
        .build()
}

/// Writes named columns as one Parquet file, atomically, with key-value metadata.
pub fn write_columns(
    path: &Path,
    columns: Vec<(String, ArrayRef, bool)>,
    metadata: &[(String, String)],
) -> Result<(), OptimizeError> {
    let fields: Vec<Field> = columns
        .iter()
        .map(|(n, a, nullable)| Field::new(n.clone(), a.data_type().clone(), *nullable))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns.into_iter().map(|c| c.1).collect())
        .map_err(|e| pq_err(path, e))?;
    atomic_write(path, |f| {
        let mut w =
            ArrowWriter::try_new(f, schema, Some(props(metadata))).map_err(|e| pq_err(path, e))?;
        w.write(&batch).map_err(|e| pq_err(path, e))?;
        w.close().map_err(|e| pq_err(path, e))?;
        Ok(())
    })
}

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
    write_columns(path, cols, metadata)
}

/// Reads every row group of the Parquet files `parts` (same schema) and writes them as one file.
pub fn merge(
    path: &Path,
    parts: &[PathBuf],
    metadata: &[(String, String)],
) -> Result<u64, OptimizeError> {
    let mut batches = Vec::new();
    let mut schema = None;
    for p in parts {
        let f = File::open(p).map_err(|e| OptimizeError::io(p, e))?;
        let reader = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| pq_err(p, e))?;
        let s = Arc::new(Schema::new(reader.schema().fields().clone()));
        for b in reader.build().map_err(|e| pq_err(p, e))? {
            let b = b.map_err(|e| pq_err(p, e))?;
            batches.push(
                RecordBatch::try_new(s.clone(), b.columns().to_vec()).map_err(|e| pq_err(p, e))?,
            );
        }
        schema.get_or_insert(s);
    }
    let schema = schema.unwrap_or_else(|| {
        Arc::new(Schema::new(vec![Field::new(
            "generation",
            DataType::UInt32,
            false,
        )]))
    });
    let mut rows = 0u64;
    atomic_write(path, |f| {
        let mut w = ArrowWriter::try_new(f, schema.clone(), Some(props(metadata)))
            .map_err(|e| pq_err(path, e))?;
        for b in &batches {
            if b.schema().fields() != schema.fields() {
                return Err(pq_err(path, "evaluation parts with different columns"));
            }
            rows += b.num_rows() as u64;
            w.write(b).map_err(|e| pq_err(path, e))?;
        }
        w.close().map_err(|e| pq_err(path, e))?;
        Ok(())
    })?;
    Ok(rows)
}

/// Number of rows of a Parquet file (from its footer); an error for a truncated or corrupt file.
pub fn row_count(path: &Path) -> Result<u64, OptimizeError> {
    let f = File::open(path).map_err(|e| OptimizeError::io(path, e))?;
    let r = ParquetRecordBatchReaderBuilder::try_new(f).map_err(|e| pq_err(path, e))?;
    Ok(r.metadata().file_metadata().num_rows() as u64)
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
        assert!(!tmp_path(&p1).exists());
        let out = dir.path().join("all.parquet");
        let meta = vec![("k".to_string(), "v".to_string())];
        assert_eq!(merge(&out, &[p1, p2], &meta).unwrap(), 3);
        assert_eq!(row_count(&out).unwrap(), 3);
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
        assert!(row_count(&dir.path().join("bad.parquet")).is_err());
    }
}
