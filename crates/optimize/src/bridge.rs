//! The footbridge as a [`Problem`]: the worst case of one response over a
//! pacing-frequency band (docs/model.md §7), with the β_s window, optional
//! response windows, and every unstable / non-equilibrium / stroke-exceeded /
//! diverged design infeasible.

use crate::config::CROWD_MAX_ACC;
use crate::config::{Constraint, OptimizeConfig};
use crate::de::Record;
use crate::error::OptimizeError;
use crate::problem::{Evaluation, Problem};
use arrow_array::{ArrayRef, Float64Array, StringArray};
use qzs_job::{AxisValue, Job};
use qzs_solver::crowd::CrowdStatus;
use qzs_solver::{Design, Model, RunResult, Status, SupportKind};
use std::path::Path;
use std::sync::Arc;
use toml::{Table, Value};

/// Violation added for a design without a stable static equilibrium (or one the solver rejects).
pub const STATIC_PENALTY: f64 = 1.0e6;
/// Violation added for a design whose run stops (stroke exceeded, diverged).
pub const RUN_PENALTY: f64 = 1.0e3;

/// Names of the derived columns of a bridge evaluation.
pub const DERIVED: [&str; 4] = ["k_v_n_per_m", "k_h_n_per_m", "beta_s", "worst_fp_hz"];

/// The bridge design problem of a job.
#[derive(Debug, Clone)]
pub struct BridgeProblem {
    job: Job,
    config: OptimizeConfig,
}

