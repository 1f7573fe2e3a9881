//! Multi-objective search (`[optimize] objectives`, NSGA-II) and the Pareto flags of a sweep
//! (`[reduce] pareto`): the outputs checked by brute force, reproducibility for 1 and 2
//! threads and after kill -9, bad input naming the key.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{ok, qzs, run, write_job};

fn dominates(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| x <= y) && a.iter().zip(b).any(|(x, y)| x < y)
}

fn column(f: &qzs_table::Frame, name: &str) -> Vec<f64> {
    f.f64(name).unwrap_or_else(|| panic!("column {name}"))
}

fn points(f: &qzs_table::Frame, objectives: &[&str]) -> Vec<Vec<f64>> {
    let cols: Vec<Vec<f64>> = objectives.iter().map(|o| column(f, o)).collect();
    (0..f.rows())
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect()
}

const BRIDGE_MO: &str = r#"[pedestrian]
load_model = "force"
[optimize]
objectives = ["worst_max_defl_m", "worst_max_acc_m_s2"]
population = 8
generations = 4
seed = 3
fp_hz = { from = 1.8, to = 2.2, count = 2 }
[optimize.variables]
"support.theta0_deg" = [20.0, 55.0]
"support.beta_s" = [0.6, 1.0]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
[optimize.constraints]
beta_s = [0.7, 1.0]
"#;

#[test]
fn a_two_objective_bridge_search_returns_a_front_no_feasible_evaluation_dominates() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", BRIDGE_MO);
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
        "pareto.parquet",
        "history.parquet",
        "pareto.json",
        "state.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let objs = ["worst_max_defl_m", "worst_max_acc_m_s2"];
    let e = qzs_table::read_frame(&out.join("evaluations.parquet")).unwrap();
    assert_eq!(e.rows(), 8 * 4);
    for c in [
        "theta0_deg",
        "beta_s",
        "lambda_n_s_per_m",
        "rank",
        "pareto",
        "violation",
        "status",
    ] {
        assert!(e.has(c), "evaluations.parquet has {c}");
    }
    let p = qzs_table::read_frame(&out.join("pareto.parquet")).unwrap();
    assert!(p.rows() >= 1, "a feasible design was found");
    for c in [
        "worst_max_stroke_m",
        "worst_max_flex_m",
        "worst_rms_acc_m_s2",
        "k_h_n_per_m",
    ] {
        assert!(
            p.has(c),
            "pareto.parquet has every design-level response: {c}"
        );
    }
    let feasible: Vec<bool> = e
        .bool("feasible")
        .unwrap()
        .iter()
        .map(|b| *b == Some(true))
        .collect();
    let ep = points(&e, &objs);
    let pp = points(&p, &objs);
    // The β_s window and unstable designs are constraint violations, never in the front.
    let beta = column(&p, "beta_s");
    assert!(beta.iter().all(|b| (0.7..=1.0).contains(b)), "{beta:?}");
    for (k, row) in pp.iter().enumerate() {
        for (i, ev) in ep.iter().enumerate() {
            assert!(
                !(feasible[i] && ev.iter().all(|v| v.is_finite()) && dominates(ev, row)),
                "pareto row {k} {row:?} dominated by evaluation {i} {ev:?}"
            );
        }
    }
    // `pareto` flags in evaluations.parquet are exactly the non-dominated feasible evaluations.
    let flags = e.bool("pareto").unwrap();
    for i in 0..e.rows() {
        let want = feasible[i] && !(0..e.rows()).any(|j| feasible[j] && dominates(&ep[j], &ep[i]));
        assert_eq!(flags[i], Some(want), "evaluation {i}");
    }
    assert_eq!(flags.iter().filter(|f| **f == Some(true)).count(), p.rows());
    let h = qzs_table::read_frame(&out.join("history.parquet")).unwrap();
    assert_eq!(h.rows(), 4);
    assert!(h
        .meta("reference_point")
        .is_some_and(|r| r.starts_with('[')));
    // Again in the finished folder: the same files.
    let before = std::fs::read(out.join("pareto.parquet")).unwrap();
    ok(&run(&["optimize", &job, "--out", out.to_str().unwrap()]));
    assert_eq!(before, std::fs::read(out.join("pareto.parquet")).unwrap());
}

