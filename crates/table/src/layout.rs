//! The column layout of a job's tables: axis column names, schemas, id arithmetic.

use arrow_schema::{DataType, Field, Schema, SchemaRef};
use qzs_job::{AxisValue, Grid, FP_KEY};
use std::collections::HashSet;
use std::sync::Arc;

/// The responses of docs/model.md §6, in column order (all f64, null where not computed).
pub const RESPONSES: [&str; 11] = qzs_solver::Responses::NAMES;

/// The responses whose worst case over f_p is in `designs.parquet`:
/// (response column, stem of the `fp_at_worst_<stem>_hz` column).
pub const WORST: [(&str, &str); 10] = [
    ("max_defl_m", "max_defl"),
    ("max_flex_m", "max_flex"),
    ("max_acc_m_s2", "max_acc"),
    ("mtvv_acc_m_s2", "mtvv_acc"),
    ("rms_defl_m", "rms_defl"),
    ("rms_acc_m_s2", "rms_acc"),
    ("max_stroke_left_m", "max_stroke_left"),
    ("max_stroke_right_m", "max_stroke_right"),
    ("max_support_force_left_n", "max_support_force_left"),
    ("max_support_force_right_n", "max_support_force_right"),
];

/// A derived (resolved) value that has its own column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Derived {
    KvLeft,
    KhLeft,
    BetaLeft,
    KvRight,
    KhRight,
    BetaRight,
    Speed,
}

impl Derived {
    pub(crate) const DESIGN: [Derived; 6] = [
        Derived::KvLeft,
        Derived::KhLeft,
        Derived::BetaLeft,
        Derived::KvRight,
        Derived::KhRight,
        Derived::BetaRight,
    ];
    pub(crate) fn column(self) -> &'static str {
        match self {
            Derived::KvLeft => "k_v_n_per_m",
            Derived::KhLeft => "k_h_n_per_m",
            Derived::BetaLeft => "beta_s",
            Derived::KvRight => "k_v_right_n_per_m",
            Derived::KhRight => "k_h_right_n_per_m",
            Derived::BetaRight => "beta_s_right",
            Derived::Speed => "speed_m_per_s",
        }
    }
    fn from_column(name: &str) -> Option<Derived> {
        Derived::DESIGN
            .into_iter()
            .chain([Derived::Speed])
            .find(|d| d.column() == name)
    }
}

/// The static columns of `designs.parquet` after the axes and derived values (name, type, nullable).
pub(crate) fn design_static_fields() -> Vec<Field> {
    let mut f = vec![
        Field::new("design_status", status_type(), false),
        Field::new("equilibrium_found", DataType::Boolean, false),
        Field::new("stable", DataType::Boolean, false),
        Field::new("negative_stiffness_in_stroke", DataType::Boolean, false),
        Field::new("admissible", DataType::Boolean, false),
        Field::new("k_lin_left_n_per_m", DataType::Float64, true),
        Field::new("k_lin_right_n_per_m", DataType::Float64, true),
        Field::new("z_s_left_m", DataType::Float64, true),
        Field::new("z_s_right_m", DataType::Float64, true),
    ];
    for i in 1..=4 {
        f.push(Field::new(format!("f{i}_hz"), DataType::Float64, true));
    }
    f.push(Field::new("frequencies_hz", list_f64_type(), false));
    f
}

/// The per-design worst-case and count columns of `designs.parquet`.
pub(crate) fn design_worst_fields() -> Vec<Field> {
    let mut f = Vec::new();
    for (r, stem) in WORST {
        f.push(Field::new(format!("worst_{r}"), DataType::Float64, true));
        f.push(Field::new(
            format!("fp_at_worst_{stem}_hz"),
            DataType::Float64,
            true,
        ));
    }
    // The comfort class of the worst peak acceleration (docs/model.md §6).
    f.push(Field::new("comfort_class", DataType::Utf8, true));
    for name in COUNT_COLUMNS {
        f.push(Field::new(name, DataType::UInt32, false));
    }
    f.push(Field::new("all_ok", DataType::Boolean, false));
    f.extend(accuracy_fields());
    f
}

