//! The keys of the job file: lookup of dotted names, typed setters, range
//! checks and the resolved settings (job-file units, degrees for angles).

use crate::JobError;
use qzs_solver::crowd::{Crowd, CrowdDensity, TrafficClass};
use qzs_solver::{
    Bridge, HorizontalStiffness, LoadModel, Model, Pedestrian, SolverOptions, Speed, Support,
    SupportKind, Transfer, VerticalStiffness,
};
use toml::Value;

/// Keys of `[bridge]`.
pub(crate) const BRIDGE_KEYS: [&str; 6] = [
    "length_m",
    "mass_per_length_kg_per_m",
    "bending_stiffness_n_m2",
    "damping_ratio",
    "gravity_m_per_s2",
    "width_m",
];
/// Keys of `[crowd]` (docs/model.md §4b).
pub(crate) const CROWD_KEYS: [&str; 4] =
    ["traffic_class", "density_p_per_m2", "mass_kg", "duration_s"];
/// Allowed traffic classes, as written in the job.
pub(crate) const TRAFFIC_CLASSES: [&str; 5] = ["TC1", "TC2", "TC3", "TC4", "TC5"];
/// Keys of `[pedestrian]`.
pub(crate) const PEDESTRIAN_KEYS: [&str; 9] = [
    "mass_kg",
    "fp_hz",
    "harmonics",
    "phases_rad",
    "load_model",
    "step_length_m",
    "speed_m_per_s",
    "tail_s",
    "transfer_s",
];
/// Keys of `[support]`, `[support.left]` and `[support.right]`.
pub(crate) const SUPPORT_KEYS: [&str; 11] = [
    "kind",
    "k_v_n_per_m",
    "bar_length_m",
    "bars",
    "theta0_deg",
    "beta_s",
    "k_h_n_per_m",
    "lambda_n_s_per_m",
    "admissible_beta_s",
    "stroke_limit_m",
    "static_load_n",
];
/// Keys of `[solver]`.
pub(crate) const SOLVER_KEYS: [&str; 2] = ["modes", "rtol"];

/// Allowed support kinds, as written in the job.
pub(crate) const KINDS: [&str; 3] = ["rigid", "linear", "qzs"];
/// Allowed load models, as written in the job.
pub(crate) const LOAD_MODELS: [&str; 3] = ["force", "mass", "mass-convective"];

/// Which support a support key addresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum End {
    /// `support.*`: both ends.
    Both,
    /// `support.left.*`.
    Left,
    /// `support.right.*`.
    Right,
}

/// A key of one support.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SupportField {
    Kind,
    KV,
    BarLength,
    Bars,
    Theta0,
    BetaS,
    KH,
    Lambda,
    Admissible,
    StrokeLimit,
    StaticLoad,
}

impl SupportField {
    fn from_name(name: &str) -> Option<SupportField> {
        use SupportField::*;
        Some(match name {
            "kind" => Kind,
            "k_v_n_per_m" => KV,
            "bar_length_m" => BarLength,
            "bars" => Bars,
            "theta0_deg" => Theta0,
            "beta_s" => BetaS,
            "k_h_n_per_m" => KH,
            "lambda_n_s_per_m" => Lambda,
            "admissible_beta_s" => Admissible,
            "stroke_limit_m" => StrokeLimit,
            "static_load_n" => StaticLoad,
            _ => return None,
        })
    }
    fn name(self) -> &'static str {
        use SupportField::*;
        match self {
            Kind => "kind",
            KV => "k_v_n_per_m",
            BarLength => "bar_length_m",
            Bars => "bars",
            Theta0 => "theta0_deg",
            BetaS => "beta_s",
            KH => "k_h_n_per_m",
            Lambda => "lambda_n_s_per_m",
            Admissible => "admissible_beta_s",
            StrokeLimit => "stroke_limit_m",
            StaticLoad => "static_load_n",
        }
    }
}

/// A settable job key (everything but `[grid]` and `[optimize]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Field {
    BridgeLength,
    BridgeMass,
    BridgeStiffness,
    BridgeDamping,
    BridgeGravity,
    BridgeWidth,
    CrowdClass,
    CrowdPerM2,
    CrowdMass,
    CrowdDuration,
    PedMass,
    PedFp,
    PedHarmonics,
    PedPhases,
    PedLoadModel,
    PedStepLength,
    PedSpeed,
    PedTail,
    PedTransfer,
    Support(End, SupportField),
    SolverModes,
    SolverRtol,
}

