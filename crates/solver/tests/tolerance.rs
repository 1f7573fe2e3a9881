//! `solver.rtol` is a tolerance (docs/numerics.md, "Error control"): error control picks
//! each design's step count, and every response of every run then holds its bound against the reference integrator at rtol
//! 1e-11: the deflections, bending deflection, strokes, support forces and RMS
//! deflection within rtol, the accelerations (peak, MTVV, RMS) within 100·rtol, at the
//! default tolerance and at 1e-4.
//!
//! The designs: 200 drawn at random (fixed seed) from the default grid (θ0 from 5° to 60°
//! by 2.5°, β_s from 0.7 to 1 in 31 values, λ from 0 to 50 000 N·s/m in 26 values), plus
//! rigid supports, linear springs of 490.5 kN/m and θ0 = 5°, β_s = 0.7, λ = 0 (the grid's
//! hardest corner), each at three pacing frequencies of the walking band, under each of
//! the three load models. Designs without an equilibrium or stable supports are drawn
//! too and must keep their status. Run with `--nocapture` to see the worst ratio of true
//! to allowed error per load model.

use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel, Model, Responses, RunResult, Status};

const REFERENCE_RTOL: f64 = 1e-11;
const TOLERANCES: [f64; 2] = [1e-6, 1e-4];

/// A small deterministic generator (SplitMix64), so the draw is the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// The test's designs, each with its three pacing frequencies (from the 51 of the band).
fn designs() -> Vec<(String, Model, [f64; 3])> {
    let mut rng = Rng(0x005e_ed0f_7013);
    let band = bench_pacing_hz();
    let fps = |rng: &mut Rng| -> [f64; 3] {
        let mut f = [
            band[rng.below(17)],
            band[17 + rng.below(17)],
            band[34 + rng.below(17)],
        ];
        f.sort_by(f64::total_cmp);
        f
    };
    let mut out = Vec::new();
    for k in 0..200 {
        let theta = 5.0 + 2.5 * rng.below(23) as f64;
        let beta = 0.7 + 0.01 * rng.below(31) as f64;
        let lambda = 2000.0 * rng.below(26) as f64;
        let m = qzs_beta(beta, theta, lambda);
        out.push((
            format!("#{k} θ0 {theta} β_s {beta:.2} λ {lambda}"),
            m,
            fps(&mut rng),
        ));
    }
    out.push(("rigid".into(), rigid(), fps(&mut rng)));
    out.push((
        "linear 490.5 kN/m".into(),
        linear(490.5e3, 19811.0),
        fps(&mut rng),
    ));
    out.push((
        "θ0 5 β_s 0.70 λ 0".into(),
        qzs_beta(0.7, 5.0, 0.0),
        [1.5, 2.01, 2.49],
    ));
    out
}

/// The largest relative error of `fast` against `reference` over what `rtol` allows each
/// response (accelerations 100·rtol), and which response it is.
fn error_ratio(fast: &Responses, reference: &Responses, rtol: f64) -> (f64, &'static str) {
    let mut worst = (0.0, "");
    for ((name, x), (_, y)) in fast.named().iter().zip(reference.named().iter()) {
        if *name == "t_at_max_s" {
            continue;
        }
        let allowed = if name.contains("acc") {
            100.0 * rtol
        } else {
            rtol
        };
        let e = if x == y { 0.0 } else { (x - y).abs() / y.abs() };
        let r = if e.is_nan() {
            f64::INFINITY
        } else {
            e / allowed
        };
        if r > worst.0 {
            worst = (r, name);
        }
    }
    worst
}

/// Runs every design under `load_model` at both tolerances against the reference and
/// fails on any run whose error exceeds its bound; returns the worst ratio per tolerance.
fn check(load_model: LoadModel) -> [f64; 2] {
    let mut worst: [(f64, String); 2] = Default::default();
    let mut failures = Vec::new();
    let mut compared = 0;
    for (name, base, fps) in designs() {
        let mut m = base.clone();
        m.pedestrian.load_model = load_model;
        let peds = m.pedestrians_at(&fps);
        let reference_design = Design::new(&m).unwrap();
        let refs: Vec<RunResult> = peds
            .iter()
            .map(|p| reference_design.run_with(p, Integrator::Reference, REFERENCE_RTOL))
            .collect();
        for (t, &rtol) in TOLERANCES.iter().enumerate() {
            m.solver.rtol = rtol;
            let d = Design::new(&m).unwrap();
            for ((p, f), r) in peds.iter().zip(d.run_many(&peds)).zip(&refs) {
                if r.status != Status::Ok {
                    // Not integrated (no equilibrium, unstable) or stopped: the fast scheme
                    // must say the same, and its partial responses are not bounded.
                    assert_eq!(f.status, r.status, "{name} f_p {}: {:?}", p.fp_hz, f.error);
                    continue;
                }
                let acc = f.accuracy.expect("a fast run records its accuracy");
                if f.status == Status::ToleranceNotMet {
                    failures.push(format!(
                        "{name} f_p {} rtol {rtol:e}: not met at {} steps ({:.2e})",
                        p.fp_hz, acc.steps_per_period, acc.est_rel_err
                    ));
                    continue;
                }
                assert_eq!(
                    f.status,
                    Status::Ok,
                    "{name} f_p {}: {:?}",
                    p.fp_hz,
                    f.error
                );
                compared += 1;
                let (ratio, which) = error_ratio(&f.responses, &r.responses, rtol);
                let at = format!(
                    "{name} f_p {} rtol {rtol:e}: {which} at {} steps (estimated {:.2e})",
                    p.fp_hz, acc.steps_per_period, acc.est_rel_err
                );
                if ratio > worst[t].0 {
                    worst[t] = (ratio, at.clone());
                }
                if ratio > 1.0 {
                    failures.push(format!("{at}: {ratio:.3} of the allowed error"));
                }
            }
        }
    }
    for (t, (ratio, at)) in worst.iter().enumerate() {
        eprintln!(
            "{load_model:?}, rtol {:e}: worst true/allowed error {ratio:.3} ({at}); {compared} runs compared in all",
            TOLERANCES[t]
        );
    }
    assert!(compared > 1000, "too few runs compared: {compared}");
    assert!(
        failures.is_empty(),
        "{} runs out of bounds:\n{}",
        failures.len(),
        failures.join("\n")
    );
    [worst[0].0, worst[1].0]
}

