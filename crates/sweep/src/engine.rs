//! The scheduler: plan, locks, manifest, resume scan, worker pool, commit, reduce.

use crate::backend::{Backend, ChunkSummary};
use crate::error::SweepError;
use crate::fsutil::{self, now_unix_s};
use crate::manifest::{
    engine_compatible, job_differences, Manifest, OverrideRecord, MANIFEST_FORMAT,
};
use crate::plan::ChunkPlan;
use crate::progress::{format_duration, Level, Observer, Reporter, Silent};
use crate::shard::Shard;
use crate::{DEFAULT_CHUNK_RUNS, ENGINE_VERSION, GIT_COMMIT};
use qzs_table::atomic::{self, is_temp_name};
use qzs_table::lock::{FileLock, TryLock};
use rayon::prelude::*;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Options of one sweep process.
#[derive(Clone)]
pub struct SweepOptions {
    /// The output folder.
    pub out_dir: PathBuf,
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    /// This process's share of the chunks.
    pub shard: Shard,
    /// Re-run committed chunks that contain diverged/panicked runs.
    pub retry_failed: bool,
    /// Continue a folder made for a different job (recorded in the manifest).
    pub force_job_change: bool,
    /// Continue a folder made by an incompatible engine version (recorded in the manifest).
    pub force_engine_change: bool,
    /// Target runs per chunk for a new folder (None: [`DEFAULT_CHUNK_RUNS`]; an existing folder keeps its own).
    pub chunk_runs: Option<u64>,
    /// How long to wait for the shard's lock when another process holds it, before
    /// refusing (0: refuse at once). For a requeued Slurm element whose predecessor's
    /// lock outlives a failed node for a while.
    pub wait_lock: std::time::Duration,
    /// Receives the sweep's messages, progress and committed chunks (the library prints
    /// nothing itself).
    pub observer: Arc<dyn Observer>,
}

impl std::fmt::Debug for SweepOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SweepOptions")
            .field("out_dir", &self.out_dir)
            .field("threads", &self.threads)
            .field("shard", &self.shard)
            .field("retry_failed", &self.retry_failed)
            .field("force_job_change", &self.force_job_change)
            .field("force_engine_change", &self.force_engine_change)
            .field("chunk_runs", &self.chunk_runs)
            .finish_non_exhaustive()
    }
}

impl SweepOptions {
    /// Defaults for a folder: all cores, the whole sweep, nothing shown.
    pub fn new(out_dir: impl Into<PathBuf>) -> SweepOptions {
        SweepOptions {
            out_dir: out_dir.into(),
            threads: None,
            shard: Shard::ALL,
            retry_failed: false,
            force_job_change: false,
            force_engine_change: false,
            chunk_runs: None,
            wait_lock: std::time::Duration::ZERO,
            observer: Arc::new(Silent),
        }
    }

    fn say(&self, level: Level, text: &str) {
        self.observer.message(level, text);
    }
}

/// What a sweep process did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutcome {
    /// Chunks computed (and committed) by this process.
    pub chunks_computed: u64,
    /// Runs computed by this process.
    pub runs_computed: u64,
    /// Chunks of this shard already committed before (skipped).
    pub chunks_skipped: u64,
    /// Chunks of the whole grid still missing (other shards) when this process finished.
    pub chunks_missing: u64,
    /// Whether this process wrote the final tables.
    pub reduced: bool,
    /// Whether the final tables are complete and current.
    pub complete: bool,
}

/// `DIR/chunks/chunk-NNNNNN.parquet`.
pub fn chunk_path(dir: &Path, chunk: u64) -> PathBuf {
    dir.join("chunks").join(format!("chunk-{chunk:06}.parquet"))
}

/// `DIR/chunks/chunk-NNNNNN.summary.json`.
pub fn summary_path(dir: &Path, chunk: u64) -> PathBuf {
    dir.join("chunks")
        .join(format!("chunk-{chunk:06}.summary.json"))
}

/// `DIR/reduce.json`: written by every reduce (`"complete": false` by a partial one); the
/// final tables are current while [`reduce_is_current`] says so.
pub fn reduce_marker(dir: &Path) -> PathBuf {
    dir.join("reduce.json")
}

/// How much of each chunk file's end the fingerprint reads: a chunk's Parquet footer, with
/// the checksum of its content in the metadata, is a few KiB.
const FINGERPRINT_TAIL_BYTES: u64 = 64 * 1024;

/// A fingerprint of the committed chunk files' content as it is now: each one's index,
/// size and the SHA-256 of its last 64 KiB (the footer, which records the checksum of
/// the chunk's content), hashed. A chunk rewritten with other content (`--retry-failed`,
/// another shard, a recomputed corrupt file) changes it; a copy of the folder (`cp -a`,
/// rsync from a cluster) or a `touch` does not (until 2026-12-25 it hashed inodes and
/// modification times, so a copied folder's tables read as stale).
fn chunks_fingerprint(dir: &Path, chunk_count: u64) -> String {
    use sha2::{Digest, Sha256};
    use std::io::{Read, Seek, SeekFrom};
    let mut h = Sha256::new();
    let mut tail = Vec::new();
    for c in 0..chunk_count {
        let Ok(mut f) = fs::File::open(chunk_path(dir, c)) else {
            continue;
        };
        let Ok(len) = f.metadata().map(|m| m.len()) else {
            continue;
        };
        tail.clear();
        let from = len.saturating_sub(FINGERPRINT_TAIL_BYTES);
        if f.seek(SeekFrom::Start(from)).is_err() || f.read_to_end(&mut tail).is_err() {
            continue;
        }
        h.update(format!("{c} {len} {:x}\n", Sha256::digest(&tail)).as_bytes());
    }
    format!("{:x}", h.finalize())
}

