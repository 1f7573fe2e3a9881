//! Scheduler tests with a cheap fake backend (no physics, text chunks).

use crate::backend::{Backend, ChunkSummary};
use crate::engine::{chunk_path, reduce_dir, run_sweep, summary_path, SweepOptions};
use crate::error::SweepError;
use crate::manifest::{AxisInfo, Manifest};
use crate::shard::Shard;
use crate::status::folder_status;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

struct Fake {
    text: String,
    designs: u64,
    fps: u64,
    /// Designs whose runs "diverge" while `broken` is set.
    failing: Vec<u64>,
    broken: AtomicBool,
    computed: Mutex<Vec<u64>>,
    /// The designs the time estimate ran.
    calibrated: Mutex<Vec<u64>>,
    /// The first value of the design axis (its values are `first..first + designs`).
    first: u64,
}

impl Fake {
    fn new(designs: u64, fps: u64) -> Fake {
        Fake {
            text: format!("[solver]\nmodes = 2\n[grid]\nd = {designs}\n"),
            designs,
            fps,
            failing: vec![],
            broken: AtomicBool::new(false),
            computed: Mutex::new(vec![]),
            calibrated: Mutex::new(vec![]),
            first: 0,
        }
    }
    fn computed(&self) -> Vec<u64> {
        let mut v = self.computed.lock().unwrap().clone();
        v.sort_unstable();
        v
    }
}

impl Backend for Fake {
    fn job_text(&self) -> String {
        self.text.clone()
    }
    fn job_hash(&self) -> String {
        format!(
            "{:x}",
            self.text
                .bytes()
                .fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64))
        )
    }
    fn schema_version(&self) -> u32 {
        1
    }
    fn axes(&self) -> Vec<AxisInfo> {
        vec![
            AxisInfo {
                key: "d".into(),
                len: self.designs,
                values: (self.first..self.first + self.designs)
                    .map(|d| d.to_string())
                    .collect(),
            },
            AxisInfo {
                key: "pedestrian.fp_hz".into(),
                len: self.fps,
                values: (0..self.fps).map(|f| f.to_string()).collect(),
            },
        ]
    }
    fn design_count(&self) -> u64 {
        self.designs
    }
    fn fp_count(&self) -> u64 {
        self.fps
    }
    fn validate(&self) -> Result<(), SweepError> {
        Ok(())
    }
    fn calibrate_runs_per_s(&self, design_id: u64) -> Option<f64> {
        self.calibrated.lock().unwrap().push(design_id);
        None
    }
    fn bytes_per_run(&self) -> f64 {
        20.0
    }
    fn compute_chunk(
        &self,
        chunk: u64,
        designs: Range<u64>,
        path: &Path,
    ) -> Result<ChunkSummary, SweepError> {
        let mut s = ChunkSummary {
            chunk,
            ..Default::default()
        };
        let mut out = String::new();
        for d in designs {
            for f in 0..self.fps {
                let bad = self.broken.load(Ordering::SeqCst) && self.failing.contains(&d);
                let st = if bad { "diverged" } else { "ok" };
                s.add(st, bad);
                out += &format!("{} {st}\n", d * self.fps + f);
            }
        }
        out += "end\n";
        qzs_table::atomic::write_atomic(path, out.as_bytes())
            .map_err(|e| SweepError::io(path, e))?;
        self.computed.lock().unwrap().push(chunk);
        Ok(s)
    }
    fn chunk_is_valid(&self, path: &Path, _designs: Range<u64>) -> bool {
        fs::read_to_string(path)
            .map(|t| t.ends_with("end\n"))
            .unwrap_or(false)
    }
    fn summarize_chunk(&self, chunk: u64, path: &Path) -> Result<ChunkSummary, SweepError> {
        let t = fs::read_to_string(path).map_err(|e| SweepError::io(path, e))?;
        let mut s = ChunkSummary {
            chunk,
            ..Default::default()
        };
        for l in t.lines().filter(|l| *l != "end") {
            let st = l.split(' ').nth(1).unwrap();
            s.add(st, st == "diverged");
        }
        Ok(s)
    }
    fn reduce(
        &self,
        chunks: &[PathBuf],
        out_dir: &Path,
        _partial: bool,
    ) -> Result<String, SweepError> {
        let mut all = String::new();
        for c in chunks {
            all += &fs::read_to_string(c).unwrap().replace("end\n", "");
        }
        fs::write(out_dir.join("runs.txt"), &all).unwrap();
        Ok(format!("reduced {} chunks", chunks.len()))
    }
}

