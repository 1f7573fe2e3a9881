//! The checkpointed search in an output folder: DE generations, each
//! committed as `evaluations/gen-NNNN.parquet` and then recorded in
//! `state.json` (both written atomically), then the local refinement
//! (`evaluations/local.parquet`), then the merged `evaluations.parquet`.
//!
//! Running again in the same folder continues from the last committed
//! generation; since the checkpoint holds the population, its evaluations
//! and the random state bit for bit, the continued search follows the same
//! trajectory as an uninterrupted one. A folder of a different job, settings
//! or problem is refused.

use crate::checkpoint::{self, FolderLock};
use crate::checkpoint::{
    changed, check_format_version, read_state, unreadable, write_state, StoredEval, StoredPoint,
};
use crate::de::{self, DeSettings, DeState, Record};
use crate::error::OptimizeError;
use crate::nelder_mead::{nelder_mead, LocalSettings};
use crate::output;
use crate::problem::{Evaluation, Problem};
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Version of `state.json`.
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// What a search folder belongs to; a mismatch refuses the resume.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    /// The job's canonical hash.
    pub job_hash: String,
    /// Fingerprint of the search settings.
    pub settings: String,
    /// Which problem (`bridge`, or an analytic test problem).
    pub problem: String,
}

/// How to run a search in a folder.
#[derive(Debug, Clone)]
pub struct SearchSpec {
    /// The output folder.
    pub dir: PathBuf,
    /// DE settings.
    pub de: DeSettings,
    /// Local refinement settings.
    pub local: LocalSettings,
    /// Identity recorded in and checked against `state.json`.
    pub identity: Identity,
    /// Key-value metadata of the Parquet files.
    pub metadata: Vec<(String, String)>,
}

/// Phase of the search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Differential evolution.
    Evolution,
    /// Local refinement.
    Local,
}

/// A progress report.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Current phase.
    pub phase: Phase,
    /// DE generations completed.
    pub generations_done: usize,
    /// DE generations in all.
    pub generations: usize,
    /// Evaluations so far (DE and local).
    pub evaluations: u64,
    /// Budget of evaluations (DE and local).
    pub budget: u64,
    /// Best evaluation so far.
    pub best: Option<Evaluation>,
}

/// The result of [`run_search`].
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The best record of the whole search (DE and local), by Deb's rules.
    pub best: Record,
    /// Evaluations in all.
    pub evaluations: u64,
    /// The generation the run continued from, if it resumed a folder.
    pub resumed_at: Option<usize>,
    /// Everything done (false: stopped by the progress callback).
    pub finished: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct StoredRecord {
    generation: usize,
    index: usize,
    #[serde(flatten)]
    point: StoredPoint<StoredEval>,
    /// Human-readable copy (not read back).
    x: Vec<f64>,
    /// Human-readable copy (not read back; null when not finite).
    objective: Option<f64>,
}

impl StoredRecord {
    fn from(r: &Record) -> StoredRecord {
        StoredRecord {
            generation: r.generation,
            index: r.index,
            point: StoredPoint::new(&r.x, &r.eval),
            x: r.x.clone(),
            objective: r.eval.objective.is_finite().then_some(r.eval.objective),
        }
    }
    fn to(&self) -> Record {
        let (x, eval) = self.point.restore();
        Record {
            generation: self.generation,
            index: self.index,
            x,
            eval,
        }
    }
}

/// The DE fields of `state.json`, after the shared ones.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DeFields {
    best: Option<StoredRecord>,
    final_best: Option<StoredRecord>,
}

type Checkpoint = checkpoint::Checkpoint<StoredEval, DeFields>;

/// Path of the checkpoint in a folder.
pub fn state_path(dir: &Path) -> PathBuf {
    dir.join("state.json")
}

/// Path of the committed evaluations of DE generation `g` (counting from 0).
pub fn generation_path(dir: &Path, g: usize) -> PathBuf {
    dir.join("evaluations").join(format!("gen-{g:04}.parquet"))
}

/// Path of the committed evaluations of the local refinement.
pub fn local_path(dir: &Path) -> PathBuf {
    dir.join("evaluations").join("local.parquet")
}

/// Path of the merged evaluation table.
pub fn evaluations_path(dir: &Path) -> PathBuf {
    dir.join("evaluations.parquet")
}

impl Identity {
    /// Refuses the folder `dir` whose checkpoint holds another problem, job hash or settings
    /// (checked in that order).
    pub(crate) fn check(
        &self,
        dir: &Path,
        problem: &str,
        job_hash: &str,
        settings: &str,
    ) -> Result<(), OptimizeError> {
        for (what, stored, current) in [
            ("problem", problem, &self.problem),
            ("job hash", job_hash, &self.job_hash),
            ("[optimize] settings", settings, &self.settings),
        ] {
            if stored != current {
                return Err(changed(dir, what, stored, current));
            }
        }
        Ok(())
    }
}