/// The dotted key of every field but a support's, in the order of [`Field`].
const FIELD_KEYS: [(Field, &str); 21] = [
    (Field::BridgeLength, "bridge.length_m"),
    (Field::BridgeMass, "bridge.mass_per_length_kg_per_m"),
    (Field::BridgeStiffness, "bridge.bending_stiffness_n_m2"),
    (Field::BridgeDamping, "bridge.damping_ratio"),
    (Field::BridgeGravity, "bridge.gravity_m_per_s2"),
    (Field::BridgeWidth, "bridge.width_m"),
    (Field::CrowdClass, "crowd.traffic_class"),
    (Field::CrowdPerM2, "crowd.density_p_per_m2"),
    (Field::CrowdMass, "crowd.mass_kg"),
    (Field::CrowdDuration, "crowd.duration_s"),
    (Field::PedMass, "pedestrian.mass_kg"),
    (Field::PedFp, "pedestrian.fp_hz"),
    (Field::PedHarmonics, "pedestrian.harmonics"),
    (Field::PedPhases, "pedestrian.phases_rad"),
    (Field::PedLoadModel, "pedestrian.load_model"),
    (Field::PedStepLength, "pedestrian.step_length_m"),
    (Field::PedSpeed, "pedestrian.speed_m_per_s"),
    (Field::PedTail, "pedestrian.tail_s"),
    (Field::PedTransfer, "pedestrian.transfer_s"),
    (Field::SolverModes, "solver.modes"),
    (Field::SolverRtol, "solver.rtol"),
];

impl Field {
    /// The field of a dotted key (`bridge.length_m`, `support.left.bars`), if it is one.
    pub(crate) fn lookup(dotted: &str) -> Option<Field> {
        if let Some(rest) = dotted.strip_prefix("support.") {
            let (end, name) = if let Some(n) = rest.strip_prefix("left.") {
                (End::Left, n)
            } else if let Some(n) = rest.strip_prefix("right.") {
                (End::Right, n)
            } else {
                (End::Both, rest)
            };
            return Some(Field::Support(end, SupportField::from_name(name)?));
        }
        FIELD_KEYS
            .iter()
            .find(|(_, k)| *k == dotted)
            .map(|(f, _)| *f)
    }

    /// The dotted key of the field.
    pub(crate) fn dotted(self) -> String {
        if let Field::Support(end, f) = self {
            let prefix = match end {
                End::Both => "support.",
                End::Left => "support.left.",
                End::Right => "support.right.",
            };
            return format!("{prefix}{}", f.name());
        }
        let (_, key) = FIELD_KEYS
            .iter()
            .find(|(f, _)| *f == self)
            .expect("every field but a support's is in FIELD_KEYS");
        key.to_string()
    }

    /// Whether the key takes a single value (may be a grid axis).
    pub(crate) fn is_scalar(self) -> bool {
        !matches!(
            self,
            Field::PedPhases | Field::Support(_, SupportField::Admissible)
        )
    }

    /// The key this one is an alternative of, if any (same scope).
    pub(crate) fn alternative(self) -> Option<Field> {
        use Field::*;
        match self {
            PedStepLength => Some(PedSpeed),
            PedSpeed => Some(PedStepLength),
            CrowdClass => Some(CrowdPerM2),
            CrowdPerM2 => Some(CrowdClass),
            Support(e, SupportField::BetaS) => Some(Support(e, SupportField::KH)),
            Support(e, SupportField::KH) => Some(Support(e, SupportField::BetaS)),
            _ => None,
        }
    }

    /// Whether the key takes any number of a range (what an optimizer can vary): a
    /// scalar key that is neither an integer key nor a text-only key.
    pub(crate) fn is_continuous(self) -> bool {
        use Field::*;
        self.is_scalar()
            && !self.is_integer()
            && !matches!(
                self,
                PedLoadModel | CrowdClass | Support(_, SupportField::Kind)
            )
    }

    /// Whether the key is an integer key (written as an integer in the canonical text).
    pub(crate) fn is_integer(self) -> bool {
        matches!(
            self,
            Field::PedHarmonics | Field::SolverModes | Field::Support(_, SupportField::Bars)
        )
    }
}

