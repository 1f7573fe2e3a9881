//! Building Arrow record batches from design outputs, and reading them back.

use crate::layout::{Derived, Layout, COUNT_COLUMNS, RESPONSES, WORST};
use crate::{DesignOutput, RunOutput, TableError};
use arrow_array::builder::{Float64Builder, ListBuilder};
use arrow_array::types::UInt8Type;
use arrow_array::{
    Array, ArrayRef, BooleanArray, DictionaryArray, Float64Array, ListArray, RecordBatch,
    StringArray, UInt32Array, UInt64Array, UInt8Array,
};
use arrow_schema::SchemaRef;
use qzs_job::AxisValue;
use qzs_solver::{Responses, Statics, Status, SupportKind, SupportStatics};
use std::path::Path;
use std::sync::Arc;

/// NaN → null.
pub(crate) fn opt(x: f64) -> Option<f64> {
    if x.is_nan() {
        None
    } else {
        Some(x)
    }
}

pub(crate) fn status_index(s: Status) -> u8 {
    Status::ALL
        .iter()
        .position(|x| *x == s)
        .expect("status in ALL") as u8
}

/// A dictionary array of statuses (dictionary: every status name in `Status::ALL` order).
pub(crate) fn status_array(keys: Vec<u8>) -> ArrayRef {
    let values = StringArray::from(Status::ALL.iter().map(|s| s.name()).collect::<Vec<_>>());
    Arc::new(
        DictionaryArray::<UInt8Type>::try_new(UInt8Array::from(keys), Arc::new(values))
            .expect("status keys are in range"),
    )
}

