//! Job files of qzs: the TOML format version 1 (docs/job-reference.md), `--set` overrides, validation with clear errors, the sweep
//! grid, the optimizer section and the canonical hash.
//!
//! A job is resolved in layers: the defaults (docs/model.md), the file, then the
//! `--set dotted.key=value` overrides in the order given, and, per design,
//! the grid values. Alternatives (`pedestrian.step_length_m` /
//! `pedestrian.speed_m_per_s`, `support.beta_s` / `support.k_h_n_per_m`,
//! `crowd.traffic_class` / `crowd.density_p_per_m2`) replace each other across
//! layers; both in one layer is an error.
//!
//! ```
//! use qzs_job::Job;
//! let sets = vec!["support.k_h_n_per_m=4e5".to_string()];
//! let job = Job::parse("[support]\ntheta0_deg = 30.0\nbeta_s = 0.9\n", &sets)?;
//! assert_eq!(job.model.left.theta0_rad, 30f64.to_radians());
//! assert_eq!(job.model.left.k_h, qzs_solver::HorizontalStiffness::Value(4e5));
//! assert_eq!(job.grid.design_count(), 23 * 31 * 26); // the study's grid
//! assert_eq!(job.hash().len(), 64);
//! # Ok::<(), qzs_job::JobError>(())
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod grid;
mod keys;
pub mod objectives;

pub use grid::{Axis, AxisValue, Grid};

use keys::{set_field, unknown, End, Field, Settings, SupportSettings};
use qzs_solver::{HorizontalStiffness, Model, SolverError, Speed, Transfer, VerticalStiffness};
use sha2::{Digest, Sha256};
use std::path::Path;
use thiserror::Error;
use toml::{Table, Value};

/// The text of the built-in default job: the study's footbridge and grid (an empty file)
/// with the crowd check of traffic class TC2 (docs/model.md §4b).
pub const DEFAULT_JOB_TEXT: &str = "[crowd]\ntraffic_class = \"TC2\"\n";

/// The dotted key of the pacing-frequency axis.
pub const FP_KEY: &str = "pedestrian.fp_hz";