/// Every known dotted key and section name (for suggestions).
pub(crate) fn known_names() -> Vec<String> {
    let mut v: Vec<String> = [
        "bridge",
        "pedestrian",
        "support",
        "support.left",
        "support.right",
        "solver",
        "crowd",
        "grid",
        "optimize",
        "reduce",
        "reduce.pareto",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(BRIDGE_KEYS.iter().map(|k| format!("bridge.{k}")));
    v.extend(PEDESTRIAN_KEYS.iter().map(|k| format!("pedestrian.{k}")));
    for prefix in ["support.", "support.left.", "support.right."] {
        v.extend(SUPPORT_KEYS.iter().map(|k| format!("{prefix}{k}")));
    }
    v.extend(SOLVER_KEYS.iter().map(|k| format!("solver.{k}")));
    v.extend(CROWD_KEYS.iter().map(|k| format!("crowd.{k}")));
    v
}

/// Levenshtein distance of two strings (by chars).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The known name nearest to `key`, if near enough to be a likely typo.
pub(crate) fn suggest(key: &str) -> Option<String> {
    let names = known_names();
    // A section where a key belongs (`--set support.left=…`, an unquoted grid key that
    // TOML read as a table): name one of its keys, not the section itself.
    if let Some(first) = names
        .iter()
        .find(|n| n.strip_prefix(key).is_some_and(|r| r.starts_with('.')))
    {
        return Some(format!("a key of [{key}], such as {first}"));
    }
    // A key given without its section (`--set length_m=50`): suggest the full key.
    if let Some(full) = names
        .iter()
        .find(|n| n.rsplit('.').next() == Some(key) && n.contains('.'))
    {
        return Some(full.clone());
    }
    let (best, d) = names
        .iter()
        .filter(|n| *n != key)
        .map(|n| (n, edit_distance(key, n)))
        .min_by_key(|(_, d)| *d)?;
    let limit = (key.chars().count() / 3).max(2);
    (d <= limit).then(|| best.clone())
}

/// What `support.bars` takes.
const BARS_ALLOWED: &str = "an integer ≥ 1 (number of bars)";
/// What `pedestrian.harmonics` takes.
const HARMONICS_ALLOWED: &str = "an integer from 0 to 4";

/// What `pedestrian.transfer_s` takes.
const TRANSFER_ALLOWED: &str =
    "\"step\" (one step, 1/fp_hz), or a finite number of seconds ≥ 0 (0: sudden arrival and departure)";

/// An unknown-key error with its suggestion, or the replacement of a key an older engine had.
pub(crate) fn unknown(key: &str) -> JobError {
    if key == "pedestrian.entry_ramp_s" || key == "entry_ramp_s" {
        return JobError::Replaced {
            key: key.to_string(),
            replacement: "pedestrian.transfer_s".to_string(),
            since: "0.6".to_string(),
            note: format!(
                "the walker's load now rises smoothly after entry and falls before exit over \
                 transfer_s, docs/model.md §4; it takes {TRANSFER_ALLOWED}"
            ),
        };
    }
    JobError::UnknownKey {
        key: key.to_string(),
        suggestion: suggest(key),
    }
}

/// Resolved settings of one support: the solver's [`Support`] as the job sets it, with the
/// bar angle in the job file's degrees (`model.theta0_rad` is set from it by
/// [`support_model`] only, so that messages and the canonical text keep the degrees given).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SupportSettings {
    pub model: Support,
    pub theta0_deg: f64,
}

impl Default for SupportSettings {
    fn default() -> Self {
        SupportSettings {
            model: Support::default(),
            theta0_deg: 42.5,
        }
    }
}

/// The default deck width `bridge.width_m`, m.
pub(crate) const DEFAULT_WIDTH_M: f64 = 2.5;

/// Resolved `[crowd]` settings (present when the job has the section or sets one of its keys).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CrowdSettings {
    pub density: CrowdDensity,
    pub mass_kg: f64,
    pub duration_s: f64,
}

impl Default for CrowdSettings {
    /// The solver's crowd defaults; the deck width is `bridge.width_m`'s. Spelled out in full,
    /// so that a new field of [`Crowd`] cannot be left out here unnoticed.
    fn default() -> Self {
        let Crowd {
            density,
            mass_kg,
            duration_s,
            width_m: _,
        } = Crowd::default();
        CrowdSettings {
            density,
            mass_kg,
            duration_s,
        }
    }
}

