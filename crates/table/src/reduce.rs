//! The streaming reducer: chunk files → `runs.parquet` and `designs.parquet`.

use crate::chunk::{read_chunk, AtomicWriter, READ_BATCH_ROWS};
use crate::rows::{checked_digits, designs_batch, RunRows};
use crate::{meta_kv, DesignOutput, Layout, Metadata, TableError};
use arrow_array::{Array, RecordBatch, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::properties::WriterProperties;
use std::fs::File;
use std::path::{Path, PathBuf};

/// Rows per row group of `runs.parquet`.
pub const RUNS_ROW_GROUP_ROWS: usize = 262_144;
/// Rows per row group of `designs.parquet`.
pub const DESIGNS_ROW_GROUP_ROWS: usize = 65_536;
/// Rows per row group of the reducer's spill files (bounds their memory).
const SPILL_ROW_GROUP_ROWS: usize = 4096;

/// What [`reduce`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReduceSummary {
    /// Chunk files read.
    pub chunks: u64,
    /// Rows of `designs.parquet`.
    pub designs: u64,
    /// Rows of `runs.parquet`.
    pub runs: u64,
    /// Path of `runs.parquet`.
    pub runs_path: PathBuf,
    /// Path of `designs.parquet`.
    pub designs_path: PathBuf,
}

/// The runs output, checking that run ids increase.
struct RunsSink {
    w: AtomicWriter,
    last: Option<u64>,
    rows: u64,
    path: PathBuf,
}

impl RunsSink {
    fn write(&mut self, batch: &RecordBatch) -> Result<(), TableError> {
        let ids = batch
            .column(0)
            .as_any()
            .downcast_ref::<UInt64Array>()
            .expect("run_id is the first column");
        for id in ids.values().iter().copied() {
            if let Some(p) = self.last {
                if id <= p {
                    return Err(TableError::OutOfOrder {
                        path: self.path.clone(),
                        id,
                        previous: p,
                    });
                }
            }
            self.last = Some(id);
        }
        self.rows += batch.num_rows() as u64;
        self.w.write(batch)
    }
}

/// Streams the chunk files (given in chunk order, i.e. increasing design ids) into
/// `out_dir/runs.parquet` (sorted by run id) and `out_dir/designs.parquet` (sorted by
/// design id). Each chunk is fully validated ([`read_chunk`]); any error aborts and leaves
/// the previous outputs untouched. Both files are written under temporary names, fsynced,
/// then renamed. The output bytes depend only on the chunks' content, the layout and `meta`.
///
/// Memory holds one chunk plus one row group per output. When f_p is not the last declared
/// axis, the runs of a block of designs are interleaved in run-id order: the reducer then
/// spills rows into one temporary Parquet file per f_p value (`out_dir/.reduce-spill.tmp/`)
/// and concatenates those in order, so memory stays bounded there too.
pub fn reduce(
    chunks: &[PathBuf],
    out_dir: &Path,
    layout: &Layout,
    meta: &Metadata,
) -> Result<ReduceSummary, TableError> {
    let runs_path = out_dir.join("runs.parquet");
    let designs_path = out_dir.join("designs.parquet");
    let runs_schema = layout.runs_schema();
    let designs_schema = layout.designs_schema();
    let runs_w = AtomicWriter::create(
        &runs_path,
        runs_schema.clone(),
        crate::chunk::writer_props(meta_kv(meta, "runs"), RUNS_ROW_GROUP_ROWS),
    )?;
    let mut designs_w = match AtomicWriter::create(
        &designs_path,
        designs_schema.clone(),
        crate::chunk::writer_props(meta_kv(meta, "designs"), DESIGNS_ROW_GROUP_ROWS),
    ) {
        Ok(w) => w,
        Err(e) => {
            runs_w.abandon();
            return Err(e);
        }
    };
    let mut runs = RunsSink {
        w: runs_w,
        last: None,
        rows: 0,
        path: runs_path.clone(),
    };
    let spill_dir = out_dir.join(".reduce-spill.tmp");
    let mut body = || -> Result<(u64, u64), TableError> {
        let mut spill = if layout.runs_contiguous() {
            None
        } else {
            Some(Spill::new(&spill_dir, layout)?)
        };
        let mut last_design: Option<u64> = None;
        let mut designs = 0u64;
        for path in chunks {
            let ds = read_chunk(path, layout)?;
            if let (Some(first), Some(prev)) = (ds.first(), last_design) {
                if first.design_id <= prev {
                    return Err(TableError::OutOfOrder {
                        path: path.clone(),
                        id: first.design_id,
                        previous: prev,
                    });
                }
            }
            if let Some(d) = ds.last() {
                last_design = Some(d.design_id);
            }
            designs += ds.len() as u64;
            if !ds.is_empty() {
                designs_w.write(&designs_batch(layout, &ds, &designs_schema, path)?)?;
            }
            match &mut spill {
                None => {
                    let mut rows = RunRows::new(layout, false);
                    for d in &ds {
                        let digits = checked_digits(layout, d, path)?;
                        for r in &d.runs {
                            rows.push(layout, d, &digits, r);
                        }
                    }
                    if rows.len() > 0 {
                        runs.write(&rows.finish(&runs_schema, &runs_path)?)?;
                    }
                }
                Some(s) => s.add(&ds, layout, path, &mut runs)?,
            }
        }
        if let Some(s) = spill {
            s.close(&mut runs)?;
        }
        Ok((designs, runs.rows))
    };
    let result = body();
    let _ = std::fs::remove_dir_all(&spill_dir);
    let (designs, run_rows) = match result {
        Ok(x) => x,
        Err(e) => {
            runs.w.abandon();
            designs_w.abandon();
            return Err(e);
        }
    };
    runs.w.append_metadata("row_count", run_rows.to_string());
    designs_w.append_metadata("row_count", designs.to_string());
    let finished = runs.w.finish().and_then(|_| designs_w.finish());
    if let Err(e) = finished {
        runs.w.abandon();
        designs_w.abandon();
        return Err(e);
    }
    runs.w.rename()?;
    designs_w.rename()?;
    Ok(ReduceSummary {
        chunks: chunks.len() as u64,
        designs,
        runs: run_rows,
        runs_path,
        designs_path,
    })
}

