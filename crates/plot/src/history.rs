//! `history`: mid-span displacement and acceleration of one run against
//! time, each with its running RMS (the study's Figs. 9–12), from the file
//! `qzs simulate --out` writes.

use crate::error::PlotError;
use crate::figure::{LineChart, Marker, Panels, Series};
use crate::table::Table;
use plotters::style::RGBColor;

/// How the running RMS is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rms {
    /// RMS over [0, t] (cumulative): sqrt(1/t ∫₀ᵗ x² dτ), trapezoidal rule.
    Cumulative,
    /// RMS over the last `window_s` seconds, [t − window_s, t] (clipped at 0).
    Window(f64),
}

/// Running RMS of samples `x` at times `t` (increasing); trapezoidal rule.
/// At the first sample (no interval yet) it is |x₀|.
pub fn running_rms(t: &[f64], x: &[f64], how: Rms) -> Vec<f64> {
    let n = t.len().min(x.len());
    // integral[i] = ∫ from t[0] to t[i] of x² dτ
    let mut integral = vec![0.0; n];
    for i in 1..n {
        integral[i] = integral[i - 1] + 0.5 * (x[i - 1].powi(2) + x[i].powi(2)) * (t[i] - t[i - 1]);
    }
    let mut start = 0;
    (0..n)
        .map(|i| {
            if let Rms::Window(w) = how {
                while t[i] - t[start] > w + 1e-12 * w.max(1.0) {
                    start += 1;
                }
            }
            let dt = t[i] - t[start];
            if dt > 0.0 {
                ((integral[i] - integral[start]) / dt).max(0.0).sqrt()
            } else {
                x[i].abs()
            }
        })
        .collect()
}

/// Vertical marks where the walker's transfer (docs/model.md §4) ends after entry and begins
/// before exit, and where they leave, from the history's metadata (`transfer_s`,
/// `t_cross_s`, written by `qzs simulate --out`); none for a sudden transfer or a file
/// without them.
pub fn transfer_markers(history: &Table) -> Vec<Marker> {
    let get = |k: &str| history.metadata.get(k).and_then(|v| v.parse::<f64>().ok());
    let (Some(tau), Some(t_cross)) = (get("transfer_s"), get("t_cross_s")) else {
        return Vec::new();
    };
    if !(tau > 0.0 && t_cross > 0.0) {
        return Vec::new();
    }
    let s = crate::units::short;
    vec![
        Marker {
            label: format!("on the deck after {} s", s(tau.min(t_cross))),
            x: tau.min(t_cross),
        },
        Marker {
            label: format!("stepping off from {} s", s((t_cross - tau).max(0.0))),
            x: (t_cross - tau).max(0.0),
        },
        Marker {
            label: format!("off the deck at {} s", s(t_cross)),
            x: t_cross,
        },
    ]
}

/// The two panels: w(L/2) in mm with its running RMS, acceleration in m/s² with its running RMS.
pub fn panels(history: &Table, how: Rms, title: Option<&str>) -> Result<Panels, PlotError> {
    if let Rms::Window(w) = how {
        if !(w.is_finite() && w > 0.0) {
            return Err(PlotError::InvalidArgument {
                name: "--window".into(),
                value: w.to_string(),
                allowed: "a positive number of seconds".into(),
            });
        }
    }
    let t = history.numbers("t_s")?;
    let w = history.numbers("w_mid_m")?;
    let a = history.numbers("acc_mid_m_s2")?;
    if t.len() < 2 {
        return Err(PlotError::NoData {
            what: format!("{}: fewer than two samples", history.path.display()),
        });
    }
    if t.windows(2)
        .any(|p| p[1].partial_cmp(&p[0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(PlotError::InvalidArgument {
            name: "t_s".into(),
            value: history.path.display().to_string(),
            allowed: "times must increase strictly".into(),
        });
    }
    let rms_name = match how {
        Rms::Cumulative => "running RMS over [0, t]".to_string(),
        Rms::Window(w) => format!("RMS over the last {} s", crate::units::short(w)),
    };
    let w_mm: Vec<f64> = w.iter().map(|v| v * 1e3).collect();
    let markers = transfer_markers(history);
    let light = |c: RGBColor| Some(c);
    let panel = |title: String,
                 y_label: &str,
                 x: &[f64],
                 name: &str,
                 color: RGBColor,
                 rms_color: RGBColor| {
        let rms = running_rms(t, x, how);
        let mut signal = Series::new(name, t.iter().copied().zip(x.iter().copied()).collect());
        signal.color = light(color);
        signal.width = 1.0;
        let mut r = Series::new(rms_name.clone(), t.iter().copied().zip(rms).collect());
        r.color = Some(rms_color);
        r.width = 2.0;
        LineChart {
            title,
            x_label: "time t (s)".into(),
            y_label: y_label.into(),
            series: vec![signal, r],
            markers: markers.clone(),
            y_from_zero: true,
        }
    };
    let top_title = title.map_or_else(
        || "Mid-span deflection (positive down)".to_string(),
        |s| s.to_string(),
    );
    Ok(Panels {
        panels: vec![
            panel(
                top_title,
                "w(L/2) (mm)",
                &w_mm,
                "w(L/2)",
                RGBColor(110, 160, 210),
                RGBColor(0, 60, 140),
            ),
            panel(
                "Mid-span acceleration".into(),
                "acceleration (m/s²)",
                a,
                "acceleration",
                RGBColor(235, 150, 100),
                RGBColor(170, 40, 0),
            ),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_a_sine_tends_to_amplitude_over_root_two() {
        let t: Vec<f64> = (0..=20_000).map(|i| i as f64 * 1e-3).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| 3.0 * (2.0 * std::f64::consts::PI * t).sin())
            .collect();
        let r = running_rms(&t, &x, Rms::Cumulative);
        assert!((r.last().unwrap() - 3.0 / 2f64.sqrt()).abs() < 1e-4);
        assert_eq!(r[0], 0.0);
        // A one-period window gives the same value already after one period.
        let rw = running_rms(&t, &x, Rms::Window(1.0));
        assert!((rw[1500] - 3.0 / 2f64.sqrt()).abs() < 1e-4, "{}", rw[1500]);
    }

    #[test]
    fn window_forgets_the_past() {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let x: Vec<f64> = t.iter().map(|&t| if t < 5.0 { 2.0 } else { 0.0 }).collect();
        let cum = running_rms(&t, &x, Rms::Cumulative);
        let win = running_rms(&t, &x, Rms::Window(1.0));
        assert!((cum[100] - (2.0f64.powi(2) * 4.95 / 10.0).sqrt()).abs() < 1e-9);
        assert_eq!(win[100], 0.0);
        assert!((win[30] - 2.0).abs() < 1e-12);
    }
}
