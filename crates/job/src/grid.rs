//! The sweep grid: axes, ranges, and the mixed-radix ids of designs and runs.

use crate::keys::{check_field, set_field, unknown, Field, Settings};
use crate::{JobError, FP_KEY};
use toml::Value;

/// One value of a grid axis.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValue {
    /// A number (in the unit of the key).
    Number(f64),
    /// A string (e.g. a support kind or load model).
    Text(String),
}

impl AxisValue {
    /// The value as a TOML value.
    pub fn to_toml(&self) -> Value {
        match self {
            AxisValue::Number(x) => Value::Float(*x),
            AxisValue::Text(s) => Value::String(s.clone()),
        }
    }
    /// The number, if the value is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            AxisValue::Number(x) => Some(*x),
            AxisValue::Text(_) => None,
        }
    }
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Number(x) => f.write_str(&crate::keys::fmt_num(*x)),
            AxisValue::Text(s) => write!(f, "\"{s}\""),
        }
    }
}

/// One axis of the grid: a dotted job key and its values in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted job key, e.g. `support.theta0_deg`.
    pub key: String,
    /// Values, in the declared order.
    pub values: Vec<AxisValue>,
}

/// The grid of a sweep: axes in declared order.
///
/// Ids are mixed-radix indices, counting from 0: the first declared axis is
/// the most significant digit, the last declared axis the fastest. A design
/// id runs over the axes other than f_p; a run id over all axes.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// All axes in declared order (the f_p axis included, if declared).
    pub axes: Vec<Axis>,
}

/// Most values one range may produce.
const MAX_RANGE_VALUES: f64 = 1.0e7;

/// Rounds to 12 significant digits, so that `1.5 + 17·0.03` is 2.01, not 2.0100000000000002.
fn round12(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.11e}").parse().unwrap_or(x)
}

fn bad_axis(key: &str, message: impl Into<String>) -> JobError {
    JobError::BadAxis {
        key: key.to_string(),
        message: message.into(),
    }
}

fn range_number(key: &str, t: &toml::Table, name: &str) -> Result<f64, JobError> {
    match t.get(name) {
        Some(Value::Float(x)) if x.is_finite() => Ok(*x),
        Some(Value::Integer(i)) => Ok(*i as f64),
        Some(v) => Err(bad_axis(
            key,
            format!("`{name}` must be a finite number, found {v}"),
        )),
        None => Err(bad_axis(
            key,
            format!("a range needs `{name}`: {{ from, to, step }} or {{ from, to, count }}"),
        )),
    }
}

/// The values of a range `{ from, to, step }` (inclusive end) or `{ from, to, count }`.
fn range_values(key: &str, t: &toml::Table) -> Result<Vec<f64>, JobError> {
    for k in t.keys() {
        if !["from", "to", "step", "count"].contains(&k.as_str()) {
            return Err(bad_axis(
                key,
                format!("unknown range key `{k}`: a range is {{ from, to, step }} or {{ from, to, count }}"),
            ));
        }
    }
    let from = range_number(key, t, "from")?;
    let to = range_number(key, t, "to")?;
    match (t.get("step"), t.get("count")) {
        (Some(_), Some(_)) => Err(bad_axis(key, "give `step` or `count`, not both")),
        (None, None) => Err(bad_axis(key, "a range needs `step` or `count`")),
        (Some(_), None) => {
            let step = range_number(key, t, "step")?;
            if step == 0.0 {
                return Err(bad_axis(key, "`step` must not be 0"));
            }
            let q = (to - from) / step;
            if q < -1e-9 {
                return Err(bad_axis(
                    key,
                    format!(
                        "from {from} to {to} in steps of {step} has no values: the step must \
                         go from `from` towards `to` (a negative step counts down)"
                    ),
                ));
            }
            let n = (q + 1e-9).floor() + 1.0;
            if n > MAX_RANGE_VALUES {
                return Err(bad_axis(
                    key,
                    format!("{n} values: at most {MAX_RANGE_VALUES} per axis"),
                ));
            }
            let n = n as usize;
            Ok((0..n)
                .map(|i| {
                    let v = from + i as f64 * step;
                    if i + 1 == n && (v - to).abs() <= 1e-9 * step.abs() {
                        to
                    } else {
                        round12(v)
                    }
                })
                .collect())
        }
        (None, Some(c)) => {
            let count = match c {
                Value::Integer(i) => *i,
                v => {
                    return Err(bad_axis(
                        key,
                        format!("`count` must be an integer, found {v}"),
                    ))
                }
            };
            if count < 1 {
                return Err(bad_axis(
                    key,
                    format!("count {count}: a range has at least 1 value"),
                ));
            }
            if count as f64 > MAX_RANGE_VALUES {
                return Err(bad_axis(
                    key,
                    format!("count {count}: at most {MAX_RANGE_VALUES} per axis"),
                ));
            }
            if count == 1 {
                return if from == to {
                    Ok(vec![from])
                } else {
                    Err(bad_axis(
                        key,
                        format!(
                            "count 1 from {from} to {to}: both ends are included, so a range \
                             with from ≠ to has a count ≥ 2"
                        ),
                    ))
                };
            }
            let n = count as usize;
            Ok((0..n)
                .map(|i| {
                    if i + 1 == n {
                        to
                    } else {
                        round12(from + (to - from) * i as f64 / (n - 1) as f64)
                    }
                })
                .collect())
        }
    }
}

