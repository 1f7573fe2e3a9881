//! `qzs sweep`, `resume`, `status`, `reduce`: the parameter sweep over the
//! job's grid, checkpointed per chunk, resumable, shardable (docs/guarantees.md). The
//! scheduler lives in `qzs-sweep`; this module maps arguments and errors.

use crate::cmd::modes::JobArgs;
use crate::exit::CliError;
use qzs_job::Job;
use qzs_sweep::progress::Display;
use qzs_sweep::{
    folder_status, reduce_dir, run_sweep, Manifest, QzsBackend, Shard, SweepError, SweepOptions,
};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Exit code of a sweep stopped by SIGINT/SIGTERM after committing the chunks in flight.
pub const INTERRUPTED: i32 = 130;

/// Options shared by `sweep` and `resume`.
#[derive(clap::Args)]
pub struct RunOpts {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Compute only shard i of N (1-based; chunk c belongs to shard (c mod N)+1), or `auto`
    /// (SLURM_ARRAY_TASK_ID/COUNT[/MIN], or JOB_COMPLETION_INDEX with QZS_SHARD_TOTAL).
    #[arg(long, value_name = "i/N|auto")]
    shard: Option<String>,
    /// Recompute the committed chunks that contain failed (diverged or panicked) runs.
    #[arg(long)]
    retry_failed: bool,
    /// Progress display: auto (a bar on a terminal, else a line every few seconds), lines, quiet.
    #[arg(long, value_name = "MODE", default_value = "auto")]
    progress: String,
    /// Seconds between plain progress lines.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    progress_interval_s: f64,
    /// Print the peak resident memory (VmHWM) of the process at exit.
    #[arg(long)]
    report_memory: bool,
}

/// Arguments of `qzs sweep`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    job: JobArgs,
    /// Output folder: created, or continued if it holds the same job (the same command again resumes).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    #[command(flatten)]
    run: RunOpts,
    /// Continue a folder that holds a different job with the same grid (recorded in the manifest).
    #[arg(long)]
    force_job_change: bool,
    /// Continue a folder made by an incompatible engine version (recorded in the manifest).
    #[arg(long)]
    force_engine_change: bool,
    /// Target runs per chunk for a new folder (chunks hold whole designs; default 256).
    #[arg(long, value_name = "N")]
    chunk_runs: Option<u64>,
}

/// Arguments of `qzs resume`.
#[derive(clap::Args)]
pub struct ResumeArgs {
    /// Sweep folder to continue (with the job stored in it).
    dir: PathBuf,
    #[command(flatten)]
    run: RunOpts,
}

/// Arguments of `qzs status`.
#[derive(clap::Args)]
pub struct StatusArgs {
    /// Sweep folder (works while a sweep is running).
    dir: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
}

/// Arguments of `qzs reduce`.
#[derive(clap::Args)]
pub struct ReduceArgs {
    /// Sweep folder.
    dir: PathBuf,
    /// Reduce the chunks committed so far even if some are missing.
    #[arg(long)]
    partial: bool,
}

fn cli_error(e: SweepError) -> anyhow::Error {
    let code = match &e {
        SweepError::BadInput { .. } => crate::exit::BAD_INPUT,
        SweepError::Refused { .. } => crate::exit::REFUSED,
        SweepError::Interrupted { .. } => INTERRUPTED,
        _ => 1,
    };
    CliError {
        code,
        message: e.to_string(),
    }
    .into()
}

fn options(out: &Path, run: &RunOpts) -> anyhow::Result<SweepOptions> {
    let mut o = SweepOptions::new(out);
    o.threads = run.threads;
    o.retry_failed = run.retry_failed;
    if let Some(s) = &run.shard {
        o.shard = Shard::parse_or_auto(s, &|k| std::env::var(k).ok()).map_err(cli_error)?;
    }
    o.display = match run.progress.as_str() {
        "auto" => Display::Auto,
        "lines" => Display::Lines,
        "quiet" => Display::Quiet,
        other => {
            return Err(CliError::bad_input(format!(
                "--progress {other}: expected auto, lines or quiet"
            )))
        }
    };
    if !(run.progress_interval_s.is_finite() && run.progress_interval_s > 0.0) {
        return Err(CliError::bad_input(format!(
            "--progress-interval-s {}: must be > 0",
            run.progress_interval_s
        )));
    }
    o.line_interval = Duration::from_secs_f64(run.progress_interval_s);
    Ok(o)
}

fn go(job: Job, opts: SweepOptions, report_memory: bool) -> anyhow::Result<()> {
    qzs_sweep::fsutil::install_stop_handlers();
    let backend = QzsBackend::new(job);
    let res = run_sweep(&backend, &opts);
    if report_memory {
        if let Some(b) = qzs_sweep::fsutil::peak_rss_bytes() {
            eprintln!(
                "peak memory (VmHWM): {:.1} MiB",
                b as f64 / (1024.0 * 1024.0)
            );
        }
    }
    let out = res.map_err(cli_error)?;
    if out.complete {
        eprintln!("done: {}", opts.out_dir.display());
    }
    Ok(())
}

/// Runs `qzs sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job.load()?;
    let mut opts = options(&args.out, &args.run)?;
    opts.force_job_change = args.force_job_change;
    opts.force_engine_change = args.force_engine_change;
    opts.chunk_runs = args.chunk_runs;
    go(job, opts, args.run.report_memory)
}

fn stored_job(dir: &Path) -> anyhow::Result<Job> {
    let m = Manifest::require(dir).map_err(cli_error)?;
    let job = Job::parse(&m.job_text, &[]).map_err(|e| {
        CliError::bad_input(format!(
            "{}: the stored job does not parse: {e}",
            dir.display()
        ))
    })?;
    Ok(job)
}

/// Runs `qzs resume`.
pub fn resume(args: ResumeArgs) -> anyhow::Result<()> {
    let job = stored_job(&args.dir)?;
    let opts = options(&args.dir, &args.run)?;
    go(job, opts, args.run.report_memory)
}

/// Runs `qzs status`.
pub fn status(args: StatusArgs) -> anyhow::Result<()> {
    let st = folder_status(&args.dir).map_err(cli_error)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&st)?);
    } else {
        print!("{}", st.to_text());
    }
    Ok(())
}

/// Runs `qzs reduce`.
pub fn reduce(args: ReduceArgs) -> anyhow::Result<()> {
    let backend = QzsBackend::new(stored_job(&args.dir)?);
    let line = reduce_dir(&backend, &args.dir, args.partial).map_err(cli_error)?;
    eprintln!("{line}");
    Ok(())
}
