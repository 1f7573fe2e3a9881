//! Chunk files: write atomically, validate cheaply, read back with full validation.

use crate::rows::{checked_digits, nan_or, read_statics, Cols, RunRows};
use crate::{meta_kv, DesignOutput, Layout, Metadata, RunOutput, TableError, SCHEMA_VERSION};
use arrow_array::{Array, RecordBatch};
use arrow_schema::SchemaRef;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::{KeyValue, ParquetMetaData};
use parquet::file::properties::WriterProperties;
use qzs_solver::{Responses, RunResult, Statics};
use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};

/// Rows per batch when reading.
pub(crate) const READ_BATCH_ROWS: usize = 8192;

/// Writer properties: zstd, the given metadata and row-group size, no timestamps.
pub(crate) fn writer_props(kv: Vec<KeyValue>, row_group_rows: usize) -> WriterProperties {
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(
            ZstdLevel::try_new(3).expect("zstd level 3"),
        ))
        .set_max_row_group_row_count(Some(row_group_rows))
        .set_key_value_metadata(Some(kv))
        .build()
}

/// A Parquet file being written under its temporary name ([`crate::atomic::temp_path`]).
pub(crate) struct AtomicWriter {
    tmp: PathBuf,
    path: PathBuf,
    writer: Option<ArrowWriter<File>>,
}

impl AtomicWriter {
    pub(crate) fn create(
        path: &Path,
        schema: SchemaRef,
        props: WriterProperties,
    ) -> Result<AtomicWriter, TableError> {
        let tmp = crate::atomic::temp_path(path);
        let file = File::create(&tmp).map_err(|e| TableError::io(&tmp, e))?;
        let mut w = AtomicWriter {
            tmp: tmp.clone(),
            path: path.to_path_buf(),
            writer: None,
        };
        w.writer = Some(
            ArrowWriter::try_new(file, schema, Some(props))
                .map_err(|e| TableError::parquet(&tmp, e))?,
        );
        Ok(w)
    }

    pub(crate) fn write(&mut self, batch: &RecordBatch) -> Result<(), TableError> {
        let w = self.writer.as_mut().expect("writer is open until commit");
        w.write(batch)
            .map_err(|e| TableError::parquet(&self.tmp, e))
    }

    pub(crate) fn append_metadata(&mut self, key: &str, value: String) {
        let w = self.writer.as_mut().expect("writer is open until commit");
        w.append_key_value_metadata(KeyValue::new(key.to_string(), value));
    }

    /// Finishes the file, fsyncs it and leaves it ready for [`AtomicWriter::rename`].
    pub(crate) fn finish(&mut self) -> Result<(), TableError> {
        let w = self.writer.take().expect("finish once");
        let file = w
            .into_inner()
            .map_err(|e| TableError::parquet(&self.tmp, e))?;
        file.sync_all().map_err(|e| TableError::io(&self.tmp, e))
    }

    /// Renames the finished temp file into place and fsyncs the directory (a failed rename
    /// removes the temp file).
    pub(crate) fn rename(self) -> Result<(), TableError> {
        crate::atomic::rename_into_place(&self.tmp, &self.path).map_err(|e| {
            let _ = std::fs::remove_file(&self.tmp);
            TableError::io(&self.path, e)
        })
    }

    /// Removes the temp file (after an error).
    pub(crate) fn abandon(self) {
        drop(self.writer);
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Writes a Parquet file atomically: `body` writes batches to a temp file in the same
/// directory, which is then flushed, fsynced and renamed to `path` (and the directory fsynced).
pub(crate) fn write_atomic(
    path: &Path,
    schema: SchemaRef,
    props: WriterProperties,
    body: impl FnOnce(&mut AtomicWriter) -> Result<(), TableError>,
) -> Result<(), TableError> {
    let mut w = AtomicWriter::create(path, schema, props)?;
    match body(&mut w).and_then(|_| w.finish()) {
        Ok(()) => w.rename(),
        Err(e) => {
            w.abandon();
            Err(e)
        }
    }
}

// ---------------------------------------------------------------- checksum

/// FNV-1a 64 over the logical content of a chunk (NaN canonicalized, as nulls read back as NaN).
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.u64(if x.is_nan() {
            0x7ff8_0000_0000_0000
        } else {
            x.to_bits()
        });
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.bytes(s.as_bytes());
    }
}

