//! `qzs bench`: solver throughput and accuracy on one design at the 51 pacing
//! frequencies 1.5, 1.53, … 3.0 Hz, on one core, against a tight-tolerance
//! reference run (adaptive Dormand–Prince on the full equations), at the job's
//! tolerance (under error control) and, as a work-precision table, at fixed step
//! counts; then the throughput of a whole sweep of a mixed QZS grid (10 × 10 × 2
//! designs over θ0, β_s and λ, each at the 51 pacing frequencies) at the job's tolerance.
//!
//! Timings: every sweep (the design's setup and its 51 runs) is timed on its own, the
//! step counts of the table in turn within each repeat, so that a burst of load from
//! elsewhere on a shared machine falls on all of them alike, and the figure reported is
//! the median sweep (with the fastest and the mean beside it), which such a burst moves
//! least.

use crate::exit::CliError;
use anyhow::{Context, Result};
use qzs_solver::crowd::{crowd_check, Crowd};
use qzs_solver::test_models::bench_pacing_hz;
use qzs_solver::{
    Design, HorizontalStiffness, Integrator, Model, Pedestrian, Responses, RunResult,
};
use std::time::Instant;

/// The step counts per pacing period of the work-precision table, finest first.
const LADDER_STEPS: [usize; 8] = [32, 24, 16, 12, 10, 8, 6, 5];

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
    /// Time the 51-run sweep this many times per step count (the median is reported).
    #[arg(long, default_value_t = 9, value_parser = super::at_least_one::<usize>)]
    repeat: usize,
    /// Relative tolerance of the reference runs.
    #[arg(long, default_value = "1e-11")]
    reference_rtol: f64,
    /// The peak error the work-precision table's `fastest_within_target` must hold.
    #[arg(long, default_value = "1e-6")]
    target_peak_rel_err: f64,
    /// Skip the reference runs, for timing or profiling the fast path alone (no accuracy
    /// figures then).
    #[arg(long)]
    skip_reference: bool,
    /// Skip the mixed-grid sweep.
    #[arg(long)]
    no_grid: bool,
}

/// One timing of the design's 51 runs at one tolerance.
#[derive(Clone)]
struct Point {
    rtol: f64,
    steps_per_period: usize,
    /// Error control's estimate (NaN at a fixed step count).
    est_rel_err: f64,
    /// Largest true error against the reference over every run and response, relative
    /// to what the tolerance allows (the deflection-type responses rtol, the
    /// accelerations 100·rtol); NaN without reference runs.
    error_ratio: f64,
    /// Runs per sweep.
    runs: usize,
    /// Each timed sweep's seconds, in the order they ran.
    sweeps: Vec<f64>,
    /// Largest relative `max_defl_m` error against the reference, and its f_p (NaN, NaN
    /// without reference runs).
    worst: (f64, f64),
    /// The relative `max_defl_m` error against the reference per pacing frequency, in the
    /// order of the bench's frequencies (empty without reference runs).
    errors: Vec<f64>,
    worst_case_max_defl_m: f64,
}

impl Point {
    /// The median sweep's seconds.
    fn median_secs(&self) -> f64 {
        let mut s = self.sweeps.clone();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        }
    }

    fn best_secs(&self) -> f64 {
        self.sweeps.iter().copied().fold(f64::INFINITY, f64::min)
    }

    fn total_secs(&self) -> f64 {
        self.sweeps.iter().sum()
    }

    /// Runs per second of the median sweep.
    fn runs_per_s(&self) -> f64 {
        self.runs as f64 / self.median_secs()
    }

    /// Runs per second of the fastest sweep.
    fn best_runs_per_s(&self) -> f64 {
        self.runs as f64 / self.best_secs()
    }

    fn us_per_run(&self) -> f64 {
        1e6 * self.median_secs() / self.runs as f64
    }

    fn json(&self) -> serde_json::Value {
        let n = self.sweeps.len() as f64;
        serde_json::json!({
            "rtol": self.rtol,
            "steps_per_period": self.steps_per_period,
            "est_rel_err": self.est_rel_err,
            "true_to_allowed_error": self.error_ratio,
            "runs_per_s_per_core": self.runs_per_s(),
            "us_per_run": self.us_per_run(),
            "best_runs_per_s_per_core": self.best_runs_per_s(),
            "mean_runs_per_s_per_core": n * self.runs as f64 / self.total_secs(),
            "sweeps": self.sweeps.len(),
            "peak_rel_err": self.worst.0,
            "peak_rel_err_at_fp_hz": self.worst.1,
            "peak_rel_err_by_fp": self.errors,
        })
    }
}

/// A tolerance to time: its model, a fixed step count (None: error control), and its
/// point (errors, and the sweeps' seconds so far).
struct Entry {
    model: Model,
    fixed: Option<usize>,
    point: Point,
}

