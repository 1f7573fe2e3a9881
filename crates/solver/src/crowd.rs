//! The crowd check of docs/model.md §4b (HiVoSS 2008, Sétra 2006): a stream of
//! pedestrians as an equivalent stationary harmonic load, one natural mode of
//! the crowd-loaded deck at a time, integrated on the full nonlinear model of
//! §5 (supports, dashpots, no walker) and graded into comfort classes (§6).
//!
//! The crowd's mass is added to the deck and its weight to the supports before
//! the statics and the modes; the supports stay the ones built for the
//! self-weight (k_v, k_h and β_s of the unloaded deck), so a QZS support tuned
//! to the self-weight is off its design point, and the check says how
//! ([`CrowdStatus`]).
//!
//! The integration propagates the linear part (modes, dashpots) and the harmonic
//! load exactly over a step, with one matrix exponential per loaded mode of an
//! augmented system whose extra states are the load's cos/sin and, per nonlinear
//! support, the Taylor coefficients of a cubic in time for its remainder
//! f(u) − k_lin·u (the Hermite cubic through the remainder and its rate at the
//! step ends, from a predictor and two corrector passes). On linear and rigid
//! supports the scheme is exact at any step. The acceleration's peak at each
//! deck point is located between the step ends on the Hermite cubic of
//! w_tt and its rate.
//!
//! ## References
//! - HiVoSS, "Design of Footbridges: Guideline" (2008), §4.5 (traffic classes,
//!   n′, ψ, the harmonic load per mode with the sign of the mode shape).
//! - Sétra, "Footbridges: assessment of vibrational behaviour of footbridges
//!   under pedestrian loading" (2006), §2.
//! - C. Van Loan, "Computing integrals involving the matrix exponential", IEEE
//!   Trans. Automatic Control 23 (1978) 395–404 (the augmented exponential).

use crate::dynamics::System;
use crate::error::SolverError;
use crate::fast::GL8;
use crate::modal::ModalBasis;
use crate::model::{HorizontalStiffness, Model, Support, SupportKind, VerticalStiffness};
use crate::results::{Statics, SupportStatics};
use crate::support::support_statics;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The amplitude of one pedestrian's vertical load, P = 280 N (HiVoSS, Sétra).
pub const PEDESTRIAN_LOAD_N: f64 = 280.0;

/// Deck points at which the peak acceleration is sought: x = 0, L/20, …, L.
pub const DECK_POINTS: usize = 21;

/// Steps per period of the loaded mode (the load's period).
pub const STEPS_PER_PERIOD: usize = 16;

/// A HiVoSS traffic class (docs/model.md §4b).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TrafficClass {
    /// A group of 15 pedestrians: d = 15/S.
    Tc1,
    /// d = 0.2 pedestrians/m².
    Tc2,
    /// d = 0.5 pedestrians/m².
    Tc3,
    /// d = 1.0 pedestrians/m².
    Tc4,
    /// d = 1.5 pedestrians/m².
    Tc5,
}

impl TrafficClass {
    /// Every class, TC1 to TC5.
    pub const ALL: [TrafficClass; 5] = [
        TrafficClass::Tc1,
        TrafficClass::Tc2,
        TrafficClass::Tc3,
        TrafficClass::Tc4,
        TrafficClass::Tc5,
    ];

    /// The class's name in jobs and outputs (`"TC1"` … `"TC5"`).
    pub fn name(self) -> &'static str {
        match self {
            TrafficClass::Tc1 => "TC1",
            TrafficClass::Tc2 => "TC2",
            TrafficClass::Tc3 => "TC3",
            TrafficClass::Tc4 => "TC4",
            TrafficClass::Tc5 => "TC5",
        }
    }

    /// Parses a class name (`"TC1"` … `"TC5"`).
    pub fn from_name(s: &str) -> Option<TrafficClass> {
        TrafficClass::ALL.into_iter().find(|c| c.name() == s)
    }

    /// The density of the class on a deck of area `area_m2`, pedestrians/m².
    pub fn density_p_per_m2(self, area_m2: f64) -> f64 {
        match self {
            TrafficClass::Tc1 => 15.0 / area_m2,
            TrafficClass::Tc2 => 0.2,
            TrafficClass::Tc3 => 0.5,
            TrafficClass::Tc4 => 1.0,
            TrafficClass::Tc5 => 1.5,
        }
    }
}

/// How dense the crowd is: a traffic class or a density (alternatives).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CrowdDensity {
    /// A traffic class.
    Class(TrafficClass),
    /// A density, pedestrians/m².
    PerM2(f64),
}

/// The crowd of the check (job section `[crowd]` and `bridge.width_m`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crowd {
    /// Traffic class or density.
    pub density: CrowdDensity,
    /// Mass of one pedestrian of the crowd m_c, kg.
    pub mass_kg: f64,
    /// Duration of the load, s.
    pub duration_s: f64,
    /// Deck width B, m.
    pub width_m: f64,
}

impl Default for Crowd {
    fn default() -> Self {
        Crowd {
            density: CrowdDensity::Class(TrafficClass::Tc2),
            mass_kg: 70.0,
            duration_s: 200.0,
            width_m: 2.5,
        }
    }
}

impl Crowd {
    /// The traffic class, if the crowd is given by one.
    pub fn traffic_class(&self) -> Option<TrafficClass> {
        match self.density {
            CrowdDensity::Class(c) => Some(c),
            CrowdDensity::PerM2(_) => None,
        }
    }

    /// The density d on a deck of span `length_m`, pedestrians/m².
    pub fn density_p_per_m2(&self, length_m: f64) -> f64 {
        match self.density {
            CrowdDensity::Class(c) => c.density_p_per_m2(self.width_m * length_m),
            CrowdDensity::PerM2(d) => d,
        }
    }