fn checksum(designs: &[DesignOutput]) -> String {
    let mut h = Fnv::new();
    for d in designs {
        h.u64(d.design_id);
        let s = &d.statics;
        h.str(s.status.name());
        for e in [&s.left, &s.right] {
            h.str(e.kind.name());
            for x in [
                e.k_v_n_per_m,
                e.k_h_n_per_m,
                e.beta_s,
                e.static_load_n,
                e.z_s_m,
                e.k_lin_n_per_m,
                e.stroke_down_m,
                e.stroke_up_m,
            ] {
                h.f64(x);
            }
            for b in [
                e.equilibrium_found,
                e.stable,
                e.negative_stiffness_in_stroke,
                e.admissible,
            ] {
                h.u64(b as u64);
            }
        }
        h.u64(s.frequencies_hz.len() as u64);
        for &f in &s.frequencies_hz {
            h.f64(f);
        }
        match &d.crowd {
            None => h.u64(0),
            Some(c) => {
                h.u64(1);
                h.str(&c.to_text());
            }
        }
        h.u64(d.runs.len() as u64);
        for r in &d.runs {
            h.u64(r.run_id);
            h.f64(r.fp_hz);
            h.str(r.result.status.name());
            h.f64(r.result.speed_m_per_s);
            for (_, x) in r.result.responses.named() {
                h.f64(x);
            }
            match &r.result.error {
                None => h.u64(0),
                Some(e) => {
                    h.u64(1);
                    h.str(e);
                }
            }
            match &r.result.accuracy {
                None => h.u64(0),
                Some(a) => {
                    h.u64(1 + a.steps_per_period as u64);
                    h.f64(a.est_rel_err);
                    h.u64(a.met as u64);
                }
            }
        }
    }
    format!("{:016x}", h.0)
}

// ---------------------------------------------------------------- write

/// Writes one chunk file atomically (temp file `.NAME.tmp` in the same directory, flush, fsync, rename).
///
/// The chunk holds one row per run (the `runs.parquet` columns, each design's runs in
/// run-id order) plus the `static_*` columns of its design, so designs can be rebuilt
/// from chunks alone. Its metadata records, besides `meta`, `row_count`,
/// `design_count`, `first_design_id`, `last_design_id` and a content `checksum`;
/// put a `chunk_index` into `meta.extra` to record it too. Designs must be given
/// in increasing id order, each with at least one run, their axis values matching the grid.
pub fn write_chunk(
    path: &Path,
    layout: &Layout,
    designs: &[DesignOutput],
    meta: &Metadata,
) -> Result<(), TableError> {
    let schema = layout.chunk_schema();
    let mut sorted: Vec<DesignOutput> = Vec::with_capacity(designs.len());
    let mut rows = RunRows::new(layout, true);
    let mut previous: Option<u64> = None;
    for d in designs {
        if let Some(p) = previous {
            if d.design_id <= p {
                return Err(TableError::OutOfOrder {
                    path: path.to_path_buf(),
                    id: d.design_id,
                    previous: p,
                });
            }
        }
        previous = Some(d.design_id);
        if d.runs.is_empty() {
            return Err(TableError::EmptyDesign {
                design_id: d.design_id,
            });
        }
        let digits = checked_digits(layout, d, path)?;
        let mut d = d.clone();
        d.runs.sort_by_key(|r| r.run_id);
        for r in &d.runs {
            rows.push(layout, &d, &digits, r);
        }
        sorted.push(d);
    }
    let row_count = rows.len() as u64;
    let mut kv = meta_kv(meta, "chunk");
    for (k, v) in [
        ("row_count", row_count.to_string()),
        ("design_count", sorted.len().to_string()),
        (
            "first_design_id",
            sorted
                .first()
                .map_or(String::new(), |d| d.design_id.to_string()),
        ),
        (
            "last_design_id",
            sorted
                .last()
                .map_or(String::new(), |d| d.design_id.to_string()),
        ),
        ("checksum", checksum(&sorted)),
    ] {
        kv.push(KeyValue::new(k.to_string(), v));
    }
    let batch = rows.finish(&schema, path)?;
    let props = writer_props(kv, (row_count as usize).max(1));
    write_atomic(path, schema, props, |w| w.write(&batch))
}

// ---------------------------------------------------------------- validate and read

/// What a chunk's footer says.
struct ChunkFooter {
    row_count: u64,
    design_count: u64,
    first_design_id: Option<u64>,
    last_design_id: Option<u64>,
    checksum: String,
}

fn kv_map(md: &ParquetMetaData) -> HashMap<String, String> {
    md.file_metadata()
        .key_value_metadata()
        .map(|kv| {
            kv.iter()
                .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
                .collect()
        })
        .unwrap_or_default()
}