/// The full result of one bridge evaluation.
#[derive(Debug, Clone)]
pub struct BridgeEvaluation {
    /// The evaluation seen by the search.
    pub eval: Evaluation,
    /// Worst-case value of every response over the band (NaN where not computed), in [`qzs_solver::Responses::named`] order.
    pub worst: Vec<(&'static str, f64)>,
    /// The crowd check's peak acceleration, m/s², when the search uses it (NaN otherwise,
    /// or when the check did not run to the end).
    pub crowd_max_acc_m_s2: f64,
}

fn window_violation(v: f64, c: &Constraint) -> f64 {
    let scale = c.high.abs().max(c.low.abs()).max(f64::MIN_POSITIVE);
    if v.is_nan() {
        1.0
    } else if v < c.low {
        (c.low - v) / scale
    } else if v > c.high {
        (v - c.high) / scale
    } else {
        0.0
    }
}

impl BridgeProblem {
    /// The problem of `job` with the search settings `config`; checks that every variable is a
    /// numeric job key whose bounds the job accepts.
    pub fn new(job: Job, config: OptimizeConfig) -> Result<BridgeProblem, OptimizeError> {
        let p = BridgeProblem { job, config };
        for v in &p.config.variables {
            for x in [v.low, v.high] {
                p.job
                    .model_with(&[(v.key.clone(), AxisValue::Number(x))])
                    .map_err(|e| OptimizeError::Invalid {
                        key: format!("variables.\"{}\"", v.key),
                        value: format!("[{}, {}]", v.low, v.high),
                        allowed: format!("bounds the job accepts for {}: {e}", v.key),
                    })?;
            }
        }
        let all: Vec<(String, AxisValue)> = p
            .config
            .variables
            .iter()
            .map(|v| (v.key.clone(), AxisValue::Number(v.low)))
            .collect();
        p.job.model_with(&all).map_err(|e| OptimizeError::Invalid {
            key: "variables".into(),
            value: p
                .config
                .variables
                .iter()
                .map(|v| v.key.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            allowed: format!("variables that can be set together: {e}"),
        })?;
        if let Some(key) = p.config.crowd_key() {
            if p.job.crowd_with(&all)?.is_none() {
                return Err(OptimizeError::Invalid {
                    key,
                    value: CROWD_MAX_ACC.into(),
                    allowed: qzs_job::objectives::crowd_needed_allowed(),
                });
            }
        }
        Ok(p)
    }

    /// Whether the search runs the crowd check on every design (an objective or a
    /// constraint names [`CROWD_MAX_ACC`]).
    pub fn uses_crowd(&self) -> bool {
        self.config.crowd_key().is_some()
    }

    /// The crowd check of a point `x`'s model (docs/model.md §4b): its peak acceleration,
    /// or NaN with the check's status when it did not run to the end (or failed, or
    /// panicked: `diverged`).
    fn crowd_peak(&self, x: &[f64], model: &Model) -> (f64, CrowdStatus) {
        let crowd = match self.job.crowd_with(&self.assignment(x)) {
            Ok(Some(c)) => c,
            _ => return (f64::NAN, CrowdStatus::Diverged),
        };
        match qzs_solver::crowd::crowd_check(model, &crowd) {
            Ok(r) if r.status.integrated() => (r.max_acc_m_s2, r.status),
            Ok(r) => (f64::NAN, r.status),
            Err(_) => (f64::NAN, CrowdStatus::Diverged),
        }
    }

    /// The derived columns of the single-objective search: [`DERIVED`], and the crowd
    /// check's peak when the search uses it.
    fn derived_len(&self) -> usize {
        DERIVED.len() + usize::from(self.uses_crowd())
    }

    /// The job.
    pub fn job(&self) -> &Job {
        &self.job
    }

    /// The search settings.
    pub fn config(&self) -> &OptimizeConfig {
        &self.config
    }

    /// The job values of a point `x`.
    pub fn assignment(&self, x: &[f64]) -> Vec<(String, AxisValue)> {
        self.config
            .variables
            .iter()
            .zip(x)
            .map(|(v, xi)| (v.key.clone(), AxisValue::Number(*xi)))
            .collect()
    }

    /// The model of a point `x`.
    pub fn model(&self, x: &[f64]) -> Result<Model, OptimizeError> {
        Ok(self.job.model_with(&self.assignment(x))?)
    }

    /// Runs a design at each pacing frequency, all in one call of the solver (which picks
    /// the design's step count from the whole band, as a sweep does for its frequencies,
    /// so that J is the sweep's worst case bit for bit); results in order.
    pub fn runs(design: &Design, fp_hz: &[f64]) -> Vec<RunResult> {
        design.run_many(&design.model().pedestrians_at(fp_hz))
    }

    /// Evaluates `x` with the worst case of every response. A panic in the solver (a bug)
    /// makes the point a failed one (`diverged`, penalised like a failed run), as in a
    /// sweep, instead of stopping the search at the same point on every resume.
    pub fn evaluate_detail(&self, x: &[f64]) -> BridgeEvaluation {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.evaluate_unguarded(x)))
            .unwrap_or_else(|_| BridgeEvaluation {
                eval: Evaluation {
                    objective: f64::NAN,
                    feasible: false,
                    violation: STATIC_PENALTY * 10.0 + RUN_PENALTY,
                    status: Status::Diverged.name().into(),
                    derived: vec![f64::NAN; self.derived_len()],
                },
                worst: qzs_solver::Responses::NAN.named().to_vec(),
                crowd_max_acc_m_s2: f64::NAN,
            })
    }