fn f64_array(v: Vec<Option<f64>>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

fn list_array(v: &[Vec<f64>]) -> ArrayRef {
    let mut b = ListBuilder::new(Float64Builder::new());
    for row in v {
        for &x in row {
            b.values().append_option(opt(x));
        }
        b.append(true);
    }
    Arc::new(b.finish())
}

fn derived_value(d: Derived, statics: &Statics, run: Option<&RunOutput>) -> f64 {
    match d {
        Derived::KvLeft => statics.left.k_v_n_per_m,
        Derived::KhLeft => statics.left.k_h_n_per_m,
        Derived::BetaLeft => statics.left.beta_s,
        Derived::KvRight => statics.right.k_v_n_per_m,
        Derived::KhRight => statics.right.k_h_n_per_m,
        Derived::BetaRight => statics.right.beta_s,
        Derived::Speed => run.map_or(f64::NAN, |r| r.result.speed_m_per_s),
    }
}

/// Column buffers of axis values.
enum AxisBuf {
    Number(Vec<f64>),
    Text(Vec<String>),
}

impl AxisBuf {
    fn new(layout: &Layout) -> Vec<AxisBuf> {
        layout
            .axes
            .iter()
            .filter(|a| a.folded.is_none())
            .map(|a| {
                if a.text {
                    AxisBuf::Text(Vec::new())
                } else {
                    AxisBuf::Number(Vec::new())
                }
            })
            .collect()
    }
    fn push_design(bufs: &mut [AxisBuf], layout: &Layout, digits: &[usize]) {
        let cols = layout
            .axes
            .iter()
            .zip(digits)
            .filter(|(a, _)| a.folded.is_none());
        for (buf, (a, &i)) in bufs.iter_mut().zip(cols) {
            match buf {
                AxisBuf::Number(v) => v.push(a.values[i].as_f64().unwrap_or(f64::NAN)),
                AxisBuf::Text(v) => v.push(a.text_of(i)),
            }
        }
    }
    fn finish(self) -> ArrayRef {
        match self {
            AxisBuf::Number(v) => Arc::new(Float64Array::from(v)),
            AxisBuf::Text(v) => Arc::new(StringArray::from(v)),
        }
    }
}

/// Digits of a design, after checking its id and axis values against the layout.
pub(crate) fn checked_digits(
    layout: &Layout,
    d: &DesignOutput,
    path: &Path,
) -> Result<Vec<usize>, TableError> {
    let bad = |column: &str, message: String| TableError::BadValue {
        path: path.to_path_buf(),
        row: 0,
        column: column.to_string(),
        message,
    };
    let digits = layout.design_digits(d.design_id).ok_or_else(|| {
        bad(
            "design_id",
            format!(
                "design id {} out of range (design count {})",
                d.design_id, layout.design_count
            ),
        )
    })?;
    if d.axis_values.len() != layout.axes.len() {
        return Err(bad(
            "design_id",
            format!(
                "design {}: {} axis values, the grid has {} design axes",
                d.design_id,
                d.axis_values.len(),
                layout.axes.len()
            ),
        ));
    }
    for ((a, &i), v) in layout.axes.iter().zip(&digits).zip(&d.axis_values) {
        if !axis_value_eq(&a.values[i], v) {
            return Err(bad(
                &a.column,
                format!(
                    "design {}: axis value {v:?}, the grid says {:?}",
                    d.design_id, a.values[i]
                ),
            ));
        }
    }
    Ok(digits)
}

fn axis_value_eq(a: &AxisValue, b: &AxisValue) -> bool {
    match (a, b) {
        (AxisValue::Number(x), AxisValue::Number(y)) => x.to_bits() == y.to_bits() || x == y,
        (AxisValue::Text(x), AxisValue::Text(y)) => x == y,
        _ => false,
    }
}

/// Buffers of run rows (runs schema, optionally with the chunk's static columns).
pub(crate) struct RunRows {
    run_id: Vec<u64>,
    design_id: Vec<u64>,
    axes: Vec<AxisBuf>,
    fp_hz: Vec<f64>,
    derived: Vec<Vec<Option<f64>>>,
    responses: Vec<Vec<Option<f64>>>,
    status: Vec<u8>,
    error: Vec<Option<String>>,
    accuracy: AccuracyRows,
    statics: Option<StaticRows>,
}

/// Buffers of the error-control columns ([`crate::layout::accuracy_fields`]).
#[derive(Default)]
pub(crate) struct AccuracyRows {
    steps: Vec<Option<u32>>,
    est: Vec<Option<f64>>,
    met: Vec<Option<bool>>,
}

impl AccuracyRows {
    pub(crate) fn push(&mut self, a: Option<&qzs_solver::Accuracy>) {
        self.steps.push(a.map(|a| a.steps_per_period));
        self.est.push(a.and_then(|a| opt(a.est_rel_err)));
        self.met.push(a.map(|a| a.met));
    }

    fn finish(self, cols: &mut Vec<ArrayRef>) {
        cols.push(Arc::new(UInt32Array::from(self.steps)));
        cols.push(f64_array(self.est));
        cols.push(Arc::new(BooleanArray::from(self.met)));
    }
}

/// A design's accuracy from its runs' (each run is verified on its own): the largest
/// step count and estimate over the runs that have one (a stopped run's estimate is NaN
/// and does not count), `met` only if every run met the tolerance; None when no run was
/// integrated by the fast scheme.
pub(crate) fn design_accuracy(d: &DesignOutput) -> Option<qzs_solver::Accuracy> {
    let mut it = d.runs.iter().filter_map(|r| r.result.accuracy);
    let first = it.next()?;
    Some(it.fold(first, |a, b| qzs_solver::Accuracy {
        steps_per_period: a.steps_per_period.max(b.steps_per_period),
        // f64::max ignores a NaN operand.
        est_rel_err: a.est_rel_err.max(b.est_rel_err),
        met: a.met && b.met,
    }))
}

impl RunRows {
    pub(crate) fn new(layout: &Layout, with_statics: bool) -> RunRows {
        RunRows {
            run_id: Vec::new(),
            design_id: Vec::new(),
            axes: AxisBuf::new(layout),
            fp_hz: Vec::new(),
            derived: vec![Vec::new(); 7],
            responses: vec![Vec::new(); RESPONSES.len()],
            status: Vec::new(),
            error: Vec::new(),
            accuracy: AccuracyRows::default(),
            statics: with_statics.then(StaticRows::default),
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.run_id.len()
    }

    /// Appends one run row of design `d` (with axis digits `digits`).
    pub(crate) fn push(
        &mut self,
        layout: &Layout,
        d: &DesignOutput,
        digits: &[usize],
        run: &RunOutput,
    ) {
        self.run_id.push(run.run_id);
        self.design_id.push(d.design_id);
        AxisBuf::push_design(&mut self.axes, layout, digits);
        self.fp_hz.push(run.fp_hz);
        for (buf, der) in self
            .derived
            .iter_mut()
            .zip(Derived::DESIGN.into_iter().chain([Derived::Speed]))
        {
            buf.push(opt(derived_value(der, &d.statics, Some(run))));
        }
        for (buf, (_, x)) in self.responses.iter_mut().zip(run.result.responses.named()) {
            buf.push(opt(x));
        }
        self.status.push(status_index(run.result.status));
        self.error.push(run.result.error.clone());
        self.accuracy.push(run.result.accuracy.as_ref());
        if let Some(s) = &mut self.statics {
            s.push(&d.statics);
            s.crowd.push(d.crowd.as_ref().map(|c| c.to_text()));
        }
    }

    pub(crate) fn finish(self, schema: &SchemaRef, path: &Path) -> Result<RecordBatch, TableError> {
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(UInt64Array::from(self.run_id)),
            Arc::new(UInt64Array::from(self.design_id)),
        ];
        cols.extend(self.axes.into_iter().map(AxisBuf::finish));
        cols.push(Arc::new(Float64Array::from(self.fp_hz)));
        cols.extend(self.derived.into_iter().map(f64_array));
        cols.extend(self.responses.into_iter().map(f64_array));
        cols.push(status_array(self.status));
        cols.push(Arc::new(StringArray::from(self.error)));
        self.accuracy.finish(&mut cols);
        if let Some(s) = self.statics {
            cols.extend(s.finish());
        }
        RecordBatch::try_new(schema.clone(), cols).map_err(|e| TableError::arrow(path, e))
    }
}

/// Buffers of the chunk's `static_*` columns.
#[derive(Default)]
struct StaticRows {
    status: Vec<u8>,
    kind: [Vec<&'static str>; 2],
    floats: [Vec<Vec<Option<f64>>>; 2],
    bools: [Vec<Vec<bool>>; 2],
    freqs: Vec<Vec<f64>>,
    crowd: Vec<Option<String>>,
}

fn support_floats(s: &SupportStatics) -> [f64; 8] {
    [
        s.k_v_n_per_m,
        s.k_h_n_per_m,
        s.beta_s,
        s.static_load_n,
        s.z_s_m,
        s.k_lin_n_per_m,
        s.stroke_down_m,
        s.stroke_up_m,
    ]
}

fn support_bools(s: &SupportStatics) -> [bool; 4] {
    [
        s.equilibrium_found,
        s.stable,
        s.negative_stiffness_in_stroke,
        s.admissible,
    ]
}

impl StaticRows {
    fn push(&mut self, st: &Statics) {
        if self.floats[0].is_empty() {
            self.floats = [vec![Vec::new(); 8], vec![Vec::new(); 8]];
            self.bools = [vec![Vec::new(); 4], vec![Vec::new(); 4]];
        }
        self.status.push(status_index(st.status));
        for (e, s) in [&st.left, &st.right].into_iter().enumerate() {
            self.kind[e].push(s.kind.name());
            for (buf, x) in self.floats[e].iter_mut().zip(support_floats(s)) {
                buf.push(opt(x));
            }
            for (buf, b) in self.bools[e].iter_mut().zip(support_bools(s)) {
                buf.push(b);
            }
        }
        self.freqs.push(st.frequencies_hz.clone());
    }

    fn finish(self) -> Vec<ArrayRef> {
        let mut cols = vec![status_array(self.status)];
        let StaticRows {
            kind,
            floats,
            bools,
            freqs,
            crowd,
            ..
        } = self;
        for ((k, f), b) in kind.into_iter().zip(floats).zip(bools) {
            cols.push(Arc::new(StringArray::from(k)));
            for v in f {
                cols.push(f64_array(v));
            }
            for v in b {
                cols.push(Arc::new(BooleanArray::from(v)));
            }
        }
        cols.push(list_array(&freqs));
        cols.push(Arc::new(StringArray::from(crowd)));
        cols
    }
}

/// The worst case of one design: for each response in `WORST`, (max, f_p at max).
///
/// The max is over the runs whose value is not NaN (ok runs, and the partial responses of
/// `stroke_exceeded`/`diverged` runs up to their stop); ties go to the lowest f_p.
pub(crate) fn worst_case(d: &DesignOutput) -> Vec<(Option<f64>, Option<f64>)> {
    WORST
        .iter()
        .map(|(name, _)| {
            let mut best: Option<(f64, f64)> = None;
            for r in &d.runs {
                let x = response_by_name(&r.result.responses, name);
                if x.is_nan() {
                    continue;
                }
                best = match best {
                    None => Some((x, r.fp_hz)),
                    Some((bx, bf)) if x > bx || (x == bx && r.fp_hz < bf) => Some((x, r.fp_hz)),
                    keep => keep,
                };
            }
            (best.map(|b| b.0), best.map(|b| b.1))
        })
        .collect()
}

fn response_by_name(r: &Responses, name: &str) -> f64 {
    r.named()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map_or(f64::NAN, |(_, x)| x)
}

/// Builds the `designs.parquet` batch of `designs`.
pub(crate) fn designs_batch(
    layout: &Layout,
    designs: &[DesignOutput],
    schema: &SchemaRef,
    path: &Path,
) -> Result<RecordBatch, TableError> {
    let mut axes = AxisBuf::new(layout);
    let mut derived = vec![Vec::new(); 6];
    let speed_axis = layout
        .axes
        .iter()
        .position(|a| a.folded == Some(Derived::Speed));
    let mut speed = Vec::new();
    let mut status = Vec::new();
    let mut bools = vec![Vec::new(); 4];
    let mut floats = vec![Vec::new(); 8];
    let mut freqs = Vec::new();
    let mut worst = vec![Vec::new(); 2 * WORST.len()];
    let mut comfort: Vec<Option<&'static str>> = Vec::new();
    let mut counts = vec![Vec::new(); COUNT_COLUMNS.len()];
    let mut all_ok = Vec::new();
    let mut accuracy = AccuracyRows::default();
    let mut crowd_text: [Vec<Option<String>>; 3] = Default::default();
    let mut crowd_num: [Vec<Option<f64>>; 8] = Default::default();
    let mut crowd_mode: Vec<Option<u32>> = Vec::new();
    for d in designs {
        let c = d.crowd.as_ref();
        crowd_text[0].push(c.and_then(|c| c.traffic_class.clone()));
        crowd_text[1].push(c.map(|c| c.design_status.clone()));
        crowd_text[2].push(c.and_then(|c| c.comfort_class.clone()));
        crowd_mode.push(c.and_then(|c| c.mode));
        let nums = c.map_or([f64::NAN; 8], |c| {
            [
                c.density_p_per_m2,
                c.max_acc_m_s2,
                c.f_hz,
                c.at_x_m,
                c.k_lin_n_per_m[0],
                c.k_lin_n_per_m[1],
                c.z_s_m[0],
                c.z_s_m[1],
            ]
        });
        for (buf, x) in crowd_num.iter_mut().zip(nums) {
            buf.push(opt(x));
        }
        let digits = checked_digits(layout, d, path)?;
        AxisBuf::push_design(&mut axes, layout, &digits);
        for (buf, der) in derived.iter_mut().zip(Derived::DESIGN) {
            buf.push(opt(derived_value(der, &d.statics, None)));
        }
        if let Some(i) = speed_axis {
            speed.push(
                layout.axes[i].values[digits[i]]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            );
        }
        let (l, r) = (&d.statics.left, &d.statics.right);
        status.push(status_index(d.statics.status));
        bools[0].push(l.equilibrium_found && r.equilibrium_found);
        bools[1].push(l.stable && r.stable);
        bools[2].push(l.negative_stiffness_in_stroke || r.negative_stiffness_in_stroke);
        bools[3].push(l.admissible && r.admissible);
        let f = &d.statics.frequencies_hz;
        for (i, x) in [l.k_lin_n_per_m, r.k_lin_n_per_m, l.z_s_m, r.z_s_m]
            .into_iter()
            .chain((0..4).map(|i| f.get(i).copied().unwrap_or(f64::NAN)))
            .enumerate()
        {
            floats[i].push(opt(x));
        }
        freqs.push(f.clone());
        // A class needs a run integrated to the end: a design whose every run stopped
        // (diverged, or at a stroke limit) has only partial peaks, not a comfort class.
        let integrated = d
            .runs
            .iter()
            .any(|r| matches!(r.result.status, Status::Ok | Status::ToleranceNotMet));
        for (i, (w, fp)) in worst_case(d).into_iter().enumerate() {
            if WORST[i].0 == "max_acc_m_s2" {
                comfort.push(
                    w.filter(|_| integrated)
                        .and_then(qzs_solver::acc::comfort_class),
                );
            }
            worst[2 * i].push(w);
            worst[2 * i + 1].push(fp);
        }
        counts[0].push(d.runs.len() as u32);
        for (i, s) in Status::ALL.into_iter().enumerate() {
            counts[i + 1].push(d.runs.iter().filter(|r| r.result.status == s).count() as u32);
        }
        all_ok.push(d.runs.iter().all(|r| r.result.status == Status::Ok));
        accuracy.push(design_accuracy(d).as_ref());
    }
    let mut cols: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from(
        designs.iter().map(|d| d.design_id).collect::<Vec<_>>(),
    ))];
    cols.extend(axes.into_iter().map(AxisBuf::finish));
    cols.extend(derived.into_iter().map(f64_array));
    if speed_axis.is_some() {
        cols.push(Arc::new(Float64Array::from(speed)));
    }
    cols.push(status_array(status));
    let mut floats = floats.into_iter();
    for b in bools {
        cols.push(Arc::new(BooleanArray::from(b)));
    }
    for v in floats.by_ref() {
        cols.push(f64_array(v));
    }
    cols.push(list_array(&freqs));
    cols.extend(worst.into_iter().map(f64_array));
    cols.push(Arc::new(StringArray::from(comfort)));
    for c in counts {
        cols.push(Arc::new(UInt32Array::from(c)));
    }
    cols.push(Arc::new(BooleanArray::from(all_ok)));
    accuracy.finish(&mut cols);
    let [class, dstatus, comfort] = crowd_text;
    let [dens, acc, f, x, kl, kr, zl, zr] = crowd_num;
    cols.push(Arc::new(StringArray::from(class)));
    cols.push(f64_array(dens));
    cols.push(Arc::new(StringArray::from(dstatus)));
    cols.push(f64_array(acc));
    cols.push(Arc::new(UInt32Array::from(crowd_mode)));
    cols.push(f64_array(f));
    cols.push(f64_array(x));
    cols.push(Arc::new(StringArray::from(comfort)));
    for v in [kl, kr, zl, zr] {
        cols.push(f64_array(v));
    }
    RecordBatch::try_new(schema.clone(), cols).map_err(|e| TableError::arrow(path, e))
}