fn opts(dir: &Path) -> SweepOptions {
    let mut o = SweepOptions::new(dir);
    o.chunk_runs = Some(8);
    o.threads = Some(2);
    o
}

/// A sweep folder `o` (not created yet) in a fresh temporary folder, removed when the guard
/// drops.
fn out_dir() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("o");
    (tmp, dir)
}

fn expected_runs(designs: u64, fps: u64) -> String {
    (0..designs * fps).map(|r| format!("{r} ok\n")).collect()
}

#[test]
fn full_sweep_then_resume_computes_nothing() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(10, 4);
    let out = run_sweep(&b, &opts(&dir)).unwrap();
    assert_eq!(
        (
            out.chunks_computed,
            out.runs_computed,
            out.reduced,
            out.complete
        ),
        (5, 40, true, true)
    );
    assert_eq!(b.computed(), vec![0, 1, 2, 3, 4]);
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt")).unwrap(),
        expected_runs(10, 4)
    );
    let m = Manifest::load(&dir).unwrap().unwrap();
    assert_eq!(
        (m.chunk_count, m.designs_per_chunk, m.run_count),
        (5, 2, 40)
    );
    let again = run_sweep(&b, &opts(&dir)).unwrap();
    assert_eq!(
        (
            again.chunks_computed,
            again.chunks_skipped,
            again.reduced,
            again.complete
        ),
        (0, 5, false, true)
    );
    assert_eq!(b.computed().len(), 5);
    let st = folder_status(&dir).unwrap();
    assert_eq!(
        (
            st.chunks_done,
            st.runs_done,
            st.runs_by_status["ok"],
            st.complete,
            st.reduced
        ),
        (5, 40, 40, true, true)
    );
}

#[test]
fn shards_one_after_another_match_one_process() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(11, 3);
    let mut seen = vec![];
    for i in 1..=3 {
        let mut o = opts(&dir);
        o.shard = Shard::new(i, 3).unwrap();
        let out = run_sweep(&b, &o).unwrap();
        seen.push((out.reduced, out.chunks_missing));
        if i < 3 {
            let err = reduce_dir(&b, &dir, false).unwrap_err();
            assert!(matches!(err, SweepError::Refused { .. }));
            assert!(err.to_string().contains("shard 3/3"), "{err}");
        }
    }
    assert!(seen[2].0 && !seen[0].0 && !seen[1].0, "{seen:?}");
    assert_eq!(b.computed(), (0..6).collect::<Vec<_>>());
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt")).unwrap(),
        expected_runs(11, 3)
    );
    let st = folder_status(&dir).unwrap();
    assert_eq!(st.shards.len(), 3);
    assert!(st
        .shards
        .iter()
        .all(|s| s.state == "finished" && s.chunks_done == s.chunks_total));
}

#[test]
fn corrupt_chunk_recomputed_and_temps_removed() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(6, 4);
    run_sweep(&b, &opts(&dir)).unwrap();
    fs::write(chunk_path(&dir, 1), "0 ok\n1 o").unwrap();
    fs::remove_file(chunk_path(&dir, 2)).unwrap();
    let tmp = dir.join("chunks").join(".chunk-000002.parquet.tmp");
    fs::write(&tmp, "partial").unwrap();
    let out = run_sweep(&b, &opts(&dir)).unwrap();
    assert_eq!((out.chunks_computed, out.reduced), (2, true));
    assert_eq!(b.computed(), vec![0, 1, 1, 2, 2]);
    assert!(!tmp.exists());
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt")).unwrap(),
        expected_runs(6, 4)
    );
}

