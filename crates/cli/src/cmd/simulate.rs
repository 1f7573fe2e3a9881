//! `qzs simulate`: one pedestrian crossing one design at `pedestrian.fp_hz`.
//!
//! JSON output: the fields of `qzs modes --json` (the design's own status as
//! `design_status`), `speed_m_per_s`, `fp_hz`, every response of docs/model.md §6,
//! the run's `status` and `error`, and the comfort class of the peak acceleration
//! (`comfort_class`, docs/model.md §6). Non-finite
//! numbers are `null`.

use super::modes::{num, show, statics_json, statics_text, JobArgs};
use crate::exit::CliError;
use qzs_solver::acc::comfort_class;
use qzs_solver::{Design, RunResult};
use serde_json::Value;
use std::path::PathBuf;

/// Arguments of `qzs simulate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    job: JobArgs,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write the sampled time history to this Parquet file
    /// (columns t_s, w_mid_m, acc_mid_m_s2, u_left_m, u_right_m, x_p_m, load_n).
    #[arg(long, value_name = "FILE.parquet")]
    out: Option<PathBuf>,
    /// Sampling interval of the time history written by --out, s.
    #[arg(long, value_name = "S", default_value_t = 0.005)]
    sample_dt: f64,
}

/// Runs `qzs simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.sample_dt.is_finite() && args.sample_dt > 0.0) {
        return Err(CliError::bad_input(format!(
            "--sample-dt {}: allowed a finite number of seconds > 0",
            args.sample_dt
        )));
    }
    if let Some(p) = &args.out {
        if p.extension().and_then(|e| e.to_str()) != Some("parquet") {
            return Err(CliError::bad_input(format!(
                "--out {}: the time history is written as Parquet: allowed a FILE.parquet",
                p.display()
            )));
        }
    }
    let job = args.job.load()?;
    let design = Design::new(&job.model)?;
    let pedestrian = &job.model.pedestrian;
    // The responses are the fast scheme's, as in a sweep's rows, with or without --out;
    // the history is sampled by the reference integrator.
    let result = design.run(pedestrian);
    if let Some(path) = &args.out {
        let (_, history) = design.run_with_history(pedestrian, args.sample_dt);
        let b = &job.model.bridge;
        let load =
            qzs_solver::load::PedestrianLoad::new(pedestrian, b.length_m, b.gravity_m_per_s2);
        let meta = qzs_table::Metadata {
            job_text: job.canonical_text(),
            job_hash: job.hash(),
            engine_version: qzs_sweep::ENGINE_VERSION.to_string(),
            git_commit: qzs_sweep::GIT_COMMIT.to_string(),
            extra: vec![
                ("command".into(), "simulate".into()),
                ("model_defaults".into(), qzs_job::Job::model_defaults_text()),
                ("source_job_text".into(), job.source_text().to_string()),
                ("fp_hz".into(), pedestrian.fp_hz.to_string()),
                ("sample_dt_s".into(), args.sample_dt.to_string()),
                ("status".into(), result.status.name().to_string()),
                // Where the walker steps on and off (docs/model.md §4), for `qzs plot history`.
                ("transfer_s".into(), load.transfer_s.to_string()),
                ("t_cross_s".into(), load.t_cross_s.to_string()),
            ],
        };
        qzs_table::write_history(path, &history, &meta)?;
    }
    if args.json {
        let mut o = statics_json(design.statics());
        o.insert("design_status".into(), o["status"].clone());
        o.insert("job_hash".into(), Value::String(job.hash()));
        o.insert("fp_hz".into(), num(pedestrian.fp_hz));
        o.insert("speed_m_per_s".into(), num(result.speed_m_per_s));
        for (name, value) in result.responses.named() {
            o.insert(name.into(), num(value));
        }
        o.insert("status".into(), Value::String(result.status.name().into()));
        o.insert(
            "error".into(),
            result.error.clone().map_or(Value::Null, Value::String),
        );
        o.insert(
            "comfort_class".into(),
            comfort_class(result.responses.max_acc_m_s2)
                .map_or(Value::Null, |c| Value::String(c.into())),
        );
        // Error control (docs/numerics.md): the step count and the estimated error.
        let acc = result.accuracy;
        o.insert(
            "steps_per_period".into(),
            acc.map_or(Value::Null, |a| Value::from(a.steps_per_period)),
        );
        o.insert(
            "est_rel_err".into(),
            acc.map_or(Value::Null, |a| num(a.est_rel_err)),
        );
        o.insert(
            "tolerance_met".into(),
            acc.map_or(Value::Null, |a| Value::Bool(a.met)),
        );
        if let Some(p) = &args.out {
            o.insert(
                "history_file".into(),
                Value::String(p.display().to_string()),
            );
        }
        println!("{}", Value::Object(o));
    } else {
        print!("{}", summary(&design, &result, pedestrian.fp_hz));
        if let Some(p) = &args.out {
            println!("time history written to {}", p.display());
        }
    }
    Ok(())
}

fn summary(design: &Design, r: &RunResult, fp_hz: f64) -> String {
    let x = &r.responses;
    let mut s = String::new();
    s.push_str(&format!("run status: {}\n", r.status));
    if let Some(e) = &r.error {
        s.push_str(&format!("error: {e}\n"));
    }
    s.push_str(&format!(
        "pacing frequency {fp_hz} Hz, walking speed {} m/s\n",
        show(r.speed_m_per_s, 1.0, 4)
    ));
    if let Some(a) = r.accuracy {
        s.push_str(&format!(
            "error control: {} steps per pacing period, estimated relative error {:.2e} ({})\n",
            a.steps_per_period,
            a.est_rel_err,
            if a.met {
                "within solver.rtol"
            } else {
                "NOT within solver.rtol"
            }
        ));
    }
    let mm = |v: f64| format!("{} mm ({} m)", show(v, 1e3, 4), show(v, 1.0, 7));
    s.push_str(&format!(
        "max mid-span deflection          {} at t = {} s\n",
        mm(x.max_defl_m),
        show(x.t_at_max_s, 1.0, 3)
    ));
    s.push_str(&format!(
        "max bending-only deflection      {}\n",
        mm(x.max_flex_m)
    ));
    s.push_str(&format!(
        "rms mid-span deflection          {}\n",
        mm(x.rms_defl_m)
    ));
    s.push_str(&format!(
        "max mid-span acceleration        {} m/s² (comfort class {}, Sétra 2006 / HiVoSS)\n",
        show(x.max_acc_m_s2, 1.0, 4),
        comfort_class(x.max_acc_m_s2).unwrap_or("-")
    ));
    s.push_str(&format!(
        "MTVV (max 1 s running RMS)       {} m/s²\n",
        show(x.mtvv_acc_m_s2, 1.0, 4)
    ));
    s.push_str(&format!(
        "rms mid-span acceleration        {} m/s²\n",
        show(x.rms_acc_m_s2, 1.0, 4)
    ));
    s.push_str(&format!(
        "max support stroke left / right  {} / {} mm\n",
        show(x.max_stroke_left_m, 1e3, 4),
        show(x.max_stroke_right_m, 1e3, 4)
    ));
    s.push_str(&format!(
        "max support force left / right   {} / {} kN\n",
        show(x.max_support_force_left_n, 1e-3, 4),
        show(x.max_support_force_right_n, 1e-3, 4)
    ));
    s.push('\n');
    s.push_str(&statics_text(design.statics()));
    s
}
