//! Cases with known answers or fixed roles, shared by tests and benchmarks.

use crate::model::{
    HorizontalStiffness, LoadModel, Model, Speed, Support, SupportKind, Transfer, VerticalStiffness,
};

/// The study's footbridge on the default (ideal, β_s = 1) QZS supports with dashpots, moving mass, f_p = 2 Hz.
pub fn default_qzs() -> Model {
    Model::default()
}

/// QZS below the ideal point (β_s = 0.85, θ0 = 30°), so both a linear stiffness and a nonlinear remainder act.
pub fn qzs_beta(beta_s: f64, theta0_deg: f64, lambda_n_s_per_m: f64) -> Model {
    let mut m = Model::default();
    let s = Support {
        theta0_rad: theta0_deg.to_radians(),
        k_h: HorizontalStiffness::BetaS(beta_s),
        lambda_n_s_per_m,
        ..Support::default()
    };
    m.left = s.clone();
    m.right = s;
    m
}

/// The footbridge on linear springs k_v with dashpots λ.
pub fn linear(k_v_n_per_m: f64, lambda_n_s_per_m: f64) -> Model {
    let mut m = Model::default();
    let s = Support {
        kind: SupportKind::Linear,
        k_v: VerticalStiffness::Value(k_v_n_per_m),
        lambda_n_s_per_m,
        ..Support::default()
    };
    m.left = s.clone();
    m.right = s;
    m
}

/// The footbridge on rigid supports (simply supported).
pub fn rigid() -> Model {
    let mut m = Model::default();
    let s = Support {
        kind: SupportKind::Rigid,
        ..Support::default()
    };
    m.left = s.clone();
    m.right = s;
    m
}

/// A constant moving force (no harmonics) at constant speed `v_m_per_s`, on the deck
/// all at once from entry to exit (no transfer: the closed forms' load).
pub fn constant_force(mut m: Model, v_m_per_s: f64) -> Model {
    m.pedestrian.transfer = Transfer::Seconds(0.0);
    m.pedestrian.harmonics = 0;
    m.pedestrian.load_model = LoadModel::Force;
    m.pedestrian.speed = Speed::Constant(v_m_per_s);
    m
}

/// The "default cases" of the acceptance tests: ideal QZS, sub-ideal QZS, linear springs, rigid.
pub fn default_cases() -> Vec<(&'static str, Model)> {
    vec![
        ("qzs-ideal", default_qzs()),
        ("qzs-0.85", qzs_beta(0.85, 30.0, 19811.0)),
        ("linear-490kN", linear(490.5e3, 19811.0)),
        ("rigid", rigid()),
    ]
}

/// The benchmark's 51 pacing frequencies 1.5, 1.53, … 3.0 Hz (docs/benchmarks.md).
pub fn bench_pacing_hz() -> Vec<f64> {
    (0..51).map(|i| 1.5 + 0.03 * i as f64).collect()
}
