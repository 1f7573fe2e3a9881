//! `qzs sweep`, `resume`, `status`, `reduce` through the real binary: kill -9 and resume,
//! thread and shard independence, refusals, locks, corrupt chunks, status while running.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn qzs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
}

/// 3 × 3 designs × 4 f_p, one design per chunk with `--chunk-runs 4` (9 chunks).
const SMALL: &str = r#"[pedestrian]
load_model = "force"
[solver]
modes = 2
[grid]
"support.theta0_deg" = [30.0, 37.5, 45.0]
"support.beta_s" = [0.8, 0.9, 1.0]
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 4 }
"#;

/// 20 × 10 designs × 20 f_p = 4000 runs, 100 chunks with `--chunk-runs 40`: a few
/// seconds on one thread. The loose tolerance keeps the step counts (and the test) small:
/// these tests are about chunks, locks and resume, not accuracy.
const LONG: &str = r#"[pedestrian]
load_model = "force"
[solver]
modes = 2
rtol = 1e-3
[grid]
"support.theta0_deg" = { from = 30.0, to = 50.0, count = 20 }
"support.beta_s" = { from = 0.7, to = 1.0, count = 10 }
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 20 }
"#;

/// LONG with twice the θ0 values: 8000 runs, 200 chunks, for the kill test.
fn kill_job() -> String {
    LONG.replace("to = 50.0, count = 20", "to = 50.0, count = 40")
}

