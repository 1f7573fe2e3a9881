//! Small tables as named columns: written atomically with key-value metadata
//! (the optimizer's `pareto.parquet` and `history.parquet`, the NSGA-II
//! evaluation parts), read back whole (`qzs report`, tests), and the Pareto
//! flags added to `designs.parquet`.

use crate::chunk::{writer_props, AtomicWriter, READ_BATCH_ROWS};
use crate::pareto::non_dominated;
use crate::reduce::DESIGNS_ROW_GROUP_ROWS;
use crate::TableError;
use arrow_array::cast::AsArray;
use arrow_array::types::UInt8Type;
use arrow_array::{Array, ArrayRef, BooleanArray, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::arrow_reader::{ParquetRecordBatchReader, ParquetRecordBatchReaderBuilder};
use parquet::file::metadata::KeyValue;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Rows per row group of frame files.
const FRAME_ROW_GROUP_ROWS: usize = 65_536;

/// A whole Parquet file in memory: its schema, batches and key-value metadata.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The file.
    pub path: PathBuf,
    /// The columns.
    pub schema: SchemaRef,
    /// The rows, in file order.
    pub batches: Vec<RecordBatch>,
    /// The key-value metadata, in file order.
    pub metadata: Vec<(String, String)>,
}

impl Frame {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.batches.iter().map(|b| b.num_rows()).sum()
    }

    /// The column names, in order.
    pub fn column_names(&self) -> Vec<String> {
        self.schema
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect()
    }

    /// Whether the frame has column `name`.
    pub fn has(&self, name: &str) -> bool {
        self.schema.field_with_name(name).is_ok()
    }

    /// A metadata value.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn columns(&self, name: &str) -> Option<Vec<&ArrayRef>> {
        let i = self.schema.index_of(name).ok()?;
        Some(self.batches.iter().map(|b| b.column(i)).collect())
    }

    /// A numeric column as f64 (nulls as NaN; unsigned and signed integers converted), if present.
    pub fn f64(&self, name: &str) -> Option<Vec<f64>> {
        let mut out = Vec::with_capacity(self.rows());
        for a in self.columns(name)? {
            for i in 0..a.len() {
                let v = if a.is_null(i) {
                    f64::NAN
                } else {
                    match a.data_type() {
                        DataType::Float64 => {
                            a.as_primitive::<arrow_array::types::Float64Type>().value(i)
                        }
                        DataType::UInt32 => {
                            a.as_primitive::<arrow_array::types::UInt32Type>().value(i) as f64
                        }
                        DataType::UInt64 => {
                            a.as_primitive::<arrow_array::types::UInt64Type>().value(i) as f64
                        }
                        DataType::Int64 => {
                            a.as_primitive::<arrow_array::types::Int64Type>().value(i) as f64
                        }
                        _ => return None,
                    }
                };
                out.push(v);
            }
        }
        Some(out)
    }

    /// A boolean column (nulls as `None`), if present.
    pub fn bool(&self, name: &str) -> Option<Vec<Option<bool>>> {
        let mut out = Vec::with_capacity(self.rows());
        for a in self.columns(name)? {
            let b = a.as_any().downcast_ref::<BooleanArray>()?;
            out.extend((0..b.len()).map(|i| (!b.is_null(i)).then(|| b.value(i))));
        }
        Some(out)
    }

    /// A text column, plain or dictionary-encoded (nulls as `None`), if present.
    pub fn text(&self, name: &str) -> Option<Vec<Option<String>>> {
        let mut out = Vec::with_capacity(self.rows());
        for a in self.columns(name)? {
            match a.data_type() {
                DataType::Utf8 => {
                    let s = a.as_string::<i32>();
                    out.extend((0..s.len()).map(|i| (!s.is_null(i)).then(|| s.value(i).into())));
                }
                DataType::Dictionary(k, v) if **k == DataType::UInt8 && **v == DataType::Utf8 => {
                    let d = a.as_dictionary::<UInt8Type>();
                    let values = d.values().as_string::<i32>();
                    out.extend((0..d.len()).map(|i| {
                        (!d.is_null(i)).then(|| values.value(d.keys().value(i) as usize).into())
                    }));
                }
                _ => return None,
            }
        }
        Some(out)
    }
}