    fn evaluate_unguarded(&self, x: &[f64]) -> BridgeEvaluation {
        let nan_worst = || qzs_solver::Responses::NAN.named().to_vec();
        let fail = |status: &str, violation: f64, derived: Vec<f64>| BridgeEvaluation {
            eval: Evaluation {
                objective: f64::NAN,
                feasible: false,
                violation,
                status: status.into(),
                derived,
            },
            worst: nan_worst(),
            crowd_max_acc_m_s2: f64::NAN,
        };
        let nan4 = vec![f64::NAN; self.derived_len()];
        let Ok(model) = self.model(x) else {
            return fail("invalid", STATIC_PENALTY * 10.0, nan4);
        };
        let Ok(design) = Design::new(&model) else {
            return fail("error", STATIC_PENALTY * 10.0, nan4);
        };
        let st = design.statics();
        let mut derived = vec![
            st.left.k_v_n_per_m,
            st.left.k_h_n_per_m,
            st.left.beta_s,
            f64::NAN,
        ];
        derived.resize(self.derived_len(), f64::NAN);
        let mut violation = 0.0;
        for c in self
            .config
            .constraints
            .iter()
            .filter(|c| c.name == "beta_s")
        {
            for s in [&st.left, &st.right] {
                if s.kind == SupportKind::Qzs {
                    violation += window_violation(s.beta_s, c);
                }
            }
        }
        if st.status != Status::Ok {
            return fail(st.status.name(), STATIC_PENALTY + violation, derived);
        }
        let runs = BridgeProblem::runs(&design, &self.config.fp_hz);
        let mut worst = nan_worst();
        let mut worst_fp = f64::NAN;
        let mut failed: Option<Status> = None;
        for (fp, r) in self.config.fp_hz.iter().zip(&runs) {
            if r.status != Status::Ok && failed.is_none() {
                failed = Some(r.status);
            }
            for (k, (name, v)) in r.responses.named().iter().enumerate() {
                if v.is_finite() && (worst[k].1.is_nan() || *v > worst[k].1) {
                    worst[k].1 = *v;
                    if *name == self.config.objective {
                        worst_fp = *fp;
                    }
                }
            }
        }
        derived[3] = worst_fp;
        // The crowd check, when an objective or a constraint needs it (after the runs, so
        // that a design whose walker runs fail is judged by them first).
        let (crowd_peak, crowd_status) = if self.uses_crowd() {
            let (peak, status) = self.crowd_peak(x, &model);
            derived[DERIVED.len()] = peak;
            (peak, Some(status))
        } else {
            (f64::NAN, None)
        };
        let value_of = |name: &str| {
            if name == CROWD_MAX_ACC {
                crowd_peak
            } else {
                worst
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, v)| *v)
                    .unwrap_or(f64::NAN)
            }
        };
        let objective = value_of(&self.config.objective);
        for c in self
            .config
            .constraints
            .iter()
            .filter(|c| c.name != "beta_s")
        {
            violation += window_violation(value_of(&c.name), c);
        }
        let crowd_failed = crowd_status.filter(|s| !s.integrated());
        let (feasible, status) = match (failed, crowd_failed) {
            (Some(s), _) => {
                violation += RUN_PENALTY;
                (false, s.name().to_string())
            }
            // The supports fail under the crowd they are approved for.
            (None, Some(s)) => {
                violation += RUN_PENALTY;
                (false, format!("crowd_{}", s.name()))
            }
            (None, None) if !objective.is_finite() => {
                violation += RUN_PENALTY;
                (false, Status::Diverged.name().to_string())
            }
            (None, None) if violation > 0.0 => (false, "inadmissible".to_string()),
            (None, None) => (true, "ok".to_string()),
        };
        BridgeEvaluation {
            eval: Evaluation {
                objective,
                feasible,
                violation,
                status,
                derived,
            },
            worst,
            crowd_max_acc_m_s2: crowd_peak,
        }
    }

    /// Writes the runs of `x` over `config.response_fp_hz` (one row per f_p) to `path`.
    pub fn write_response(
        &self,
        path: &Path,
        x: &[f64],
        metadata: &[(String, String)],
    ) -> Result<(), OptimizeError> {
        let model = self.model(x)?;
        let design = Design::new(&model)?;
        let fps = &self.config.response_fp_hz;
        let runs = BridgeProblem::runs(&design, fps);
        let mut cols: Vec<(String, ArrayRef, bool)> = vec![
            (
                "fp_hz".into(),
                Arc::new(Float64Array::from(fps.clone())),
                false,
            ),
            (
                "speed_m_per_s".into(),
                Arc::new(Float64Array::from_iter_values(
                    runs.iter().map(|r| r.speed_m_per_s),
                )),
                false,
            ),
        ];
        for (k, (name, _)) in qzs_solver::Responses::NAN.named().iter().enumerate() {
            let v = runs.iter().map(|r| r.responses.named()[k].1);
            cols.push((
                name.to_string(),
                Arc::new(Float64Array::from_iter_values(v)),
                false,
            ));
        }
        cols.push((
            "status".into(),
            Arc::new(StringArray::from_iter_values(
                runs.iter().map(|r| r.status.name()),
            )),
            false,
        ));
        cols.push((
            "error".into(),
            Arc::new(StringArray::from(
                runs.iter().map(|r| r.error.clone()).collect::<Vec<_>>(),
            )),
            true,
        ));
        Ok(qzs_table::write_columns(path, cols, metadata)?)
    }

    /// A job file for the design `best`: the job's canonical text without
    /// `[grid]` and `[optimize]`, the variables set to their best values, and
    /// `pedestrian.fp_hz` at the worst-case pacing frequency. Runnable with `qzs simulate`
    /// (and with `qzs crowd` for the crowd check's objective).
    pub fn best_job_text(&self, best: &Record) -> String {
        let mut root: Table = self
            .job
            .canonical_text()
            .parse()
            .expect("canonical text is TOML");
        root.remove("grid");
        root.remove("optimize");
        for (v, x) in self.config.variables.iter().zip(&best.x) {
            let parts: Vec<&str> = v.key.split('.').collect();
            let targets: Vec<Vec<&str>> = match parts.as_slice() {
                ["support", field] => vec![
                    vec!["support", "left", field],
                    vec!["support", "right", field],
                ],
                _ => vec![parts.clone()],
            };
            for t in targets {
                set_path(&mut root, &t, *x);
            }
        }
        let fp = best.eval.derived.get(3).copied().unwrap_or(f64::NAN);
        if fp.is_finite() {
            set_path(&mut root, &["pedestrian", "fp_hz"], fp);
        }
        let obj = &self.config.objective;
        let origin = if best.generation >= self.config.de.generations {
            format!("local refinement, evaluation {}", best.index)
        } else {
            format!("DE generation {}, member {}", best.generation, best.index)
        };
        let what = if obj == CROWD_MAX_ACC {
            "the crowd check's peak: qzs crowd reproduces it".to_string()
        } else {
            format!("worst case over the band, at pedestrian.fp_hz = {fp} Hz")
        };
        let mut head = format!(
            "# Best design of `qzs optimize` ({origin}).\n# {obj} = {} ({what}); feasible = {}, status = {}.\n",
            best.eval.objective, best.eval.feasible, best.eval.status
        );
        for (k, v) in self.config.variables.iter().zip(&best.x) {
            head.push_str(&format!("# {} = {v}\n", k.key));
        }
        head.push('\n');
        head + &toml::to_string(&root).expect("finite values serialize")
    }
}

