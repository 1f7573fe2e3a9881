//! The acceleration a footbridge is judged by (docs/model.md §4, §6): with the walker
//! stepping on and off over one step, the peak acceleration converges with the mode
//! count, and the fast scheme's peak and MTVV hold 1e-4 of a tight reference integration,
//! by the lockstep kernel and the per-run scheme.

use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel, Model, RunResult, Status};

/// The designs of the acceptance list: the default (ideal QZS with dashpots), linear
/// springs of 490.5 kN/m with dashpots, QZS β_s = 0.85 at θ0 = 30° without dashpots.
fn cases() -> Vec<(&'static str, Model)> {
    vec![
        ("default", default_qzs()),
        ("linear-490kN", linear(490.5e3, 19811.0)),
        ("qzs-0.85-30deg-undamped", qzs_beta(0.85, 30.0, 0.0)),
    ]
}

const FPS: [f64; 3] = [1.5, 2.0, 2.49];

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn ok(r: RunResult) -> RunResult {
    assert_eq!(r.status, Status::Ok, "{:?}", r.error);
    r
}

#[test]
fn peak_acceleration_converges_with_the_mode_count() {
    for (name, base) in cases() {
        for lm in [LoadModel::Force, LoadModel::Mass] {
            let at = |modes: usize| -> Vec<f64> {
                let mut m = base.clone();
                m.pedestrian.load_model = lm;
                m.solver.modes = modes;
                let d = Design::new(&m).unwrap();
                let peds = m.pedestrians_at(&FPS);
                d.run_many(&peds)
                    .into_iter()
                    .map(|r| ok(r).responses.max_acc_m_s2)
                    .collect()
            };
            let (a4, a12) = (at(4), at(12));
            for ((fp, x), y) in FPS.iter().zip(&a4).zip(&a12) {
                assert!(
                    rel(*x, *y) < 0.01,
                    "{name} {lm:?} f_p {fp}: 4 modes {x}, 12 modes {y}"
                );
            }
        }
    }
}

/// docs/model.md §4's measurement: on the default design under a moving force at 2 Hz,
/// 4 → 8 → 12 modes gave peaks ×1, ×2.4, ×3.1 with the study's sudden arrival, and
/// agreement within 0.3 % with the one-step transfer. (Runs at the reference integrator's
/// 1e-9: the fast scheme cannot hold a sudden arrival's 12-mode ringing, see below.)
#[test]
fn the_default_design_grows_with_the_modes_only_under_a_sudden_arrival() {
    let peaks = |transfer: qzs_solver::Transfer| -> Vec<f64> {
        [4, 8, 12]
            .iter()
            .map(|&modes| {
                let mut m = default_qzs();
                m.pedestrian.load_model = LoadModel::Force;
                m.pedestrian.fp_hz = 2.0;
                m.pedestrian.transfer = transfer;
                m.solver.modes = modes;
                let d = Design::new(&m).unwrap();
                ok(d.run_with(&m.pedestrian, Integrator::Reference, 1e-9))
                    .responses
                    .max_acc_m_s2
            })
            .collect()
    };
    let sudden = peaks(qzs_solver::Transfer::Seconds(0.0));
    let (r8, r12) = (sudden[1] / sudden[0], sudden[2] / sudden[0]);
    eprintln!("sudden: {sudden:?}, ratios {r8:.3} {r12:.3}");
    assert!(
        (r8 - 2.4).abs() < 0.1,
        "8 modes: ×{r8:.3}, §4 measured ×2.4"
    );
    assert!(
        (r12 - 3.1).abs() < 0.1,
        "12 modes: ×{r12:.3}, §4 measured ×3.1"
    );
    let step = peaks(qzs_solver::Transfer::Step);
    eprintln!("one-step transfer: {step:?}");
    for (modes, a) in [8, 12].iter().zip(&step[1..]) {
        assert!(
            rel(*a, step[0]) < 3e-3,
            "{modes} modes: {a} vs 4 modes {}",
            step[0]
        );
    }
}

/// The study's sudden arrival (transfer_s = 0) is what made the peak grow with the mode
/// count: kept as the contrast that shows the test above can fail. (Taken at a fixed 32
/// steps per period: with 12 modes error control cannot bring the sudden arrival's
/// acceleration within 100·rtol at any count of its ladder, and says so with the status
/// `tolerance_not_met`, checked here too.)
#[test]
fn a_sudden_arrival_rings_every_mode() {
    let mut m = linear(490.5e3, 19811.0);
    m.pedestrian.load_model = LoadModel::Force;
    m.pedestrian.transfer = qzs_solver::Transfer::Seconds(0.0);
    let at = |modes: usize| {
        let mut m = m.clone();
        m.solver.modes = modes;
        let d = Design::new(&m).unwrap();
        ok(d.run_at(std::slice::from_ref(&m.pedestrian), 32).remove(0))
            .responses
            .max_acc_m_s2
    };
    let (a4, a12) = (at(4), at(12));
    assert!(a12 > 1.5 * a4, "4 modes {a4}, 12 modes {a12}");
    let mut m12 = m.clone();
    m12.solver.modes = 12;
    let r = Design::new(&m12).unwrap().run(&m12.pedestrian);
    assert_eq!(r.status, Status::ToleranceNotMet, "{:?}", r.accuracy);
    assert!(r.error.unwrap().contains("solver.rtol"));
}

