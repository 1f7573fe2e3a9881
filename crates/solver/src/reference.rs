//! Reference integrator: adaptive Dormand–Prince 5(4) on the full equations of
//! motion, with a norm-wise relative error control. Slow (thousands of steps per
//! run) but simple and independent of the fast scheme, which it validates.
//!
//! ## References
//! - J. R. Dormand, P. J. Prince, "A family of embedded Runge–Kutta formulae",
//!   J. Comput. Appl. Math. 6 (1980) 19–26.
//! - E. Hairer, S. P. Nørsett, G. Wanner, "Solving Ordinary Differential
//!   Equations I", 2nd ed., Springer 1993, §II.4 (step size control).

use crate::dynamics::{Rhs, System};
use crate::load::PedestrianLoad;
use crate::model::LoadModel;
use crate::results::{History, Status};
use crate::run::{Outcome, Recorder, StepPoint};

const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

fn deriv(rhs: &mut Rhs, t: f64, y: &[f64], out: &mut [f64]) -> f64 {
    let n = y.len() / 2;
    let (q, dq) = y.split_at(n);
    out[..n].copy_from_slice(dq);
    let (_, acc) = out.split_at_mut(n);
    rhs.eval(t, q, dq, acc).load_n
}

/// Integrates one run with relative tolerance `rtol`, feeding every accepted step to the recorder.
pub(crate) fn integrate(
    sys: &System,
    load: &PedestrianLoad,
    load_model: LoadModel,
    rtol: f64,
    history_dt: Option<f64>,
) -> (Outcome, Option<History>) {
    integrate_from(
        sys,
        load,
        load_model,
        rtol,
        history_dt,
        None,
        &mut |_, _| {},
    )
}

