//! `qzs plot KIND ... --out FILE`: charts from the engine's outputs, SVG or
//! PNG by the file's extension, drawn with an embedded font (no system font
//! needed).
//!
//! - `response RUNS.parquet --design ID...`: a response against f_p, one
//!   curve per design (or `--percent-vs ID`: percent change against a design);
//! - `frequencies [JOB] --k-h FROM:TO:COUNT | --beta-s FROM:TO:COUNT`:
//!   natural frequencies computed on the fly at the job's θ0;
//! - `history TH.parquet`: a `qzs simulate --out` file, mid-span deflection
//!   and acceleration with their running RMS (over [0, t], or the last
//!   `--window` seconds);
//! - `heatmap DESIGNS.parquet --x AXIS --y AXIS [--fix AXIS=VALUE]...`: a
//!   design value over two axes; an axis left open is fixed at its value
//!   nearest the middle of its range (said on stderr).

use super::modes::JobArgs;
use crate::exit::CliError;
use clap::Subcommand;
use qzs_job::AxisValue;
use qzs_plot::frequencies::{self, Range, Sweep};
use qzs_plot::heatmap::{self, HeatRequest};
use qzs_plot::history::{self, Rms};
use qzs_plot::response::{self, ResponseRequest};
use qzs_plot::{save, Figure, PlotError, Size, Table};
use std::path::{Path, PathBuf};

/// Arguments of `qzs plot`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    kind: Kind,
}

#[derive(Subcommand)]
enum Kind {
    /// A response (default max_defl_m) of chosen designs against f_p, from runs.parquet.
    #[command(
        long_about = "A response (default max_defl_m) of chosen designs against the pacing frequency f_p, one curve per design, from a sweep's runs.parquet (docs/commands.md). Designs by id (--design) or by their axis values (--where); --percent-vs plots the change against one design instead of the values.\n\nExample:\n  qzs plot response results/default/runs.parquet --design 0 --design 7 --out response.png\n  qzs plot response results/default/runs.parquet --where theta0_deg=30,beta_s=0.9 --response max_acc_m_s2 --out acc.svg"
    )]
    Response(ResponseArgs),
    /// Natural frequencies f1..fN against k_h or β_s at the job's θ0, computed on the fly.
    #[command(
        long_about = "The deck's natural frequencies f1..fN (solver.modes of them) against k_h or β_s of the QZS supports at the job's θ0, computed on the fly on the linearized supports (docs/model.md §3), the walking band shaded.\n\nExample:\n  qzs plot frequencies --beta-s 0.1:1.2:111 --out frequencies.svg\n  qzs plot frequencies jobs/default.toml --set support.theta0_deg=30.0 --k-h 100000:2000000:191 --out frequencies-kh.png"
    )]
    Frequencies(FrequenciesArgs),
    /// Mid-span deflection and acceleration with running RMS, from `qzs simulate --out`.
    #[command(
        long_about = "Mid-span deflection and acceleration against time, with their running RMS (over [0, t], or the last --window seconds), from the time history `qzs simulate --out` writes (docs/output-schema.md); the walker's stepping off and leaving are marked.\n\nExample:\n  qzs simulate --set pedestrian.fp_hz=2.0 --out th.parquet\n  qzs plot history th.parquet --window 1 --out history.png"
    )]
    History(HistoryArgs),
    /// A design value (default worst_max_defl_m) over two axes of designs.parquet.
    #[command(
        long_about = "A design value (default worst_max_defl_m) over two grid axes of a sweep's designs.parquet, the other axes fixed with --fix (or at their value nearest the middle of their range); a comfort class column (comfort_class, crowd_comfort_class) in fixed CL1-CL4 colours, unstable and inadmissible designs marked.\n\nExample:\n  qzs plot heatmap results/default/designs.parquet --x theta0_deg --y beta_s --out heat.svg\n  qzs plot heatmap results/default/designs.parquet --x theta0_deg --y beta_s --fix lambda_n_s_per_m=19811 --value comfort_class --out class.svg"
    )]
    Heatmap(HeatmapArgs),
}