/// Every settable value of a job, resolved, in job-file units.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Settings {
    pub bridge: Bridge,
    /// Deck width B, m (only the crowd check uses it).
    pub width_m: f64,
    pub left: SupportSettings,
    pub right: SupportSettings,
    pub pedestrian: Pedestrian,
    pub solver: SolverOptions,
    /// `[crowd]`, if the job has it.
    pub crowd: Option<CrowdSettings>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            bridge: Bridge::default(),
            width_m: DEFAULT_WIDTH_M,
            left: SupportSettings::default(),
            right: SupportSettings::default(),
            pedestrian: Pedestrian::default(),
            solver: SolverOptions::default(),
            crowd: None,
        }
    }
}

fn wrong_type(key: &str, expected: &str, v: &Value) -> JobError {
    JobError::WrongType {
        key: key.to_string(),
        expected: expected.to_string(),
        found: v.to_string(),
    }
}

/// A finite number: NaN and the infinities are refused for every key, also for a key
/// that the support's kind ignores (it still goes into the job's canonical text).
fn number(key: &str, v: &Value) -> Result<f64, JobError> {
    let x = match v {
        Value::Float(f) => *f,
        Value::Integer(i) => *i as f64,
        _ => return Err(wrong_type(key, "a number", v)),
    };
    if x.is_finite() {
        Ok(x)
    } else {
        Err(JobError::OutOfRange {
            key: key.to_string(),
            value: v.to_string(),
            allowed: "a finite number".to_string(),
        })
    }
}

fn integer(key: &str, v: &Value) -> Result<i64, JobError> {
    match v {
        Value::Integer(i) => Ok(*i),
        Value::Float(f) if f.is_finite() && f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(*f as i64),
        _ => Err(wrong_type(key, "an integer", v)),
    }
}

/// A count that must lie in `range`; `allowed` says so in the error.
fn count_u32(
    key: &str,
    v: &Value,
    range: std::ops::RangeInclusive<u32>,
    allowed: &str,
) -> Result<u32, JobError> {
    let i = integer(key, v)?;
    u32::try_from(i)
        .ok()
        .filter(|n| range.contains(n))
        .ok_or_else(|| JobError::OutOfRange {
            key: key.to_string(),
            value: v.to_string(),
            allowed: allowed.to_string(),
        })
}

fn text<'a>(key: &str, v: &'a Value) -> Result<&'a str, JobError> {
    v.as_str().ok_or_else(|| wrong_type(key, "a string", v))
}

fn one_of(key: &str, v: &Value, allowed: &[&str]) -> Result<usize, JobError> {
    let s = text(key, v)?;
    allowed
        .iter()
        .position(|a| *a == s)
        .ok_or_else(|| JobError::OutOfRange {
            key: key.to_string(),
            value: v.to_string(),
            allowed: format!("one of {}", quoted_list(allowed)),
        })
}

