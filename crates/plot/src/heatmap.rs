//! `heatmap`: a design value (default: the worst-case deflection) over two
//! axes of a sweep's `designs.parquet` with the other axes fixed; unstable
//! designs and designs without equilibrium drawn grey with a dot,
//! inadmissible designs (β_s outside the window) crossed.

use crate::error::PlotError;
use crate::figure::{chart_on, mesh, Area, Figure, Size, FAMILY};
use crate::table::{close, distinct, Table};
use crate::units::{display, short};
use plotters::prelude::*;

/// Static state of a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Stable, integrated.
    Ok,
    /// Statically unstable (not integrated).
    Unstable,
    /// No static equilibrium (not integrated).
    NoEquilibrium,
    /// Statically fine, but a run stopped (stroke exceeded, diverged): a response's worst
    /// case is then only the peak up to the stop, a lower bound, so it is not coloured.
    RunsStopped,
    /// No design at this point of the grid.
    Missing,
}

/// One cell of the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// The shown value (display units); NaN when there is none.
    pub value: f64,
    /// The design's state.
    pub state: State,
    /// β_s inside the design window.
    pub admissible: bool,
}

/// A heat map: cells on the grid `xs` × `ys`.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// x axis label, with unit.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// Colour bar label, with unit.
    pub value_label: String,
    /// Cell centres along x (display units, increasing).
    pub xs: Vec<f64>,
    /// Cell centres along y (display units, increasing).
    pub ys: Vec<f64>,
    /// Cells, row by row: `cells[j * xs.len() + i]` is at (`xs[i]`, `ys[j]`).
    pub cells: Vec<Cell>,
    /// For a categorical value (a comfort class column): the category names; a cell's
    /// value is then the index into them, drawn in [`COMFORT_COLOURS`] with a legend
    /// instead of the colour bar. Empty for a numeric value.
    pub categories: Vec<String>,
}

/// The comfort classes of docs/model.md §6, in order.
pub const COMFORT_CLASSES: [&str; 4] = ["CL1", "CL2", "CL3", "CL4"];

/// Fills of the comfort classes CL1 (maximum comfort) to CL4 (unacceptable).
pub const COMFORT_COLOURS: [RGBColor; 4] = [
    RGBColor(26, 152, 80),
    RGBColor(166, 217, 106),
    RGBColor(253, 174, 97),
    RGBColor(215, 48, 39),
];

/// Whether a column holds comfort classes (`comfort_class`, `crowd_comfort_class`).
fn is_comfort_column(name: &str) -> bool {
    name == "comfort_class" || name.ends_with("_comfort_class")
}

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatRequest {
    /// Column along x, e.g. `theta0_deg`.
    pub x: String,
    /// Column along y, e.g. `beta_s`.
    pub y: String,
    /// Column coloured, e.g. `worst_max_defl_m`.
    pub value: String,
    /// Fixed values of other axes.
    pub fix: Vec<(String, f64)>,
    /// Title; `None`: made from the value and the fixed axes.
    pub title: Option<String>,
}

/// The value of `values` nearest the middle of their range (the lower on a tie); NaN
/// when none is finite.
pub fn middle(values: &[f64]) -> f64 {
    let v = distinct(values);
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = 0.5 * (v[0] + v[v.len() - 1]);
    v.iter().copied().fold(v[0], |best, x| {
        if (x - mid).abs() < (best - mid).abs() {
            x
        } else {
            best
        }
    })
}

fn state_of(designs: &Table, row: usize) -> Result<State, PlotError> {
    if designs.has("status") {
        if let Ok(s) = designs.texts("status") {
            return Ok(match s[row].as_deref() {
                Some("unstable") => State::Unstable,
                Some("no_equilibrium") => State::NoEquilibrium,
                _ => State::Ok,
            });
        }
    }
    let flag = |name: &str| -> Result<bool, PlotError> {
        if designs.has(name) {
            Ok(designs.bools(name)?[row].unwrap_or(false))
        } else {
            Ok(true)
        }
    };
    Ok(if !flag("equilibrium_found")? {
        State::NoEquilibrium
    } else if !flag("stable")? {
        State::Unstable
    } else {
        State::Ok
    })
}