/// The design's runs: at a fixed step count, or under error control.
fn runs(design: &Design, peds: &[Pedestrian], fixed: Option<usize>) -> Vec<RunResult> {
    match fixed {
        Some(m) => design.run_at(peds, m),
        None => design.run_many(peds),
    }
}

/// The largest relative error of a run's responses against the reference, over what
/// `rtol` allows each (accelerations 100·rtol); the time of the peak is not bounded.
fn error_ratio(f: &Responses, r: &Responses, rtol: f64) -> f64 {
    f.named()
        .iter()
        .zip(r.named().iter())
        .filter(|((n, _), _)| *n != "t_at_max_s")
        .map(|((n, x), (_, y))| {
            let allowed = if n.contains("acc") {
                100.0 * rtol
            } else {
                rtol
            };
            let e = if x == y { 0.0 } else { (x - y).abs() / y.abs() };
            e / allowed
        })
        .fold(
            0.0,
            |m: f64, e| if e.is_nan() { f64::INFINITY } else { m.max(e) },
        )
}

/// Builds the entry of `model` (its warm-up run's errors against `refs`, no timings yet).
fn entry(
    model: &Model,
    fixed: Option<usize>,
    peds: &[Pedestrian],
    refs: &[RunResult],
) -> Result<Entry> {
    let design = Design::new(model).context("building the design")?;
    let fast = runs(&design, peds, fixed);
    let accuracy = fast.iter().find_map(|r| r.accuracy);
    let rtol = model.solver.rtol;
    let ratio = if refs.is_empty() {
        f64::NAN
    } else {
        fast.iter()
            .zip(refs)
            .map(|(f, r)| error_ratio(&f.responses, &r.responses, rtol))
            .fold(0.0, f64::max)
    };
    let errors: Vec<f64> = fast
        .iter()
        .zip(refs)
        .map(|(f, r)| {
            let (x, y) = (f.responses.max_defl_m, r.responses.max_defl_m);
            (x - y).abs() / y
        })
        .collect();
    // A NaN error (a failed run) counts as the worst.
    let rank = |e: f64| if e.is_nan() { f64::INFINITY } else { e };
    let worst = errors
        .iter()
        .zip(peds)
        .map(|(&e, p)| (e, p.fp_hz))
        .max_by(|a, b| rank(a.0).total_cmp(&rank(b.0)))
        .unwrap_or((f64::NAN, f64::NAN));
    Ok(Entry {
        model: model.clone(),
        fixed,
        point: Point {
            rtol: model.solver.rtol,
            steps_per_period: accuracy.map_or(0, |a| a.steps_per_period as usize),
            est_rel_err: match fixed {
                Some(_) => f64::NAN,
                None => accuracy.map_or(f64::NAN, |a| a.est_rel_err),
            },
            error_ratio: ratio,
            runs: peds.len(),
            sweeps: Vec::new(),
            worst,
            errors,
            worst_case_max_defl_m: fast
                .iter()
                .map(|r| r.responses.max_defl_m)
                .fold(0.0, f64::max),
        },
    })
}

/// Times `repeat` sweeps of `peds` per entry (each with its per-design setup), on this
/// thread only, the entries in turn within each repeat.
fn time_sweeps(entries: &mut [Entry], peds: &[Pedestrian], repeat: usize) -> Result<()> {
    let mut sink = 0.0;
    for _ in 0..repeat {
        for e in entries.iter_mut() {
            let start = Instant::now();
            let d = Design::new(&e.model)?; // the per-design setup is part of the cost
            for r in runs(&d, peds, e.fixed) {
                sink += r.responses.max_defl_m;
            }
            e.point.sweeps.push(start.elapsed().as_secs_f64());
        }
    }
    std::hint::black_box(sink);
    Ok(())
}