/// The key-value metadata of a file, without the Arrow writer's own schema entry.
fn file_kv(b: &ParquetRecordBatchReaderBuilder<File>) -> Vec<(String, String)> {
    b.metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .filter(|k| k.key != "ARROW:schema")
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default()
}

fn kv(metadata: &[(String, String)]) -> Vec<KeyValue> {
    metadata
        .iter()
        .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
        .collect()
}

/// Writes named columns (equal lengths; every column nullable) as one zstd Parquet file,
/// atomically (temporary name, fsync, rename), with the key-value metadata in order.
pub fn write_frame(
    path: &Path,
    columns: Vec<(String, ArrayRef)>,
    metadata: &[(String, String)],
) -> Result<(), TableError> {
    let columns = columns.into_iter().map(|(n, a)| (n, a, true)).collect();
    write_columns(path, columns, metadata)
}

/// [`write_frame`] with each column's nullability given: (name, values, nullable).
///
/// A float that was not computed is null, never NaN (docs/output-schema.md,
/// Conventions): every double column is written nullable, its NaN values as nulls
/// (±inf are kept), so that the tables of every crate keep the convention and files of
/// one kind always have the same schema.
pub fn write_columns(
    path: &Path,
    columns: Vec<(String, ArrayRef, bool)>,
    metadata: &[(String, String)],
) -> Result<(), TableError> {
    let columns: Vec<(String, ArrayRef, bool)> = columns
        .into_iter()
        .map(
            |(n, a, nullable)| match a.as_any().downcast_ref::<Float64Array>() {
                Some(f) => {
                    let v: Float64Array = f.iter().map(|x| x.filter(|x| !x.is_nan())).collect();
                    (n, Arc::new(v) as ArrayRef, true)
                }
                None => (n, a, nullable),
            },
        )
        .collect();
    let fields: Vec<Field> = columns
        .iter()
        .map(|(n, a, nullable)| Field::new(n.clone(), a.data_type().clone(), *nullable))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns.into_iter().map(|c| c.1).collect())
        .map_err(|e| TableError::arrow(path, e))?;
    let mut w = AtomicWriter::create(
        path,
        schema,
        writer_props(kv(metadata), FRAME_ROW_GROUP_ROWS),
    )?;
    let done = w.write(&batch).and_then(|_| w.finish());
    match done {
        Ok(()) => w.rename(),
        Err(e) => {
            w.abandon();
            Err(e)
        }
    }
}

/// The number of rows of a Parquet file, from its footer: an error for a missing, truncated
/// or corrupt file (a cheap check that a committed file is whole).
pub fn row_count(path: &Path) -> Result<u64, TableError> {
    let file = File::open(path).map_err(|e| TableError::io(path, e))?;
    let reader =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| TableError::parquet(path, e))?;
    Ok(reader.metadata().file_metadata().num_rows() as u64)
}

/// Reads a whole Parquet file.
pub fn read_frame(path: &Path) -> Result<Frame, TableError> {
    let (schema, metadata, reader) = open_batches(path)?;
    let mut batches = Vec::new();
    for batch in reader {
        batches.push(batch.map_err(|e| TableError::arrow(path, e))?);
    }
    Ok(Frame {
        path: path.to_path_buf(),
        schema,
        batches,
        metadata,
    })
}