fn load(dir: &Path, spec: &SearchSpec) -> Result<Option<Checkpoint>, OptimizeError> {
    let Some((path, text)) = read_state(dir)? else {
        return Ok(None);
    };
    // The algorithm and the identity first, from the bare JSON: a folder of another
    // search (NSGA-II) is refused as a changed search, not reported unreadable.
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| unreadable(&path, e.to_string()))?;
    let algorithm = v["algorithm"].as_str().unwrap_or("de");
    if algorithm != "de" {
        return Err(changed(dir, "search algorithm", algorithm, "de"));
    }
    let field = |k: &str| v[k].as_str().unwrap_or("");
    spec.identity
        .check(dir, field("problem"), field("job_hash"), field("settings"))?;
    let c: Checkpoint = serde_json::from_value(v).map_err(|e| unreadable(&path, e.to_string()))?;
    check_format_version(dir, c.format_version, CHECKPOINT_FORMAT_VERSION)?;
    Ok(Some(c))
}

fn save(
    spec: &SearchSpec,
    state: &DeState,
    final_best: Option<&Record>,
) -> Result<(), OptimizeError> {
    let c = Checkpoint::new(
        CHECKPOINT_FORMAT_VERSION,
        None,
        &spec.identity,
        final_best.is_some(),
        &state.evolution,
        DeFields {
            best: state.best.as_ref().map(StoredRecord::from),
            final_best: final_best.map(StoredRecord::from),
        },
    );
    write_state(&spec.dir, &c)
}

fn restore(c: &Checkpoint) -> DeState {
    DeState {
        evolution: c.evolution(),
        best: c.search.best.as_ref().map(StoredRecord::to),
    }
}

/// Writes `evaluations.parquet`: the generation files and the local steps, merged.
fn merge_evaluations(
    spec: &SearchSpec,
    generations: usize,
    var_cols: &[String],
) -> Result<u64, OptimizeError> {
    let dir = &spec.dir;
    let parts = parts(dir, generations);
    Ok(qzs_table::concat_frames(
        &evaluations_path(dir),
        &parts,
        Vec::new(),
        &output::with_variables(&spec.metadata, var_cols),
    )?)
}

/// The merged parts in order: every DE generation, then the local refinement.
fn parts(dir: &Path, generations: usize) -> Vec<PathBuf> {
    let mut p: Vec<PathBuf> = (0..generations).map(|g| generation_path(dir, g)).collect();
    p.push(local_path(dir));
    p
}