#[test]
fn temps_are_removed_under_the_folder_lock_and_a_live_writer_keeps_its_own() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(4, 2);
    run_sweep(&b, &opts(&dir)).unwrap();
    // A pid beyond Linux's largest pid_max is no process; pid 1 always runs.
    let dead = dir.join(".reduce.tmp-4194999");
    fs::create_dir(&dead).unwrap();
    fs::write(dead.join("designs.parquet"), "partial").unwrap();
    let dead_page = dir.join(".report.html.tmp-4194999");
    let live_page = dir.join(".report.html.tmp-1");
    fs::write(&dead_page, "partial").unwrap();
    fs::write(&live_page, "being written").unwrap();
    // A `qzs reduce` holds the folder lock: the sweep waits for it before it cleans up.
    let reduce = qzs_table::lock::FileLock::exclusive(&dir.join("locks/dir.lock")).unwrap();
    std::thread::scope(|s| {
        let sweep = s.spawn(|| run_sweep(&b, &opts(&dir)));
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(dead.exists(), "removed while the folder lock was held");
        drop(reduce);
        sweep.join().unwrap().unwrap();
    });
    assert!(!dead.exists() && !dead_page.exists());
    assert!(live_page.exists(), "a running writer's file was removed");
}

#[test]
fn changed_job_refused_or_forced_and_recorded() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(4, 2);
    run_sweep(&b, &opts(&dir)).unwrap();
    let mut c = Fake::new(4, 2);
    c.text = c.text.replace("modes = 2", "modes = 3");
    let err = run_sweep(&c, &opts(&dir)).unwrap_err();
    assert!(matches!(err, SweepError::Refused { .. }), "{err}");
    assert!(err.to_string().contains("solver.modes: 2 → 3"), "{err}");
    let mut o = opts(&dir);
    o.force_job_change = true;
    run_sweep(&c, &o).unwrap();
    let m = Manifest::load(&dir).unwrap().unwrap();
    assert_eq!(m.job_hash, c.job_hash());
    assert_eq!(m.overrides.len(), 1);
    assert_eq!(
        m.overrides[0].differences,
        vec!["solver.modes: 2 → 3".to_string()]
    );
    // The forced change was reduced again: the tables are the new job's.
    assert!(folder_status(&dir).unwrap().reduced);
    // A different grid shape is refused even when forced.
    let e = Fake::new(5, 2);
    assert!(matches!(run_sweep(&e, &o), Err(SweepError::Refused { .. })));
    // So are other values on an axis of the same size: the chunks hold the old ones.
    let mut f = Fake::new(4, 2);
    f.text = f.text.replace("modes = 2", "modes = 4");
    f.first = 10;
    let err = run_sweep(&f, &o).unwrap_err();
    assert!(
        matches!(err, SweepError::Refused { .. }) && err.to_string().contains("values"),
        "{err}"
    );
}

#[test]
fn a_folder_of_another_table_schema_is_refused_even_when_forced() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(4, 2);
    run_sweep(&b, &opts(&dir)).unwrap();
    let path = dir.join("manifest.json");
    let text = fs::read_to_string(&path).unwrap();
    fs::write(
        &path,
        text.replace("\"schema_version\": 1", "\"schema_version\": 0"),
    )
    .unwrap();
    let mut o = opts(&dir);
    o.force_engine_change = true;
    let err = run_sweep(&b, &o).unwrap_err();
    assert!(
        matches!(err, SweepError::Refused { .. }) && err.to_string().contains("schema 0"),
        "{err}"
    );
    // Nothing was removed, and `qzs reduce` refuses it alike.
    assert!(chunk_path(&dir, 0).exists());
    let err = reduce_dir(&b, &dir, false).unwrap_err();
    assert!(matches!(err, SweepError::Refused { .. }), "{err}");
}

#[test]
fn a_chunk_rewritten_after_the_reduce_makes_the_tables_stale() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(10, 4);
    run_sweep(&b, &opts(&dir)).unwrap();
    assert!(folder_status(&dir).unwrap().reduced);
    // Another process rewrites a chunk after the reduce (a --retry-failed beside a
    // `qzs reduce`, or a second shard): a new file under the same name.
    let c2 = chunk_path(&dir, 2);
    let text = fs::read_to_string(&c2).unwrap();
    qzs_table::atomic::write_replace(&c2, text.replace("8 ok", "8 ok ").as_bytes()).unwrap();
    let st = folder_status(&dir).unwrap();
    assert!(st.complete && !st.reduced, "{st:?}");
    // The next sweep has nothing to compute, and reduces again.
    let out = run_sweep(&b, &opts(&dir)).unwrap();
    assert_eq!((out.chunks_computed, out.reduced), (0, true));
    assert!(fs::read_to_string(dir.join("runs.txt"))
        .unwrap()
        .contains("8 ok \n"));
    assert!(folder_status(&dir).unwrap().reduced);
}