#[test]
fn fast_acceleration_matches_the_reference_on_both_paths() {
    for (name, base) in cases() {
        for lm in [LoadModel::Force, LoadModel::Mass] {
            for modes in [4, 12] {
                let mut m = base.clone();
                m.pedestrian.load_model = lm;
                m.solver.modes = modes;
                let d = Design::new(&m).unwrap();
                let peds = m.pedestrians_at(&FPS);
                let lockstep = d.run_many(&peds);
                for (p, fast) in peds.iter().zip(lockstep) {
                    let reference = ok(d.run_with(p, Integrator::Reference, 1e-11)).responses;
                    let single = ok(d.run_single_scheme(p)).responses;
                    for (path, f) in [("lockstep", ok(fast).responses), ("per-run", single)] {
                        let tag = format!("{name} {lm:?} {modes} modes f_p {} {path}", p.fp_hz);
                        let e_acc = rel(f.max_acc_m_s2, reference.max_acc_m_s2);
                        let e_mtvv = rel(f.mtvv_acc_m_s2, reference.mtvv_acc_m_s2);
                        let e_rms = rel(f.rms_acc_m_s2, reference.rms_acc_m_s2);
                        let e_defl = rel(f.max_defl_m, reference.max_defl_m);
                        assert!(e_acc < 1e-4, "{tag}: max_acc {e_acc:e}");
                        assert!(e_mtvv < 1e-4, "{tag}: mtvv {e_mtvv:e}");
                        assert!(e_rms < 1e-4, "{tag}: rms_acc {e_rms:e}");
                        assert!(e_defl < 1e-6, "{tag}: max_defl {e_defl:e}");
                    }
                }
            }
        }
    }
}

/// The study's sudden arrival and departure (transfer_s = 0): the load leaves at T all at
/// once, and w_tt jumps there by the load's direct term. The fast scheme's tail starts
/// from the sample after the jump, as the reference does, so its acceleration responses
/// hold 1e-4 of the reference here too, on both paths (4 modes: with 12, no count of the
/// ladder brings the ringing within 100·rtol, see above). On soft undamped springs
/// (50 kN/m) at f_p = 2.35 Hz the largest 1 s window holds the departure: a tail that
/// started from the value with the load put the MTVV 2.6e-4 off at 32 steps.
#[test]
fn a_sudden_departure_matches_the_reference_on_both_paths() {
    for (name, base) in [
        ("default", default_qzs()),
        ("linear-490kN", linear(490.5e3, 19811.0)),
        ("linear-50kN-undamped", linear(50e3, 0.0)),
    ] {
        for lm in [LoadModel::Force, LoadModel::Mass] {
            let mut m = base.clone();
            m.pedestrian.load_model = lm;
            m.pedestrian.transfer = qzs_solver::Transfer::Seconds(0.0);
            m.solver.modes = 4;
            let d = Design::new(&m).unwrap();
            let peds = m.pedestrians_at(&[2.0, 2.35]);
            let lockstep = d.run_many(&peds);
            for (p, fast) in peds.iter().zip(lockstep) {
                let reference = ok(d.run_with(p, Integrator::Reference, 1e-11)).responses;
                let single = ok(d.run_single_scheme(p)).responses;
                for (path, f) in [("lockstep", ok(fast).responses), ("per-run", single)] {
                    let tag = format!("{name} {lm:?} f_p {} {path}", p.fp_hz);
                    for (what, x, y) in [
                        ("max_acc", f.max_acc_m_s2, reference.max_acc_m_s2),
                        ("mtvv", f.mtvv_acc_m_s2, reference.mtvv_acc_m_s2),
                        ("rms_acc", f.rms_acc_m_s2, reference.rms_acc_m_s2),
                    ] {
                        let e = rel(x, y);
                        eprintln!("{tag}: {what} {x:.6e} vs {y:.6e}: {e:.1e}");
                        assert!(e < 1e-4, "{tag}: {what} {e:e}");
                    }
                }
            }
        }
    }
}

/// `simulate --out`'s history (the reference integrator, sampled every 0.1 ms) holds the
/// acceleration its responses were computed from: its largest |a| and its RMS over the
/// crossing within 1e-5 of the reference run's responses (the history's acceleration was
/// a line between the integrator's points until 2026-12-25: 2.8e-4 below the peak).
#[test]
fn the_history_holds_the_acceleration_of_the_responses() {
    for (name, m) in cases() {
        let d = Design::new(&m).unwrap();
        let p = &m.pedestrians_at(&[2.0])[0];
        let reference = ok(d.run_with(p, Integrator::Reference, 1e-9)).responses;
        let (_, h) = d.run_with_history(p, 1e-4);
        let peak = h.acc_mid_m_s2.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let t_cross = m.bridge.length_m / p.speed_m_per_s();
        let (mut sq, mut span) = (0.0, 0.0);
        for (w, t) in h.acc_mid_m_s2.windows(2).zip(h.t_s.windows(2)) {
            if t[1] <= t_cross {
                sq += 0.5 * (w[0] * w[0] + w[1] * w[1]) * (t[1] - t[0]);
                span = t[1];
            }
        }
        let rms = (sq / span).sqrt();
        let (e_peak, e_rms) = (
            rel(peak, reference.max_acc_m_s2),
            rel(rms, reference.rms_acc_m_s2),
        );
        eprintln!("{name}: history peak {e_peak:.1e}, rms {e_rms:.1e} off the responses");
        assert!(e_peak < 1e-5, "{name}: history peak {e_peak:e}");
        assert!(e_rms < 1e-5, "{name}: history rms {e_rms:e}");
    }
}
