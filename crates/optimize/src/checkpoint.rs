//! What the checkpoints (`state.json`) of both searches share: floats stored bit
//! for bit, the stored evaluation, the fields every checkpoint starts with, and
//! the file handling and checks of a resume.
//!
//! The single-objective (DE) and the NSGA-II checkpoint differ only in their
//! evaluations' objective field (`objective_bits` or `objectives_bits`), the
//! `algorithm` field (written by NSGA-II only) and the fields that follow the
//! shared ones ([`Checkpoint::search`]).

use crate::error::OptimizeError;
use crate::evolution::Evolution;
use crate::nsga2::MultiEvaluation;
use crate::problem::Evaluation;
use crate::rng::Rng;
use crate::search::{generation_path, state_path, Identity};
use qzs_table::lock::{FileLock, TryLock};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The bit patterns of `v` (a checkpoint stores floats bit for bit).
pub(crate) fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// The floats of the bit patterns `v`.
pub(crate) fn unbits(v: &[u64]) -> Vec<f64> {
    v.iter().map(|b| f64::from_bits(*b)).collect()
}

/// A value a checkpoint stores bit for bit, as its `Stored` form.
pub(crate) trait BitExact: Sized {
    /// The form in `state.json`.
    type Stored: Serialize + DeserializeOwned;
    /// The stored form of `self`.
    fn store(&self) -> Self::Stored;
    /// The value of a stored form (bit for bit the value stored).
    fn restore(stored: &Self::Stored) -> Self;
}

impl BitExact for f64 {
    type Stored = u64;
    fn store(&self) -> u64 {
        self.to_bits()
    }
    fn restore(stored: &u64) -> f64 {
        f64::from_bits(*stored)
    }
}

impl BitExact for Vec<f64> {
    type Stored = Vec<u64>;
    fn store(&self) -> Vec<u64> {
        bits(self)
    }
    fn restore(stored: &Vec<u64>) -> Vec<f64> {
        unbits(stored)
    }
}

/// Declares the stored form `$stored` of the evaluation type `$eval`, whose objective
/// field `$objective` (of type `$ty`) is stored as `$bits`; the other fields (feasible,
/// violation, status, derived values) are the same in every evaluation type.
macro_rules! stored_evaluation {
    ($(#[$doc:meta])* $stored:ident for $eval:ident { $objective:ident: $ty:ty => $bits:ident }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Serialize, Deserialize)]
        pub(crate) struct $stored {
            $bits: <$ty as BitExact>::Stored,
            feasible: bool,
            violation_bits: u64,
            status: String,
            derived_bits: Vec<u64>,
        }

        impl BitExact for $eval {
            type Stored = $stored;
            fn store(&self) -> $stored {
                $stored {
                    $bits: self.$objective.store(),
                    feasible: self.feasible,
                    violation_bits: self.violation.to_bits(),
                    status: self.status.clone(),
                    derived_bits: bits(&self.derived),
                }
            }
            fn restore(s: &$stored) -> $eval {
                $eval {
                    $objective: <$ty>::restore(&s.$bits),
                    feasible: s.feasible,
                    violation: f64::from_bits(s.violation_bits),
                    status: s.status.clone(),
                    derived: unbits(&s.derived_bits),
                }
            }
        }
    };
}

stored_evaluation!(
    /// A single-objective evaluation in `state.json`.
    StoredEval for Evaluation { objective: f64 => objective_bits }
);

stored_evaluation!(
    /// A multi-objective evaluation in `state.json`.
    StoredMultiEval for MultiEvaluation { objectives: Vec<f64> => objectives_bits }
);

/// A point and its evaluation in `state.json`, bit for bit (flattened into each search's
/// stored record).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct StoredPoint<S> {
    x_bits: Vec<u64>,
    eval: S,
}

impl<S> StoredPoint<S> {
    /// The stored form of the point `x` and its evaluation.
    pub fn new<E: BitExact<Stored = S>>(x: &[f64], eval: &E) -> StoredPoint<S> {
        StoredPoint {
            x_bits: bits(x),
            eval: eval.store(),
        }
    }

    /// The point and its evaluation stored.
    pub fn restore<E: BitExact<Stored = S>>(&self) -> (Vec<f64>, E) {
        (unbits(&self.x_bits), E::restore(&self.eval))
    }
}