/// Errors in a job: every variant is "bad input" (exit code 2).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum JobError {
    /// Any other invalid job content; `key` is the dotted key, `value` the offending text, `allowed` what is allowed.
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        /// Dotted key (e.g. `support.theta0_deg`).
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// A key or section the job format does not have.
    #[error("unknown key {key}{}", match suggestion {
        Some(s) => format!("; did you mean {s}?"),
        None => "; the sections are [bridge], [pedestrian], [support] ([support.left], [support.right]), [solver], [crowd], [grid], [optimize], [reduce]".to_string(),
    })]
    UnknownKey {
        /// The dotted key as written.
        key: String,
        /// The nearest known key, if one is near.
        suggestion: Option<String>,
    },
    /// A key of an older engine that a new one replaced.
    #[error("{key} is gone since engine {since}: use {replacement} ({note})")]
    Replaced {
        /// The old dotted key as written.
        key: String,
        /// The key that replaces it.
        replacement: String,
        /// The engine version that replaced it.
        since: String,
        /// What the new key means and takes.
        note: String,
    },
    /// A value of the wrong type.
    #[error("{key} = {found}: expected {expected}")]
    WrongType {
        /// Dotted key.
        key: String,
        /// What the key takes.
        expected: String,
        /// The value as written.
        found: String,
    },
    /// A value outside its allowed range.
    #[error("{key} = {value}: allowed {allowed}")]
    OutOfRange {
        /// Dotted key.
        key: String,
        /// The value.
        value: String,
        /// What is allowed (with the unit).
        allowed: String,
    },
    /// Two alternative keys given together.
    #[error("{a} and {b} are alternatives: give one of the two, not both")]
    Conflict {
        /// The key given first.
        a: String,
        /// The key given second.
        b: String,
    },
    /// A grid axis without values.
    #[error("grid axis \"{key}\" has no values")]
    EmptyAxis {
        /// The axis key.
        key: String,
    },
    /// A malformed grid axis.
    #[error("grid axis \"{key}\": {message}")]
    BadAxis {
        /// The axis key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A malformed `--set` argument.
    #[error("--set {arg}: {message}")]
    BadSet {
        /// The argument as given.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// The job text is not valid TOML.
    #[error("{origin} is not valid TOML: {message}")]
    Syntax {
        /// Where the text came from (a path, or "job text").
        origin: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// The job file could not be read.
    #[error("cannot read job file {path}: {message}")]
    Io {
        /// The path as given.
        path: String,
        /// The system's message.
        message: String,
    },
}

impl From<SolverError> for JobError {
    fn from(e: SolverError) -> JobError {
        match e {
            SolverError::InvalidInput {
                name,
                value,
                allowed,
            } => JobError::OutOfRange {
                key: name,
                value: keys::fmt_num(value),
                allowed,
            },
            other => JobError::Invalid {
                key: "model".to_string(),
                value: String::new(),
                allowed: other.to_string(),
            },
        }
    }
}

/// Whether a dotted job key takes any number of a range (a variable an optimizer can
/// move continuously), or `None` for a key the job format does not have. Integer keys
/// (`support.bars`, `solver.modes`, `pedestrian.harmonics`), text keys and list keys
/// give `Some(false)`.
pub fn is_continuous_key(key: &str) -> Option<bool> {
    Field::lookup(key).map(Field::is_continuous)
}

/// The dotted key of the sweep's Pareto objectives.
pub const REDUCE_PARETO_KEY: &str = "reduce.pareto";

/// Parses `[reduce] pareto`: a list of objective names (checked later, with the whole job).
fn parse_pareto(v: &Value) -> Result<Vec<String>, JobError> {
    let bad = || JobError::Invalid {
        key: REDUCE_PARETO_KEY.to_string(),
        value: v.to_string(),
        allowed: format!(
            "a list of 1 to {} objective names out of {}",
            objectives::MAX_OBJECTIVES,
            objectives::names_text()
        ),
    };
    let a = v.as_array().ok_or_else(bad)?;
    a.iter()
        .map(|x| x.as_str().map(str::to_string).ok_or_else(bad))
        .collect()
}

/// A parsed, validated job.
#[derive(Debug, Clone)]
pub struct Job {
    /// The base model (file + `--set` overrides), without grid values applied.
    pub model: Model,
    /// The grid (`[grid]`, or the study's default grid when the job has none).
    pub grid: Grid,
    /// The crowd check of the base job (`[crowd]` and `bridge.width_m`), if it has `[crowd]`;
    /// a design may also get one from a `crowd.*` grid axis (see [`Job::design_crowd`]).
    pub crowd: Option<qzs_solver::crowd::Crowd>,
    settings: Settings,
    optimize: Option<Table>,
    reduce_pareto: Vec<String>,
    source: String,
    /// The `--set` overrides of model keys, as given (argument, field), so that a command
    /// whose designs replace keys can refuse an override it would silently drop.
    sets: Vec<(String, Field)>,
}

impl PartialEq for Job {
    /// Jobs are equal when they resolve to the same settings, grid and `[optimize]` (the source text aside).
    fn eq(&self, other: &Job) -> bool {
        self.settings == other.settings
            && self.grid == other.grid
            && self.optimize == other.optimize
            && self.reduce_pareto == other.reduce_pareto
    }
}

/// Alternatives given in one layer: both keys of a pair in the same layer is an error.
#[derive(Default)]
struct Layer {
    given: Vec<(Field, String)>,
}

impl Layer {
    fn apply(
        &mut self,
        s: &mut Settings,
        field: Field,
        key: &str,
        v: &Value,
    ) -> Result<(), JobError> {
        set_field(s, field, key, v)?;
        if let Some(alt) = field.alternative() {
            if let Some((_, a)) = self.given.iter().find(|(f, _)| *f == alt) {
                return Err(JobError::Conflict {
                    a: a.clone(),
                    b: key.to_string(),
                });
            }
            self.given.push((field, key.to_string()));
        }
        Ok(())
    }
}

fn expect_table<'a>(key: &str, v: &'a Value) -> Result<&'a Table, JobError> {
    v.as_table().ok_or_else(|| JobError::WrongType {
        key: key.to_string(),
        expected: format!("a table [{key}]"),
        found: v.to_string(),
    })
}