    /// Checks the values; the error names the dotted job key.
    pub fn validate(&self) -> Result<(), SolverError> {
        let bad = |name: &str, value: f64, allowed: &str| SolverError::InvalidInput {
            name: name.to_string(),
            value,
            allowed: allowed.to_string(),
        };
        if let CrowdDensity::PerM2(d) = self.density {
            if !(d.is_finite() && d > 0.0) {
                return Err(bad(
                    "crowd.density_p_per_m2",
                    d,
                    "a finite number > 0 (pedestrians/m²)",
                ));
            }
        }
        if !(self.mass_kg.is_finite() && self.mass_kg >= 0.0) {
            return Err(bad(
                "crowd.mass_kg",
                self.mass_kg,
                "a finite number ≥ 0 (kg)",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(bad(
                "crowd.duration_s",
                self.duration_s,
                "a finite number > 0 (s)",
            ));
        }
        if !(self.width_m.is_finite() && self.width_m > 0.0) {
            return Err(bad(
                "bridge.width_m",
                self.width_m,
                "a finite number > 0 (m)",
            ));
        }
        Ok(())
    }
}

/// The reduction coefficient ψ(f) of docs/model.md §4b for a natural frequency `f_hz`.
pub fn psi(f_hz: f64) -> f64 {
    let lin = |f: f64, f0: f64, f1: f64, v0: f64, v1: f64| v0 + (v1 - v0) * (f - f0) / (f1 - f0);
    let f = f_hz;
    if !(f >= 1.25) || f > 4.6 {
        0.0
    } else if f < 1.7 {
        lin(f, 1.25, 1.7, 0.0, 1.0)
    } else if f <= 2.1 {
        1.0
    } else if f < 2.3 {
        lin(f, 2.1, 2.3, 1.0, 0.0)
    } else if f <= 2.5 {
        0.0
    } else if f < 3.4 {
        lin(f, 2.5, 3.4, 0.0, 0.25)
    } else if f <= 4.2 {
        0.25
    } else {
        lin(f, 4.2, 4.6, 0.25, 0.0)
    }
}

/// The equivalent number of pedestrians per m², n′ (docs/model.md §4b), for `n` pedestrians at
/// density `d` on a deck of area `area_m2` with damping ratio `xi`.
pub fn n_equivalent_per_m2(d: f64, n: f64, area_m2: f64, xi: f64) -> f64 {
    if d < 1.0 {
        10.8 * (xi * n).sqrt() / area_m2
    } else {
        1.85 * n.sqrt() / area_m2
    }
}

/// What the crowd's weight does to the supports, and whether the check ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrowdStatus {
    /// Integrated; the supports' linear stiffness is unchanged (rigid, linear, or a QZS
    /// support whose k_lin did not move).
    Ok,
    /// Integrated; a QZS support is stiffer under the crowd than under the self-weight.
    Stiffened,
    /// Integrated; a QZS support is softer under the crowd.
    Softened,
    /// A support is statically unstable under the crowd (k_lin ≤ 0); not integrated.
    Unstable,
    /// A support finds no equilibrium under the crowd inside its geometric range; not integrated.
    NoEquilibrium,
    /// The crowd's weight (statically) or the crowd's load (dynamically) moves a support
    /// beyond its stroke; the peak is up to the stop.
    StrokeExceeded,
    /// The integration produced a non-finite state.
    Diverged,
}

impl CrowdStatus {
    /// Every status, in the order of the docs.
    pub const ALL: [CrowdStatus; 7] = [
        CrowdStatus::Ok,
        CrowdStatus::Stiffened,
        CrowdStatus::Softened,
        CrowdStatus::Unstable,
        CrowdStatus::NoEquilibrium,
        CrowdStatus::StrokeExceeded,
        CrowdStatus::Diverged,
    ];

    /// The status of an output name ([`CrowdStatus::name`]), if it is one.
    pub fn from_name(name: &str) -> Option<CrowdStatus> {
        CrowdStatus::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The status's name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            CrowdStatus::Ok => "ok",
            CrowdStatus::Stiffened => "stiffened",
            CrowdStatus::Softened => "softened",
            CrowdStatus::Unstable => "unstable",
            CrowdStatus::NoEquilibrium => "no_equilibrium",
            CrowdStatus::StrokeExceeded => "stroke_exceeded",
            CrowdStatus::Diverged => "diverged",
        }
    }

    /// True when the peak acceleration of every loaded mode was computed to the end.
    pub fn integrated(self) -> bool {
        matches!(
            self,
            CrowdStatus::Ok | CrowdStatus::Stiffened | CrowdStatus::Softened
        )
    }
}

crate::results::display_by_name!(CrowdStatus);

/// The check's result for one mode of the loaded deck.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrowdMode {
    /// Mode number, counting from 1.
    pub mode: usize,
    /// Natural frequency of the loaded deck, Hz.
    pub f_hz: f64,
    /// Reduction coefficient ψ(f), dimensionless.
    pub psi: f64,
    /// Whether the mode is loaded (ψ > 0).
    pub loaded: bool,
    /// Peak |w_tt| over t and the deck points under this mode's load, m/s² (NaN unless loaded and integrated).
    pub max_acc_m_s2: f64,
    /// Deck position of that peak, m (NaN unless loaded and integrated).
    pub at_x_m: f64,
}

/// The crowd check of one design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrowdResult {
    /// The traffic class, if the crowd is given by one.
    pub traffic_class: Option<TrafficClass>,
    /// Density d, pedestrians/m².
    pub density_p_per_m2: f64,
    /// Number of pedestrians n = d·S.
    pub n_pedestrians: f64,
    /// Equivalent number of pedestrians n′, per m².
    pub n_equivalent_per_m2: f64,
    /// Mass per length of the loaded deck m′, kg/m.
    pub loaded_mass_per_length_kg_per_m: f64,
    /// Statics of the crowd-loaded deck (loaded S, z_s and k_lin; β_s and its admissibility
    /// of the unloaded design; natural frequencies of the loaded deck).
    pub statics: Statics,
    /// Static travel z_s of each support under the self-weight alone, m (left, right).
    pub unloaded_z_s_m: [f64; 2],
    /// What the crowd's weight does, and whether the check ran.
    pub status: CrowdStatus,
    /// Per mode of the loaded deck, in order.
    pub modes: Vec<CrowdMode>,
    /// The largest peak over the loaded modes, m/s² (NaN when none ran; 0 when no mode is loaded).
    pub max_acc_m_s2: f64,
    /// The governing mode, counting from 1 (`None` when no mode is loaded or none ran).
    pub mode: Option<usize>,
    /// Its frequency, Hz.
    pub f_hz: f64,
    /// Where its peak occurs, m.
    pub at_x_m: f64,
    /// Explanation when the status says the check did not run to the end.
    pub error: Option<String>,
}

impl CrowdResult {
    /// The comfort class of the peak (docs/model.md §6); `None` unless the check ran to the end.
    pub fn comfort_class(&self) -> Option<&'static str> {
        if self.status.integrated() {
            crate::acc::comfort_class(self.max_acc_m_s2)
        } else {
            None
        }
    }
}

