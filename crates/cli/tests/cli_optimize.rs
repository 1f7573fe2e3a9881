//! `qzs optimize`: reproducibility across thread counts, kill -9 and resume,
//! refusal of a changed job, bad input, and the outputs of a small bridge search.

use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

mod common;
use common::{ok, qzs, run, write_job};

const TEST_JOB: &str =
    "[optimize]\npopulation = 12\ngenerations = 30\nseed = 11\nlocal_max_evaluations = 80\n";

fn test_search(job: &str, out: &Path, threads: &str, extra: &[&str]) -> Output {
    let mut a = vec![
        "optimize",
        job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        threads,
    ];
    a.extend_from_slice(&["--test-problem", "rosenbrock", "--test-dim", "3"]);
    a.extend_from_slice(extra);
    run(&a)
}

#[test]
fn help_mentions_out_and_threads() {
    let o = run(&["optimize", "--help"]);
    ok(&o);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("--out") && s.contains("--threads"), "{s}");
}

#[test]
fn same_seed_same_bits_with_one_and_two_threads() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", TEST_JOB);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    ok(&test_search(&job, &a, "1", &[]));
    ok(&test_search(&job, &b, "2", &[]));
    assert_eq!(
        std::fs::read(a.join("best.json")).unwrap(),
        std::fs::read(b.join("best.json")).unwrap()
    );
    assert_eq!(
        std::fs::read(a.join("evaluations.parquet")).unwrap(),
        std::fs::read(b.join("evaluations.parquet")).unwrap()
    );
}

fn generations_done(dir: &Path) -> usize {
    let Ok(text) = std::fs::read_to_string(dir.join("state.json")) else {
        return 0;
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return 0;
    };
    v["generations_done"].as_u64().unwrap_or(0) as usize
}