/// Runs (or continues) the search of `problem` in `spec.dir`, in the current
/// rayon pool. `progress` is called after each generation and local step; it
/// may stop the search after a generation (`ControlFlow::Break`), leaving a
/// folder that a later call continues. `lock` is the folder's ([`lock_folder`](crate::lock_folder)
/// of `spec.dir`), held by the caller until its last output is written.
pub fn run_search<P: Problem + ?Sized>(
    problem: &P,
    spec: &SearchSpec,
    lock: &FolderLock,
    progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
) -> Result<Outcome, OptimizeError> {
    let dir = &spec.dir;
    let var_cols = problem.variable_names();
    let derived = problem.derived_names();
    let gens = spec.de.generations;
    let budget = (spec.de.population * gens + spec.local.max_evaluations) as u64;
    let stored = checkpoint::open(dir, lock, || load(dir, spec))?;
    let resumed_at = stored.as_ref().map(|c| c.generations_done);

    if let Some(c) = &stored {
        if let Some(fb) = &c.search.final_best {
            qzs_table::row_count(&local_path(dir))?;
            merge_evaluations(spec, gens, &var_cols)?;
            let best = fb.to();
            let _ = progress(&Progress {
                phase: Phase::Local,
                generations_done: gens,
                generations: gens,
                evaluations: c.evaluations,
                budget,
                best: Some(best.eval.clone()),
            });
            return Ok(Outcome {
                best,
                evaluations: c.evaluations,
                resumed_at,
                finished: true,
            });
        }
    }
    let mut state = match &stored {
        Some(c) => restore(c),
        None => DeState::new(&spec.de),
    };
    // Files past the checkpoint were written by an interrupted run: they will be rewritten.
    for g in state.evolution.generations_done..gens {
        let _ = std::fs::remove_file(generation_path(dir, g));
    }
    let _ = std::fs::remove_file(local_path(dir));
    let report =
        |state: &DeState, phase: Phase, evaluations: u64, best: Option<&Evaluation>| Progress {
            phase,
            generations_done: state.evolution.generations_done,
            generations: gens,
            evaluations,
            budget,
            best: best.cloned(),
        };

    if progress(&report(
        &state,
        Phase::Evolution,
        state.evolution.evaluations,
        state.best.as_ref().map(|b| &b.eval),
    ))
    .is_break()
    {
        return Ok(Outcome {
            best: state.best.clone().unwrap_or_else(|| empty_record(problem)),
            evaluations: state.evolution.evaluations,
            resumed_at,
            finished: false,
        });
    }
    while !state.finished(&spec.de) {
        let g = state.evolution.generations_done;
        let records = de::generation(problem, &spec.de, &mut state);
        output::write_records(
            &generation_path(dir, g),
            &var_cols,
            &derived,
            &records,
            &spec.metadata,
        )?;
        save(spec, &state, None)?;
        let p = report(
            &state,
            Phase::Evolution,
            state.evolution.evaluations,
            state.best.as_ref().map(|b| &b.eval),
        );
        if progress(&p).is_break() && !state.finished(&spec.de) {
            return Ok(Outcome {
                best: state.best.clone().expect("a generation was evaluated"),
                evaluations: state.evolution.evaluations,
                resumed_at,
                finished: false,
            });
        }
    }

    let de_best = state.best.clone().expect("at least one generation");
    let de_evals = state.evolution.evaluations;
    let local = {
        let mut on_step = |n: usize, best: &Evaluation| {
            let b = if best.deb_cmp(&de_best.eval).is_lt() {
                best
            } else {
                &de_best.eval
            };
            let _ = progress(&report(&state, Phase::Local, de_evals + n as u64, Some(b)));
        };
        nelder_mead(problem, &spec.local, &de_best, gens, &mut on_step)
    };
    output::write_records(
        &local_path(dir),
        &var_cols,
        &derived,
        &local,
        &spec.metadata,
    )?;
    let mut best = de_best;
    for r in &local {
        if r.eval.deb_cmp(&best.eval).is_lt() {
            best = r.clone();
        }
    }
    state.evolution.evaluations += local.len() as u64;
    save(spec, &state, Some(&best))?;
    merge_evaluations(spec, gens, &var_cols)?;
    let _ = progress(&report(
        &state,
        Phase::Local,
        state.evolution.evaluations,
        Some(&best.eval),
    ));
    Ok(Outcome {
        best,
        evaluations: state.evolution.evaluations,
        resumed_at,
        finished: true,
    })
}