/// The values of one axis as written (a list or a range).
fn axis_values(key: &str, v: &Value) -> Result<Vec<AxisValue>, JobError> {
    let values = match v {
        Value::Array(a) => a
            .iter()
            .map(|x| match x {
                Value::Float(f) => Ok(AxisValue::Number(*f)),
                Value::Integer(i) => Ok(AxisValue::Number(*i as f64)),
                Value::String(s) => Ok(AxisValue::Text(s.clone())),
                other => Err(bad_axis(
                    key,
                    format!("axis values are numbers or strings, found {other}"),
                )),
            })
            .collect::<Result<Vec<_>, _>>()?,
        Value::Table(t) => range_values(key, t)?
            .into_iter()
            .map(AxisValue::Number)
            .collect(),
        other => {
            return Err(bad_axis(
                key,
                format!(
                "an axis is a list or {{ from, to, step }} / {{ from, to, count }}, found {other}"
            ),
            ))
        }
    };
    if values.is_empty() {
        return Err(JobError::EmptyAxis {
            key: key.to_string(),
        });
    }
    // Each value is one design per point of the other axes: a repeat would compute the
    // same designs twice under two ids, and leave a plot two designs for one cell.
    for (j, b) in values.iter().enumerate() {
        if let Some(i) = values[..j].iter().position(|a| a == b) {
            return Err(bad_axis(
                key,
                format!(
                    "the value {} is given twice (values {} and {}): each value of an axis \
                     must differ",
                    b.to_toml(),
                    i + 1,
                    j + 1
                ),
            ));
        }
    }
    Ok(values)
}

/// Checks one axis value against the key's type and range on top of `base`.
pub(crate) fn check_axis_value(
    base: &Settings,
    field: Field,
    key: &str,
    v: &AxisValue,
) -> Result<(), JobError> {
    let mut s = base.clone();
    set_field(&mut s, field, key, &v.to_toml())?;
    check_field(&s, field).map_err(|e| match e {
        JobError::OutOfRange { value, allowed, .. } => JobError::OutOfRange {
            key: key.to_string(),
            value,
            allowed: format!("{allowed} (a value of grid axis \"{key}\")"),
        },
        e => e,
    })
}

impl Grid {
    /// The study's grid (docs/job-reference.md, "The grid"), used when a job has no `[grid]`:
    /// θ0 5..60° step 2.5, β_s 0.7..1 (31), λ 0..50 kN·s/m (26), f_p 1.5..3 Hz step 0.03.
    pub fn study_default() -> Grid {
        let text = r#"
"support.theta0_deg" = { from = 5.0, to = 60.0, step = 2.5 }
"support.beta_s" = { from = 0.7, to = 1.0, count = 31 }
"support.lambda_n_s_per_m" = { from = 0.0, to = 50000.0, count = 26 }
"pedestrian.fp_hz" = { from = 1.5, to = 3.0, step = 0.03 }
"#;
        let t: toml::Table = text.parse().expect("default grid parses");
        Grid::parse(&t, &Settings::default()).expect("default grid is valid")
    }