/// The support built for the self-weight, carrying `static_load_n`: k_v and k_h resolved
/// under the unloaded load, the stroke limit handled by the caller.
fn built_support(s: &Support, unloaded: &SupportStatics, static_load_n: f64) -> Support {
    let mut b = s.clone();
    b.static_load_n = Some(static_load_n);
    b.stroke_limit_m = None;
    match s.kind {
        SupportKind::Rigid => {}
        SupportKind::Linear => b.k_v = VerticalStiffness::Value(unloaded.k_v_n_per_m),
        SupportKind::Qzs => {
            b.k_v = VerticalStiffness::Value(unloaded.k_v_n_per_m);
            b.k_h = HorizontalStiffness::Value(unloaded.k_h_n_per_m);
        }
    }
    b
}

/// Loaded statics of one support: the stroke limit (travel from the unloaded equilibrium)
/// applied, β_s and admissibility of the unloaded design kept. Also returns whether the
/// crowd's weight alone moves the support beyond its limit.
fn loaded_support(s: &Support, unloaded: &SupportStatics, weight_n: f64) -> (SupportStatics, bool) {
    let b = built_support(s, unloaded, unloaded.static_load_n + weight_n);
    let mut st = support_statics(&b, unloaded.static_load_n + weight_n);
    st.beta_s = unloaded.beta_s;
    st.admissible = unloaded.admissible;
    let mut exceeded = false;
    if let (Some(lim), true) = (s.stroke_limit_m, st.equilibrium_found) {
        let dz = st.z_s_m - unloaded.z_s_m;
        if dz.abs() >= lim {
            exceeded = true;
        }
        st.stroke_down_m = st.stroke_down_m.min(lim - dz);
        st.stroke_up_m = st.stroke_up_m.min(lim + dz);
    }
    (st, exceeded)
}

/// Runs the crowd check of docs/model.md §4b on a design.
///
/// Invalid model or crowd values are an error; a design that the crowd's weight leaves
/// without a stable equilibrium is a result with that status and no peaks.
pub fn crowd_check(model: &Model, crowd: &Crowd) -> Result<CrowdResult, SolverError> {
    crate::design::validate(model)?;
    crowd.validate()?;
    let b = &model.bridge;
    let l = b.length_m;
    let area = crowd.width_m * l;
    let d = crowd.density_p_per_m2(l);
    let n = d * area;
    let n_eq = n_equivalent_per_m2(d, n, area, b.damping_ratio);
    let s = b.static_support_load_n();
    let left0 = support_statics(&model.left, model.left.static_load_n.unwrap_or(s));
    let right0 = support_statics(&model.right, model.right.static_load_n.unwrap_or(s));
    let weight = d * area * crowd.mass_kg * b.gravity_m_per_s2 / 2.0;
    let (left, ex_l) = loaded_support(&model.left, &left0, weight);
    let (right, ex_r) = loaded_support(&model.right, &right0, weight);

    let mut loaded = model.clone();
    loaded.bridge.mass_per_length_kg_per_m += d * crowd.width_m * crowd.mass_kg;
    loaded.left = built_support(&model.left, &left0, left.static_load_n);
    loaded.right = built_support(&model.right, &right0, right.static_load_n);

    let mut status = if !left0.equilibrium_found
        || !right0.equilibrium_found
        || !left.equilibrium_found
        || !right.equilibrium_found
    {
        CrowdStatus::NoEquilibrium
    } else if !left0.stable || !right0.stable || !left.stable || !right.stable {
        CrowdStatus::Unstable
    } else if ex_l || ex_r {
        CrowdStatus::StrokeExceeded
    } else {
        let moved = |a: &SupportStatics, b0: &SupportStatics| {
            if a.kind != SupportKind::Qzs {
                return 0;
            }
            let tol = 1e-6 * (b0.k_v_n_per_m.abs() + b0.k_h_n_per_m.abs());
            if a.k_lin_n_per_m > b0.k_lin_n_per_m + tol {
                1
            } else if a.k_lin_n_per_m < b0.k_lin_n_per_m - tol {
                -1
            } else {
                0
            }
        };
        match (moved(&left, &left0), moved(&right, &right0)) {
            (1, _) | (_, 1) => CrowdStatus::Stiffened,
            (-1, _) | (_, -1) => CrowdStatus::Softened,
            _ => CrowdStatus::Ok,
        }
    };
    let mut statics = Statics {
        left,
        right,
        frequencies_hz: Vec::new(),
        status: crate::results::Status::Ok,
    };
    let mut result = CrowdResult {
        traffic_class: crowd.traffic_class(),
        density_p_per_m2: d,
        n_pedestrians: n,
        n_equivalent_per_m2: n_eq,
        loaded_mass_per_length_kg_per_m: loaded.bridge.mass_per_length_kg_per_m,
        statics: statics.clone(),
        unloaded_z_s_m: [left0.z_s_m, right0.z_s_m],
        status,
        modes: Vec::new(),
        max_acc_m_s2: f64::NAN,
        mode: None,
        f_hz: f64::NAN,
        at_x_m: f64::NAN,
        error: None,
    };
    if !status.integrated() {
        statics.status = match status {
            CrowdStatus::NoEquilibrium => crate::results::Status::NoEquilibrium,
            CrowdStatus::Unstable => crate::results::Status::Unstable,
            _ => crate::results::Status::StrokeExceeded,
        };
        result.statics = statics;
        // The design as built is checked first: a support already unstable (or without an
        // equilibrium) under the deck's own weight is said so, with its unloaded values.
        let unloaded_bad = match status {
            CrowdStatus::NoEquilibrium => !left0.equilibrium_found || !right0.equilibrium_found,
            CrowdStatus::Unstable => !left0.stable || !right0.stable,
            _ => false,
        };
        result.error = Some(if unloaded_bad {
            format!(
                "the supports are {status} already under the deck's own weight, before the crowd: \
                 z_s = {} / {} m, k_lin = {} / {} N/m",
                left0.z_s_m, right0.z_s_m, left0.k_lin_n_per_m, right0.k_lin_n_per_m
            )
        } else {
            format!(
                "under the crowd ({d} pedestrians/m²) the supports are {status}: z_s = {} / {} m, \
                 k_lin = {} / {} N/m",
                result.statics.left.z_s_m,
                result.statics.right.z_s_m,
                result.statics.left.k_lin_n_per_m,
                result.statics.right.k_lin_n_per_m
            )
        });
        return Ok(result);
    }
    let basis = ModalBasis::new(
        &loaded.bridge,
        statics.left.k_lin_n_per_m,
        statics.right.k_lin_n_per_m,
        loaded.solver.modes,
    )?;
    statics.frequencies_hz = basis.frequencies_hz();
    let sys = System::new(&loaded, &statics, basis);
    result.statics = statics;
    let amp = PEDESTRIAN_LOAD_N * n_eq * crowd.width_m;
    let mut best: Option<(f64, usize, f64, f64)> = None;
    for (j, &f) in result.statics.frequencies_hz.clone().iter().enumerate() {
        let ps = psi(f);
        let mut m = CrowdMode {
            mode: j + 1,
            f_hz: f,
            psi: ps,
            loaded: ps > 0.0,
            max_acc_m_s2: f64::NAN,
            at_x_m: f64::NAN,
        };
        if m.loaded && status.integrated() {
            let forces: Vec<f64> = sign_projection(&sys.basis, j, l)
                .into_iter()
                .map(|v| amp * ps * v)
                .collect();
            let out = integrate(&sys, &forces, 2.0 * PI * f, crowd.duration_s);
            m.max_acc_m_s2 = out.max_acc_m_s2;
            m.at_x_m = out.at_x_m;
            if out.status != CrowdStatus::Ok {
                status = out.status;
                result.error = out.error;
            }
            if best.is_none_or(|b| out.max_acc_m_s2 > b.0) {
                best = Some((out.max_acc_m_s2, j + 1, f, out.at_x_m));
            }
        }
        result.modes.push(m);
    }
    result.status = status;
    match best {
        Some((a, j, f, x)) => {
            result.max_acc_m_s2 = a;
            result.mode = Some(j);
            result.f_hz = f;
            result.at_x_m = x;
        }
        None => result.max_acc_m_s2 = 0.0,
    }
    Ok(result)
}

