//! `scatter`: points of two design values against each other, e.g. the
//! Pareto front of two objectives with the non-dominated designs marked.

use crate::error::PlotError;
use crate::figure::{chart_on, mesh, min_max, pad, Area, Figure, Size, FAMILY, PALETTE};
use plotters::prelude::*;

/// One group of points, drawn with one colour and legend entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Legend text.
    pub label: String,
    /// The points (non-finite ones are left out).
    pub points: Vec<(f64, f64)>,
    /// Marker radius, px at the default size.
    pub radius: f64,
    /// Colour index into the palette.
    pub color: usize,
}

/// A scatter chart of point groups (drawn in order: later groups on top).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scatter {
    /// Title.
    pub title: String,
    /// x axis label, with unit.
    pub x_label: String,
    /// y axis label, with unit.
    pub y_label: String,
    /// The groups.
    pub groups: Vec<Group>,
}

impl Figure for Scatter {
    fn draw<DB: DrawingBackend>(&self, area: &Area<DB>, size: Size) -> Result<(), PlotError> {
        let pts = || self.groups.iter().flat_map(|g| g.points.iter());
        let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
        let xr = pad(
            min_max(pts().filter(ok).map(|p| p.0)).unwrap_or((0.0, 1.0)),
            0.05,
        );
        let yr = pad(
            min_max(pts().filter(ok).map(|p| p.1)).unwrap_or((0.0, 1.0)),
            0.05,
        );
        let mut ctx = chart_on(area, &self.title, size, xr, yr)?;
        mesh(&mut ctx, &self.x_label, &self.y_label, size)
            .draw()
            .map_err(PlotError::draw)?;
        for g in &self.groups {
            let color = PALETTE[g.color % PALETTE.len()];
            let r = size.font(g.radius).max(1.0) as i32;
            let points: Vec<(f64, f64)> = g.points.iter().filter(ok).copied().collect();
            ctx.draw_series(
                points
                    .iter()
                    .map(|p| Circle::new(*p, r, color.mix(0.85).filled())),
            )
            .map_err(PlotError::draw)?
            .label(format!("{} ({})", g.label, points.len()))
            .legend(move |(x, y)| Circle::new((x + 8, y), r, color.filled()));
        }
        ctx.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FAMILY, size.font(14.0)))
            .draw()
            .map_err(PlotError::draw)?;
        Ok(())
    }
}