/// Builds the map; also returns the axes fixed automatically (the value
/// nearest the middle of each axis the request left open), in order.
pub fn build(
    designs: &Table,
    req: &HeatRequest,
) -> Result<(HeatMap, Vec<(String, f64)>), PlotError> {
    if req.x == req.y {
        return Err(PlotError::InvalidArgument {
            name: "--y".into(),
            value: req.y.clone(),
            allowed: "the two axes must differ".into(),
        });
    }
    let xcol = designs.numbers(&req.x)?;
    let ycol = designs.numbers(&req.y)?;
    let comfort = is_comfort_column(&req.value);
    let class_index: Vec<f64>;
    let vcol: &[f64] = if comfort {
        class_index = designs
            .texts(&req.value)?
            .iter()
            .map(|c| {
                c.as_deref()
                    .and_then(|c| COMFORT_CLASSES.iter().position(|k| *k == c))
                    .map_or(f64::NAN, |i| i as f64)
            })
            .collect();
        &class_index
    } else {
        designs.numbers(&req.value)?
    };
    let mut rows: Vec<usize> = (0..designs.rows).collect();
    for (name, v) in &req.fix {
        let col = designs.numbers(name)?;
        let before = rows.clone();
        rows.retain(|&r| close(col[r], *v));
        if rows.is_empty() {
            let vals: Vec<f64> = before.iter().map(|&r| col[r]).collect();
            let list: Vec<String> = distinct(&vals).iter().map(|v| short(*v)).collect();
            return Err(PlotError::InvalidArgument {
                name: format!("--fix {name}"),
                value: short(*v),
                allowed: format!("values present: {}", list.join(", ")),
            });
        }
    }
    let mut auto = Vec::new();
    loop {
        let mut keys: Vec<(f64, f64, usize)> =
            rows.iter().map(|&r| (xcol[r], ycol[r], r)).collect();
        keys.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let groups: Vec<&[(f64, f64, usize)]> = keys
            .chunk_by(|a, b| close(a.0, b.0) && close(a.1, b.1))
            .filter(|g| g.len() > 1)
            .collect();
        if groups.is_empty() {
            break;
        }
        let taken: Vec<&str> = [req.x.as_str(), req.y.as_str()]
            .into_iter()
            .chain(req.fix.iter().map(|f| f.0.as_str()))
            .chain(auto.iter().map(|f: &(String, f64)| f.0.as_str()))
            .collect();
        let candidate = designs
            .axis_columns()
            .into_iter()
            .filter(|c| !taken.contains(c))
            .find(|c| {
                let col = designs.numbers(c).expect("axis columns are numeric");
                // A column without a finite value (β_s of linear supports) fixes nothing.
                col.iter().any(|x| x.is_finite())
                    && groups
                        .iter()
                        .any(|g| g.iter().any(|k| !close(col[k.2], col[g[0].2])))
            });
        let Some(c) = candidate else {
            return Err(PlotError::InvalidArgument {
                name: "--fix".into(),
                value: "(missing)".into(),
                allowed: format!(
                    "several designs share a ({}, {}) cell; fix the other axes with --fix AXIS=VALUE",
                    req.x, req.y
                ),
            });
        };
        let col = designs.numbers(c)?;
        let vals: Vec<f64> = rows.iter().map(|&r| col[r]).collect();
        let m = middle(&vals);
        rows.retain(|&r| close(col[r], m));
        auto.push((c.to_string(), m));
    }
    let (dx, dy, dv) = (display(&req.x), display(&req.y), display(&req.value));
    let xs_raw = distinct(&rows.iter().map(|&r| xcol[r]).collect::<Vec<_>>());
    let ys_raw = distinct(&rows.iter().map(|&r| ycol[r]).collect::<Vec<_>>());
    if xs_raw.is_empty() || ys_raw.is_empty() {
        return Err(PlotError::NoData {
            what: format!(
                "{}: no designs with finite {} and {}",
                designs.path.display(),
                req.x,
                req.y
            ),
        });
    }
    let empty = Cell {
        value: f64::NAN,
        state: State::Missing,
        admissible: true,
    };
    let mut cells = vec![empty; xs_raw.len() * ys_raw.len()];
    // A value from the runs (a worst case, its f_p, the comfort class of the worst peak)
    // is only a lower bound for a design with a stopped run.
    let from_runs = req.value.starts_with("worst_")
        || req.value.starts_with("fp_at_worst_")
        || req.value == "comfort_class";
    let all_ok = if from_runs && designs.has("all_ok") {
        Some(designs.bools("all_ok")?)
    } else {
        None
    };
    let admissible = if designs.has("admissible") {
        Some(designs.bools("admissible")?)
    } else {
        None
    };
    for &r in &rows {
        let (Some(i), Some(j)) = (
            xs_raw.iter().position(|&v| close(v, xcol[r])),
            ys_raw.iter().position(|&v| close(v, ycol[r])),
        ) else {
            continue;
        };
        cells[j * xs_raw.len() + i] = Cell {
            value: if comfort {
                vcol[r]
            } else {
                vcol[r] * dv.factor
            },
            state: match state_of(designs, r)? {
                State::Ok if all_ok.is_some_and(|a| a[r] == Some(false)) => State::RunsStopped,
                s => s,
            },
            admissible: admissible.is_none_or(|a| a[r].unwrap_or(true)),
        };
    }
    let fixed: Vec<String> = req
        .fix
        .iter()
        .chain(auto.iter())
        .map(|(c, v)| {
            let d = display(c);
            format!(
                "{} = {}{}",
                d.name,
                short(v * d.factor),
                if d.unit.is_empty() {
                    String::new()
                } else {
                    format!(" {}", d.unit)
                }
            )
        })
        .collect();
    let title = req.title.clone().unwrap_or_else(|| {
        let name = crate::response::capitalize(&dv.name);
        if fixed.is_empty() {
            name
        } else {
            format!("{name} at {}", fixed.join(", "))
        }
    });
    Ok((
        HeatMap {
            title,
            x_label: dx.label(),
            y_label: dy.label(),
            value_label: if comfort {
                "comfort class".to_string()
            } else {
                dv.label()
            },
            xs: xs_raw.iter().map(|v| v * dx.factor).collect(),
            ys: ys_raw.iter().map(|v| v * dy.factor).collect(),
            cells,
            categories: if comfort {
                COMFORT_CLASSES.iter().map(|c| c.to_string()).collect()
            } else {
                Vec::new()
            },
        },
        auto,
    ))
}