/// The error-control columns of runs and designs (docs/numerics.md, "Error control"):
/// steps per pacing period, estimated relative error, whether it holds `solver.rtol`;
/// null where the fast scheme did not integrate.
pub(crate) fn accuracy_fields() -> Vec<Field> {
    vec![
        Field::new("steps_per_period", DataType::UInt32, true),
        Field::new("est_rel_err", DataType::Float64, true),
        Field::new("tolerance_met", DataType::Boolean, true),
    ]
}

/// Count columns of `designs.parquet`: total, then one per status in `Status::ALL` order.
pub(crate) const COUNT_COLUMNS: [&str; 7] = [
    "runs_total",
    "runs_ok",
    "runs_unstable",
    "runs_no_equilibrium",
    "runs_stroke_exceeded",
    "runs_diverged",
    "runs_tolerance_not_met",
];

/// Static-result columns carried by every chunk row, so designs can be rebuilt from chunks alone.
pub(crate) fn chunk_static_fields() -> Vec<Field> {
    use DataType::{Boolean, Float64, Utf8};
    // Each end's columns `static_{end}_{name}`: (name, type, nullable).
    let per_end = [
        ("kind", Utf8, false),
        ("k_v_n_per_m", Float64, true),
        ("k_h_n_per_m", Float64, true),
        ("beta_s", Float64, true),
        ("static_load_n", Float64, true),
        ("z_s_m", Float64, true),
        ("k_lin_n_per_m", Float64, true),
        ("stroke_down_m", Float64, true),
        ("stroke_up_m", Float64, true),
        ("equilibrium_found", Boolean, false),
        ("stable", Boolean, false),
        ("negative_stiffness_in_stroke", Boolean, false),
        ("admissible", Boolean, false),
    ];
    let mut f = vec![Field::new("static_status", status_type(), false)];
    for end in ["left", "right"] {
        f.extend(per_end.iter().map(|(name, ty, nullable)| {
            Field::new(format!("static_{end}_{name}"), ty.clone(), *nullable)
        }));
    }
    f.push(Field::new("static_frequencies_hz", list_f64_type(), false));
    // The design's crowd check as text (null without one), see `CrowdRow::to_text`.
    f.push(Field::new("static_crowd", DataType::Utf8, true));
    f
}

/// The crowd-check columns of `designs.parquet` (docs/model.md §4b), after every other column;
/// null where the job has no `[crowd]`.
pub(crate) fn design_crowd_fields() -> Vec<Field> {
    use DataType::{Float64, UInt32, Utf8};
    [
        ("crowd_traffic_class", Utf8),
        ("crowd_density_p_per_m2", Float64),
        ("crowd_design_status", Utf8),
        ("crowd_max_acc_m_s2", Float64),
        ("crowd_mode", UInt32),
        ("crowd_f_hz", Float64),
        ("crowd_at_x_m", Float64),
        ("crowd_comfort_class", Utf8),
        ("crowd_k_lin_left_n_per_m", Float64),
        ("crowd_k_lin_right_n_per_m", Float64),
        ("crowd_z_s_left_m", Float64),
        ("crowd_z_s_right_m", Float64),
    ]
    .into_iter()
    .map(|(name, ty)| Field::new(name, ty, true))
    .collect()
}

/// The Arrow type of status columns: dictionary-encoded strings.
pub(crate) fn status_type() -> DataType {
    DataType::Dictionary(Box::new(DataType::UInt8), Box::new(DataType::Utf8))
}

/// List of nullable f64.
pub(crate) fn list_f64_type() -> DataType {
    DataType::List(Arc::new(Field::new("item", DataType::Float64, true)))
}

/// One design axis as a column.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AxisColumn {
    /// Dotted job key.
    pub key: String,
    /// Column name.
    pub column: String,
    /// Text column (some value is text) instead of f64.
    pub text: bool,
    /// The axis shares its column with this derived value (the column holds the derived value).
    pub folded: Option<Derived>,
    /// The axis values in declared order.
    pub values: Vec<AxisValue>,
}

impl AxisColumn {
    /// The text written for value `i` of a text column.
    pub fn text_of(&self, i: usize) -> String {
        match &self.values[i] {
            AxisValue::Text(s) => s.clone(),
            AxisValue::Number(x) => format!("{x}"),
        }
    }
}