fn write_job(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

fn sweep(job: &Path, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = qzs();
    c.arg("sweep")
        .arg(job)
        .arg("--out")
        .arg(out)
        .args(["--progress", "quiet"])
        .args(extra);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn spawn_sweep(job: &Path, out: &Path, extra: &[&str], trace: Option<&Path>) -> Child {
    let mut c = qzs();
    c.arg("sweep")
        .arg(job)
        .arg("--out")
        .arg(out)
        .args(["--progress", "quiet"])
        .args(extra);
    if let Some(t) = trace {
        c.env("QZS_TRACE_CHUNKS", t);
    }
    c.stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tables(out: &Path) -> (Vec<u8>, Vec<u8>) {
    (
        fs::read(out.join("runs.parquet")).unwrap(),
        fs::read(out.join("designs.parquet")).unwrap(),
    )
}

fn assert_same_tables(a: &Path, b: &Path) {
    let (ra, da) = tables(a);
    let (rb, db) = tables(b);
    assert!(
        ra == rb,
        "runs.parquet of {} and {} differ",
        a.display(),
        b.display()
    );
    assert!(
        da == db,
        "designs.parquet of {} and {} differ",
        a.display(),
        b.display()
    );
}

fn status_json(out: &Path) -> serde_json::Value {
    let o = qzs().arg("status").arg(out).arg("--json").output().unwrap();
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

fn trace_counts(path: &Path) -> HashMap<u64, u32> {
    let mut m = HashMap::new();
    for l in fs::read_to_string(path).unwrap_or_default().lines() {
        let c: u64 = l.strip_prefix("computed ").unwrap().parse().unwrap();
        *m.entry(c).or_insert(0) += 1;
    }
    m
}

/// Waits until `f` holds (polling), failing after `limit`.
fn wait_for(limit: Duration, what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < limit, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn chunk_files(out: &Path) -> usize {
    fs::read_dir(out.join("chunks"))
        .map(|rd| {
            rd.flatten()
                .filter(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.starts_with("chunk-") && n.ends_with(".parquet")
                })
                .count()
        })
        .unwrap_or(0)
}

/// A tiny seeded generator (xorshift64*), so the kill moments are reproducible.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn killed_three_times_then_resumed_equals_uninterrupted() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "kill.toml", &kill_job());
    let reference = d.path().join("ref");
    ok(&sweep(
        &job,
        &reference,
        &["--threads", "2", "--chunk-runs", "40"],
        &[],
    ));

    let out = d.path().join("killed");
    let trace = d.path().join("trace.txt");
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let mut kills = 0;
    for _ in 0..3 {
        let before = chunk_files(&out);
        let mut child = spawn_sweep(
            &job,
            &out,
            &["--threads", "1", "--chunk-runs", "40"],
            Some(&trace),
        );
        // Let it commit at least one new chunk, then kill it at a random moment.
        wait_for(Duration::from_secs(60), "a new chunk", || {
            chunk_files(&out) > before
        });
        std::thread::sleep(Duration::from_secs_f64(0.05 + 0.4 * rng.next_f64()));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        assert!(
            !out.join("runs.parquet").exists(),
            "the sweep finished before kill {kills}: make the job longer"
        );
        kills += 1;
    }
    assert_eq!(kills, 3);
    let partial = status_json(&out);
    assert!(partial["chunks_done"].as_u64().unwrap() < 200);
    assert_eq!(partial["running"], false);

    // The same command again resumes and finishes.
    let o = sweep(
        &job,
        &out,
        &["--threads", "2", "--chunk-runs", "40"],
        &[("QZS_TRACE_CHUNKS", trace.to_str().unwrap())],
    );
    ok(&o);
    assert_same_tables(&reference, &out);

    let counts = trace_counts(&trace);
    let twice: Vec<_> = counts.iter().filter(|(_, &n)| n > 1).collect();
    assert!(
        twice.is_empty(),
        "chunks computed twice after being committed: {twice:?}"
    );
    // A kill between a chunk's commit and its trace line loses at most that line.
    assert!(
        counts.len() >= 200 - kills,
        "{} chunks traced",
        counts.len()
    );
    let st = status_json(&out);
    assert_eq!(
        (st["chunks_done"].as_u64(), st["runs_done"].as_u64()),
        (Some(200), Some(8000))
    );
    assert_eq!(
        (st["complete"].as_bool(), st["reduced"].as_bool()),
        (Some(true), Some(true))
    );
}

#[test]
fn threads_and_shards_give_identical_tables() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let one = d.path().join("t1");
    let two = d.path().join("t2");
    ok(&sweep(
        &job,
        &one,
        &["--threads", "1", "--chunk-runs", "4"],
        &[],
    ));
    ok(&sweep(
        &job,
        &two,
        &["--threads", "2", "--chunk-runs", "4"],
        &[],
    ));
    assert_same_tables(&one, &two);

    let sharded = d.path().join("sharded");
    for i in 1..=3 {
        assert!(!sharded.join("runs.parquet").exists());
        let shard = format!("{i}/3");
        ok(&sweep(
            &job,
            &sharded,
            &["--shard", &shard, "--chunk-runs", "4"],
            &[],
        ));
        if i < 3 {
            // An incomplete folder cannot be reduced; the message names the missing shard.
            let r = qzs().arg("reduce").arg(&sharded).output().unwrap();
            assert_eq!(r.status.code(), Some(3), "{}", stderr(&r));
            assert!(stderr(&r).contains("shard 3/3"), "{}", stderr(&r));
        }
    }
    assert_same_tables(&one, &sharded);
    let st = status_json(&sharded);
    assert_eq!(st["shards"].as_array().unwrap().len(), 3);
    // Reduce again: idempotent, same bytes.
    ok(&qzs().arg("reduce").arg(&sharded).output().unwrap());
    assert_same_tables(&one, &sharded);

    // Slurm array via --shard auto (task ids 5..=7: shard = ID − MIN + 1).
    let slurm = d.path().join("slurm");
    for id in ["5", "6", "7"] {
        let env = [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
        ];
        ok(&sweep(
            &job,
            &slurm,
            &["--shard", "auto", "--chunk-runs", "4"],
            &env,
        ));
    }
    assert_same_tables(&one, &slurm);
}

#[test]
fn a_set_that_a_grid_axis_replaces_is_bad_input_and_changes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let out = d.path().join("o");
    // In a new folder: nothing is made.
    for (set, axis) in [
        ("support.theta0_deg=40", "support.theta0_deg"),
        ("support.right.beta_s=0.95", "support.beta_s"),
        ("support.k_h_n_per_m=4e5", "support.beta_s"),
        ("pedestrian.fp_hz=2.0", "pedestrian.fp_hz"),
    ] {
        let o = sweep(&job, &out, &["--set", set], &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(
            err.contains(&format!("--set {set}")) && err.contains(&format!("grid axis \"{axis}\"")),
            "{set}: {err}"
        );
        assert!(!out.exists(), "{set}: bad input must write nothing");
    }
    // In a finished folder: refused before the job is compared, the folder as it was.
    ok(&sweep(&job, &out, &[], &[]));
    let manifest = fs::read(out.join("manifest.json")).unwrap();
    let runs = fs::read(out.join("runs.parquet")).unwrap();
    let o = sweep(&job, &out, &["--set", "support.theta0_deg=40"], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(fs::read(out.join("manifest.json")).unwrap(), manifest);
    assert_eq!(fs::read(out.join("runs.parquet")).unwrap(), runs);
    // A key no axis replaces is an ordinary change of the job (refused as such, exit 3).
    let o = sweep(&job, &out, &["--set", "support.bars=4"], &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
}

#[test]
fn bad_shards_are_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let out = d.path().join("o");
    for bad in ["0/3", "4/3", "two/3", "3"] {
        let o = sweep(&job, &out, &["--shard", bad], &[]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("--shard"), "{}", stderr(&o));
    }
    let mut c = qzs();
    c.arg("sweep")
        .arg(&job)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "auto"]);
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(k);
    }
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("SLURM_ARRAY_TASK_ID"), "{}", stderr(&o));
    assert!(!out.exists(), "bad input must write nothing");
}

