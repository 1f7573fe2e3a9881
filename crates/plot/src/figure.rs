//! Output formats, the embedded font, and line charts (one or several
//! stacked panels, several curves each, with a legend).

use crate::error::PlotError;
use plotters::chart::MeshStyle;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, see `assets/DejaVuSans-LICENSE.txt`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The font family every figure uses (registered from [`FONT`]).
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the embedded font with plotters, once per process.
pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [FontStyle::Normal, FontStyle::Bold] {
            if plotters::style::register_font(FAMILY, style, FONT).is_err() {
                panic!("the embedded DejaVu Sans font does not parse");
            }
        }
    });
}

/// Figure size in pixels (SVG user units for SVG).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Size {
    /// Width, px.
    pub width_px: u32,
    /// Height, px.
    pub height_px: u32,
}

impl Default for Size {
    fn default() -> Self {
        Size {
            width_px: 1000,
            height_px: 600,
        }
    }
}

impl Size {
    /// Checks the size is drawable: 200..=10000 px each way.
    pub fn check(self) -> Result<Size, PlotError> {
        for (name, v) in [("--width", self.width_px), ("--height", self.height_px)] {
            if !(200..=10_000).contains(&v) {
                return Err(PlotError::InvalidArgument {
                    name: name.into(),
                    value: v.to_string(),
                    allowed: "between 200 and 10000 pixels".into(),
                });
            }
        }
        Ok(self)
    }
    /// A font size scaled to the figure: `base` px at 600 px height.
    pub(crate) fn font(self, base: f64) -> f64 {
        let scale = (self.height_px.min(self.width_px * 6 / 10) as f64 / 600.0).clamp(0.5, 4.0);
        (base * scale).round()
    }
}

/// Output format, from the file's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Scalable vector graphics (`.svg`).
    Svg,
    /// Portable network graphics (`.png`).
    Png,
}

impl Format {
    /// The format of an output path: `.svg` or `.png` (any case).
    pub fn of(path: &Path) -> Result<Format, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Format::Svg),
            Some("png") => Ok(Format::Png),
            _ => Err(PlotError::UnknownExtension {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// Something that draws itself on any plotters backend.
pub trait Figure {
    /// Draws the figure onto the whole of `area` (already filled white).
    fn draw<DB: DrawingBackend>(&self, area: &Area<DB>, size: Size) -> Result<(), PlotError>;
}

/// The drawing area a figure draws on (the whole figure or one panel of it).
pub type Area<DB> = DrawingArea<DB, Shift>;

/// Draws `figure` into `path` (SVG or PNG by extension) at `size`.
pub fn save<F: Figure>(figure: &F, path: &Path, size: Size) -> Result<(), PlotError> {
    let size = size.check()?;
    let format = Format::of(path)?;
    register_font();
    let dims = (size.width_px, size.height_px);
    // Plotters reports I/O failures only as a backend error string; check
    // the folder first so a wrong path gets a clear message.
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(PlotError::Io {
                path: path.to_path_buf(),
                message: "folder does not exist".into(),
            });
        }
    }
    match format {
        Format::Svg => draw_to_file(figure, SVGBackend::new(path, dims), size, path),
        Format::Png => draw_to_file(figure, BitMapBackend::new(path, dims), size, path),
    }
}