// ---------------------------------------------------------------- reading

/// `pub fn NAME(&self, column) -> Result<&'a ARRAY, TableError>` for each `NAME: ARRAY = "TYPE"`:
/// the column as that array, or an error saying it is not of type `TYPE`.
macro_rules! typed_columns {
    ($($name:ident: $array:ty = $expected:literal;)*) => {
        $(
            pub fn $name(&self, name: &str) -> Result<&'a $array, TableError> {
                self.typed(name, $expected)
            }
        )*
    };
}

/// Typed access to the columns of a batch read from `path`.
pub(crate) struct Cols<'a> {
    pub batch: &'a RecordBatch,
    pub path: &'a Path,
    /// Row offset of this batch in the file.
    pub offset: u64,
}

impl<'a> Cols<'a> {
    fn col(&self, name: &str) -> Result<&'a ArrayRef, TableError> {
        self.batch
            .column_by_name(name)
            .ok_or_else(|| TableError::Schema {
                path: self.path.to_path_buf(),
                index: 0,
                expected: name.to_string(),
                found: "<missing>".to_string(),
            })
    }
    /// The column `name` as an array of type `T` (called `expected` in the error).
    fn typed<T: Array + 'static>(&self, name: &str, expected: &str) -> Result<&'a T, TableError> {
        self.col(name)?
            .as_any()
            .downcast_ref::<T>()
            .ok_or_else(|| self.wrong(name, expected))
    }
    fn wrong(&self, name: &str, expected: &str) -> TableError {
        TableError::BadValue {
            path: self.path.to_path_buf(),
            row: self.offset,
            column: name.to_string(),
            message: format!("not of type {expected}"),
        }
    }
    pub fn null(&self, name: &str, row: usize) -> TableError {
        TableError::BadValue {
            path: self.path.to_path_buf(),
            row: self.offset + row as u64,
            column: name.to_string(),
            message: "null where a value is required".to_string(),
        }
    }
    typed_columns! {
        u64: UInt64Array = "UInt64";
        u32: UInt32Array = "UInt32";
        f64: Float64Array = "Float64";
        bool: BooleanArray = "Boolean";
        str: StringArray = "Utf8";
        list: ListArray = "List<Float64>";
    }
    /// Statuses of a dictionary status column.
    pub fn statuses(&self, name: &str) -> Result<Vec<Status>, TableError> {
        let d: &DictionaryArray<UInt8Type> = self.typed(name, "Dictionary<UInt8, Utf8>")?;
        let values = d
            .values()
            .as_any()
            .downcast_ref::<StringArray>()
            .ok_or_else(|| self.wrong(name, "Dictionary<UInt8, Utf8>"))?;
        let names: Vec<Option<Status>> = (0..values.len())
            .map(|i| {
                if values.is_null(i) {
                    None
                } else {
                    Status::from_name(values.value(i))
                }
            })
            .collect();
        d.keys()
            .iter()
            .enumerate()
            .map(|(row, k)| {
                k.and_then(|k| names.get(k as usize).copied().flatten())
                    .ok_or_else(|| TableError::BadValue {
                        path: self.path.to_path_buf(),
                        row: self.offset + row as u64,
                        column: name.to_string(),
                        message: "null or unknown status".to_string(),
                    })
            })
            .collect()
    }
}