/// Bucket spill for grids whose f_p axis is not last: within a block of `lo_count`
/// consecutive designs, run ids are ordered by (f_p index, design), so rows go to one
/// spill file per f_p index and the files are concatenated when the block ends.
struct Spill {
    dir: PathBuf,
    lo_count: u64,
    block: Option<u64>,
    writers: Vec<Option<ArrowWriter<File>>>,
}

impl Spill {
    fn new(dir: &Path, layout: &Layout) -> Result<Spill, TableError> {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir).map_err(|e| TableError::io(dir, e))?;
        Ok(Spill {
            dir: dir.to_path_buf(),
            lo_count: layout.lo_count,
            block: None,
            writers: (0..layout.fp_count).map(|_| None).collect(),
        })
    }

    fn file(&self, fp_index: usize) -> PathBuf {
        self.dir.join(format!("{fp_index}.parquet"))
    }

    fn add(
        &mut self,
        ds: &[DesignOutput],
        layout: &Layout,
        path: &Path,
        sink: &mut RunsSink,
    ) -> Result<(), TableError> {
        let schema = layout.runs_schema();
        let mut buckets: Vec<RunRows> = (0..layout.fp_count)
            .map(|_| RunRows::new(layout, false))
            .collect();
        for d in ds {
            let block = d.design_id / self.lo_count;
            if self.block.is_some_and(|b| b != block) {
                self.write_buckets(&mut buckets, layout, &schema)?;
                self.flush(sink)?;
            }
            self.block = Some(block);
            let digits = checked_digits(layout, d, path)?;
            for r in &d.runs {
                let (_, f) = layout
                    .split_run_id(r.run_id)
                    .expect("validated by read_chunk");
                buckets[f as usize].push(layout, d, &digits, r);
            }
        }
        self.write_buckets(&mut buckets, layout, &schema)
    }

    fn write_buckets(
        &mut self,
        buckets: &mut [RunRows],
        layout: &Layout,
        schema: &arrow_schema::SchemaRef,
    ) -> Result<(), TableError> {
        for (f, bucket) in buckets.iter_mut().enumerate() {
            if bucket.len() == 0 {
                continue;
            }
            let rows = std::mem::replace(bucket, RunRows::new(layout, false));
            let file = self.file(f);
            let batch = rows.finish(schema, &file)?;
            if self.writers[f].is_none() {
                let props = WriterProperties::builder()
                    .set_compression(Compression::UNCOMPRESSED)
                    .set_max_row_group_row_count(Some(SPILL_ROW_GROUP_ROWS))
                    .build();
                let fh = File::create(&file).map_err(|e| TableError::io(&file, e))?;
                self.writers[f] = Some(
                    ArrowWriter::try_new(fh, schema.clone(), Some(props))
                        .map_err(|e| TableError::parquet(&file, e))?,
                );
            }
            let w = self.writers[f].as_mut().expect("created above");
            w.write(&batch).map_err(|e| TableError::parquet(&file, e))?;
        }
        Ok(())
    }

    /// Appends the spilled block to the sink in f_p order and removes the spill files.
    fn flush(&mut self, sink: &mut RunsSink) -> Result<(), TableError> {
        for f in 0..self.writers.len() {
            let Some(w) = self.writers[f].take() else {
                continue;
            };
            let file = self.file(f);
            w.close().map_err(|e| TableError::parquet(&file, e))?;
            let fh = File::open(&file).map_err(|e| TableError::io(&file, e))?;
            let reader = ParquetRecordBatchReaderBuilder::try_new(fh)
                .and_then(|b| b.with_batch_size(READ_BATCH_ROWS).build())
                .map_err(|e| TableError::parquet(&file, e))?;
            for batch in reader {
                sink.write(&batch.map_err(|e| TableError::arrow(&file, e))?)?;
            }
            std::fs::remove_file(&file).map_err(|e| TableError::io(&file, e))?;
        }
        Ok(())
    }

    fn close(mut self, sink: &mut RunsSink) -> Result<(), TableError> {
        self.flush(sink)
    }
}