/// What `DIR/reduce.json` says of the final tables on disk, without checking the chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TablesOnDisk {
    /// No reduce has written them (or a sweep removed them to write them again).
    None,
    /// A `reduce --partial` wrote them from this many chunks.
    Partial(u64),
    /// A complete reduce wrote them.
    Complete,
}

/// The final tables `DIR/reduce.json` records.
pub fn tables_on_disk(dir: &Path) -> TablesOnDisk {
    let m = fs::read_to_string(reduce_marker(dir))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    match m {
        Some(m) if m["complete"] == true => TablesOnDisk::Complete,
        Some(m) => TablesOnDisk::Partial(m["chunks_reduced"].as_u64().unwrap_or(0)),
        None => TablesOnDisk::None,
    }
}

/// Whether `DIR/reduce.json` says the final tables are current: written by a complete
/// reduce of this job (`job_hash`, the manifest's) from the chunk files there are now.
/// A reduce that ran while chunks were being rewritten, or before `--force-job-change`,
/// is not current.
pub fn reduce_is_current(dir: &Path, job_hash: &str, chunk_count: u64) -> bool {
    let Ok(text) = fs::read_to_string(reduce_marker(dir)) else {
        return false;
    };
    let Ok(m) = serde_json::from_str::<serde_json::Value>(&text) else {
        return false;
    };
    m["complete"] == true
        && m["job_hash"] == job_hash
        && m["chunks_fingerprint"] == chunks_fingerprint(dir, chunk_count).as_str()
}

/// The chunk index in a chunk-folder file name (`chunk-000012.parquet`, `.chunk-000012.parquet.tmp-9`, ...).
pub fn chunk_index_of_name(name: &str) -> Option<u64> {
    let rest = name.trim_start_matches('.').strip_prefix("chunk-")?;
    let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    if digits.len() < 6 {
        return None;
    }
    digits.parse().ok()
}

