//! The real backend: each design is prepared once with `qzs_solver::Design`
//! and run at every f_p of the grid; chunks are Parquet files of `qzs_table`.
//! A design or run that fails (an error or a panic) becomes rows with status
//! `diverged` and the error text, never a hole.

use crate::backend::{Backend, ChunkSummary};
use crate::error::SweepError;
use crate::manifest::AxisInfo;
use crate::{ENGINE_VERSION, GIT_COMMIT};
use qzs_job::{AxisValue, Job, FP_KEY};
use qzs_solver::{Design, Model, Responses, RunResult, Statics, Status, SupportStatics};
use qzs_table::{CrowdRow, DesignOutput, Layout, Metadata, RunOutput};
use rayon::prelude::*;
use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Grids with at most this many designs are validated design by design; larger
/// ones value by value along each axis (the job crate checks every axis value at parse).
const VALIDATE_ALL_DESIGNS_MAX: u64 = 1_000_000;

/// Estimated bytes per run on disk (zstd Parquet, chunk files; the final tables about as much again).
const BYTES_PER_RUN: f64 = 200.0;

/// Estimated fixed bytes per chunk file (Parquet footer, job text and defaults in the metadata, summary file).
const BYTES_PER_CHUNK: f64 = 24.0 * 1024.0;

/// The sweep backend of a qzs job.
pub struct QzsBackend {
    job: Job,
    layout: Layout,
    meta: Metadata,
    fp_values_hz: Vec<f64>,
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

/// Runs `f`, turning a panic into its message.
pub fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(panic_text)
}