/// Runs `qzs bench`.
pub fn run(args: Args) -> Result<()> {
    let r = args.reference_rtol;
    // The reference integrator takes at most 1e-9 (`Design::run_with`); below 1e-14 its
    // steps approach the rounding of the time.
    if !(1e-14..=1e-9).contains(&r) {
        return Err(CliError::bad_input(format!(
            "--reference-rtol {r:e}: allowed a number from 1e-14 to 1e-9"
        )));
    }
    let t = args.target_peak_rel_err;
    if !(t.is_finite() && t > 0.0) {
        return Err(CliError::bad_input(format!(
            "--target-peak-rel-err {t:e}: allowed a finite number > 0"
        )));
    }
    let job = match &args.job {
        Some(p) => qzs_job::Job::from_path(p, &args.set)?,
        None => qzs_job::Job::parse("", &args.set)?,
    };
    let model = job.model.clone();
    let peds = model.pedestrians_at(&bench_pacing_hz());
    let design = Design::new(&model).context("building the design")?;
    let repeat = args.repeat;
    let t_ref = Instant::now();
    let refs: Vec<RunResult> = if args.skip_reference {
        Vec::new()
    } else {
        peds.iter()
            .map(|p| design.run_with(p, Integrator::Reference, args.reference_rtol))
            .collect()
    };
    let ref_secs = t_ref.elapsed().as_secs_f64();
    // The work-precision table: the same design at fixed step counts (no error control),
    // and the job's tolerance under error control (its probes included in its time).
    let mut entries = Vec::new();
    for m in LADDER_STEPS {
        entries.push(entry(&model, Some(m), &peds, &refs)?);
    }
    entries.push(entry(&model, None, &peds, &refs)?);
    time_sweeps(&mut entries, &peds, repeat)?;
    let mut points: Vec<Point> = entries.into_iter().map(|e| e.point).collect();
    let main = points.pop().expect("the job's entry");
    let ladder = points;
    let grid = if args.no_grid {
        None
    } else {
        Some(mixed_grid(&model, &job.crowd_or_default())?)
    };
    let fastest = ladder
        .iter()
        .filter(|p| p.worst.0 <= args.target_peak_rel_err)
        .max_by(|a, b| a.runs_per_s().total_cmp(&b.runs_per_s()));
    let mut out = main.json();
    let extra = serde_json::json!({
        "isa": qzs_solver::instruction_set(),
        "cpu": cpu_model(),
        "design": "job",
        "mixed_grid": grid.as_ref().map(GridFigures::json),
        "pacing_hz": peds.iter().map(|p| p.fp_hz).collect::<Vec<_>>(),
        "load_model": model.pedestrian.load_model.name(),
        "support": model.left.kind.name(),
        "modes": model.solver.modes,
        "runs": main.runs * main.sweeps.len(),
        "seconds": main.total_secs(),
        "timing": "median of the sweeps (each the design's setup and its 51 runs)",
        "reference_rtol": args.reference_rtol,
        "reference_runs_per_s": peds.len() as f64 / ref_secs,
        "worst_case_max_defl_m": main.worst_case_max_defl_m,
        "work_precision": ladder.iter().map(Point::json).collect::<Vec<_>>(),
        "target_peak_rel_err": args.target_peak_rel_err,
        "fastest_within_target": fastest.map(Point::json),
    });
    if let (Some(o), serde_json::Value::Object(e)) = (out.as_object_mut(), extra) {
        o.extend(e);
    }
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!(
        "qzs bench: {} support, load model {}, {} modes, 51 pacing frequencies 1.5–3.0 Hz",
        model.left.kind.name(),
        model.pedestrian.load_model.name(),
        model.solver.modes
    );
    println!(
        "  machine      {} (lockstep kernel: {}), one thread",
        cpu_model(),
        qzs_solver::instruction_set()
    );
    println!(
        "  solver       rtol {:e}: error control chose {} steps per pacing period, estimated error {:.2e}",
        main.rtol, main.steps_per_period, main.est_rel_err
    );
    if !args.skip_reference {
        println!(
            "  true error   {:>10.3} of the allowed (largest over every run and response; accelerations allowed 100·rtol)",
            main.error_ratio
        );
    }
    println!(
        "  throughput   {:>10.0} runs/s per core ({:.1} µs per run; median of {} sweeps of {} runs, fastest {:.0} runs/s)",
        main.runs_per_s(),
        main.us_per_run(),
        main.sweeps.len(),
        main.runs,
        main.best_runs_per_s()
    );
    println!(
        "  peak error   {:>10.2e} relative max_defl_m against the reference at rtol {:e} (worst at f_p = {:.2} Hz)",
        main.worst.0, args.reference_rtol, main.worst.1
    );
    println!(
        "  reference    {:>10.1} runs/s (adaptive Dormand–Prince 5(4))",
        peds.len() as f64 / ref_secs
    );
    println!("  work-precision (the same design at other step counts):");
    println!(
        "    steps/period        rtol    runs/s per core   µs/run   fastest sweep   peak error"
    );
    let fastest_mark = format!("  <- fastest within {:e}", args.target_peak_rel_err);
    for p in &ladder {
        let is_fastest = fastest.is_some_and(|f| std::ptr::eq(f, p));
        println!(
            "    {:>12} {:>11.2e} {:>18.0} {:>8.1} {:>15.0} {:>12.2e}{}",
            p.steps_per_period,
            p.rtol,
            p.runs_per_s(),
            p.us_per_run(),
            p.best_runs_per_s(),
            p.worst.0,
            if is_fastest {
                fastest_mark.as_str()
            } else {
                ""
            }
        );
    }
    if args.skip_reference {
        println!("    (no reference runs: the errors were not measured)");
    } else if fastest.is_none() {
        println!(
            "    (no step count holds {:e} on this design)",
            args.target_peak_rel_err
        );
    }
    if let Some(g) = &grid {
        println!(
            "  mixed grid   {:>10.0} runs/s per core: {} designs × 51 f_p (θ0 30–50°, β_s 0.8–0.98, λ 0 | 19 811 N·s/m) in {:.2} s; steps per period {}",
            g.runs as f64 / g.seconds,
            g.designs,
            g.seconds,
            g.histogram_text()
        );
        println!(
            "  crowd check  {:>10.1} ms per design ({}): +{:.1} % on the mixed grid's time",
            1e3 * g.crowd_seconds / g.designs as f64,
            g.crowd_class,
            100.0 * g.crowd_share()
        );
    }
    Ok(())
}