/// The indices of the committed chunk files in `DIR/chunks` (below `chunk_count`), sorted.
pub fn committed_chunks(dir: &Path, chunk_count: u64) -> Vec<u64> {
    let mut v: Vec<u64> = fs::read_dir(dir.join("chunks"))
        .map(|rd| {
            rd.flatten()
                .filter_map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    if name.starts_with('.') || !name.ends_with(".parquet") || is_temp_name(&name) {
                        return None;
                    }
                    chunk_index_of_name(&name).filter(|&c| c < chunk_count)
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort_unstable();
    v
}

/// The chunks without a committed file, sorted.
pub fn missing_chunks(dir: &Path, chunk_count: u64) -> Vec<u64> {
    let have = committed_chunks(dir, chunk_count);
    let mut missing = Vec::with_capacity(
        (chunk_count as usize)
            .saturating_sub(have.len())
            .min(1 << 20),
    );
    let mut it = have.iter().peekable();
    for c in 0..chunk_count {
        if it.peek() == Some(&&c) {
            it.next();
        } else {
            missing.push(c);
        }
    }
    missing
}

fn mkdir(p: &Path) -> Result<(), SweepError> {
    fs::create_dir_all(p).map_err(|e| SweepError::io(p, e))
}

fn remove_if_exists(p: &Path) -> Result<(), SweepError> {
    match fs::remove_file(p) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(SweepError::io(p, e)),
    }
}

fn nearest_existing(p: &Path) -> PathBuf {
    let mut cur = if p.is_absolute() {
        p.to_path_buf()
    } else {
        std::env::current_dir().unwrap_or_default().join(p)
    };
    while !cur.exists() {
        if !cur.pop() {
            return PathBuf::from("/");
        }
    }
    cur
}

fn mib(bytes: f64) -> String {
    if bytes >= 1024.0 * 1024.0 * 1024.0 {
        format!("{:.2} GiB", bytes / (1024.0 * 1024.0 * 1024.0))
    } else {
        format!("{:.1} MiB", bytes / (1024.0 * 1024.0))
    }
}

/// The manifest a backend and chunk target would create.
fn new_manifest<B: Backend>(backend: &B, plan: &ChunkPlan, target: u64) -> Manifest {
    Manifest {
        format_version: MANIFEST_FORMAT,
        job_hash: backend.job_hash(),
        job_text: backend.job_text(),
        engine_version: ENGINE_VERSION.to_string(),
        git_commit: GIT_COMMIT.to_string(),
        schema_version: backend.schema_version(),
        axes: backend.axes(),
        design_count: plan.design_count,
        run_count: plan.run_count(),
        fp_count: plan.fp_count,
        chunk_target_runs: target,
        designs_per_chunk: plan.designs_per_chunk,
        chunk_count: plan.chunk_count,
        created_unix_s: now_unix_s(),
        overrides: vec![],
    }
}

/// Checks that this engine can read a folder's manifest and chunks at all (its manifest
/// format and table schema): not even a forced continuation or a reduce can get past a
/// mismatch, since the chunks would be unreadable (a sweep would delete them as corrupt).
fn check_readable<B: Backend>(backend: &B, m: &Manifest, dir: &Path) -> Result<(), SweepError> {
    let dir = dir.display();
    if m.format_version != MANIFEST_FORMAT {
        return Err(SweepError::refused(format!(
            "{dir}: manifest format {} is not {MANIFEST_FORMAT}; use a new output folder",
            m.format_version
        )));
    }
    if m.schema_version != backend.schema_version() {
        return Err(SweepError::refused(format!(
            "{dir}: its chunks are of table schema {} (engine {}), this engine {ENGINE_VERSION} reads and writes schema {}; \
             they cannot be continued or reduced, also not with --force-engine-change: use a new output folder \
             (or the engine that made it)",
            m.schema_version,
            m.engine_version,
            backend.schema_version()
        )));
    }
    Ok(())
}

/// Checks that an existing manifest may be continued with this backend;
/// returns the override records to add (when forced).
fn check_compatible<B: Backend>(
    backend: &B,
    m: &Manifest,
    opts: &SweepOptions,
) -> Result<Vec<OverrideRecord>, SweepError> {
    let dir = opts.out_dir.display();
    let mut records = vec![];
    check_readable(backend, m, &opts.out_dir)?;
    if !engine_compatible(ENGINE_VERSION, &m.engine_version) {
        let what = format!(
            "engine {} (schema {}) made this folder, this is engine {ENGINE_VERSION} (schema {})",
            m.engine_version,
            m.schema_version,
            backend.schema_version()
        );
        if !opts.force_engine_change {
            return Err(SweepError::refused(format!(
                "{dir}: incompatible engine: {what}; use a new output folder, or --force-engine-change to continue anyway (recorded)"
            )));
        }
        records.push(OverrideRecord {
            at_unix_s: now_unix_s(),
            flag: "--force-engine-change".into(),
            differences: vec![what],
            old_job_hash: m.job_hash.clone(),
            new_job_hash: backend.job_hash(),
        });
    }
    if m.job_hash != backend.job_hash() {
        let diffs = job_differences(&m.job_text, &backend.job_text());
        let shape_same = m.design_count == backend.design_count()
            && m.fp_count == backend.fp_count()
            && m.axes == backend.axes();
        let listed = if diffs.is_empty() {
            "the job hash".to_string()
        } else {
            diffs.join("; ")
        };
        if !opts.force_job_change || !shape_same {
            let hint = if shape_same {
                "use a new output folder, `qzs resume DIR` to continue the stored job, or --force-job-change to continue anyway (recorded in the manifest)"
            } else {
                "the grid itself changed (its axes, their sizes or their values), so the committed chunks cannot be reused: use a new output folder"
            };
            return Err(SweepError::refused(format!(
                "{dir} holds a different job: {listed}; {hint}"
            )));
        }
        records.push(OverrideRecord {
            at_unix_s: now_unix_s(),
            flag: "--force-job-change".into(),
            differences: diffs,
            old_job_hash: m.job_hash.clone(),
            new_job_hash: backend.job_hash(),
        });
    }
    Ok(records)
}

/// Takes the shard's lock, waiting up to `opts.wait_lock` for another holder to let go.
fn take_shard_lock(dir: &Path, shard: Shard, opts: &SweepOptions) -> Result<FileLock, SweepError> {
    let p = dir.join("locks").join(format!("{}.lock", shard.tag()));
    let start = std::time::Instant::now();
    let mut said = false;
    loop {
        match FileLock::try_exclusive(&p).map_err(|e| SweepError::io(&p, e))? {
            TryLock::Acquired(l) => return Ok(l),
            TryLock::Busy(holder) => {
                let holder = if holder.is_empty() {
                    "pid unknown".to_string()
                } else {
                    holder
                };
                if start.elapsed() >= opts.wait_lock || fsutil::stop_requested() {
                    return Err(SweepError::refused(format!(
                        "shard {shard} of {} is being computed by another process ({holder}); two processes cannot write the same shard",
                        dir.display(),
                    )));
                }
                if !said {
                    said = true;
                    opts.say(
                        Level::Warning,
                        &format!(
                            "shard {shard} is locked by another process ({holder}); waiting up to {} s (--wait-lock)",
                            opts.wait_lock.as_secs()
                        ),
                    );
                }
                std::thread::sleep(std::time::Duration::from_millis(500));
            }
        }
    }
}

/// Holds `DIR/locks/split-N.lock` shared for a shard of N, after checking that no process
/// of another split (a shard of M ≠ N) runs: shards of different splits own overlapping
/// chunks, so one would recompute (and remove the temporary files of) the other's. Each
/// process takes its own split's lock before it looks at the others', so of two that start
/// together at least one sees the other.
fn take_split_lock(dir: &Path, shard: Shard) -> Result<FileLock, SweepError> {
    let own = dir
        .join("locks")
        .join(format!("split-{}.lock", shard.total));
    let lock = FileLock::shared(&own).map_err(|e| SweepError::io(&own, e))?;
    refuse_other_split(dir, shard)?;
    Ok(lock)
}

/// Refuses a shard of N while a sweep of another split of the folder runs (read-only: no
/// lock is taken, and a folder without locks has none running). Checked before anything
/// is said of the plan, and again once the split's own lock is held.
fn refuse_other_split(dir: &Path, shard: Shard) -> Result<(), SweepError> {
    let locks = dir.join("locks");
    let rd = match fs::read_dir(&locks) {
        Ok(rd) => rd,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(SweepError::io(&locks, e)),
    };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(n) = name
            .strip_prefix("split-")
            .and_then(|r| r.strip_suffix(".lock"))
            .and_then(|n| n.parse::<u64>().ok())
        else {
            continue;
        };
        if n != shard.total
            && FileLock::is_held(&e.path()).map_err(|err| SweepError::io(e.path(), err))?
        {
            return Err(SweepError::refused(format!(
                "{}: a sweep split into {n} shard(s) is running there; shard {shard} (a split into {}) cannot run beside it, \
                 as the two splits own overlapping chunks: wait for it to end, or run a shard i/{n}",
                dir.display(),
                shard.total
            )));
        }
    }
    Ok(())
}

