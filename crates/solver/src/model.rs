//! Problem definition: the bridge, its end supports, the pedestrian and the
//! solver options (docs/model.md §1–5). Plain immutable values, SI units inside.

use serde::{Deserialize, Serialize};

/// The Euler–Bernoulli deck (docs/model.md §1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bridge {
    /// Span, m.
    pub length_m: f64,
    /// Mass per unit length (ρA), kg/m.
    pub mass_per_length_kg_per_m: f64,
    /// Bending stiffness EI, N·m².
    pub bending_stiffness_n_m2: f64,
    /// Modal damping ratio ξ, the same for every mode, dimensionless.
    pub damping_ratio: f64,
    /// Gravitational acceleration, m/s².
    pub gravity_m_per_s2: f64,
}

impl Default for Bridge {
    fn default() -> Self {
        Bridge {
            length_m: 50.0,
            mass_per_length_kg_per_m: 500.0,
            bending_stiffness_n_m2: 5.1e9,
            damping_ratio: 0.004,
            gravity_m_per_s2: 9.81,
        }
    }
}

impl Bridge {
    /// Static load carried by each end support under self-weight, S = m·L·g/2, N.
    pub fn static_support_load_n(&self) -> f64 {
        self.mass_per_length_kg_per_m * self.length_m * self.gravity_m_per_s2 / 2.0
    }
}

/// The kind of an end support (docs/model.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SupportKind {
    /// w = 0 at the end (simply supported).
    Rigid,
    /// Vertical spring k_v and dashpot λ.
    Linear,
    /// Quasi-zero-stiffness mechanism: vertical spring, inclined bars pushing horizontal springs, dashpot.
    Qzs,
}

impl SupportKind {
    /// The job-file name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            SupportKind::Rigid => "rigid",
            SupportKind::Linear => "linear",
            SupportKind::Qzs => "qzs",
        }
    }
}

/// How the vertical spring stiffness k_v is given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum VerticalStiffness {
    /// k_v = k_v* = S / (L_bar·sin θ0) (docs/model.md §2, study Eq. 10).
    Analytic,
    /// A given value, N/m.
    Value(f64),
}

/// How the horizontal spring stiffness k_h is given (alternatives).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum HorizontalStiffness {
    /// Through the stability parameter β_s = k_h / k_h,QZSS, dimensionless.
    BetaS(f64),
    /// Directly, N/m.
    Value(f64),
}

/// One end support as given in the job (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Support {
    /// Support kind.
    pub kind: SupportKind,
    /// Vertical spring stiffness k_v.
    pub k_v: VerticalStiffness,
    /// Bar length L_bar, m.
    pub bar_length_m: f64,
    /// Number of inclined bars n, counting from 1.
    pub bars: u32,
    /// Initial bar angle θ0 in the unloaded state, rad.
    pub theta0_rad: f64,
    /// Horizontal spring stiffness k_h (or β_s).
    pub k_h: HorizontalStiffness,
    /// Dashpot coefficient λ, N·s/m.
    pub lambda_n_s_per_m: f64,
    /// Design window of β_s, [low, high], dimensionless.
    pub admissible_beta_s: [f64; 2],
    /// Optional travel limit of the support point from equilibrium, m; default: the bars' geometric limit.
    pub stroke_limit_m: Option<f64>,
    /// Static load S carried by this support, N; `None`: m·L·g/2.
    pub static_load_n: Option<f64>,
}

impl Default for Support {
    fn default() -> Self {
        Support {
            kind: SupportKind::Qzs,
            k_v: VerticalStiffness::Analytic,
            bar_length_m: 0.5,
            bars: 3,
            theta0_rad: 42.5f64.to_radians(),
            k_h: HorizontalStiffness::BetaS(1.0),
            lambda_n_s_per_m: 19811.0,
            admissible_beta_s: [0.7, 1.0],
            stroke_limit_m: None,
            static_load_n: None,
        }
    }
}