#[test]
fn shards_of_another_split_cannot_run_beside_one() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(8, 2);
    // A shard of a split into 4 is running (holds its split's lock shared).
    let running = qzs_table::lock::FileLock::shared(&dir.join("locks/split-4.lock")).unwrap();
    let shown = std::sync::Arc::new(Messages::default());
    let mut o = opts(&dir);
    o.observer = shown.clone();
    let err = run_sweep(&b, &o).unwrap_err();
    assert!(
        matches!(err, SweepError::Refused { .. }) && err.to_string().contains("split into 4"),
        "{err}"
    );
    assert!(b.computed().is_empty());
    // The refusal is all it says: no plan or estimate first, and no design run for one.
    assert!(
        shown.0.lock().unwrap().is_empty(),
        "{:?}",
        shown.0.lock().unwrap()
    );
    assert!(b.calibrated.lock().unwrap().is_empty());
    // A shard of the same split runs beside it.
    let mut o = opts(&dir);
    o.shard = Shard::new(2, 4).unwrap();
    run_sweep(&b, &o).unwrap();
    drop(running);
    // Once it has ended, another split may continue the folder.
    let out = run_sweep(&b, &opts(&dir)).unwrap();
    assert!(out.complete);
}

#[test]
fn second_process_on_same_shard_refused() {
    let (_tmp, dir) = out_dir();
    fs::create_dir_all(dir.join("locks")).unwrap();
    let held =
        qzs_table::lock::FileLock::try_exclusive(&dir.join("locks/shard-1-of-1.lock")).unwrap();
    assert!(matches!(held, qzs_table::lock::TryLock::Acquired(_)));
    let b = Fake::new(4, 2);
    let err = run_sweep(&b, &opts(&dir)).unwrap_err();
    assert!(matches!(err, SweepError::Refused { .. }), "{err}");
    assert!(
        err.to_string()
            .contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    // Another shard of the same folder is fine.
    let mut o = opts(&dir);
    o.shard = Shard::new(1, 2).unwrap();
    run_sweep(&b, &o).unwrap();
    drop(held);
    // A stale lock file (no holder) does not block.
    run_sweep(&b, &opts(&dir)).unwrap();
}

#[test]
fn retry_failed_reruns_only_chunks_with_failures() {
    let (_tmp, dir) = out_dir();
    let mut b = Fake::new(8, 4);
    b.failing = vec![5];
    b.broken.store(true, Ordering::SeqCst);
    run_sweep(&b, &opts(&dir)).unwrap();
    let st = folder_status(&dir).unwrap();
    assert_eq!((st.runs_failed, st.runs_by_status["diverged"]), (4, 4));
    b.broken.store(false, Ordering::SeqCst);
    let mut o = opts(&dir);
    o.retry_failed = true;
    let out = run_sweep(&b, &o).unwrap();
    assert_eq!((out.chunks_computed, out.reduced), (1, true));
    assert_eq!(b.computed(), vec![0, 1, 2, 2, 3]);
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt")).unwrap(),
        expected_runs(8, 4)
    );
    assert_eq!(folder_status(&dir).unwrap().runs_failed, 0);
    // A missing summary falls back to reading the chunk.
    fs::remove_file(summary_path(&dir, 3)).unwrap();
    let st = folder_status(&dir).unwrap();
    assert_eq!(st.runs_by_status.get("unsummarized"), Some(&8));
    run_sweep(&b, &o).unwrap();
    assert!(summary_path(&dir, 3).exists());
}

