//! `qzs bench`: its JSON report, its accuracy figure against the reference, and bad
//! input. (Its speed is a figure it prints, not something a test can assert.)

use serde_json::Value;
use std::process::{Command, Output};
use std::sync::OnceLock;

fn qzs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
        .args(args)
        .output()
        .expect("qzs runs")
}

fn bench_json(extra: &[&str]) -> Value {
    let mut args = vec!["bench", "--json", "--repeat", "1", "--no-grid"];
    args.extend_from_slice(extra);
    let out = qzs(&args);
    assert!(
        out.status.success(),
        "qzs {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// `qzs bench` at its defaults (one sweep, no grid), run once for the tests that read it:
/// each run integrates the reference at 51 pacing frequencies.
fn default_bench() -> &'static Value {
    static REPORT: OnceLock<Value> = OnceLock::new();
    REPORT.get_or_init(|| bench_json(&[]))
}

fn num(j: &Value, key: &str) -> f64 {
    j[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {j}"))
}

/// The array of numbers at `key`.
fn numbers(j: &Value, key: &str) -> Vec<f64> {
    j[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is not an array: {j}"))
        .iter()
        .map(|v| v.as_f64().unwrap_or_else(|| panic!("{key} holds {v}")))
        .collect()
}

#[test]
fn the_report_names_the_design_its_steps_and_its_error_against_the_reference() {
    let j = default_bench();
    assert_eq!(j["support"], "qzs");
    assert_eq!(j["load_model"], "mass");
    assert_eq!(num(j, "runs"), 51.0);
    assert_eq!(num(j, "rtol"), 1e-6);
    // Error control's count (one of the ladder) and estimate, and the true error against
    // the reference within what the tolerance allows, on every response of every run.
    let m = num(j, "steps_per_period");
    assert!(qzs_solver::STEP_LADDER.contains(&(m as usize)), "{m}");
    assert!(num(j, "est_rel_err") <= 1e-6, "{j}");
    let ratio = num(j, "true_to_allowed_error");
    assert!(ratio > 0.0 && ratio <= 1.0, "{ratio}");
    assert!(["avx512", "avx2", "baseline"].contains(&j["isa"].as_str().unwrap_or("")));
    assert!(num(j, "runs_per_s_per_core") > 0.0);
    assert!(num(j, "us_per_run") > 0.0);
    assert!(
        (num(j, "runs_per_s_per_core") * num(j, "us_per_run") - 1e6).abs() < 1.0,
        "runs/s and µs per run disagree: {j}"
    );
    // One timed sweep per step count here: its median, fastest and mean are the same.
    assert_eq!(num(j, "sweeps"), 1.0);
    for key in ["best_runs_per_s_per_core", "mean_runs_per_s_per_core"] {
        assert_eq!(num(j, key), num(j, "runs_per_s_per_core"), "{key}: {j}");
    }
    let err = num(j, "peak_rel_err");
    assert!(err > 0.0 && err <= 1e-6, "peak_rel_err {err}");
    let at = num(j, "peak_rel_err_at_fp_hz");
    assert!((1.5..=3.0).contains(&at), "worst f_p {at}");
    // Per pacing frequency: the 51 of the issue, and the errors whose worst is the above.
    let fps = numbers(j, "pacing_hz");
    assert_eq!(fps.len(), 51);
    assert!((fps[0] - 1.5).abs() < 1e-12 && (fps[50] - 3.0).abs() < 1e-12);
    let by_fp = numbers(j, "peak_rel_err_by_fp");
    assert_eq!(by_fp.len(), 51);
    assert!(by_fp.iter().all(|&e| (0.0..=err).contains(&e)), "{by_fp:?}");
    let i = by_fp
        .iter()
        .position(|&e| e == err)
        .expect("the worst is one of them");
    assert_eq!(fps[i], at);
    // The default design sinks ~56 mm under the walker on its zero-stiffness supports.
    let w = num(j, "worst_case_max_defl_m");
    assert!((0.05..0.06).contains(&w), "worst-case max_defl_m {w}");
}

#[test]
fn the_work_precision_table_names_the_fastest_step_count_within_the_target() {
    let j = default_bench();
    let table = j["work_precision"]
        .as_array()
        .expect("work_precision is an array");
    let steps: Vec<f64> = table.iter().map(|p| num(p, "steps_per_period")).collect();
    assert_eq!(steps, [32.0, 24.0, 16.0, 12.0, 10.0, 8.0, 6.0, 5.0]);
    for p in table {
        // Fixed counts: no error control, so no estimate.
        assert!(p["est_rel_err"].is_null(), "{p}");
        assert!(num(p, "runs_per_s_per_core") > 0.0);
        let err = num(p, "peak_rel_err");
        assert!(err > 0.0 && err < 1e-5, "{p}");
        assert_eq!(p["peak_rel_err_by_fp"].as_array().map(Vec::len), Some(51));
    }
    // Errors grow as the steps coarsen, from 16 to 6 steps.
    let errs: Vec<f64> = table[2..7].iter().map(|p| num(p, "peak_rel_err")).collect();
    assert!(errs.windows(2).all(|w| w[0] < w[1]), "{errs:?}");
    assert_eq!(num(j, "target_peak_rel_err"), 1e-6);
    let best = &j["fastest_within_target"];
    assert!(num(best, "peak_rel_err") <= 1e-6, "{best}");
    let best_rate = num(best, "runs_per_s_per_core");
    for p in table.iter().filter(|p| num(p, "peak_rel_err") <= 1e-6) {
        assert!(
            num(p, "runs_per_s_per_core") <= best_rate,
            "{p} is faster than {best}"
        );
    }
    // A target no step count holds leaves it null.
    let j = bench_json(&["--target-peak-rel-err", "1e-12"]);
    assert!(j["fastest_within_target"].is_null(), "{j}");
}

#[test]
fn the_timings_are_the_median_fastest_and_mean_of_the_sweeps() {
    let out = qzs(&[
        "bench",
        "--json",
        "--repeat",
        "4",
        "--skip-reference",
        "--no-grid",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(num(&j, "sweeps"), 4.0);
    assert_eq!(num(&j, "runs"), 4.0 * 51.0);
    let (median, best, mean) = (
        num(&j, "runs_per_s_per_core"),
        num(&j, "best_runs_per_s_per_core"),
        num(&j, "mean_runs_per_s_per_core"),
    );
    assert!(best >= median && best >= mean, "{j}");
    // The mean rate is the runs over the total seconds.
    let total = num(&j, "seconds");
    assert!((mean * total / (4.0 * 51.0) - 1.0).abs() < 1e-9, "{j}");
    for p in j["work_precision"].as_array().expect("an array") {
        assert_eq!(num(p, "sweeps"), 4.0, "{p}");
        assert!(num(p, "best_runs_per_s_per_core") >= num(p, "runs_per_s_per_core"));
    }
}

#[test]
fn a_looser_tolerance_takes_no_more_steps_and_holds_it() {
    let default = num(default_bench(), "steps_per_period");
    for rtol in ["1e-5", "1e-4"] {
        let j = bench_json(&["--set", &format!("solver.rtol={rtol}")]);
        assert!(num(&j, "steps_per_period") <= default, "rtol {rtol}: {j}");
        let ratio = num(&j, "true_to_allowed_error");
        assert!(ratio <= 1.0, "rtol {rtol}: {ratio} of the allowed error");
    }
}

#[test]
fn bad_input_is_exit_2_naming_the_key() {
    for (set, key) in [
        ("solver.rtol=0", "solver.rtol"),
        ("solver.rtol=0.5", "solver.rtol"),
        ("support.theta0_deg=95", "support.theta0_deg"),
        ("solver.rtoll=1e-7", "solver.rtol"),
    ] {
        let out = qzs(&["bench", "--json", "--repeat", "1", "--set", set]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--set {set}: {stderr}");
        assert!(stderr.contains(key), "--set {set}: {stderr}");
        assert!(out.stdout.is_empty(), "--set {set} printed a report");
    }
    for (flag, value) in [
        ("--reference-rtol", "1e-6"),
        ("--reference-rtol", "0"),
        ("--reference-rtol", "NaN"),
        ("--target-peak-rel-err", "0"),
        ("--target-peak-rel-err", "-1e-6"), // given as --target-peak-rel-err=-1e-6
        ("--target-peak-rel-err", "inf"),
    ] {
        let arg = format!("{flag}={value}");
        let out = qzs(&["bench", "--json", "--repeat", "1", &arg]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {stderr}");
        assert!(
            stderr.contains(flag) && stderr.contains("allowed"),
            "{flag} {value}: {stderr}"
        );
        assert!(out.stdout.is_empty(), "{flag} {value} printed a report");
    }
}

/// `QZS_MAX_ISA` caps the kernel: the narrower kernels give the same results bit for bit
/// (the JSON of a simulation is the same text), the kernel is named, and a bad value is bad
/// input naming the variable and what is allowed.
#[test]
fn qzs_max_isa_changes_the_kernel_not_the_results() {
    let with = |isa: Option<&str>, args: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_qzs"));
        c.args(args);
        if let Some(v) = isa {
            c.env("QZS_MAX_ISA", v);
        }
        c.output().expect("qzs runs")
    };
    let sim = ["simulate", "--json", "--set", "pedestrian.fp_hz=2.3"];
    let best = with(None, &sim);
    assert!(best.status.success());
    for isa in ["avx2", "baseline"] {
        let o = with(Some(isa), &sim);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(
            o.stdout, best.stdout,
            "QZS_MAX_ISA={isa} changed the results"
        );
    }
    let o = with(
        Some("baseline"),
        &[
            "bench",
            "--json",
            "--repeat",
            "1",
            "--no-grid",
            "--skip-reference",
        ],
    );
    assert!(o.status.success());
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["isa"], "baseline");
    let o = with(Some("avx3"), &["modes"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("QZS_MAX_ISA") && err.contains("avx3") && err.contains("avx2"),
        "{err}"
    );
}