fn alternative(field: &str) -> Option<&'static str> {
    match field {
        "k_h_n_per_m" => Some("beta_s"),
        "beta_s" => Some("k_h_n_per_m"),
        "speed_m_per_s" => Some("step_length_m"),
        "step_length_m" => Some("speed_m_per_s"),
        _ => None,
    }
}

fn set_path(root: &mut Table, path: &[&str], x: f64) {
    let (last, dirs) = path.split_last().expect("a dotted key");
    let mut t = root;
    for d in dirs {
        t = t
            .entry(d.to_string())
            .or_insert_with(|| Value::Table(Table::new()))
            .as_table_mut()
            .expect("a table");
    }
    if let Some(a) = alternative(last) {
        t.remove(a);
    }
    let v = match t.get(*last) {
        Some(Value::Integer(_)) => Value::Integer(x.round() as i64),
        _ => Value::Float(x),
    };
    t.insert(last.to_string(), v);
}

impl Problem for BridgeProblem {
    fn dim(&self) -> usize {
        self.config.variables.len()
    }

    fn bounds(&self) -> Vec<[f64; 2]> {
        self.config
            .variables
            .iter()
            .map(|v| [v.low, v.high])
            .collect()
    }

    fn evaluate(&self, x: &[f64]) -> Evaluation {
        self.evaluate_detail(x).eval
    }

