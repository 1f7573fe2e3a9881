//! The `[optimize]` section of a job: parsing, defaults (the study's search,
//! docs/model.md §7) and validation with errors that name the key, the value and
//! the allowed range.

use crate::de::{DeSettings, Strategy, Weight};
use crate::error::OptimizeError;
use crate::nelder_mead::{LocalMethod, LocalSettings};
use crate::nsga2::Nsga2Settings;
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// Every key allowed directly in `[optimize]`.
pub const KEYS: [&str; 21] = [
    "objective",
    "objectives",
    "crossover_probability",
    "crossover_eta",
    "mutation_probability",
    "mutation_eta",
    "reference_point",
    "population",
    "generations",
    "seed",
    "fp_hz",
    "variables",
    "constraints",
    "strategy",
    "f",
    "cr",
    "local_method",
    "local_tolerance",
    "local_max_evaluations",
    "local_initial_step",
    "response_fp_hz",
];

/// Responses that can be the objective or a constraint (docs/model.md §6, all but `t_at_max_s`).
pub const RESPONSES: [&str; 10] = {
    const fn same(a: &str, b: &str) -> bool {
        let (a, b) = (a.as_bytes(), b.as_bytes());
        if a.len() != b.len() {
            return false;
        }
        let mut i = 0;
        while i < a.len() {
            if a[i] != b[i] {
                return false;
            }
            i += 1;
        }
        true
    }
    let all = qzs_solver::Responses::NAMES;
    let mut out = [""; 10];
    let (mut i, mut k) = (0, 0);
    while i < all.len() {
        if !same(all[i], "t_at_max_s") {
            out[k] = all[i];
            k += 1;
        }
        i += 1;
    }
    out
};

/// The crowd check's peak acceleration ([`qzs_job::objectives::CROWD_MAX_ACC`]): an
/// objective or a constraint beside the walker's responses, for a job with `[crowd]`.
pub use qzs_job::objectives::CROWD_MAX_ACC;

/// Whether `name` can be the single objective or a constraint window: a response (its
/// worst case over the band) or the crowd check's peak.
fn is_objective(name: &str) -> bool {
    RESPONSES.contains(&name) || name == CROWD_MAX_ACC
}

/// One design variable: a scalar job key by its dotted name, and its bounds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variable {
    /// Dotted job key, e.g. `support.theta0_deg`.
    pub key: String,
    /// Lower bound, in the key's unit.
    pub low: f64,
    /// Upper bound, in the key's unit.
    pub high: f64,
}

impl Variable {
    /// The column name in outputs: the last component of the key (`theta0_deg`).
    pub fn column(&self) -> &str {
        self.key.rsplit('.').next().unwrap_or(&self.key)
    }
}

/// A window `[low, high]` on a derived quantity or a worst-case response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constraint {
    /// `beta_s`, `crowd_max_acc_m_s2` (the crowd check's peak) or a response name (its
    /// worst case over the band).
    pub name: String,
    /// Lower limit.
    pub low: f64,
    /// Upper limit.
    pub high: f64,
}

/// Keys of the single-objective search only (DE and Nelder–Mead).
pub const SINGLE_KEYS: [&str; 8] = [
    "objective",
    "strategy",
    "f",
    "cr",
    "local_method",
    "local_tolerance",
    "local_max_evaluations",
    "local_initial_step",
];

/// Keys of the multi-objective search only (NSGA-II).
pub const MULTI_KEYS: [&str; 5] = [
    "crossover_probability",
    "crossover_eta",
    "mutation_probability",
    "mutation_eta",
    "reference_point",
];

/// The parsed `[optimize]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptimizeConfig {
    /// Response minimized (its maximum over the band) by the single-objective search.
    pub objective: String,
    /// The design-level objectives of `[optimize] objectives` (names of
    /// [`qzs_job::objectives`]); two or more run NSGA-II. Empty: not given.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub objectives: Vec<String>,
    /// The NSGA-II settings, when two or more objectives are given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nsga: Option<Nsga2Settings>,
    /// The DE settings.
    pub de: DeSettings,
    /// The local refinement settings.
    pub local: LocalSettings,
    /// Pacing frequencies of the worst case, Hz.
    pub fp_hz: Vec<f64>,
    /// Pacing frequencies of `best_response.parquet`, Hz.
    pub response_fp_hz: Vec<f64>,
    /// The design variables, in declared order.
    pub variables: Vec<Variable>,
    /// The constraints, `beta_s` first.
    pub constraints: Vec<Constraint>,
}

