//! Command-line behaviour of `qzs modes` and `qzs simulate`, and of bad job input
//! (exit code 2, the key named, nothing written).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn qzs(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qzs"))
        .args(args)
        .output()
        .expect("qzs runs")
}

fn json(args: &[&str]) -> Value {
    let out = qzs(args);
    assert!(
        out.status.success(),
        "qzs {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

fn jobs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../jobs")
}

/// Runs `qzs simulate ARGS --json --out FILE` and checks: exit 2, `key` in the message, no FILE.
fn assert_bad_input(args: &[&str], key: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("th.parquet");
    let out_s = out_path.to_str().unwrap();
    for cmd in ["simulate", "modes"] {
        let mut all = vec![cmd];
        all.extend_from_slice(args);
        all.push("--json");
        if cmd == "simulate" {
            all.extend_from_slice(&["--out", out_s]);
        }
        let out = qzs(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "qzs {all:?}: {stderr}");
        assert!(
            stderr.contains(key),
            "qzs {all:?}: message does not name {key}: {stderr}"
        );
        assert!(
            out.stdout.is_empty(),
            "qzs {all:?} printed results on bad input"
        );
        assert!(!out_path.exists(), "qzs {all:?} wrote --out on bad input");
    }
}

#[test]
fn negative_stiffness_is_bad_input() {
    assert_bad_input(
        &[
            "--set",
            "support.kind=\"linear\"",
            "--set",
            "support.k_v_n_per_m=-5",
        ],
        "support.k_v_n_per_m = -5",
    );
}

#[test]
fn a_typo_in_optimize_is_bad_input_for_every_command() {
    // `[optimize]` is part of the job and its hash: a sweep or simulate must not accept
    // a misspelt key there and record it silently.
    assert_bad_input(&["--set", "optimize.populaton=30"], "populaton");
}

#[test]
fn theta0_outside_0_90_is_bad_input() {
    assert_bad_input(
        &["--set", "support.theta0_deg=95"],
        "support.theta0_deg = 95",
    );
    assert_bad_input(&["--set", "support.theta0_deg=0"], "support.theta0_deg = 0");
}

#[test]
fn bar_length_zero_is_bad_input() {
    assert_bad_input(
        &["--set", "support.bar_length_m=0"],
        "support.bar_length_m = 0",
    );
}

#[test]
fn fp_zero_is_bad_input() {
    assert_bad_input(&["--set", "pedestrian.fp_hz=0"], "pedestrian.fp_hz = 0");
}

#[test]
fn nan_is_bad_input() {
    assert_bad_input(&["--set", "bridge.length_m=nan"], "bridge.length_m = nan");
}

#[test]
fn unknown_key_is_bad_input_with_a_suggestion() {
    assert_bad_input(
        &["--set", "bridge.lenght_m=50"],
        "did you mean bridge.length_m?",
    );
}

#[test]
fn unknown_support_kind_is_bad_input_naming_the_allowed_ones() {
    assert_bad_input(
        &["--set", "support.kind=\"magic\""],
        "\"rigid\", \"linear\", \"qzs\"",
    );
}

#[test]
fn both_alternatives_are_bad_input() {
    assert_bad_input(
        &[
            "--set",
            "support.beta_s=0.9",
            "--set",
            "support.k_h_n_per_m=4e5",
        ],
        "support.k_h_n_per_m",
    );
}

#[test]
fn wrong_type_in_a_job_file_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("bad.toml");
    std::fs::write(&job, "[bridge]\nlength_m = \"long\"\n").unwrap();
    assert_bad_input(&[job.to_str().unwrap()], "bridge.length_m = \"long\"");
    std::fs::write(
        &job,
        "[pedestrian]\nstep_length_m = 0.7\nspeed_m_per_s = 1.2\n",
    )
    .unwrap();
    assert_bad_input(&[job.to_str().unwrap()], "pedestrian.speed_m_per_s");
    std::fs::write(&job, "[grid]\n\"support.theta0_deg\" = [30, 95]\n").unwrap();
    assert_bad_input(&[job.to_str().unwrap()], "support.theta0_deg");
}