/// Takes `DIR/locks/dir.lock`, waiting for its holder: held while the manifest is written
/// or checked, while temporary files are removed, and while the tables are reduced.
fn dir_lock(dir: &Path) -> Result<FileLock, SweepError> {
    let p = dir.join("locks").join("dir.lock");
    FileLock::exclusive(&p).map_err(|e| SweepError::io(&p, e))
}

/// Removes temporary files in `DIR/chunks` (all of them when `all`, else only those of `shard`'s chunks)
/// and in `DIR` itself (when `all`). Called under the folder lock (`_dir_lock`): what the
/// locks prove stale (chunk files of our shard, or of any when `all`; `.reduce.tmp-PID/`,
/// whose writer holds the folder lock) is removed. A file in `DIR` whose writer (the pid in
/// its name) still runs on this machine is left alone: `qzs report DIR` writes its page
/// into the folder without taking a lock.
fn clean_temps(
    dir: &Path,
    shard: Shard,
    all: bool,
    _dir_lock: &FileLock,
) -> Result<u64, SweepError> {
    let mut removed = 0;
    let mut folders = vec![dir.join("chunks")];
    if all {
        folders.push(dir.to_path_buf());
    }
    for folder in folders {
        let chunks = folder != dir;
        let rd = fs::read_dir(&folder).map_err(|e| SweepError::io(&folder, e))?;
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !is_temp_name(&name) {
                continue;
            }
            let mine = all || chunk_index_of_name(&name).is_some_and(|c| shard.owns(c));
            let is_dir = e.file_type().map(|t| t.is_dir()).unwrap_or(false);
            if mine && !is_dir && (chunks || !atomic::temp_writer_runs(&name)) {
                remove_if_exists(&e.path())?;
                removed += 1;
            } else if all && is_dir && name.starts_with(".reduce.tmp") {
                fs::remove_dir_all(e.path()).map_err(|err| SweepError::io(e.path(), err))?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

fn read_summary<B: Backend>(
    backend: &B,
    dir: &Path,
    chunk: u64,
) -> Result<ChunkSummary, SweepError> {
    let sp = summary_path(dir, chunk);
    if let Ok(text) = fs::read_to_string(&sp) {
        if let Ok(s) = serde_json::from_str::<ChunkSummary>(&text) {
            if s.chunk == chunk {
                return Ok(s);
            }
        }
    }
    let s = backend.summarize_chunk(chunk, &chunk_path(dir, chunk))?;
    let _ = atomic::write_replace(
        &sp,
        serde_json::to_string(&s)
            .expect("summary serializes")
            .as_bytes(),
    );
    Ok(s)
}

/// Runs (or continues) a sweep of `backend`'s grid in `opts.out_dir` for `opts.shard`;
/// writes the final tables when every chunk of every shard is committed.
pub fn run_sweep<B: Backend>(backend: &B, opts: &SweepOptions) -> Result<SweepOutcome, SweepError> {
    // Phase A, read-only: validate, check an existing folder, estimate.
    backend.validate()?;
    if opts.out_dir.exists() && !opts.out_dir.is_dir() {
        return Err(SweepError::bad_input(format!(
            "--out {}: is a file, not a folder; give a new folder or one a sweep wrote",
            opts.out_dir.display()
        )));
    }
    refuse_foreign_folder(&opts.out_dir)?;
    let plan = chunk_plan(backend, opts)?;
    let threads = opts.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(SweepError::bad_input("--threads 0: must be at least 1"));
    }
    let sweep = Sweep {
        backend,
        opts,
        plan,
        dir: &opts.out_dir,
        shard: opts.shard,
    };
    // Before the plan is said: a refusal should be the only thing printed.
    refuse_other_split(&opts.out_dir, opts.shard)?;
    sweep.estimate(threads)?;
    // Phase B: folder, locks, manifest. The locks are held to the end.
    let _locks = sweep.open_folder()?;
    // Phase C: what is left to compute, then compute it.
    let scan = sweep.resume_scan(threads)?;
    let (computed, runs_computed) = sweep.compute(&scan, threads)?;
    // Phase D: reduce when every chunk of every shard is there.
    let missing = missing_chunks(&opts.out_dir, plan.chunk_count);
    let mut outcome = SweepOutcome {
        chunks_computed: computed,
        runs_computed,
        chunks_skipped: scan.chunks_before,
        chunks_missing: missing.len() as u64,
        reduced: false,
        complete: false,
    };
    let dir = opts.out_dir.as_path();
    if missing.is_empty() {
        let _dir_lock = dir_lock(dir)?;
        if reduce_is_current(dir, &backend.job_hash(), plan.chunk_count) {
            opts.say(
                Level::Info,
                &format!("final tables are current: {}", dir.display()),
            );
        } else {
            let line = reduce_locked(backend, dir, &plan, &backend.job_hash(), false)?;
            opts.say(Level::Info, &line);
            outcome.reduced = true;
        }
        outcome.complete = true;
    } else {
        opts.say(Level::Info, &format!(
            "shard {} done; {} chunk(s) of other shards still missing, the last shard to finish writes the final tables",
            opts.shard,
            missing.len()
        ));
    }
    Ok(outcome)
}

/// Files that a sweep writes only once its manifest exists (the final tables and their
/// marker), and the optimizer's state: in a folder without `manifest.json`, one of them
/// that is not a sweep's own (a table without a sweep's metadata, a marker without a job
/// hash, any optimizer state) is another tool's, and the sweep would overwrite the first
/// three.
const FOREIGN_WITHOUT_MANIFEST: [&str; 4] = [
    "runs.parquet",
    "designs.parquet",
    "reduce.json",
    "state.json",
];

/// Whether `DIR/name` (one of [`FOREIGN_WITHOUT_MANIFEST`]) is there and not a sweep's.
fn is_foreign(dir: &Path, name: &str) -> bool {
    let path = dir.join(name);
    if !path.exists() {
        return false;
    }
    match name {
        "state.json" => true,
        "reduce.json" => fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_none_or(|v| v.get("job_hash").is_none()),
        _ => qzs_table::chunk_metadata(&path, "job_hash").is_err(),
    }
}

/// Refuses (bad input) an existing folder without a manifest that holds a foreign one of
/// [`FOREIGN_WITHOUT_MANIFEST`]. Any other folder without one is used as new (the sweep's
/// own file names in it, `job.toml` among them, are written over; other files are left
/// alone): an empty one, one with other files, one where a shard beside this
/// one is starting, or a sweep's folder that lost its manifest (its chunks are then
/// checked against the job like any, and its tables rewritten).
fn refuse_foreign_folder(dir: &Path) -> Result<(), SweepError> {
    if !dir.is_dir() || dir.join("manifest.json").exists() {
        return Ok(());
    }
    let found: Vec<&str> = FOREIGN_WITHOUT_MANIFEST
        .into_iter()
        .filter(|name| is_foreign(dir, name))
        .collect();
    if found.is_empty() {
        return Ok(());
    }
    let why = if found.contains(&"state.json") {
        "an optimize folder".to_string()
    } else {
        format!(
            "not a sweep's, and the sweep would overwrite {}",
            found.join(", ")
        )
    };
    Err(SweepError::bad_input(format!(
        "--out {}: holds {} but no manifest.json ({why}); give a new or empty folder, or \
         one a sweep wrote",
        dir.display(),
        found.join(", ")
    )))
}

/// The chunk plan: the existing folder's (checked against the job and `--chunk-runs`), or a
/// new one.
fn chunk_plan<B: Backend>(backend: &B, opts: &SweepOptions) -> Result<ChunkPlan, SweepError> {
    let dir = opts.out_dir.as_path();
    match Manifest::load(dir)? {
        Some(m) => {
            check_compatible(backend, &m, opts)?;
            if let Some(t) = opts.chunk_runs {
                if t != m.chunk_target_runs {
                    return Err(SweepError::refused(format!(
                        "{} was cut into chunks of {} target runs; --chunk-runs {t} would change the chunk boundaries",
                        dir.display(),
                        m.chunk_target_runs
                    )));
                }
            }
            Ok(m.plan())
        }
        None => {
            let target = opts.chunk_runs.unwrap_or(DEFAULT_CHUNK_RUNS);
            if target == 0 {
                return Err(SweepError::bad_input("--chunk-runs 0: must be at least 1"));
            }
            Ok(ChunkPlan::new(
                backend.design_count(),
                backend.fp_count(),
                target,
            ))
        }
    }
}

/// The locks a sweep process holds while it runs: its shard's, and the running lock
/// (shared by every running sweep of the folder).
struct FolderLocks {
    _split: FileLock,
    _shard: FileLock,
    _running: FileLock,
}

/// What the resume scan found of a shard.
struct Scan {
    /// The chunks to compute, in order.
    todo: Vec<u64>,
    /// Chunks (and their runs) committed before this process, valid and kept.
    chunks_before: u64,
    runs_before: u64,
}

/// One sweep process at work on its shard of a folder: what the phases of [`run_sweep`] after
/// the plan share.
struct Sweep<'a, B> {
    backend: &'a B,
    opts: &'a SweepOptions,
    plan: ChunkPlan,
    /// `opts.out_dir`.
    dir: &'a Path,
    /// `opts.shard`.
    shard: Shard,
}

impl<B: Backend> Sweep<'_, B> {
    /// Says what the shard will compute, with the disk space and time it needs, and refuses
    /// when the disk cannot hold it (before anything is written).
    fn estimate(&self, threads: usize) -> Result<(), SweepError> {
        let shard_runs = self.plan.shard_runs(self.shard);
        // Committed chunks of this shard, from the folder listing (bounded by what is on disk).
        let committed_mine: Vec<u64> = committed_chunks(self.dir, self.plan.chunk_count)
            .into_iter()
            .filter(|&c| self.shard.owns(c))
            .collect();
        let committed_runs: u64 = committed_mine.iter().map(|&c| self.plan.runs_in(c)).sum();
        let missing_runs = shard_runs.saturating_sub(committed_runs);
        let missing_mine = self
            .shard
            .chunk_count_in(self.plan.chunk_count)
            .saturating_sub(committed_mine.len() as u64);
        // Complete tables already take their space; partial ones are written again beside
        // themselves (a partial reduce's marker exists too, so the marker alone would not say).
        let reduced = tables_on_disk(self.dir) == TablesOnDisk::Complete;
        let bpr = self.backend.bytes_per_run();
        let need = missing_runs as f64 * bpr
            + missing_mine as f64 * self.backend.bytes_per_chunk()
            + if reduced {
                0.0
            } else {
                self.plan.run_count() as f64 * bpr
            };
        let free = fsutil::free_bytes(&nearest_existing(self.dir))?;
        self.opts.say(Level::Info, &format!(
            "sweep: {} designs x {} f_p = {} runs in {} chunks of {} design(s); shard {}: {} runs, {} to compute on {threads} thread(s)",
            self.plan.design_count, self.plan.fp_count, self.plan.run_count(), self.plan.chunk_count, self.plan.designs_per_chunk, self.shard, shard_runs, missing_runs
        ));
        let disk = format!(
            "{} on disk (chunks{}), {} free",
            mib(need),
            if reduced { "" } else { " + final tables" },
            mib(free as f64)
        );
        // Refused before the time estimate: that runs a design, seconds on a slow machine.
        if need > free as f64 {
            self.opts.say(Level::Info, &format!("estimate: {disk}"));
            return Err(SweepError::bad_input(format!(
                "the sweep needs about {} on disk but {} has only {} free; free space, choose another --out, or shard the grid",
                mib(need),
                nearest_existing(self.dir).display(),
                mib(free as f64)
            )));
        }
        // The time estimate runs the first design to compute: only for an observer that
        // shows it (a quiet sweep of one design would otherwise compute it twice).
        if !self.opts.observer.shows(Level::Info) {
            return Ok(());
        }
        let first_todo = self
            .shard
            .chunks(self.plan.chunk_count)
            .find(|&c| !chunk_path(self.dir, c).exists());
        let rate = first_todo.and_then(|c| {
            self.backend
                .calibrate_runs_per_s(self.plan.designs(c).start)
        });
        let eta = rate.map(|r| {
            missing_runs as f64 / (r * threads.min(self.plan.chunk_count.max(1) as usize) as f64)
        });
        self.opts.say(
            Level::Info,
            &format!(
                "estimate: {disk}; time ~{}",
                eta.map(format_duration).unwrap_or_else(|| "unknown".into())
            ),
        );
        Ok(())
    }

    /// Creates the folder (or checks it again under its lock), writes or amends the manifest,
    /// removes leftover temporary files, and takes the shard's lock.
    fn open_folder(&self) -> Result<FolderLocks, SweepError> {
        mkdir(&self.dir.join("chunks"))?;
        mkdir(&self.dir.join("locks"))?;
        let split = take_split_lock(self.dir, self.shard)?;
        let shard_lock = take_shard_lock(self.dir, self.shard, self.opts)?;
        // Every running sweep holds this lock shared; holding it exclusively proves no other
        // sweep runs (and temporary files are safe to remove).
        let running_path = self.dir.join("locks").join("running.lock");
        let (running, alone) = FileLock::try_exclusive_or_open(&running_path)
            .map_err(|e| SweepError::io(&running_path, e))?;
        let removed = {
            let dir_lock = dir_lock(self.dir)?;
            match Manifest::load(self.dir)? {
                None => new_manifest(
                    self.backend,
                    &self.plan,
                    self.opts.chunk_runs.unwrap_or(DEFAULT_CHUNK_RUNS),
                )
                .store(self.dir)?,
                Some(mut m) => {
                    let records = check_compatible(self.backend, &m, self.opts)?;
                    if !records.is_empty() {
                        m.job_text = self.backend.job_text();
                        m.job_hash = self.backend.job_hash();
                        m.overrides.extend(records);
                        m.store(self.dir)?;
                    }
                    if m.plan() != self.plan {
                        return Err(SweepError::refused(format!(
                            "{}: the manifest changed while starting; run again",
                            self.dir.display()
                        )));
                    }
                }
            }
            // Under the folder lock: a `qzs reduce` of this folder (which holds it while it
            // writes `.reduce.tmp-PID/`) is not running, or has finished.
            clean_temps(self.dir, self.shard, alone, &dir_lock)?
        };
        running
            .share()
            .map_err(|e| SweepError::io(&running_path, e))?;
        if removed > 0 {
            self.opts.say(
                Level::Warning,
                &format!("removed {removed} leftover temporary file(s)"),
            );
        }
        Ok(FolderLocks {
            _split: split,
            _shard: shard_lock,
            _running: running,
        })
    }

    /// The resume scan: which of the shard's chunks are committed and valid (and, with
    /// `--retry-failed`, free of failures); corrupt ones are removed to be recomputed.
    fn resume_scan(&self, threads: usize) -> Result<Scan, SweepError> {
        let mut scan = Scan {
            todo: Vec::new(),
            chunks_before: 0,
            runs_before: 0,
        };
        let (mut corrupt, mut retried) = (0u64, 0u64);
        // Each committed chunk of the shard is checked in full (its checksum too) on the
        // pool: None for a chunk not there, Some(validity) for one that is. A chunk of
        // another job (copied in from another folder's) is not this job's result however
        // well it reads: it is recomputed as well.
        let accepted = accepted_job_hashes(&Manifest::require(self.dir)?);
        let chunks: Vec<u64> = self.shard.chunks(self.plan.chunk_count).collect();
        let found: Vec<Option<Validity>> = worker_pool(threads)?.install(|| {
            chunks
                .par_iter()
                .map(|&c| {
                    let p = chunk_path(self.dir, c);
                    p.exists().then(|| {
                        if !self.backend.chunk_is_valid(&p, self.plan.designs(c)) {
                            Validity::Corrupt
                        } else if !job_hash_accepted(self.backend, &p, &accepted) {
                            Validity::OtherJob
                        } else {
                            Validity::Valid
                        }
                    })
                })
                .collect()
        });
        let mut foreign = 0u64;
        for (&c, found) in chunks.iter().zip(found) {
            let p = chunk_path(self.dir, c);
            if let Some(validity) = found {
                if validity != Validity::Valid {
                    remove_if_exists(&summary_path(self.dir, c))?;
                    remove_if_exists(&p)?;
                    match validity {
                        Validity::OtherJob => foreign += 1,
                        _ => corrupt += 1,
                    }
                    scan.todo.push(c);
                    continue;
                }
                if self.opts.retry_failed && read_summary(self.backend, self.dir, c)?.failed > 0 {
                    retried += 1;
                    scan.todo.push(c);
                    continue;
                }
                scan.chunks_before += 1;
                scan.runs_before += self.plan.runs_in(c);
            } else {
                scan.todo.push(c);
            }
        }
        if corrupt > 0 {
            self.opts.say(
                Level::Warning,
                &format!(
                    "{corrupt} corrupt or truncated chunk file(s) removed; they will be recomputed"
                ),
            );
        }
        if foreign > 0 {
            self.opts.say(
                Level::Warning,
                &format!(
                    "{foreign} chunk file(s) of another job (not job_hash {}) removed; they will be recomputed",
                    short_hash(&accepted[0])
                ),
            );
        }
        if self.opts.retry_failed {
            self.opts.say(
                Level::Warning,
                &format!("--retry-failed: {retried} chunk(s) with failed runs will be recomputed"),
            );
        }
        if !scan.todo.is_empty() {
            remove_if_exists(&reduce_marker(self.dir))?;
        }
        Ok(scan)
    }

    /// Computes and commits the scan's chunks on `threads` workers, reporting progress; stops
    /// after the chunks in flight on a signal or the first error. Returns the chunks and runs
    /// committed.
    fn compute(&self, scan: &Scan, threads: usize) -> Result<(u64, u64), SweepError> {
        let reporter = Reporter::start(
            self.dir,
            self.shard,
            (
                self.shard.chunk_count_in(self.plan.chunk_count),
                scan.chunks_before,
            ),
            (self.plan.shard_runs(self.shard), scan.runs_before),
            self.opts.observer.clone(),
        );
        let counters = reporter.counters();
        let abort = AtomicBool::new(false);
        let first_error: Mutex<Option<SweepError>> = Mutex::new(None);
        worker_pool(threads)?.install(|| {
            scan.todo.par_iter().with_max_len(1).for_each(|&c| {
                if fsutil::stop_requested() || abort.load(Ordering::SeqCst) {
                    return;
                }
                let res = (|| -> Result<(), SweepError> {
                    remove_if_exists(&summary_path(self.dir, c))?;
                    let s = self.backend.compute_chunk(
                        c,
                        self.plan.designs(c),
                        &chunk_path(self.dir, c),
                    )?;
                    self.opts.observer.chunk_computed(c);
                    let sp = summary_path(self.dir, c);
                    let text = serde_json::to_string(&s).expect("summary serializes");
                    atomic::write_replace(&sp, text.as_bytes())
                        .map_err(|e| SweepError::io(&sp, e))?;
                    counters
                        .runs
                        .fetch_add(self.plan.runs_in(c), Ordering::SeqCst);
                    counters.chunks.fetch_add(1, Ordering::SeqCst);
                    Ok(())
                })();
                if let Err(e) = res {
                    abort.store(true, Ordering::SeqCst);
                    first_error.lock().expect("not poisoned").get_or_insert(e);
                }
            });
        });
        let computed = counters.chunks.load(Ordering::SeqCst);
        let runs_computed = counters.runs.load(Ordering::SeqCst);
        if let Some(e) = first_error.into_inner().expect("not poisoned") {
            reporter.finish("failed");
            return Err(e);
        }
        if fsutil::stop_requested() && computed < scan.todo.len() as u64 {
            reporter.finish("interrupted");
            return Err(SweepError::Interrupted {
                chunks_done: computed,
            });
        }
        reporter.finish("finished");
        Ok((computed, runs_computed))
    }
}