#[test]
fn kill_9_then_rerun_gives_the_uninterrupted_result() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", TEST_JOB);
    let whole = t.path().join("whole");
    ok(&test_search(&job, &whole, "2", &[]));

    let cut = t.path().join("cut");
    let mut child = qzs()
        .args([
            "optimize",
            &job,
            "--out",
            cut.to_str().unwrap(),
            "--threads",
            "2",
        ])
        .args([
            "--test-problem",
            "rosenbrock",
            "--test-dim",
            "3",
            "--test-delay-ms",
            "10",
        ])
        .stderr(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while generations_done(&cut) < 6 {
        assert!(start.elapsed() < Duration::from_secs(60), "no progress");
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = generations_done(&cut);
    assert!(done < 30, "killed mid-run, at generation {done}");
    assert!(!cut.join("best.json").exists());

    let o = test_search(&job, &cut, "1", &[]);
    ok(&o);
    assert_eq!(
        std::fs::read(whole.join("best.json")).unwrap(),
        std::fs::read(cut.join("best.json")).unwrap()
    );
    assert_eq!(
        std::fs::read(whole.join("evaluations.parquet")).unwrap(),
        std::fs::read(cut.join("evaluations.parquet")).unwrap(),
        "every evaluation once, none lost"
    );
}

/// A small search run to its end in `o` of a fresh temporary folder: (the folder's guard,
/// the job file, the search folder).
fn small_finished_search() -> (tempfile::TempDir, String, std::path::PathBuf) {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(
        t.path(),
        "job.toml",
        "[optimize]\npopulation = 6\ngenerations = 2\nlocal_max_evaluations = 3\n",
    );
    let out = t.path().join("o");
    ok(&test_search(&job, &out, "1", &[]));
    (t, job, out)
}

#[test]
fn a_changed_job_in_an_existing_folder_is_refused() {
    let (t, _job, out) = small_finished_search();
    let other = write_job(
        t.path(),
        "other.toml",
        "[optimize]\npopulation = 6\ngenerations = 2\nseed = 2\nlocal_max_evaluations = 3\n",
    );
    // A refused resume changes nothing, not even a leftover temporary file (its writer's pid
    // is beyond Linux's largest pid_max: no process).
    let leftover = out.join(".best.json.tmp-4194999");
    std::fs::write(&leftover, "partial").unwrap();
    let o = test_search(&other, &out, "1", &[]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("differs"));
    assert!(leftover.exists(), "a refused resume cleaned the folder");
}

#[test]
fn a_folder_another_process_searches_in_is_refused_and_left_as_it_was() {
    let (_t, job, out) = small_finished_search();
    let state = std::fs::read(out.join("state.json")).unwrap();
    // This test process plays the other search: it holds the folder's lock.
    let held = match qzs_table::lock::FileLock::try_exclusive(&out.join("optimize.lock")).unwrap() {
        qzs_table::lock::TryLock::Acquired(l) => l,
        qzs_table::lock::TryLock::Busy(h) => panic!("lock held after the search ended: {h}"),
    };
    let o = test_search(&job, &out, "1", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("another process") && err.contains(&format!("pid {}", std::process::id())),
        "{err}"
    );
    assert_eq!(std::fs::read(out.join("state.json")).unwrap(), state);
    drop(held);
    // Free again, the search cleans up what dead writers left, but not the page that a
    // running `qzs report` (pid 1 always runs) is writing into the folder.
    let dead = out.join(".best.json.tmp-4194999");
    let live = out.join(".report.html.tmp-1");
    std::fs::write(&dead, "partial").unwrap();
    std::fs::write(&live, "being written").unwrap();
    ok(&test_search(&job, &out, "1", &[]));
    assert!(!dead.exists() && live.exists());
}

#[test]
fn bad_optimize_values_are_bad_input_naming_the_key() {
    let t = tempfile::tempdir().unwrap();
    for (text, key) in [
        ("[optimize]\npopulation = 2\n", "optimize.population"),
        ("[optimize]\ncr = 2.0\n", "optimize.cr"),
        (
            "[optimize.variables]\n\"support.theta0_deg\" = [5.0, 120.0]\n",
            "support.theta0_deg",
        ),
        (
            "[optimize]\nobjective = \"loudness\"\n",
            "optimize.objective",
        ),
    ] {
        let job = write_job(t.path(), "bad.toml", text);
        let out = t.path().join("bad");
        let o = run(&["optimize", &job, "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(key), "{text}: {err}");
        assert!(!out.exists(), "{text}: a folder was made for bad input");
    }
    // A --set that the search replaces in every design: a variable (the default ones
    // include θ0 and k_h, and β_s is k_h's alternative) or the pacing frequency.
    let job = write_job(t.path(), "good.toml", TEST_JOB);
    let out = t.path().join("bad-set");
    for (set, source) in [
        (
            "support.theta0_deg=40",
            "search variable \"support.theta0_deg\"",
        ),
        (
            "support.left.beta_s=0.9",
            "search variable \"support.k_h_n_per_m\"",
        ),
        ("pedestrian.fp_hz=2.0", "[optimize] fp_hz"),
    ] {
        let o = run(&[
            "optimize",
            &job,
            "--out",
            out.to_str().unwrap(),
            "--set",
            set,
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(
            err.contains(&format!("--set {set}")) && err.contains(source),
            "{set}: {err}"
        );
        assert!(!out.exists(), "{set}: a folder was made for bad input");
    }
    let out = t.path().join("bad-problem");
    let o = run(&[
        "optimize",
        &job,
        "--out",
        out.to_str().unwrap(),
        "--test-problem",
        "nosuch",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--test-problem nosuch"), "{err}");
    assert!(!out.exists(), "a folder was made for bad input");
}

#[test]
fn a_small_bridge_search_writes_its_outputs_and_a_runnable_best_job() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(
        t.path(),
        "job.toml",
        r#"[pedestrian]
load_model = "force"
[optimize]
population = 6
generations = 2
fp_hz = { from = 1.8, to = 2.2, count = 2 }
local_max_evaluations = 4
response_fp_hz = { from = 1.5, to = 12.0, count = 5 }
[optimize.variables]
"support.theta0_deg" = [30.0, 50.0]
"support.beta_s" = [0.7, 0.95]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
"#,
    );
    let out = t.path().join("o");
    let o = run(&[
        "optimize",
        &job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    ok(&o);
    for f in [
        "evaluations.parquet",
        "best.toml",
        "best_response.parquet",
        "best.json",
        "state.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let best: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("best.json")).unwrap()).unwrap();
    assert_eq!(best["feasible"], true, "{best}");
    assert_eq!(best["evaluations"].as_u64().unwrap(), (6 * 2 + 4) as u64);
    // best_response.parquet names the best variables as a JSON object.
    let frame = qzs_table::read_frame(&out.join("best_response.parquet")).unwrap();
    let vars: serde_json::Value =
        serde_json::from_str(frame.meta("best_variables").expect("best_variables")).unwrap();
    for key in [
        "support.theta0_deg",
        "support.beta_s",
        "support.lambda_n_s_per_m",
    ] {
        assert!(vars[key].is_number(), "{key} in {vars}");
    }
    let sim = run(&[
        "simulate",
        out.join("best.toml").to_str().unwrap(),
        "--json",
    ]);
    ok(&sim);
    let s: serde_json::Value = serde_json::from_slice(&sim.stdout).unwrap();
    // best.toml is set at the worst-case pacing frequency: simulate reproduces the objective.
    let rel = (s["max_defl_m"].as_f64().unwrap() - best["objective"].as_f64().unwrap()).abs()
        / best["objective"].as_f64().unwrap();
    assert!(rel < 1e-9, "{s} vs {best}");
    // Running again in the finished folder returns the same result without recomputing.
    let again = run(&["optimize", &job, "--out", out.to_str().unwrap()]);
    ok(&again);
    let best2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("best.json")).unwrap()).unwrap();
    assert_eq!(best, best2);
}