pub(crate) fn expect_key(
    path: &Path,
    kv: &HashMap<String, String>,
    key: &str,
    expected: Option<&str>,
) -> Result<String, TableError> {
    let found = kv.get(key);
    match (found, expected) {
        (Some(v), Some(e)) if v == e => Ok(v.clone()),
        (Some(v), None) => Ok(v.clone()),
        (found, expected) => Err(TableError::Metadata {
            path: path.to_path_buf(),
            key: key.to_string(),
            expected: expected.unwrap_or("a value").to_string(),
            found: found.cloned().unwrap_or_else(|| "<missing>".to_string()),
        }),
    }
}

fn parse_key<T: std::str::FromStr>(
    path: &Path,
    kv: &HashMap<String, String>,
    key: &str,
    empty_ok: bool,
) -> Result<Option<T>, TableError> {
    let v = expect_key(path, kv, key, None)?;
    if v.is_empty() && empty_ok {
        return Ok(None);
    }
    v.parse().map(Some).map_err(|_| TableError::Metadata {
        path: path.to_path_buf(),
        key: key.to_string(),
        expected: "an integer".to_string(),
        found: v.clone(),
    })
}

/// Checks a chunk's footer: metadata keys, schema against the layout, row count.
fn check_footer(
    path: &Path,
    layout: &Layout,
    md: &ParquetMetaData,
    schema: &SchemaRef,
) -> Result<ChunkFooter, TableError> {
    let kv = kv_map(md);
    expect_key(
        path,
        &kv,
        "schema_version",
        Some(&SCHEMA_VERSION.to_string()),
    )?;
    expect_key(path, &kv, "table", Some("chunk"))?;
    let expected = layout.chunk_schema();
    let n = expected.fields().len().max(schema.fields().len());
    for i in 0..n {
        let (e, f) = (expected.fields().get(i), schema.fields().get(i));
        let ok = matches!((e, f), (Some(e), Some(f)) if e.name() == f.name() && e.data_type().equals_datatype(f.data_type()));
        if !ok {
            let show = |x: Option<&arrow_schema::FieldRef>| {
                x.map_or("<missing>".to_string(), |x| {
                    format!("{}: {}", x.name(), x.data_type())
                })
            };
            return Err(TableError::Schema {
                path: path.to_path_buf(),
                index: i,
                expected: show(e),
                found: show(f),
            });
        }
    }
    let footer = ChunkFooter {
        row_count: parse_key(path, &kv, "row_count", false)?.unwrap_or(0),
        design_count: parse_key(path, &kv, "design_count", false)?.unwrap_or(0),
        first_design_id: parse_key(path, &kv, "first_design_id", true)?,
        last_design_id: parse_key(path, &kv, "last_design_id", true)?,
        checksum: expect_key(path, &kv, "checksum", None)?,
    };
    let rows = md.file_metadata().num_rows().max(0) as u64;
    let rg_rows: i64 = md.row_groups().iter().map(|g| g.num_rows()).sum();
    if rows != footer.row_count || rg_rows.max(0) as u64 != footer.row_count {
        return Err(TableError::RowCount {
            path: path.to_path_buf(),
            expected: footer.row_count,
            found: rows,
        });
    }
    Ok(footer)
}

fn open(path: &Path) -> Result<ParquetRecordBatchReaderBuilder<File>, TableError> {
    let file = File::open(path).map_err(|e| TableError::io(path, e))?;
    ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| TableError::parquet(path, e))
}

/// The value of the key-value metadata `key` of the Parquet file at `path` (its footer
/// only), e.g. a chunk's `job_hash`.
pub fn chunk_metadata(path: &Path, key: &str) -> Result<String, TableError> {
    let b = open(path)?;
    expect_key(path, &kv_map(b.metadata()), key, None)
}

/// Cheap validity check for resume: the Parquet footer parses, the metadata and columns match
/// the layout, and the row count recorded at write time equals the footer's. No data is decoded;
/// use [`read_chunk`] for full validation.
pub fn chunk_is_valid(path: &Path, layout: &Layout) -> bool {
    match open(path) {
        Ok(b) => check_footer(path, layout, b.metadata(), b.schema()).is_ok(),
        Err(_) => false,
    }
}