/// The pool of `threads` workers that checks and computes the chunks.
fn worker_pool(threads: usize) -> Result<rayon::ThreadPool, SweepError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::bad_input(format!("--threads {threads}: {e}")))
}

/// What the resume scan found in a committed chunk file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Validity {
    Valid,
    /// Truncated, corrupt, or of other designs.
    Corrupt,
    /// A sound chunk of another job.
    OtherJob,
}

/// The job hashes whose chunks a folder holds legitimately: its job's, and those it was
/// continued from with `--force-job-change` or `--force-engine-change` (the manifest's
/// overrides). The folder's own comes first.
fn accepted_job_hashes(m: &Manifest) -> Vec<String> {
    let mut hashes = vec![m.job_hash.clone()];
    for o in &m.overrides {
        for h in [&o.old_job_hash, &o.new_job_hash] {
            if !hashes.contains(h) {
                hashes.push(h.clone());
            }
        }
    }
    hashes
}

/// Whether the chunk at `path` records one of the `accepted` job hashes (or none the
/// backend knows of).
fn job_hash_accepted<B: Backend>(backend: &B, path: &Path, accepted: &[String]) -> bool {
    backend
        .chunk_job_hash(path)
        .is_none_or(|h| accepted.contains(&h))
}

/// The first 12 hex digits of a job hash, as in messages.
fn short_hash(h: &str) -> &str {
    &h[..h.len().min(12)]
}