/// Draws `figure` with `backend`, which writes `path`.
fn draw_to_file<F: Figure, DB: DrawingBackend>(
    figure: &F,
    backend: DB,
    size: Size,
    path: &Path,
) -> Result<(), PlotError> {
    let area = backend.into_drawing_area();
    draw_on_white(figure, &area, size)?;
    area.present().map_err(|e| PlotError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Fills `area` white and draws `figure` on it.
fn draw_on_white<F: Figure, DB: DrawingBackend>(
    figure: &F,
    area: &Area<DB>,
    size: Size,
) -> Result<(), PlotError> {
    area.fill(&WHITE).map_err(PlotError::draw)?;
    figure.draw(area, size)
}

/// The Cartesian chart of every figure on `area`: `title` above, room for the axis
/// labels, x and y over the given ranges.
pub(crate) fn chart_on<'a, DB: DrawingBackend>(
    area: &'a Area<DB>,
    title: &str,
    size: Size,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>, PlotError> {
    ChartBuilder::on(area)
        .caption(title, (FAMILY, size.font(20.0)))
        .margin(size.font(12.0) as i32)
        .x_label_area_size(size.font(46.0) as i32)
        .y_label_area_size(size.font(72.0) as i32)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(PlotError::draw)
}

/// The mesh of every figure: axis labels, fonts and short tick labels; the caller adds
/// its own settings and draws it.
pub(crate) fn mesh<'a, 'b, DB: DrawingBackend>(
    ctx: &'b mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_label: &str,
    y_label: &str,
    size: Size,
) -> MeshStyle<'a, 'b, RangedCoordf64, RangedCoordf64, DB> {
    let mut m = ctx.configure_mesh();
    m.x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style((FAMILY, size.font(17.0)))
        .label_style((FAMILY, size.font(14.0)))
        .x_label_formatter(&short_label)
        .y_label_formatter(&short_label);
    m
}

fn short_label(v: &f64) -> String {
    crate::units::short(*v)
}

/// Draws `figure` as SVG text at `size` (for pages that embed their figures).
pub fn svg_string<F: Figure>(figure: &F, size: Size) -> Result<String, PlotError> {
    let size = size.check()?;
    register_font();
    let mut out = String::new();
    {
        let area =
            SVGBackend::with_string(&mut out, (size.width_px, size.height_px)).into_drawing_area();
        draw_on_white(figure, &area, size)?;
        area.present().map_err(PlotError::draw)?;
    }
    Ok(out)
}

/// Line colours, in order of the series (Okabe–Ito, colour-blind safe, then tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One curve: its legend label and points; a non-finite y is a gap in the line.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points in drawing units (already scaled, e.g. mm), in x order.
    pub points: Vec<(f64, f64)>,
    /// Colour; `None`: the palette colour of its position.
    pub color: Option<RGBColor>,
    /// Line width, px at 600 px height.
    pub width: f64,
}

impl Series {
    /// A curve with the default colour and width.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            label: label.into(),
            points,
            color: None,
            width: 2.0,
        }
    }

    /// The runs of consecutive finite points (each drawn as one line).
    pub fn segments(&self) -> Vec<&[(f64, f64)]> {
        self.points
            .split(|(x, y)| !(x.is_finite() && y.is_finite()))
            .filter(|s| !s.is_empty())
            .collect()
    }
}

/// A vertical marker line with a legend label (e.g. k_h,QZSS).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Legend text.
    pub label: String,
    /// x position.
    pub x: f64,
}

/// One panel: title, axis labels (with units) and curves.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineChart {
    /// Title above the panel.
    pub title: String,
    /// x axis label, with unit.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Vertical marker lines.
    pub markers: Vec<Marker>,
    /// Include y = 0 in the y range.
    pub y_from_zero: bool,
}

impl LineChart {
    /// The points of every series.
    fn points(&self) -> impl Iterator<Item = &(f64, f64)> {
        self.series.iter().flat_map(|s| s.points.iter())
    }
    fn x_range(&self) -> Option<(f64, f64)> {
        let xs = self.points().filter(|p| p.1.is_finite()).map(|p| p.0);
        let xs = xs.chain(self.markers.iter().map(|m| m.x));
        min_max(xs)
    }
    fn y_range(&self) -> Option<(f64, f64)> {
        let ys = self.points().filter(|p| p.0.is_finite()).map(|p| p.1);
        let (lo, hi) = min_max(ys)?;
        Some(if self.y_from_zero {
            (lo.min(0.0), hi.max(0.0))
        } else {
            (lo, hi)
        })
    }
    /// Number of drawn lines: one per contiguous segment of every series.
    pub fn line_count(&self) -> usize {
        self.series.iter().map(|s| s.segments().len()).sum()
    }
}

/// The corner where the legend box (a fraction `box_w` × `box_h` of the
/// plotting area) covers the least of the curves.
fn legend_corner(
    chart: &LineChart,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    box_w: f64,
    box_h: f64,
) -> SeriesLabelPosition {
    // Points along every segment, 40 per segment piece, in [0, 1]².
    let mut pts = Vec::new();
    for s in &chart.series {
        for seg in s.segments() {
            for w in seg.windows(2) {
                for k in 0..40 {
                    let t = k as f64 / 40.0;
                    let x = w[0].0 + (w[1].0 - w[0].0) * t;
                    let y = w[0].1 + (w[1].1 - w[0].1) * t;
                    pts.push(((x - x0) / (x1 - x0), (y - y0) / (y1 - y0)));
                }
            }
            if let Some(last) = seg.last() {
                pts.push(((last.0 - x0) / (x1 - x0), (last.1 - y0) / (y1 - y0)));
            }
        }
    }
    let m = 0.02;
    let candidates = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - box_w - m, 1.0 - m),
            (1.0 - box_h - m, 1.0 - m),
        ),
        (
            SeriesLabelPosition::UpperLeft,
            (m, box_w + m),
            (1.0 - box_h - m, 1.0 - m),
        ),
        (
            SeriesLabelPosition::LowerRight,
            (1.0 - box_w - m, 1.0 - m),
            (m, box_h + m),
        ),
        (
            SeriesLabelPosition::LowerLeft,
            (m, box_w + m),
            (m, box_h + m),
        ),
        (
            SeriesLabelPosition::MiddleRight,
            (1.0 - box_w - m, 1.0 - m),
            (0.5 - box_h / 2.0, 0.5 + box_h / 2.0),
        ),
    ];
    let covered = |(xa, xb): (f64, f64), (ya, yb): (f64, f64)| {
        pts.iter()
            .filter(|p| p.0 >= xa && p.0 <= xb && p.1 >= ya && p.1 <= yb)
            .count()
    };
    candidates
        .into_iter()
        .map(|(pos, xs, ys)| (covered(xs, ys), pos))
        .min_by_key(|(n, _)| *n)
        .map(|(_, pos)| pos)
        .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// Minimum and maximum of the finite values, if any.