/// Reads a chunk and validates it fully (footer, metadata, columns, ids against the grid,
/// axis values, runs per design, row count, checksum). Any problem is an error.
pub fn read_chunk(path: &Path, layout: &Layout) -> Result<Vec<DesignOutput>, TableError> {
    let builder = open(path)?;
    let footer = check_footer(path, layout, builder.metadata(), builder.schema())?;
    let reader = builder
        .with_batch_size(READ_BATCH_ROWS)
        .build()
        .map_err(|e| TableError::parquet(path, e))?;
    let mut designs: Vec<DesignOutput> = Vec::new();
    let mut offset = 0u64;
    for batch in reader {
        let batch = batch.map_err(|e| TableError::arrow(path, e))?;
        let c = Cols {
            batch: &batch,
            path,
            offset,
        };
        read_rows(&c, layout, &mut designs)?;
        offset += batch.num_rows() as u64;
    }
    if let Some(d) = designs.last() {
        check_run_count(path, layout, d, offset)?;
    }
    if offset != footer.row_count {
        return Err(TableError::RowCount {
            path: path.to_path_buf(),
            expected: footer.row_count,
            found: offset,
        });
    }
    let bad_meta = |key: &str, expected: String, found: String| TableError::Metadata {
        path: path.to_path_buf(),
        key: key.to_string(),
        expected,
        found,
    };
    if designs.len() as u64 != footer.design_count {
        return Err(bad_meta(
            "design_count",
            designs.len().to_string(),
            footer.design_count.to_string(),
        ));
    }
    let (first, last) = (
        designs.first().map(|d| d.design_id),
        designs.last().map(|d| d.design_id),
    );
    if first != footer.first_design_id || last != footer.last_design_id {
        return Err(bad_meta(
            "first_design_id/last_design_id",
            format!("{first:?}/{last:?}"),
            format!("{:?}/{:?}", footer.first_design_id, footer.last_design_id),
        ));
    }
    let sum = checksum(&designs);
    if sum != footer.checksum {
        return Err(TableError::Checksum {
            path: path.to_path_buf(),
            expected: footer.checksum,
            found: sum,
        });
    }
    Ok(designs)
}

fn check_run_count(
    path: &Path,
    layout: &Layout,
    d: &DesignOutput,
    row: u64,
) -> Result<(), TableError> {
    if d.runs.len() as u64 != layout.fp_count {
        return Err(TableError::BadValue {
            path: path.to_path_buf(),
            row,
            column: "run_id".to_string(),
            message: format!(
                "design {} has {} runs, the grid has {} per design",
                d.design_id,
                d.runs.len(),
                layout.fp_count
            ),
        });
    }
    Ok(())
}