/// Cells of the deck on which the sign changes of φ_j are bracketed (and the most length
/// one Gauss–Legendre panel covers).
const SIGN_CELLS: usize = 64;

/// ∫₀ᴸ sign(φ_j(x))·φ_r(x) dx for every mode r, 1/sqrt(kg)·m: the deck split at the sign
/// changes of φ_j (bracketed on a grid, refined by Brent), each piece into panels of at
/// most L/64 with 8-point Gauss–Legendre.
pub(crate) fn sign_projection(basis: &ModalBasis, j: usize, length_m: f64) -> Vec<f64> {
    let n = basis.len();
    let mut phi = vec![0.0; n];
    let phi_j = |x: f64| {
        let mut v = vec![0.0; n];
        basis.shapes_at(x, &mut v);
        v[j]
    };
    let dx = length_m / SIGN_CELLS as f64;
    let mut cuts = vec![0.0];
    let mut prev = phi_j(0.0);
    for i in 1..=SIGN_CELLS {
        let x = dx * i as f64;
        let v = phi_j(x);
        if prev != 0.0 && v != 0.0 && (prev < 0.0) != (v < 0.0) {
            let root = crate::support::brent_root(phi_j, x - dx, x, 1e-13 * length_m.max(1.0));
            cuts.push(root);
        }
        prev = v;
        cuts.push(x);
    }
    cuts.sort_by(f64::total_cmp);
    let mut out = vec![0.0; n];
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a <= 0.0 {
            continue;
        }
        let sgn = phi_j(0.5 * (a + b)).signum();
        for &(t, wt) in &GL8 {
            basis.shapes_at(a + t * (b - a), &mut phi);
            for r in 0..n {
                out[r] += sgn * wt * (b - a) * phi[r];
            }
        }
    }
    out
}

/// What one loaded mode's integration gives.
#[derive(Debug, Clone)]
pub(crate) struct ModeOutcome {
    pub status: CrowdStatus,
    pub max_acc_m_s2: f64,
    pub at_x_m: f64,
    pub error: Option<String>,
}

/// One nonlinear end: its mode-shape values and where its remainder enters the step.
struct NlEnd<'a> {
    end: &'a crate::dynamics::End,
    /// Columns of exp(M·h) that map the remainder's 4 Taylor coefficients to the state, 2N×4 row-major.
    gain: Vec<f64>,
}

/// The running peak of |a| at the deck points, located on the Hermite cubic of a and ȧ.
struct Peak {
    /// φ_r at each deck point, point-major.
    phi: Vec<f64>,
    /// max over points of |φ_r|, per mode.
    phi_max: Vec<f64>,
    n: usize,
    best: f64,
    best_point: usize,
}

impl Peak {
    fn new(basis: &ModalBasis, length_m: f64) -> Peak {
        let n = basis.len();
        let mut phi = vec![0.0; n * DECK_POINTS];
        let mut phi_max = vec![0.0f64; n];
        for k in 0..DECK_POINTS {
            let x = length_m * k as f64 / (DECK_POINTS - 1) as f64;
            basis.shapes_at(x, &mut phi[k * n..(k + 1) * n]);
            for r in 0..n {
                phi_max[r] = phi_max[r].max(phi[k * n + r].abs());
            }
        }
        Peak {
            phi,
            phi_max,
            n,
            best: 0.0,
            best_point: DECK_POINTS / 2,
        }
    }

    fn bound(&self, v: &[f64]) -> f64 {
        (0..self.n).map(|r| self.phi_max[r] * v[r].abs()).sum()
    }

    /// Takes the step [0, h] with modal accelerations and jerks at both ends.
    fn step(&mut self, h: f64, a0: &[f64], j0: &[f64], a1: &[f64], j1: &[f64]) {
        // |cubic Hermite| ≤ max(|p0|, |p1|) + (4/27)·h·(|m0| + |m1|).
        let bound =
            self.bound(a0).max(self.bound(a1)) + 4.0 / 27.0 * h * (self.bound(j0) + self.bound(j1));
        if bound <= self.best {
            return;
        }
        let n = self.n;
        for k in 0..DECK_POINTS {
            let p = &self.phi[k * n..(k + 1) * n];
            let dot = |v: &[f64]| -> f64 { p.iter().zip(v).map(|(x, y)| x * y).sum() };
            let (p0, p1, m0, m1) = (dot(a0), dot(a1), dot(j0) * h, dot(j1) * h);
            let mut m = p0.abs().max(p1.abs());
            // p(θ) = p0·h00 + m0·h10 + p1·h01 + m1·h11; p'(θ) = 3c θ² + 2b θ + m0.
            let c3 = 2.0 * p0 + m0 - 2.0 * p1 + m1;
            let c2 = -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1;
            let eval = |t: f64| p0 + t * (m0 + t * (c2 + t * c3));
            let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, m0);
            let mut roots = [f64::NAN; 2];
            if qa.abs() > 1e-300 {
                let disc = qb * qb - 4.0 * qa * qc;
                if disc >= 0.0 {
                    let sq = disc.sqrt();
                    let qq = -0.5 * (qb + qb.signum() * sq);
                    roots = [qq / qa, if qq != 0.0 { qc / qq } else { f64::NAN }];
                }
            } else if qb.abs() > 1e-300 {
                roots[0] = -qc / qb;
            }
            for t in roots {
                if t > 0.0 && t < 1.0 {
                    m = m.max(eval(t).abs());
                }
            }
            if m > self.best {
                self.best = m;
                self.best_point = k;
            }
        }
    }
}