    fn variable_names(&self) -> Vec<String> {
        let short: Vec<&str> = self.config.variables.iter().map(|v| v.column()).collect();
        self.config
            .variables
            .iter()
            .zip(&short)
            .map(|(v, s)| {
                if short.iter().filter(|t| *t == s).count() > 1 {
                    v.key.replace('.', "_")
                } else {
                    s.to_string()
                }
            })
            .collect()
    }

    fn derived_names(&self) -> Vec<String> {
        let crowd = self.uses_crowd().then_some(CROWD_MAX_ACC);
        DERIVED
            .iter()
            .copied()
            .chain(crowd)
            .map(String::from)
            .collect()
    }
}

/// Derived columns of a multi-objective bridge evaluation, before every design-level response
/// of [`qzs_job::objectives::OBJECTIVES`] (the crowd check's only when the search uses it).
pub const MULTI_DERIVED: [&str; 3] = ["k_v_n_per_m", "k_h_n_per_m", "beta_s"];

/// The bridge design problem on the design-level objectives of `[optimize] objectives`
/// (NSGA-II): the same evaluation, constraints and infeasible statuses as [`BridgeProblem`].
#[derive(Debug, Clone)]
pub struct MultiBridge {
    /// The single-objective problem it evaluates with.
    pub inner: BridgeProblem,
}

/// The value of a design-level column of an evaluation: `worst_<response>` from the worst
/// cases of its run band, `crowd_max_acc_m_s2` from its crowd check.
fn design_value(d: &BridgeEvaluation, column: &str) -> Option<f64> {
    if column == CROWD_MAX_ACC {
        return Some(d.crowd_max_acc_m_s2);
    }
    let r = column.strip_prefix("worst_")?;
    d.worst.iter().find(|(n, _)| *n == r).map(|(_, v)| *v)
}

impl MultiBridge {
    /// The design-level objectives reported for every evaluation: all of
    /// [`qzs_job::objectives::OBJECTIVES`], the crowd check's only when the search runs it.
    fn reported(&self) -> impl Iterator<Item = &'static str> + '_ {
        qzs_job::objectives::OBJECTIVES
            .iter()
            .map(|(n, _)| *n)
            .filter(|n| self.inner.uses_crowd() || !qzs_job::objectives::needs_crowd(n))
    }
}

impl crate::nsga2::MultiProblem for MultiBridge {
    fn dim(&self) -> usize {
        Problem::dim(&self.inner)
    }

    fn bounds(&self) -> Vec<[f64; 2]> {
        Problem::bounds(&self.inner)
    }

    fn objective_names(&self) -> Vec<String> {
        self.inner.config.objectives.clone()
    }

    fn evaluate(&self, x: &[f64]) -> crate::nsga2::MultiEvaluation {
        let d = self.inner.evaluate_detail(x);
        let value = |n: &str| qzs_job::objectives::value(n, |c| design_value(&d, c));
        let mut derived: Vec<f64> = d
            .eval
            .derived
            .iter()
            .take(MULTI_DERIVED.len())
            .copied()
            .collect();
        derived.extend(self.reported().map(value));
        without_undefined_objectives(crate::nsga2::MultiEvaluation {
            objectives: self
                .inner
                .config
                .objectives
                .iter()
                .map(|n| value(n))
                .collect(),
            feasible: d.eval.feasible,
            violation: d.eval.violation,
            status: d.eval.status,
            derived,
        })
    }

    fn variable_names(&self) -> Vec<String> {
        Problem::variable_names(&self.inner)
    }

    fn derived_names(&self) -> Vec<String> {
        MULTI_DERIVED
            .iter()
            .copied()
            .chain(self.reported())
            .map(String::from)
            .collect()
    }
}