/// A checkpoint: what the folder belongs to and the [`Evolution`] of the search (with
/// evaluations stored as `S`), bit for bit, then the search's own fields `T` (at the top
/// level of `state.json`, after the shared ones).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Checkpoint<S, T> {
    pub format_version: u32,
    /// `nsga2` for the multi-objective search; not written by DE.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    pub engine_version: String,
    pub job_hash: String,
    pub settings: String,
    pub problem: String,
    /// `evolution` or `done`.
    pub phase: String,
    pub generations_done: usize,
    pub evaluations: u64,
    pub rng: Rng,
    pub population_bits: Vec<Vec<u64>>,
    pub fitness: Vec<S>,
    /// The search's own fields.
    #[serde(flatten)]
    pub search: T,
}

impl<S, T> Checkpoint<S, T> {
    /// The checkpoint of `evolution` and the search's `fields` in a folder of `identity`.
    pub fn new<E: BitExact<Stored = S>>(
        format_version: u32,
        algorithm: Option<&str>,
        identity: &Identity,
        done: bool,
        evolution: &Evolution<E>,
        search: T,
    ) -> Checkpoint<S, T> {
        Checkpoint {
            format_version,
            algorithm: algorithm.map(str::to_string),
            engine_version: env!("CARGO_PKG_VERSION").to_string(),
            job_hash: identity.job_hash.clone(),
            settings: identity.settings.clone(),
            problem: identity.problem.clone(),
            phase: if done { "done" } else { "evolution" }.to_string(),
            generations_done: evolution.generations_done,
            evaluations: evolution.evaluations,
            rng: evolution.rng.clone(),
            population_bits: evolution.population.iter().map(|x| bits(x)).collect(),
            fitness: evolution.fitness.iter().map(E::store).collect(),
            search,
        }
    }

    /// The evolution stored, bit for bit.
    pub fn evolution<E: BitExact<Stored = S>>(&self) -> Evolution<E> {
        Evolution {
            generations_done: self.generations_done,
            population: self.population_bits.iter().map(|x| unbits(x)).collect(),
            fitness: self.fitness.iter().map(E::restore).collect(),
            rng: self.rng.clone(),
            evaluations: self.evaluations,
        }
    }
}

/// A search's hold on its output folder: an advisory lock on `DIR/optimize.lock`, which the
/// OS releases when the value is dropped or the process dies. Take it with [`lock_folder`]
/// before anything is written into the folder and keep it until the last output is
/// written: [`run_search`](crate::search::run_search) and
/// [`run_mo_search`](crate::mo_search::run_mo_search) take it as proof.
#[derive(Debug)]
pub struct FolderLock {
    dir: PathBuf,
    _lock: FileLock,
}

impl FolderLock {
    /// The folder held.
    pub fn dir(&self) -> &Path {
        &self.dir
    }
}

/// Takes the lock of the search folder `dir` (creating the folder when missing), or refuses
/// with [`OptimizeError::Busy`] naming the holder when another process holds it.
pub fn lock_folder(dir: &Path) -> Result<FolderLock, OptimizeError> {
    std::fs::create_dir_all(dir).map_err(|e| OptimizeError::io(dir, e))?;
    let lock_path = dir.join("optimize.lock");
    match FileLock::try_exclusive(&lock_path).map_err(|e| OptimizeError::io(&lock_path, e))? {
        TryLock::Acquired(lock) => Ok(FolderLock {
            dir: dir.to_path_buf(),
            _lock: lock,
        }),
        TryLock::Busy(holder) => Err(OptimizeError::Busy {
            dir: dir.display().to_string(),
            holder: if holder.is_empty() {
                "pid unknown".into()
            } else {
                holder
            },
        }),
    }
}

/// Opens the folder `dir` of a search, held by `lock`: reads its checkpoint with `load`
/// (`None`: a new search), refuses it when a generation file the checkpoint counts as
/// committed is missing or does not read, and only then prepares the folder
/// ([`prepare_dir`]), so that a refused folder is left as it was.
pub(crate) fn open<S, T>(
    dir: &Path,
    lock: &FolderLock,
    load: impl FnOnce() -> Result<Option<Checkpoint<S, T>>, OptimizeError>,
) -> Result<Option<Checkpoint<S, T>>, OptimizeError> {
    assert_eq!(
        lock.dir(),
        dir,
        "a search of {} was given the lock of another folder",
        dir.display()
    );
    let stored = load()?;
    if let Some(c) = &stored {
        check_committed(dir, c.generations_done)?;
    }
    prepare_dir(dir)?;
    Ok(stored)
}

