//! What a design and a run produce (docs/model.md §2 statics, §6 responses).

use crate::model::SupportKind;
use serde::{Deserialize, Serialize};

/// Outcome status of a design or run (docs/model.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Integrated to the end time.
    Ok,
    /// A support is statically unstable (P'(z_s) ≤ 0); not integrated.
    Unstable,
    /// A support has no static equilibrium inside its geometric range; not integrated.
    NoEquilibrium,
    /// A support reached its stroke limit during the run; the run stopped there.
    StrokeExceeded,
    /// The integration produced a non-finite or runaway state.
    Diverged,
    /// Integrated to the end time, but error control could not bring the estimated error
    /// within `solver.rtol` at the finest step count of its ladder (the responses are
    /// those of that count; `Accuracy::est_rel_err` says how far off).
    ToleranceNotMet,
}

impl Status {
    /// Every status, in the order used for counts.
    pub const ALL: [Status; 6] = [
        Status::Ok,
        Status::Unstable,
        Status::NoEquilibrium,
        Status::StrokeExceeded,
        Status::Diverged,
        Status::ToleranceNotMet,
    ];

    /// The status's name in outputs (`ok`, `unstable`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Unstable => "unstable",
            Status::NoEquilibrium => "no_equilibrium",
            Status::StrokeExceeded => "stroke_exceeded",
            Status::Diverged => "diverged",
            Status::ToleranceNotMet => "tolerance_not_met",
        }
    }

    /// Parses a status name.
    pub fn from_name(s: &str) -> Option<Status> {
        Status::ALL.into_iter().find(|st| st.name() == s)
    }
}

/// `Display` as the type's output name (its `name()`), for the enums the tables store by
/// name.
macro_rules! display_by_name {
    ($t:ty) => {
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
pub(crate) use display_by_name;

display_by_name!(Status);

/// Static results of one end support (docs/model.md §2 "Static equilibrium and stability").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupportStatics {
    /// Support kind.
    pub kind: SupportKind,
    /// Resolved vertical spring stiffness k_v, N/m (0 for rigid).
    pub k_v_n_per_m: f64,
    /// Resolved horizontal spring stiffness k_h, N/m (NaN unless QZS).
    pub k_h_n_per_m: f64,
    /// Stability parameter β_s = k_h / k_h,QZSS (NaN unless QZS).
    pub beta_s: f64,
    /// Static load S on the support, N.
    pub static_load_n: f64,
    /// Static travel z_s from the unloaded position, m (NaN without equilibrium; 0 for rigid).
    pub z_s_m: f64,
    /// A root of P(z) = S exists inside the geometric range.
    pub equilibrium_found: bool,
    /// P'(z_s) > 0 (rigid: always).
    pub stable: bool,
    /// Linearized stiffness at equilibrium P'(z_s), N/m (infinite for rigid).
    pub k_lin_n_per_m: f64,
    /// P' < 0 somewhere within the usable stroke (snap-through risk).
    pub negative_stiffness_in_stroke: bool,
    /// β_s inside the design window (true for non-QZS supports).
    pub admissible: bool,
    /// Allowed travel below equilibrium (u > 0), m (infinite unless QZS or a limit is set).
    pub stroke_down_m: f64,
    /// Allowed travel above equilibrium (u < 0), m.
    pub stroke_up_m: f64,
}

/// Static results of a design: both supports and the natural frequencies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statics {
    /// Support at x = 0.
    pub left: SupportStatics,
    /// Support at x = L.
    pub right: SupportStatics,
    /// Natural frequencies f_1..f_N on the linearized supports, Hz (empty unless the design is integrable).
    pub frequencies_hz: Vec<f64>,
    /// `Ok`, `Unstable` or `NoEquilibrium`.
    pub status: Status,
}

/// Responses of one simulation (docs/model.md §6). NaN where not computed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Responses {
    /// max over t of |w(L/2, t)|, m.
    pub max_defl_m: f64,
    /// Time of `max_defl_m`, s.
    pub t_at_max_s: f64,
    /// max |w(L/2) − (w(0) + w(L))/2| (bending only), m.
    pub max_flex_m: f64,
    /// max |w_tt(L/2, t)|, m/s² (located between samples).
    pub max_acc_m_s2: f64,
    /// The maximum transient vibration value: max over t of the 1 s running RMS of
    /// w_tt(L/2, t) (ISO 2631-1, unweighted), m/s².
    pub mtvv_acc_m_s2: f64,
    /// RMS of w(L/2, t) over the crossing 0 ≤ t ≤ L/v, m.
    pub rms_defl_m: f64,
    /// RMS of w_tt(L/2, t) over the crossing, m/s².
    pub rms_acc_m_s2: f64,
    /// max |u| at x = 0, m.
    pub max_stroke_left_m: f64,
    /// max |u| at x = L, m.
    pub max_stroke_right_m: f64,
    /// max |f(u) + λ·u̇| at x = 0, N.
    pub max_support_force_left_n: f64,
    /// max |f(u) + λ·u̇| at x = L, N.
    pub max_support_force_right_n: f64,
}

