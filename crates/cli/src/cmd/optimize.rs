//! `qzs optimize`: the study's design search (docs/model.md §7) over the job's
//! `[optimize]` section: differential evolution, then bounded Nelder–Mead
//! from the best point; checkpointed after every generation in `--out`, so
//! running the same command again continues an interrupted search.
//!
//! Outputs in the folder: `evaluations.parquet`, `best.toml`,
//! `best_response.parquet`, `best.json` (plus `state.json` and
//! `evaluations/`, the checkpoint). With two to four `objectives` it runs
//! NSGA-II instead and writes `evaluations.parquet` (with `rank` and
//! `pareto`), `pareto.parquet`, `history.parquet` and `pareto.json`.

use super::modes::{num, JobOutArgs};
use crate::exit::CliError;
use qzs_job::AxisValue;
use qzs_optimize::bridge::{BridgeProblem, MultiBridge};
use qzs_optimize::config::OptimizeConfig;
use qzs_optimize::de::Record;
use qzs_optimize::mo_search::{run_mo_search, MoOutcome, MoProgress, MoSpec};
use qzs_optimize::nsga2::MultiProblem;
use qzs_optimize::search::{run_search, Identity, Outcome, Phase, Progress, SearchSpec};
use qzs_optimize::test_problems::{TestFunction, TestProblem, ZdtProblem};
use qzs_optimize::{lock_folder, FolderLock, OptimizeError, Problem};
use serde_json::{json, Value};
use std::io::IsTerminal;
use std::ops::ControlFlow;
use std::path::Path;
use std::time::{Duration, Instant};

/// Arguments of `qzs optimize`.
#[derive(clap::Args)]
#[command(mut_arg("out", |a| a.help(
    "Output folder; if it holds an interrupted search of the same job, the search continues"
)))]
pub struct Args {
    #[command(flatten)]
    target: JobOutArgs,
    /// Worker threads (default: all cores). The result does not depend on it.
    #[arg(long, value_name = "N", value_parser = super::thread_count)]
    threads: Option<usize>,
    /// Testing aid: optimize an analytic function (sphere, rosenbrock, rastrigin,
    /// constrained-sphere; zdt1, zdt2 with two or more objectives) instead of the
    /// bridge, with the job's search settings.
    #[arg(long, hide = true, value_name = "NAME")]
    test_problem: Option<String>,
    /// Testing aid: number of variables of --test-problem.
    #[arg(long, hide = true, default_value_t = 3)]
    test_dim: usize,
    /// Testing aid: artificial cost of one --test-problem evaluation, ms.
    #[arg(long, hide = true, default_value_t = 0)]
    test_delay_ms: u64,
}

fn map_err(e: OptimizeError) -> anyhow::Error {
    match e {
        OptimizeError::Invalid { .. } | OptimizeError::Job(_) => CliError::bad_input(e.to_string()),
        OptimizeError::Changed { .. } | OptimizeError::Busy { .. } => {
            CliError::refused(e.to_string())
        }
        e => anyhow::Error::new(e),
    }
}

/// The metadata of the Parquet files of a search of `job` (tables of version `schema_version`).
fn metadata(job: &qzs_job::Job, schema_version: u32) -> Vec<(String, String)> {
    vec![
        ("job_text".to_string(), job.canonical_text()),
        ("job_hash".to_string(), job.hash()),
        (
            "engine_version".to_string(),
            qzs_sweep::ENGINE_VERSION.to_string(),
        ),
        ("git_commit".to_string(), qzs_sweep::GIT_COMMIT.to_string()),
        ("schema_version".to_string(), schema_version.to_string()),
        ("command".to_string(), "optimize".to_string()),
        (
            "model_defaults".to_string(),
            qzs_job::Job::model_defaults_text(),
        ),
    ]
}

/// The identity of a search of the bridge of `job` (a test problem replaces `problem`).
fn identity(job: &qzs_job::Job, config: &OptimizeConfig) -> Identity {
    Identity {
        job_hash: job.hash(),
        settings: config.fingerprint(),
        problem: "bridge".into(),
    }
}

/// Progress: a bar on a terminal, a plain line every few seconds otherwise.
struct Reporter {
    bar: Option<indicatif::ProgressBar>,
    last_line: Instant,
    objective: String,
}