#[test]
fn changed_job_refused_naming_the_key_and_resume_uses_stored_job() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let out = d.path().join("o");
    ok(&sweep(&job, &out, &["--chunk-runs", "4"], &[]));
    let changed = write_job(
        d.path(),
        "changed.toml",
        &SMALL.replace("modes = 2", "modes = 3"),
    );
    let o = sweep(&changed, &out, &[], &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("solver.modes: 2 → 3"), "{}", stderr(&o));
    let o = sweep(&job, &out, &["--set", "bridge.length_m=51.0"], &[]);
    assert_eq!(o.status.code(), Some(3));
    assert!(stderr(&o).contains("bridge.length_m"), "{}", stderr(&o));
    // resume continues the stored job (here: a finished one).
    let r = qzs()
        .arg("resume")
        .arg(&out)
        .args(["--progress", "quiet"])
        .output()
        .unwrap();
    ok(&r);
    // The override is recorded in the manifest.
    ok(&sweep(&changed, &out, &["--force-job-change"], &[]));
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["overrides"][0]["flag"], "--force-job-change");
    assert_eq!(m["overrides"][0]["differences"][0], "solver.modes: 2 → 3");
}

#[test]
fn truncated_chunk_is_recomputed() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let reference = d.path().join("ref");
    ok(&sweep(&job, &reference, &["--chunk-runs", "4"], &[]));
    let out = d.path().join("o");
    ok(&sweep(&job, &out, &["--chunk-runs", "4"], &[]));
    let victim = out.join("chunks/chunk-000004.parquet");
    let bytes = fs::read(&victim).unwrap();
    fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    fs::write(out.join("chunks/.chunk-000007.parquet.tmp"), b"left over").unwrap();
    let trace = d.path().join("trace.txt");
    let o = sweep(
        &job,
        &out,
        &[],
        &[("QZS_TRACE_CHUNKS", trace.to_str().unwrap())],
    );
    ok(&o);
    assert!(
        stderr(&o).contains("corrupt or truncated"),
        "{}",
        stderr(&o)
    );
    assert_eq!(fs::read_to_string(&trace).unwrap(), "computed 4\n");
    assert!(!out.join("chunks/.chunk-000007.parquet.tmp").exists());
    assert_same_tables(&reference, &out);
}