pub(crate) fn min_max(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens a range by a fraction on each side (and makes an empty range non-empty).
pub(crate) fn pad((lo, hi): (f64, f64), fraction: f64) -> (f64, f64) {
    if hi > lo {
        let d = (hi - lo) * fraction;
        (lo - d, hi + d)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// Several panels stacked vertically (one panel is an ordinary chart).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panels {
    /// The panels, top to bottom.
    pub panels: Vec<LineChart>,
}

impl Figure for LineChart {
    fn draw<DB: DrawingBackend>(&self, area: &Area<DB>, size: Size) -> Result<(), PlotError> {
        draw_line_chart(self, area, size)
    }
}

impl Figure for Panels {
    fn draw<DB: DrawingBackend>(&self, area: &Area<DB>, size: Size) -> Result<(), PlotError> {
        let n = self.panels.len().max(1);
        let parts = area.split_evenly((n, 1));
        let panel_size = Size {
            width_px: size.width_px,
            height_px: (size.height_px / n as u32).max(1),
        };
        // Fonts sized for the whole figure, not for each panel.
        let font_size = Size {
            height_px: size.height_px.min(panel_size.height_px * 2),
            ..size
        };
        for (chart, part) in self.panels.iter().zip(parts.iter()) {
            draw_line_chart(chart, part, font_size)?;
        }
        Ok(())
    }
}

fn draw_line_chart<DB: DrawingBackend>(
    chart: &LineChart,
    area: &Area<DB>,
    size: Size,
) -> Result<(), PlotError> {
    let (x_range, y_range) = match (chart.x_range(), chart.y_range()) {
        (Some(x), Some(y)) => (x, y),
        _ => {
            return Err(PlotError::NoData {
                what: format!("every point of \"{}\" is missing", chart.title),
            })
        }
    };
    let x_range = if x_range.1 > x_range.0 {
        x_range
    } else {
        pad(x_range, 0.0)
    };
    let y_range = pad(y_range, 0.05);
    let tick_font = (FAMILY, size.font(14.0));
    let mut ctx = chart_on(area, &chart.title, size, x_range, y_range)?;
    mesh(&mut ctx, &chart.x_label, &chart.y_label, size)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .x_labels(10)
        .y_labels(8)
        .draw()
        .map_err(PlotError::draw)?;
    let stroke_scale = size.font(1.0).max(1.0);
    for (i, series) in chart.series.iter().enumerate() {
        let color = series.color.unwrap_or(PALETTE[i % PALETTE.len()]);
        let style = ShapeStyle::from(color)
            .stroke_width((series.width * stroke_scale).round().max(1.0) as u32);
        for (k, segment) in series.segments().into_iter().enumerate() {
            let drawn = if segment.len() == 1 {
                // A lone point: a dot, so it is not lost.
                ctx.draw_series(std::iter::once(Circle::new(segment[0], 3, style.filled())))
                    .map_err(PlotError::draw)?
            } else {
                ctx.draw_series(LineSeries::new(segment.iter().copied(), style))
                    .map_err(PlotError::draw)?
            };
            if k == 0 {
                let legend_style = style;
                drawn.label(&series.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], legend_style)
                });
            }
        }
    }
    for marker in &chart.markers {
        let style = ShapeStyle::from(RGBColor(90, 90, 90)).stroke_width(stroke_scale as u32);
        ctx.draw_series(std::iter::once(PathElement::new(
            vec![(marker.x, y_range.0), (marker.x, y_range.1)],
            style,
        )))
        .map_err(PlotError::draw)?
        .label(&marker.label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    if chart.series.iter().any(|s| !s.label.is_empty()) {
        let (pw, ph) = ctx.plotting_area().dim_in_pixel();
        let entries = chart.series.len() + chart.markers.len();
        let longest = chart
            .series
            .iter()
            .map(|s| s.label.chars().count())
            .chain(chart.markers.iter().map(|m| m.label.chars().count()))
            .max()
            .unwrap_or(0);
        let font_px = size.font(14.0);
        let box_w = ((longest as f64 * 0.58 * font_px + 50.0) / pw.max(1) as f64).min(1.0);
        let box_h = ((entries as f64 * 1.4 * font_px + 12.0) / ph.max(1) as f64).min(1.0);
        let position = legend_corner(chart, x_range, y_range, box_w, box_h);
        ctx.configure_series_labels()
            .position(position)
            .label_font(tick_font)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .draw()
            .map_err(PlotError::draw)?;
    }
    Ok(())
}
