//! `qzs`: the command line of the qzs engine. Thin: parses arguments, turns
//! them into library values, maps errors to documented exit codes.
#![forbid(unsafe_code)]

mod cmd;
mod exit;

use clap::{Parser, Subcommand};

/// Explore quasi-zero-stiffness end supports of footbridges under a walking pedestrian.
#[derive(Parser)]
#[command(name = "qzs", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Declares each subcommand once, in `--help` order: its one-line help (the doc comment), its
/// arguments, the function that runs it and its long help. Gives the `Command` enum clap
/// parses and `Command::run`.
macro_rules! commands {
    ($($(#[doc = $doc:literal])+ $name:ident($args:ty) => $run:path, $long:expr;)+) => {
        #[derive(Subcommand)]
        enum Command {
            $($(#[doc = $doc])+ #[command(long_about = $long)] $name($args),)+
        }

        impl Command {
            /// Runs the command.
            fn run(self) -> anyhow::Result<()> {
                match self {
                    $(Command::$name(a) => $run(a),)+
                }
            }
        }
    };
}

commands! {
    /// Static results and natural frequencies of one design.
    Modes(cmd::modes::Args) => cmd::modes::run, MODES_ABOUT;
    /// The crowd check of one design (HiVoSS/Sétra): peak acceleration and comfort class.
    Crowd(cmd::crowd::Args) => cmd::crowd::run, cmd::crowd::LONG_ABOUT;
    /// One run: a pedestrian crossing one design at one pacing frequency.
    Simulate(cmd::simulate::Args) => cmd::simulate::run, SIMULATE_ABOUT;
    /// A parameter sweep over the job's grid: checkpointed, resumable, shardable.
    Sweep(cmd::sweep::Args) => cmd::sweep::run, SWEEP_ABOUT;
    /// Continue the sweep stored in an output folder.
    Resume(cmd::sweep::ResumeArgs) => cmd::sweep::resume, RESUME_ABOUT;
    /// Completion, failures and ETA of a sweep folder.
    Status(cmd::sweep::StatusArgs) => cmd::sweep::status, STATUS_ABOUT;
    /// Write runs.parquet and designs.parquet from the committed chunks.
    Reduce(cmd::sweep::ReduceArgs) => cmd::sweep::reduce, REDUCE_ABOUT;
    /// The study's design search: differential evolution then local refinement.
    Optimize(cmd::optimize::Args) => cmd::optimize::run, OPTIMIZE_ABOUT;
    /// Charts from the engine's outputs (SVG or PNG).
    Plot(cmd::plot::Args) => cmd::plot::run, PLOT_ABOUT;
    /// One self-contained HTML page about a sweep or optimize folder.
    Report(cmd::report::Args) => cmd::report::run, cmd::report::LONG_ABOUT;
    /// Solver throughput and accuracy on a design at 51 pacing frequencies, with a work-precision table.
    Bench(cmd::bench::Args) => cmd::bench::run, BENCH_ABOUT;
}

/// `qzs modes --help`.
const MODES_ABOUT: &str = "Static results and natural frequencies of one design (docs/model.md §3).\n\nFor each support: its kind, stiffnesses, β_s, static load, equilibrium z_s, linearized stiffness k_lin, admissible stroke and stability; then the deck's natural frequencies on the linearized supports (solver.modes of them). Exit code 2 names a bad key or value.\n\nExample:\n  qzs modes\n  qzs modes jobs/default.toml --set support.beta_s=0.9 --json";

/// `qzs simulate --help`.
const SIMULATE_ABOUT: &str = "One run: a pedestrian crossing one design at one pacing frequency (pedestrian.fp_hz), integrated under error control to solver.rtol (docs/model.md §5-6, docs/numerics.md).\n\nPrints the responses (peak deflection, bending, strokes, support forces, accelerations, MTVV, comfort class), the step count error control chose and its estimate; --out writes the time history as Parquet.\n\nExample:\n  qzs simulate --set pedestrian.fp_hz=2.5\n  qzs simulate --set support.kind=\"rigid\" --json --out th.parquet";

/// `qzs sweep --help`.
const SWEEP_ABOUT: &str = "A parameter sweep over the job's grid: checkpointed, resumable, shardable (docs/guarantees.md).\n\nEvery design of [grid] at every pacing frequency, in chunks of whole designs committed atomically to DIR/chunks; when every chunk of every shard is there, DIR/runs.parquet and DIR/designs.parquet (docs/output-schema.md). Run the same command again after an interruption (Ctrl-C, kill -9, power loss) to continue; --shard splits the grid over processes or a Slurm array (docs/slurm.md). Results do not depend on --threads or the shards.\n\nExample:\n  qzs sweep --out results/default\n  qzs sweep jobs/small-sweep.toml --out out/small --threads 2\n  qzs sweep jobs/small-sweep.toml --out out/small --shard 2/4";

/// `qzs resume --help`.
const RESUME_ABOUT: &str = "Continue the sweep stored in an output folder, with the job stored in its manifest (the same as running the original `qzs sweep` again).\n\nExample:\n  qzs resume results/default\n  qzs resume results/default --shard 3/8 --threads 4";

/// `qzs status --help`.
const STATUS_ABOUT: &str = "Completion, failures and ETA of a sweep folder, also while sweeps run on it: chunks and runs done per shard, runs by status, throughput and the estimated time left.\n\nExample:\n  qzs status results/default\n  qzs status results/default --json";

/// `qzs reduce --help`.
const REDUCE_ABOUT: &str = "Write runs.parquet and designs.parquet from the committed chunks (a sweep does it itself when its last chunk lands). --partial reduces an incomplete folder, for a look at what is there.\n\nExample:\n  qzs reduce results/default\n  qzs reduce results/default --partial";

/// `qzs optimize --help`.
const OPTIMIZE_ABOUT: &str = "The study's design search (docs/model.md §7): differential evolution over the [optimize] variables, then bounded Nelder-Mead, minimizing the worst response over the walking band (or, with [crowd], the crowd check's peak crowd_max_acc_m_s2, also a constraint window); with [optimize] objectives (2 to 4 design-level names such as worst_max_defl_m), NSGA-II and a Pareto set instead (docs/pareto-and-report.md). Checkpointed every generation: the same command continues an interrupted search, and the result does not depend on --threads.\n\nExample:\n  qzs optimize jobs/study-search.toml --out out/search\n  qzs optimize jobs/study-front.toml --out out/front --threads 2\n  qzs optimize jobs/study-front.toml --set 'optimize.objectives=[\"worst_max_defl_m\", \"worst_mtvv_acc_m_s2\"]' --out out/front-mtvv";

/// `qzs plot --help`.
const PLOT_ABOUT: &str = "Charts from the engine's outputs, SVG or PNG by the --out extension (docs/commands.md): response (a response over f_p for the designs of a sweep), frequencies (natural frequencies over a key), history (a time history from `qzs simulate --out`), heatmap (a design value over two grid axes).\n\nExample:\n  qzs plot heatmap results/default/designs.parquet --x theta0_deg --y beta_s --out heat.svg\n  qzs plot response results/default/runs.parquet --design 0 --design 7 --out response.png\n  qzs plot history th.parquet --out history.png";

/// `qzs bench --help`.
const BENCH_ABOUT: &str = "Solver throughput and accuracy (docs/benchmarks.md): the job's design at the 51 pacing frequencies 1.5-3.0 Hz on one core, timed as a sweep runs it, each run compared with a tight reference run; a work-precision table at fixed step counts; the instruction set the kernel uses; a mixed grid of 200 designs under error control, and the crowd check's share of its time.\n\nExample:\n  qzs bench\n  qzs bench --json --repeat 15\n  qzs bench --set support.kind=\"rigid\" --no-grid";

/// Environment variable capping the fast kernel's instruction set (`avx512`, `avx2`,
/// `baseline`): benchmarks time the AVX2 kernel on an AVX-512 CPU with it. Results do not
/// depend on it.
const MAX_ISA_ENV: &str = "QZS_MAX_ISA";

/// Applies `QZS_MAX_ISA` when it is set.
fn limit_isa_from_env() -> anyhow::Result<()> {
    let Some(v) = std::env::var_os(MAX_ISA_ENV) else {
        return Ok(());
    };
    let name = v.to_string_lossy();
    let set = qzs_solver::InstructionSet::from_name(&name).ok_or_else(|| {
        exit::CliError::bad_input(format!(
            "{MAX_ISA_ENV}={name:?}: allowed \"avx512\", \"avx2\" or \"baseline\""
        ))
    })?;
    qzs_solver::limit_instruction_set(set);
    Ok(())
}

/// Exit code when the reader of stdout went away (`qzs modes | head -1`): 128 + SIGPIPE, as
/// a shell reports a process the signal stopped.
const CLOSED_PIPE: i32 = 141;

/// Stops quietly with [`CLOSED_PIPE`] when printing to a closed pipe panics (Rust ignores
/// SIGPIPE, so `println!` panics instead); every other panic goes to the default hook.
fn quiet_on_closed_pipe() {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let p = info.payload();
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(CLOSED_PIPE);
        }
        default_hook(info);
    }));
}