#[test]
fn missing_job_file_is_bad_input() {
    assert_bad_input(&["/nonexistent/qzs-job.toml"], "/nonexistent/qzs-job.toml");
}

#[test]
fn bad_sample_dt_is_bad_input() {
    let out = qzs(&["simulate", "--sample-dt", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--sample-dt"));
}

const STATIC_FIELDS: [&str; 19] = [
    "frequencies_hz",
    "k_lin_left_n_per_m",
    "k_lin_right_n_per_m",
    "z_s_left_m",
    "z_s_right_m",
    "beta_s",
    "k_v_n_per_m",
    "k_h_n_per_m",
    "status",
    "equilibrium_found",
    "stable",
    "negative_stiffness_in_stroke",
    "admissible",
    "equilibrium_found_left",
    "stable_right",
    "negative_stiffness_in_stroke_left",
    "admissible_right",
    "kind_left",
    "job_hash",
];

#[test]
fn modes_json_shape_and_reference_values() {
    let j = json(&["modes", "--json"]);
    for k in STATIC_FIELDS {
        assert!(j.get(k).is_some(), "modes --json lacks {k}: {j}");
    }
    assert_eq!(j["frequencies_hz"].as_array().unwrap().len(), 4);
    assert_eq!(j["status"], "ok");
    // Analytic design at 42.5°: k_v* = 363.02 kN/m, k_h = k_h,QZSS = 460.58 kN/m (docs/model.md §2).
    assert!(
        (j["k_v_n_per_m"].as_f64().unwrap() - 363_015.9).abs() < 1.0,
        "{j}"
    );
    assert!(
        (j["k_h_n_per_m"].as_f64().unwrap() - 460_581.9).abs() < 1.0,
        "{j}"
    );
    let j = json(&["modes", "--set", "solver.modes=6", "--json"]);
    assert_eq!(j["frequencies_hz"].as_array().unwrap().len(), 6);
    // Rigid: f1 = 2.006688 Hz; k_lin is infinite, written as null; beta_s not applicable: null.
    let j = json(&["modes", "--set", "support.kind=\"rigid\"", "--json"]);
    let f1 = j["frequencies_hz"][0].as_f64().unwrap();
    assert!((f1 - 2.006688).abs() < 2e-5, "{f1}");
    assert!(j["k_lin_left_n_per_m"].is_null(), "{j}");
    assert!(j["beta_s"].is_null(), "{j}");
}

#[test]
fn modes_text_has_units() {
    let out = qzs(&["modes"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for unit in ["kN/m", "mm", "Hz"] {
        assert!(text.contains(unit), "modes table lacks {unit}: {text}");
    }
}

#[test]
fn simulate_json_has_every_response() {
    let j = json(&["simulate", "--json"]);
    for k in STATIC_FIELDS.iter().copied().chain([
        "max_defl_m",
        "t_at_max_s",
        "max_flex_m",
        "max_acc_m_s2",
        "rms_defl_m",
        "rms_acc_m_s2",
        "max_stroke_left_m",
        "max_stroke_right_m",
        "max_support_force_left_n",
        "max_support_force_right_n",
        "error",
        "speed_m_per_s",
        "comfort_class",
        "design_status",
    ]) {
        assert!(j.get(k).is_some(), "simulate --json lacks {k}: {j}");
    }
    assert_eq!(j["status"], "ok", "{j}");
    assert!(j["error"].is_null());
    assert_eq!(j["speed_m_per_s"].as_f64(), Some(1.5));
    assert!(j["max_defl_m"].as_f64().unwrap() > 0.0);
    let acc = j["max_acc_m_s2"].as_f64().unwrap();
    let class = if acc <= 0.5 {
        "CL1"
    } else if acc <= 1.0 {
        "CL2"
    } else if acc <= 2.5 {
        "CL3"
    } else {
        "CL4"
    };
    assert_eq!(j["comfort_class"], class);
}

#[test]
fn set_alternatives_replace_the_defaults() {
    let j = json(&[
        "simulate",
        "--set",
        "pedestrian.speed_m_per_s=1.2",
        "--json",
    ]);
    assert_eq!(j["speed_m_per_s"].as_f64(), Some(1.2));
    // k_h = 0.9·k_h,QZSS at θ0 = 42.5° (460 581.9 N/m).
    let j = json(&["modes", "--set", "support.k_h_n_per_m=414523.72", "--json"]);
    let beta = j["beta_s"].as_f64().unwrap();
    assert!((beta - 0.9).abs() < 1e-6, "beta_s {beta}");
    // A later layer replaces the file's alternative.
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.toml");
    std::fs::write(&job, "[support]\nbeta_s = 0.8\n").unwrap();
    let j = json(&[
        "modes",
        job.to_str().unwrap(),
        "--set",
        "support.k_h_n_per_m=414523.72",
        "--json",
    ]);
    assert!((j["beta_s"].as_f64().unwrap() - 0.9).abs() < 1e-6);
}

#[test]
fn simulate_text_summary_has_units() {
    let out = qzs(&["simulate"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for unit in [" mm", " m)", " m/s²", " kN", " Hz", " s"] {
        assert!(text.contains(unit), "summary lacks {unit:?}: {text}");
    }
}

#[test]
fn simulate_out_writes_a_parquet_history() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("th.parquet");
    let out = qzs(&[
        "simulate",
        "--out",
        p.to_str().unwrap(),
        "--sample-dt",
        "0.01",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&p).unwrap();
    assert_eq!(&bytes[..4], b"PAR1");
    assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    let text = String::from_utf8_lossy(&bytes);
    for col in [
        "t_s",
        "w_mid_m",
        "acc_mid_m_s2",
        "u_left_m",
        "u_right_m",
        "x_p_m",
        "load_n",
    ] {
        assert!(text.contains(col), "history lacks column {col}");
    }
}

/// `--out` adds the history (sampled by the reference integrator) but does not change the
/// printed responses: they stay the fast scheme's, as in a sweep's row of the same run.
#[test]
fn simulate_out_prints_the_same_responses_as_without() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("th.parquet");
    // A sub-ideal, undamped support, where the two integrators differ visibly.
    let set = [
        "--set",
        "support.beta_s=0.85",
        "--set",
        "support.lambda_n_s_per_m=0.0",
        "--set",
        "pedestrian.fp_hz=1.86",
    ];
    let mut plain = vec!["simulate", "--json"];
    plain.extend(set);
    let mut with_out = plain.clone();
    with_out.extend(["--out", p.to_str().unwrap()]);
    let (a, b) = (json(&plain), json(&with_out));
    assert!(p.exists(), "no history written");
    let names = qzs_solver::Responses::NAMES
        .iter()
        .copied()
        .chain(["status", "speed_m_per_s"]);
    for name in names {
        assert!(
            a[name].is_number() || a[name].is_string(),
            "{name}: {}",
            a[name]
        );
        assert_eq!(a[name], b[name], "{name} changed with --out");
    }
}

#[test]
fn shipped_jobs_parse_and_default_toml_is_the_default_job() {
    let default = json(&["modes", "--json"]);
    let file = json(&[
        "modes",
        jobs_dir().join("default.toml").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        default["job_hash"], file["job_hash"],
        "jobs/default.toml differs from the built-in default"
    );
    let small = json(&[
        "modes",
        jobs_dir().join("small-sweep.toml").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(small["status"], "ok");
}

/// `qzs crowd ARGS --json`: exit 2 and `key` named in the message, nothing printed.
fn assert_bad_crowd(args: &[&str], key: &str) {
    let mut all = vec!["crowd"];
    all.extend_from_slice(args);
    all.push("--json");
    let out = qzs(&all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "qzs {all:?}: {stderr}");
    assert!(
        stderr.contains(key),
        "qzs {all:?}: message does not name {key}: {stderr}"
    );
    assert!(out.stdout.is_empty(), "qzs {all:?} printed results");
}

#[test]
fn crowd_bad_input_is_exit_2_naming_the_key() {
    assert_bad_crowd(
        &[
            "--set",
            "crowd.traffic_class=\"TC2\"",
            "--set",
            "crowd.density_p_per_m2=0.3",
        ],
        "crowd.density_p_per_m2",
    );
    assert_bad_crowd(&["--set", "crowd.traffic_class=\"TC6\""], "traffic_class");
    assert_bad_crowd(
        &["--set", "crowd.density_p_per_m2=-0.5"],
        "crowd.density_p_per_m2",
    );
    assert_bad_crowd(&["--set", "bridge.width_m=0"], "bridge.width_m");
    assert_bad_crowd(&["--set", "bridge.width_m=-2.5"], "bridge.width_m");
    assert_bad_crowd(&["--set", "crowd.duration_s=0"], "crowd.duration_s");
    assert_bad_crowd(&["--set", "crowd.duration_s=-1"], "crowd.duration_s");
    // Both in one job file.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("job.toml");
    std::fs::write(
        &p,
        "[crowd]\ntraffic_class = \"TC3\"\ndensity_p_per_m2 = 0.5\n",
    )
    .unwrap();
    assert_bad_crowd(&[p.to_str().unwrap()], "crowd.traffic_class");
    // A bad class as a grid axis stops a sweep before anything is written.
    std::fs::write(
        &p,
        "[grid]\n\"crowd.traffic_class\" = [\"TC2\", \"TC9\"]\n\"pedestrian.fp_hz\" = [2.0]\n",
    )
    .unwrap();
    let out_dir = dir.path().join("o");
    let out = qzs(&[
        "sweep",
        p.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("crowd.traffic_class"));
    assert!(!out_dir.join("designs.parquet").exists());
}

#[test]
fn crowd_json_has_the_fields_of_issue_22() {
    let j = json(&[
        "crowd",
        "--set",
        "support.kind=\"rigid\"",
        "--set",
        "crowd.traffic_class=\"TC2\"",
        "--json",
    ]);
    for k in [
        "traffic_class",
        "density_p_per_m2",
        "n_pedestrians",
        "n_equivalent_per_m2",
        "crowd_design_status",
        "k_lin_left_n_per_m",
        "z_s_left_m",
        "modes",
        "crowd_max_acc_m_s2",
        "crowd_mode",
        "crowd_f_hz",
        "crowd_at_x_m",
        "comfort_class",
    ] {
        assert!(j.get(k).is_some(), "missing {k}: {j}");
    }
    assert_eq!(j["traffic_class"], "TC2");
    // Rigid supports: the check value of docs/model.md §4b, (2/(m′L))·(P·n′·B·ψ·2L/π)/(2ξ)
    // = 5.6896 m/s² (m′ = 535 kg/m loaded, n′ = 0.027322, ψ = 1 at f1 = 1.94 Hz,
    // ξ = 0.004; the 200 s build-up leaves 6e-5 of it), CL4.
    let a = j["crowd_max_acc_m_s2"].as_f64().expect("a peak");
    assert!((a / 5.6896 - 1.0).abs() < 1e-3, "{a}");
    assert_eq!(j["comfort_class"], "CL4");
    assert_eq!(j["crowd_mode"], 1);
    assert_eq!(j["crowd_design_status"], "ok");
    assert_eq!(j["crowd_at_x_m"], 25.0);
    let m = &j["modes"][0];
    for k in ["mode", "f_hz", "psi", "loaded", "max_acc_m_s2", "at_x_m"] {
        assert!(m.get(k).is_some(), "modes[0] lacks {k}: {m}");
    }
    assert_eq!(m["mode"], 1);
    // The default design under TC3: its loaded statics, honestly.
    let j = json(&["crowd", "--set", "crowd.traffic_class=TC3", "--json"]);
    // (the solver's test pins z_s 0.5468 m and k_lin 340.1 kN/m, from the force law
    // solved independently: the supports carry the crowd, stiffer).
    assert_eq!(j["crowd_design_status"], "stiffened", "{j}");
    assert!(
        j["crowd_max_acc_m_s2"].as_f64().is_some_and(|a| a > 0.0),
        "{j}"
    );
    assert!(j["comfort_class"].is_string(), "{j}");
    // The table has units.
    let out = qzs(&["crowd"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for unit in ["m/s²", "kN/m", "mm", "Hz", "comfort class"] {
        assert!(text.contains(unit), "no {unit} in:\n{text}");
    }
    let help = qzs(&["crowd", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("Example"));
}

/// A folder without a sweep's manifest that holds tables that are not a sweep's (or an
/// optimizer's state) is bad input for a sweep, and left as it was; a folder with other
/// files is used as new, its files left alone (a sweep's folder that lost its manifest is
/// `cli_sweep`'s `a_chunk_of_another_job_is_never_taken_for_this_ones`).
#[test]
fn a_folder_that_no_sweep_wrote_but_holds_tables_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let job = jobs_dir().join("small-sweep.toml");
    let sweep = |out: &std::path::Path| {
        let out = out.to_str().unwrap();
        qzs(&[
            "sweep",
            job.to_str().unwrap(),
            "--out",
            out,
            "--progress",
            "quiet",
        ])
    };
    for (name, kind) in [
        ("runs.parquet", "not a sweep's"),
        ("designs.parquet", "not a sweep's"),
        ("reduce.json", "not a sweep's"),
        ("state.json", "an optimize folder"),
    ] {
        let out = dir.path().join(name.replace('.', "-"));
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join(name), b"mine").unwrap();
        let o = sweep(&out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains("--out") && err.contains(name) && err.contains(kind),
            "{err}"
        );
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, [name], "{name}: nothing is added");
        assert_eq!(std::fs::read(out.join(name)).unwrap(), b"mine");
    }
    // The other way round: a search into a sweep's folder.
    let swept = dir.path().join("swept");
    let o = sweep(&swept);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before: Vec<_> = std::fs::read_dir(&swept)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let search = jobs_dir().join("study-search.toml");
    let o = qzs(&[
        "optimize",
        search.to_str().unwrap(),
        "--out",
        swept.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--out") && err.contains("sweep folder"),
        "{err}"
    );
    let after: Vec<_> = std::fs::read_dir(&swept)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after, "nothing is added to the sweep's folder");
    let out = dir.path().join("notes");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    let o = sweep(&out);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(std::fs::read(out.join("notes.txt")).unwrap(), b"mine");
    assert!(out.join("runs.parquet").exists());
}

/// An output folder that is a file is bad input naming `--out`, for the sweep and the
/// optimizer alike, and the file is left as it was.
#[test]
fn an_out_folder_that_is_a_file_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("afile");
    std::fs::write(&file, b"mine").unwrap();
    let f = file.to_str().unwrap();
    let search = jobs_dir().join("study-search.toml");
    for args in [
        vec!["sweep", "--out", f, "--progress", "quiet"],
        vec!["optimize", search.to_str().unwrap(), "--out", f],
    ] {
        let o = qzs(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("--out") && err.contains("is a file"),
            "{args:?}: {err}"
        );
        assert_eq!(std::fs::read(&file).unwrap(), b"mine");
    }
}

/// A reader that goes away (`qzs modes | head -1`) stops qzs quietly: no panic message,
/// exit 141 as for SIGPIPE (or 0 when it had written everything first).
#[test]
fn a_closed_pipe_stops_quietly() {
    use std::process::Stdio;
    for _ in 0..5 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_qzs"))
            .args(["modes"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            matches!(o.status.code(), Some(141) | Some(0)),
            "exit {:?}: {err}",
            o.status.code()
        );
        assert!(!err.contains("panicked") && !err.contains("a bug"), "{err}");
    }
}

/// `simulate --out` writes Parquet only: another extension is bad input, not a Parquet
/// file under a misleading name.
#[test]
fn a_history_file_that_is_not_parquet_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["th.csv", "th"] {
        let path = dir.path().join(name);
        let o = qzs(&["simulate", "--out", path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains("--out") && err.contains(".parquet"), "{err}");
        assert!(!path.exists(), "{name} was written");
    }
}
