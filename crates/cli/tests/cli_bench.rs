//! `qzs bench`: its JSON report, its accuracy figure against the reference, and bad
//! input. (Its speed is a figure it prints, not something a test can assert.)

use serde_json::Value;
use std::process::{Command, Output};

fn qzs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
        .args(args)
        .output()
        .expect("qzs runs")
}

fn bench_json(extra: &[&str]) -> Value {
    let mut args = vec!["bench", "--json", "--repeat", "1"];
    args.extend_from_slice(extra);
    let out = qzs(&args);
    assert!(
        out.status.success(),
        "qzs {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn num(j: &Value, key: &str) -> f64 {
    j[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {j}"))
}

#[test]
fn the_report_names_the_design_its_steps_and_its_error_against_the_reference() {
    let j = bench_json(&[]);
    assert_eq!(j["support"], "qzs");
    assert_eq!(j["load_model"], "mass");
    assert_eq!(num(&j, "runs"), 51.0);
    assert_eq!(num(&j, "rtol"), 1e-7);
    assert_eq!(num(&j, "steps_per_period"), 16.0);
    assert!(num(&j, "runs_per_s_per_core") > 0.0);
    assert!(num(&j, "us_per_run") > 0.0);
    assert!(
        (num(&j, "runs_per_s_per_core") * num(&j, "us_per_run") - 1e6).abs() < 1.0,
        "runs/s and µs per run disagree: {j}"
    );
    // README's table: 8.5e-9 at the default tolerance.
    let err = num(&j, "peak_rel_err");
    assert!(err > 0.0 && err < 3e-8, "peak_rel_err {err}");
    let at = num(&j, "peak_rel_err_at_fp_hz");
    assert!((1.5..=3.0).contains(&at), "worst f_p {at}");
    // The default design sinks ~56 mm under the walker on its zero-stiffness supports.
    let w = num(&j, "worst_case_max_defl_m");
    assert!((0.05..0.06).contains(&w), "worst-case max_defl_m {w}");
}

#[test]
fn the_coarse_tolerance_takes_six_steps_and_holds_1e_6() {
    let j = bench_json(&["--set", "solver.rtol=5e-6"]);
    assert_eq!(num(&j, "steps_per_period"), 6.0);
    // README's table: 7.0e-7.
    let err = num(&j, "peak_rel_err");
    assert!(err > 1e-7 && err <= 1e-6, "peak_rel_err {err}");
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
}