fn quoted_list(items: &[&str]) -> String {
    items
        .iter()
        .map(|s| format!("\"{s}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn number_list(key: &str, v: &Value) -> Result<Vec<f64>, JobError> {
    let a = v
        .as_array()
        .ok_or_else(|| wrong_type(key, "an array of numbers", v))?;
    a.iter()
        .map(|x| number(key, x).map_err(|_| wrong_type(key, "an array of numbers", v)))
        .collect()
}

fn support_mut(s: &mut Settings, end: End) -> [Option<&mut SupportSettings>; 2] {
    match end {
        End::Both => [Some(&mut s.left), Some(&mut s.right)],
        End::Left => [Some(&mut s.left), None],
        End::Right => [None, Some(&mut s.right)],
    }
}

/// Sets one field from a TOML value, checking its type (ranges are checked later, see [`check_field`]).
pub(crate) fn set_field(
    s: &mut Settings,
    field: Field,
    key: &str,
    v: &Value,
) -> Result<(), JobError> {
    use Field::*;
    match field {
        BridgeLength => s.bridge.length_m = number(key, v)?,
        BridgeMass => s.bridge.mass_per_length_kg_per_m = number(key, v)?,
        BridgeStiffness => s.bridge.bending_stiffness_n_m2 = number(key, v)?,
        BridgeDamping => s.bridge.damping_ratio = number(key, v)?,
        BridgeGravity => s.bridge.gravity_m_per_s2 = number(key, v)?,
        BridgeWidth => s.width_m = number(key, v)?,
        CrowdClass => {
            let c = TrafficClass::ALL[one_of(key, v, &TRAFFIC_CLASSES)?];
            s.crowd.get_or_insert_with(Default::default).density = CrowdDensity::Class(c);
        }
        CrowdPerM2 => {
            let d = number(key, v)?;
            s.crowd.get_or_insert_with(Default::default).density = CrowdDensity::PerM2(d);
        }
        CrowdMass => s.crowd.get_or_insert_with(Default::default).mass_kg = number(key, v)?,
        CrowdDuration => s.crowd.get_or_insert_with(Default::default).duration_s = number(key, v)?,
        PedMass => s.pedestrian.mass_kg = number(key, v)?,
        PedFp => s.pedestrian.fp_hz = number(key, v)?,
        PedHarmonics => s.pedestrian.harmonics = count_u32(key, v, 0..=4, HARMONICS_ALLOWED)?,
        PedPhases => {
            let mut p = number_list(key, v)?;
            if p.len() > 4 {
                return Err(JobError::OutOfRange {
                    key: key.to_string(),
                    value: v.to_string(),
                    allowed: "at most 4 phases (one per harmonic), rad".to_string(),
                });
            }
            p.resize(4, 0.0);
            s.pedestrian.phases_rad = p;
        }
        PedLoadModel => {
            s.pedestrian.load_model = [LoadModel::Force, LoadModel::Mass, LoadModel::MassConvective]
                [one_of(key, v, &LOAD_MODELS)?]
        }
        PedStepLength => s.pedestrian.speed = Speed::StepLength(number(key, v)?),
        PedSpeed => s.pedestrian.speed = Speed::Constant(number(key, v)?),
        PedTail => s.pedestrian.tail_s = number(key, v)?,
        PedTransfer => {
            s.pedestrian.transfer = match v {
                Value::String(t) if t == "step" => Transfer::Step,
                Value::Float(_) | Value::Integer(_) => Transfer::Seconds(number(key, v)?),
                _ => return Err(wrong_type(key, TRANSFER_ALLOWED, v)),
            }
        }
        SolverModes => {
            let m = integer(key, v)?;
            s.solver.modes = usize::try_from(m).unwrap_or(0);
            if m < 1 {
                return Err(JobError::OutOfRange {
                    key: key.to_string(),
                    value: v.to_string(),
                    allowed: "an integer from 1 to 60".to_string(),
                });
            }
        }
        SolverRtol => s.solver.rtol = number(key, v)?,
        Support(end, f) => {
            // Parse once, then assign to the addressed end(s).
            enum P {
                Kind(SupportKind),
                KV(VerticalStiffness),
                Num(f64),
                Count(u32),
                Pair([f64; 2]),
            }
            let p = match f {
                SupportField::Kind => P::Kind(
                    [SupportKind::Rigid, SupportKind::Linear, SupportKind::Qzs]
                        [one_of(key, v, &KINDS)?],
                ),
                SupportField::KV => match v {
                    Value::String(t) if t == "analytic" => P::KV(VerticalStiffness::Analytic),
                    Value::Float(_) | Value::Integer(_) => {
                        P::KV(VerticalStiffness::Value(number(key, v)?))
                    }
                    _ => return Err(wrong_type(key, "a number (N/m) or \"analytic\"", v)),
                },
                // Its range (≥ 1) is checked by `validate`, only where the support uses it.
                SupportField::Bars => P::Count(count_u32(key, v, 0..=u32::MAX, BARS_ALLOWED)?),
                SupportField::Admissible => {
                    let l = number_list(key, v)?;
                    if l.len() != 2 {
                        return Err(JobError::OutOfRange {
                            key: key.to_string(),
                            value: v.to_string(),
                            allowed: "two numbers [low, high]".to_string(),
                        });
                    }
                    P::Pair([l[0], l[1]])
                }
                _ => P::Num(number(key, v)?),
            };
            for sup in support_mut(s, end).into_iter().flatten() {
                match (&p, f) {
                    (P::Kind(k), _) => sup.model.kind = *k,
                    (P::KV(k), _) => sup.model.k_v = *k,
                    (P::Count(n), _) => sup.model.bars = *n,
                    (P::Pair(a), _) => sup.model.admissible_beta_s = *a,
                    (P::Num(x), SupportField::BarLength) => sup.model.bar_length_m = *x,
                    (P::Num(x), SupportField::Theta0) => sup.theta0_deg = *x,
                    (P::Num(x), SupportField::BetaS) => {
                        sup.model.k_h = HorizontalStiffness::BetaS(*x)
                    }
                    (P::Num(x), SupportField::KH) => sup.model.k_h = HorizontalStiffness::Value(*x),
                    (P::Num(x), SupportField::Lambda) => sup.model.lambda_n_s_per_m = *x,
                    (P::Num(x), SupportField::StrokeLimit) => sup.model.stroke_limit_m = Some(*x),
                    (P::Num(x), SupportField::StaticLoad) => sup.model.static_load_n = Some(*x),
                    (P::Num(_), _) => unreachable!("numeric support field"),
                }
            }
        }
    }
    Ok(())
}

/// A range rule: a predicate and the text saying what is allowed.
fn rule(key: &str, x: f64, ok: bool, allowed: &str) -> Result<(), JobError> {
    if ok && x.is_finite() {
        Ok(())
    } else {
        Err(JobError::OutOfRange {
            key: key.to_string(),
            value: fmt_num(x),
            allowed: allowed.to_string(),
        })
    }
}

/// A number as a user would write it (`95`, `-5`, `0.5`, `nan`, `inf`).
pub(crate) fn fmt_num(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        format!("{x}")
    }
}

/// The name under which a support field is reported: `support.X` when both ends agree, else per end.
fn support_key(s: &Settings, end: End, f: SupportField, same: bool) -> String {
    let end = match end {
        End::Both if same => End::Both,
        End::Both => End::Left,
        e => e,
    };
    let _ = s;
    Field::Support(end, f).dotted()
}

fn check_support(sup: &SupportSettings, key: &str, f: SupportField) -> Result<(), JobError> {
    use SupportField::*;
    match f {
        Kind => Ok(()),
        Bars if sup.model.bars >= 1 => Ok(()),
        Bars => Err(JobError::OutOfRange {
            key: key.to_string(),
            value: sup.model.bars.to_string(),
            allowed: BARS_ALLOWED.to_string(),
        }),
        KV => match sup.model.k_v {
            VerticalStiffness::Analytic => Ok(()),
            VerticalStiffness::Value(x) => rule(
                key,
                x,
                x >= 0.0,
                "a finite number ≥ 0 (N/m), or \"analytic\"",
            ),
        },
        BarLength => rule(
            key,
            sup.model.bar_length_m,
            sup.model.bar_length_m > 0.0,
            "a finite number > 0 (m)",
        ),
        Theta0 => {
            let t = sup.theta0_deg;
            rule(key, t, t > 0.0 && t < 90.0, "0 < theta0_deg < 90 (degrees)")
        }
        BetaS | KH => match sup.model.k_h {
            HorizontalStiffness::BetaS(b) => {
                let key = key.replace("k_h_n_per_m", "beta_s");
                rule(&key, b, b >= 0.0, "a finite number ≥ 0 (dimensionless)")
            }
            HorizontalStiffness::Value(k) => {
                let key = key.replace("beta_s", "k_h_n_per_m");
                rule(&key, k, k >= 0.0, "a finite number ≥ 0 (N/m)")
            }
        },
        Lambda => rule(
            key,
            sup.model.lambda_n_s_per_m,
            sup.model.lambda_n_s_per_m >= 0.0,
            "a finite number ≥ 0 (N·s/m)",
        ),
        Admissible => {
            let [lo, hi] = sup.model.admissible_beta_s;
            let ok = lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo <= hi;
            if ok {
                Ok(())
            } else {
                Err(JobError::OutOfRange {
                    key: key.to_string(),
                    value: format!("[{}, {}]", fmt_num(lo), fmt_num(hi)),
                    allowed: "[low, high] with 0 ≤ low ≤ high, finite".to_string(),
                })
            }
        }
        StrokeLimit => match sup.model.stroke_limit_m {
            None => Ok(()),
            Some(x) => rule(key, x, x > 0.0, "a finite number > 0 (m)"),
        },
        StaticLoad => match sup.model.static_load_n {
            None => Ok(()),
            Some(x) => rule(key, x, x > 0.0, "a finite number > 0 (N)"),
        },
    }
}

/// Checks the range of one field; for `End::Both` both ends are checked.
pub(crate) fn check_field(s: &Settings, field: Field) -> Result<(), JobError> {
    use Field::*;
    let key = field.dotted();
    let k = key.as_str();
    let p = &s.pedestrian;
    match field {
        BridgeLength => rule(
            k,
            s.bridge.length_m,
            s.bridge.length_m > 0.0,
            "a finite number > 0 (m)",
        ),
        BridgeMass => rule(
            k,
            s.bridge.mass_per_length_kg_per_m,
            s.bridge.mass_per_length_kg_per_m > 0.0,
            "a finite number > 0 (kg/m)",
        ),
        BridgeStiffness => rule(
            k,
            s.bridge.bending_stiffness_n_m2,
            s.bridge.bending_stiffness_n_m2 > 0.0,
            "a finite number > 0 (N·m²)",
        ),
        BridgeDamping => rule(
            k,
            s.bridge.damping_ratio,
            (0.0..1.0).contains(&s.bridge.damping_ratio),
            "0 ≤ damping_ratio < 1 (dimensionless)",
        ),
        BridgeGravity => rule(
            k,
            s.bridge.gravity_m_per_s2,
            s.bridge.gravity_m_per_s2 > 0.0,
            "a finite number > 0 (m/s²)",
        ),
        BridgeWidth => rule(k, s.width_m, s.width_m > 0.0, "a finite number > 0 (m)"),
        CrowdClass | CrowdPerM2 => match s.crowd.as_ref().map(|c| c.density) {
            Some(qzs_solver::crowd::CrowdDensity::PerM2(d)) => rule(
                "crowd.density_p_per_m2",
                d,
                d > 0.0,
                "a finite number > 0 (pedestrians/m²), or traffic_class instead",
            ),
            _ => Ok(()),
        },
        CrowdMass => match &s.crowd {
            Some(c) => rule(k, c.mass_kg, c.mass_kg >= 0.0, "a finite number ≥ 0 (kg)"),
            None => Ok(()),
        },
        CrowdDuration => match &s.crowd {
            Some(c) => rule(
                k,
                c.duration_s,
                c.duration_s > 0.0,
                "a finite number > 0 (s)",
            ),
            None => Ok(()),
        },
        PedMass => rule(k, p.mass_kg, p.mass_kg >= 0.0, "a finite number ≥ 0 (kg)"),
        PedFp => rule(k, p.fp_hz, p.fp_hz > 0.0, "a finite number > 0 (Hz)"),
        PedHarmonics => {
            if p.harmonics <= 4 {
                Ok(())
            } else {
                Err(JobError::OutOfRange {
                    key,
                    value: p.harmonics.to_string(),
                    allowed: HARMONICS_ALLOWED.to_string(),
                })
            }
        }
        PedPhases => match p.phases_rad.iter().find(|x| !x.is_finite()) {
            None => Ok(()),
            Some(x) => rule(k, *x, false, "finite numbers (rad)"),
        },
        PedLoadModel => Ok(()),
        PedStepLength | PedSpeed => match p.speed {
            Speed::StepLength(l) => rule(
                "pedestrian.step_length_m",
                l,
                l > 0.0,
                "a finite number > 0 (m)",
            ),
            Speed::Constant(v) => rule(
                "pedestrian.speed_m_per_s",
                v,
                v > 0.0,
                "a finite number > 0 (m/s)",
            ),
        },
        PedTail => rule(k, p.tail_s, p.tail_s >= 0.0, "a finite number ≥ 0 (s)"),
        PedTransfer => match p.transfer {
            Transfer::Step => Ok(()),
            Transfer::Seconds(x) => rule(k, x, x >= 0.0, TRANSFER_ALLOWED),
        },
        SolverModes => {
            if (1..=60).contains(&s.solver.modes) {
                Ok(())
            } else {
                Err(JobError::OutOfRange {
                    key,
                    value: s.solver.modes.to_string(),
                    allowed: "an integer from 1 to 60".to_string(),
                })
            }
        }
        SolverRtol => rule(
            k,
            s.solver.rtol,
            s.solver.rtol > 0.0 && s.solver.rtol <= 0.01,
            "0 < rtol ≤ 0.01 (dimensionless)",
        ),
        Support(end, f) => {
            let same = s.left == s.right;
            match end {
                End::Both | End::Left => check_support(&s.left, &support_key(s, end, f, same), f)?,
                End::Right => {}
            }
            match end {
                End::Both if same => Ok(()),
                End::Both | End::Right => {
                    check_support(&s.right, &support_key(s, End::Right, f, same), f)
                }
                End::Left => Ok(()),
            }
        }
    }
}

/// The support fields that matter for a support of this kind.
fn relevant(sup: &SupportSettings) -> &'static [SupportField] {
    use SupportField::*;
    match (sup.model.kind, sup.model.k_v) {
        (SupportKind::Rigid, _) => &[],
        (SupportKind::Linear, VerticalStiffness::Analytic) => {
            &[KV, Lambda, StrokeLimit, StaticLoad, BarLength, Theta0]
        }
        (SupportKind::Linear, _) => &[KV, Lambda, StrokeLimit, StaticLoad],
        (SupportKind::Qzs, _) => &[
            KV,
            BarLength,
            Bars,
            Theta0,
            BetaS,
            Lambda,
            Admissible,
            StrokeLimit,
            StaticLoad,
        ],
    }
}