/// Applies the keys of one section table (`bridge`, `support.left`, ...) as one layer.
fn apply_section(
    s: &mut Settings,
    layer: &mut Layer,
    section: &str,
    t: &Table,
) -> Result<(), JobError> {
    for (k, v) in t {
        let key = format!("{section}.{k}");
        if section == "support" && (k == "left" || k == "right") {
            continue;
        }
        let field = Field::lookup(&key).ok_or_else(|| unknown(&key))?;
        layer.apply(s, field, &key, v)?;
    }
    Ok(())
}

/// Parses a `--set` value: TOML value syntax; a bare word (`rigid`, `analytic`) is taken as a string.
fn parse_set_value(arg: &str, raw: &str) -> Result<Value, JobError> {
    let raw = raw.trim();
    match raw.parse::<Value>() {
        Ok(v) => Ok(v),
        Err(e) => {
            let bare = !raw.is_empty()
                && raw.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                && raw
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if bare {
                Ok(Value::String(raw.to_string()))
            } else {
                Err(JobError::BadSet {
                    arg: arg.to_string(),
                    message: format!(
                        "the value is not TOML ({}); strings need quotes: key=\"text\"",
                        e.message()
                    ),
                })
            }
        }
    }
}

/// Inserts `v` at the dotted path `path` of a raw table, creating tables on the way.
/// The parts of a dotted key as TOML reads it, so that `--set` takes the file's quoted
/// parts too: `optimize.variables."support.theta0_deg"` is three parts.
fn toml_key_path(arg: &str, key: &str) -> Result<Vec<String>, JobError> {
    let bad = |message: String| JobError::BadSet {
        arg: arg.to_string(),
        message,
    };
    let t: Table = format!("{key} = 0").parse().map_err(|e: toml::de::Error| {
        bad(format!("`{key}` is not a dotted TOML key: {}", e.message()))
    })?;
    let mut path = Vec::new();
    let mut cur = &t;
    loop {
        let (k, v) = cur.iter().next().expect("one key was parsed");
        path.push(k.clone());
        match v {
            Value::Table(inner) => cur = inner,
            _ => return Ok(path),
        }
    }
}

fn insert_path(t: &mut Table, arg: &str, path: &[&str], v: Value) -> Result<(), JobError> {
    let (last, init) = path.split_last().expect("non-empty path");
    let mut cur = t;
    for p in init {
        let entry = cur
            .entry(p.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| JobError::BadSet {
            arg: arg.to_string(),
            message: format!("`{p}` is not a table"),
        })?;
    }
    cur.insert(last.to_string(), v);
    Ok(())
}

/// Sorts the keys of a table, recursively (tables inside arrays too).
fn sorted(t: &Table) -> Table {
    fn sort_value(v: &Value) -> Value {
        match v {
            Value::Table(t) => Value::Table(sorted(t)),
            Value::Array(a) => Value::Array(a.iter().map(sort_value).collect()),
            v => v.clone(),
        }
    }
    let mut keys: Vec<&String> = t.keys().collect();
    keys.sort();
    keys.into_iter()
        .map(|k| (k.clone(), sort_value(&t[k])))
        .collect()
}

fn float(x: f64) -> Value {
    Value::Float(x)
}

fn support_table(s: &SupportSettings) -> Table {
    let mut t = Table::new();
    t.insert(
        "admissible_beta_s".into(),
        Value::Array(
            s.model
                .admissible_beta_s
                .iter()
                .map(|x| float(*x))
                .collect(),
        ),
    );
    t.insert("bar_length_m".into(), float(s.model.bar_length_m));
    t.insert("bars".into(), Value::Integer(i64::from(s.model.bars)));
    match s.model.k_h {
        HorizontalStiffness::BetaS(b) => t.insert("beta_s".into(), float(b)),
        HorizontalStiffness::Value(k) => t.insert("k_h_n_per_m".into(), float(k)),
    };
    t.insert(
        "k_v_n_per_m".into(),
        match s.model.k_v {
            VerticalStiffness::Analytic => Value::String("analytic".into()),
            VerticalStiffness::Value(k) => float(k),
        },
    );
    t.insert("kind".into(), Value::String(s.model.kind.name().into()));
    t.insert("lambda_n_s_per_m".into(), float(s.model.lambda_n_s_per_m));
    if let Some(x) = s.model.static_load_n {
        t.insert("static_load_n".into(), float(x));
    }
    if let Some(x) = s.model.stroke_limit_m {
        t.insert("stroke_limit_m".into(), float(x));
    }
    t.insert("theta0_deg".into(), float(s.theta0_deg));
    sorted(&t)
}