/// Cell edges around increasing centres: midpoints, ends extended by half a gap.
fn edges(centres: &[f64]) -> Vec<f64> {
    let n = centres.len();
    if n == 1 {
        let d = if centres[0] == 0.0 {
            0.5
        } else {
            centres[0].abs() * 0.1
        };
        return vec![centres[0] - d, centres[0] + d];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(centres[0] - 0.5 * (centres[1] - centres[0]));
    for w in centres.windows(2) {
        e.push(0.5 * (w[0] + w[1]));
    }
    e.push(centres[n - 1] + 0.5 * (centres[n - 1] - centres[n - 2]));
    e
}

/// Viridis colour map at t ∈ [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * (STOPS.len() - 1) as f64;
    let i = (f.floor() as usize).min(STOPS.len() - 2);
    let u = f - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * u).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Steps of the colour bar (each one rectangle).
pub const COLORBAR_STEPS: usize = 64;
/// Rectangles drawn besides the cells and the colour bar steps: the
/// background, the colour bar's frame and the legend's four swatches.
pub const OTHER_RECTS: usize = 6;
/// Fill of unstable designs.
pub const UNSTABLE_GREY: RGBColor = RGBColor(175, 175, 175);
/// Fill of designs without equilibrium.
pub const NO_EQUILIBRIUM_GREY: RGBColor = RGBColor(105, 105, 105);
/// Fill of cells without a value (stable, but no number).
pub const NO_VALUE: RGBColor = RGBColor(250, 250, 250);