/// Column layout of a job's tables, derived from its grid.
///
/// Axis columns are named by the dotted job key without its first section
/// (`support.theta0_deg` → `theta0_deg`, `support.left.theta0_deg` →
/// `left_theta0_deg`); when two axes (or an axis and a fixed column) would
/// collide, the full key with `.` → `_` is used (`support_left_theta0_deg`).
/// A numeric axis whose short name is a derived column (`beta_s`,
/// `k_h_n_per_m`, `k_v_n_per_m`, `speed_m_per_s`, ...) is emitted once, in
/// the derived column, holding the value in force (equal to the axis value
/// wherever the key applies).
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub(crate) axes: Vec<AxisColumn>,
    /// Sizes of all axes in declared order (f_p included).
    pub(crate) sizes: Vec<u64>,
    /// Position of the f_p axis among all axes, if declared.
    pub(crate) fp_position: Option<usize>,
    /// Number of designs.
    pub(crate) design_count: u64,
    /// Runs per design (1 without an f_p axis).
    pub(crate) fp_count: u64,
    /// Product of the sizes of the axes declared after f_p (1 if f_p is last or absent).
    pub(crate) lo_count: u64,
}

/// Names of the fixed (non-axis) columns of all tables, which an axis column must not take.
fn fixed_names() -> HashSet<String> {
    let mut s: HashSet<String> = ["run_id", "design_id", "fp_hz", "status", "error"]
        .iter()
        .map(|x| x.to_string())
        .collect();
    s.extend(RESPONSES.iter().map(|x| x.to_string()));
    s.extend(design_static_fields().iter().map(|f| f.name().clone()));
    s.extend(design_worst_fields().iter().map(|f| f.name().clone()));
    s.extend(chunk_static_fields().iter().map(|f| f.name().clone()));
    s
}

fn short_name(key: &str) -> String {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.len() > 1 {
        parts[1..].join("_")
    } else {
        key.to_string()
    }
}

fn full_name(key: &str) -> String {
    key.replace('.', "_")
}

impl Layout {
    /// The layout of `grid`'s tables.
    pub fn new(grid: &Grid) -> Layout {
        let fixed = fixed_names();
        let design_axes: Vec<_> = grid.axes.iter().filter(|a| a.key != FP_KEY).collect();
        let shorts: Vec<String> = design_axes.iter().map(|a| short_name(&a.key)).collect();
        let mut axes = Vec::new();
        for (a, short) in design_axes.iter().zip(&shorts) {
            let text = a.values.iter().any(|v| matches!(v, AxisValue::Text(_)));
            let dup = shorts.iter().filter(|s| *s == short).count() > 1;
            let derived = Derived::from_column(short);
            let (column, folded) = if dup || fixed.contains(short) || short.starts_with("static_") {
                (full_name(&a.key), None)
            } else if let Some(d) = derived {
                if text {
                    (full_name(&a.key), None)
                } else {
                    (short.clone(), Some(d))
                }
            } else {
                (short.clone(), None)
            };
            axes.push(AxisColumn {
                key: a.key.clone(),
                column,
                text,
                folded,
                values: a.values.clone(),
            });
        }
        let sizes: Vec<u64> = grid.axes.iter().map(|a| a.values.len() as u64).collect();
        let fp_position = grid.axes.iter().position(|a| a.key == FP_KEY);
        let fp_count = fp_position.map_or(1, |p| sizes[p]);
        let lo_count = fp_position.map_or(1, |p| sizes[p + 1..].iter().product());
        Layout {
            design_count: axes.iter().map(|a| a.values.len() as u64).product(),
            axes,
            sizes,
            fp_position,
            fp_count,
            lo_count,
        }
    }

    /// Number of designs of the grid.
    pub fn design_count(&self) -> u64 {
        self.design_count
    }
    /// Number of runs of the grid (designs × pacing frequencies).
    pub fn run_count(&self) -> u64 {
        self.design_count * self.fp_count
    }
    /// Runs per design.
    pub fn fp_count(&self) -> u64 {
        self.fp_count
    }
    /// Whether the grid declares an f_p axis.
    pub fn has_fp_axis(&self) -> bool {
        self.fp_position.is_some()
    }
    /// True when the runs of a design have consecutive ids (f_p is the last declared axis, or absent),
    /// so chunk order is run-id order.
    pub fn runs_contiguous(&self) -> bool {
        self.lo_count == 1
    }
    /// The column names of the design axes, in declared order (folded axes under their derived name).
    pub fn axis_columns(&self) -> Vec<(&str, &str)> {
        self.axes
            .iter()
            .map(|a| (a.key.as_str(), a.column.as_str()))
            .collect()
    }