impl Job {
    /// Parses a job from TOML text with `--set key=value` overrides applied on top.
    ///
    /// Every key, type and range is checked; the first problem is returned.
    pub fn parse(text: &str, sets: &[String]) -> Result<Job, JobError> {
        Job::parse_from(text, sets, "job text")
    }

    /// Reads and parses a job file (see [`Job::parse`]).
    pub fn from_path(path: &Path, sets: &[String]) -> Result<Job, JobError> {
        let text = std::fs::read_to_string(path).map_err(|e| JobError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Job::parse_from(&text, sets, &path.display().to_string())
    }

    fn parse_from(text: &str, sets: &[String], origin: &str) -> Result<Job, JobError> {
        let table: Table = text
            .parse()
            .map_err(|e: toml::de::Error| JobError::Syntax {
                origin: origin.to_string(),
                message: e.to_string().trim_end().to_string(),
            })?;
        let mut s = Settings::default();
        let mut grid_table = None;
        let mut optimize = None;
        let mut reduce_pareto = None;

        // Layer 1: the file.
        let mut layer = Layer::default();
        for (section, v) in &table {
            match section.as_str() {
                "bridge" | "pedestrian" | "solver" => {
                    apply_section(&mut s, &mut layer, section, expect_table(section, v)?)?
                }
                "crowd" => {
                    // The section's presence turns the check on, with no key given too.
                    let t = expect_table(section, v)?;
                    s.crowd.get_or_insert_with(Default::default);
                    apply_section(&mut s, &mut layer, section, t)?
                }
                "support" => {
                    let t = expect_table(section, v)?;
                    apply_section(&mut s, &mut layer, "support", t)?;
                    for end in ["left", "right"] {
                        if let Some(e) = t.get(end) {
                            let name = format!("support.{end}");
                            apply_section(&mut s, &mut layer, &name, expect_table(&name, e)?)?;
                        }
                    }
                }
                "grid" => grid_table = Some(expect_table(section, v)?.clone()),
                "optimize" => optimize = Some(expect_table(section, v)?.clone()),
                "reduce" => {
                    for (k, x) in expect_table(section, v)? {
                        match k.as_str() {
                            "pareto" => reduce_pareto = Some(parse_pareto(x)?),
                            _ => return Err(unknown(&format!("reduce.{k}"))),
                        }
                    }
                }
                other => return Err(unknown(other)),
            }
        }

        // Layer 2: --set, in the order given.
        let mut layer = Layer::default();
        let mut model_sets = Vec::new();
        for arg in sets {
            let (key, raw) = arg.split_once('=').ok_or_else(|| JobError::BadSet {
                arg: arg.clone(),
                message: "expected dotted.key=value".to_string(),
            })?;
            let key = key.trim();
            let v = parse_set_value(arg, raw)?;
            if key.starts_with("optimize.") {
                let path = toml_key_path(arg, key)?;
                let path: Vec<&str> = path[1..].iter().map(String::as_str).collect();
                insert_path(optimize.get_or_insert_with(Table::new), arg, &path, v)?;
                continue;
            }
            if key == "reduce.pareto" {
                reduce_pareto = Some(parse_pareto(&v)?);
                continue;
            }
            if key == "grid" || key.starts_with("grid.") {
                return Err(JobError::BadSet {
                    arg: arg.clone(),
                    message: "grid axes are set in the job file's [grid], not with --set"
                        .to_string(),
                });
            }
            let field = Field::lookup(key).ok_or_else(|| unknown(key))?;
            layer.apply(&mut s, field, key, &v)?;
            model_sets.push((arg.clone(), field));
        }

        keys::validate(&s)?;
        if let Some(names) = &reduce_pareto {
            objectives::validate(REDUCE_PARETO_KEY, names, 1)?;
        }
        let reduce_pareto = reduce_pareto.unwrap_or_default();
        // An empty [optimize] is the same job as none.
        let optimize = optimize.filter(|t| !t.is_empty());
        let grid = match &grid_table {
            Some(t) => Grid::parse(t, &s)?,
            None => Grid::study_default(),
        };
        // A support-kind axis makes other keys relevant: check the base under every kind.
        for axis in &grid.axes {
            if let Some(f @ Field::Support(_, keys::SupportField::Kind)) = Field::lookup(&axis.key)
            {
                for value in &axis.values {
                    let mut t = s.clone();
                    set_field(&mut t, f, &axis.key, &value.to_toml())?;
                    keys::validate(&t)?;
                }
            }
        }
        let model = s.to_model();
        qzs_solver::validate(&model)?;
        let crowd = s.to_crowd();
        if reduce_pareto.iter().any(|n| objectives::needs_crowd(n)) {
            let value = format!("{reduce_pareto:?}");
            if crowd.is_none() {
                return Err(objectives::crowd_needed(REDUCE_PARETO_KEY, &value));
            }
            if let Some(a) = grid.axes.iter().find(|a| a.key.starts_with("crowd.")) {
                return Err(JobError::Invalid {
                    key: REDUCE_PARETO_KEY.into(),
                    value,
                    allowed: format!(
                        "objectives under one crowd: with the grid axis {:?} the front would \
                         rank load cases against each other; sweep each crowd in its own job, \
                         or drop {}",
                        a.key,
                        objectives::CROWD_MAX_ACC
                    ),
                });
            }
        }
        Ok(Job {
            model,
            grid,
            crowd,
            settings: s,
            optimize,
            reduce_pareto,
            source: text.to_string(),
            sets: model_sets,
        })
    }

    /// The first `--set` override that every design replaces, with the key that replaces
    /// it: among `varied` (a sweep's grid axes, the optimizer's variables) the same key,
    /// its alternative (`support.beta_s` replaces `support.k_h_n_per_m`), or for a
    /// `support.*` override, axes that cover each end it sets. Such an override changes
    /// the job's hash and no result, so a sweep or a search refuses it.
    pub fn set_replaced_by<'a>(
        &self,
        varied: impl IntoIterator<Item = &'a str>,
    ) -> Option<(&str, String)> {
        let varied: Vec<(Field, &str)> = varied
            .into_iter()
            .filter_map(|k| Field::lookup(k).map(|f| (f, k)))
            .collect();
        let same = |a: Field, b: Field| a == b || a.alternative() == Some(b);
        self.sets.iter().find_map(|(arg, field)| {
            let by = |f: Field| varied.iter().find(|(v, _)| same(*v, f)).map(|(_, k)| *k);
            let replaced = match *field {
                Field::Support(end, f) => {
                    let at = |e: End| {
                        by(Field::Support(e, f)).or_else(|| by(Field::Support(End::Both, f)))
                    };
                    match end {
                        End::Both => {
                            by(*field).or_else(|| at(End::Left).zip(at(End::Right)).map(|(l, _)| l))
                        }
                        e => at(e),
                    }
                }
                f => by(f),
            };
            replaced.map(|k| (arg.as_str(), k.to_string()))
        })
    }