impl HeatMap {
    /// The colour range: min and max of the finite values of stable designs.
    pub fn value_range(&self) -> Option<(f64, f64)> {
        crate::figure::min_max(
            self.cells
                .iter()
                .filter(|c| c.state == State::Ok)
                .map(|c| c.value),
        )
    }
}

impl Figure for HeatMap {
    fn draw<DB: DrawingBackend>(&self, area: &Area<DB>, size: Size) -> Result<(), PlotError> {
        let (lo, hi) = self.value_range().unwrap_or((0.0, 1.0));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let bar_w = size.font(190.0) as u32;
        let (main, side) = area.split_horizontally(size.width_px.saturating_sub(bar_w));
        let xe = edges(&self.xs);
        let ye = edges(&self.ys);
        let mut ctx = chart_on(
            &main,
            &self.title,
            size,
            (xe[0], xe[xe.len() - 1]),
            (ye[0], ye[ye.len() - 1]),
        )?;
        mesh(&mut ctx, &self.x_label, &self.y_label, size)
            .disable_mesh()
            .x_labels(10)
            .y_labels(10)
            .draw()
            .map_err(PlotError::draw)?;
        let nx = self.xs.len();
        let mut rects = Vec::with_capacity(self.cells.len());
        let mut dots = Vec::new();
        let mut rings = Vec::new();
        let mut crosses = Vec::new();
        for (k, c) in self.cells.iter().enumerate() {
            let (i, j) = (k % nx, k / nx);
            let fill = match c.state {
                State::Ok if c.value.is_finite() && !self.categories.is_empty() => {
                    COMFORT_COLOURS[(c.value as usize).min(COMFORT_COLOURS.len() - 1)]
                }
                State::Ok if c.value.is_finite() => viridis((c.value - lo) / span),
                State::Ok | State::Missing | State::RunsStopped => NO_VALUE,
                State::Unstable => UNSTABLE_GREY,
                State::NoEquilibrium => NO_EQUILIBRIUM_GREY,
            };
            rects.push(Rectangle::new(
                [(xe[i], ye[j]), (xe[i + 1], ye[j + 1])],
                fill.filled(),
            ));
            let centre = (self.xs[i], self.ys[j]);
            match c.state {
                State::Unstable => dots.push((centre, BLACK)),
                State::NoEquilibrium => dots.push((centre, WHITE)),
                State::RunsStopped => rings.push(centre),
                _ => {}
            }
            if !c.admissible && c.state != State::Missing {
                crosses.push(centre);
            }
        }
        ctx.draw_series(rects).map_err(PlotError::draw)?;
        // Marker size from the cell size in pixels.
        let plot_w = ctx.plotting_area().dim_in_pixel();
        let cell_px = (plot_w.0 as f64 / nx as f64).min(plot_w.1 as f64 / self.ys.len() as f64);
        let r = (cell_px / 7.0).clamp(1.0, 8.0) as i32;
        ctx.draw_series(dots.iter().map(|&(p, col)| Circle::new(p, r, col.filled())))
            .map_err(PlotError::draw)?;
        ctx.draw_series(
            rings
                .iter()
                .map(|&p| Circle::new(p, r, BLACK.stroke_width((r as u32 / 3).max(1)))),
        )
        .map_err(PlotError::draw)?;
        // A white cross on a black halo reads on every colour.
        let w = (r as u32 / 3).max(1);
        for (colour, width) in [(BLACK, w + 2), (WHITE, w)] {
            let style = ShapeStyle::from(colour).stroke_width(width);
            ctx.draw_series(
                crosses
                    .iter()
                    .map(|&p| Cross::new(p, (2 * r).max(2), style)),
            )
            .map_err(PlotError::draw)?;
        }
        if self.categories.is_empty() {
            draw_colorbar(&side, size, lo, hi, &self.value_label)
        } else {
            draw_categories(&side, size, &self.categories, &self.value_label)
        }
    }
}

