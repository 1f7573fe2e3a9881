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

#[derive(Subcommand)]
enum Command {
    /// Static results and natural frequencies of one design.
    Modes(cmd::modes::Args),
    /// The crowd check of one design (HiVoSS/Sétra): peak acceleration and comfort class.
    #[command(long_about = cmd::crowd::LONG_ABOUT)]
    Crowd(cmd::crowd::Args),
    /// One run: a pedestrian crossing one design at one pacing frequency.
    Simulate(cmd::simulate::Args),
    /// A parameter sweep over the job's grid: checkpointed, resumable, shardable.
    Sweep(cmd::sweep::Args),
    /// Continue the sweep stored in an output folder.
    Resume(cmd::sweep::ResumeArgs),
    /// Completion, failures and ETA of a sweep folder.
    Status(cmd::sweep::StatusArgs),
    /// Write runs.parquet and designs.parquet from the committed chunks.
    Reduce(cmd::sweep::ReduceArgs),
    /// The study's design search: differential evolution then local refinement.
    Optimize(cmd::optimize::Args),
    /// Charts from the engine's outputs (SVG or PNG).
    Plot(cmd::plot::Args),
    /// One self-contained HTML page about a sweep or optimize folder.
    #[command(long_about = cmd::report::LONG_ABOUT)]
    Report(cmd::report::Args),
    /// Solver throughput and accuracy on a design at 51 pacing frequencies, with a work-precision table.
    Bench(cmd::bench::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Modes(a) => cmd::modes::run(a),
        Command::Crowd(a) => cmd::crowd::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Resume(a) => cmd::sweep::resume(a),
        Command::Status(a) => cmd::sweep::status(a),
        Command::Reduce(a) => cmd::sweep::reduce(a),
        Command::Optimize(a) => cmd::optimize::run(a),
        Command::Plot(a) => cmd::plot::run(a),
        Command::Bench(a) => cmd::bench::run(a),
        Command::Report(a) => cmd::report::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(exit::code_of(&e));
    }
}