    /// The built-in default job ([`DEFAULT_JOB_TEXT`]: the study's footbridge and grid with
    /// the crowd check of TC2).
    pub fn default_job() -> Job {
        Job::parse(DEFAULT_JOB_TEXT, &[]).expect("the default job is valid")
    }

    /// The model defaults in force, as TOML text (every file's `model_defaults`
    /// metadata): the canonical text of a job that sets nothing, without its grid; the
    /// sections a job adds on purpose (`[crowd]`, `[optimize]`, `[reduce]`) are not
    /// defaults.
    pub fn model_defaults_text() -> String {
        let job = Job::parse("", &[]).expect("the empty job is valid");
        let mut t: Table = job
            .canonical_text()
            .parse()
            .expect("canonical text is TOML");
        t.remove("grid");
        toml::to_string(&t).expect("a TOML table serializes")
    }

    /// Whether the crowd check runs in a sweep of this job: it has `[crowd]` (or sets a
    /// `crowd.*` key) or a `crowd.*` grid axis.
    pub fn has_crowd(&self) -> bool {
        self.crowd.is_some() || self.grid.axes.iter().any(|a| a.key.starts_with("crowd."))
    }

    /// The job's crowd, or without `[crowd]` the default one (TC2) on the job's deck width.
    pub fn crowd_or_default(&self) -> qzs_solver::crowd::Crowd {
        self.crowd.clone().unwrap_or(qzs_solver::crowd::Crowd {
            width_m: self.settings.width_m,
            ..Default::default()
        })
    }