/// The legend of a categorical map: one swatch per category, then the markers.
fn draw_categories<DB: DrawingBackend>(
    side: &Area<DB>,
    size: Size,
    categories: &[String],
    label: &str,
) -> Result<(), PlotError> {
    let f = |v: f64| size.font(v) as i32;
    let (x0, sw) = (f(12.0), f(16.0));
    let font = (FAMILY, size.font(13.0)).into_font().color(&BLACK);
    side.draw(&Text::new(
        label.to_string(),
        (x0 - f(6.0), f(12.0)),
        font.clone(),
    ))
    .map_err(PlotError::draw)?;
    let mut y = f(50.0);
    let markers = [
        (UNSTABLE_GREY, "unstable"),
        (NO_EQUILIBRIUM_GREY, "no equilibrium"),
        (NO_VALUE, "not checked"),
        (NO_VALUE, RUNS_STOPPED),
    ];
    let swatches = categories
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                COMFORT_COLOURS[i.min(COMFORT_COLOURS.len() - 1)],
                c.as_str(),
            )
        })
        .chain(markers);
    for (fill, text) in swatches {
        side.draw(&Rectangle::new([(x0, y), (x0 + sw, y + sw)], fill.filled()))
            .map_err(PlotError::draw)?;
        side.draw(&Rectangle::new(
            [(x0, y), (x0 + sw, y + sw)],
            BLACK.stroke_width(1),
        ))
        .map_err(PlotError::draw)?;
        if text == RUNS_STOPPED {
            side.draw(&Circle::new(
                (x0 + sw / 2, y + sw / 2),
                (sw / 4).max(2),
                BLACK.stroke_width(1),
            ))
            .map_err(PlotError::draw)?;
        }
        swatch_label(side, text, (x0 + sw + f(6.0), y + f(1.0)), &font)?;
        y += f(24.0);
    }
    Ok(())
}

/// The legend text of a design whose worst case is not drawn because a run stopped.
const RUNS_STOPPED: &str = "a run stopped";

/// The text of a legend entry, at `at` right of its swatch.
fn swatch_label<DB: DrawingBackend>(
    side: &Area<DB>,
    text: &str,
    at: (i32, i32),
    font: &TextStyle,
) -> Result<(), PlotError> {
    side.draw(&Text::new(text, at, font.clone()))
        .map_err(PlotError::draw)
}