fn main() {
    quiet_on_closed_pipe();
    let cli = Cli::parse();
    // A panic is a bug: exit code 1 like any other failure (docs/guarantees.md), not
    // Rust's 101. The panic hook has printed its message and location.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        limit_isa_from_env().and_then(|()| cli.command.run())
    }));
    match result {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            eprintln!("error: {e:#}");
            std::process::exit(exit::code_of(&e));
        }
        Err(_) => {
            eprintln!("error: qzs stopped on an internal error (a bug: please report it)");
            std::process::exit(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    /// The `Example:` lines of every subcommand's `--help`, split as a shell splits them.
    fn examples() -> Vec<(String, Vec<String>)> {
        let mut out = Vec::new();
        let cli = Cli::command();
        // The subcommands, and those of `plot`.
        let subs: Vec<&clap::Command> = cli
            .get_subcommands()
            .flat_map(|s| std::iter::once(s).chain(s.get_subcommands()))
            .collect();
        for sub in subs {
            let Some(long) = sub.get_long_about() else {
                continue;
            };
            let text = long.to_string();
            let Some((_, ex)) = text.split_once("\nExample:\n") else {
                continue;
            };
            for line in ex.lines().map(str::trim).filter(|l| l.starts_with("qzs ")) {
                let words = shlex::split(line).unwrap_or_else(|| panic!("unquotable: {line}"));
                out.push((sub.get_name().to_string(), words));
            }
        }
        out
    }

    /// Counts of 0 are refused for every command alike, saying what is allowed.
    #[test]
    fn a_count_of_zero_is_refused_by_every_command() {
        for line in [
            "qzs sweep --threads 0 --out d",
            "qzs sweep --chunk-runs 0 --out d",
            "qzs optimize --threads 0 --out d",
            "qzs bench --repeat 0",
        ] {
            let e = Cli::try_parse_from(line.split(' ')).err().expect(line);
            assert_eq!(e.exit_code(), 2, "{line}");
            assert!(e.to_string().contains("a whole number ≥ 1"), "{line}: {e}");
        }
        assert!(Cli::try_parse_from("qzs optimize --threads 2 --out d".split(' ')).is_ok());
        for line in [
            "qzs sweep --threads 1000000 --out d",
            "qzs resume d --threads 1025",
            "qzs optimize --threads 5000 --out d",
        ] {
            let e = Cli::try_parse_from(line.split(' ')).err().expect(line);
            assert_eq!(e.exit_code(), 2, "{line}");
            assert!(e.to_string().contains("at most 1024"), "{line}: {e}");
        }
    }

    /// Every example of every `--help` parses, and the job it names with its `--set`
    /// values is valid input (the `[optimize]` section too, for `optimize`): an example a
    /// user copies must not exit 2.
    #[test]
    fn every_help_example_is_valid_input() {
        let examples = examples();
        assert!(examples.len() >= 23, "{} examples found", examples.len());
        for kind in ["response", "frequencies", "history", "heatmap"] {
            assert!(
                examples.iter().any(|(n, _)| n == kind),
                "`qzs plot {kind} --help` has no example"
            );
        }
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        for (name, words) in examples {
            let line = words.join(" ");
            Cli::try_parse_from(&words).unwrap_or_else(|e| panic!("{line}: {e}"));
            let sets: Vec<String> = words
                .windows(2)
                .filter(|w| w[0] == "--set")
                .map(|w| w[1].clone())
                .collect();
            let job = match words.iter().find(|w| w.ends_with(".toml")) {
                Some(path) => qzs_job::Job::from_path(&root.join(path), &sets),
                None => qzs_job::Job::parse(qzs_job::DEFAULT_JOB_TEXT, &sets),
            }
            .unwrap_or_else(|e| panic!("{line}: {e}"));
            if name == "optimize" {
                qzs_optimize::config::OptimizeConfig::parse(job.optimize_table())
                    .unwrap_or_else(|e| panic!("{line}: {e}"));
            }
        }
    }
}
