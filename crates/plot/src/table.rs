//! A whole Parquet file read into memory as typed columns (the outputs of
//! qzs are small enough: a sweep's runs file is a few hundred bytes per run).

use crate::error::PlotError;
use arrow_array::cast::AsArray;
use arrow_array::types::*;
use arrow_array::{Array, ArrayAccessor, ArrayRef};
use arrow_schema::DataType;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One column: numbers (nulls as NaN), booleans or text.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Any integer or float column, as f64; null is NaN.
    Number(Vec<f64>),
    /// A boolean column.
    Bool(Vec<Option<bool>>),
    /// A string column (dictionary-encoded strings included).
    Text(Vec<Option<String>>),
}

impl Column {
    fn len(&self) -> usize {
        match self {
            Column::Number(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Text(v) => v.len(),
        }
    }
    fn type_name(&self) -> &'static str {
        match self {
            Column::Number(_) => "numeric",
            Column::Bool(_) => "boolean",
            Column::Text(_) => "text",
        }
    }
    fn append(&mut self, other: Column) {
        match (self, other) {
            (Column::Number(a), Column::Number(b)) => a.extend(b),
            (Column::Bool(a), Column::Bool(b)) => a.extend(b),
            (Column::Text(a), Column::Text(b)) => a.extend(b),
            _ => unreachable!("one schema per file"),
        }
    }
}

/// A Parquet file's columns, in file order, with its key-value metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The file it was read from (for error messages).
    pub path: PathBuf,
    /// Column names in file order.
    pub names: Vec<String>,
    /// Columns, parallel to `names`; columns of unsupported types are left out.
    pub columns: Vec<Column>,
    /// Number of rows.
    pub rows: usize,
    /// The file's key-value metadata.
    pub metadata: BTreeMap<String, String>,
    /// The design axis columns named by the job stored in the metadata
    /// (`job_text`), in declared order; `None` without a readable job.
    pub job_axes: Option<Vec<String>>,
}

impl Table {
    /// Reads a whole Parquet file (through [`qzs_table::read_frame`]).
    pub fn read(path: &Path) -> Result<Table, PlotError> {
        let frame = qzs_table::read_frame(path).map_err(|e| match e {
            qzs_table::TableError::Io { source, .. } => PlotError::Io {
                path: path.to_path_buf(),
                message: source.to_string(),
            },
            // The table's error names the path itself: keep only what the reader said.
            qzs_table::TableError::Parquet { source, .. } => PlotError::Parquet {
                path: path.to_path_buf(),
                message: source.to_string(),
            },
            qzs_table::TableError::Arrow { source, .. } => PlotError::Parquet {
                path: path.to_path_buf(),
                message: source.to_string(),
            },
            other => PlotError::Parquet {
                path: path.to_path_buf(),
                message: other.to_string(),
            },
        })?;
        let metadata: BTreeMap<String, String> = frame.metadata.iter().cloned().collect();
        let names: Vec<String> = frame
            .schema
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let mut columns: Vec<Option<Column>> = vec![None; names.len()];
        let mut rows = 0;
        for batch in &frame.batches {
            for (i, array) in batch.columns().iter().enumerate() {
                let Some(col) = convert(array) else {
                    continue;
                };
                match &mut columns[i] {
                    Some(existing) => existing.append(col),
                    slot => *slot = Some(col),
                }
            }
            rows += batch.num_rows();
        }
        let (names, columns): (Vec<String>, Vec<Column>) = names
            .into_iter()
            .zip(columns)
            .filter_map(|(n, c)| c.map(|c| (n, c)))
            .unzip();
        debug_assert!(columns.iter().all(|c| c.len() == rows));
        let job_axes = metadata
            .get("job_text")
            .and_then(|text| qzs_job::Job::parse(text, &[]).ok())
            .map(|job| {
                let layout = qzs_table::Layout::new(&job.grid);
                layout
                    .axis_columns()
                    .into_iter()
                    .map(|(_, c)| c.to_string())
                    .collect()
            });
        Ok(Table {
            path: path.to_path_buf(),
            names,
            columns,
            rows,
            metadata,
            job_axes,
        })
    }

    /// Builds a table from columns (for tests and synthetic data).
    pub fn from_columns(path: &Path, cols: Vec<(&str, Column)>) -> Table {
        let rows = cols.first().map_or(0, |(_, c)| c.len());
        assert!(
            cols.iter().all(|(_, c)| c.len() == rows),
            "columns of unequal length"
        );
        let (names, columns) = cols.into_iter().map(|(n, c)| (n.to_string(), c)).unzip();
        Table {
            path: path.to_path_buf(),
            names,
            columns,
            rows,
            metadata: BTreeMap::new(),
            job_axes: None,
        }
    }

    /// True when the table has a column of that name.
    pub fn has(&self, name: &str) -> bool {
        self.names.iter().any(|n| n == name)
    }

    /// The column of that name, or a `MissingColumn` error listing the columns there are.
    pub fn column(&self, name: &str) -> Result<&Column, PlotError> {
        match self.names.iter().position(|n| n == name) {
            Some(i) => Ok(&self.columns[i]),
            None => Err(PlotError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
                available: self.names.join(", "),
            }),
        }
    }

    /// A numeric column (nulls as NaN).
    pub fn numbers(&self, name: &str) -> Result<&[f64], PlotError> {
        match self.column(name)? {
            Column::Number(v) => Ok(v),
            other => Err(self.type_error(name, other, "numeric")),
        }
    }

    /// A boolean column.
    pub fn bools(&self, name: &str) -> Result<&[Option<bool>], PlotError> {
        match self.column(name)? {
            Column::Bool(v) => Ok(v),
            other => Err(self.type_error(name, other, "boolean")),
        }
    }

    /// A text column.
    pub fn texts(&self, name: &str) -> Result<&[Option<String>], PlotError> {
        match self.column(name)? {
            Column::Text(v) => Ok(v),
            other => Err(self.type_error(name, other, "text")),
        }
    }

    fn type_error(&self, name: &str, found: &Column, expected: &str) -> PlotError {
        PlotError::ColumnType {
            path: self.path.clone(),
            column: name.to_string(),
            found: found.type_name().to_string(),
            expected: expected.to_string(),
        }
    }
}