    /// The index along each design axis of `design_id` (first declared axis most significant).
    pub(crate) fn design_digits(&self, design_id: u64) -> Option<Vec<usize>> {
        if design_id >= self.design_count {
            return None;
        }
        let mut digits = vec![0usize; self.axes.len()];
        let mut rest = design_id;
        for (d, a) in digits.iter_mut().zip(&self.axes).rev() {
            let n = a.values.len() as u64;
            *d = (rest % n) as usize;
            rest /= n;
        }
        Some(digits)
    }

    /// The value along each design axis of `design_id`, in declared order, or None if out
    /// of range.
    pub(crate) fn design_axis_values(&self, design_id: u64) -> Option<Vec<AxisValue>> {
        let digits = self.design_digits(design_id)?;
        Some(
            self.axes
                .iter()
                .zip(&digits)
                .map(|(a, &k)| a.values[k].clone())
                .collect(),
        )
    }

    /// (design id, f_p index) of `run_id`, or None if out of range.
    pub fn split_run_id(&self, run_id: u64) -> Option<(u64, u64)> {
        if run_id >= self.run_count() {
            return None;
        }
        let mut rest = run_id;
        let mut digits = vec![0u64; self.sizes.len()];
        for (d, n) in digits.iter_mut().zip(&self.sizes).rev() {
            *d = rest % n;
            rest /= n;
        }
        let mut design = 0u64;
        let mut fp = 0u64;
        for (i, (d, n)) in digits.into_iter().zip(&self.sizes).enumerate() {
            if Some(i) == self.fp_position {
                fp = d;
            } else {
                design = design * n + d;
            }
        }
        Some((design, fp))
    }

    /// The run id of design `design_id` at f_p index `fp_index` (mixed radix over all axes in declared order).
    pub fn run_id(&self, design_id: u64, fp_index: u64) -> Option<u64> {
        let digits = self.design_digits(design_id)?;
        if fp_index >= self.fp_count {
            return None;
        }
        let mut digits = digits.into_iter();
        let mut id = 0u64;
        for (i, n) in self.sizes.iter().enumerate() {
            let d = if Some(i) == self.fp_position {
                fp_index
            } else {
                digits.next()? as u64
            };
            id = id * n + d;
        }
        Some(id)
    }

    /// The axis value columns (non-folded) as fields.
    fn axis_fields(&self) -> Vec<Field> {
        self.axes
            .iter()
            .filter(|a| a.folded.is_none())
            .map(|a| {
                let t = if a.text {
                    DataType::Utf8
                } else {
                    DataType::Float64
                };
                Field::new(a.column.clone(), t, false)
            })
            .collect()
    }

    /// Fields of `runs.parquet`, in order.
    pub(crate) fn runs_fields(&self) -> Vec<Field> {
        let mut f = vec![
            Field::new("run_id", DataType::UInt64, false),
            Field::new("design_id", DataType::UInt64, false),
        ];
        f.extend(self.axis_fields());
        f.push(Field::new("fp_hz", DataType::Float64, false));
        for d in Derived::DESIGN.into_iter().chain([Derived::Speed]) {
            f.push(Field::new(d.column(), DataType::Float64, true));
        }
        for r in RESPONSES {
            f.push(Field::new(r, DataType::Float64, true));
        }
        f.push(Field::new("status", status_type(), false));
        f.push(Field::new("error", DataType::Utf8, true));
        f.extend(accuracy_fields());
        f
    }

    /// Schema of `runs.parquet`.
    pub fn runs_schema(&self) -> SchemaRef {
        Arc::new(Schema::new(self.runs_fields()))
    }

    /// Schema of chunk files: the runs columns, then the `static_*` columns.
    pub fn chunk_schema(&self) -> SchemaRef {
        let mut f = self.runs_fields();
        f.extend(chunk_static_fields());
        Arc::new(Schema::new(f))
    }