impl Default for OptimizeConfig {
    fn default() -> Self {
        OptimizeConfig {
            objective: "max_defl_m".into(),
            objectives: Vec::new(),
            nsga: None,
            de: DeSettings::default(),
            local: LocalSettings::default(),
            fp_hz: range(1.5, 3.0, 0.03),
            response_fp_hz: range(1.5, 12.0, 0.03),
            variables: vec![
                Variable {
                    key: "support.theta0_deg".into(),
                    low: 5.0,
                    high: 60.0,
                },
                Variable {
                    key: "support.k_h_n_per_m".into(),
                    low: 1.0e5,
                    high: 2.0e6,
                },
                Variable {
                    key: "support.lambda_n_s_per_m".into(),
                    low: 0.0,
                    high: 5.0e4,
                },
            ],
            constraints: vec![Constraint {
                name: "beta_s".into(),
                low: 0.7,
                high: 1.0,
            }],
        }
    }
}

fn range(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step + 1e-9).floor() as usize + 1;
    (0..n).map(|i| from + i as f64 * step).collect()
}

fn invalid(key: &str, value: impl std::fmt::Display, allowed: &str) -> OptimizeError {
    OptimizeError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

fn number(key: &str, v: &Value) -> Result<f64, OptimizeError> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        _ => return Err(invalid(key, v, "a number")),
    };
    if !x.is_finite() {
        return Err(invalid(key, v, "a finite number"));
    }
    Ok(x)
}

fn integer(key: &str, v: &Value, min: i64, max: i64) -> Result<i64, OptimizeError> {
    match v {
        Value::Integer(i) if (min..=max).contains(i) => Ok(*i),
        _ => Err(invalid(key, v, &format!("an integer from {min} to {max}"))),
    }
}

fn pair(key: &str, v: &Value) -> Result<[f64; 2], OptimizeError> {
    match v {
        Value::Array(a) if a.len() == 2 => Ok([number(key, &a[0])?, number(key, &a[1])?]),
        _ => Err(invalid(key, v, "[low, high]: two numbers")),
    }
}

/// Parses a pacing-frequency band: a list, `{ from, to, step }` or `{ from, to, count }`; every value > 0.
pub fn parse_band(key: &str, v: &Value) -> Result<Vec<f64>, OptimizeError> {
    const ALLOWED: &str = "a list of frequencies > 0 Hz, { from, to, step } or { from, to, count }";
    let values = match v {
        Value::Array(a) => a
            .iter()
            .map(|x| number(key, x))
            .collect::<Result<Vec<f64>, _>>()?,
        Value::Table(t) => {
            for k in t.keys() {
                if !["from", "to", "step", "count"].contains(&k.as_str()) {
                    return Err(invalid(
                        &format!("{key}.{k}"),
                        &t[k],
                        "unknown key; allowed: from, to, step, count",
                    ));
                }
            }
            let get = |k: &str| t.get(k).ok_or_else(|| invalid(key, v, ALLOWED));
            let from = number(&format!("{key}.from"), get("from")?)?;
            let to = number(&format!("{key}.to"), get("to")?)?;
            if to < from {
                return Err(invalid(
                    &format!("{key}.to"),
                    to,
                    &format!("≥ from = {from}"),
                ));
            }
            match (t.get("step"), t.get("count")) {
                (Some(s), None) => {
                    let step = number(&format!("{key}.step"), s)?;
                    if step <= 0.0 {
                        return Err(invalid(&format!("{key}.step"), step, "> 0"));
                    }
                    if (to - from) / step > 100_000.0 {
                        return Err(invalid(
                            &format!("{key}.step"),
                            step,
                            "at most 100001 values",
                        ));
                    }
                    range(from, to, step)
                }
                (None, Some(c)) => {
                    let n = integer(&format!("{key}.count"), c, 1, 100_000)? as usize;
                    if n == 1 {
                        if from != to {
                            return Err(invalid(&format!("{key}.count"), 1, "≥ 2 when from ≠ to"));
                        }
                        vec![from]
                    } else {
                        (0..n)
                            .map(|i| from + (to - from) * i as f64 / (n - 1) as f64)
                            .collect()
                    }
                }
                _ => return Err(invalid(key, v, "give exactly one of step or count")),
            }
        }
        _ => return Err(invalid(key, v, ALLOWED)),
    };
    if values.is_empty() {
        return Err(invalid(key, v, "a non-empty band"));
    }
    if let Some(bad) = values.iter().find(|f| **f <= 0.0) {
        return Err(invalid(key, bad, "pacing frequencies > 0 Hz"));
    }
    Ok(values)
}

