//! Hand-made design outputs for tests (no solver needed).

use crate::{DesignOutput, Layout, Metadata, RunOutput};
use qzs_job::{Axis, AxisValue, Grid};
use qzs_solver::{Responses, RunResult, Statics, Status, SupportKind, SupportStatics};

fn num(key: &str, v: &[f64]) -> Axis {
    Axis {
        key: key.to_string(),
        values: v.iter().map(|&x| AxisValue::Number(x)).collect(),
    }
}

/// A grid of 12 designs × 4 f_p with the f_p axis at `fp_position` (0..=3).
pub fn grid(fp_position: usize) -> Grid {
    let mut axes = vec![
        num("support.theta0_deg", &[30.0, 40.0, 50.0]),
        num("support.beta_s", &[0.8, 1.0]),
        Axis {
            key: "pedestrian.load_model".into(),
            values: vec![
                AxisValue::Text("mass".into()),
                AxisValue::Text("force".into()),
            ],
        },
    ];
    axes.insert(fp_position, num("pedestrian.fp_hz", &[1.5, 2.0, 2.5, 3.0]));
    Grid { axes }
}

/// Metadata with recognizable values.
pub fn meta() -> Metadata {
    Metadata {
        job_text: "[support]\ntheta0_deg = 42.5\n".into(),
        job_hash: "0123abcd".into(),
        engine_version: "0.1.0-test".into(),
        git_commit: "cafef00d".into(),
        extra: vec![("model_defaults".into(), "{\"modes\":4}".into())],
    }
}

fn support(beta: f64, stable: bool) -> SupportStatics {
    SupportStatics {
        kind: SupportKind::Qzs,
        k_v_n_per_m: 363_020.0,
        k_h_n_per_m: 460_580.0 * beta,
        beta_s: beta,
        static_load_n: 122_625.0,
        z_s_m: if stable { 0.3378 } else { f64::NAN },
        equilibrium_found: stable,
        stable,
        k_lin_n_per_m: 363_020.0 * (1.0 - beta),
        negative_stiffness_in_stroke: beta > 0.95,
        admissible: beta <= 1.0,
        stroke_down_m: f64::INFINITY,
        stroke_up_m: 0.3,
    }
}

/// The output of design `id` of `grid`: design 5 is unstable (no responses), design 7 has a
/// stroke_exceeded run, design 3 has a tie of max_defl at two f_p, some values are NaN.
pub fn design(grid: &Grid, id: u64) -> DesignOutput {
    let layout = Layout::new(grid);
    let axis_values = layout.design_axis_values(id).expect("id in range");
    let beta = axis_values[1].as_f64().unwrap();
    let stable = id != 5;
    let statics = Statics {
        left: support(beta, stable),
        right: SupportStatics {
            kind: SupportKind::Linear,
            k_h_n_per_m: f64::NAN,
            beta_s: f64::NAN,
            ..support(beta, stable)
        },
        frequencies_hz: if stable { vec![0.9, 1.7, 4.98] } else { vec![] },
        status: if stable { Status::Ok } else { Status::Unstable },
    };
    let fps: [f64; 4] = [1.5, 2.0, 2.5, 3.0];
    let runs = (0..4u64)
        .map(|f| {
            let fp = fps[f as usize];
            let x = (id as f64 + 1.0) * 1e-3 * (1.0 + (fp - 2.0).powi(2));
            let mut r = Responses {
                max_defl_m: if id == 3 && f >= 2 { 9e-3 } else { x },
                t_at_max_s: 10.0 + f as f64,
                max_flex_m: 0.9 * x,
                max_acc_m_s2: 0.1 * fp * (id as f64 + 1.0),
                mtvv_acc_m_s2: 0.04 * fp * (id as f64 + 1.0),
                rms_defl_m: 0.3 * x,
                rms_acc_m_s2: if f == 1 { f64::NAN } else { 0.05 * fp },
                max_stroke_left_m: 0.01 * x,
                max_stroke_right_m: 0.02 * x,
                max_support_force_left_n: 1e3 * x,
                max_support_force_right_n: -0.0,
            };
            let (status, error) = if !stable {
                r = Responses::NAN;
                (
                    Status::Unstable,
                    Some("left support unstable: P'(z_s) = -1 N/m".to_string()),
                )
            } else if id == 7 && f == 3 {
                r.max_defl_m = 0.5;
                (Status::StrokeExceeded, Some("stroke".to_string()))
            } else {
                (Status::Ok, None)
            };
            RunOutput {
                run_id: layout.run_id(id, f).unwrap(),
                fp_hz: fp,
                result: RunResult {
                    status,
                    speed_m_per_s: 0.75 * fp,
                    responses: r,
                    error,
                    accuracy: Some(qzs_solver::Accuracy {
                        steps_per_period: 5 + (id % 3) as u32,
                        est_rel_err: 1e-7 * (1 + f) as f64,
                        met: true,
                    }),
                },
            }
        })
        .collect();
    // Every third design carries a crowd check, with NaNs where a check stopped early.
    let crowd = id.is_multiple_of(3).then(|| crate::CrowdRow {
        traffic_class: id.is_multiple_of(2).then(|| "TC2".to_string()),
        density_p_per_m2: 0.2,
        design_status: if id.is_multiple_of(2) {
            "stiffened"
        } else {
            "no_equilibrium"
        }
        .to_string(),
        max_acc_m_s2: if id.is_multiple_of(2) {
            0.01 * id as f64
        } else {
            f64::NAN
        },
        mode: id.is_multiple_of(2).then_some(3),
        f_hz: if id.is_multiple_of(2) { 4.4 } else { f64::NAN },
        at_x_m: if id.is_multiple_of(2) { 25.0 } else { f64::NAN },
        comfort_class: id.is_multiple_of(2).then(|| "CL1".to_string()),
        k_lin_n_per_m: [173e3, f64::INFINITY],
        z_s_m: [0.495, f64::NAN],
    });
    DesignOutput {
        design_id: id,
        axis_values,
        statics,
        runs,
        crowd,
    }
}

/// Designs `ids` of `grid`, each with runs in run-id order.
pub fn designs(grid: &Grid, ids: std::ops::Range<u64>) -> Vec<DesignOutput> {
    ids.map(|i| {
        let mut d = design(grid, i);
        d.runs.sort_by_key(|r| r.run_id);
        d
    })
    .collect()
}
