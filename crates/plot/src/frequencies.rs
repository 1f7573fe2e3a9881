//! `frequencies`: natural frequencies f1..fN against k_h or β_s at a fixed
//! θ0, computed on the fly with the solver (the study's Fig. 6).

use crate::error::PlotError;
use crate::figure::{LineChart, Marker, Series};
use crate::units::short;
use qzs_solver::{Design, HorizontalStiffness, Model, SolverError, SupportKind, VerticalStiffness};

/// The swept quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sweep {
    /// k_h of both QZS supports, N/m.
    KhNPerM,
    /// β_s of both QZS supports, dimensionless.
    BetaS,
}

/// A range `from:to:count` (count ≥ 2 values, ends included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values.
    pub count: usize,
}

impl Range {
    /// Parses `FROM:TO:COUNT`; `arg` names the option in errors.
    pub fn parse(arg: &str, text: &str) -> Result<Range, PlotError> {
        let bad = |why: &str| PlotError::InvalidArgument {
            name: arg.into(),
            value: text.into(),
            allowed: why.into(),
        };
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("FROM:TO:COUNT, e.g. 100000:2000000:200"));
        }
        let from: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| bad("FROM must be a number"))?;
        let to: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| bad("TO must be a number"))?;
        let count: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("COUNT must be a whole number"))?;
        if !(from.is_finite() && to.is_finite() && from >= 0.0 && to > from) {
            return Err(bad("need 0 <= FROM < TO"));
        }
        if !(2..=100_000).contains(&count) {
            return Err(bad("COUNT between 2 and 100000"));
        }
        Ok(Range { from, to, count })
    }
    /// The values, ends included.
    pub fn values(&self) -> Vec<f64> {
        (0..self.count)
            .map(|i| self.from + (self.to - self.from) * i as f64 / (self.count - 1) as f64)
            .collect()
    }
}

/// S / (n·L_bar·sin θ0·(1 − cos θ0)): k_h of the ideal QZS design (docs/model.md §2), N/m.
pub fn k_h_qzss_n_per_m(model: &Model) -> f64 {
    let s = &model.left;
    let load = s
        .static_load_n
        .unwrap_or_else(|| model.bridge.static_support_load_n());
    load / (s.bars as f64 * s.bar_length_m * s.theta0_rad.sin() * (1.0 - s.theta0_rad.cos()))
}

/// The model with the swept value applied to every QZS support.
pub fn model_at(model: &Model, sweep: Sweep, value: f64) -> Model {
    let mut m = model.clone();
    for s in [&mut m.left, &mut m.right] {
        if s.kind == SupportKind::Qzs {
            s.k_h = match sweep {
                Sweep::KhNPerM => HorizontalStiffness::Value(value),
                Sweep::BetaS => HorizontalStiffness::BetaS(value),
            };
        }
    }
    m
}

/// Checks that the model has a QZS support to sweep.
pub fn check_qzs(model: &Model) -> Result<(), PlotError> {
    if model.left.kind != SupportKind::Qzs && model.right.kind != SupportKind::Qzs {
        return Err(PlotError::InvalidArgument {
            name: "support.kind".into(),
            value: model.left.kind.name().into(),
            allowed: "frequencies sweeps k_h or β_s of a QZS support; set support.kind=\"qzs\""
                .into(),
        });
    }
    Ok(())
}

/// Natural frequencies of each model; empty where the design has no
/// equilibrium, is unstable or its modal basis fails.
pub fn compute(models: &[Model]) -> Result<Vec<Vec<f64>>, PlotError> {
    models
        .iter()
        .map(|m| match Design::new(m) {
            Ok(d) => Ok(d.statics().frequencies_hz.clone()),
            Err(SolverError::ModalRoots { .. }) => Ok(vec![]),
            Err(e) => Err(PlotError::Solver(e)),
        })
        .collect()
}

