//! `response`: a response of chosen designs against the pacing frequency,
//! from a sweep's `runs.parquet` (the study's Figs. 5, 7, 8).

use crate::error::PlotError;
use crate::figure::{LineChart, Series};
use crate::table::{close, distinct, Table};
use crate::units::{display, short};

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponseRequest {
    /// Designs, one curve each, in legend order.
    pub designs: Vec<u64>,
    /// Legend labels, parallel to `designs` (missing ones are made from the axis values).
    pub labels: Vec<String>,
    /// The response column, e.g. `max_defl_m`.
    pub response: String,
    /// Draw the percent change against this design instead of the values.
    pub percent_vs: Option<u64>,
    /// Title; `None`: made from the response.
    pub title: Option<String>,
}

/// The column of the pacing frequency.
pub const FP_COLUMN: &str = "fp_hz";
/// The column of the design id.
pub const DESIGN_COLUMN: &str = "design_id";

/// Design ids whose axis values match every `(column, value)` condition
/// (to 1e-9 relative), in increasing order.
pub fn select_where(runs: &Table, conditions: &[(String, f64)]) -> Result<Vec<u64>, PlotError> {
    let ids = runs.numbers(DESIGN_COLUMN)?;
    let cols = conditions
        .iter()
        .map(|(c, v)| Ok((runs.numbers(c)?, *v)))
        .collect::<Result<Vec<_>, PlotError>>()?;
    let matching: Vec<f64> = (0..runs.rows)
        .filter(|&r| cols.iter().all(|(col, v)| close(col[r], *v)))
        .map(|r| ids[r])
        .collect();
    Ok(distinct(&matching).into_iter().map(|v| v as u64).collect())
}

/// The label of a design: its id and the values of the axes that vary in the file.
pub fn design_label(runs: &Table, design_id: u64) -> String {
    let Ok(ids) = runs.numbers(DESIGN_COLUMN) else {
        return format!("design {design_id}");
    };
    let Some(row) = ids.iter().position(|&v| v == design_id as f64) else {
        return format!("design {design_id}");
    };
    let parts: Vec<String> = runs
        .varying_axis_columns()
        .into_iter()
        .filter(|c| *c != FP_COLUMN && !c.ends_with(".fp_hz"))
        .filter_map(|c| {
            let v = runs.numbers(c).ok()?[row];
            let d = display(c);
            let unit = if d.unit.is_empty() {
                String::new()
            } else if d.unit == "°" {
                "°".into()
            } else {
                format!(" {}", d.unit)
            };
            Some(format!("{}={}{}", d.name, short(v * d.factor), unit))
        })
        .collect();
    if parts.is_empty() {
        format!("design {design_id}")
    } else {
        format!("design {design_id}: {}", parts.join(", "))
    }
}

/// The (f_p, value) points of one design, sorted by f_p; a run whose status is not `ok` is a gap (NaN).
fn curve(runs: &Table, design_id: u64, response: &str) -> Result<Vec<(f64, f64)>, PlotError> {
    let ids = runs.numbers(DESIGN_COLUMN)?;
    let fp = runs.numbers(FP_COLUMN)?;
    let values = runs.numbers(response)?;
    let status = if runs.has("status") {
        Some(runs.texts("status")?)
    } else {
        None
    };
    let mut points: Vec<(f64, f64)> = (0..runs.rows)
        .filter(|&r| ids[r] == design_id as f64)
        .map(|r| {
            let ok = status.is_none_or(|s| s[r].as_deref() == Some("ok"));
            (fp[r], if ok { values[r] } else { f64::NAN })
        })
        .collect();
    if points.is_empty() {
        let all = distinct(ids);
        let available = match all.len() {
            0 => "none".to_string(),
            1 => format!("{}", all[0]),
            n => format!("{}..{} ({n} designs)", all[0], all[n - 1]),
        };
        return Err(PlotError::UnknownDesign {
            path: runs.path.clone(),
            design_id,
            available,
        });
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(points)
}

/// Builds the chart: one curve per design over f_p (deflections in mm).
pub fn chart(runs: &Table, req: &ResponseRequest) -> Result<LineChart, PlotError> {
    if req.designs.is_empty() {
        return Err(PlotError::InvalidArgument {
            name: "--design".into(),
            value: "(none)".into(),
            allowed: "give at least one design (--design ID or --where axis=value)".into(),
        });
    }
    if req.labels.len() > req.designs.len() {
        return Err(PlotError::InvalidArgument {
            name: "--label".into(),
            value: req.labels.len().to_string(),
            allowed: format!(
                "at most one label per design ({} designs)",
                req.designs.len()
            ),
        });
    }
    let d = display(&req.response);
    let reference = match req.percent_vs {
        Some(id) => Some((id, curve(runs, id, &req.response)?)),
        None => None,
    };
    let mut series = Vec::new();
    for (i, &id) in req.designs.iter().enumerate() {
        let raw = curve(runs, id, &req.response)?;
        let points = match &reference {
            None => raw.iter().map(|&(x, y)| (x, y * d.factor)).collect(),
            Some((_, refc)) => raw
                .iter()
                .map(|&(x, y)| {
                    let r = refc
                        .iter()
                        .find(|p| close(p.0, x))
                        .map_or(f64::NAN, |p| p.1);
                    (
                        x,
                        if r != 0.0 {
                            100.0 * (y - r) / r
                        } else {
                            f64::NAN
                        },
                    )
                })
                .collect(),
        };
        let label = req
            .labels
            .get(i)
            .cloned()
            .unwrap_or_else(|| design_label(runs, id));
        series.push(Series::new(label, points));
    }
    let (y_label, default_title) = match reference {
        None => (
            d.label(),
            format!("{} against pacing frequency", capitalize(&d.name)),
        ),
        Some((id, _)) => (
            format!("change of {} vs design {id} (%)", d.name),
            format!(
                "{} against pacing frequency, relative to design {id}",
                capitalize(&d.name)
            ),
        ),
    };
    Ok(LineChart {
        title: req.title.clone().unwrap_or(default_title),
        x_label: display(FP_COLUMN).label(),
        y_label,
        series,
        markers: vec![],
        y_from_zero: req.percent_vs.is_none(),
    })
}

pub(crate) fn capitalize(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}