    /// Parses and validates `[grid]` against the base settings.
    pub(crate) fn parse(t: &toml::Table, base: &Settings) -> Result<Grid, JobError> {
        let mut axes = Vec::new();
        let mut fields = Vec::new();
        for (key, v) in t {
            let Some(field) = Field::lookup(key) else {
                if v.is_table() && crate::keys::known_names().iter().any(|n| n == key) {
                    return Err(bad_axis(
                        key,
                        "a grid axis is named by its quoted dotted key, \"support.theta0_deg\" = […]; \
                         unquoted, TOML reads support.theta0_deg = […] as a table [support]",
                    ));
                }
                return Err(unknown(key));
            };
            if !field.is_scalar() {
                return Err(bad_axis(
                    key,
                    "this key takes a list and cannot be a grid axis",
                ));
            }
            if let Some(alt) = field.alternative() {
                if fields.contains(&alt) {
                    return Err(JobError::Conflict {
                        a: alt.dotted(),
                        b: key.clone(),
                    });
                }
            }
            let values = axis_values(key, v)?;
            for value in &values {
                check_axis_value(base, field, key, value)?;
            }
            fields.push(field);
            axes.push(Axis {
                key: key.clone(),
                values,
            });
        }
        let grid = Grid { axes };
        grid.checked_run_count()
            .ok_or_else(|| bad_axis("grid", "more than 2^64 runs"))?;
        Ok(grid)
    }

    /// The axes other than f_p, in declared order.
    pub fn design_axes(&self) -> Vec<&Axis> {
        self.axes.iter().filter(|a| a.key != FP_KEY).collect()
    }
    /// Number of designs (product of design-axis lengths; 1 without design axes).
    pub fn design_count(&self) -> u64 {
        self.design_axes()
            .iter()
            .map(|a| a.values.len() as u64)
            .product()
    }
    /// The f_p axis, if declared.
    pub fn fp_axis(&self) -> Option<&Axis> {
        self.axes.iter().find(|a| a.key == FP_KEY)
    }
    /// The pacing frequencies of every design, Hz: the f_p axis, or `[base_fp_hz]` without one.
    pub fn fp_values(&self, base_fp_hz: f64) -> Vec<f64> {
        match self.fp_axis() {
            Some(a) => a.values.iter().filter_map(AxisValue::as_f64).collect(),
            None => vec![base_fp_hz],
        }
    }
    /// Number of pacing frequencies per design (1 without an f_p axis).
    pub fn fp_count(&self) -> u64 {
        self.fp_axis().map_or(1, |a| a.values.len() as u64)
    }
    fn checked_run_count(&self) -> Option<u64> {
        self.axes
            .iter()
            .try_fold(1u64, |acc, a| acc.checked_mul(a.values.len() as u64))
    }
    /// Number of runs (designs × pacing frequencies).
    pub fn run_count(&self) -> u64 {
        self.design_count() * self.fp_count()
    }

    /// The index along each design axis of `design_id` (declared order).
    fn design_digits(&self, design_id: u64) -> Vec<usize> {
        assert!(
            design_id < self.design_count(),
            "design id {design_id} out of range (design count {})",
            self.design_count()
        );
        let axes = self.design_axes();
        let mut digits = vec![0usize; axes.len()];
        let mut rest = design_id;
        for (d, a) in digits.iter_mut().zip(&axes).rev() {
            let n = a.values.len() as u64;
            *d = (rest % n) as usize;
            rest /= n;
        }
        digits
    }

    /// The axis values of design `design_id` (counting from 0, < `design_count()`), in declared order.
    ///
    /// Panics if `design_id` is out of range.
    pub fn design_point(&self, design_id: u64) -> Vec<(&str, &AxisValue)> {
        let digits = self.design_digits(design_id);
        self.design_axes()
            .into_iter()
            .zip(digits)
            .map(|(a, i)| (a.key.as_str(), &a.values[i]))
            .collect()
    }

    /// The run id of design `design_id` at pacing frequency index `fp_index` (both counting from 0):
    /// the mixed-radix index over all axes in declared order.
    ///
    /// Panics if either index is out of range.
    pub fn run_id(&self, design_id: u64, fp_index: usize) -> u64 {
        assert!(
            (fp_index as u64) < self.fp_count(),
            "f_p index {fp_index} out of range"
        );
        let mut digits = self.design_digits(design_id).into_iter();
        let mut id = 0u64;
        for a in &self.axes {
            let d = if a.key == FP_KEY {
                fp_index
            } else {
                digits.next().expect("one digit per design axis")
            };
            id = id * a.values.len() as u64 + d as u64;
        }
        id
    }