/// Output options common to every kind.
#[derive(clap::Args)]
struct Output {
    /// Output file: .svg or .png.
    #[arg(long, value_name = "FILE")]
    out: PathBuf,
    /// Width, px.
    #[arg(long, default_value_t = 1000)]
    width: u32,
    /// Height, px.
    #[arg(long, default_value_t = 600)]
    height: u32,
    /// Title instead of the default one.
    #[arg(long)]
    title: Option<String>,
}

#[derive(clap::Args)]
struct ResponseArgs {
    /// runs.parquet of a sweep.
    runs: PathBuf,
    /// A design id (repeatable): one curve each, in this order.
    #[arg(long = "design", value_name = "ID")]
    designs: Vec<u64>,
    /// Also the designs whose axis values match, e.g. `theta0_deg=30,beta_s=0.9` (repeatable).
    #[arg(long = "where", value_name = "AXIS=VALUE,...")]
    wheres: Vec<String>,
    /// Legend label of each curve, in order (default: the design id and its axis values).
    #[arg(long = "label", value_name = "TEXT")]
    labels: Vec<String>,
    /// Response column: max_defl_m, max_flex_m, max_acc_m_s2, rms_defl_m, rms_acc_m_s2, max_stroke_left_m, ...
    #[arg(long, default_value = "max_defl_m")]
    response: String,
    /// Plot the percent change against this design instead of the values.
    #[arg(long, value_name = "ID")]
    percent_vs: Option<u64>,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("range").required(true).args(["k_h", "beta_s"])))]
struct FrequenciesArgs {
    #[command(flatten)]
    job: JobArgs,
    /// Sweep k_h of the QZS supports, N/m: FROM:TO:COUNT (e.g. 100000:2000000:191).
    #[arg(long = "k-h", value_name = "FROM:TO:COUNT")]
    k_h: Option<String>,
    /// Sweep β_s of the QZS supports instead: FROM:TO:COUNT (e.g. 0.1:1.2:111).
    #[arg(long = "beta-s", value_name = "FROM:TO:COUNT")]
    beta_s: Option<String>,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
struct HistoryArgs {
    /// Time history written by `qzs simulate --out`.
    history: PathBuf,
    /// Running RMS over the last S seconds instead of over [0, t].
    #[arg(long, value_name = "S")]
    window: Option<f64>,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
struct HeatmapArgs {
    /// designs.parquet of a sweep.
    designs: PathBuf,
    /// Axis column along x, e.g. theta0_deg.
    #[arg(long)]
    x: String,
    /// Axis column along y, e.g. beta_s.
    #[arg(long)]
    y: String,
    /// Fix another axis, e.g. `lambda_n_s_per_m=19811` (repeatable or comma separated);
    /// an axis left open is fixed at its value nearest the middle of its range.
    #[arg(long = "fix", value_name = "AXIS=VALUE,...")]
    fix: Vec<String>,
    /// Column coloured: worst_max_defl_m, worst_max_acc_m_s2, f1_hz, ...; a comfort class column (comfort_class, crowd_comfort_class) in fixed CL1–CL4 colours
    #[arg(long, default_value = "worst_max_defl_m")]
    value: String,
    #[command(flatten)]
    output: Output,
}

/// Plot errors of the user's making exit 2.
fn plot_err(e: PlotError) -> anyhow::Error {
    if e.is_bad_input() {
        CliError::bad_input(e.to_string())
    } else {
        anyhow::Error::new(e)
    }
}

/// Parses `a=1,b=2` pairs (numbers) from repeated options.
fn pairs(option: &str, items: &[String]) -> anyhow::Result<Vec<(String, f64)>> {
    let mut out = Vec::new();
    for item in items {
        for part in item.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let parsed = part
                .split_once('=')
                .and_then(|(k, v)| Some((k.trim().to_string(), v.trim().parse::<f64>().ok()?)));
            match parsed {
                Some((k, v)) if !k.is_empty() && v.is_finite() => out.push((k, v)),
                _ => {
                    return Err(CliError::bad_input(format!(
                        "{option} {part}: allowed AXIS=NUMBER, e.g. theta0_deg=30"
                    )))
                }
            }
        }
    }
    Ok(out)
}

fn write<F: Figure>(figure: &F, output: &Output, what: &str) -> anyhow::Result<()> {
    let size = Size {
        width_px: output.width,
        height_px: output.height,
    };
    save(figure, &output.out, size).map_err(plot_err)?;
    println!(
        "wrote {} ({}×{} px): {what}",
        output.out.display(),
        output.width,
        output.height
    );
    Ok(())
}

/// Fails early (before any computing) on a bad output name or size.
fn check_output(output: &Output) -> anyhow::Result<()> {
    qzs_plot::Format::of(&output.out).map_err(plot_err)?;
    Size {
        width_px: output.width,
        height_px: output.height,
    }
    .check()
    .map_err(plot_err)?;
    Ok(())
}

fn read(path: &Path) -> anyhow::Result<Table> {
    Table::read(path).map_err(plot_err)
}

/// Runs `qzs plot`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.kind {
        Kind::Response(a) => run_response(a),
        Kind::Frequencies(a) => run_frequencies(a),
        Kind::History(a) => run_history(a),
        Kind::Heatmap(a) => run_heatmap(a),
    }
}

