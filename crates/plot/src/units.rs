//! Display names and units of the engine's columns: lengths in mm,
//! forces in kN, stiffness in kN/m, so that axes read at a glance.

/// How a column is shown: a readable name, a unit and a factor from SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Display {
    /// Readable name, e.g. "max. mid-span deflection".
    pub name: String,
    /// Unit shown, e.g. "mm" (empty for dimensionless).
    pub unit: &'static str,
    /// Multiply the stored SI value by this to get the shown value.
    pub factor: f64,
}

impl Display {
    /// "name (unit)", or the name alone when dimensionless.
    pub fn label(&self) -> String {
        if self.unit.is_empty() {
            self.name.clone()
        } else {
            format!("{} ({})", self.name, self.unit)
        }
    }
}

/// The display of a column, from its name (the unit is in the name's suffix).
pub fn display(column: &str) -> Display {
    let known = [
        ("max_defl_m", "max. mid-span deflection"),
        ("max_flex_m", "max. mid-span bending deflection"),
        ("max_acc_m_s2", "max. mid-span acceleration"),
        ("rms_defl_m", "RMS mid-span deflection"),
        ("mtvv_acc_m_s2", "MTVV of the mid-span acceleration"),
        (
            "rms_acc_m_s2",
            "RMS mid-span acceleration over the crossing",
        ),
        ("max_stroke_left_m", "max. left support stroke"),
        ("max_stroke_right_m", "max. right support stroke"),
        ("max_support_force_left_n", "max. left support force"),
        ("max_support_force_right_n", "max. right support force"),
        ("t_at_max_s", "time of max. deflection"),
        ("theta0_deg", "θ0"),
        ("beta_s", "β_s"),
        ("lambda_n_s_per_m", "λ"),
        ("k_h_n_per_m", "k_h"),
        ("k_v_n_per_m", "k_v"),
        ("fp_hz", "pacing frequency f_p"),
        ("speed_m_per_s", "walking speed"),
        ("mass_kg", "pedestrian mass"),
        ("f1_hz", "f1"),
        ("f2_hz", "f2"),
        ("f3_hz", "f3"),
        ("f4_hz", "f4"),
    ];
    let base = column.rsplit('.').next().unwrap_or(column);
    let mut name = None;
    for (key, text) in known {
        if base == key {
            name = Some(text.to_string());
        } else if let Some(rest) = base.strip_prefix("worst_") {
            if rest == key {
                name = Some(format!("worst-case {text}"));
            }
        }
    }
    let name = name.unwrap_or_else(|| base.to_string());
    let (unit, factor) = unit_of(base);
    Display { name, unit, factor }
}

/// The shown unit and factor from SI of a column name's suffix.
fn unit_of(name: &str) -> (&'static str, f64) {
    if name.ends_with("beta_s") {
        return ("", 1.0);
    }
    // The span itself in metres (deflections, strokes and bars in mm).
    if name == "length_m" {
        return ("m", 1.0);
    }
    // Longest suffixes first.
    let table: [(&str, &str, f64); 14] = [
        ("_n_s_per_m", "kN·s/m", 1e-3),
        ("_n_per_m", "kN/m", 1e-3),
        ("_kg_per_m", "kg/m", 1.0),
        ("_n_m2", "kN·m²", 1e-3),
        ("_m_per_s2", "m/s²", 1.0),
        ("_m_per_s", "m/s", 1.0),
        ("_m_s2", "m/s²", 1.0),
        ("_hz", "Hz", 1.0),
        ("_deg", "°", 1.0),
        ("_kg", "kg", 1.0),
        ("_n", "kN", 1e-3),
        ("_s", "s", 1.0),
        ("_m", "mm", 1e3),
        ("_rad", "rad", 1.0),
    ];
    for (suffix, unit, factor) in table {
        if name.ends_with(suffix) {
            return (unit, factor);
        }
    }
    ("", 1.0)
}

/// A compact number for labels: 4 significant digits, no trailing zeros.
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-3) {
        return format!("{v:.3e}");
    }
    let digits = (4 - (v.abs().max(1e-300).log10().floor() as i32 + 1)).clamp(0, 6) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_follow_the_suffix() {
        let d = display("max_defl_m");
        assert_eq!(d.label(), "max. mid-span deflection (mm)");
        assert_eq!(d.factor, 1e3);
        assert_eq!(
            display("worst_max_acc_m_s2").label(),
            "worst-case max. mid-span acceleration (m/s²)"
        );
        assert_eq!(display("lambda_n_s_per_m").unit, "kN·s/m");
        assert_eq!(display("k_h_n_per_m").factor, 1e-3);
        assert_eq!(display("beta_s").label(), "β_s");
        assert_eq!(display("support.theta0_deg").label(), "θ0 (°)");
        assert_eq!(display("something_else").label(), "something_else");
        // Every axis a sweep can have gets its own unit, not the `_m` of a length.
        for (name, unit, factor) in [
            ("mass_per_length_kg_per_m", "kg/m", 1.0),
            ("bending_stiffness_n_m2", "kN·m²", 1e-3),
            ("gravity_m_per_s2", "m/s²", 1.0),
            ("length_m", "m", 1.0),
            ("bar_length_m", "mm", 1e3),
            ("speed_m_per_s", "m/s", 1.0),
            ("mass_kg", "kg", 1.0),
            ("transfer_s", "s", 1.0),
            ("bars", "", 1.0),
            ("damping_ratio", "", 1.0),
        ] {
            let d = display(name);
            assert_eq!((d.unit, d.factor), (unit, factor), "{name}");
        }
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short(19811.0), "19811");
        assert_eq!(short(0.9), "0.9");
        assert_eq!(short(42.5), "42.5");
        assert_eq!(short(1.23456), "1.235");
        assert_eq!(short(0.0), "0");
    }
}