fn parse_nsga(t: &Table, c: &OptimizeConfig) -> Result<Nsga2Settings, OptimizeError> {
    let mut n = Nsga2Settings {
        population: c.de.population,
        generations: c.de.generations,
        seed: c.de.seed,
        ..Nsga2Settings::default()
    };
    let prob = |k: &str| -> Result<Option<f64>, OptimizeError> {
        t.get(k)
            .map(|v| {
                let x = number(k, v)?;
                if (0.0..=1.0).contains(&x) {
                    Ok(x)
                } else {
                    Err(invalid(k, v, "a probability in [0, 1]"))
                }
            })
            .transpose()
    };
    let eta = |k: &str| -> Result<Option<f64>, OptimizeError> {
        t.get(k)
            .map(|v| {
                let x = number(k, v)?;
                if x > 0.0 && x <= 1000.0 {
                    Ok(x)
                } else {
                    Err(invalid(k, v, "a distribution index in (0, 1000]"))
                }
            })
            .transpose()
    };
    if let Some(x) = prob("crossover_probability")? {
        n.crossover_probability = x;
    }
    if let Some(x) = eta("crossover_eta")? {
        n.crossover_eta = x;
    }
    n.mutation_probability = prob("mutation_probability")?;
    if let Some(x) = eta("mutation_eta")? {
        n.mutation_eta = x;
    }
    if let Some(v) = t.get("reference_point") {
        let m = c.objectives.len();
        let allowed = format!("a list of {m} finite numbers, one per objective");
        let a = v
            .as_array()
            .filter(|a| a.len() == m)
            .ok_or_else(|| invalid("reference_point", v, &allowed))?;
        n.reference_point = Some(
            a.iter()
                .map(|x| number("reference_point", x))
                .collect::<Result<Vec<f64>, _>>()?,
        );
    }
    Ok(n)
}