/// Creates `dir/evaluations` and removes the temporary files an interrupted write left in
/// `dir` and `dir/evaluations`. Under the folder's lock no other search writes them; a
/// temporary file in `dir` whose writer still runs (`qzs report DIR` writes its page there
/// without a lock) is left alone.
fn prepare_dir(dir: &Path) -> Result<(), OptimizeError> {
    let eval_dir = dir.join("evaluations");
    std::fs::create_dir_all(&eval_dir).map_err(|e| OptimizeError::io(&eval_dir, e))?;
    for (d, outside_writers) in [(dir.to_path_buf(), true), (eval_dir, false)] {
        let entries = std::fs::read_dir(&d).map_err(|e| OptimizeError::io(&d, e))?;
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let running = outside_writers && qzs_table::atomic::temp_writer_runs(&name);
            if qzs_table::atomic::is_temp_name(&name) && !running {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    Ok(())
}

/// The text of `DIR/state.json` and its path, or `None` when the folder has no checkpoint yet.
pub(crate) fn read_state(dir: &Path) -> Result<Option<(PathBuf, String)>, OptimizeError> {
    let path = state_path(dir);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| OptimizeError::io(&path, e))?;
    Ok(Some((path, text)))
}

/// Writes the checkpoint `c` as `DIR/state.json` (pretty JSON, atomically).
pub(crate) fn write_state(dir: &Path, c: &impl Serialize) -> Result<(), OptimizeError> {
    let text = serde_json::to_string_pretty(c).expect("checkpoint serializes");
    let path = state_path(dir);
    qzs_table::atomic::write_atomic(&path, text.as_bytes()).map_err(|e| OptimizeError::io(&path, e))
}

/// Refuses to resume when one of the first `generations_done` committed generation files
/// of `dir` is missing or does not read.
fn check_committed(dir: &Path, generations_done: usize) -> Result<(), OptimizeError> {
    for g in 0..generations_done {
        let p = generation_path(dir, g);
        qzs_table::row_count(&p).map_err(|e| OptimizeError::Checkpoint {
            path: p.display().to_string(),
            reason: format!(
                "committed generation {g} is missing or corrupt ({e}); start again in a new folder"
            ),
        })?;
    }
    Ok(())
}

/// The error of a checkpoint that does not parse.
pub(crate) fn unreadable(path: &Path, reason: String) -> OptimizeError {
    OptimizeError::Checkpoint {
        path: path.display().to_string(),
        reason,
    }
}

/// The refusal to resume the folder `dir` whose stored `what` differs. Settings stored as
/// JSON objects are shown by the entries that differ (`seed = 3` against `seed = 4`), not
/// whole.
pub(crate) fn changed(dir: &Path, what: &str, stored: &str, current: &str) -> OptimizeError {
    let (stored, current) = match (
        serde_json::from_str::<serde_json::Value>(stored),
        serde_json::from_str::<serde_json::Value>(current),
    ) {
        (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) => {
            let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
            keys.sort();
            keys.dedup();
            let show = |m: &serde_json::Map<String, serde_json::Value>, k: &str| {
                m.get(k).map_or("(none)".to_string(), |v| v.to_string())
            };
            let differ: Vec<&String> = keys
                .into_iter()
                .filter(|k| a.get(*k) != b.get(*k))
                .collect();
            let side = |m| {
                differ
                    .iter()
                    .map(|k| format!("{k} = {}", show(m, k)))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            (side(&a), side(&b))
        }
        _ => (stored.to_string(), current.to_string()),
    };
    OptimizeError::Changed {
        dir: dir.display().to_string(),
        what: what.to_string(),
        stored,
        current,
    }
}

/// Refuses a checkpoint of another format version than `current`.
pub(crate) fn check_format_version(
    dir: &Path,
    stored: u32,
    current: u32,
) -> Result<(), OptimizeError> {
    if stored != current {
        return Err(changed(
            dir,
            "checkpoint format version",
            &stored.to_string(),
            &current.to_string(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A refusal over settings names the entries that differ, not two whole JSON texts.
    #[test]
    fn a_settings_refusal_names_what_differs() {
        let e = changed(
            Path::new("out"),
            "settings",
            r#"{"seed":3,"population":40,"strategy":"rand/1/bin"}"#,
            r#"{"seed":4,"population":40,"strategy":"rand/1/bin"}"#,
        );
        let text = e.to_string();
        assert!(
            text.contains("stored seed = 3, now seed = 4") && !text.contains("population"),
            "{text}"
        );
        let e = changed(Path::new("out"), "job hash", "abc", "def");
        assert!(e.to_string().contains("stored abc, now def"), "{e}");
    }
}