fn draw_colorbar<DB: DrawingBackend>(
    side: &Area<DB>,
    size: Size,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<(), PlotError> {
    let (w, h) = side.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let f = |v: f64| size.font(v) as i32;
    let x0 = f(12.0);
    let bar_w = f(26.0);
    let top = f(50.0);
    let bottom = (h as f64 * 0.62) as i32;
    let tick_font = (FAMILY, size.font(14.0)).into_font().color(&BLACK);
    let steps = COLORBAR_STEPS as i32;
    let mut draws = Vec::new();
    for k in 0..steps {
        let y1 = bottom - (bottom - top) * k / steps;
        let y0 = bottom - (bottom - top) * (k + 1) / steps;
        let t = (k as f64 + 0.5) / steps as f64;
        draws.push(Rectangle::new(
            [(x0, y0), (x0 + bar_w, y1)],
            viridis(t).filled(),
        ));
    }
    for r in draws {
        side.draw(&r).map_err(PlotError::draw)?;
    }
    side.draw(&Rectangle::new(
        [(x0, top), (x0 + bar_w, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(PlotError::draw)?;
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        let y = bottom - (bottom - top) * k / 4;
        side.draw(&PathElement::new(
            vec![(x0 + bar_w, y), (x0 + bar_w + f(5.0), y)],
            BLACK,
        ))
        .map_err(PlotError::draw)?;
        side.draw(&Text::new(
            short(v),
            (x0 + bar_w + f(8.0), y - f(7.0)),
            tick_font.clone(),
        ))
        .map_err(PlotError::draw)?;
    }
    // The label, wrapped onto two lines if long, above the bar.
    let label_font = (FAMILY, size.font(13.0)).into_font().color(&BLACK);
    let (first, second) = split_label(label, 24);
    side.draw(&Text::new(
        first,
        (x0 - f(6.0), f(12.0)),
        label_font.clone(),
    ))
    .map_err(PlotError::draw)?;
    if let Some(s) = second {
        side.draw(&Text::new(s, (x0 - f(6.0), f(28.0)), label_font.clone()))
            .map_err(PlotError::draw)?;
    }
    // Legend of the markers.
    let sw = f(16.0);
    let mut y = bottom + f(26.0);
    let legend = [
        (UNSTABLE_GREY, Some(BLACK), false, "unstable"),
        (NO_EQUILIBRIUM_GREY, Some(WHITE), false, "no equilibrium"),
        (NO_VALUE, None, false, RUNS_STOPPED),
        (viridis(0.35), None, true, "β_s outside window"),
    ];
    for (fill, dot, cross, text) in legend {
        side.draw(&Rectangle::new([(x0, y), (x0 + sw, y + sw)], fill.filled()))
            .map_err(PlotError::draw)?;
        let c = (x0 + sw / 2, y + sw / 2);
        if text == RUNS_STOPPED {
            side.draw(&Circle::new(c, (sw / 4).max(2), BLACK.stroke_width(1)))
                .map_err(PlotError::draw)?;
        }
        if let Some(d) = dot {
            side.draw(&Circle::new(c, (sw / 5).max(1), d.filled()))
                .map_err(PlotError::draw)?;
        }
        if cross {
            for (colour, width) in [(BLACK, 4), (WHITE, 2)] {
                side.draw(&Cross::new(c, (sw / 3).max(2), colour.stroke_width(width)))
                    .map_err(PlotError::draw)?;
            }
        }
        swatch_label(side, text, (x0 + sw + f(6.0), y + f(1.0)), &label_font)?;
        y += f(24.0);
        let _ = w;
    }
    Ok(())
}

fn split_label(label: &str, width: usize) -> (String, Option<String>) {
    if label.chars().count() <= width {
        return (label.to_string(), None);
    }
    let chars: Vec<char> = label.chars().collect();
    let cut = chars[..width.min(chars.len())]
        .iter()
        .rposition(|c| *c == ' ')
        .unwrap_or(width);
    let first: String = chars[..cut].iter().collect();
    let second: String = chars[cut..].iter().collect();
    (first.trim().to_string(), Some(second.trim().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn middle_value() {
        assert!(middle(&[f64::NAN, f64::NAN]).is_nan());
        assert_eq!(middle(&[1.0, 2.0, 3.0, 4.0, 5.0]), 3.0);
        assert_eq!(middle(&[0.0, 10.0, 20.0, 30.0]), 10.0);
        assert_eq!(middle(&[7.0]), 7.0);
    }

    #[test]
    fn edges_are_midpoints() {
        assert_eq!(edges(&[1.0, 2.0, 4.0]), vec![0.5, 1.5, 3.0, 5.0]);
        assert_eq!(edges(&[2.0]).len(), 2);
    }

    #[test]
    fn viridis_ends() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
    }
}