/// Appends the rows of one batch to `designs`, validating ids, axis values and statics.
fn read_rows(
    c: &Cols<'_>,
    layout: &Layout,
    designs: &mut Vec<DesignOutput>,
) -> Result<(), TableError> {
    let n = c.batch.num_rows();
    let run_id = c.u64("run_id")?;
    let design_id = c.u64("design_id")?;
    let fp = c.f64("fp_hz")?;
    let speed = c.f64("speed_m_per_s")?;
    let responses: Vec<_> = crate::layout::RESPONSES
        .iter()
        .map(|r| c.f64(r))
        .collect::<Result<_, _>>()?;
    let status = c.statuses("status")?;
    let static_status = c.statuses("static_status")?;
    let error = c.str("error")?;
    let acc_steps = c.u32("steps_per_period")?;
    let acc_est = c.f64("est_rel_err")?;
    let acc_met = c.bool("tolerance_met")?;
    let crowd = c.str("static_crowd")?;
    let axis_cols: Vec<_> = layout
        .axes
        .iter()
        .enumerate()
        .filter(|(_, a)| a.folded.is_none())
        .map(|(i, a)| (i, a, c.batch.column_by_name(&a.column)))
        .collect();
    let bad = |row: usize, column: &str, message: String| TableError::BadValue {
        path: c.path.to_path_buf(),
        row: c.offset + row as u64,
        column: column.to_string(),
        message,
    };
    for i in 0..n {
        for (name, a) in [
            ("run_id", run_id.is_null(i)),
            ("design_id", design_id.is_null(i)),
            ("fp_hz", fp.is_null(i)),
        ] {
            if a {
                return Err(c.null(name, i));
            }
        }
        let (rid, did) = (run_id.value(i), design_id.value(i));
        match layout.split_run_id(rid) {
            Some((d, _)) if d == did => {}
            _ => {
                return Err(bad(
                    i,
                    "run_id",
                    format!("run id {rid} is not a run of design {did}"),
                ))
            }
        }
        let statics = read_statics(c, i, static_status[i])?;
        let crowd_row = if crowd.is_null(i) {
            None
        } else {
            Some(crate::CrowdRow::from_text(crowd.value(i)).ok_or_else(|| {
                bad(
                    i,
                    "static_crowd",
                    format!("design {did}: not a crowd check: {}", crowd.value(i)),
                )
            })?)
        };
        let new_design = designs.last().is_none_or(|d| d.design_id != did);
        if new_design {
            if let Some(prev) = designs.last() {
                if did < prev.design_id {
                    return Err(TableError::OutOfOrder {
                        path: c.path.to_path_buf(),
                        id: did,
                        previous: prev.design_id,
                    });
                }
                check_run_count(c.path, layout, prev, c.offset + i as u64)?;
            }
            let axis_values = layout
                .design_axis_values(did)
                .ok_or_else(|| bad(i, "design_id", format!("design id {did} out of range")))?;
            designs.push(DesignOutput {
                design_id: did,
                axis_values,
                statics: statics.clone(),
                runs: Vec::new(),
                crowd: crowd_row.clone(),
            });
        }
        let d = designs.last_mut().expect("a design was pushed");
        if !statics_same(&statics, &d.statics)
            || crowd_row.as_ref().map(|c| c.to_text()) != d.crowd.as_ref().map(|c| c.to_text())
        {
            return Err(bad(
                i,
                "static_*",
                format!("design {did}: static columns differ between its rows"),
            ));
        }
        let digits = layout.design_digits(did).expect("checked above");
        for (k, a, col) in &axis_cols {
            let expected = &a.values[digits[*k]];
            let ok = match col {
                Some(col) if a.text => col
                    .as_any()
                    .downcast_ref::<arrow_array::StringArray>()
                    .is_some_and(|s| !s.is_null(i) && s.value(i) == a.text_of(digits[*k])),
                Some(col) => col
                    .as_any()
                    .downcast_ref::<arrow_array::Float64Array>()
                    .is_some_and(|s| !s.is_null(i) && Some(s.value(i)) == expected.as_f64()),
                None => false,
            };
            if !ok {
                return Err(bad(
                    i,
                    &a.column,
                    format!("design {did}: not the grid's value {expected:?}"),
                ));
            }
        }
        if let Some(prev) = d.runs.last() {
            if rid <= prev.run_id {
                return Err(TableError::OutOfOrder {
                    path: c.path.to_path_buf(),
                    id: rid,
                    previous: prev.run_id,
                });
            }
        }
        let r: Vec<f64> = responses.iter().map(|a| nan_or(a, i)).collect();
        d.runs.push(RunOutput {
            run_id: rid,
            fp_hz: fp.value(i),
            result: RunResult {
                status: status[i],
                speed_m_per_s: nan_or(speed, i),
                responses: Responses::from_values(
                    r.try_into().expect("one value per response column"),
                ),
                error: (!error.is_null(i)).then(|| error.value(i).to_string()),
                accuracy: (!acc_steps.is_null(i)).then(|| qzs_solver::Accuracy {
                    steps_per_period: acc_steps.value(i),
                    est_rel_err: nan_or(acc_est, i),
                    met: !acc_met.is_null(i) && acc_met.value(i),
                }),
            },
        });
    }
    Ok(())
}

/// Equality of statics with NaN == NaN.
fn statics_same(a: &Statics, b: &Statics) -> bool {
    let f = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
    let s = |x: &qzs_solver::SupportStatics, y: &qzs_solver::SupportStatics| {
        x.kind == y.kind
            && f(x.k_v_n_per_m, y.k_v_n_per_m)
            && f(x.k_h_n_per_m, y.k_h_n_per_m)
            && f(x.beta_s, y.beta_s)
            && f(x.static_load_n, y.static_load_n)
            && f(x.z_s_m, y.z_s_m)
            && x.equilibrium_found == y.equilibrium_found
            && x.stable == y.stable
            && f(x.k_lin_n_per_m, y.k_lin_n_per_m)
            && x.negative_stiffness_in_stroke == y.negative_stiffness_in_stroke
            && x.admissible == y.admissible
            && f(x.stroke_down_m, y.stroke_down_m)
            && f(x.stroke_up_m, y.stroke_up_m)
    };
    a.status == b.status
        && s(&a.left, &b.left)
        && s(&a.right, &b.right)
        && a.frequencies_hz.len() == b.frequencies_hz.len()
        && a.frequencies_hz
            .iter()
            .zip(&b.frequencies_hz)
            .all(|(x, y)| f(*x, *y))
}