/// A nullable f64 as NaN.
pub(crate) fn nan_or(a: &Float64Array, i: usize) -> f64 {
    if a.is_null(i) {
        f64::NAN
    } else {
        a.value(i)
    }
}

pub(crate) fn list_value(a: &ListArray, i: usize) -> Vec<f64> {
    let v = a.value(i);
    match v.as_any().downcast_ref::<Float64Array>() {
        Some(f) => (0..f.len()).map(|j| nan_or(f, j)).collect(),
        None => Vec::new(),
    }
}

pub(crate) fn kind_from_name(s: &str) -> Option<SupportKind> {
    [SupportKind::Rigid, SupportKind::Linear, SupportKind::Qzs]
        .into_iter()
        .find(|k| k.name() == s)
}

/// Reads the statics of row `i` from the chunk's `static_*` columns.
pub(crate) fn read_statics(c: &Cols<'_>, i: usize, status: Status) -> Result<Statics, TableError> {
    let mut ends = Vec::with_capacity(2);
    for end in ["left", "right"] {
        let kname = format!("static_{end}_kind");
        let kcol = c.str(&kname)?;
        if kcol.is_null(i) {
            return Err(c.null(&kname, i));
        }
        let kind = kind_from_name(kcol.value(i)).ok_or_else(|| TableError::BadValue {
            path: c.path.to_path_buf(),
            row: c.offset + i as u64,
            column: kname.clone(),
            message: format!("unknown support kind `{}`", kcol.value(i)),
        })?;
        let f = |n: &str| -> Result<f64, TableError> {
            Ok(nan_or(c.f64(&format!("static_{end}_{n}"))?, i))
        };
        let b = |n: &str| -> Result<bool, TableError> {
            let name = format!("static_{end}_{n}");
            let a = c.bool(&name)?;
            if a.is_null(i) {
                return Err(c.null(&name, i));
            }
            Ok(a.value(i))
        };
        // Each field is read, in this order, from the column `static_{end}_{field name}`
        // (`f`: a number, `b`: a flag).
        macro_rules! support_statics {
            ($($field:ident: $read:ident),*) => {
                SupportStatics {
                    kind,
                    $($field: $read(stringify!($field))?,)*
                }
            };
        }
        ends.push(support_statics!(
            k_v_n_per_m: f, k_h_n_per_m: f, beta_s: f, static_load_n: f, z_s_m: f,
            equilibrium_found: b, stable: b, k_lin_n_per_m: f, negative_stiffness_in_stroke: b,
            admissible: b, stroke_down_m: f, stroke_up_m: f
        ));
    }
    let right = ends.pop().expect("two ends");
    let left = ends.pop().expect("two ends");
    Ok(Statics {
        left,
        right,
        frequencies_hz: list_value(c.list("static_frequencies_hz")?, i),
        status,
    })
}