    /// The crowd of design `design_id` (base crowd with that design's axis values applied),
    /// `None` when the job has no crowd check.
    pub fn design_crowd(
        &self,
        design_id: u64,
    ) -> Result<Option<qzs_solver::crowd::Crowd>, JobError> {
        Ok(self
            .settings_with(&self.grid.design_point(design_id))?
            .to_crowd())
    }

    /// The crowd with dotted-key values applied on top (as [`Job::model_with`]).
    pub fn crowd_with(
        &self,
        values: &[(String, AxisValue)],
    ) -> Result<Option<qzs_solver::crowd::Crowd>, JobError> {
        let v: Vec<(&str, &AxisValue)> = values.iter().map(|(k, v)| (k.as_str(), v)).collect();
        Ok(self.settings_with(&v)?.to_crowd())
    }

    /// The original job text (empty for the default job).
    pub fn source_text(&self) -> &str {
        &self.source
    }

    /// The raw `[optimize]` section (with `--set optimize.*` applied), unvalidated: qzs-optimize owns it.
    pub fn optimize_table(&self) -> Option<&Table> {
        self.optimize.as_ref()
    }

    /// The objectives of the sweep's Pareto flags (`[reduce] pareto`), empty when not asked for.
    pub fn reduce_pareto(&self) -> &[String] {
        &self.reduce_pareto
    }