    /// The inverse of [`Grid::run_id`]: (design id, f_p index) of a run id.
    ///
    /// Panics if `run_id` is out of range.
    pub fn split_run_id(&self, run_id: u64) -> (u64, usize) {
        assert!(run_id < self.run_count(), "run id {run_id} out of range");
        let mut rest = run_id;
        let mut digits = vec![0u64; self.axes.len()];
        for (d, a) in digits.iter_mut().zip(&self.axes).rev() {
            let n = a.values.len() as u64;
            *d = rest % n;
            rest /= n;
        }
        let mut design = 0u64;
        let mut fp = 0usize;
        for (d, a) in digits.into_iter().zip(&self.axes) {
            if a.key == FP_KEY {
                fp = d as usize;
            } else {
                design = design * a.values.len() as u64 + d;
            }
        }
        (design, fp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> Result<Grid, JobError> {
        Grid::parse(&text.parse::<toml::Table>().unwrap(), &Settings::default())
    }

    fn numbers(g: &Grid, i: usize) -> Vec<f64> {
        g.axes[i]
            .values
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    }

    #[test]
    fn study_default_has_the_documented_sizes() {
        let g = Grid::study_default();
        let lens: Vec<usize> = g.axes.iter().map(|a| a.values.len()).collect();
        assert_eq!(lens, vec![23, 31, 26, 51]);
        assert_eq!(g.design_count(), 23 * 31 * 26);
        assert_eq!(g.run_count(), 23 * 31 * 26 * 51);
        let fp = g.fp_values(2.0);
        assert_eq!(fp[0], 1.5);
        assert_eq!(fp[50], 3.0);
        assert_eq!(fp[17], 2.01);
        let theta = numbers(&g, 0);
        assert_eq!(theta[22], 60.0);
        let beta = numbers(&g, 1);
        assert_eq!(beta[0], 0.7);
        assert_eq!(beta[20], 0.9);
        assert_eq!(beta[30], 1.0);
        assert_eq!(numbers(&g, 2)[1], 2000.0);
    }

    #[test]
    fn step_ranges_include_the_end_robustly() {
        let g = grid(r#""support.theta0_deg" = { from = 5, to = 60, step = 2.5 }"#).unwrap();
        assert_eq!(g.axes[0].values.len(), 23);
        let g = grid(r#""pedestrian.fp_hz" = { from = 1.5, to = 3.0, step = 0.03 }"#).unwrap();
        assert_eq!(g.axes[0].values.len(), 51);
        let g = grid(r#""pedestrian.fp_hz" = { from = 0.1, to = 0.3, step = 0.1 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![0.1, 0.2, 0.3]);
        // The end is not reached: the last value is the last step below it.
        let g = grid(r#""pedestrian.fp_hz" = { from = 1.0, to = 2.05, step = 0.5 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![1.0, 1.5, 2.0]);
        // Descending with a negative step.
        let g = grid(r#""support.theta0_deg" = { from = 60, to = 50, step = -5 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![60.0, 55.0, 50.0]);
    }

    #[test]
    fn count_ranges_and_lists() {
        let g = grid(r#""support.beta_s" = { from = 0.7, to = 1.0, count = 4 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![0.7, 0.8, 0.9, 1.0]);
        let g = grid(r#""support.beta_s" = { from = 0.8, to = 0.8, count = 1 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![0.8]);
        let g = grid(r#""support.kind" = ["linear", "qzs"]"#).unwrap();
        assert_eq!(g.axes[0].values[1], AxisValue::Text("qzs".into()));
        let g = grid(r#""support.k_v_n_per_m" = ["analytic", 1e5]"#).unwrap();
        assert_eq!(g.axes[0].values.len(), 2);
        let g = grid(r#""solver.modes" = { from = 2, to = 6, step = 2 }"#).unwrap();
        assert_eq!(numbers(&g, 0), vec![2.0, 4.0, 6.0]);
    }

    #[test]
    fn bad_axes_are_rejected_naming_the_key() {
        let e = grid(r#""support.theta0_deg" = { from = 5, to = 95, step = 5 }"#).unwrap_err();
        assert!(
            matches!(&e, JobError::OutOfRange { key, value, .. } if key == "support.theta0_deg" && value == "90"),
            "{e}"
        );
        let e = grid(r#""support.theta0_deg" = [30, 95]"#).unwrap_err();
        assert!(
            e.to_string().contains("95") && e.to_string().contains("support.theta0_deg"),
            "{e}"
        );
        let e = grid(r#""support.beta_s" = []"#).unwrap_err();
        assert_eq!(
            e,
            JobError::EmptyAxis {
                key: "support.beta_s".into()
            }
        );
        let e = grid(r#""support.beta_s" = { from = 1, to = 0.5, step = 0.1 }"#).unwrap_err();
        assert!(matches!(e, JobError::BadAxis { .. }), "{e}");
        assert!(e.to_string().contains("no values"), "{e}");
        let e = grid(r#""support.beta_s" = { from = 1, to = 0.5, count = 0 }"#).unwrap_err();
        assert!(matches!(e, JobError::BadAxis { .. }), "{e}");
        let e = grid(r#""support.thta0_deg" = [30]"#).unwrap_err();
        assert!(
            e.to_string().contains("did you mean support.theta0_deg"),
            "{e}"
        );
        let e = grid(r#""support.kind" = ["linear", "magic"]"#).unwrap_err();
        assert!(
            e.to_string().contains("\"magic\"") && e.to_string().contains("\"rigid\""),
            "{e}"
        );
        let e = grid(r#""bridge.length_m" = ["long"]"#).unwrap_err();
        assert!(matches!(e, JobError::WrongType { .. }), "{e}");
        let e = grid(
            r#""support.beta_s" = [0.8]
"support.k_h_n_per_m" = [4e5]"#,
        )
        .unwrap_err();
        assert!(matches!(e, JobError::Conflict { .. }), "{e}");
        let e = grid(r#""support.beta_s" = { from = 0, to = 1, stpe = 0.1 }"#).unwrap_err();
        assert!(e.to_string().contains("stpe"), "{e}");
        let e = grid(r#""pedestrian.phases_rad" = [0.0]"#).unwrap_err();
        assert!(matches!(e, JobError::BadAxis { .. }), "{e}");
        let e = grid(r#""pedestrian.fp_hz" = { from = 0, to = 1, step = 0.5 }"#).unwrap_err();
        assert!(e.to_string().contains("pedestrian.fp_hz"), "{e}");
    }

    #[test]
    fn ids_are_mixed_radix_in_declared_order() {
        let g = grid(
            r#""support.theta0_deg" = [30, 40, 50]
"pedestrian.fp_hz" = [1.5, 2.0]
"support.beta_s" = [0.7, 0.8, 0.9, 1.0]"#,
        )
        .unwrap();
        assert_eq!(g.design_count(), 12);
        assert_eq!(g.run_count(), 24);
        // Last declared design axis fastest.
        let p = g.design_point(5);
        assert_eq!(p[0], ("support.theta0_deg", &AxisValue::Number(40.0)));
        assert_eq!(p[1], ("support.beta_s", &AxisValue::Number(0.8)));
        // Run id: theta (3) · fp (2) · beta (4), beta fastest.
        // theta index 1, fp index 1, beta index 1.
        assert_eq!(g.run_id(5, 1), (2 + 1) * 4 + 1);
        let mut seen = [false; 24];
        for d in 0..12 {
            for f in 0..2 {
                let r = g.run_id(d, f);
                assert!(!seen[r as usize]);
                seen[r as usize] = true;
                assert_eq!(g.split_run_id(r), (d, f));
            }
        }
        assert!(seen.iter().all(|s| *s));
    }

    #[test]
    fn without_fp_axis_run_id_is_design_id() {
        let g = grid(r#""support.beta_s" = [0.7, 0.8]"#).unwrap();
        assert_eq!(g.fp_values(2.2), vec![2.2]);
        assert_eq!(g.run_id(1, 0), 1);
        let empty = Grid { axes: vec![] };
        assert_eq!(empty.design_count(), 1);
        assert!(empty.design_point(0).is_empty());
        assert_eq!(empty.run_id(0, 0), 0);
    }
}