/// As [`integrate`], from the initial state `y0` = (q, q̇) (zero if `None`), calling `probe(t, y)` after every step.
pub(crate) fn integrate_from(
    sys: &System,
    load: &PedestrianLoad,
    load_model: LoadModel,
    rtol: f64,
    history_dt: Option<f64>,
    y0: Option<&[f64]>,
    probe: &mut dyn FnMut(f64, &[f64]),
) -> (Outcome, Option<History>) {
    let n = sys.n;
    let m = 2 * n;
    let mut rhs = Rhs::new(sys, load, load_model);
    let mut rec = Recorder::new(sys, load, history_dt);
    let mut y = y0.map(|v| v.to_vec()).unwrap_or_else(|| vec![0.0; m]);
    let mut k: Vec<Vec<f64>> = vec![vec![0.0; m]; 7];
    let mut ytmp = vec![0.0; m];
    let mut ynew = vec![0.0; m];
    let mut t = 0.0;
    let t_end = load.t_end_s;
    let mut g = deriv(&mut rhs, t, &y, &mut k[0]);
    rec.push(&StepPoint {
        t,
        q: &y[..n],
        dq: &y[n..],
        acc: &k[0][n..],
        load_n: g,
    });
    // Breakpoints where the forcing is not smooth.
    let mut breaks = load.envelope_breaks();
    breaks.extend([load.t_cross_s, t_end]);
    let mut next_break = 0;
    let w_max = sys
        .omega
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .max(2.0 * std::f64::consts::PI * 4.0 * load.fp_hz);
    let mut h = (0.1 / w_max).min(1e-3);
    let mut steps = 0usize;
    let mut scale = [0.0f64; 2];
    let status = loop {
        if t >= t_end * (1.0 - 1e-15) {
            break Status::Ok;
        }
        steps += 1;
        if steps > 50_000_000 {
            break Status::Diverged;
        }
        let bp = breaks[next_break];
        let mut hit = false;
        if t + h >= bp * (1.0 - 1e-14) {
            h = bp - t;
            hit = true;
        }
        for s in 1..7 {
            for i in 0..m {
                let mut acc = y[i];
                for j in 0..s {
                    acc += h * A[s][j] * k[j][i];
                }
                ytmp[i] = acc;
            }
            let (before, after) = k.split_at_mut(s);
            let _ = before;
            g = deriv(&mut rhs, t + C[s] * h, &ytmp, &mut after[0]);
            if s == 6 {
                ynew.copy_from_slice(&ytmp);
            }
        }
        // Norm-wise relative error per block (displacements, velocities).
        for b in 0..2 {
            let blk = &y[b * n..(b + 1) * n];
            let nb = &ynew[b * n..(b + 1) * n];
            let cur = blk.iter().chain(nb).fold(0.0f64, |a, v| a.max(v.abs()));
            scale[b] = scale[b].max(cur);
        }
        let mut err = 0.0f64;
        for i in 0..m {
            let mut e = 0.0;
            for s in 0..7 {
                e += E[s] * k[s][i];
            }
            e *= h;
            let sc = rtol * scale[i / n].max(1e-300);
            err = err.max((e / sc).abs());
        }
        if !err.is_finite() || ynew.iter().any(|v| !v.is_finite()) {
            if h < 1e-12 {
                break Status::Diverged;
            }
            h *= 0.25;
            continue;
        }
        if err <= 1.0 {
            t += h;
            std::mem::swap(&mut y, &mut ynew);
            // FSAL: k[6] is f(t+h, y_new); after a breakpoint the forcing changes, so re-evaluate.
            if hit {
                next_break = (next_break + 1).min(breaks.len() - 1);
                let kk = k[6].clone();
                rec.push(&StepPoint {
                    t,
                    q: &y[..n],
                    dq: &y[n..],
                    acc: &kk[n..],
                    load_n: g,
                });
                g = deriv(&mut rhs, t * (1.0 + 1e-15) + 1e-300, &y, &mut k[0]);
                rec.restart_acc(t, &k[0][n..]);
            } else {
                k.swap(0, 6);
                rec.push(&StepPoint {
                    t,
                    q: &y[..n],
                    dq: &y[n..],
                    acc: &k[0][n..],
                    load_n: g,
                });
            }
            probe(t, &y);
            if let Some(st) = rec.stop() {
                break st;
            }
            let fac = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            h *= fac;
        } else {
            h *= (0.9 * err.powf(-0.2)).clamp(0.1, 1.0);
        }
    };
    rec.finish(status)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::Design;
    use crate::test_models::qzs_beta;

    /// Energy of an undamped, unloaded nonlinear QZS free vibration is conserved:
    /// ½|q̇|² + ½Σω²q² + Σ_ends ∫₀ᵘ r(s) ds, with r the nonlinear remainder.
    #[test]
    fn undamped_unloaded_qzs_free_vibration_conserves_energy() {
        let mut m = qzs_beta(0.9, 42.5, 0.0);
        m.bridge.damping_ratio = 0.0;
        m.pedestrian.mass_kg = 0.0; // no load, no moving mass
        m.pedestrian.speed = crate::model::Speed::Constant(1.0e6);
        m.pedestrian.tail_s = 20.0;
        let d = Design::new(&m).unwrap();
        let sys = d.system().unwrap();
        let load = PedestrianLoad::new(&m.pedestrian, 50.0, 9.81);
        let n = sys.n;
        let mut y0 = vec![0.0; 2 * n];
        y0[0] = 1.5; // heave: about 1 cm at the supports
        y0[1] = -0.8; // pitch
        y0[2] = 0.01;
        y0[n + 3] = 0.05;
        let energy = |y: &[f64]| -> f64 {
            let mut e = 0.0;
            for r in 0..n {
                e += 0.5 * y[n + r] * y[n + r] + 0.5 * sys.omega2[r] * y[r] * y[r];
            }
            for end in &sys.ends {
                let u = System::dot(&end.phi, &y[..n]);
                // ∫₀ᵘ r(s) ds by 20-point composite Simpson
                let k = 200;
                let h = u / k as f64;
                let mut acc = end.remainder(0.0) + end.remainder(u);
                for i in 1..k {
                    acc += if i % 2 == 1 { 4.0 } else { 2.0 } * end.remainder(i as f64 * h);
                }
                e += acc * h / 3.0;
            }
            e
        };
        let e0 = energy(&y0);
        let mut worst = 0.0f64;
        let (out, _) = integrate_from(
            sys,
            &load,
            LoadModel::Force,
            1e-11,
            None,
            Some(&y0),
            &mut |_, y| {
                worst = worst.max((energy(y) - e0).abs() / e0);
            },
        );
        assert_eq!(out.status, crate::results::Status::Ok);
        assert!(
            out.responses.max_stroke_left_m > 5e-3,
            "the nonlinearity must be exercised"
        );
        assert!(worst < 1e-8, "relative energy drift {worst:e}");
    }
}