    /// The canonical text of the job: every key with its effective value (defaults included) in sorted
    /// key order, both supports spelled out, the grid axes as explicit lists in declared order and
    /// `[optimize]` raw (sorted). Formatting, comments, key order and spelled-out defaults do not
    /// change it, and parsing it gives an equal job.
    pub fn canonical_text(&self) -> String {
        let s = &self.settings;
        let mut root = Table::new();

        let b = &s.bridge;
        let mut t: Table = [
            ("bending_stiffness_n_m2", b.bending_stiffness_n_m2),
            ("damping_ratio", b.damping_ratio),
            ("gravity_m_per_s2", b.gravity_m_per_s2),
            ("length_m", b.length_m),
            ("mass_per_length_kg_per_m", b.mass_per_length_kg_per_m),
        ]
        .into_iter()
        .map(|(k, x)| (k.to_string(), float(x)))
        .collect();
        // Only the crowd check uses the width: written with [crowd] or when not the
        // default, so that the jobs of engines before it keep their hashes.
        if s.crowd.is_some() || s.width_m != keys::DEFAULT_WIDTH_M {
            t.insert("width_m".into(), float(s.width_m));
        }
        root.insert("bridge".into(), Value::Table(sorted(&t)));

        if let Some(c) = &s.crowd {
            let mut t = Table::new();
            match c.density {
                qzs_solver::crowd::CrowdDensity::Class(k) => {
                    t.insert("traffic_class".into(), Value::String(k.name().into()))
                }
                qzs_solver::crowd::CrowdDensity::PerM2(d) => {
                    t.insert("density_p_per_m2".into(), float(d))
                }
            };
            t.insert("duration_s".into(), float(c.duration_s));
            t.insert("mass_kg".into(), float(c.mass_kg));
            root.insert("crowd".into(), Value::Table(sorted(&t)));
        }

        let mut g = Table::new();
        for axis in &self.grid.axes {
            let int = Field::lookup(&axis.key).is_some_and(Field::is_integer);
            let values = axis
                .values
                .iter()
                .map(|v| match v {
                    AxisValue::Number(x) if int => Value::Integer(*x as i64),
                    v => v.to_toml(),
                })
                .collect();
            g.insert(axis.key.clone(), Value::Array(values));
        }
        root.insert("grid".into(), Value::Table(g));

        if let Some(o) = &self.optimize {
            root.insert("optimize".into(), Value::Table(sorted(o)));
        }

        if !self.reduce_pareto.is_empty() {
            let mut t = Table::new();
            t.insert(
                "pareto".into(),
                Value::Array(
                    self.reduce_pareto
                        .iter()
                        .map(|n| Value::String(n.clone()))
                        .collect(),
                ),
            );
            root.insert("reduce".into(), Value::Table(t));
        }

        let p = &s.pedestrian;
        let mut t = Table::new();
        t.insert("fp_hz".into(), float(p.fp_hz));
        t.insert("harmonics".into(), Value::Integer(i64::from(p.harmonics)));
        t.insert(
            "load_model".into(),
            Value::String(p.load_model.name().into()),
        );
        t.insert("mass_kg".into(), float(p.mass_kg));
        t.insert(
            "phases_rad".into(),
            Value::Array(p.phases_rad.iter().map(|x| float(*x)).collect()),
        );
        match p.speed {
            Speed::Constant(v) => t.insert("speed_m_per_s".into(), float(v)),
            Speed::StepLength(l) => t.insert("step_length_m".into(), float(l)),
        };
        t.insert("tail_s".into(), float(p.tail_s));
        t.insert(
            "transfer_s".into(),
            match p.transfer {
                Transfer::Step => Value::String("step".into()),
                Transfer::Seconds(x) => float(x),
            },
        );
        root.insert("pedestrian".into(), Value::Table(sorted(&t)));

        let mut t = Table::new();
        t.insert("modes".into(), Value::Integer(s.solver.modes as i64));
        t.insert("rtol".into(), float(s.solver.rtol));
        root.insert("solver".into(), Value::Table(t));

        let mut t = Table::new();
        t.insert("left".into(), Value::Table(support_table(&s.left)));
        t.insert("right".into(), Value::Table(support_table(&s.right)));
        root.insert("support".into(), Value::Table(t));

        toml::to_string(&root).expect("a table of finite values serializes")
    }

    /// SHA-256 hex (64 lowercase digits) of `canonical_text()`.
    pub fn hash(&self) -> String {
        let digest = Sha256::digest(self.canonical_text().as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The model of design `design_id` (base model with that design's axis values applied; f_p untouched).
    pub fn design_model(&self, design_id: u64) -> Result<Model, JobError> {
        self.apply_values(&self.grid.design_point(design_id))
    }

    /// The base model with dotted-key values applied on top (one layer: alternatives replace the base's,
    /// both alternatives among `values` is an error; `support.*` values before `support.left.*`/`right.*`).
    /// Ranges are checked.
    pub fn model_with(&self, values: &[(String, AxisValue)]) -> Result<Model, JobError> {
        let v: Vec<(&str, &AxisValue)> = values.iter().map(|(k, v)| (k.as_str(), v)).collect();
        self.apply_values(&v)
    }

    fn apply_values(&self, values: &[(&str, &AxisValue)]) -> Result<Model, JobError> {
        Ok(self.settings_with(values)?.to_model())
    }

    fn settings_with(&self, values: &[(&str, &AxisValue)]) -> Result<keys::Settings, JobError> {
        let mut s = self.settings.clone();
        let mut layer = Layer::default();
        let fields = values
            .iter()
            .map(|(k, _)| Field::lookup(k).ok_or_else(|| unknown(k)))
            .collect::<Result<Vec<_>, _>>()?;
        let one_end = |f: &Field| matches!(f, Field::Support(End::Left | End::Right, _));
        for pass_one_end in [false, true] {
            for ((key, value), field) in values.iter().zip(&fields) {
                if one_end(field) == pass_one_end {
                    layer.apply(&mut s, *field, key, &value.to_toml())?;
                }
            }
        }
        keys::validate(&s)?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests;