/// Concatenates frame files with the same columns into one file (atomically), appending the
/// extra columns `extra` (each as long as all parts together) and the metadata `metadata`.
pub fn concat_frames(
    path: &Path,
    parts: &[PathBuf],
    extra: Vec<(String, ArrayRef)>,
    metadata: &[(String, String)],
) -> Result<u64, TableError> {
    let frames = parts
        .iter()
        .map(|p| read_frame(p))
        .collect::<Result<Vec<_>, _>>()?;
    let mut fields: Vec<Field> = match frames.first() {
        Some(f) => f.schema.fields().iter().map(|f| (**f).clone()).collect(),
        None => Vec::new(),
    };
    for (n, a) in &extra {
        fields.push(Field::new(n.clone(), a.data_type().clone(), true));
    }
    let schema = Arc::new(Schema::new(fields));
    let mut w = AtomicWriter::create(
        path,
        schema.clone(),
        writer_props(kv(metadata), FRAME_ROW_GROUP_ROWS),
    )?;
    let mut body = || -> Result<u64, TableError> {
        let mut row = 0usize;
        for f in &frames {
            if frames[0].schema.fields() != f.schema.fields() {
                return Err(TableError::Metadata {
                    path: f.path.clone(),
                    key: "columns".into(),
                    expected: "the columns of the first part".into(),
                    found: "other columns".into(),
                });
            }
            for b in &f.batches {
                let n = b.num_rows();
                let mut cols = b.columns().to_vec();
                for (_, a) in &extra {
                    cols.push(a.slice(row, n));
                }
                row += n;
                let batch = RecordBatch::try_new(schema.clone(), cols)
                    .map_err(|e| TableError::arrow(path, e))?;
                w.write(&batch)?;
            }
        }
        Ok(row as u64)
    };
    match body().and_then(|rows| w.finish().map(|_| rows)) {
        Ok(rows) => {
            w.rename()?;
            Ok(rows)
        }
        Err(e) => {
            w.abandon();
            Err(e)
        }
    }
}

/// Name of the Pareto flag column of `designs.parquet`.
pub const PARETO_COLUMN: &str = "pareto";

