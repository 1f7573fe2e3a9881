//! Design-level responses that can be objectives: of a multi-objective search
//! (`[optimize] objectives`) and of the Pareto flags of a sweep
//! (`[reduce] pareto`). Each is minimized.
//!
//! The name of an objective is a column of `designs.parquet` (or one built
//! from such columns, e.g. the larger stroke of the two ends); this table is
//! the one place that maps a name to its value, so adding an objective is one
//! line of [`OBJECTIVES`]. One comes from the crowd check instead of the
//! walker's runs ([`CROWD_MAX_ACC`], [`needs_crowd`]).

/// How an objective's value is obtained from the design-level columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The value of one `designs.parquet` column.
    Column(&'static str),
    /// The largest of several columns (NaN if any is NaN).
    MaxOf(&'static [&'static str]),
}

/// The crowd check's peak acceleration (docs/model.md §4b), the value a footbridge's
/// comfort class is approved on: an objective (and an optimizer constraint) of a job with
/// `[crowd]` only.
pub const CROWD_MAX_ACC: &str = "crowd_max_acc_m_s2";

/// Every objective name with its source, in the order of error messages.
pub const OBJECTIVES: [(&str, Source); 13] = [
    ("worst_max_defl_m", Source::Column("worst_max_defl_m")),
    ("worst_max_flex_m", Source::Column("worst_max_flex_m")),
    ("worst_max_acc_m_s2", Source::Column("worst_max_acc_m_s2")),
    ("worst_mtvv_acc_m_s2", Source::Column("worst_mtvv_acc_m_s2")),
    ("worst_rms_defl_m", Source::Column("worst_rms_defl_m")),
    ("worst_rms_acc_m_s2", Source::Column("worst_rms_acc_m_s2")),
    (
        "worst_max_stroke_m",
        Source::MaxOf(&["worst_max_stroke_left_m", "worst_max_stroke_right_m"]),
    ),
    (
        "worst_max_stroke_left_m",
        Source::Column("worst_max_stroke_left_m"),
    ),
    (
        "worst_max_stroke_right_m",
        Source::Column("worst_max_stroke_right_m"),
    ),
    (
        "worst_max_support_force_n",
        Source::MaxOf(&[
            "worst_max_support_force_left_n",
            "worst_max_support_force_right_n",
        ]),
    ),
    (
        "worst_max_support_force_left_n",
        Source::Column("worst_max_support_force_left_n"),
    ),
    (
        "worst_max_support_force_right_n",
        Source::Column("worst_max_support_force_right_n"),
    ),
    (CROWD_MAX_ACC, Source::Column(CROWD_MAX_ACC)),
];

/// Whether objective `name` is the crowd check's: the job needs `[crowd]`, and a design
/// whose check did not run to the end (no equilibrium, unstable, stroke exceeded or
/// diverged under the crowd) has no value for it.
pub fn needs_crowd(name: &str) -> bool {
    name == CROWD_MAX_ACC
}

/// What a job that names the crowd objective without a crowd check is told is allowed.
pub fn crowd_needed_allowed() -> String {
    format!(
        "{CROWD_MAX_ACC} is the crowd check's peak: add a [crowd] section (e.g. \
         traffic_class = \"TC2\", docs/model.md §4b), or name the walker's responses only"
    )
}

/// The error of a job that names the crowd objective as `key` without a crowd check.
pub fn crowd_needed(key: &str, value: &str) -> crate::JobError {
    crate::JobError::Invalid {
        key: key.to_string(),
        value: value.to_string(),
        allowed: crowd_needed_allowed(),
    }
}

/// Most objectives a list may name.
pub const MAX_OBJECTIVES: usize = 4;

/// The source of objective `name`, if it is one.
pub fn source(name: &str) -> Option<Source> {
    OBJECTIVES.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// The known objective names, comma-separated (for error messages).
pub fn names_text() -> String {
    OBJECTIVES
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The columns objective `name` is computed from (empty for an unknown name).
pub fn columns(name: &str) -> Vec<&'static str> {
    match source(name) {
        Some(Source::Column(c)) => vec![c],
        Some(Source::MaxOf(cs)) => cs.to_vec(),
        None => Vec::new(),
    }
}

/// The value of objective `name` given a lookup of design-level columns by name
/// (`None`, NaN or an unknown name give NaN).
pub fn value(name: &str, get: impl Fn(&str) -> Option<f64>) -> f64 {
    let col = |c: &str| get(c).unwrap_or(f64::NAN);
    match source(name) {
        Some(Source::Column(c)) => col(c),
        Some(Source::MaxOf(cs)) => cs.iter().fold(f64::NEG_INFINITY, |m, c| {
            let v = col(c);
            if v.is_nan() || m.is_nan() {
                f64::NAN
            } else {
                m.max(v)
            }
        }),
        None => f64::NAN,
    }
}

/// Checks a list of objective names given as `key` (`min` to [`MAX_OBJECTIVES`] names, known, no
/// duplicates); the error names the key, the value and what is allowed.
pub fn validate(key: &str, names: &[String], min: usize) -> Result<(), crate::JobError> {
    let value = format!("{names:?}");
    let invalid = |allowed: String| crate::JobError::Invalid {
        key: key.to_string(),
        value: value.clone(),
        allowed,
    };
    if names.len() < min || names.len() > MAX_OBJECTIVES {
        return Err(invalid(format!(
            "a list of {min} to {MAX_OBJECTIVES} objective names out of {}",
            names_text()
        )));
    }
    for (i, n) in names.iter().enumerate() {
        if source(n).is_none() {
            return Err(invalid(format!(
                "unknown objective {n:?}; allowed: {}",
                names_text()
            )));
        }
        if names[..i].contains(n) {
            return Err(invalid(format!(
                "{n:?} is named twice; each objective once"
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_and_validation() {
        let get = |c: &str| match c {
            "worst_max_stroke_left_m" => Some(0.01),
            "worst_max_stroke_right_m" => Some(0.02),
            "worst_max_defl_m" => Some(0.003),
            _ => None,
        };
        assert_eq!(value("worst_max_stroke_m", get), 0.02);
        assert_eq!(value("worst_max_defl_m", get), 0.003);
        assert!(value("worst_max_acc_m_s2", get).is_nan());
        assert!(value("worst_max_support_force_n", get).is_nan());
        assert_eq!(columns("worst_max_stroke_m").len(), 2);
        assert!(needs_crowd(CROWD_MAX_ACC) && !needs_crowd("worst_max_acc_m_s2"));
        assert_eq!(columns(CROWD_MAX_ACC), vec![CROWD_MAX_ACC]);
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert!(validate("k", &s(&["worst_max_defl_m", "worst_max_acc_m_s2"]), 2).is_ok());
        for bad in [
            s(&["worst_max_defl_m"]),
            s(&["speed", "worst_max_defl_m"]),
            s(&["worst_max_defl_m", "worst_max_defl_m"]),
            s(&["worst_max_defl_m"; 5]),
        ] {
            assert!(
                matches!(validate("k", &bad, 2), Err(crate::JobError::Invalid { key, .. }) if key == "k"),
                "{bad:?}"
            );
        }
    }
}