const ZDT_JOB: &str = "[optimize]\nobjectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\npopulation = 20\ngenerations = 40\nseed = 5\n";

fn zdt(job: &str, out: &Path, threads: &str, delay: &str) -> Command {
    let mut c = qzs();
    c.args([
        "optimize",
        job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        threads,
    ]);
    c.args([
        "--test-problem",
        "zdt1",
        "--test-dim",
        "30",
        "--test-delay-ms",
        delay,
    ]);
    c
}

fn generations_done(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("state.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["generations_done"].as_u64())
        .unwrap_or(0) as usize
}

#[test]
fn nsga2_is_identical_for_one_and_two_threads_and_after_kill_9() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", ZDT_JOB);
    let (a, b) = (t.path().join("a"), t.path().join("b"));
    ok(&zdt(&job, &a, "1", "0").output().unwrap());
    ok(&zdt(&job, &b, "2", "0").output().unwrap());
    let cut = t.path().join("cut");
    let mut child = zdt(&job, &cut, "2", "3")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while generations_done(&cut) < 8 {
        assert!(start.elapsed() < Duration::from_secs(120), "no progress");
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = generations_done(&cut);
    assert!(done < 40, "killed mid-run, at generation {done}");
    assert!(!cut.join("pareto.parquet").exists());
    ok(&zdt(&job, &cut, "1", "0").output().unwrap());
    for f in [
        "evaluations.parquet",
        "pareto.parquet",
        "history.parquet",
        "pareto.json",
        "state.json",
    ] {
        let x = std::fs::read(a.join(f)).unwrap();
        assert_eq!(x, std::fs::read(b.join(f)).unwrap(), "{f}: 1 vs 2 threads");
        assert_eq!(
            x,
            std::fs::read(cut.join(f)).unwrap(),
            "{f}: after kill -9 and resume"
        );
    }
}

#[test]
fn bad_objectives_are_bad_input_naming_the_key() {
    let t = tempfile::tempdir().unwrap();
    for (text, key, says) in [
        ("[optimize]\nobjectives = [\"loudness\", \"worst_max_defl_m\"]\n", "optimize.objectives", "unknown objective"),
        ("[optimize]\nobjectives = []\n", "optimize.objectives", "1 to 4"),
        ("[optimize]\nobjectives = [\"worst_max_defl_m\", \"worst_max_defl_m\"]\n", "optimize.objectives", "twice"),
        (
            "[optimize]\nobjectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\", \"worst_max_stroke_m\", \"worst_rms_acc_m_s2\", \"worst_max_flex_m\"]\n",
            "optimize.objectives",
            "1 to 4",
        ),
        ("[reduce]\npareto = [\"speed\"]\n", "reduce.pareto", "unknown objective"),
        // The crowd check's peak needs the crowd check.
        (
            "[reduce]\npareto = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]\n",
            "reduce.pareto",
            "add a [crowd] section",
        ),
        (
            "[optimize]\nobjectives = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]\n",
            "optimize.objectives",
            "add a [crowd] section",
        ),
        (
            "[optimize]\nobjective = \"crowd_max_acc_m_s2\"\n",
            "optimize.objective",
            "add a [crowd] section",
        ),
        (
            "[optimize.constraints]\ncrowd_max_acc_m_s2 = [0.0, 1.0]\n",
            "optimize.constraints.crowd_max_acc_m_s2",
            "add a [crowd] section",
        ),
        // One crowd per front: a crowd axis would rank load cases against each other.
        (
            "[crowd]\n[grid]\n\"crowd.traffic_class\" = [\"TC1\", \"TC2\"]\n[reduce]\npareto = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]\n",
            "reduce.pareto",
            "rank load cases",
        ),
        // The crowd is the load case, not a design variable.
        (
            "[crowd]\n[optimize]\nobjectives = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]\n[optimize.variables]\n\"crowd.density_p_per_m2\" = [0.1, 0.5]\n",
            "optimize.variables.\"crowd.density_p_per_m2\"",
            "load case",
        ),
    ] {
        let job = write_job(t.path(), "bad.toml", text);
        let out = t.path().join("bad");
        let cmd = if text.contains("[reduce]") { "sweep" } else { "optimize" };
        let o = run(&[cmd, &job, "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(key) && err.contains(says), "{text}: {err}");
        assert!(!out.join("state.json").exists() && !out.join("manifest.json").exists());
    }
}

const SWEEP: &str = r#"[pedestrian]
load_model = "force"
[solver]
modes = 2
[grid]
"support.theta0_deg" = [25.0, 35.0, 45.0, 55.0]
"support.beta_s" = [0.6, 0.75, 0.9, 1.0]
"support.lambda_n_s_per_m" = [0.0, 40000.0]
"pedestrian.fp_hz" = { from = 1.6, to = 2.4, count = 3 }
"#;

#[test]
fn a_sweep_with_reduce_pareto_flags_exactly_the_non_dominated_designs() {
    let t = tempfile::tempdir().unwrap();
    let objs = [
        "worst_max_defl_m",
        "worst_max_acc_m_s2",
        "worst_max_stroke_m",
    ];
    let job = write_job(
        t.path(),
        "job.toml",
        &format!("{SWEEP}[reduce]\npareto = {objs:?}\n"),
    );
    let out = t.path().join("o");
    ok(&run(&[
        "sweep",
        &job,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]));
    let check = || {
        let d = qzs_table::read_frame(&out.join("designs.parquet")).unwrap();
        assert_eq!(d.rows(), 32);
        assert_eq!(
            d.meta("schema_version"),
            Some(qzs_table::SCHEMA_VERSION.to_string().as_str())
        );
        assert!(d.meta("pareto_objectives").is_some());
        let defl = column(&d, "worst_max_defl_m");
        let acc = column(&d, "worst_max_acc_m_s2");
        let sl = column(&d, "worst_max_stroke_left_m");
        let sr = column(&d, "worst_max_stroke_right_m");
        let st = d.text("design_status").unwrap();
        let adm = d.bool("admissible").unwrap();
        let all_ok = d.bool("all_ok").unwrap();
        let pts: Vec<[f64; 3]> = (0..d.rows())
            .map(|i| [defl[i], acc[i], sl[i].max(sr[i])])
            .collect();
        let feasible: Vec<bool> = (0..d.rows())
            .map(|i| {
                st[i].as_deref() == Some("ok")
                    && adm[i] == Some(true)
                    && all_ok[i] == Some(true)
                    && pts[i].iter().all(|v| v.is_finite())
            })
            .collect();
        assert!(
            feasible.iter().any(|f| *f) && !feasible.iter().all(|f| *f),
            "a mixed grid"
        );
        let flags = d.bool("pareto").unwrap();
        for i in 0..d.rows() {
            let want =
                feasible[i] && !(0..d.rows()).any(|j| feasible[j] && dominates(&pts[j], &pts[i]));
            assert_eq!(flags[i], Some(want), "design {i}: {:?}", pts[i]);
        }
        std::fs::read(out.join("designs.parquet")).unwrap()
    };
    let first = check();
    // `qzs reduce` again gives the same table.
    ok(&run(&["reduce", out.to_str().unwrap()]));
    assert_eq!(first, check());
    // A job without [reduce]: no pareto column.
    let plain = write_job(t.path(), "plain.toml", SWEEP);
    let out2 = t.path().join("plain");
    ok(&run(&["sweep", &plain, "--out", out2.to_str().unwrap()]));
    let d = qzs_table::read_frame(&out2.join("designs.parquet")).unwrap();
    assert!(!d.has("pareto"));
}

#[test]
fn a_single_objective_search_refuses_a_folder_of_nsga2() {
    let t = tempfile::tempdir().unwrap();
    let front = write_job(
        t.path(),
        "front.toml",
        "[optimize]\nobjectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\npopulation = 8\ngenerations = 2\n",
    );
    let out = t.path().join("out");
    ok(&zdt(&front, &out, "1", "0").output().unwrap());
    let state = std::fs::read(out.join("state.json")).unwrap();
    let single = write_job(
        t.path(),
        "single.toml",
        "[optimize]\npopulation = 8\ngenerations = 2\n",
    );
    let o = qzs()
        .args(["optimize", &single, "--out", out.to_str().unwrap()])
        .args(["--test-problem", "sphere", "--test-dim", "3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("search algorithm"), "{err}");
    assert_eq!(std::fs::read(out.join("state.json")).unwrap(), state);
}

/// The crowd check's peak as an objective of a sweep's Pareto flags: a design is on the
/// front only if its crowd check ran to the end, and the flags are exactly the
/// non-dominated designs of (deflection, crowd acceleration), checked by brute force.
#[test]
fn a_sweep_flags_the_front_of_deflection_and_crowd_acceleration() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(
        t.path(),
        "job.toml",
        // A stroke limit the walker stays inside on some designs where the crowd's
        // weight goes beyond it: their crowd check stops, and they must not be ranked.
        &format!(
            "{SWEEP}[support]\nstroke_limit_m = {CROWD_STROKE_LIMIT_M:?}\n[crowd]\ntraffic_class = \"TC2\"\n[reduce]\npareto = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]\n"
        ),
    );
    let out = t.path().join("o");
    ok(&run(&["sweep", &job, "--out", out.to_str().unwrap()]));
    let d = qzs_table::read_frame(&out.join("designs.parquet")).unwrap();
    let defl = column(&d, "worst_max_defl_m");
    let crowd = column(&d, "crowd_max_acc_m_s2");
    let cs = d.text("crowd_design_status").unwrap();
    let st = d.text("design_status").unwrap();
    let adm = d.bool("admissible").unwrap();
    let all_ok = d.bool("all_ok").unwrap();
    let pts: Vec<[f64; 2]> = (0..d.rows()).map(|i| [defl[i], crowd[i]]).collect();
    let feasible: Vec<bool> = (0..d.rows())
        .map(|i| {
            st[i].as_deref() == Some("ok")
                && adm[i] == Some(true)
                && all_ok[i] == Some(true)
                && matches!(cs[i].as_deref(), Some("ok" | "stiffened" | "softened"))
                && pts[i].iter().all(|v| v.is_finite())
        })
        .collect();
    assert!(feasible.iter().any(|f| *f), "{cs:?}");
    let stopped_by_crowd = (0..d.rows())
        .filter(|&i| {
            st[i].as_deref() == Some("ok")
                && adm[i] == Some(true)
                && all_ok[i] == Some(true)
                && cs[i].as_deref() == Some("stroke_exceeded")
        })
        .count();
    assert!(
        stopped_by_crowd > 0,
        "a design fine for the walker whose crowd check stopped: {cs:?}"
    );
    let flags = d.bool("pareto").unwrap();
    for i in 0..d.rows() {
        let want =
            feasible[i] && !(0..d.rows()).any(|j| feasible[j] && dominates(&pts[j], &pts[i]));
        assert_eq!(
            flags[i],
            Some(want),
            "design {i}: {:?} crowd {:?}",
            pts[i],
            cs[i]
        );
    }
}

/// A stroke limit (m from the unloaded equilibrium) the walker's runs stay inside on some
/// designs of [`SWEEP`] while the TC2 crowd's weight goes beyond it.
const CROWD_STROKE_LIMIT_M: f64 = 0.1;

const BRIDGE_CROWD: &str = r#"[pedestrian]
load_model = "force"
[crowd]
traffic_class = "TC2"
[optimize]
objectives = ["worst_max_defl_m", "crowd_max_acc_m_s2"]
population = 8
generations = 3
seed = 4
fp_hz = { from = 1.8, to = 2.2, count = 2 }
[optimize.variables]
"support.theta0_deg" = [20.0, 55.0]
"support.beta_s" = [0.7, 1.0]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
"#;

/// NSGA-II on (deflection, crowd acceleration): every evaluation records the crowd check's
/// peak, and that of a feasible design is `qzs crowd`'s for the same design, bit for bit.
/// A single-objective search with a crowd window keeps every feasible design inside it.
#[test]
fn the_crowd_check_is_an_objective_and_a_constraint_of_the_search() {
    let t = tempfile::tempdir().unwrap();
    let job = write_job(t.path(), "job.toml", BRIDGE_CROWD);
    let out = t.path().join("front");
    ok(&run(&["optimize", &job, "--out", out.to_str().unwrap()]));
    let e = qzs_table::read_frame(&out.join("evaluations.parquet")).unwrap();
    assert!(e.has("crowd_max_acc_m_s2"));
    let p = qzs_table::read_frame(&out.join("pareto.parquet")).unwrap();
    assert!(p.rows() >= 1, "a feasible design was found");
    let peak = column(&p, "crowd_max_acc_m_s2");
    // 0 where no mode of the loaded deck lies in the bands of ψ (docs/model.md §4b).
    assert!(peak.iter().all(|v| v.is_finite() && *v >= 0.0), "{peak:?}");
    // The feasible evaluation with the largest crowd peak, against `qzs crowd`.
    let crowd_e = column(&e, "crowd_max_acc_m_s2");
    let feasible_e = e.bool("feasible").unwrap();
    let i = (0..e.rows())
        .filter(|&i| feasible_e[i] == Some(true))
        .max_by(|&a, &b| crowd_e[a].total_cmp(&crowd_e[b]))
        .expect("a feasible evaluation");
    assert!(crowd_e[i] > 0.0, "a loaded mode somewhere: {crowd_e:?}");
    let keys = ["theta0_deg", "beta_s", "lambda_n_s_per_m"];
    let x: Vec<f64> = keys.iter().map(|k| column(&e, k)[i]).collect();
    let mut args = vec!["crowd".to_string(), job.clone(), "--json".to_string()];
    for (k, v) in keys.iter().zip(&x) {
        args.push("--set".into());
        args.push(format!("support.{k}={v:?}"));
    }
    let o = qzs().args(&args).output().unwrap();
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["crowd_max_acc_m_s2"].as_f64().unwrap().to_bits(),
        crowd_e[i].to_bits(),
        "the search's crowd peak of {x:?} is qzs crowd's"
    );

    // One objective, the deflection, with a window on the crowd check's peak: the window's
    // upper end is the median of the positive peaks the front search saw, so that it binds.
    let mut seen: Vec<f64> = crowd_e
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    seen.sort_by(f64::total_cmp);
    let limit = seen[seen.len() / 2];
    let single = BRIDGE_CROWD
        .replace(
            "objectives = [\"worst_max_defl_m\", \"crowd_max_acc_m_s2\"]",
            "objective = \"max_defl_m\"\nlocal_method = \"none\"",
        )
        .replace(
            "[optimize.variables]",
            &format!("[optimize.constraints]\ncrowd_max_acc_m_s2 = [0.0, {limit:?}]\n[optimize.variables]"),
        );
    let job = write_job(t.path(), "single.toml", &single);
    let out = t.path().join("single");
    ok(&run(&["optimize", &job, "--out", out.to_str().unwrap()]));
    let e = qzs_table::read_frame(&out.join("evaluations.parquet")).unwrap();
    let crowd = column(&e, "crowd_max_acc_m_s2");
    let feasible = e.bool("feasible").unwrap();
    let status = e.text("status").unwrap();
    for i in 0..e.rows() {
        if feasible[i] == Some(true) {
            assert!(crowd[i] <= limit, "evaluation {i}: {} > {limit}", crowd[i]);
        }
    }
    let cut = (0..e.rows())
        .filter(|&i| crowd[i] > limit && status[i].as_deref() == Some("inadmissible"))
        .count();
    assert!(cut > 0, "the window binds on some evaluation");

    // Supports the crowd's weight drives past their stroke limit: such a design is
    // infeasible (`crowd_stroke_exceeded`) and has no crowd value, never on the front.
    let limited = BRIDGE_CROWD.replace(
        "[crowd]",
        &format!("[support]\nstroke_limit_m = {CROWD_STROKE_LIMIT_M:?}\n[crowd]"),
    );
    let job = write_job(t.path(), "limited.toml", &limited);
    let out = t.path().join("limited");
    ok(&run(&["optimize", &job, "--out", out.to_str().unwrap()]));
    let e = qzs_table::read_frame(&out.join("evaluations.parquet")).unwrap();
    let crowd = column(&e, "crowd_max_acc_m_s2");
    let feasible = e.bool("feasible").unwrap();
    let status = e.text("status").unwrap();
    let stopped: Vec<usize> = (0..e.rows())
        .filter(|&i| status[i].as_deref() == Some("crowd_stroke_exceeded"))
        .collect();
    assert!(!stopped.is_empty(), "{status:?}");
    for &i in &stopped {
        assert_eq!(feasible[i], Some(false));
        assert!(crowd[i].is_nan(), "evaluation {i}: {}", crowd[i]);
    }
    let pareto = e.bool("pareto").unwrap();
    assert!(stopped.iter().all(|&i| pareto[i] == Some(false)));
    assert!(feasible.contains(&Some(true)));
}