#[test]
fn partial_reduce() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(6, 4);
    let mut o = opts(&dir);
    o.shard = Shard::new(1, 2).unwrap();
    run_sweep(&b, &o).unwrap();
    assert!(!dir.join("runs.txt").exists());
    reduce_dir(&b, &dir, true).unwrap();
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt"))
            .unwrap()
            .lines()
            .count(),
        16
    );
    // The marker says the tables are partial, and from how many chunks: never current.
    assert_eq!(
        crate::engine::tables_on_disk(&dir),
        crate::engine::TablesOnDisk::Partial(2)
    );
    let st = folder_status(&dir).unwrap();
    assert!(!st.complete && !st.reduced && st.chunks_done == 2);
    assert_eq!(
        (st.tables.as_str(), st.tables_partial_chunks),
        ("partial", Some(2))
    );
    let text = st.to_text();
    assert!(
        text.contains("final tables: partial, from 2 of 3 chunks"),
        "{text}"
    );
    // The other shard completes the folder and writes the complete tables over them.
    o.shard = Shard::new(2, 2).unwrap();
    run_sweep(&b, &o).unwrap();
    let st = folder_status(&dir).unwrap();
    assert!(st.reduced, "{st:?}");
    assert_eq!(
        (st.tables.as_str(), st.tables_partial_chunks),
        ("current", None)
    );
    assert_eq!(
        fs::read_to_string(dir.join("runs.txt")).unwrap(),
        expected_runs(6, 4)
    );
}

#[test]
fn not_enough_disk_is_bad_input_and_writes_nothing() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(u64::MAX / 1_000_000, 1000);
    let err = run_sweep(&b, &opts(&dir)).unwrap_err();
    assert!(matches!(err, SweepError::BadInput { .. }), "{err}");
    assert!(err.to_string().contains("free"), "{err}");
    assert!(!dir.exists());
    // Refused before the time estimate, which runs a design (seconds on a slow machine).
    assert!(b.calibrated.lock().unwrap().is_empty());
}

/// Shows every message and keeps them.
#[derive(Default)]
struct Messages(Mutex<Vec<String>>);

impl crate::progress::Observer for Messages {
    fn message(&self, _level: crate::progress::Level, text: &str) {
        self.0.lock().unwrap().push(text.to_string());
    }
}

#[test]
fn the_time_estimate_runs_the_first_design_to_compute_only_when_shown() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(6, 2);
    let shown = std::sync::Arc::new(Messages::default());
    let mut o = opts(&dir);
    o.observer = shown.clone();
    run_sweep(&b, &o).unwrap();
    assert_eq!(*b.calibrated.lock().unwrap(), vec![0]);
    let said = shown.0.lock().unwrap().join("\n");
    assert!(
        said.contains("estimate: ") && said.contains("; time ~"),
        "{said}"
    );
    // Nothing shows it (the library's default observer, `--progress quiet`): no design is
    // computed for it.
    let (_tmp2, dir2) = out_dir();
    let b = Fake::new(6, 2);
    run_sweep(&b, &opts(&dir2)).unwrap();
    assert!(b.calibrated.lock().unwrap().is_empty());
}

#[test]
fn status_lists_the_shards_of_a_split_that_never_ran() {
    let (_tmp, dir) = out_dir();
    let b = Fake::new(12, 2);
    let mut o = opts(&dir);
    o.shard = Shard::new(1, 3).unwrap();
    run_sweep(&b, &o).unwrap();
    let st = folder_status(&dir).unwrap();
    let shards: Vec<(&str, &str)> = st
        .shards
        .iter()
        .map(|s| (s.shard.as_str(), s.state.as_str()))
        .collect();
    assert_eq!(
        shards,
        vec![
            ("1/3", "finished"),
            ("2/3", "not_started"),
            ("3/3", "not_started")
        ]
    );
    assert_eq!(st.shards[0].host, qzs_table::lock::host_name());
    assert!(
        st.to_text().contains("shard 2/3: chunks 0/1 not started"),
        "{}",
        st.to_text()
    );
}

#[test]
fn a_shard_waits_for_its_lock_when_asked() {
    let (_tmp, dir) = out_dir();
    let lock = dir.join("locks/shard-1-of-1.lock");
    let held = match qzs_table::lock::FileLock::try_exclusive(&lock).unwrap() {
        qzs_table::lock::TryLock::Acquired(l) => l,
        qzs_table::lock::TryLock::Busy(h) => panic!("held by {h}"),
    };
    let b = Fake::new(4, 2);
    // The holder lets go after a moment: a sweep that may wait 30 s gets the lock.
    let release = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(300));
        drop(held);
    });
    let mut o = opts(&dir);
    o.wait_lock = std::time::Duration::from_secs(30);
    let out = run_sweep(&b, &o).unwrap();
    assert!(out.complete);
    release.join().unwrap();
}