/// Checks every range that matters for the settings (ignored support keys are not checked).
pub(crate) fn validate(s: &Settings) -> Result<(), JobError> {
    // A key and its alternative (`crowd.traffic_class`, `pedestrian.step_length_m`) check
    // the same value, and `pedestrian.load_model` has no range.
    for (f, _) in FIELD_KEYS {
        check_field(s, f)?;
    }
    let same = s.left == s.right;
    for (end, sup) in [(End::Left, &s.left), (End::Right, &s.right)] {
        if same && end == End::Right {
            break;
        }
        let report = if same { End::Both } else { end };
        for f in relevant(sup) {
            check_support(sup, &Field::Support(report, *f).dotted(), *f)?;
        }
    }
    Ok(())
}

fn support_model(sup: &SupportSettings) -> Support {
    let d = Support::default();
    let full = Support {
        theta0_rad: sup.theta0_deg.to_radians(),
        ..sup.model.clone()
    };
    // Ignored keys take the defaults, so that the solver never sees them.
    match full.kind {
        SupportKind::Rigid => Support {
            kind: SupportKind::Rigid,
            ..d
        },
        SupportKind::Linear => match full.k_v {
            VerticalStiffness::Analytic => Support {
                bars: d.bars,
                k_h: d.k_h,
                admissible_beta_s: d.admissible_beta_s,
                ..full
            },
            VerticalStiffness::Value(_) => Support {
                bar_length_m: d.bar_length_m,
                bars: d.bars,
                theta0_rad: d.theta0_rad,
                k_h: d.k_h,
                admissible_beta_s: d.admissible_beta_s,
                ..full
            },
        },
        SupportKind::Qzs => full,
    }
}

