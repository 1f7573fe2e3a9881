//! `qzs sweep`, `resume`, `status`, `reduce`: the parameter sweep over the
//! job's grid, checkpointed per chunk, resumable, shardable (docs/guarantees.md). The
//! scheduler lives in `qzs-sweep`; this module maps arguments and errors.

use crate::cmd::modes::JobOutArgs;
use crate::exit::CliError;
use qzs_job::Job;
use qzs_sweep::progress::progress_line;
use qzs_sweep::{
    folder_status, reduce_dir, run_sweep, Level, Manifest, Observer, ProgressFile, QzsBackend,
    Shard, SweepError, SweepOptions,
};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Environment variable of a debugging trace: when set to a path, every computed chunk
/// appends `computed <chunk index>` to that file (the kill/resume tests use it).
const TRACE_ENV: &str = "QZS_TRACE_CHUNKS";

/// How `qzs sweep` shows a sweep on stderr (`--progress`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Show {
    /// A bar if stderr is a terminal, else plain lines.
    Auto,
    /// A plain progress line every interval, also on a terminal.
    Lines,
    /// Warnings only (the progress file is still kept current).
    Quiet,
}

/// The sweep's observer on stderr: messages, then a bar or plain lines, then the last line;
/// and the chunk trace of `QZS_TRACE_CHUNKS`.
struct Stderr {
    show: Show,
    /// Whether progress is a bar (`auto` on a terminal), decided once.
    uses_bar: bool,
    interval: Duration,
    bar: Mutex<Option<indicatif::ProgressBar>>,
    last_line: Mutex<Instant>,
    trace: Option<PathBuf>,
}

impl Stderr {
    fn new(show: Show, interval: Duration, trace: Option<PathBuf>) -> Stderr {
        Stderr {
            show,
            uses_bar: show == Show::Auto && std::io::stderr().is_terminal(),
            interval,
            bar: Mutex::new(None),
            last_line: Mutex::new(Instant::now()),
            trace,
        }
    }
}

impl Observer for Stderr {
    fn shows(&self, level: Level) -> bool {
        !(self.show == Show::Quiet && level == Level::Info)
    }

    fn message(&self, level: Level, text: &str) {
        if !self.shows(level) {
            return;
        }
        match self.bar.lock().expect("not poisoned").as_ref() {
            Some(b) => b.suspend(|| eprintln!("{text}")),
            None => eprintln!("{text}"),
        }
    }

    fn progress(&self, p: &ProgressFile) {
        if self.show == Show::Quiet {
            return;
        }
        let mut bar = self.bar.lock().expect("not poisoned");
        if p.state != "running" {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            if p.state == "finished" {
                eprintln!("{}", progress_line(p));
            }
            return;
        }
        if self.uses_bar {
            let b = bar.get_or_insert_with(|| {
                let b = indicatif::ProgressBar::new(p.runs_total);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{bar:40} {pos}/{len} runs ({percent}%) {msg} ETA {eta}",
                    )
                    .expect("valid template"),
                );
                b
            });
            b.set_position(p.runs_done);
            b.set_message(format!("{:.0} runs/s", p.runs_per_s));
            return;
        }
        let mut last = self.last_line.lock().expect("not poisoned");
        if last.elapsed() >= self.interval {
            *last = Instant::now();
            eprintln!("{}", progress_line(p));
        }
    }

    fn chunk_computed(&self, chunk: u64) {
        if let Some(p) = &self.trace {
            if let Ok(mut f) = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
            {
                // One write per line: lines from the workers (and a kill) never tear.
                let _ = f.write_all(format!("computed {chunk}\n").as_bytes());
            }
        }
    }
}

/// Exit code of a sweep stopped by SIGINT/SIGTERM after committing the chunks in flight.
pub const INTERRUPTED: i32 = 130;

/// Options shared by `sweep` and `resume`.
#[derive(clap::Args)]
pub struct RunOpts {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_name = "N", value_parser = super::thread_count)]
    threads: Option<usize>,
    /// Compute only shard i of N (1-based; chunk c belongs to shard (c mod N)+1), or `auto`
    /// (SLURM_ARRAY_TASK_ID/COUNT[/MIN], or JOB_COMPLETION_INDEX with QZS_SHARD_TOTAL).
    #[arg(long, value_name = "i/N|auto")]
    shard: Option<String>,
    /// Recompute the committed chunks that contain failed (diverged or panicked) runs.
    #[arg(long)]
    retry_failed: bool,
    /// Progress display: auto (a bar on a terminal, else a line every few seconds), lines,
    /// or quiet (warnings only).
    #[arg(long, value_name = "MODE", default_value = "auto")]
    progress: String,
    /// Seconds between plain progress lines.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    progress_interval_s: f64,
    /// Print the peak resident memory (VmHWM) of the process at exit.
    #[arg(long)]
    report_memory: bool,
    /// Wait up to this many seconds for the shard's lock if another process holds it,
    /// instead of refusing at once (scripts/slurm/sweep.sbatch passes it to a requeued
    /// element, whose predecessor's lock may outlive a failed node for a while).
    #[arg(long, value_name = "S", default_value_t = 0)]
    wait_lock: u64,
}

/// Arguments of `qzs sweep`.
#[derive(clap::Args)]
#[command(mut_arg("out", |a| a.help(
    "Output folder: created, or continued if it holds the same job (the same command again resumes)"
)))]
pub struct Args {
    #[command(flatten)]
    target: JobOutArgs,
    #[command(flatten)]
    run: RunOpts,
    /// Continue a folder that holds a different job with the same grid (recorded in the manifest).
    #[arg(long)]
    force_job_change: bool,
    /// Continue a folder made by an incompatible engine version (recorded in the manifest).
    #[arg(long)]
    force_engine_change: bool,
    /// Target runs per chunk for a new folder (chunks hold whole designs; default 256).
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<u64>)]
    chunk_runs: Option<u64>,
}

/// Arguments of `qzs resume`.
#[derive(clap::Args)]
pub struct ResumeArgs {
    /// Sweep folder to continue (with the job stored in it).
    dir: PathBuf,
    #[command(flatten)]
    run: RunOpts,
    /// Continue a folder made by an incompatible engine version (recorded in the manifest).
    #[arg(long)]
    force_engine_change: bool,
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
    o.wait_lock = std::time::Duration::from_secs(run.wait_lock);
    if let Some(s) = &run.shard {
        o.shard = Shard::parse_or_auto(s, &|k| std::env::var(k).ok()).map_err(cli_error)?;
    }
    let show = match run.progress.as_str() {
        "auto" => Show::Auto,
        "lines" => Show::Lines,
        "quiet" => Show::Quiet,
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
    o.observer = Arc::new(Stderr::new(
        show,
        Duration::from_secs_f64(run.progress_interval_s),
        std::env::var_os(TRACE_ENV).map(PathBuf::from),
    ));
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
        let done = format!("done: {}", opts.out_dir.display());
        opts.observer.message(Level::Info, &done);
    }
    Ok(())
}

/// Runs `qzs sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.target.job.load()?;
    let axes = job.grid.axes.iter().map(|a| a.key.as_str());
    crate::cmd::modes::refuse_replaced_sets(&job, axes, |k| {
        (
            format!("the grid axis {k:?}"),
            "that axis in the job file's [grid] (a folder a sweep began with this --set \
             continues with `qzs resume DIR`)"
                .to_string(),
        )
    })?;
    let mut opts = options(&args.target.out, &args.run)?;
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
    let mut opts = options(&args.dir, &args.run)?;
    opts.force_engine_change = args.force_engine_change;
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