/// Integrates the model of §5 (no walker) under the modal load `forces`·cos(ω·t) from rest
/// for `duration_s`, tracking the peak |w_tt| at the deck points.
pub(crate) fn integrate(sys: &System, forces: &[f64], omega: f64, duration_s: f64) -> ModeOutcome {
    integrate_with(sys, forces, omega, duration_s, STEPS_PER_PERIOD)
}

/// [`integrate`] at `m` steps per load period.
pub(crate) fn integrate_with(
    sys: &System,
    forces: &[f64],
    omega: f64,
    duration_s: f64,
    m: usize,
) -> ModeOutcome {
    let n = sys.n;
    let n2 = 2 * n;
    let period = 2.0 * PI / omega;
    let steps = ((duration_s / period * m as f64).ceil() as usize).max(1);
    let h = duration_s / steps as f64;
    let nl: Vec<&crate::dynamics::End> = sys
        .ends
        .iter()
        .filter(|e| e.active && !e.is_linear())
        .collect();
    let size = n2 + 2 + 4 * nl.len();
    let mut a = sys.state_matrix(size);
    for r in 0..n {
        a[(n + r, n2)] = forces[r];
    }
    a[(n2, n2 + 1)] = -omega;
    a[(n2 + 1, n2)] = omega;
    for (i, e) in nl.iter().enumerate() {
        let c = n2 + 2 + 4 * i;
        for r in 0..n {
            a[(n + r, c)] = -e.phi[r];
        }
        for k in 0..3 {
            a[(c + k, c + k + 1)] = 1.0;
        }
    }
    let e = (a * h).exp();
    let exx: Vec<f64> = (0..n2)
        .flat_map(|r| (0..n2).map(move |c| (r, c)))
        .map(|(r, c)| e[(r, c)])
        .collect();
    let exz: Vec<f64> = (0..n2).flat_map(|r| [e[(r, n2)], e[(r, n2 + 1)]]).collect();
    let nle: Vec<NlEnd> = nl
        .iter()
        .enumerate()
        .map(|(i, end)| {
            let c = n2 + 2 + 4 * i;
            NlEnd {
                end,
                gain: (0..n2)
                    .flat_map(|r| (0..4).map(move |k| (r, k)))
                    .map(|(r, k)| e[(r, c + k)])
                    .collect(),
            }
        })
        .collect();
    let mut peak = Peak::new(&sys.basis, sys.length_m);
    let mut x = vec![0.0; n2];
    let mut x1 = vec![0.0; n2];
    let mut base = vec![0.0; n2];
    let mut acc0 = vec![0.0; n];
    let mut jerk0 = vec![0.0; n];
    let mut acc1 = vec![0.0; n];
    let mut jerk1 = vec![0.0; n];
    // Remainder and its rate at the step start, per nonlinear end; the last step's cubic.
    let mut r0: Vec<(f64, f64)> = nle.iter().map(|e| (e.end.remainder(0.0), 0.0)).collect();
    let mut last: Vec<Option<[f64; 4]>> = vec![None; nle.len()];
    let mut r1 = r0.clone();
    let rates = |e: &crate::dynamics::End, x: &[f64]| -> (f64, f64, f64, f64) {
        let u = System::dot(&e.phi, &x[..n]);
        let du = System::dot(&e.phi, &x[n..]);
        let r = e.remainder(u);
        let dr = (e.law.stiffness_n_per_m(u) - e.k_lin) * du;
        (u, du, r, dr)
    };
    let derivs = |x: &[f64], t: f64, rr: &[(f64, f64)], acc: &mut [f64], jerk: &mut [f64]| {
        let (c, s) = ((omega * t).cos(), (omega * t).sin());
        for r in 0..n {
            let mut d = 0.0;
            for q in 0..n {
                d += sys.damp[r * n + q] * x[n + q];
            }
            acc[r] = -sys.omega2[r] * x[r] - d + forces[r] * c;
        }
        for (e, &(rv, _)) in nle.iter().zip(rr) {
            for r in 0..n {
                acc[r] -= e.end.phi[r] * rv;
            }
        }
        for r in 0..n {
            let mut d = 0.0;
            for q in 0..n {
                d += sys.damp[r * n + q] * acc[q];
            }
            jerk[r] = -sys.omega2[r] * x[n + r] - d - forces[r] * omega * s;
        }
        for (e, &(_, dr)) in nle.iter().zip(rr) {
            for r in 0..n {
                jerk[r] -= e.end.phi[r] * dr;
            }
        }
    };
    derivs(&x, 0.0, &r0, &mut acc0, &mut jerk0);
    let fail = |status: CrowdStatus, peak: &Peak, msg: String| ModeOutcome {
        status,
        max_acc_m_s2: peak.best,
        at_x_m: sys.length_m * peak.best_point as f64 / (DECK_POINTS - 1) as f64,
        error: Some(msg),
    };
    let hermite = |p: (f64, f64), q: (f64, f64)| -> [f64; 4] {
        let (y0, d0, y1, d1) = (p.0, p.1, q.0, q.1);
        let a2 = (3.0 * (y1 - y0) / h - 2.0 * d0 - d1) / h;
        let a3 = (d0 + d1 - 2.0 * (y1 - y0) / h) / (h * h);
        [y0, d0, 2.0 * a2, 6.0 * a3]
    };
    for step in 0..steps {
        let t0 = step as f64 * h;
        let (c, s) = ((omega * t0).cos(), (omega * t0).sin());
        for r in 0..n2 {
            let row = &exx[r * n2..(r + 1) * n2];
            base[r] = System::dot(row, &x) + exz[2 * r] * c + exz[2 * r + 1] * s;
        }
        x1.copy_from_slice(&base);
        if !nle.is_empty() {
            // Predictor: the last step's cubic carried on to this step's end.
            for (i, p) in last.iter().enumerate() {
                r1[i] = match p {
                    Some(p) => {
                        let t = 2.0 * h;
                        (
                            p[0] + t * (p[1] + t * (p[2] / 2.0 + t * p[3] / 6.0)),
                            p[1] + t * (p[2] + t * p[3] / 2.0),
                        )
                    }
                    None => (r0[i].0 + h * r0[i].1, r0[i].1),
                };
            }
            // A travel outside the bars' range has no force (NaN): an iterate that gets
            // there stops the run as a stroke exceedance, not as a divergence.
            let mut outside = None;
            for _pass in 0..3 {
                x1.copy_from_slice(&base);
                for (i, e) in nle.iter().enumerate() {
                    let cf = hermite(r0[i], r1[i]);
                    for r in 0..n2 {
                        let g = &e.gain[4 * r..4 * r + 4];
                        x1[r] += g[0] * cf[0] + g[1] * cf[1] + g[2] * cf[2] + g[3] * cf[3];
                    }
                }
                for (i, e) in nle.iter().enumerate() {
                    let (u, _, r, dr) = rates(e.end, &x1);
                    if e.end.exceeded(u) {
                        outside.get_or_insert(u);
                    }
                    r1[i] = (r, dr);
                }
            }
            for (i, e) in nle.iter().enumerate() {
                last[i] = Some(hermite(r0[i], r1[i]));
                let u = System::dot(&e.end.phi, &x1[..n]);
                // Past the stroke now, or non-finite after an iterate that left it.
                let left = if e.end.exceeded(u) {
                    Some(u)
                } else if u.is_finite() {
                    None
                } else {
                    outside
                };
                if let Some(u) = left {
                    return fail(
                        CrowdStatus::StrokeExceeded,
                        &peak,
                        format!("a support's travel {u} m left its stroke at t = {t0} s"),
                    );
                }
            }
        }
        for end in sys.ends.iter().filter(|e| e.active && e.is_linear()) {
            let u = System::dot(&end.phi, &x1[..n]);
            if end.exceeded(u) {
                return fail(
                    CrowdStatus::StrokeExceeded,
                    &peak,
                    format!("a support's travel {u} m left its stroke at t = {t0} s"),
                );
            }
        }
        derivs(&x1, t0 + h, &r1, &mut acc1, &mut jerk1);
        if !x1.iter().all(|v| v.is_finite()) {
            return fail(
                CrowdStatus::Diverged,
                &peak,
                format!("non-finite state at t = {} s", t0 + h),
            );
        }
        peak.step(h, &acc0, &jerk0, &acc1, &jerk1);
        std::mem::swap(&mut x, &mut x1);
        std::mem::swap(&mut acc0, &mut acc1);
        std::mem::swap(&mut jerk0, &mut jerk1);
        r0.clone_from(&r1);
    }
    ModeOutcome {
        status: CrowdStatus::Ok,
        max_acc_m_s2: peak.best,
        at_x_m: sys.length_m * peak.best_point as f64 / (DECK_POINTS - 1) as f64,
        error: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{default_qzs, linear, qzs_beta, rigid};
    use approx::assert_relative_eq;

    fn class(c: TrafficClass) -> Crowd {
        Crowd {
            density: CrowdDensity::Class(c),
            ..Crowd::default()
        }
    }

    #[test]
    fn status_names_round_trip() {
        for c in CrowdStatus::ALL {
            assert_eq!(CrowdStatus::from_name(c.name()), Some(c));
        }
        assert_eq!(CrowdStatus::from_name("tolerance_not_met"), None);
    }

    #[test]
    fn psi_follows_the_guideline() {
        for (f, p) in [
            (1.0, 0.0),
            (1.25, 0.0),
            (1.475, 0.5),
            (1.7, 1.0),
            (2.0, 1.0),
            (2.2, 0.5),
            (2.4, 0.0),
            (2.95, 0.125),
            (3.8, 0.25),
            (4.4, 0.125),
            (4.6, 0.0),
            (5.0, 0.0),
        ] {
            assert_relative_eq!(psi(f), p, epsilon = 1e-12);
        }
    }

    /// docs/model.md §4b's check values, computed by hand from the section's formulas (not
    /// from the code's own intermediate values): on rigid supports mode 1 is a sine of
    /// f1 = (π/L)²·sqrt(EI/m′)/2π, and the steady-state peak at mid-span is
    /// (2/(m′L))·(P·n′·B·ψ·2L/π)/(2ξ), reached over the check's duration T from rest as
    /// 1 − e^(−ξωT) (ξωT = 8.2 to 9.9: a few 1e-4 short of steady state).
    #[test]
    fn rigid_supports_match_the_closed_form_within_a_tenth_of_a_percent() {
        let m = rigid();
        let (xi, duration) = (m.bridge.damping_ratio, Crowd::default().duration_s);
        // (class, n′ 1/m², m′ kg/m, f1 Hz, ψ, closed-form peak m/s²)
        for (c, n_eq, mass, f1, psi1, peak) in [
            (TrafficClass::Tc1, 0.021164, 521.0, 1.9658, 1.0, 4.526),
            (TrafficClass::Tc2, 0.027322, 535.0, 1.9399, 1.0, 5.690),
            (TrafficClass::Tc3, 0.043200, 587.5, 1.8512, 1.0, 8.192),
            (TrafficClass::Tc4, 0.165469, 675.0, 1.7271, 1.0, 27.311),
            (TrafficClass::Tc5, 0.202657, 762.5, 1.6250, 0.8333, 24.673),
        ] {
            let r = crowd_check(&m, &class(c)).unwrap();
            eprintln!(
                "{}: d {} n′ {} m′ {} f1 {:.4} Hz ψ {:.4} peak {:.4} m/s² at {} m",
                c.name(),
                r.density_p_per_m2,
                r.n_equivalent_per_m2,
                r.loaded_mass_per_length_kg_per_m,
                r.statics.frequencies_hz[0],
                r.modes[0].psi,
                r.max_acc_m_s2,
                r.at_x_m
            );
            assert_eq!(r.status, CrowdStatus::Ok);
            assert_eq!(r.mode, Some(1), "{c:?}");
            assert_relative_eq!(r.n_equivalent_per_m2, n_eq, max_relative = 2e-5);
            assert_relative_eq!(
                r.loaded_mass_per_length_kg_per_m,
                mass,
                max_relative = 1e-12
            );
            assert_relative_eq!(r.statics.frequencies_hz[0], f1, max_relative = 5e-5);
            assert_relative_eq!(r.modes[0].psi, psi1, max_relative = 1e-4);
            let build_up = 1.0 - (-xi * 2.0 * std::f64::consts::PI * f1 * duration).exp();
            assert_relative_eq!(r.max_acc_m_s2, peak * build_up, max_relative = 1e-3);
            assert_relative_eq!(r.at_x_m, 25.0);
        }
    }

    /// On linear 490.5 kN/m supports the loaded deck's mode 2 (antisymmetric, 1.65 Hz) is
    /// the only mode in the walking band: it governs, and its peak is at an end, not at
    /// mid-span (where it has a node).
    #[test]
    fn the_governing_mode_of_linear_supports_is_found_on_the_deck() {
        let m = linear(490.5e3, 0.0);
        let r = crowd_check(&m, &Crowd::default()).unwrap();
        assert_eq!(r.status, CrowdStatus::Ok);
        assert_eq!(r.mode, Some(2), "{:?}", r.modes);
        assert!(r.modes[1].loaded && !r.modes[0].loaded);
        // Independent values (the exact frequency equation of a beam on end springs, its
        // mode normalised to unit modal mass, the steady state of that one mode): f2 =
        // 1.6456 Hz, ψ = 0.8791, peak 5.772 m/s² at an end.
        assert_relative_eq!(r.f_hz, 1.6456, max_relative = 2e-4);
        assert_relative_eq!(r.modes[1].psi, 0.8791, max_relative = 5e-4);
        assert_relative_eq!(r.max_acc_m_s2, 5.772, max_relative = 2e-3);
        assert!(
            (r.at_x_m - 25.0).abs() > 5.0,
            "antisymmetric mode peaks at {} m",
            r.at_x_m
        );
    }

    /// docs/model.md §4b's reference figures: TC2 moves the default design's z_s from 0.338 to
    /// 0.495 m and k_lin from 0 to about 173 kN/m. Pinned to the values of the force law
    /// solved independently (plain Python, bisection on §2's law): z_s 0.33779 → 0.49516 m,
    /// k_lin 172.55 kN/m.
    #[test]
    fn the_default_design_under_tc2_stiffens_as_the_model_says() {
        let r = crowd_check(&default_qzs(), &Crowd::default()).unwrap();
        eprintln!(
            "TC2: z_s {} -> {} k_lin {}",
            r.unloaded_z_s_m[0], r.statics.left.z_s_m, r.statics.left.k_lin_n_per_m
        );
        assert_relative_eq!(r.unloaded_z_s_m[0], 0.33779, max_relative = 3e-5);
        assert_relative_eq!(r.statics.left.z_s_m, 0.49516, max_relative = 3e-5);
        assert_relative_eq!(r.statics.left.k_lin_n_per_m, 172.55e3, max_relative = 1e-4);
        assert_eq!(r.status, CrowdStatus::Stiffened);
        assert!(r.max_acc_m_s2.is_finite());
        assert_eq!(r.statics.left.beta_s, 1.0);
    }

    /// A support softened by the crowd: k_v = 380 kN/m (below k_v*) with β_s = 1.1. Its
    /// force law, evaluated independently (plain Python on §2's law), has a local maximum
    /// of 129 049 N at z = 0.285 m, below the loaded static load of 131 209 N: loaded
    /// quasi-statically the support snaps through the falling branch to an equilibrium
    /// further down, where it is softer. The check says softened, and the loaded statics
    /// flag the negative stiffness inside the stroke.
    #[test]
    fn a_support_the_crowd_pushes_through_its_falling_branch_is_softened() {
        let mut m = default_qzs();
        for s in [&mut m.left, &mut m.right] {
            s.k_v = VerticalStiffness::Value(380e3);
            s.k_h = HorizontalStiffness::BetaS(1.1);
        }
        let r = crowd_check(&m, &Crowd::default()).unwrap();
        let (before, after) = (r.unloaded_z_s_m[0], r.statics.left.z_s_m);
        assert_eq!(r.status, CrowdStatus::Softened, "{:?}", r.error);
        assert!(before < 0.285 && after > 0.285, "z_s {before} -> {after}");
        assert!(r.statics.left.k_lin_n_per_m > 0.0);
        assert!(r.statics.left.negative_stiffness_in_stroke);
        assert!(r.max_acc_m_s2.is_finite() && r.max_acc_m_s2 > 0.0);
    }

    /// The default design under TC3 says what its supports do, never panics.
    #[test]
    fn the_default_design_under_tc3_is_honest() {
        let r = crowd_check(&default_qzs(), &class(TrafficClass::Tc3)).unwrap();
        eprintln!(
            "TC3: {} z_s {} k_lin {} peak {} error {:?}",
            r.status, r.statics.left.z_s_m, r.statics.left.k_lin_n_per_m, r.max_acc_m_s2, r.error
        );
        // The force law solved independently (as for TC2): the supports still carry the
        // crowd, stiffer, at z_s 0.5468 m with k_lin 340.1 kN/m.
        assert_eq!(r.status, CrowdStatus::Stiffened);
        assert_relative_eq!(r.statics.left.z_s_m, 0.5468, max_relative = 1e-4);
        assert_relative_eq!(r.statics.left.k_lin_n_per_m, 340.1e3, max_relative = 3e-4);
        // A stroke limit of 0.1 m from the unloaded equilibrium: the crowd's weight alone
        // (0.157 m of travel at TC2) exceeds it.
        let mut m = default_qzs();
        m.left.stroke_limit_m = Some(0.1);
        m.right.stroke_limit_m = Some(0.1);
        let r = crowd_check(&m, &Crowd::default()).unwrap();
        assert_eq!(r.status, CrowdStatus::StrokeExceeded);
        assert_eq!(r.comfort_class(), None);
    }

    #[test]
    fn bad_crowds_name_their_key() {
        let m = rigid();
        for (c, key) in [
            (
                Crowd {
                    density: CrowdDensity::PerM2(-0.1),
                    ..Crowd::default()
                },
                "crowd.density_p_per_m2",
            ),
            (
                Crowd {
                    width_m: 0.0,
                    ..Crowd::default()
                },
                "bridge.width_m",
            ),
            (
                Crowd {
                    duration_s: 0.0,
                    ..Crowd::default()
                },
                "crowd.duration_s",
            ),
        ] {
            match crowd_check(&m, &c) {
                Err(SolverError::InvalidInput { name, .. }) => assert_eq!(name, key),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    /// An independent check of the step scheme on nonlinear supports: classical RK4 on the
    /// equations of §5 at 400 steps per load period, peaks taken from its samples.
    fn rk4_peak(sys: &System, forces: &[f64], omega: f64, duration_s: f64) -> f64 {
        let n = sys.n;
        let per = 2.0 * PI / omega;
        let steps = (duration_s / per * 400.0).ceil() as usize;
        let h = duration_s / steps as f64;
        let peak = Peak::new(&sys.basis, sys.length_m);
        let f = |t: f64, y: &[f64], out: &mut [f64]| {
            let (q, dq) = y.split_at(n);
            let c = (omega * t).cos();
            for r in 0..n {
                out[r] = dq[r];
                let mut d = 0.0;
                for s in 0..n {
                    d += sys.damp[r * n + s] * dq[s];
                }
                out[n + r] = -sys.omega2[r] * q[r] - d + forces[r] * c;
            }
            for e in sys.ends.iter().filter(|e| e.active && !e.is_linear()) {
                let rem = e.remainder(System::dot(&e.phi, q));
                for r in 0..n {
                    out[n + r] -= e.phi[r] * rem;
                }
            }
        };
        let mut y = vec![0.0; 2 * n];
        let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
            vec![0.0; 2 * n],
            vec![0.0; 2 * n],
            vec![0.0; 2 * n],
            vec![0.0; 2 * n],
            vec![0.0; 2 * n],
        );
        let mut best = 0.0f64;
        for i in 0..steps {
            let t = i as f64 * h;
            f(t, &y, &mut k1);
            for r in 0..2 * n {
                tmp[r] = y[r] + 0.5 * h * k1[r];
            }
            f(t + 0.5 * h, &tmp, &mut k2);
            for r in 0..2 * n {
                tmp[r] = y[r] + 0.5 * h * k2[r];
            }
            f(t + 0.5 * h, &tmp, &mut k3);
            for r in 0..2 * n {
                tmp[r] = y[r] + h * k3[r];
            }
            f(t + h, &tmp, &mut k4);
            for r in 0..2 * n {
                y[r] += h / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r]);
            }
            f(t + h, &y, &mut k1);
            for k in 0..DECK_POINTS {
                let p = &peak.phi[k * n..(k + 1) * n];
                best = best.max(System::dot(p, &k1[n..]).abs());
            }
        }
        best
    }

    /// The loaded system of `crowd_check(model, crowd)`'s governing mode, rebuilt as
    /// `crowd_check` builds it, with that mode's modal forces and ω.
    fn governing_mode(model: &Model, crowd: &Crowd) -> (CrowdResult, usize, System, Vec<f64>, f64) {
        let r = crowd_check(model, crowd).unwrap();
        assert!(r.status.integrated(), "{:?}", r.status);
        let j = r.mode.unwrap() - 1;
        let b = &model.bridge;
        let mut loaded = model.clone();
        loaded.bridge.mass_per_length_kg_per_m = r.loaded_mass_per_length_kg_per_m;
        let s = b.static_support_load_n();
        let l0 = support_statics(&model.left, s);
        loaded.left = built_support(&model.left, &l0, r.statics.left.static_load_n);
        loaded.right = built_support(&model.right, &l0, r.statics.right.static_load_n);
        let basis = ModalBasis::new(
            &loaded.bridge,
            r.statics.left.k_lin_n_per_m,
            r.statics.right.k_lin_n_per_m,
            4,
        )
        .unwrap();
        let sys = System::new(&loaded, &r.statics, basis);
        let amp = PEDESTRIAN_LOAD_N * r.n_equivalent_per_m2 * crowd.width_m * r.modes[j].psi;
        let forces: Vec<f64> = sign_projection(&sys.basis, j, b.length_m)
            .into_iter()
            .map(|v| v * amp)
            .collect();
        let omega = 2.0 * PI * r.modes[j].f_hz;
        (r, j, sys, forces, omega)
    }

    /// A crowd that drives a QZS end past its bars' range (where the spring has no force)
    /// stops the check as a stroke exceedance, as a configured limit does, not as a
    /// divergence.
    #[test]
    fn leaving_the_bars_range_is_a_stroke_exceedance() {
        let (_, _, sys, forces, omega) = governing_mode(&default_qzs(), &Crowd::default());
        assert!(!sys.ends[0].is_linear());
        // 1e5 × TC2 on the default design: the travel leaves the bars' range within a step
        // (engine 0.6.0 called that `diverged`, a non-finite state one step later).
        let strong: Vec<f64> = forces.iter().map(|f| f * 1e5).collect();
        let out = integrate(&sys, &strong, omega, 40.0);
        assert_eq!(out.status, CrowdStatus::StrokeExceeded, "{:?}", out.error);
        assert!(out
            .error
            .as_deref()
            .is_some_and(|e| e.contains("left its stroke")));
        assert!(!out.error.unwrap().contains("NaN"), "the travel is named");
    }

    /// The step scheme against RK4 on strongly nonlinear QZS supports (β_s = 0.85, θ0 = 30°,
    /// dashpots) under TC3, and against itself at four times the steps.
    #[test]
    fn the_step_scheme_matches_rk4_on_nonlinear_supports() {
        for (model, crowd) in [
            (qzs_beta(0.85, 30.0, 19811.0), class(TrafficClass::Tc3)),
            (default_qzs(), Crowd::default()),
        ] {
            let crowd = Crowd {
                duration_s: 40.0,
                ..crowd
            };
            let (r, j, sys, forces, omega) = governing_mode(&model, &crowd);
            let d = r.density_p_per_m2;
            assert!(!sys.ends[0].is_linear());
            let fine = integrate_with(&sys, &forces, omega, 40.0, 64).max_acc_m_s2;
            let ours = integrate(&sys, &forces, omega, 40.0).max_acc_m_s2;
            let rk = rk4_peak(&sys, &forces, omega, 40.0);
            eprintln!(
                "d {d}: mode {} ours {ours} fine {fine} rk4 {rk}: {:.2e} {:.2e}",
                j + 1,
                (ours - rk).abs() / rk,
                (ours - fine).abs() / fine
            );
            assert_relative_eq!(ours, r.modes[j].max_acc_m_s2, max_relative = 1e-12);
            assert_relative_eq!(ours, rk, max_relative = 1e-4);
            assert_relative_eq!(ours, fine, max_relative = 1e-4);
        }
    }

    /// The sign projection of a sine on rigid supports: ∫ φ_1 = sqrt(2/(mL))·2L/π, and the
    /// antisymmetric mode 2 projects nothing on mode 1's sign.
    #[test]
    fn the_sign_projection_is_exact_on_sines() {
        let m = rigid();
        let b = ModalBasis::new(&m.bridge, f64::INFINITY, f64::INFINITY, 4).unwrap();
        let l = m.bridge.length_m;
        let norm = (2.0 / (m.bridge.mass_per_length_kg_per_m * l)).sqrt();
        let p = sign_projection(&b, 0, l);
        assert_relative_eq!(p[0].abs(), norm * 2.0 * l / PI, max_relative = 1e-12);
        assert!(p[1].abs() < 1e-12 * p[0].abs());
        assert_relative_eq!(
            p[2].abs(),
            norm * 2.0 * l / (3.0 * PI),
            max_relative = 1e-11
        );
        // Mode 2 (one sign change at mid-span): ∫ |φ_2| = norm·2L/π.
        let p = sign_projection(&b, 1, l);
        assert_relative_eq!(p[1].abs(), norm * 2.0 * l / PI, max_relative = 1e-12);
    }
}