fn numbers<T: ArrowPrimitiveType>(a: &dyn Array, f: impl Fn(T::Native) -> f64) -> Column {
    let p = a.as_primitive::<T>();
    Column::Number(
        (0..p.len())
            .map(|i| {
                if p.is_null(i) {
                    f64::NAN
                } else {
                    f(p.value(i))
                }
            })
            .collect(),
    )
}

fn texts<'a>(s: impl ArrayAccessor<Item = &'a str>) -> Column {
    Column::Text(
        (0..s.len())
            .map(|i| (!s.is_null(i)).then(|| s.value(i).to_string()))
            .collect(),
    )
}

fn convert(array: &ArrayRef) -> Option<Column> {
    let a = array.as_ref();
    Some(match a.data_type() {
        DataType::Float64 => numbers::<Float64Type>(a, |v| v),
        DataType::Float32 => numbers::<Float32Type>(a, f64::from),
        DataType::Int8 => numbers::<Int8Type>(a, f64::from),
        DataType::Int16 => numbers::<Int16Type>(a, f64::from),
        DataType::Int32 => numbers::<Int32Type>(a, f64::from),
        DataType::Int64 => numbers::<Int64Type>(a, |v| v as f64),
        DataType::UInt8 => numbers::<UInt8Type>(a, f64::from),
        DataType::UInt16 => numbers::<UInt16Type>(a, f64::from),
        DataType::UInt32 => numbers::<UInt32Type>(a, f64::from),
        DataType::UInt64 => numbers::<UInt64Type>(a, |v| v as f64),
        DataType::Boolean => {
            let b = a.as_boolean();
            Column::Bool(
                (0..b.len())
                    .map(|i| (!b.is_null(i)).then(|| b.value(i)))
                    .collect(),
            )
        }
        DataType::Utf8 => texts(a.as_string::<i32>()),
        DataType::LargeUtf8 => texts(a.as_string::<i64>()),
        DataType::Utf8View => texts(a.as_string_view()),
        DataType::Dictionary(_, _) => {
            let d = a.as_any_dictionary();
            let values = convert(d.values())?;
            let keys = d.normalized_keys();
            let valid = |i: usize| !d.is_null(i);
            match values {
                Column::Number(v) => Column::Number(
                    (0..d.len())
                        .map(|i| if valid(i) { v[keys[i]] } else { f64::NAN })
                        .collect(),
                ),
                Column::Bool(v) => Column::Bool(
                    (0..d.len())
                        .map(|i| if valid(i) { v[keys[i]] } else { None })
                        .collect(),
                ),
                Column::Text(v) => Column::Text(
                    (0..d.len())
                        .map(|i| if valid(i) { v[keys[i]].clone() } else { None })
                        .collect(),
                ),
            }
        }
        _ => return None,
    })
}

/// Column names (last segment of a dotted job key) that can be sweep axes.
const AXIS_NAMES: [&str; 16] = [
    "theta0_deg",
    "beta_s",
    "k_h_n_per_m",
    "k_v_n_per_m",
    "lambda_n_s_per_m",
    "bar_length_m",
    "bars",
    "mass_kg",
    "step_length_m",
    "speed_m_per_s",
    "tail_s",
    "transfer_s",
    "damping_ratio",
    "length_m",
    "mass_per_length_kg_per_m",
    "bending_stiffness_n_m2",
];

impl Table {
    /// The numeric design axis columns: those of the job in the file's
    /// metadata when there is one; otherwise the columns named like a job
    /// key (`theta0_deg`, `beta_s`, `lambda_n_s_per_m`, ..., also with a
    /// `left_`/`right_` prefix or a dotted key), in file order; with a job, in its declared order.
    pub fn axis_columns(&self) -> Vec<&str> {
        if let Some(axes) = &self.job_axes {
            // Declared order.
            return axes
                .iter()
                .filter_map(|a| self.names.iter().find(|n| *n == a))
                .filter(|n| matches!(self.column(n), Ok(Column::Number(_))))
                .map(String::as_str)
                .collect();
        }
        self.names
            .iter()
            .filter(|n| {
                let base = n.rsplit('.').next().unwrap_or(n);
                AXIS_NAMES
                    .iter()
                    .any(|a| base == *a || base.ends_with(&format!("_{a}")))
            })
            .filter(|n| matches!(self.column(n), Ok(Column::Number(_))))
            .map(String::as_str)
            .collect()
    }

    /// Axis columns (see [`Table::axis_columns`]) that take more than one value.
    pub fn varying_axis_columns(&self) -> Vec<&str> {
        self.axis_columns()
            .into_iter()
            .filter(|n| distinct(self.numbers(n).unwrap_or(&[])).len() > 1)
            .collect()
    }
}

/// Sorted distinct finite values.
pub fn distinct(values: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| close(*a, *b));
    v
}

/// Equal to within 1e-9 relative (values read back from a grid).
pub fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300) || a == b
}
