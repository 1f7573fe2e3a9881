//! `qzs bench`: solver throughput and accuracy on one design at the 51 pacing
//! frequencies 1.5, 1.53, … 3.0 Hz, on one core, against a tight-tolerance
//! reference run (adaptive Dormand–Prince on the full equations).

use anyhow::{Context, Result};
use qzs_solver::test_models::bench_pacing_hz;
use qzs_solver::{Design, Integrator};
use std::time::Instant;

/// Arguments of `qzs bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Job file for the design (default: the built-in default job: ideal QZS, moving mass).
    job: Option<std::path::PathBuf>,
    /// Override a job key (`dotted.key=value`, TOML syntax), repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print one JSON object instead of a text report.
    #[arg(long)]
    json: bool,
    /// Repeat the 51-run sweep this many times for the timing.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Relative tolerance of the reference runs.
    #[arg(long, default_value_t = 1e-11)]
    reference_rtol: f64,
    /// Skip the reference runs (for profiling the fast path).
    #[arg(long, hide = true)]
    skip_reference: bool,
}

/// Runs `qzs bench`.
pub fn run(args: Args) -> Result<()> {
    let job = match &args.job {
        Some(p) => qzs_job::Job::from_path(p, &args.set)?,
        None => qzs_job::Job::parse("", &args.set)?,
    };
    let model = job.model.clone();
    let peds = model.pedestrians_at(&bench_pacing_hz());
    let design = Design::new(&model).context("building the design")?;
    // Warm up, then time whole sweeps on this thread only.
    let fast = design.run_many(&peds);
    let start = Instant::now();
    let mut sink = 0.0;
    for _ in 0..args.repeat.max(1) {
        let d = Design::new(&model)?; // the per-design setup is part of the cost
        for r in d.run_many(&peds) {
            sink += r.responses.max_defl_m;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    let runs = (args.repeat.max(1) * peds.len()) as f64;
    std::hint::black_box(sink);
    let t_ref = Instant::now();
    let mut worst = (0.0f64, f64::NAN);
    for (p, f) in peds.iter().zip(&fast).filter(|_| !args.skip_reference) {
        let r = design.run_with(p, Integrator::Reference, args.reference_rtol);
        let e = (f.responses.max_defl_m - r.responses.max_defl_m).abs() / r.responses.max_defl_m;
        // A NaN error (a failed run) counts as the worst.
        if e.is_nan() || e > worst.0 {
            worst = (e, p.fp_hz);
        }
    }
    let ref_secs = t_ref.elapsed().as_secs_f64();
    let out = serde_json::json!({
        "design": "job",
        "load_model": model.pedestrian.load_model.name(),
        "support": model.left.kind.name(),
        "modes": model.solver.modes,
        "rtol": model.solver.rtol,
        "steps_per_period": design.steps_per_period(),
        "runs": runs,
        "seconds": secs,
        "runs_per_s_per_core": runs / secs,
        "us_per_run": 1e6 * secs / runs,
        "peak_rel_err": worst.0,
        "peak_rel_err_at_fp_hz": worst.1,
        "reference_rtol": args.reference_rtol,
        "reference_runs_per_s": peds.len() as f64 / ref_secs,
        "worst_case_max_defl_m": fast.iter().map(|r| r.responses.max_defl_m).fold(0.0, f64::max),
    });
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
    } else {
        println!(
            "qzs bench: {} support, load model {}, {} modes, 51 pacing frequencies 1.5–3.0 Hz",
            model.left.kind.name(),
            model.pedestrian.load_model.name(),
            model.solver.modes
        );
        println!(
            "  solver       rtol {:e}: {} steps per pacing period",
            model.solver.rtol,
            design.steps_per_period()
        );
        println!(
            "  throughput   {:>10.0} runs/s per core ({:.1} µs per run, {} runs)",
            runs / secs,
            1e6 * secs / runs,
            runs
        );
        println!("  peak error   {:>10.2e} relative max_defl_m against the reference at rtol {:e} (worst at f_p = {:.2} Hz)", worst.0, args.reference_rtol, worst.1);
        println!(
            "  reference    {:>10.1} runs/s (adaptive Dormand–Prince 5(4))",
            peds.len() as f64 / ref_secs
        );
    }
    Ok(())
}