/// How the pedestrian load enters (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LoadModel {
    /// Moving force G(t) only.
    Force,
    /// Moving force plus the pedestrian's inertia m_p·w_tt(x_p, t) (the study's model).
    Mass,
    /// As `Mass` with the full contact-point acceleration w_tt + 2v·w_xt + v²·w_xx.
    MassConvective,
}

impl LoadModel {
    /// The job-file name of the load model.
    pub fn name(self) -> &'static str {
        match self {
            LoadModel::Force => "force",
            LoadModel::Mass => "mass",
            LoadModel::MassConvective => "mass-convective",
        }
    }
}

/// The walking speed (alternatives).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Speed {
    /// v = step length · f_p; the value is the step length, m.
    StepLength(f64),
    /// A constant speed, m/s.
    Constant(f64),
}

/// The walking pedestrian (docs/model.md §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pedestrian {
    /// Pedestrian mass m_p, kg.
    pub mass_kg: f64,
    /// Pacing frequency f_p, Hz.
    pub fp_hz: f64,
    /// Number of load harmonics h (0 to 4).
    pub harmonics: u32,
    /// Phase φ_k of each harmonic, rad (missing entries are 0).
    pub phases_rad: Vec<f64>,
    /// Load model.
    pub load_model: LoadModel,
    /// Walking speed.
    pub speed: Speed,
    /// Time simulated after the pedestrian leaves, s.
    pub tail_s: f64,
    /// How the walker steps on and off the deck (docs/model.md §4).
    pub transfer: Transfer,
}

/// The time τ over which a walker's load rises after entry and falls before exit
/// (docs/model.md §4: the raised-cosine envelope e(t)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Transfer {
    /// One step, τ = 1/f_p (the default).
    Step,
    /// τ in seconds; 0 is the study's sudden arrival and departure.
    Seconds(f64),
}

impl Transfer {
    /// τ in seconds for a walker at pacing frequency `fp_hz`.
    pub fn seconds(self, fp_hz: f64) -> f64 {
        match self {
            Transfer::Step => 1.0 / fp_hz,
            Transfer::Seconds(s) => s,
        }
    }
}

impl Default for Pedestrian {
    fn default() -> Self {
        Pedestrian {
            mass_kg: 73.85,
            fp_hz: 2.0,
            harmonics: 4,
            phases_rad: vec![0.0; 4],
            load_model: LoadModel::Mass,
            speed: Speed::StepLength(0.75),
            tail_s: 2.0,
            transfer: Transfer::Step,
        }
    }
}

impl Pedestrian {
    /// Walking speed v, m/s.
    pub fn speed_m_per_s(&self) -> f64 {
        match self.speed {
            Speed::StepLength(l) => l * self.fp_hz,
            Speed::Constant(v) => v,
        }
    }

    /// Weight W = m_p·g, N.
    pub fn weight_n(&self, gravity_m_per_s2: f64) -> f64 {
        self.mass_kg * gravity_m_per_s2
    }
}

/// Numerical options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Number of modes N, counting from 1.
    pub modes: usize,
    /// Bound on the relative error of every run's deflection-type responses (the
    /// accelerations are held to 100·rtol), dimensionless; error control picks the step.
    pub rtol: f64,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            modes: 4,
            rtol: 1e-6,
        }
    }
}

/// A complete single-run problem: bridge, both supports, pedestrian, options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Model {
    /// The deck.
    pub bridge: Bridge,
    /// Support at x = 0.
    pub left: Support,
    /// Support at x = L.
    pub right: Support,
    /// The pedestrian.
    pub pedestrian: Pedestrian,
    /// Numerical options.
    pub solver: SolverOptions,
}

impl Model {
    /// The model's pedestrian at each pacing frequency of `fps_hz` (a design's runs).
    pub fn pedestrians_at(&self, fps_hz: &[f64]) -> Vec<Pedestrian> {
        fps_hz
            .iter()
            .map(|&f| Pedestrian {
                fp_hz: f,
                ..self.pedestrian.clone()
            })
            .collect()
    }
}