/// A copied folder's final tables stay current (the fingerprint is of the chunks' content,
/// not of their inodes); a chunk of another job copied in is refused by `reduce`, and
/// recomputed by `resume`; a manifest deleted under another job's chunks does not make
/// them this job's.
#[test]
fn a_chunk_of_another_job_is_never_taken_for_this_ones() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let other = write_job(
        d.path(),
        "other.toml",
        &SMALL.replace("[solver]", "[solver]\nrtol = 1e-5"),
    );
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    ok(&sweep(&job, &a, &["--chunk-runs", "4"], &[]));
    ok(&sweep(&other, &b, &["--chunk-runs", "4"], &[]));
    let copy = d.path().join("copy");
    let cp = Command::new("cp").arg("-a").arg(&a).arg(&copy).status();
    assert!(cp.unwrap().success());
    assert_eq!(status_json(&copy)["reduced"], true, "a copy reads as stale");

    fs::copy(
        b.join("chunks/chunk-000002.parquet"),
        copy.join("chunks/chunk-000002.parquet"),
    )
    .unwrap();
    let o = qzs().arg("reduce").arg(&copy).output().unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another job") && stderr(&o).contains("chunk-000002.parquet"),
        "{}",
        stderr(&o)
    );
    let trace = d.path().join("trace.txt");
    let o = qzs()
        .args(["resume", "--progress", "quiet"])
        .arg(&copy)
        .env("QZS_TRACE_CHUNKS", &trace)
        .output()
        .unwrap();
    ok(&o);
    assert!(stderr(&o).contains("of another job"), "{}", stderr(&o));
    assert_eq!(fs::read_to_string(&trace).unwrap(), "computed 2\n");
    assert_same_tables(&a, &copy);

    // Without its manifest, a's folder swept with the other job: every chunk recomputed.
    fs::remove_file(a.join("manifest.json")).unwrap();
    ok(&sweep(&other, &a, &["--chunk-runs", "4"], &[]));
    assert_same_tables(&b, &a);
}
#[test]
fn same_shard_twice_refused_and_stale_lock_does_not_block() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "long.toml", LONG);
    let out = d.path().join("o");
    let mut first = spawn_sweep(&job, &out, &["--threads", "1", "--chunk-runs", "40"], None);
    wait_for(Duration::from_secs(60), "the first chunk", || {
        chunk_files(&out) > 0
    });

    // While it runs: a second process on the same shard is refused and names the holder.
    let o = sweep(&job, &out, &["--threads", "1"], &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("pid {}", first.id())),
        "{}",
        stderr(&o)
    );

    // status works while running.
    let st = status_json(&out);
    assert_eq!(st["running"], true, "{st}");
    assert_eq!(st["shards"][0]["state"], "running");
    assert!(st["chunks_done"].as_u64().unwrap() >= 1);

    // Kill it: the lock file stays, but its flock died with the process.
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(out.join("locks/shard-1-of-1.lock").exists());
    let o = sweep(&job, &out, &["--threads", "2"], &[]);
    ok(&o);
    let st = status_json(&out);
    assert_eq!(
        (st["complete"].as_bool(), st["running"].as_bool()),
        (Some(true), Some(false))
    );
    assert_eq!(
        st["runs_by_status"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum::<u64>(),
        4000
    );
}

#[test]
fn sigterm_stops_cleanly_and_resume_finishes() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "long.toml", LONG);
    let out = d.path().join("o");
    let child = spawn_sweep(&job, &out, &["--threads", "1", "--chunk-runs", "40"], None);
    wait_for(Duration::from_secs(60), "the first chunk", || {
        chunk_files(&out) > 0
    });
    let k = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let p: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("progress-shard-1-of-1.json")).unwrap())
            .unwrap();
    assert_eq!(p["state"], "interrupted");
    assert!(fs::read_dir(out.join("chunks"))
        .unwrap()
        .flatten()
        .all(|e| !e.file_name().to_string_lossy().contains(".tmp")));
    let r = qzs()
        .arg("resume")
        .arg(&out)
        .args(["--progress", "quiet"])
        .output()
        .unwrap();
    ok(&r);
    assert!(out.join("runs.parquet").exists());
}