#[test]
fn every_run_holds_the_tolerance_under_a_moving_force() {
    check(LoadModel::Force);
}

#[test]
fn every_run_holds_the_tolerance_under_a_moving_mass() {
    check(LoadModel::Mass);
}

#[test]
fn every_run_holds_the_tolerance_under_a_convective_mass() {
    check(LoadModel::MassConvective);
}

/// The probes are 8 of a design's 51 runs: the estimate must hold for the others too.
/// Every run of the band on the default design, on linear springs and at the grid's
/// hardest corner, at the default tolerance.
#[test]
fn the_probed_estimate_holds_for_every_run_of_the_band() {
    let rtol = 1e-6;
    for (name, m) in [
        ("default", default_qzs()),
        ("linear 490.5 kN/m", linear(490.5e3, 19811.0)),
        ("θ0 5 β_s 0.70 λ 0", qzs_beta(0.7, 5.0, 0.0)),
        ("θ0 40 β_s 0.90 λ 10 000", qzs_beta(0.9, 40.0, 10_000.0)),
    ] {
        let peds = m.pedestrians_at(&bench_pacing_hz());
        let d = Design::new(&m).unwrap();
        let mut worst: f64 = 0.0;
        for (p, f) in peds.iter().zip(d.run_many(&peds)) {
            assert_eq!(
                f.status,
                Status::Ok,
                "{name} f_p {}: {:?}",
                p.fp_hz,
                f.error
            );
            let r = d.run_with(p, Integrator::Reference, REFERENCE_RTOL);
            let (ratio, which) = error_ratio(&f.responses, &r.responses, rtol);
            assert!(
                ratio <= 1.0,
                "{name} f_p {}: {which} at {ratio:.3} of the allowed",
                p.fp_hz
            );
            worst = worst.max(ratio);
        }
        let a = d.run_many(&peds[..1])[0].accuracy.unwrap();
        eprintln!(
            "{name}: worst true/allowed {worst:.3} over the 51 runs (e.g. {} steps)",
            a.steps_per_period
        );
    }
}

/// Error control takes the coarsest count on an easy design and a fine one on the hard
/// corner, and a tighter tolerance never takes fewer steps.
#[test]
fn harder_designs_and_tighter_tolerances_take_more_steps() {
    let steps = |m: &Model, rtol: f64| {
        let mut m = m.clone();
        m.solver.rtol = rtol;
        let d = Design::new(&m).unwrap();
        let r = d.run_many(&m.pedestrians_at(&[1.5, 2.0, 2.5]));
        r[0].accuracy.unwrap().steps_per_period
    };
    let easy = linear(490.5e3, 19811.0);
    let hard = qzs_beta(0.7, 5.0, 0.0);
    assert!(steps(&hard, 1e-6) > steps(&easy, 1e-6));
    for m in [&easy, &hard, &default_qzs()] {
        let s: Vec<u32> = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
            .iter()
            .map(|&r| steps(m, r))
            .collect();
        assert!(s.windows(2).all(|w| w[0] <= w[1]), "{s:?}");
    }
}

/// A run whose peak travel lies at its stroke limit stops at some step counts and not at
/// others. Error control then resolves the status too: an `ok` run always carries a
/// finite estimate within rtol (or is `tolerance_not_met`), never an `ok` that no pair
/// of counts has compared because one of them stopped.
#[test]
fn a_run_at_its_stroke_limit_is_not_reported_ok_unverified() {
    let m0 = linear(490.5e3, 19811.0);
    let d0 = Design::new(&m0).unwrap();
    let peds = m0.pedestrians_at(&[1.8, 2.0, 2.2]);
    let free = d0.run_many(&peds);
    let mut seen_stopped = 0;
    for (p, r) in peds.iter().zip(&free) {
        let travel = r.responses.max_stroke_left_m;
        for k in -20..=20 {
            let mut m = m0.clone();
            let limit = travel * (1.0 + k as f64 * 2e-5);
            m.left.stroke_limit_m = Some(limit);
            m.right.stroke_limit_m = Some(limit);
            let d = Design::new(&m).unwrap();
            let run = &d.run_many(std::slice::from_ref(p))[0];
            let a = run.accuracy.expect("error control ran");
            match run.status {
                Status::Ok => assert!(
                    a.est_rel_err.is_finite() && a.met,
                    "fp {} limit {limit}: ok with estimate {} (met {})",
                    p.fp_hz,
                    a.est_rel_err,
                    a.met
                ),
                Status::StrokeExceeded => seen_stopped += 1,
                Status::ToleranceNotMet => assert!(!a.met),
                s => panic!("fp {} limit {limit}: status {s:?}", p.fp_hz),
            }
        }
    }
    assert!(
        seen_stopped > 0,
        "no limit stopped a run: the scan misses the peak"
    );
}
