//! `qzs modes`: static results and natural frequencies of one design.
//!
//! JSON output: non-finite numbers (NaN: not applicable or not computed, e.g.
//! β_s of a linear support; ±inf: k_lin of a rigid support) are written as
//! `null`, since JSON has no NaN or infinity.

use qzs_job::Job;
use qzs_solver::{Design, Statics, SupportStatics};
use serde_json::{Map, Value};
use std::path::PathBuf;

/// The job arguments shared by `modes` and `simulate`.
#[derive(clap::Args)]
pub struct JobArgs {
    /// Job file (TOML, format version 1); without it, the built-in default job (the study's footbridge, crowd check TC2).
    pub job: Option<PathBuf>,
    /// Override a job key, TOML value syntax (repeatable, applied in order): `--set support.kind="rigid"`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
}

impl JobArgs {
    /// Reads and validates the job (bad input: exit 2).
    pub fn load(&self) -> anyhow::Result<Job> {
        let job = match &self.job {
            Some(path) => Job::from_path(path, &self.sets)?,
            None => Job::parse(qzs_job::DEFAULT_JOB_TEXT, &self.sets)?,
        };
        // `[optimize]` is part of the job (and of its hash) for every command: a typo in it
        // is bad input for a sweep too, not a silent change of the job.
        if let Some(t) = job.optimize_table() {
            qzs_optimize::config::OptimizeConfig::parse(Some(t))
                .map_err(|e| crate::exit::CliError::bad_input(format!("[optimize]: {e}")))?;
        }
        Ok(job)
    }
}

/// The job and the output folder of `sweep` and `optimize`, each of which continues a folder
/// that holds the same job; each command words the help of `--out` for itself (`mut_arg`).
#[derive(clap::Args)]
pub struct JobOutArgs {
    #[command(flatten)]
    pub job: JobArgs,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// Refuses a `--set` of a key that every design of a sweep or a search replaces (`varied`:
/// its grid axes, or its variables and pacing frequencies; `source` words where a key's
/// values come from and where to change them): the override would change the job's hash
/// and no result (bad input, exit 2).
pub fn refuse_replaced_sets<'a>(
    job: &Job,
    varied: impl IntoIterator<Item = &'a str>,
    source: impl Fn(&str) -> (String, String),
) -> anyhow::Result<()> {
    match job.set_replaced_by(varied) {
        Some((arg, key)) => {
            let (from, change) = source(&key);
            Err(crate::exit::CliError::bad_input(format!(
                "--set {arg}: every design takes this value from {from}, so the override \
                 would change nothing but the job's hash; drop it, and to vary the value \
                 change {change}"
            )))
        }
        None => Ok(()),
    }
}

/// Arguments of `qzs modes` and `qzs crowd`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub(crate) job: JobArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// Runs `qzs modes`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job.load()?;
    let design = Design::new(&job.model)?;
    let st = design.statics();
    if args.json {
        let mut obj = statics_json(st);
        obj.insert("job_hash".into(), Value::String(job.hash()));
        println!("{}", Value::Object(obj));
    } else {
        print!("{}", statics_text(st));
    }
    Ok(())
}

/// A JSON number, or `null` for NaN and ±inf.
pub(crate) fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// The static results as flat JSON fields (see the module doc for non-finite values).
///
/// Top-level `k_v_n_per_m`, `k_h_n_per_m`, `beta_s` and `static_load_n` are the left support's
/// (the ends are equal unless `[support.left]`/`[support.right]` differ); every per-end field is
/// also given as `<name>_left...` / `<name>_right...`. The flags `equilibrium_found`, `stable`
/// and `admissible` hold for both ends, `negative_stiffness_in_stroke` for either.
pub(crate) fn statics_json(st: &Statics) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("status".into(), Value::String(st.status.name().into()));
    o.insert("modes".into(), Value::from(st.frequencies_hz.len()));
    o.insert(
        "frequencies_hz".into(),
        Value::Array(st.frequencies_hz.iter().map(|f| num(*f)).collect()),
    );
    o.insert("k_v_n_per_m".into(), num(st.left.k_v_n_per_m));
    o.insert("k_h_n_per_m".into(), num(st.left.k_h_n_per_m));
    o.insert("beta_s".into(), num(st.left.beta_s));
    o.insert("static_load_n".into(), num(st.left.static_load_n));
    let (l, r) = (&st.left, &st.right);
    o.insert(
        "equilibrium_found".into(),
        Value::Bool(l.equilibrium_found && r.equilibrium_found),
    );
    o.insert("stable".into(), Value::Bool(l.stable && r.stable));
    o.insert(
        "negative_stiffness_in_stroke".into(),
        Value::Bool(l.negative_stiffness_in_stroke || r.negative_stiffness_in_stroke),
    );
    o.insert(
        "admissible".into(),
        Value::Bool(l.admissible && r.admissible),
    );
    for (side, s) in [("left", l), ("right", r)] {
        support_json(&mut o, side, s);
    }
    o
}