impl OptimizeConfig {
    /// Parses an `[optimize]` table (`None`: every default). Checks the
    /// section's own values; [`crate::bridge::BridgeProblem::new`] checks the
    /// variables against the job.
    pub fn parse(table: Option<&Table>) -> Result<OptimizeConfig, OptimizeError> {
        let mut c = OptimizeConfig::default();
        let Some(t) = table else { return Ok(c) };
        for (k, v) in t {
            if !KEYS.contains(&k.as_str()) {
                return Err(invalid(
                    k,
                    v,
                    &format!("unknown key; allowed: {}", KEYS.join(", ")),
                ));
            }
        }
        let mut single_from_list: Option<Vec<String>> = None;
        if let Some(v) = t.get("objectives") {
            let names: Option<Vec<String>> = v
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_str().map(str::to_string)).collect());
            let allowed = format!(
                "a list of 1 to {} names out of {}",
                qzs_job::objectives::MAX_OBJECTIVES,
                qzs_job::objectives::names_text()
            );
            let names = names.ok_or_else(|| invalid("objectives", v, &allowed))?;
            qzs_job::objectives::validate("objectives", &names, 1).map_err(|e| match e {
                qzs_job::JobError::Invalid { allowed, .. } => invalid("objectives", v, &allowed),
                e => OptimizeError::Job(e),
            })?;
            let multi = names.len() > 1;
            for k in if multi {
                &SINGLE_KEYS[..]
            } else {
                &MULTI_KEYS[..]
            } {
                if let Some(x) = t.get(*k) {
                    let why = if multi {
                        "a key of the single-objective search (DE and Nelder–Mead); with two or more objectives NSGA-II runs: remove it"
                    } else {
                        "a key of the multi-objective search (NSGA-II), which needs two or more objectives"
                    };
                    return Err(invalid(k, x, why));
                }
            }
            if !multi {
                // One design-level objective: today's DE + Nelder–Mead on its response.
                match qzs_job::objectives::source(&names[0]) {
                    Some(qzs_job::objectives::Source::Column(col))
                        if RESPONSES.contains(&col.trim_start_matches("worst_")) =>
                    {
                        c.objective = col.trim_start_matches("worst_").to_string();
                    }
                    _ if names[0] == CROWD_MAX_ACC => c.objective = CROWD_MAX_ACC.to_string(),
                    _ => {
                        return Err(invalid(
                            "objectives",
                            v,
                            "a single objective must be the worst case of one response (worst_<response>) or crowd_max_acc_m_s2; give two or more for NSGA-II",
                        ))
                    }
                }
            }
            if multi {
                c.objectives = names;
            } else {
                // One objective is the single-objective search's `objective`: not stored
                // twice, so that its checkpoint fingerprint is the same as with `objective`.
                single_from_list = Some(names);
            }
        } else if let Some((k, x)) = MULTI_KEYS.iter().find_map(|k| t.get(*k).map(|x| (k, x))) {
            return Err(invalid(
                k,
                x,
                "a key of the multi-objective search (NSGA-II), which needs two or more objectives",
            ));
        }
        if let Some(v) = t.get("objective") {
            match v.as_str() {
                // `objectives = ["worst_x"]` already chose one: `objective` may only repeat it.
                Some(s) if is_objective(s) && single_from_list.is_some() && s != c.objective => {
                    return Err(invalid(
                        "objective",
                        v,
                        &format!(
                            "the same response as objectives = {:?} (worst_{}), or no \
                             `objective` key: the two name the search's objective twice",
                            single_from_list.clone().unwrap_or_default(),
                            c.objective
                        ),
                    ))
                }
                Some(s) if is_objective(s) => c.objective = s.to_string(),
                _ => {
                    return Err(invalid(
                        "objective",
                        v,
                        &format!("one of {}, {CROWD_MAX_ACC}", RESPONSES.join(", ")),
                    ))
                }
            }
        }
        if let Some(v) = t.get("population") {
            c.de.population = integer("population", v, 4, 100_000)? as usize;
        }
        if let Some(v) = t.get("generations") {
            c.de.generations = integer("generations", v, 1, 1_000_000)? as usize;
        }
        if let Some(v) = t.get("seed") {
            c.de.seed = integer("seed", v, 0, i64::MAX)? as u64;
        }
        if let Some(v) = t.get("strategy") {
            let names: Vec<&str> = Strategy::ALL.iter().map(|(_, n)| *n).collect();
            c.de.strategy = v
                .as_str()
                .and_then(Strategy::from_name)
                .ok_or_else(|| invalid("strategy", v, &format!("one of {}", names.join(", "))))?;
        }
        if let Some(v) = t.get("f") {
            const F: &str = "F in (0, 2], or [low, high] with 0 < low ≤ high ≤ 2 (dither)";
            c.de.f = match v {
                Value::Array(_) => {
                    let [lo, hi] = pair("f", v)?;
                    if !(lo > 0.0 && lo <= hi && hi <= 2.0) {
                        return Err(invalid("f", v, F));
                    }
                    Weight::Dither(lo, hi)
                }
                _ => {
                    let f = number("f", v)?;
                    if !(f > 0.0 && f <= 2.0) {
                        return Err(invalid("f", v, F));
                    }
                    Weight::Constant(f)
                }
            };
        }
        if let Some(v) = t.get("cr") {
            let cr = number("cr", v)?;
            if !(0.0..=1.0).contains(&cr) {
                return Err(invalid("cr", v, "CR in [0, 1]"));
            }
            c.de.cr = cr;
        }
        if let Some(v) = t.get("local_method") {
            c.local.method = match v.as_str() {
                Some("nelder-mead") => LocalMethod::NelderMead,
                Some("none") => LocalMethod::None,
                _ => return Err(invalid("local_method", v, "\"nelder-mead\" or \"none\"")),
            };
        }
        if let Some(v) = t.get("local_tolerance") {
            let tol = number("local_tolerance", v)?;
            if !(tol > 0.0 && tol < 1.0) {
                return Err(invalid(
                    "local_tolerance",
                    v,
                    "a relative tolerance in (0, 1)",
                ));
            }
            c.local.tolerance = tol;
        }
        if let Some(v) = t.get("local_max_evaluations") {
            c.local.max_evaluations = integer("local_max_evaluations", v, 0, 10_000_000)? as usize;
        }
        if let Some(v) = t.get("local_initial_step") {
            let h = number("local_initial_step", v)?;
            if !(h > 0.0 && h <= 0.5) {
                return Err(invalid(
                    "local_initial_step",
                    v,
                    "a fraction of each range in (0, 0.5]",
                ));
            }
            c.local.initial_step = h;
        }
        if let Some(v) = t.get("fp_hz") {
            c.fp_hz = parse_band("fp_hz", v)?;
        }
        if let Some(v) = t.get("response_fp_hz") {
            c.response_fp_hz = parse_band("response_fp_hz", v)?;
        }
        if let Some(v) = t.get("variables") {
            let Value::Table(vars) = v else {
                return Err(invalid(
                    "variables",
                    v,
                    "a table of \"dotted.key\" = [low, high]",
                ));
            };
            if vars.is_empty() {
                return Err(invalid("variables", v, "at least one variable"));
            }
            c.variables.clear();
            for (k, b) in vars {
                let name = format!("variables.\"{k}\"");
                if k == qzs_job::FP_KEY {
                    return Err(invalid(
                        &name,
                        b,
                        "the pacing frequency is the band (optimize.fp_hz), not a variable",
                    ));
                }
                if k.starts_with("optimize.") || k.starts_with("grid.") || !k.contains('.') {
                    return Err(invalid(
                        &name,
                        b,
                        "a scalar job key by its dotted name, e.g. \"support.theta0_deg\"",
                    ));
                }
                if k.starts_with("crowd.") {
                    return Err(invalid(
                        &name,
                        b,
                        "a design key; the crowd is the load case the design is checked \
                         under ([crowd]), not a design variable",
                    ));
                }
                if qzs_job::is_continuous_key(k) == Some(false) {
                    return Err(invalid(
                        &name,
                        b,
                        "a key that takes any number of a range; integer keys (support.bars, \
                         solver.modes, pedestrian.harmonics), text keys and list keys are \
                         grid axes of a sweep, not variables",
                    ));
                }
                let [low, high] = pair(&name, b)?;
                if low >= high {
                    return Err(invalid(&name, b, "[low, high] with low < high"));
                }
                c.variables.push(Variable {
                    key: k.clone(),
                    low,
                    high,
                });
            }
        }
        if let Some(v) = t.get("constraints") {
            let Value::Table(cons) = v else {
                return Err(invalid("constraints", v, "a table of name = [low, high]"));
            };
            c.constraints.clear();
            for (k, b) in cons {
                let name = format!("constraints.{k}");
                if k != "beta_s" && !is_objective(k) {
                    return Err(invalid(
                        &name,
                        b,
                        &format!("beta_s, {CROWD_MAX_ACC} or one of {}", RESPONSES.join(", ")),
                    ));
                }
                let [low, high] = pair(&name, b)?;
                if low > high {
                    return Err(invalid(&name, b, "[low, high] with low ≤ high"));
                }
                c.constraints.push(Constraint {
                    name: k.clone(),
                    low,
                    high,
                });
            }
            c.constraints.sort_by_key(|c| c.name != "beta_s");
        }
        if c.objectives.len() > 1 {
            c.nsga = Some(parse_nsga(t, &c)?);
        }
        Ok(c)
    }

    /// Whether this is a multi-objective (NSGA-II) search.
    pub fn is_multi(&self) -> bool {
        self.nsga.is_some()
    }

    /// The first key that names the crowd check's peak (the objective, an entry of the
    /// objectives or a constraint), if any: the search then runs the crowd check on every
    /// design, and the job needs `[crowd]`.
    pub fn crowd_key(&self) -> Option<String> {
        if self.objectives.iter().any(|o| o == CROWD_MAX_ACC) {
            Some("objectives".into())
        } else if !self.is_multi() && self.objective == CROWD_MAX_ACC {
            Some("objective".into())
        } else {
            self.constraints
                .iter()
                .find(|c| c.name == CROWD_MAX_ACC)
                .map(|c| format!("constraints.{}", c.name))
        }
    }

    /// A stable fingerprint of the settings (stored in the checkpoint).
    pub fn fingerprint(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<OptimizeConfig, OptimizeError> {
        let t: Table = text.parse().unwrap();
        OptimizeConfig::parse(t.get("optimize").and_then(|v| v.as_table()))
    }

    /// Each `[optimize]` line of `cases` is refused, naming its key and saying what is allowed.
    fn assert_invalid(cases: &[(&str, &str, &str)]) {
        for (line, key, allowed) in cases {
            match parse(&format!("[optimize]\n{line}\n")) {
                Err(OptimizeError::Invalid {
                    key: k, allowed: a, ..
                }) => {
                    assert_eq!(k, *key, "{line}");
                    assert!(a.contains(allowed), "{line}: {a}");
                }
                other => panic!("{line}: {other:?}"),
            }
        }
    }

    #[test]
    fn objective_and_a_single_objectives_entry_must_agree() {
        let c =
            parse("[optimize]\nobjective = \"max_defl_m\"\nobjectives = [\"worst_max_defl_m\"]\n")
                .unwrap();
        assert_eq!(c.objective, "max_defl_m");
        // The two spellings are one search, with one checkpoint fingerprint.
        let by_list = parse("[optimize]\nobjectives = [\"worst_max_acc_m_s2\"]\n").unwrap();
        let by_key = parse("[optimize]\nobjective = \"max_acc_m_s2\"\n").unwrap();
        assert_eq!(by_list.fingerprint(), by_key.fingerprint());
        assert_invalid(&[(
            "objective = \"max_defl_m\"\nobjectives = [\"worst_max_acc_m_s2\"]",
            "objective",
            "the same response as objectives",
        )]);
    }

    #[test]
    fn integer_and_text_keys_are_not_variables() {
        for k in [
            "support.bars",
            "solver.modes",
            "pedestrian.harmonics",
            "support.kind",
        ] {
            assert_invalid(&[(
                &format!("[optimize.variables]\n\"{k}\" = [1, 6]"),
                &format!("variables.\"{k}\""),
                "integer keys",
            )]);
        }
    }

    #[test]
    fn defaults_are_the_study_search() {
        let c = OptimizeConfig::parse(None).unwrap();
        assert_eq!(c.fp_hz.len(), 51);
        assert!((c.fp_hz[50] - 3.0).abs() < 1e-12);
        assert_eq!((c.de.population, c.de.generations, c.de.seed), (50, 50, 1));
        assert_eq!(c.variables.len(), 3);
        assert_eq!(c.variables[0].column(), "theta0_deg");
        assert_eq!(c.response_fp_hz.len(), 351);
        assert_eq!(parse("[optimize]\n").unwrap(), c);
    }

    #[test]
    fn full_section_parses() {
        let c = parse(
            r#"[optimize]
objective = "max_flex_m"
population = 12
generations = 10
seed = 7
strategy = "current-to-best/1/bin"
f = [0.5, 1.0]
cr = 0.8
local_tolerance = 1e-5
local_max_evaluations = 50
fp_hz = { from = 1.5, to = 3.0, count = 4 }
[optimize.variables]
"support.theta0_deg" = [20, 60.0]
[optimize.constraints]
max_stroke_left_m = [0.0, 0.05]
beta_s = [0.7, 0.95]
"#,
        )
        .unwrap();
        assert_eq!(c.objective, "max_flex_m");
        assert_eq!(c.de.strategy, Strategy::CurrentToBest1Bin);
        assert_eq!(c.de.f, Weight::Dither(0.5, 1.0));
        assert_eq!(c.fp_hz, vec![1.5, 2.0, 2.5, 3.0]);
        assert_eq!(
            c.variables,
            vec![Variable {
                key: "support.theta0_deg".into(),
                low: 20.0,
                high: 60.0
            }]
        );
        assert_eq!(c.constraints[0].name, "beta_s");
        assert_eq!(c.constraints[1].high, 0.05);
    }

    #[test]
    fn objectives_choose_the_search() {
        let single = parse("[optimize]\nobjective = \"max_acc_m_s2\"\n").unwrap();
        assert!(!single.is_multi());
        assert_eq!(
            single.fingerprint(),
            OptimizeConfig {
                objective: "max_acc_m_s2".into(),
                ..OptimizeConfig::default()
            }
            .fingerprint()
        );
        assert!(
            !single.fingerprint().contains("objectives"),
            "old fingerprints unchanged"
        );
        let one = parse("[optimize]\nobjectives = [\"worst_max_acc_m_s2\"]\n").unwrap();
        assert!(!one.is_multi());
        assert_eq!(one.objective, "max_acc_m_s2");
        let two = parse(
            "[optimize]\nobjectives = [\"worst_max_defl_m\", \"worst_max_stroke_m\"]\npopulation = 20\nmutation_eta = 10\nreference_point = [0.1, 0.2]\n",
        )
        .unwrap();
        let n = two.nsga.clone().unwrap();
        assert_eq!((n.population, n.mutation_eta), (20, 10.0));
        assert_eq!(n.reference_point, Some(vec![0.1, 0.2]));
        let cases = [
            ("objectives = []", "objectives", "1 to 4"),
            ("objectives = [\"loud\", \"worst_max_defl_m\"]", "objectives", "unknown objective"),
            ("objectives = [\"worst_max_defl_m\", \"worst_max_defl_m\"]", "objectives", "twice"),
            (
                "objectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\", \"worst_rms_acc_m_s2\", \"worst_max_stroke_m\", \"worst_max_flex_m\"]",
                "objectives",
                "1 to 4",
            ),
            ("objectives = [\"worst_max_stroke_m\"]", "objectives", "single objective"),
            ("objectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\ncr = 0.5", "cr", "NSGA-II"),
            ("crossover_eta = 5", "crossover_eta", "two or more"),
            ("objectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\nreference_point = [1.0]", "reference_point", "2 finite"),
            ("objectives = [\"worst_max_defl_m\", \"worst_max_acc_m_s2\"]\nmutation_probability = 2", "mutation_probability", "[0, 1]"),
        ];
        assert_invalid(&cases);
    }

    #[test]
    fn errors_name_key_value_and_range() {
        let cases = [
            ("population = 3", "population", "4"),
            ("populaton = 30", "populaton", "unknown key"),
            ("objective = \"speed\"", "objective", "max_defl_m"),
            ("cr = 1.5", "cr", "[0, 1]"),
            ("f = -0.1", "f", "(0, 2]"),
            ("strategy = \"rand/2/exp\"", "strategy", "rand/1/bin"),
            (
                "fp_hz = { from = 3.0, to = 1.5, step = 0.1 }",
                "fp_hz.to",
                "≥ from",
            ),
            (
                "fp_hz = { from = 0.0, to = 1.5, step = 0.5 }",
                "fp_hz",
                "> 0 Hz",
            ),
            ("fp_hz = []", "fp_hz", "non-empty"),
            ("local_tolerance = 0", "local_tolerance", "(0, 1)"),
            (
                "variables = { \"support.theta0_deg\" = [60.0, 5.0] }",
                "variables.\"support.theta0_deg\"",
                "low < high",
            ),
            (
                "variables = { \"pedestrian.fp_hz\" = [1.0, 2.0] }",
                "variables.\"pedestrian.fp_hz\"",
                "band",
            ),
            (
                "constraints = { speed = [0, 1] }",
                "constraints.speed",
                "beta_s",
            ),
        ];
        assert_invalid(&cases);
    }
}