impl Responses {
    /// All responses NaN (a run that was not integrated).
    pub const NAN: Responses = Responses {
        max_defl_m: f64::NAN,
        t_at_max_s: f64::NAN,
        max_flex_m: f64::NAN,
        max_acc_m_s2: f64::NAN,
        mtvv_acc_m_s2: f64::NAN,
        rms_defl_m: f64::NAN,
        rms_acc_m_s2: f64::NAN,
        max_stroke_left_m: f64::NAN,
        max_stroke_right_m: f64::NAN,
        max_support_force_left_n: f64::NAN,
        max_support_force_right_n: f64::NAN,
    };

    /// The names of the responses (docs/model.md §6), in the documented order.
    pub const NAMES: [&'static str; 11] = [
        "max_defl_m",
        "t_at_max_s",
        "max_flex_m",
        "max_acc_m_s2",
        "mtvv_acc_m_s2",
        "rms_defl_m",
        "rms_acc_m_s2",
        "max_stroke_left_m",
        "max_stroke_right_m",
        "max_support_force_left_n",
        "max_support_force_right_n",
    ];

    /// The responses from their values in the order of [`Responses::NAMES`].
    pub fn from_values(v: [f64; 11]) -> Responses {
        Responses {
            max_defl_m: v[0],
            t_at_max_s: v[1],
            max_flex_m: v[2],
            max_acc_m_s2: v[3],
            mtvv_acc_m_s2: v[4],
            rms_defl_m: v[5],
            rms_acc_m_s2: v[6],
            max_stroke_left_m: v[7],
            max_stroke_right_m: v[8],
            max_support_force_left_n: v[9],
            max_support_force_right_n: v[10],
        }
    }

    /// (name, value) of every response, in the order of [`Responses::NAMES`].
    pub fn named(&self) -> [(&'static str, f64); 11] {
        let v = [
            self.max_defl_m,
            self.t_at_max_s,
            self.max_flex_m,
            self.max_acc_m_s2,
            self.mtvv_acc_m_s2,
            self.rms_defl_m,
            self.rms_acc_m_s2,
            self.max_stroke_left_m,
            self.max_stroke_right_m,
            self.max_support_force_left_n,
            self.max_support_force_right_n,
        ];
        std::array::from_fn(|i| (Self::NAMES[i], v[i]))
    }
}

/// How accurately the fast scheme integrated a design's runs (its error control,
/// docs/numerics.md): the step count chosen and the error estimated for it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// Steps per pacing period the design's runs took.
    pub steps_per_period: u32,
    /// Estimated relative error, the largest over the probed runs and the responses, the
    /// accelerations' errors counted at 1/100 (they are held to 100·rtol).
    pub est_rel_err: f64,
    /// True when `est_rel_err` ≤ `solver.rtol`; false when even the finest step count of
    /// the ladder does not meet it (the runs are then at that finest count).
    pub met: bool,
}

/// The result of one run (a design at one pacing frequency).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Outcome.
    pub status: Status,
    /// Walking speed v, m/s.
    pub speed_m_per_s: f64,
    /// Responses (NaN when not integrated; up to the stop for `StrokeExceeded`/`Diverged`).
    pub responses: Responses,
    /// Explanation when `status` is not `Ok`.
    pub error: Option<String>,
    /// The fast scheme's step count and error estimate (None for the reference
    /// integrator and for runs that were not integrated).
    #[serde(default)]
    pub accuracy: Option<Accuracy>,
}

/// A sampled time history of one run (for `simulate --out`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct History {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Mid-span deflection w(L/2), m, positive down.
    pub w_mid_m: Vec<f64>,
    /// Mid-span acceleration w_tt(L/2), m/s².
    pub acc_mid_m_s2: Vec<f64>,
    /// Left support travel u_0, m.
    pub u_left_m: Vec<f64>,
    /// Right support travel u_L, m.
    pub u_right_m: Vec<f64>,
    /// Pedestrian position x_p, m (clamped to [0, L]; L after leaving).
    pub x_p_m: Vec<f64>,
    /// Pedestrian vertical force e(t)·G(t) (with the transfer envelope), N; 0 after leaving.
    pub load_n: Vec<f64>,
}