impl Reporter {
    fn new(budget: u64, objective: &str) -> Reporter {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(budget);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} evaluations, {per_sec}, ETA {eta}  {msg}",
                )
                .expect("valid template"),
            );
            b
        });
        Reporter {
            bar,
            last_line: Instant::now() - Duration::from_secs(60),
            objective: objective.to_string(),
        }
    }

    fn update(&mut self, p: &Progress) {
        let best = match &p.best {
            Some(e) if e.feasible => format!("best {} = {:.6e}", self.objective, e.objective),
            Some(e) => format!(
                "no feasible design yet (least violation {:.3e}, {})",
                e.violation, e.status
            ),
            None => "no evaluation yet".to_string(),
        };
        let phase = match p.phase {
            Phase::Evolution => format!("generation {}/{}", p.generations_done, p.generations),
            Phase::Local => "local refinement".to_string(),
        };
        match &self.bar {
            Some(b) => {
                b.set_length(p.budget.max(p.evaluations));
                b.set_position(p.evaluations);
                b.set_message(format!("{phase}, {best}"));
            }
            None => {
                if self.last_line.elapsed() >= Duration::from_secs(3) {
                    eprintln!("optimize: {phase}, {} evaluations, {best}", p.evaluations);
                    self.last_line = Instant::now();
                }
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

fn best_json(
    problem: &dyn ProblemNames,
    best: &Record,
    evaluations: u64,
    objective: &str,
) -> Value {
    let vars: serde_json::Map<String, Value> = problem
        .names()
        .into_iter()
        .zip(&best.x)
        .map(|(n, x)| (n, num(*x)))
        .collect();
    let derived: serde_json::Map<String, Value> = problem
        .derived()
        .into_iter()
        .zip(&best.eval.derived)
        .map(|(n, x)| (n, num(*x)))
        .collect();
    json!({
        "objective_name": objective,
        "objective": num(best.eval.objective),
        "objective_bits": format!("{:016x}", best.eval.objective.to_bits()),
        "feasible": best.eval.feasible,
        "violation": num(best.eval.violation),
        "status": best.eval.status,
        "generation": best.generation,
        "index": best.index,
        "variables": vars,
        "x_bits": best.x.iter().map(|v| format!("{:016x}", v.to_bits())).collect::<Vec<_>>(),
        "derived": derived,
        "evaluations": evaluations,
    })
}

/// Column names of a problem, object-safe.
trait ProblemNames {
    fn names(&self) -> Vec<String>;
    fn derived(&self) -> Vec<String>;
}

impl<P: Problem> ProblemNames for P {
    fn names(&self) -> Vec<String> {
        self.variable_names()
    }
    fn derived(&self) -> Vec<String> {
        self.derived_names()
    }
}

/// Runs the search of `problem` in `pool`, in the folder `lock` holds, reporting progress on
/// `objective`.
fn search<P: Problem>(
    problem: &P,
    spec: &SearchSpec,
    lock: &FolderLock,
    pool: &rayon::ThreadPool,
    budget: u64,
    objective: &str,
) -> anyhow::Result<Outcome> {
    let mut rep = Reporter::new(budget, objective);
    let outcome = pool.install(|| {
        run_search(problem, spec, lock, &mut |p| {
            rep.update(p);
            ControlFlow::Continue(())
        })
    });
    rep.finish();
    outcome.map_err(map_err)
}

fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    qzs_table::atomic::write_atomic(path, text.as_bytes())
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

/// Runs `qzs optimize`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.target.job.load()?;
    let config = OptimizeConfig::parse(job.optimize_table()).map_err(map_err)?;
    // The search's variables, and its pacing frequencies (`[optimize] fp_hz`).
    let varied = config.variables.iter().map(|v| v.key.as_str());
    crate::cmd::modes::refuse_replaced_sets(&job, varied.chain(["pedestrian.fp_hz"]), |k| {
        if k == "pedestrian.fp_hz" {
            (
                "the search's pacing frequencies ([optimize] fp_hz)".to_string(),
                "`fp_hz` in the job file's [optimize] (or --set optimize.fp_hz=...)".to_string(),
            )
        } else {
            (
                format!("the search variable {k:?} ([optimize.variables])"),
                "its bounds in the job file's [optimize.variables]".to_string(),
            )
        }
    })?;
    let out = &args.target.out;
    if out.exists() && !out.is_dir() {
        return Err(CliError::bad_input(format!(
            "--out {}: is a file, not a folder; give a new folder or one a search wrote",
            out.display()
        )));
    }
    // A sweep's folder (its manifest): the search's files would mix with the sweep's, and
    // `status`, `reduce` and `report` would read one of the two.
    if out.join("manifest.json").exists() {
        return Err(CliError::bad_input(format!(
            "--out {}: is a sweep folder (it has manifest.json); give a new folder or one a \
             search wrote",
            out.display()
        )));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .map_err(|e| CliError::bad_input(format!("--threads {:?}: {e}", args.threads)))?;
    if config.is_multi() {
        return run_multi(&args, &job, &config, &pool);
    }
    let mut metadata = metadata(&job, qzs_optimize::output::EVALUATIONS_SCHEMA_VERSION);
    metadata.push(("objective".to_string(), config.objective.clone()));
    let dir = args.target.out.clone();
    let mut spec = SearchSpec {
        dir: dir.clone(),
        de: config.de.clone(),
        local: config.local.clone(),
        identity: identity(&job, &config),
        metadata,
    };
    let budget =
        (config.de.population * config.de.generations + config.local.max_evaluations) as u64;

    if let Some(name) = &args.test_problem {
        let f = TestFunction::from_name(name).ok_or_else(|| {
            CliError::bad_input(format!(
                "--test-problem {name}: allowed sphere, rosenbrock, rastrigin, constrained-sphere"
            ))
        })?;
        if args.test_dim == 0 {
            return Err(CliError::bad_input("--test-dim 0: allowed ≥ 1"));
        }
        let problem = TestProblem {
            function: f,
            dim: args.test_dim,
            delay_ms: args.test_delay_ms,
        };
        spec.identity.problem = format!("test:{name}:{}", args.test_dim);
        let lock = lock_folder(&dir).map_err(map_err)?;
        let outcome = search(&problem, &spec, &lock, &pool, budget, "f")?;
        let j = best_json(&problem, &outcome.best, outcome.evaluations, "f");
        write_text(&dir.join("best.json"), &format!("{j:#}\n"))?;
        println!("{j}");
        return Ok(());
    }

    let problem = BridgeProblem::new(job.clone(), config.clone()).map_err(map_err)?;
    // Taken once the input is known good (a bad one creates no folder) and held until the
    // last output is written: a second process is refused, whatever it runs.
    let lock = lock_folder(&dir).map_err(map_err)?;
    let outcome = search(&problem, &spec, &lock, &pool, budget, &config.objective)?;
    if let Some(at) = outcome.resumed_at {
        eprintln!(
            "optimize: continued the search in {} from generation {at}",
            dir.display()
        );
    }
    let best = &outcome.best;
    write_text(&dir.join("best.toml"), &problem.best_job_text(best))?;
    let mut meta = spec.metadata.clone();
    meta.push(("table".into(), "best_response".into()));
    // A JSON object of the variables' keys and values: {"support.theta0_deg": 37.2, ...}.
    let variables: serde_json::Map<String, serde_json::Value> = problem
        .assignment(&best.x)
        .into_iter()
        .map(|(k, v)| {
            let v = match v {
                AxisValue::Number(x) => serde_json::json!(x),
                AxisValue::Text(t) => serde_json::json!(t),
            };
            (k, v)
        })
        .collect();
    meta.push((
        "best_variables".into(),
        serde_json::Value::Object(variables).to_string(),
    ));
    pool.install(|| problem.write_response(&dir.join("best_response.parquet"), &best.x, &meta))
        .map_err(map_err)?;
    let j = best_json(&problem, best, outcome.evaluations, &config.objective);
    write_text(&dir.join("best.json"), &format!("{j:#}\n"))?;

    let vars: Vec<String> = config
        .variables
        .iter()
        .zip(&best.x)
        .map(|(v, x)| format!("{} = {x:.6}", v.key))
        .collect();
    if best.eval.feasible {
        println!(
            "best {} = {:.6e} (worst over {} pacing frequencies)",
            config.objective,
            best.eval.objective,
            config.fp_hz.len()
        );
    } else {
        println!(
            "no feasible design found; least violation {:.3e} ({})",
            best.eval.violation, best.eval.status
        );
    }
    println!("  {}", vars.join(", "));
    if let (Some(b), Some(f)) = (best.eval.derived.get(2), best.eval.derived.get(3)) {
        println!("  beta_s = {b:.4}, worst case at f_p = {f} Hz");
    }
    println!(
        "  {} evaluations; wrote {}/evaluations.parquet, best.toml, best_response.parquet, best.json",
        outcome.evaluations,
        dir.display()
    );
    Ok(())
}

fn mo_line(p: &MoProgress) -> String {
    let hv = if p.hypervolume.is_finite() {
        format!("hypervolume {:.6e}", p.hypervolume)
    } else {
        "no feasible design yet".to_string()
    };
    format!(
        "generation {}/{}, {} evaluations, {} non-dominated, {hv}",
        p.generations_done, p.generations, p.evaluations, p.front_size
    )
}

fn pareto_json(problem: &dyn MultiProblem, o: &MoOutcome) -> Value {
    let vars = problem.variable_names();
    let objs = problem.objective_names();
    let front: Vec<Value> = o
        .pareto
        .iter()
        .map(|r| {
            let x: serde_json::Map<String, Value> = vars
                .iter()
                .cloned()
                .zip(r.x.iter().map(|v| num(*v)))
                .collect();
            let f: serde_json::Map<String, Value> = objs
                .iter()
                .cloned()
                .zip(r.eval.objectives.iter().map(|v| num(*v)))
                .collect();
            json!({"generation": r.generation, "index": r.index, "variables": x, "objectives": f})
        })
        .collect();
    json!({
        "algorithm": "nsga2",
        "objectives": objs,
        "evaluations": o.evaluations,
        "pareto_size": o.pareto.len(),
        "reference_point": o.reference.as_ref().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()),
        "hypervolume": o.hypervolume.last().map(|v| num(*v)),
        "pareto": front,
    })
}

/// `qzs optimize` with two to four objectives: NSGA-II.
fn run_multi(
    args: &Args,
    job: &qzs_job::Job,
    config: &OptimizeConfig,
    pool: &rayon::ThreadPool,
) -> anyhow::Result<()> {
    let nsga = config.nsga.clone().expect("a multi-objective config");
    let dir = args.target.out.clone();
    let mut spec = MoSpec {
        dir: dir.clone(),
        nsga,
        identity: identity(job, config),
        metadata: metadata(job, qzs_optimize::mo_search::MO_SCHEMA_VERSION),
    };
    let bridge;
    let zdt;
    let problem: &dyn MultiProblem = match &args.test_problem {
        Some(name) => {
            let which = ZdtProblem::from_name(name).ok_or_else(|| {
                CliError::bad_input(format!(
                    "--test-problem {name}: with two or more objectives allowed zdt1, zdt2"
                ))
            })?;
            if args.test_dim < 2 {
                return Err(CliError::bad_input(
                    "--test-dim: allowed ≥ 2 for zdt1, zdt2",
                ));
            }
            spec.identity.problem = format!("test:{name}:{}", args.test_dim);
            zdt = ZdtProblem {
                which,
                dim: args.test_dim,
                delay_ms: args.test_delay_ms,
            };
            &zdt
        }
        None => {
            bridge = MultiBridge {
                inner: BridgeProblem::new(job.clone(), config.clone()).map_err(map_err)?,
            };
            &bridge
        }
    };
    // Held until the last output is written (as in `run`).
    let lock = lock_folder(&dir).map_err(map_err)?;
    let mut last = Instant::now() - Duration::from_secs(60);
    let outcome = pool.install(|| {
        run_mo_search(problem, &spec, &lock, &mut |p| {
            if last.elapsed() >= Duration::from_secs(3) || p.generations_done == p.generations {
                eprintln!("optimize: {}", mo_line(p));
                last = Instant::now();
            }
            ControlFlow::Continue(())
        })
    });
    let outcome = outcome.map_err(map_err)?;
    if let Some(at) = outcome.resumed_at {
        eprintln!(
            "optimize: continued the search in {} from generation {at}",
            dir.display()
        );
    }
    let j = pareto_json(problem, &outcome);
    write_text(&dir.join("pareto.json"), &format!("{j:#}\n"))?;
    println!(
        "{} non-dominated feasible designs of {} evaluations ({})",
        outcome.pareto.len(),
        outcome.evaluations,
        problem.objective_names().join(", ")
    );
    if let (Some(r), Some(h)) = (&outcome.reference, outcome.hypervolume.last()) {
        println!("  hypervolume {h:.6e} with reference point {r:?}");
    }
    println!(
        "  wrote {}/evaluations.parquet, pareto.parquet, history.parquet, pareto.json",
        dir.display()
    );
    Ok(())
}