fn table_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Table {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Statics of a design that could not be prepared: NaN values, status `diverged`.
fn failed_statics(model: Option<&Model>) -> Statics {
    let side = |kind| SupportStatics {
        kind,
        k_v_n_per_m: f64::NAN,
        k_h_n_per_m: f64::NAN,
        beta_s: f64::NAN,
        static_load_n: f64::NAN,
        z_s_m: f64::NAN,
        equilibrium_found: false,
        stable: false,
        k_lin_n_per_m: f64::NAN,
        negative_stiffness_in_stroke: false,
        admissible: false,
        stroke_down_m: f64::NAN,
        stroke_up_m: f64::NAN,
    };
    let (l, r) = match model {
        Some(m) => (m.left.kind, m.right.kind),
        None => (qzs_solver::SupportKind::Qzs, qzs_solver::SupportKind::Qzs),
    };
    Statics {
        left: side(l),
        right: side(r),
        frequencies_hz: vec![],
        status: Status::Diverged,
    }
}

fn failed_run(speed_m_per_s: f64, error: String) -> RunResult {
    RunResult {
        status: Status::Diverged,
        speed_m_per_s,
        responses: Responses::NAN,
        error: Some(error),
        accuracy: None,
    }
}

impl QzsBackend {
    /// The backend of `job`.
    pub fn new(job: Job) -> QzsBackend {
        let layout = Layout::new(&job.grid);
        let meta = Metadata {
            job_text: job.canonical_text(),
            job_hash: job.hash(),
            engine_version: ENGINE_VERSION.to_string(),
            git_commit: GIT_COMMIT.to_string(),
            extra: vec![("model_defaults".to_string(), Job::model_defaults_text())],
        };
        let fp_values_hz = job.grid.fp_values(job.model.pedestrian.fp_hz);
        QzsBackend {
            job,
            layout,
            meta,
            fp_values_hz,
        }
    }

    /// The job.
    pub fn job(&self) -> &Job {
        &self.job
    }

    /// Computes one design at every f_p (deterministic; failures become `diverged` rows).
    pub fn compute_design(&self, design_id: u64) -> DesignOutput {
        let axis_values: Vec<AxisValue> = self
            .job
            .grid
            .design_point(design_id)
            .into_iter()
            .map(|(_, v)| v.clone())
            .collect();
        let run_ids = |i: usize| self.job.grid.run_id(design_id, i);
        let model = match self.job.design_model(design_id) {
            Ok(m) => m,
            Err(e) => {
                return self.all_failed(design_id, axis_values, None, format!("design model: {e}"))
            }
        };
        let design = match guarded(|| Design::new(&model)) {
            Ok(Ok(d)) => d,
            Ok(Err(e)) => {
                return self.all_failed(
                    design_id,
                    axis_values,
                    Some(&model),
                    format!("design: {e}"),
                )
            }
            Err(p) => {
                let msg = format!("panicked preparing the design: {p}");
                return self.all_failed(design_id, axis_values, Some(&model), msg);
            }
        };
        let peds = model.pedestrians_at(&self.fp_values_hz);
        // All pacing frequencies at once (the solver integrates them in lockstep); if that
        // panics, run them one by one so that only the failing runs are lost.
        let results = match catch_unwind(AssertUnwindSafe(|| design.run_many(&peds))) {
            Ok(r) => r,
            Err(_) => peds
                .iter()
                .map(
                    |ped| match catch_unwind(AssertUnwindSafe(|| design.run(ped))) {
                        Ok(r) => r,
                        Err(p) => {
                            failed_run(ped.speed_m_per_s(), format!("panicked: {}", panic_text(p)))
                        }
                    },
                )
                .collect(),
        };
        let runs = results
            .into_iter()
            .zip(&self.fp_values_hz)
            .enumerate()
            .map(|(i, (result, &fp))| RunOutput {
                run_id: run_ids(i),
                fp_hz: fp,
                result,
            })
            .collect();
        DesignOutput {
            design_id,
            axis_values,
            statics: design.statics().clone(),
            runs,
            crowd: self.crowd_row(design_id, &model),
        }
    }

    /// The crowd check of a design (docs/model.md §4b), `None` when the job has none; an error
    /// or a panic of the check is a `diverged` row with its peaks NaN.
    fn crowd_row(&self, design_id: u64, model: &Model) -> Option<CrowdRow> {
        if !self.job.has_crowd() {
            return None;
        }
        let crowd = match self.job.design_crowd(design_id) {
            Ok(Some(c)) => c,
            Ok(None) => return None,
            Err(_) => return self.failed_crowd_row(design_id, None),
        };
        match guarded(|| qzs_solver::crowd::crowd_check(model, &crowd)) {
            Ok(Ok(r)) => Some(CrowdRow::of(&r)),
            _ => self.failed_crowd_row(design_id, Some(model)),
        }
    }

    /// The `diverged` crowd row of a design whose check could not run (its class and
    /// density where they are known), `None` when the job has no crowd check.
    fn failed_crowd_row(&self, design_id: u64, model: Option<&Model>) -> Option<CrowdRow> {
        if !self.job.has_crowd() {
            return None;
        }
        let crowd = self.job.design_crowd(design_id).ok().flatten();
        let density = match (&crowd, model) {
            (Some(c), Some(m)) => c.density_p_per_m2(m.bridge.length_m),
            _ => f64::NAN,
        };
        Some(CrowdRow {
            traffic_class: crowd
                .as_ref()
                .and_then(|c| c.traffic_class())
                .map(|c| c.name().to_string()),
            density_p_per_m2: density,
            design_status: qzs_solver::crowd::CrowdStatus::Diverged.name().to_string(),
            max_acc_m_s2: f64::NAN,
            mode: None,
            f_hz: f64::NAN,
            at_x_m: f64::NAN,
            comfort_class: None,
            k_lin_n_per_m: [f64::NAN; 2],
            z_s_m: [f64::NAN; 2],
        })
    }

    fn all_failed(
        &self,
        design_id: u64,
        axis_values: Vec<AxisValue>,
        model: Option<&Model>,
        error: String,
    ) -> DesignOutput {
        let runs = self
            .fp_values_hz
            .iter()
            .enumerate()
            .map(|(i, &fp)| {
                let speed = model
                    .map(|m| {
                        let mut p = m.pedestrian.clone();
                        p.fp_hz = fp;
                        p.speed_m_per_s()
                    })
                    .unwrap_or(f64::NAN);
                RunOutput {
                    run_id: self.job.grid.run_id(design_id, i),
                    fp_hz: fp,
                    result: failed_run(speed, error.clone()),
                }
            })
            .collect();
        DesignOutput {
            design_id,
            axis_values,
            statics: failed_statics(model),
            runs,
            // The crowd check needs the design too: a `diverged` row, not a missing one.
            crowd: self.failed_crowd_row(design_id, model),
        }
    }

    fn check_design(&self, design_id: u64) -> Result<(), SweepError> {
        let describe = || {
            self.job
                .grid
                .design_point(design_id)
                .iter()
                .map(|(k, v)| format!("{k} = {}", v.to_toml()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let model = self.job.design_model(design_id).map_err(|e| {
            SweepError::bad_input(format!("grid design {design_id} ({}): {e}", describe()))
        })?;
        qzs_solver::validate(&model).map_err(|e| {
            SweepError::bad_input(format!("grid design {design_id} ({}): {e}", describe()))
        })
    }

    fn summarize(chunk: u64, designs: &[DesignOutput]) -> ChunkSummary {
        let mut s = ChunkSummary {
            chunk,
            ..Default::default()
        };
        for d in designs {
            for r in &d.runs {
                s.add(r.result.status.name(), r.result.status == Status::Diverged);
            }
        }
        s
    }
}

impl Backend for QzsBackend {
    fn job_text(&self) -> String {
        self.meta.job_text.clone()
    }
    fn job_hash(&self) -> String {
        self.meta.job_hash.clone()
    }
    fn schema_version(&self) -> u32 {
        qzs_table::SCHEMA_VERSION
    }
    fn axes(&self) -> Vec<AxisInfo> {
        self.job
            .grid
            .axes
            .iter()
            .map(|a| AxisInfo {
                key: a.key.clone(),
                len: a.values.len() as u64,
                values: a.values.iter().map(|v| v.to_toml().to_string()).collect(),
            })
            .collect()
    }
    fn design_count(&self) -> u64 {
        self.job.grid.design_count()
    }
    fn fp_count(&self) -> u64 {
        self.job.grid.fp_count()
    }

    fn validate(&self) -> Result<(), SweepError> {
        let grid = &self.job.grid;
        for a in &grid.axes {
            if a.values.is_empty() {
                return Err(SweepError::bad_input(format!(
                    "grid.\"{}\": the axis is empty",
                    a.key
                )));
            }
        }
        if grid
            .axes
            .iter()
            .try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64))
            .is_none()
        {
            return Err(SweepError::bad_input(
                "grid: the number of runs overflows 64 bits",
            ));
        }
        for &fp in &self.fp_values_hz {
            if !(fp.is_finite() && fp > 0.0) {
                return Err(SweepError::bad_input(format!(
                    "grid.\"{FP_KEY}\" value {fp}: must be > 0 Hz"
                )));
            }
        }
        let n = self.design_count();
        if n <= VALIDATE_ALL_DESIGNS_MAX {
            for id in 0..n {
                self.check_design(id)?;
            }
        } else {
            // Each value of each axis, the other axes at their first value.
            let axes = grid.design_axes();
            let mut stride = 1u64;
            for a in axes.iter().rev() {
                for i in 0..a.values.len() as u64 {
                    self.check_design(i * stride)?;
                }
                stride *= a.values.len() as u64;
            }
        }
        let mut m = self
            .job
            .design_model(0)
            .map_err(|e| SweepError::bad_input(e.to_string()))?;
        for &fp in &self.fp_values_hz {
            m.pedestrian.fp_hz = fp;
            qzs_solver::validate(&m)
                .map_err(|e| SweepError::bad_input(format!("grid.\"{FP_KEY}\" value {fp}: {e}")))?;
        }
        Ok(())
    }

    fn calibrate_runs_per_s(&self, design_id: u64) -> Option<f64> {
        let model = self.job.design_model(design_id).ok()?;
        let t0 = Instant::now();
        let design = catch_unwind(AssertUnwindSafe(|| Design::new(&model)))
            .ok()?
            .ok()?;
        let setup_s = t0.elapsed().as_secs_f64();
        let peds = model.pedestrians_at(&self.fp_values_hz);
        let t1 = Instant::now();
        catch_unwind(AssertUnwindSafe(|| design.run_many(&peds))).ok()?;
        let per_design_s = setup_s + t1.elapsed().as_secs_f64();
        (per_design_s > 0.0).then(|| self.fp_values_hz.len() as f64 / per_design_s)
    }

    fn bytes_per_run(&self) -> f64 {
        BYTES_PER_RUN
    }

    fn bytes_per_chunk(&self) -> f64 {
        BYTES_PER_CHUNK
    }

    fn compute_chunk(
        &self,
        chunk: u64,
        designs: Range<u64>,
        path: &Path,
    ) -> Result<ChunkSummary, SweepError> {
        let outputs: Vec<DesignOutput> = designs
            .into_par_iter()
            .map(|id| self.compute_design(id))
            .collect();
        let mut meta = self.meta.clone();
        meta.extra
            .push(("chunk_index".to_string(), chunk.to_string()));
        qzs_table::write_chunk(path, &self.layout, &outputs, &meta)
            .map_err(|e| table_err(path, e))?;
        Ok(Self::summarize(chunk, &outputs))
    }

    fn chunk_is_valid(&self, path: &Path, designs: Range<u64>) -> bool {
        // The full check (docs/guarantees.md): footer, metadata, row count, every value
        // against the grid and the content checksum. A corrupt data page with an intact
        // footer is found here and recomputed, instead of failing every later reduce; so is
        // a whole file of other designs (one copied from a folder cut into other chunks).
        qzs_table::read_chunk(path, &self.layout)
            .is_ok_and(|d| d.iter().map(|d| d.design_id).eq(designs))
    }

    fn chunk_job_hash(&self, path: &Path) -> Option<String> {
        qzs_table::chunk_metadata(path, "job_hash").ok()
    }

    fn summarize_chunk(&self, chunk: u64, path: &Path) -> Result<ChunkSummary, SweepError> {
        let designs = qzs_table::read_chunk(path, &self.layout).map_err(|e| table_err(path, e))?;
        Ok(Self::summarize(chunk, &designs))
    }

    fn reduce(
        &self,
        chunks: &[PathBuf],
        out_dir: &Path,
        partial: bool,
    ) -> Result<String, SweepError> {
        let mut meta = self.meta.clone();
        if partial {
            meta.extra
                .push(("partial".to_string(), format!("{} chunks", chunks.len())));
        }
        let s = qzs_table::reduce(chunks, out_dir, &self.layout, &meta)
            .map_err(|e| table_err(out_dir, e))?;
        // A complete reduce holds every design of the grid, each once (the ids increase
        // strictly): a chunk that holds other designs than its own cannot go unnoticed.
        let (designs, runs) = (self.design_count(), self.design_count() * self.fp_count());
        if !partial && (s.designs != designs || s.runs != runs) {
            return Err(SweepError::Table {
                path: out_dir.to_path_buf(),
                message: format!(
                    "the chunks hold {} designs and {} runs, the grid {designs} and {runs}: a chunk \
                     file holds other designs than its own (copied from another folder?); remove \
                     the chunk files that differ and run the sweep again",
                    s.designs, s.runs
                ),
            });
        }
        // `[reduce] pareto`: flag the non-dominated feasible designs (no column otherwise).
        let objectives = self.job.reduce_pareto();
        let pareto = if objectives.is_empty() {
            String::new()
        } else {
            let n = qzs_table::mark_pareto(&s.designs_path, objectives)
                .map_err(|e| table_err(&s.designs_path, e))?;
            format!("; {n} non-dominated in {}", objectives.join(", "))
        };
        Ok(format!(
            "wrote runs.parquet ({} rows) and designs.parquet ({} rows) from {} chunks{}{pareto}",
            s.runs,
            s.designs,
            s.chunks,
            if partial { " (partial)" } else { "" }
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const JOB: &str = r#"[pedestrian]
load_model = "force"
[solver]
modes = 2
[grid]
"support.theta0_deg" = [30.0, 45.0]
"pedestrian.fp_hz" = [1.8, 2.2, 2.6]
"support.beta_s" = [0.8, 0.9]
"#;

    #[test]
    fn panics_become_messages() {
        assert_eq!(guarded(|| 3), Ok(3));
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let e = guarded(|| -> u32 { panic!("boom {}", 7) });
        std::panic::set_hook(prev);
        assert_eq!(e, Err("boom 7".to_string()));
    }

    #[test]
    fn designs_chunks_and_failed_rows() {
        let b = QzsBackend::new(Job::parse(JOB, &[]).unwrap());
        b.validate().unwrap();
        assert_eq!((b.design_count(), b.fp_count()), (4, 3));
        // f_p is declared in the middle: run ids interleave (theta0, fp, beta_s).
        let d = b.compute_design(1);
        let ids: Vec<u64> = d.runs.iter().map(|r| r.run_id).collect();
        assert_eq!(ids, vec![1, 3, 5]);
        assert_eq!(
            d.runs.iter().map(|r| r.fp_hz).collect::<Vec<_>>(),
            vec![1.8, 2.2, 2.6]
        );
        assert_eq!(d, b.compute_design(1), "deterministic");

        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("chunk-000000.parquet");
        let s = b.compute_chunk(0, 0..2, &p).unwrap();
        assert_eq!(s.runs, 6);
        assert!(b.chunk_is_valid(&p, 0..2));
        assert!(!b.chunk_is_valid(&p, 2..4), "a chunk of other designs");
        assert_eq!(b.summarize_chunk(0, &p).unwrap(), s);
        // A corrupt data page behind an intact footer: the resume check reads the data
        // and its checksum, where the footer check alone would keep the file.
        let good = std::fs::read(&p).unwrap();
        let footer_len =
            u32::from_le_bytes(good[good.len() - 8..good.len() - 4].try_into().unwrap());
        let data_end = good.len() - 8 - footer_len as usize;
        // Offsets inside the column chunks (here the first ~60 % before the footer; the
        // page index behind them is not data).
        for at in [data_end / 4, data_end / 3, data_end / 2] {
            let mut bad = good.clone();
            bad[at] ^= 0x5a;
            std::fs::write(&p, &bad).unwrap();
            assert!(
                qzs_table::chunk_is_valid(&p, &b.layout),
                "footer intact at {at}"
            );
            assert!(
                !b.chunk_is_valid(&p, 0..2),
                "byte {at} of {data_end} corrupted, not found"
            );
        }
        std::fs::write(&p, &good).unwrap();

        let model = b.job().design_model(2).unwrap();
        let f = b.all_failed(
            2,
            b.compute_design(2).axis_values,
            Some(&model),
            "design: no modes".into(),
        );
        assert_eq!(f.statics.status, Status::Diverged);
        assert_eq!(f.crowd, None, "no [crowd]: no crowd row");
        assert!(f.runs.iter().all(|r| r.result.status == Status::Diverged
            && r.result.error.as_deref() == Some("design: no modes")
            && r.result.speed_m_per_s > 0.0));
        let p2 = dir.path().join("chunk-000001.parquet");
        qzs_table::write_chunk(&p2, &b.layout, &[f], &b.meta).unwrap();
        let s2 = b.summarize_chunk(1, &p2).unwrap();
        assert_eq!((s2.failed, s2.by_status.get("diverged")), (3, Some(&3)));
    }

    /// A design that cannot be built has a `diverged` crowd row when the job checks crowds,
    /// not a missing one (the designs table's crowd columns say why they are empty).
    #[test]
    fn a_failed_design_has_a_diverged_crowd_row() {
        let text = format!("{JOB}[crowd]\ntraffic_class = \"TC3\"\n");
        let b = QzsBackend::new(Job::parse(&text, &[]).unwrap());
        let model = b.job().design_model(0).unwrap();
        for m in [Some(&model), None] {
            let f = b.all_failed(0, vec![], m, "design: no modes".into());
            let c = f.crowd.expect("a crowd row");
            assert_eq!(c.design_status, "diverged");
            assert_eq!(c.traffic_class.as_deref(), Some("TC3"));
            assert!(c.max_acc_m_s2.is_nan() && c.comfort_class.is_none());
            assert_eq!(c.density_p_per_m2.is_nan(), m.is_none());
        }
    }
}