fn run_response(a: ResponseArgs) -> anyhow::Result<()> {
    check_output(&a.output)?;
    let runs = read(&a.runs)?;
    let mut designs = a.designs.clone();
    for w in &a.wheres {
        let conditions = pairs("--where", std::slice::from_ref(w))?;
        let found = response::select_where(&runs, &conditions).map_err(plot_err)?;
        if found.is_empty() {
            return Err(CliError::bad_input(format!(
                "--where {w}: no design in {} matches",
                a.runs.display()
            )));
        }
        designs.extend(found.into_iter().filter(|d| !a.designs.contains(d)));
    }
    let req = ResponseRequest {
        designs,
        labels: a.labels,
        response: a.response,
        percent_vs: a.percent_vs,
        title: a.output.title.clone(),
    };
    let chart = response::chart(&runs, &req).map_err(plot_err)?;
    write(&chart, &a.output, &format!("{} curves", chart.series.len()))
}

fn run_frequencies(a: FrequenciesArgs) -> anyhow::Result<()> {
    check_output(&a.output)?;
    let job = a.job.load()?;
    let (sweep, key, option, text) = match (&a.k_h, &a.beta_s) {
        (Some(t), None) => (Sweep::KhNPerM, "support.k_h_n_per_m", "--k-h", t),
        (None, Some(t)) => (Sweep::BetaS, "support.beta_s", "--beta-s", t),
        _ => return Err(CliError::bad_input("give one of --k-h or --beta-s")),
    };
    let range = Range::parse(option, text).map_err(plot_err)?;
    frequencies::check_qzs(&job.model).map_err(plot_err)?;
    let values = range.values();
    let models = values
        .iter()
        .map(|&v| job.model_with(&[(key.to_string(), AxisValue::Number(v))]))
        .collect::<Result<Vec<_>, _>>()?;
    let freqs = frequencies::compute(&models).map_err(plot_err)?;
    let chart = frequencies::chart_from(
        &job.model,
        sweep,
        &values,
        &freqs,
        a.output.title.as_deref(),
    )
    .map_err(plot_err)?;
    write(
        &chart,
        &a.output,
        &format!("{} modes at {} values", chart.series.len(), values.len()),
    )
}

fn run_history(a: HistoryArgs) -> anyhow::Result<()> {
    check_output(&a.output)?;
    let table = read(&a.history)?;
    let how = a.window.map_or(Rms::Cumulative, Rms::Window);
    let panels = history::panels(&table, how, a.output.title.as_deref()).map_err(plot_err)?;
    write(&panels, &a.output, &format!("{} samples", table.rows))
}

fn run_heatmap(a: HeatmapArgs) -> anyhow::Result<()> {
    check_output(&a.output)?;
    let designs = read(&a.designs)?;
    let req = HeatRequest {
        x: a.x,
        y: a.y,
        value: a.value,
        fix: pairs("--fix", &a.fix)?,
        title: a.output.title.clone(),
    };
    let (map, auto) = heatmap::build(&designs, &req).map_err(plot_err)?;
    for (axis, v) in &auto {
        eprintln!("note: {axis} not fixed; using {v} (the value nearest the middle); choose with --fix {axis}=VALUE");
    }
    write(
        &map,
        &a.output,
        &format!("{}×{} cells", map.xs.len(), map.ys.len()),
    )
}