impl Settings {
    /// The crowd of the check, if the settings have `[crowd]`.
    pub(crate) fn to_crowd(&self) -> Option<Crowd> {
        self.crowd.as_ref().map(|c| Crowd {
            density: c.density,
            mass_kg: c.mass_kg,
            duration_s: c.duration_s,
            width_m: self.width_m,
        })
    }

    /// The solver model of these settings (angles to radians, ignored keys at their defaults).
    pub(crate) fn to_model(&self) -> Model {
        Model {
            bridge: self.bridge.clone(),
            left: support_model(&self.left),
            right: support_model(&self.right),
            pedestrian: self.pedestrian.clone(),
            solver: self.solver.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("lenght_m", "length_m"), 2);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kind", "kind"), 0);
    }

    #[test]
    fn suggestions() {
        assert_eq!(
            suggest("bridge.lenght_m").as_deref(),
            Some("bridge.length_m")
        );
        assert_eq!(
            suggest("support.theta_deg").as_deref(),
            Some("support.theta0_deg")
        );
        assert_eq!(suggest("brige").as_deref(), Some("bridge"));
        assert_eq!(suggest("length_m").as_deref(), Some("bridge.length_m"));
        assert_eq!(suggest("completely.unrelated.thing"), None);
    }

    #[test]
    fn every_known_key_resolves_and_round_trips() {
        for name in known_names().iter().filter(|n| n.matches('.').count() >= 1) {
            if name == "support.left" || name == "support.right" || name == "reduce.pareto" {
                continue;
            }
            let f = Field::lookup(name).unwrap_or_else(|| panic!("{name}"));
            assert_eq!(&f.dotted(), name);
        }
    }
}