#[test]
fn unstable_grid_points_are_rows_not_a_crash_and_partial_reduce() {
    let d = tempfile::tempdir().unwrap();
    let text = SMALL.replace("[0.8, 0.9, 1.0]", "{ from = 0.8, to = 1.2, count = 3 }");
    let job = write_job(d.path(), "wide.toml", &text);
    let out = d.path().join("o");
    let o = sweep(&job, &out, &["--chunk-runs", "4", "--shard", "1/2"], &[]);
    ok(&o);
    let r = qzs().arg("reduce").arg(&out).output().unwrap();
    assert_eq!(r.status.code(), Some(3));
    assert!(
        stderr(&r).contains("4 of 9 chunks are missing"),
        "{}",
        stderr(&r)
    );
    ok(&qzs()
        .arg("reduce")
        .arg(&out)
        .arg("--partial")
        .output()
        .unwrap());
    ok(&sweep(&job, &out, &["--shard", "2/2"], &[]));
    let st = status_json(&out);
    let by: &serde_json::Map<String, serde_json::Value> = st["runs_by_status"].as_object().unwrap();
    assert_eq!(
        by.values().map(|v| v.as_u64().unwrap()).sum::<u64>(),
        36,
        "{st}"
    );
    for k in by.keys() {
        assert!(
            [
                "ok",
                "unstable",
                "no_equilibrium",
                "stroke_exceeded",
                "diverged",
                "tolerance_not_met"
            ]
            .contains(&k.as_str()),
            "{k}"
        );
    }
    // β_s = 1.2 with the analytic k_v is statically unstable (docs/model.md §2): a third of the runs.
    assert_eq!(
        by.get("unstable").and_then(|v| v.as_u64()),
        Some(12),
        "{st}"
    );
    assert_eq!(st["reduced"], true);
    let text = qzs().arg("status").arg(&out).output().unwrap();
    ok(&text);
    assert!(String::from_utf8_lossy(&text.stdout).contains("chunks 9/9"));
}

#[test]
fn grid_too_large_for_the_disk_is_refused_before_writing() {
    let d = tempfile::tempdir().unwrap();
    let text = r#"[grid]
"support.theta0_deg" = { from = 10.0, to = 60.0, count = 10000 }
"support.beta_s" = { from = 0.7, to = 1.0, count = 10000 }
"support.lambda_n_s_per_m" = { from = 0.0, to = 50000.0, count = 1000 }
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, count = 1000 }
"#;
    let job = write_job(d.path(), "huge.toml", text);
    let out = d.path().join("o");
    let o = sweep(&job, &out, &[], &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("free"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// What each `--progress` mode prints on stderr (the library prints nothing itself; the
/// command renders its messages): `quiet` nothing for a clean sweep and warnings only
/// when there are some; `lines` the plan, the estimate, a progress line and the final
/// tables.
#[test]
fn progress_modes_print_what_they_promise() {
    let d = tempfile::tempdir().unwrap();
    let job = write_job(d.path(), "small.toml", SMALL);
    let quiet = d.path().join("quiet");
    let o = sweep(&job, &quiet, &["--chunk-runs", "4"], &[]);
    ok(&o);
    assert_eq!(stderr(&o), "", "--progress quiet printed something");
    // A leftover temporary file is a warning: printed also when quiet. (Its writer's pid
    // is beyond Linux's largest pid_max: no process; a running writer's file is left alone.)
    fs::write(
        quiet.join("chunks/.chunk-000001.parquet.tmp-4194999"),
        b"left over",
    )
    .unwrap();
    let o = sweep(&job, &quiet, &[], &[]);
    ok(&o);
    assert!(
        stderr(&o).contains("leftover temporary file"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("estimate:"), "{}", stderr(&o));

    let lines = d.path().join("lines");
    let o = qzs()
        .arg("sweep")
        .arg(&job)
        .arg("--out")
        .arg(&lines)
        .args(["--progress", "lines", "--chunk-runs", "4"])
        .output()
        .unwrap();
    ok(&o);
    let err = stderr(&o);
    for want in [
        "sweep: ",
        "estimate: ",
        "runs ",
        "wrote runs.parquet",
        "done: ",
    ] {
        assert!(err.contains(want), "no {want:?} in:\n{err}");
    }
    assert_same_tables(&quiet, &lines);
}