/// Reduces while holding the folder lock: into a temporary folder, then renamed into place.
fn reduce_locked<B: Backend>(
    backend: &B,
    dir: &Path,
    plan: &ChunkPlan,
    job_hash: &str,
    partial: bool,
) -> Result<String, SweepError> {
    let chunks: Vec<PathBuf> = (0..plan.chunk_count)
        .map(|c| chunk_path(dir, c))
        .filter(|p| p.exists())
        .collect();
    let accepted = accepted_job_hashes(&Manifest::require(dir)?);
    let foreign: Vec<&PathBuf> = chunks
        .iter()
        .filter(|p| !job_hash_accepted(backend, p, &accepted))
        .collect();
    if let Some(first) = foreign.first() {
        return Err(SweepError::refused(format!(
            "{}: {} chunk file(s) were computed by another job than the folder's (job_hash {}), \
             first {}: run `qzs resume {}` to recompute them",
            dir.display(),
            foreign.len(),
            short_hash(&accepted[0]),
            first.display(),
            dir.display()
        )));
    }
    let tmp = dir.join(format!(".reduce.tmp-{}", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| SweepError::io(&tmp, e))?;
    }
    mkdir(&tmp)?;
    remove_if_exists(&reduce_marker(dir))?;
    // Taken before the chunks are read: a chunk rewritten while they are read makes the
    // marker stale, and the rewriting sweep reduces again.
    let fingerprint = chunks_fingerprint(dir, plan.chunk_count);
    let line = backend.reduce(&chunks, &tmp, partial)?;
    let rd = fs::read_dir(&tmp).map_err(|e| SweepError::io(&tmp, e))?;
    for e in rd.flatten() {
        let to = dir.join(e.file_name());
        fs::rename(e.path(), &to).map_err(|err| SweepError::io(&to, err))?;
    }
    fs::remove_dir_all(&tmp).map_err(|e| SweepError::io(&tmp, e))?;
    atomic::sync_folder_of(&reduce_marker(dir));
    // A partial reduce says so (and from how many chunks): `qzs status` then tells partial
    // tables from none, and only a complete one is ever current.
    let marker = serde_json::json!({
        "complete": !partial,
        "chunks": plan.chunk_count,
        "chunks_reduced": chunks.len(),
        "runs": plan.run_count(),
        "reduced_unix_s": now_unix_s(),
        "job_hash": job_hash,
        "chunks_fingerprint": fingerprint,
    });
    let path = reduce_marker(dir);
    atomic::write_atomic(&path, marker.to_string().as_bytes())
        .map_err(|e| SweepError::io(&path, e))?;
    Ok(line)
}