    /// Schema of `designs.parquet`.
    pub fn designs_schema(&self) -> SchemaRef {
        let mut f = vec![Field::new("design_id", DataType::UInt64, false)];
        f.extend(self.axis_fields());
        for d in Derived::DESIGN {
            f.push(Field::new(d.column(), DataType::Float64, true));
        }
        // A speed axis (folded into `speed_m_per_s`) keeps its value column in designs.
        if self.axes.iter().any(|a| a.folded == Some(Derived::Speed)) {
            f.push(Field::new(
                Derived::Speed.column(),
                DataType::Float64,
                false,
            ));
        }
        f.extend(design_static_fields());
        f.extend(design_worst_fields());
        f.extend(design_crowd_fields());
        Arc::new(Schema::new(f))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use qzs_job::Axis;

    fn axis(key: &str, values: &[f64]) -> Axis {
        Axis {
            key: key.to_string(),
            values: values.iter().map(|&x| AxisValue::Number(x)).collect(),
        }
    }

    #[test]
    fn names_are_flattened_and_collisions_use_full_keys() {
        let grid = Grid {
            axes: vec![
                axis("support.theta0_deg", &[30.0, 40.0]),
                axis("support.left.theta0_deg", &[30.0]),
                axis("support.beta_s", &[0.8, 0.9]),
                axis("bridge.length_m", &[50.0]),
                axis("pedestrian.length_m", &[1.0]),
                axis("pedestrian.fp_hz", &[1.5, 2.0, 2.5]),
                Axis {
                    key: "support.k_v_n_per_m".into(),
                    values: vec![AxisValue::Text("analytic".into()), AxisValue::Number(4e5)],
                },
            ],
        };
        let l = Layout::new(&grid);
        let cols: Vec<_> = l.axis_columns().into_iter().map(|(_, c)| c).collect();
        assert_eq!(
            cols,
            [
                "theta0_deg",
                "left_theta0_deg",
                "beta_s",
                "bridge_length_m",
                "pedestrian_length_m",
                "support_k_v_n_per_m"
            ]
        );
        assert_eq!(l.axes[2].folded, Some(Derived::BetaLeft));
        assert!(l.axes[5].text);
        let names: Vec<String> = l
            .runs_schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(names.iter().filter(|n| *n == "beta_s").count(), 1);
        assert!(names.contains(&"fp_hz".to_string()));
        assert!(!names.contains(&"support_beta_s".to_string()));
        assert_eq!(l.design_count(), 2 * 2 * 2);
        assert_eq!(l.run_count(), 2 * 2 * 2 * 3);
        assert!(!l.runs_contiguous());
    }

    #[test]
    fn run_ids_are_mixed_radix_in_declared_order() {
        // axes: A(2), fp(3), B(4): run id = a*12 + f*4 + b; design id = a*4 + b.
        let grid = Grid {
            axes: vec![
                axis("support.theta0_deg", &[1.0, 2.0]),
                axis("pedestrian.fp_hz", &[1.5, 2.0, 2.5]),
                axis("support.lambda_n_s_per_m", &[0.0, 1.0, 2.0, 3.0]),
            ],
        };
        let l = Layout::new(&grid);
        assert_eq!(l.lo_count, 4);
        for a in 0..2u64 {
            for f in 0..3u64 {
                for b in 0..4u64 {
                    let run = a * 12 + f * 4 + b;
                    let design = a * 4 + b;
                    assert_eq!(l.run_id(design, f), Some(run));
                    assert_eq!(l.split_run_id(run), Some((design, f)));
                }
            }
        }
        assert_eq!(l.split_run_id(24), None);
        assert_eq!(l.design_digits(7), Some(vec![1, 3]));
        let last = Layout::new(&Grid {
            axes: vec![
                grid.axes[0].clone(),
                grid.axes[2].clone(),
                grid.axes[1].clone(),
            ],
        });
        assert!(last.runs_contiguous());
        assert_eq!(last.run_id(5, 2), Some(17));
        let none = Layout::new(&Grid {
            axes: vec![grid.axes[0].clone()],
        });
        assert_eq!(none.run_count(), 2);
        assert_eq!(none.run_id(1, 0), Some(1));
    }
}
