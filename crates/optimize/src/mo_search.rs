//! The checkpointed NSGA-II search in an output folder, like
//! [`crate::search`]: every generation is committed as
//! `evaluations/gen-NNNN.parquet` and then recorded in `state.json` (both
//! written atomically); at the end `evaluations.parquet` (every evaluation,
//! its rank and its `pareto` flag), `pareto.parquet` (the non-dominated
//! feasible set) and `history.parquet` (the hypervolume per generation).
//!
//! Running again in the same folder continues from the last committed
//! generation on the same trajectory (the checkpoint holds the population,
//! its ranks and crowding distances, the archive and the random state bit for
//! bit); a folder of another job, settings or problem is refused.

use crate::checkpoint::{self, FolderLock};
use crate::checkpoint::{
    bits, changed, check_format_version, read_state, unbits, unreadable, write_state,
    StoredMultiEval, StoredPoint,
};
use crate::error::OptimizeError;
use crate::nsga2::{self, MultiProblem, MultiRecord, Nsga2Settings, Nsga2State};
use crate::search::{evaluations_path, generation_path, Identity};
use arrow_array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt32Array, UInt64Array};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Version of the layout of the NSGA-II tables (`evaluations.parquet` with `rank` and
/// `pareto`, `pareto.parquet`, `history.parquet`).
pub const MO_SCHEMA_VERSION: u32 = 1;

/// Version of the NSGA-II `state.json`.
pub const MO_CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// How the hypervolume is computed (written into `history.parquet`'s metadata).
pub const HYPERVOLUME_METHOD: &str = "exact: a sweep in 2-D; slicing along the last objective (HSO, While et al. 2006) in 3-D and 4-D";

/// How the default reference point is chosen (written into the metadata).
pub const REFERENCE_RULE: &str = "per objective: the largest feasible value of the first generation with a feasible evaluation, plus a tenth of that generation's range (a tenth of the value, or 1, if the range is 0); fixed for the whole search";

/// How to run a multi-objective search in a folder.
#[derive(Debug, Clone)]
pub struct MoSpec {
    /// The output folder.
    pub dir: PathBuf,
    /// NSGA-II settings.
    pub nsga: Nsga2Settings,
    /// Identity recorded in and checked against `state.json`.
    pub identity: Identity,
    /// Key-value metadata of the Parquet files.
    pub metadata: Vec<(String, String)>,
}

/// A progress report, after each generation.
#[derive(Debug, Clone)]
pub struct MoProgress {
    /// Generations completed.
    pub generations_done: usize,
    /// Generations in all.
    pub generations: usize,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Budget of evaluations.
    pub budget: u64,
    /// Size of the non-dominated feasible set so far.
    pub front_size: usize,
    /// Hypervolume of that set (NaN before a feasible evaluation).
    pub hypervolume: f64,
}

/// The result of [`run_mo_search`].
#[derive(Debug, Clone)]
pub struct MoOutcome {
    /// The non-dominated feasible set, sorted by the objectives (lexicographically).
    pub pareto: Vec<MultiRecord>,
    /// Evaluations in all.
    pub evaluations: u64,
    /// The generation the run continued from, if it resumed a folder.
    pub resumed_at: Option<usize>,
    /// Everything done (false: stopped by the progress callback).
    pub finished: bool,
    /// The hypervolume reference point, if set.
    pub reference: Option<Vec<f64>>,
    /// Hypervolume after each generation.
    pub hypervolume: Vec<f64>,
}

/// Path of the Pareto set.
pub fn pareto_path(dir: &Path) -> PathBuf {
    dir.join("pareto.parquet")
}

/// Path of the hypervolume history.
pub fn history_path(dir: &Path) -> PathBuf {
    dir.join("history.parquet")
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct StoredRecord {
    generation: usize,
    index: usize,
    rank: usize,
    #[serde(flatten)]
    point: StoredPoint<StoredMultiEval>,
}

impl StoredRecord {
    fn from(r: &MultiRecord) -> StoredRecord {
        StoredRecord {
            generation: r.generation,
            index: r.index,
            rank: r.rank,
            point: StoredPoint::new(&r.x, &r.eval),
        }
    }
    fn to(&self) -> MultiRecord {
        let (x, eval) = self.point.restore();
        MultiRecord {
            generation: self.generation,
            index: self.index,
            rank: self.rank,
            x,
            eval,
        }
    }
}

/// The NSGA-II fields of `state.json`, after the shared ones.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Nsga2Fields {
    rank: Vec<usize>,
    crowding_bits: Vec<u64>,
    archive: Vec<StoredRecord>,
    reference_bits: Option<Vec<u64>>,
    hypervolume_bits: Vec<u64>,
    /// Human-readable copies (not read back).
    reference_point: Option<Vec<f64>>,
    hypervolume: Vec<Option<f64>>,
}

type Checkpoint = checkpoint::Checkpoint<StoredMultiEval, Nsga2Fields>;

fn load(spec: &MoSpec) -> Result<Option<Checkpoint>, OptimizeError> {
    let dir = &spec.dir;
    let Some((path, text)) = read_state(dir)? else {
        return Ok(None);
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| unreadable(&path, e.to_string()))?;
    let field = |k: &str| v[k].as_str().unwrap_or("");
    let algorithm = v["algorithm"].as_str().unwrap_or("de");
    if algorithm != "nsga2" {
        return Err(changed(dir, "search algorithm", algorithm, "nsga2"));
    }
    spec.identity
        .check(dir, field("problem"), field("job_hash"), field("settings"))?;
    let c: Checkpoint = serde_json::from_value(v).map_err(|e| unreadable(&path, e.to_string()))?;
    check_format_version(dir, c.format_version, MO_CHECKPOINT_FORMAT_VERSION)?;
    Ok(Some(c))
}

fn save(spec: &MoSpec, state: &Nsga2State, done: bool) -> Result<(), OptimizeError> {
    let c = Checkpoint::new(
        MO_CHECKPOINT_FORMAT_VERSION,
        Some("nsga2"),
        &spec.identity,
        done,
        &state.evolution,
        Nsga2Fields {
            rank: state.rank.clone(),
            crowding_bits: bits(&state.crowding),
            archive: state.archive.iter().map(StoredRecord::from).collect(),
            reference_bits: state.reference.as_ref().map(|r| bits(r)),
            hypervolume_bits: bits(&state.hypervolume),
            reference_point: state.reference.clone(),
            hypervolume: state
                .hypervolume
                .iter()
                .map(|h| h.is_finite().then_some(*h))
                .collect(),
        },
    );
    write_state(&spec.dir, &c)
}

fn restore(c: &Checkpoint) -> Nsga2State {
    let f = &c.search;
    Nsga2State {
        evolution: c.evolution(),
        rank: f.rank.clone(),
        crowding: unbits(&f.crowding_bits),
        archive: f.archive.iter().map(StoredRecord::to).collect(),
        reference: f.reference_bits.as_ref().map(|r| unbits(r)),
        hypervolume: unbits(&f.hypervolume_bits),
    }
}

/// Names of the columns of a record table: variables, derived values (those not named like a
/// variable or an objective), objectives.
struct Columns {
    vars: Vec<String>,
    derived: Vec<(usize, String)>,
    objectives: Vec<String>,
}

impl Columns {
    fn of<P: MultiProblem + ?Sized>(p: &P) -> Columns {
        let vars = p.variable_names();
        let objectives = p.objective_names();
        let derived = p
            .derived_names()
            .into_iter()
            .enumerate()
            .filter(|(_, d)| !vars.contains(d) && !objectives.contains(d))
            .collect();
        Columns {
            vars,
            derived,
            objectives,
        }
    }

    fn build(&self, records: &[MultiRecord], with_rank: bool) -> Vec<(String, ArrayRef)> {
        let f64col = |f: &dyn Fn(&MultiRecord) -> f64| -> ArrayRef {
            Arc::new(Float64Array::from_iter_values(records.iter().map(f)))
        };
        let mut cols: Vec<(String, ArrayRef)> = vec![
            (
                "generation".into(),
                Arc::new(UInt32Array::from_iter_values(
                    records.iter().map(|r| r.generation as u32),
                )),
            ),
            (
                "index".into(),
                Arc::new(UInt32Array::from_iter_values(
                    records.iter().map(|r| r.index as u32),
                )),
            ),
        ];
        for (j, n) in self.vars.iter().enumerate() {
            cols.push((n.clone(), f64col(&|r| r.x[j])));
        }
        for (i, n) in &self.derived {
            cols.push((
                n.clone(),
                f64col(&|r| r.eval.derived.get(*i).copied().unwrap_or(f64::NAN)),
            ));
        }
        for (k, n) in self.objectives.iter().enumerate() {
            cols.push((n.clone(), f64col(&|r| r.eval.objectives[k])));
        }
        cols.push(("violation".into(), f64col(&|r| r.eval.violation)));
        cols.push((
            "feasible".into(),
            Arc::new(BooleanArray::from(
                records.iter().map(|r| r.eval.feasible).collect::<Vec<_>>(),
            )),
        ));
        cols.push((
            "status".into(),
            Arc::new(StringArray::from_iter_values(
                records.iter().map(|r| r.eval.status.as_str()),
            )),
        ));
        if with_rank {
            cols.push((
                "rank".into(),
                Arc::new(UInt32Array::from_iter_values(
                    records.iter().map(|r| r.rank as u32),
                )),
            ));
        }
        cols
    }
}

fn sorted_front(archive: &[MultiRecord]) -> Vec<MultiRecord> {
    let mut p = archive.to_vec();
    p.sort_by(|a, b| {
        for (x, y) in a.eval.objectives.iter().zip(&b.eval.objectives) {
            match x.total_cmp(y) {
                std::cmp::Ordering::Equal => continue,
                o => return o,
            }
        }
        (a.generation, a.index).cmp(&(b.generation, b.index))
    });
    p
}

fn finish_outputs<P: MultiProblem + ?Sized>(
    problem: &P,
    spec: &MoSpec,
    state: &Nsga2State,
) -> Result<(), OptimizeError> {
    let dir = &spec.dir;
    let cols = Columns::of(problem);
    let gens = state.evolution.generations_done;
    let parts: Vec<PathBuf> = (0..gens).map(|g| generation_path(dir, g)).collect();
    let in_front: HashSet<(usize, usize)> = state
        .archive
        .iter()
        .map(|a| (a.generation, a.index))
        .collect();
    let mut flags = Vec::new();
    for p in &parts {
        let f = qzs_table::read_frame(p)?;
        let g = f.f64("generation").unwrap_or_default();
        let i = f.f64("index").unwrap_or_default();
        flags.extend(
            g.iter()
                .zip(&i)
                .map(|(g, i)| in_front.contains(&(*g as usize, *i as usize))),
        );
    }
    let objectives = serde_json::to_string(&cols.objectives).expect("strings serialize");
    let reference = serde_json::to_string(&state.reference).expect("numbers serialize");
    let mut meta = spec.metadata.clone();
    meta.push(("algorithm".into(), "nsga2".into()));
    meta.push(("objectives".into(), objectives));
    let meta = crate::output::with_variables(&meta, &cols.vars);
    let mut eval_meta = meta.clone();
    eval_meta.push(("table".into(), "evaluations".into()));
    qzs_table::concat_frames(
        &evaluations_path(dir),
        &parts,
        vec![(
            qzs_table::PARETO_COLUMN.to_string(),
            Arc::new(BooleanArray::from(flags)) as ArrayRef,
        )],
        &eval_meta,
    )?;
    let mut pareto_meta = meta.clone();
    pareto_meta.push(("table".into(), "pareto".into()));
    let front = sorted_front(&state.archive);
    qzs_table::write_frame(&pareto_path(dir), cols.build(&front, false), &pareto_meta)?;
    let mut hist_meta = meta;
    hist_meta.push(("table".into(), "history".into()));
    hist_meta.push(("reference_point".into(), reference));
    hist_meta.push(("hypervolume_method".into(), HYPERVOLUME_METHOD.into()));
    hist_meta.push((
        "reference_rule".into(),
        if spec.nsga.reference_point.is_some() {
            "given: [optimize] reference_point".into()
        } else {
            REFERENCE_RULE.into()
        },
    ));
    let n = state.hypervolume.len();
    let pop = spec.nsga.population as u64;
    let hist: Vec<(String, ArrayRef)> = vec![
        (
            "generation".into(),
            Arc::new(UInt32Array::from_iter_values((0..n).map(|g| g as u32))),
        ),
        (
            "evaluations".into(),
            Arc::new(UInt64Array::from_iter_values(
                (0..n).map(|g| (g as u64 + 1) * pop),
            )),
        ),
        (
            "hypervolume".into(),
            Arc::new(Float64Array::from(
                state
                    .hypervolume
                    .iter()
                    .map(|h| h.is_finite().then_some(*h))
                    .collect::<Vec<_>>(),
            )),
        ),
    ];
    Ok(qzs_table::write_frame(
        &history_path(dir),
        hist,
        &hist_meta,
    )?)
}

/// Runs (or continues) the NSGA-II search of `problem` in `spec.dir`, in the current rayon
/// pool. `progress` is called after each generation; it may stop the search
/// (`ControlFlow::Break`), leaving a folder that a later call continues. `lock` is the
/// folder's ([`lock_folder`](crate::lock_folder) of `spec.dir`), held by the caller until its
/// last output is written.
pub fn run_mo_search<P: MultiProblem + ?Sized>(
    problem: &P,
    spec: &MoSpec,
    lock: &FolderLock,
    progress: &mut dyn FnMut(&MoProgress) -> ControlFlow<()>,
) -> Result<MoOutcome, OptimizeError> {
    let dir = &spec.dir;
    let cols = Columns::of(problem);
    let gens = spec.nsga.generations;
    let budget = (spec.nsga.population * gens) as u64;
    let stored = checkpoint::open(dir, lock, || load(spec))?;
    let resumed_at = stored.as_ref().map(|c| c.generations_done);
    let mut state = match &stored {
        Some(c) => restore(c),
        None => Nsga2State::new(&spec.nsga),
    };
    let done_before = stored.as_ref().is_some_and(|c| c.phase == "done");
    // Files past the checkpoint were written by an interrupted run: they will be rewritten.
    for g in state.evolution.generations_done..gens.max(state.evolution.generations_done + 1) {
        let _ = std::fs::remove_file(generation_path(dir, g));
    }
    let outcome = |state: &Nsga2State, finished: bool| MoOutcome {
        pareto: sorted_front(&state.archive),
        evaluations: state.evolution.evaluations,
        resumed_at,
        finished,
        reference: state.reference.clone(),
        hypervolume: state.hypervolume.clone(),
    };
    let report = |state: &Nsga2State| MoProgress {
        generations_done: state.evolution.generations_done,
        generations: gens,
        evaluations: state.evolution.evaluations,
        budget,
        front_size: state.archive.len(),
        hypervolume: state.hypervolume.last().copied().unwrap_or(f64::NAN),
    };
    if !done_before {
        if progress(&report(&state)).is_break() {
            return Ok(outcome(&state, false));
        }
        while !state.finished(&spec.nsga) {
            let g = state.evolution.generations_done;
            let records = nsga2::generation(problem, &spec.nsga, &mut state);
            let mut meta = spec.metadata.clone();
            meta.push(("generation".into(), g.to_string()));
            qzs_table::write_frame(&generation_path(dir, g), cols.build(&records, true), &meta)?;
            save(spec, &state, false)?;
            if progress(&report(&state)).is_break() && !state.finished(&spec.nsga) {
                return Ok(outcome(&state, false));
            }
        }
    }
    finish_outputs(problem, spec, &state)?;
    if !done_before {
        save(spec, &state, true)?;
    }
    let _ = progress(&report(&state));
    Ok(outcome(&state, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`run_mo_search`] holding the folder's lock for the call.
    fn locked_run_mo_search<P: MultiProblem + ?Sized>(
        p: &P,
        s: &MoSpec,
        progress: &mut dyn FnMut(&MoProgress) -> ControlFlow<()>,
    ) -> Result<MoOutcome, OptimizeError> {
        run_mo_search(p, s, &crate::lock_folder(&s.dir)?, progress)
    }
    use crate::test_problems::{igd, Zdt, ZdtProblem};

    fn spec(dir: &Path, nsga: Nsga2Settings) -> MoSpec {
        MoSpec {
            dir: dir.to_path_buf(),
            identity: Identity {
                job_hash: "h".into(),
                settings: format!("{nsga:?}"),
                problem: "zdt".into(),
            },
            nsga,
            metadata: vec![],
        }
    }

    fn zdt_settings() -> Nsga2Settings {
        Nsga2Settings {
            population: 100,
            generations: 200,
            seed: 1,
            ..Default::default()
        }
    }

    fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(f)
    }

    fn front_igd(which: Zdt, o: &MoOutcome) -> f64 {
        let p = ZdtProblem::new(which, 30);
        let found: Vec<Vec<f64>> = o.pareto.iter().map(|r| r.eval.objectives.clone()).collect();
        igd(&p.front(1000), &found)
    }

    #[test]
    fn zdt1_and_zdt2_reach_the_analytic_front() {
        for which in [Zdt::Zdt1, Zdt::Zdt2] {
            let d = tempfile::tempdir().unwrap();
            let p = ZdtProblem::new(which, 30);
            let o = locked_run_mo_search(&p, &spec(d.path(), zdt_settings()), &mut |_| {
                ControlFlow::Continue(())
            })
            .unwrap();
            let igd = front_igd(which, &o);
            eprintln!(
                "{which:?}: IGD {igd:.5}, {} points, hypervolume {:?} at reference {:?}",
                o.pareto.len(),
                o.hypervolume.last(),
                o.reference
            );
            assert!(igd < 0.01, "{which:?}: IGD {igd}");
            let hv = &o.hypervolume;
            assert!(
                hv.windows(2).all(|w| w[1] >= w[0]),
                "archive hypervolume never falls"
            );
            for f in ["evaluations.parquet", "pareto.parquet", "history.parquet"] {
                assert!(d.path().join(f).exists(), "{f}");
            }
            let e = qzs_table::read_frame(&evaluations_path(d.path())).unwrap();
            assert_eq!(e.rows(), 100 * 200);
            let flags = e.bool("pareto").unwrap();
            assert_eq!(
                flags.iter().filter(|f| **f == Some(true)).count(),
                o.pareto.len()
            );
            let h = qzs_table::read_frame(&history_path(d.path())).unwrap();
            assert_eq!(h.rows(), 200);
            assert!(h.meta("reference_point").unwrap().starts_with('['));
        }
    }

    #[test]
    fn one_and_two_threads_and_an_interruption_give_the_same_bits() {
        let s = Nsga2Settings {
            population: 40,
            generations: 30,
            seed: 7,
            ..Default::default()
        };
        let p = ZdtProblem::new(Zdt::Zdt1, 30);
        let d1 = tempfile::tempdir().unwrap();
        let d2 = tempfile::tempdir().unwrap();
        in_pool(1, || {
            locked_run_mo_search(&p, &spec(d1.path(), s.clone()), &mut |_| {
                ControlFlow::Continue(())
            })
            .unwrap()
        });
        in_pool(2, || {
            locked_run_mo_search(&p, &spec(d2.path(), s.clone()), &mut |_| {
                ControlFlow::Continue(())
            })
            .unwrap()
        });
        let d3 = tempfile::tempdir().unwrap();
        let sp = spec(d3.path(), s.clone());
        let o = locked_run_mo_search(&p, &sp, &mut |pr| {
            if pr.generations_done >= 11 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert!(!o.finished);
        std::fs::write(generation_path(d3.path(), 11), b"garbage").unwrap();
        std::fs::write(d3.path().join("state.json.tmp"), b"{").unwrap();
        let o = in_pool(2, || {
            locked_run_mo_search(&p, &sp, &mut |_| ControlFlow::Continue(()))
        })
        .unwrap();
        assert_eq!(o.resumed_at, Some(11));
        for f in [
            "state.json",
            "evaluations.parquet",
            "pareto.parquet",
            "history.parquet",
        ] {
            let a = std::fs::read(d1.path().join(f)).unwrap();
            assert_eq!(
                a,
                std::fs::read(d2.path().join(f)).unwrap(),
                "{f}: 1 vs 2 threads"
            );
            assert_eq!(a, std::fs::read(d3.path().join(f)).unwrap(), "{f}: resumed");
        }
        // A finished folder gives the same result again; another seed another one; another
        // setting is refused.
        let again = locked_run_mo_search(&p, &sp, &mut |_| ControlFlow::Continue(())).unwrap();
        assert_eq!(again.pareto, o.pareto);
        let mut other = sp.clone();
        other.identity.settings = "x".into();
        assert!(matches!(
            locked_run_mo_search(&p, &other, &mut |_| ControlFlow::Continue(())),
            Err(OptimizeError::Changed { .. })
        ));
    }
}