/// `qzs reduce DIR`: writes the final tables from the committed chunks; refuses an
/// incomplete folder (listing what is missing and which shards own it) unless `partial`.
/// Atomic (temporary folder + rename) and idempotent.
pub fn reduce_dir<B: Backend>(
    backend: &B,
    dir: &Path,
    partial: bool,
) -> Result<String, SweepError> {
    let m = Manifest::require(dir)?;
    check_readable(backend, &m, dir)?;
    let plan = m.plan();
    mkdir(&dir.join("locks"))?;
    let _dir_lock = dir_lock(dir)?;
    let missing = missing_chunks(dir, plan.chunk_count);
    if !missing.is_empty() && !partial {
        return Err(SweepError::refused(format!(
            "{}: {} of {} chunks are missing ({}); run the missing shards, or reduce --partial",
            dir.display(),
            missing.len(),
            plan.chunk_count,
            missing_by_shard(&missing, &shard_totals_seen(dir))
        )));
    }
    reduce_locked(backend, dir, &plan, &m.job_hash, !missing.is_empty())
}

/// The shard counts N seen in a folder's progress files (1 if none).
pub fn shard_totals_seen(dir: &Path) -> Vec<u64> {
    let mut totals: Vec<u64> = crate::status::read_progress_files(dir)
        .iter()
        .map(|p| p.shard_total)
        .collect();
    totals.sort_unstable();
    totals.dedup();
    if totals.is_empty() {
        totals.push(1);
    }
    totals
}

/// Describes missing chunks by owning shard for each split seen, e.g. `chunks 1, 4 (shard 2/3); ...`.
pub fn missing_by_shard(missing: &[u64], totals: &[u64]) -> String {
    let list = |v: &[u64]| {
        let shown: Vec<String> = v.iter().take(8).map(|c| c.to_string()).collect();
        if v.len() > 8 {
            format!("{}, ... ({} in all)", shown.join(", "), v.len())
        } else {
            shown.join(", ")
        }
    };
    let mut parts = vec![];
    for &n in totals {
        if n <= 1 {
            parts.push(format!("chunks {}", list(missing)));
            continue;
        }
        for i in 1..=n {
            let mine: Vec<u64> = missing
                .iter()
                .copied()
                .filter(|&c| Shard::owner_of(c, n) == i)
                .collect();
            if !mine.is_empty() {
                parts.push(format!(
                    "shard {i}/{n}: {} chunk(s) ({})",
                    mine.len(),
                    list(&mine)
                ));
            }
        }
    }
    parts.join("; ")
}