/// A design that passes every check but has an objective without a finite value is
/// infeasible as in the single-objective search (status `diverged`, [`RUN_PENALTY`]), so
/// that `evaluations.parquet` says what the search did with it ([`MultiEvaluation::cv`]
/// already ranks it last).
///
/// [`MultiEvaluation::cv`]: crate::nsga2::MultiEvaluation::cv
fn without_undefined_objectives(
    mut e: crate::nsga2::MultiEvaluation,
) -> crate::nsga2::MultiEvaluation {
    if e.feasible && !e.objectives.iter().all(|v| v.is_finite()) {
        e.feasible = false;
        e.violation += RUN_PENALTY;
        e.status = Status::Diverged.name().to_string();
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_feasible_design_without_a_finite_objective_is_recorded_infeasible() {
        let e = |objectives: Vec<f64>, feasible: bool| crate::nsga2::MultiEvaluation {
            objectives,
            feasible,
            violation: if feasible { 0.0 } else { 0.5 },
            status: if feasible { "ok" } else { "inadmissible" }.into(),
            derived: vec![],
        };
        let undefined = without_undefined_objectives(e(vec![0.01, f64::NAN], true));
        assert!(!undefined.feasible);
        assert_eq!(undefined.status, "diverged");
        assert_eq!(undefined.violation, RUN_PENALTY);
        assert_eq!(undefined.cv(), RUN_PENALTY);
        let ok = e(vec![0.01, 0.2], true);
        assert_eq!(without_undefined_objectives(ok.clone()), ok);
        // An infeasible design keeps its own status and violation.
        let inadmissible = without_undefined_objectives(e(vec![0.01, f64::NAN], false));
        assert!(!inadmissible.feasible);
        assert_eq!(inadmissible.status, "inadmissible");
        assert_eq!(inadmissible.violation, 0.5);
    }

    fn job(text: &str) -> Job {
        Job::parse(text, &[]).unwrap()
    }

    #[test]
    fn variables_are_checked_against_the_job() {
        let j = job("[optimize.variables]\n\"support.theta0_deg\" = [5.0, 95.0]\n");
        let c = OptimizeConfig::parse(j.optimize_table()).unwrap();
        match BridgeProblem::new(j, c) {
            Err(OptimizeError::Invalid { key, .. }) => {
                assert_eq!(key, "variables.\"support.theta0_deg\"")
            }
            other => panic!("{other:?}"),
        }
        let j = job("[optimize.variables]\n\"support.beta_s\" = [0.7, 1.0]\n\"support.k_h_n_per_m\" = [1e5, 2e6]\n");
        let c = OptimizeConfig::parse(j.optimize_table()).unwrap();
        assert!(matches!(
            BridgeProblem::new(j, c),
            Err(OptimizeError::Invalid { .. })
        ));
        let j = job("[optimize.variables]\n\"support.nonsense_m\" = [1, 2]\n");
        let c = OptimizeConfig::parse(j.optimize_table()).unwrap();
        assert!(matches!(
            BridgeProblem::new(j, c),
            Err(OptimizeError::Invalid { .. })
        ));
    }

    #[test]
    fn column_names_are_flattened_keys() {
        let j = job("[optimize.variables]\n\"support.left.theta0_deg\" = [20, 60]\n\"support.right.theta0_deg\" = [20, 60]\n\"support.lambda_n_s_per_m\" = [0, 1]\n");
        let c = OptimizeConfig::parse(j.optimize_table()).unwrap();
        let p = BridgeProblem::new(j, c).unwrap();
        assert_eq!(
            p.variable_names(),
            [
                "support_left_theta0_deg",
                "support_right_theta0_deg",
                "lambda_n_s_per_m"
            ]
        );
    }

    #[test]
    fn best_job_replaces_the_alternative_key_and_parses_to_the_same_model() {
        let j = job("[support]\nbeta_s = 0.9\n");
        let c = OptimizeConfig::parse(None).unwrap();
        let p = BridgeProblem::new(j, c).unwrap();
        let x = vec![40.0, 5.0e5, 1.0e4];
        let rec = Record {
            generation: 3,
            index: 1,
            x: x.clone(),
            eval: Evaluation {
                derived: vec![1.0, 2.0, 0.9, 2.1],
                ..Evaluation::feasible(0.01)
            },
        };
        let text = p.best_job_text(&rec);
        let back = Job::parse(&text, &[]).unwrap();
        let mut want = p.model(&x).unwrap();
        want.pedestrian.fp_hz = 2.1;
        assert_eq!(back.model, want);
    }
}