/// Adds the `pareto` column to `designs.parquet` at `path` (rewritten atomically, every other
/// column, row and metadata entry kept, plus `pareto_objectives`): true for the designs that no
/// other feasible design dominates in `objectives` (names of [`qzs_job::objectives`]), false
/// for every other. Feasible: `design_status` ok, `admissible`, `all_ok` and every objective
/// finite; with the crowd objective, also a crowd check that ran to the end
/// (`crowd_design_status` ok, stiffened or softened). Returns the number of flagged designs. Streams the file twice (memory: the
/// objective values and one batch).
pub fn mark_pareto(path: &Path, objectives: &[String]) -> Result<u64, TableError> {
    // Pass 1: objective values and feasibility.
    let mut points: Vec<Vec<f64>> = Vec::new();
    let mut feasible: Vec<bool> = Vec::new();
    // From the footer, so that a table without rows (a partial reduce before any chunk)
    // gets its empty column too.
    let (schema, mut metadata, _) = open_batches(path)?;
    for_each_batch(path, |s, _, b| {
        let frame = Frame {
            path: path.to_path_buf(),
            schema: s.clone(),
            batches: vec![b.clone()],
            metadata: Vec::new(),
        };
        let cols: Vec<(String, Vec<f64>)> = objectives
            .iter()
            .flat_map(|o| qzs_job::objectives::columns(o))
            .map(|c| {
                frame
                    .f64(c)
                    .map(|v| (c.to_string(), v))
                    .ok_or_else(|| missing(path, c))
            })
            .collect::<Result<_, _>>()?;
        let status = frame
            .text("design_status")
            .ok_or_else(|| missing(path, "design_status"))?;
        let admissible = frame
            .bool("admissible")
            .ok_or_else(|| missing(path, "admissible"))?;
        let all_ok = frame
            .bool("all_ok")
            .ok_or_else(|| missing(path, "all_ok"))?;
        let crowd_status = if objectives
            .iter()
            .any(|o| qzs_job::objectives::needs_crowd(o))
        {
            Some(
                frame
                    .text("crowd_design_status")
                    .ok_or_else(|| missing(path, "crowd_design_status"))?,
            )
        } else {
            None
        };
        let crowd_integrated = |s: &Option<String>| {
            s.as_deref()
                .and_then(qzs_solver::crowd::CrowdStatus::from_name)
                .is_some_and(|c| c.integrated())
        };
        for i in 0..b.num_rows() {
            let get = |c: &str| cols.iter().find(|(n, _)| n == c).map(|(_, v)| v[i]);
            points.push(
                objectives
                    .iter()
                    .map(|o| qzs_job::objectives::value(o, get))
                    .collect(),
            );
            feasible.push(
                status[i].as_deref() == Some("ok")
                    && admissible[i] == Some(true)
                    && all_ok[i] == Some(true)
                    && crowd_status
                        .as_ref()
                        .is_none_or(|c| crowd_integrated(&c[i])),
            );
        }
        Ok(())
    })?;
    let flags = non_dominated(&points, &feasible);
    let mut fields: Vec<Field> = schema
        .fields()
        .iter()
        .filter(|f| f.name() != PARETO_COLUMN)
        .map(|f| (**f).clone())
        .collect();
    let keep: Vec<usize> = (0..schema.fields().len())
        .filter(|&i| schema.field(i).name() != PARETO_COLUMN)
        .collect();
    fields.push(Field::new(PARETO_COLUMN, DataType::Boolean, true));
    let out_schema = Arc::new(Schema::new(fields));
    metadata.retain(|(k, _)| k != "pareto_objectives");
    metadata.push((
        "pareto_objectives".into(),
        serde_json::to_string(objectives).expect("strings serialize"),
    ));
    // Pass 2: the same rows with the flag, under the temporary name of the same file (the
    // reader is done before the rename).
    let mut w = AtomicWriter::create(
        path,
        out_schema.clone(),
        writer_props(kv(&metadata), DESIGNS_ROW_GROUP_ROWS),
    )?;
    let mut row = 0usize;
    let written = for_each_batch(path, |_, _, b| {
        let n = b.num_rows();
        let mut cols: Vec<ArrayRef> = keep.iter().map(|&i| b.column(i).clone()).collect();
        cols.push(Arc::new(BooleanArray::from(flags[row..row + n].to_vec())));
        row += n;
        let batch = RecordBatch::try_new(out_schema.clone(), cols)
            .map_err(|e| TableError::arrow(path, e))?;
        w.write(&batch)
    })
    .and_then(|_| w.finish());
    match written {
        Ok(()) => w.rename()?,
        Err(e) => {
            w.abandon();
            return Err(e);
        }
    }
    Ok(flags.iter().filter(|f| **f).count() as u64)
}

fn missing(path: &Path, column: &str) -> TableError {
    TableError::Schema {
        path: path.to_path_buf(),
        index: 0,
        expected: format!("a column `{column}`"),
        found: "<missing>".into(),
    }
}

/// The schema, the key-value metadata and a batch reader of a Parquet file.
type OpenFile = (SchemaRef, Vec<(String, String)>, ParquetRecordBatchReader);

/// Opens the Parquet file `path` for reading by batches.
fn open_batches(path: &Path) -> Result<OpenFile, TableError> {
    let file = File::open(path).map_err(|e| TableError::io(path, e))?;
    let b =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| TableError::parquet(path, e))?;
    let meta = file_kv(&b);
    let schema = b.schema().clone();
    let reader = b
        .with_batch_size(READ_BATCH_ROWS)
        .build()
        .map_err(|e| TableError::parquet(path, e))?;
    Ok((schema, meta, reader))
}

fn for_each_batch(
    path: &Path,
    mut f: impl FnMut(&SchemaRef, &[(String, String)], &RecordBatch) -> Result<(), TableError>,
) -> Result<(), TableError> {
    let (schema, meta, reader) = open_batches(path)?;
    for batch in reader {
        f(
            &schema,
            &meta,
            &batch.map_err(|e| TableError::arrow(path, e))?,
        )?;
    }
    Ok(())
}