fn empty_record<P: Problem + ?Sized>(problem: &P) -> Record {
    Record {
        generation: 0,
        index: 0,
        x: vec![f64::NAN; problem.dim()],
        eval: Evaluation {
            objective: f64::NAN,
            feasible: false,
            violation: f64::INFINITY,
            status: "not_evaluated".into(),
            derived: Vec::new(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`run_search`] holding the folder's lock for the call.
    fn locked_run_search<P: Problem + ?Sized>(
        p: &P,
        s: &SearchSpec,
        progress: &mut dyn FnMut(&Progress) -> ControlFlow<()>,
    ) -> Result<Outcome, OptimizeError> {
        run_search(p, s, &crate::lock_folder(&s.dir)?, progress)
    }
    use crate::test_problems::{TestFunction, TestProblem};

    fn spec(dir: &Path, seed: u64) -> SearchSpec {
        SearchSpec {
            dir: dir.to_path_buf(),
            de: DeSettings {
                population: 12,
                generations: 25,
                seed,
                ..DeSettings::default()
            },
            local: LocalSettings {
                max_evaluations: 60,
                ..LocalSettings::default()
            },
            identity: Identity {
                job_hash: "h".into(),
                settings: format!("s{seed}"),
                problem: "test".into(),
            },
            metadata: vec![],
        }
    }

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    /// A progress callback that stops the search once `generations` generations are done.
    fn stop_after(generations: usize) -> impl FnMut(&Progress) -> ControlFlow<()> {
        move |pr| {
            if pr.generations_done >= generations {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        }
    }

    fn bits(r: &Record) -> (Vec<u64>, u64) {
        (
            r.x.iter().map(|v| v.to_bits()).collect(),
            r.eval.objective.to_bits(),
        )
    }

    #[test]
    fn converges_on_shifted_rosenbrock() {
        let d = tempfile::tempdir().unwrap();
        let p = TestProblem::new(TestFunction::Rosenbrock, 3);
        let mut s = spec(d.path(), 1);
        s.de.population = 30;
        s.de.generations = 60;
        s.local.max_evaluations = 400;
        s.local.tolerance = 1e-10;
        let o = locked_run_search(&p, &s, &mut |_| ControlFlow::Continue(())).unwrap();
        assert!(o.finished);
        assert!(o.best.eval.objective < 1e-6, "{}", o.best.eval.objective);
        let m = p.minimizer();
        assert!(
            o.best.x.iter().zip(&m).all(|(a, b)| (a - b).abs() < 1e-2),
            "{:?}",
            o.best.x
        );
        let rows = qzs_table::row_count(&evaluations_path(d.path())).unwrap();
        assert_eq!(rows, o.evaluations);
    }

    #[test]
    fn same_seed_same_result_on_one_and_two_threads() {
        let p = TestProblem::new(TestFunction::Rastrigin, 3);
        let d1 = tempfile::tempdir().unwrap();
        let d2 = tempfile::tempdir().unwrap();
        let o1 = in_pool(1, || {
            locked_run_search(&p, &spec(d1.path(), 5), &mut |_| ControlFlow::Continue(())).unwrap()
        });
        let o2 = in_pool(2, || {
            locked_run_search(&p, &spec(d2.path(), 5), &mut |_| ControlFlow::Continue(())).unwrap()
        });
        assert_eq!(bits(&o1.best), bits(&o2.best));
        assert_eq!(o1.evaluations, o2.evaluations);
        let s1 = std::fs::read_to_string(state_path(d1.path())).unwrap();
        let s2 = std::fs::read_to_string(state_path(d2.path())).unwrap();
        assert_eq!(s1, s2, "checkpoints identical");
        let d3 = tempfile::tempdir().unwrap();
        let o3 =
            locked_run_search(&p, &spec(d3.path(), 6), &mut |_| ControlFlow::Continue(())).unwrap();
        assert_ne!(
            bits(&o1.best),
            bits(&o3.best),
            "another seed, another trajectory"
        );
    }

    #[test]
    fn interrupted_then_resumed_equals_uninterrupted() {
        let p = TestProblem::new(TestFunction::Rosenbrock, 2);
        let whole = tempfile::tempdir().unwrap();
        let o_whole = locked_run_search(&p, &spec(whole.path(), 3), &mut |_| {
            ControlFlow::Continue(())
        })
        .unwrap();

        let cut = tempfile::tempdir().unwrap();
        let s = spec(cut.path(), 3);
        let o1 = locked_run_search(&p, &s, &mut stop_after(7)).unwrap();
        assert!(!o1.finished);
        // Simulate a crash after the generation file but before its checkpoint, and a stale temp file.
        std::fs::write(generation_path(cut.path(), 7), b"garbage").unwrap();
        std::fs::write(cut.path().join("state.json.tmp"), b"{").unwrap();
        let o2 = locked_run_search(&p, &s, &mut stop_after(15)).unwrap();
        assert_eq!(o2.resumed_at, Some(7));
        assert!(!o2.finished);
        let o3 = locked_run_search(&p, &s, &mut |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(o3.resumed_at, Some(15));
        assert!(o3.finished);
        assert_eq!(bits(&o3.best), bits(&o_whole.best));
        assert_eq!(o3.evaluations, o_whole.evaluations);
        assert!(!cut.path().join("state.json.tmp").exists());
        assert_eq!(
            std::fs::read(evaluations_path(cut.path())).unwrap(),
            std::fs::read(evaluations_path(whole.path())).unwrap(),
            "same rows, no duplicates"
        );
        // A finished folder returns the stored result.
        let o4 = locked_run_search(&p, &s, &mut |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(bits(&o4.best), bits(&o_whole.best));
    }

    #[test]
    fn a_changed_job_or_setting_is_refused() {
        let p = TestProblem::new(TestFunction::Sphere, 2);
        let d = tempfile::tempdir().unwrap();
        let mut s = spec(d.path(), 1);
        s.de.generations = 2;
        locked_run_search(&p, &s, &mut |_| ControlFlow::Continue(())).unwrap();
        let mut s2 = s.clone();
        s2.identity.job_hash = "other".into();
        assert!(
            matches!(locked_run_search(&p, &s2, &mut |_| ControlFlow::Continue(())), Err(OptimizeError::Changed { what, .. }) if what == "job hash")
        );
        let mut s3 = s.clone();
        s3.identity.settings = "other".into();
        assert!(matches!(
            locked_run_search(&p, &s3, &mut |_| ControlFlow::Continue(())),
            Err(OptimizeError::Changed { .. })
        ));
    }
}