fn support_json(o: &mut Map<String, Value>, side: &str, s: &SupportStatics) {
    o.insert(format!("kind_{side}"), Value::String(s.kind.name().into()));
    o.insert(format!("k_v_{side}_n_per_m"), num(s.k_v_n_per_m));
    o.insert(format!("k_h_{side}_n_per_m"), num(s.k_h_n_per_m));
    o.insert(format!("beta_s_{side}"), num(s.beta_s));
    o.insert(format!("static_load_{side}_n"), num(s.static_load_n));
    o.insert(format!("z_s_{side}_m"), num(s.z_s_m));
    o.insert(format!("k_lin_{side}_n_per_m"), num(s.k_lin_n_per_m));
    o.insert(
        format!("equilibrium_found_{side}"),
        Value::Bool(s.equilibrium_found),
    );
    o.insert(format!("stable_{side}"), Value::Bool(s.stable));
    o.insert(
        format!("negative_stiffness_in_stroke_{side}"),
        Value::Bool(s.negative_stiffness_in_stroke),
    );
    o.insert(format!("admissible_{side}"), Value::Bool(s.admissible));
    o.insert(format!("stroke_down_{side}_m"), num(s.stroke_down_m));
    o.insert(format!("stroke_up_{side}_m"), num(s.stroke_up_m));
}

/// A number scaled for display, or `-` when not applicable.
pub(crate) fn show(x: f64, scale: f64, decimals: usize) -> String {
    if x.is_nan() {
        "-".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{:.*}", decimals, x * scale)
    }
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.to_string()
}

/// A support's stroke down and up, mm.
pub(crate) fn stroke(s: &SupportStatics) -> String {
    format!(
        "{} / {}",
        show(s.stroke_down_m, 1e3, 1),
        show(s.stroke_up_m, 1e3, 1)
    )
}

/// A text table of the two supports: a row is a name and its value at each end.
pub(crate) struct EndsTable<'a> {
    out: &'a mut String,
    ends: [&'a SupportStatics; 2],
}

impl<'a> EndsTable<'a> {
    /// Writes the header (`heading`, `left`, `right`) to `out`.
    pub(crate) fn new(out: &'a mut String, heading: &str, statics: &'a Statics) -> EndsTable<'a> {
        out.push_str(&format!("{heading:<34} {:>14} {:>14}\n", "left", "right"));
        EndsTable {
            out,
            ends: [&statics.left, &statics.right],
        }
    }

    /// A row of what `value` gives at each end (0 left, 1 right).
    pub(crate) fn row(&mut self, name: &str, value: impl Fn(usize, &SupportStatics) -> String) {
        let [a, b] = [0, 1].map(|i| value(i, self.ends[i]));
        self.out.push_str(&format!("{name:<34} {a:>14} {b:>14}\n"));
    }
}

/// The static results as a readable table with units.
pub(crate) fn statics_text(st: &Statics) -> String {
    let mut out = String::new();
    out.push_str(&format!("design status: {}\n", st.status));
    let mut t = EndsTable::new(&mut out, "support", st);
    t.row("kind", |_, s| s.kind.name().into());
    t.row("k_v, kN/m", |_, s| show(s.k_v_n_per_m, 1e-3, 3));
    t.row("k_h, kN/m", |_, s| show(s.k_h_n_per_m, 1e-3, 3));
    t.row("beta_s (-)", |_, s| show(s.beta_s, 1.0, 4));
    t.row("static load S, kN", |_, s| show(s.static_load_n, 1e-3, 3));
    t.row("static travel z_s, mm", |_, s| show(s.z_s_m, 1e3, 3));
    t.row("k_lin = P'(z_s), kN/m", |_, s| {
        show(s.k_lin_n_per_m, 1e-3, 3)
    });
    t.row("equilibrium found", |_, s| yes_no(s.equilibrium_found));
    t.row("stable", |_, s| yes_no(s.stable));
    t.row("negative stiffness in stroke", |_, s| {
        yes_no(s.negative_stiffness_in_stroke)
    });
    t.row("beta_s admissible", |_, s| yes_no(s.admissible));
    t.row("stroke down / up, mm", |_, s| stroke(s));
    if st.frequencies_hz.is_empty() {
        out.push_str("natural frequencies: not computed (design not integrable)\n");
    } else {
        out.push_str("natural frequencies on the linearized supports:\n");
        for (i, f) in st.frequencies_hz.iter().enumerate() {
            out.push_str(&format!("  f{:<3} {:>12} Hz\n", i + 1, show(*f, 1.0, 6)));
        }
    }
    out
}