/// The mixed grid's sweep: its size, time and the step counts error control chose.
struct GridFigures {
    designs: usize,
    runs: usize,
    seconds: f64,
    /// (steps per period, designs), ascending.
    steps: Vec<(u32, usize)>,
    not_met: usize,
    /// The crowd check of every design (timed apart from the runs) and its traffic class.
    crowd_seconds: f64,
    crowd_class: String,
}

impl GridFigures {
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "designs": self.designs,
            "runs": self.runs,
            "seconds": self.seconds,
            "runs_per_s_per_core": self.runs as f64 / self.seconds,
            "steps_per_period_designs": self.steps.iter().map(|(m, n)| serde_json::json!({"steps_per_period": m, "designs": n})).collect::<Vec<_>>(),
            "tolerance_not_met_designs": self.not_met,
            "crowd_check_seconds": self.crowd_seconds,
            "crowd_check_share": self.crowd_share(),
            "crowd_traffic_class": self.crowd_class,
        })
    }

    /// What the crowd check adds to the sweep's time, as a fraction of the runs' time.
    fn crowd_share(&self) -> f64 {
        self.crowd_seconds / self.seconds
    }

    fn histogram_text(&self) -> String {
        let parts: Vec<String> = self
            .steps
            .iter()
            .map(|(m, n)| format!("{m}: {n}"))
            .collect();
        parts.join(", ")
    }
}

/// Sweeps the mixed grid (θ0 ∈ [30°, 50°] and β_s ∈ [0.8, 0.98] at 10 values each,
/// λ ∈ {0, 19 811} N·s/m; the rest of `model`) at the 51 pacing frequencies, on this
/// thread, as a sweep does it: each design's setup and its runs under error control; then,
/// timed apart, each design's crowd check with `crowd` (docs/model.md §4b, once per design as a
/// sweep with `[crowd]` makes it).
fn mixed_grid(model: &Model, crowd: &Crowd) -> Result<GridFigures> {
    let fps = bench_pacing_hz();
    let mut designs = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for lambda in [0.0, 19_811.0] {
                let mut m = model.clone();
                for s in [&mut m.left, &mut m.right] {
                    s.kind = qzs_solver::SupportKind::Qzs;
                    s.theta0_rad = (30.0 + 20.0 * i as f64 / 9.0).to_radians();
                    s.k_h = HorizontalStiffness::BetaS(0.8 + 0.18 * j as f64 / 9.0);
                    s.lambda_n_s_per_m = lambda;
                }
                designs.push(m);
            }
        }
    }
    let mut hist = std::collections::BTreeMap::new();
    let (mut runs_n, mut not_met) = (0, 0);
    let start = Instant::now();
    for m in &designs {
        let d = Design::new(m).context("building a grid design")?;
        let rs = d.run_many(&m.pedestrians_at(&fps));
        runs_n += rs.len();
        if let Some(a) = rs.iter().find_map(|r| r.accuracy) {
            *hist.entry(a.steps_per_period).or_insert(0) += 1;
            not_met += usize::from(!a.met);
        }
        std::hint::black_box(&rs);
    }
    let seconds = start.elapsed().as_secs_f64();
    let start = Instant::now();
    for m in &designs {
        // A design with no loaded equilibrium is an answer of the check, not a failure.
        std::hint::black_box(crowd_check(m, crowd).ok());
    }
    Ok(GridFigures {
        designs: designs.len(),
        runs: runs_n,
        seconds,
        steps: hist.into_iter().collect(),
        not_met,
        crowd_seconds: start.elapsed().as_secs_f64(),
        crowd_class: crowd.traffic_class().map_or_else(
            || format!("{} p/m²", crowd.density_p_per_m2(model.bridge.length_m)),
            |c| c.name().to_string(),
        ),
    })
}

/// The CPU's model name (Linux: /proc/cpuinfo), or "unknown".
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|v| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string())
}