/// Builds the chart from frequencies computed at `values` (one curve per mode).
pub fn chart_from(
    model: &Model,
    sweep: Sweep,
    values: &[f64],
    freqs: &[Vec<f64>],
    title: Option<&str>,
) -> Result<LineChart, PlotError> {
    let modes = freqs.iter().map(Vec::len).max().unwrap_or(0);
    if modes == 0 {
        return Err(PlotError::NoData {
            what: "no design in the range is stable (no frequencies)".into(),
        });
    }
    let (factor, x_label) = match sweep {
        Sweep::KhNPerM => (1e-3, "horizontal spring stiffness k_h (kN/m)"),
        Sweep::BetaS => (1.0, "stability parameter β_s = k_h / k_h,QZSS"),
    };
    let series = (0..modes)
        .map(|r| {
            let pts = values
                .iter()
                .zip(freqs)
                .map(|(&v, f)| (v * factor, f.get(r).copied().unwrap_or(f64::NAN)))
                .collect();
            Series::new(format!("f{}", r + 1), pts)
        })
        .collect();
    let qzs = if model.left.kind == SupportKind::Qzs {
        &model.left
    } else {
        &model.right
    };
    let k_qzss = k_h_qzss_n_per_m(model);
    let marker_x = match sweep {
        Sweep::KhNPerM => k_qzss * 1e-3,
        Sweep::BetaS => 1.0,
    };
    let markers = if (values[0] * factor..=values[values.len() - 1] * factor).contains(&marker_x) {
        vec![Marker {
            label: format!("k_h,QZSS = {} kN/m", short(k_qzss * 1e-3)),
            x: marker_x,
        }]
    } else {
        vec![]
    };
    let k_v = match qzs.k_v {
        VerticalStiffness::Analytic => "k_v = k_v* (analytic)".to_string(),
        VerticalStiffness::Value(v) => format!("k_v = {} kN/m", short(v * 1e-3)),
    };
    let default_title = format!(
        "Natural frequencies at θ0 = {}°, {k_v}",
        short(qzs.theta0_rad.to_degrees())
    );
    Ok(LineChart {
        title: title.map_or(default_title, str::to_string),
        x_label: x_label.into(),
        y_label: "natural frequency (Hz)".into(),
        series,
        markers,
        y_from_zero: true,
    })
}

/// Computes the frequencies and builds the chart.
pub fn chart(
    model: &Model,
    sweep: Sweep,
    range: Range,
    title: Option<&str>,
) -> Result<LineChart, PlotError> {
    check_qzs(model)?;
    let values = range.values();
    let models: Vec<Model> = values.iter().map(|&v| model_at(model, sweep, v)).collect();
    let freqs = compute(&models)?;
    chart_from(model, sweep, &values, &freqs, title)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_parses_and_checks() {
        let r = Range::parse("--k-h", "100:200:3").unwrap();
        assert_eq!(r.values(), vec![100.0, 150.0, 200.0]);
        assert!(Range::parse("--k-h", "100:200").is_err());
        assert!(Range::parse("--k-h", "200:100:5").is_err());
        assert!(Range::parse("--k-h", "1:2:1").is_err());
        assert!(Range::parse("--k-h", "a:2:5").is_err());
    }

    #[test]
    fn k_h_qzss_matches_model_md() {
        let mut m = Model::default();
        m.left.theta0_rad = 30f64.to_radians();
        assert!((k_h_qzss_n_per_m(&m) - 1220.38e3).abs() < 10.0);
        m.left.theta0_rad = 42.5f64.to_radians();
        assert!((k_h_qzss_n_per_m(&m) - 460.58e3).abs() < 10.0);
    }

    #[test]
    fn model_at_sets_both_qzs_supports() {
        let m = model_at(&Model::default(), Sweep::KhNPerM, 5e5);
        assert_eq!(m.left.k_h, HorizontalStiffness::Value(5e5));
        assert_eq!(m.right.k_h, HorizontalStiffness::Value(5e5));
    }
}
