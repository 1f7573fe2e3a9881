//! Validation of the solver against known answers (docs/model.md, docs/numerics.md "Validation").
//! Each test says which physical fact it pins.

use approx::assert_relative_eq;
use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel, Model, Status};
use std::f64::consts::PI;

const TIGHT: f64 = 1e-10;

fn run(m: &Model, integ: Integrator, rtol: f64) -> qzs_solver::RunResult {
    let d = Design::new(m).expect("valid model");
    let r = d.run_with(&m.pedestrian, integ, rtol);
    // The tight tolerances these tests ask of the fast scheme (1e-8, 1e-10) can be beyond
    // what error control certifies at the ladder's finest count (256 steps per period):
    // it then says so (`tolerance_not_met`) and reports that count's results, which the
    // tests compare with their own, looser bounds.
    assert!(
        matches!(r.status, Status::Ok | Status::ToleranceNotMet),
        "{:?}",
        r.error
    );
    r
}

/// Closed-form modal response of a simply supported beam to a constant force P
/// crossing at speed v (Frýba, "Vibration of solids and structures under moving
/// loads", §1.2), summed over the first `n` modes, with modal damping ξ; and the
/// free vibration after the force leaves. Returns max |w(L/2, t)| over [0, t_end].
fn closed_form_peak(m: &Model, n: usize, v: f64, t_end: f64) -> f64 {
    let b = &m.bridge;
    let (l, mu, ei, xi) = (
        b.length_m,
        b.mass_per_length_kg_per_m,
        b.bending_stiffness_n_m2,
        b.damping_ratio,
    );
    let p = m.pedestrian.mass_kg * b.gravity_m_per_s2;
    let t_c = l / v;
    let w_at = |t: f64| -> f64 {
        let mut w = 0.0;
        for r in 1..=n {
            let rf = r as f64;
            let om = (rf * PI / l).powi(2) * (ei / mu).sqrt();
            let big = rf * PI * v / l;
            let amp = p * (2.0 / (mu * l)).sqrt(); // forcing A·sin(Ωt)
            let wd = om * (1.0 - xi * xi).sqrt();
            let den = (om * om - big * big).powi(2) + (2.0 * xi * om * big).powi(2);
            // particular solution q_p = a sin Ωt + c cos Ωt
            let a = amp * (om * om - big * big) / den;
            let c = -amp * 2.0 * xi * om * big / den;
            // homogeneous part from q(0) = 0, q'(0) = 0
            let c1 = -c;
            let c2 = (xi * om * c1 - a * big) / wd;
            let q_of = |t: f64| -> (f64, f64) {
                let e = (-xi * om * t).exp();
                let q = a * (big * t).sin()
                    + c * (big * t).cos()
                    + e * (c1 * (wd * t).cos() + c2 * (wd * t).sin());
                let dq = a * big * (big * t).cos() - c * big * (big * t).sin()
                    + e * (-xi * om * (c1 * (wd * t).cos() + c2 * (wd * t).sin())
                        + wd * (-c1 * (wd * t).sin() + c2 * (wd * t).cos()));
                (q, dq)
            };
            let q = if t <= t_c {
                q_of(t).0
            } else {
                let (q0, dq0) = q_of(t_c);
                let s = t - t_c;
                let e = (-xi * om * s).exp();
                e * (q0 * (wd * s).cos() + (dq0 + xi * om * q0) / wd * (wd * s).sin())
            };
            w += (2.0 / (mu * l)).sqrt() * (rf * PI / 2.0).sin() * q;
        }
        w
    };
    // dense sampling, then golden refinement of the best sample
    let dt = 1e-3;
    let k = (t_end / dt) as usize;
    let (mut best, mut tb) = (0.0, 0.0);
    for i in 0..=k {
        let t = i as f64 * dt;
        let v = w_at(t).abs();
        if v > best {
            best = v;
            tb = t;
        }
    }
    let (mut lo, mut hi) = (tb - dt, tb + dt);
    for _ in 0..100 {
        let m1 = lo + (hi - lo) / 3.0;
        let m2 = hi - (hi - lo) / 3.0;
        if w_at(m1).abs() > w_at(m2).abs() {
            hi = m2
        } else {
            lo = m1
        }
    }
    best.max(w_at(0.5 * (lo + hi)).abs())
}

#[test]
fn constant_force_on_simply_supported_beam_matches_series_solution_undamped_and_damped() {
    for xi in [0.0, 0.004, 0.05] {
        for v in [1.5, 20.0] {
            let mut m = constant_force(rigid(), v);
            m.bridge.damping_ratio = xi;
            m.solver.modes = 4;
            let t_end = m.bridge.length_m / v + m.pedestrian.tail_s;
            let exact = closed_form_peak(&m, 4, v, t_end);
            for integ in [Integrator::Reference, Integrator::Fast] {
                let r = run(&m, integ, 1e-9);
                assert_relative_eq!(r.responses.max_defl_m, exact, max_relative = 2e-6);
            }
        }
    }
}

#[test]
fn quasi_static_limit_gives_static_deflection_line() {
    // A very slow pedestrian with no harmonics, ramped in: the peak is the static
    // mid-span deflection under the load at mid-span (the dynamic part is of order
    // (v / (L f1))², below 1e-5 here).
    let v = 0.25;
    let static_line = |m: &qzs_solver::Model| {
        let b = &m.bridge;
        let w = m.pedestrian.mass_kg * b.gravity_m_per_s2;
        (
            w,
            w * b.length_m.powi(3) / (48.0 * b.bending_stiffness_n_m2),
        )
    };
    // Rigid supports with 12 modes: the modal sum of the static line, P L³/(48 EI) ·
    // (96/π⁴) Σ_{odd r ≤ 12} 1/r⁴, which the solver must give to 1e-5 (the truncation
    // itself, 9.4e-5, is not an error of the solver's).
    let mut m = constant_force(rigid(), v);
    m.solver.modes = 12;
    let (_, full) = static_line(&m);
    let series: f64 = (1..=12)
        .step_by(2)
        .map(|r| 1.0 / (r as f64).powi(4))
        .sum::<f64>();
    let exact_rigid = full * 96.0 / std::f64::consts::PI.powi(4) * series;
    // Linear springs add the rigid-body sag P/(2k); 20 modes leave a truncation of about
    // 2e-5 of the bending part, less of the whole (measured: 6.8e-6 off, bound 2e-5).
    let mut lin = constant_force(linear(490.5e3, 0.0), v);
    lin.solver.modes = 20;
    let (w, full_lin) = static_line(&lin);
    let exact_linear = full_lin + w / (2.0 * 490.5e3);
    for (name, mut m, exact, bound) in [
        ("rigid", m, exact_rigid, 1e-5),
        ("linear", lin, exact_linear, 2e-5),
    ] {
        m.pedestrian.transfer = qzs_solver::Transfer::Seconds(20.0);
        m.pedestrian.tail_s = 0.0;
        m.bridge.damping_ratio = 0.05;
        let r = run(&m, Integrator::Fast, 1e-8);
        eprintln!(
            "{name}: relative error {:.2e} (bound {bound:e})",
            (r.responses.max_defl_m - exact).abs() / exact
        );
        assert_relative_eq!(r.responses.max_defl_m, exact, max_relative = bound);
        assert!(
            (r.responses.t_at_max_s - 25.0 / v).abs() < 5.0,
            "{name}: peak at {}",
            r.responses.t_at_max_s
        );
    }
}

#[test]
fn four_modes_against_twenty_within_one_percent_on_default_cases() {
    for (name, m) in default_cases() {
        let r4 = run(&m, Integrator::Fast, 1e-8);
        let mut m20 = m.clone();
        m20.solver.modes = 20;
        let r20 = run(&m20, Integrator::Fast, 1e-8);
        let rel =
            (r4.responses.max_defl_m - r20.responses.max_defl_m).abs() / r20.responses.max_defl_m;
        assert!(
            rel < 0.01,
            "{name}: N=4 {} vs N=20 {} ({rel})",
            r4.responses.max_defl_m,
            r20.responses.max_defl_m
        );
    }
}

#[test]
fn moving_mass_against_moving_force_within_one_percent() {
    // On the footbridge's elastic supports. (On rigid supports at f_p = 2 Hz the first
    // harmonic sits on f1 = 2.0067 Hz, and the walker's 0.6 % of modal mass detunes
    // that resonance by about its half-power bandwidth: there the two differ by ~3 %.)
    for (name, m) in default_cases().into_iter().filter(|(n, _)| *n != "rigid") {
        let rm = run(&m, Integrator::Fast, 1e-8);
        let mut mf = m.clone();
        mf.pedestrian.load_model = LoadModel::Force;
        let rf = run(&mf, Integrator::Fast, 1e-8);
        let mut mc = m.clone();
        mc.pedestrian.load_model = LoadModel::MassConvective;
        let rc = run(&mc, Integrator::Fast, 1e-8);
        for (a, b) in [
            (rm.responses.max_defl_m, rf.responses.max_defl_m),
            (rc.responses.max_defl_m, rf.responses.max_defl_m),
        ] {
            assert!((a - b).abs() / b < 0.01, "{name}: {a} vs {b}");
        }
        // the inertia of the walker is not nothing: the runs differ
        assert_ne!(rm.responses.max_defl_m, rf.responses.max_defl_m, "{name}");
    }
}

#[test]
fn repeated_runs_are_bit_identical() {
    for (_, m) in default_cases() {
        let d = Design::new(&m).unwrap();
        let a = d.run(&m.pedestrian);
        let b = Design::new(&m).unwrap().run(&m.pedestrian);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        for ((_, x), (_, y)) in a.responses.named().iter().zip(b.responses.named().iter()) {
            assert_eq!(x.to_bits(), y.to_bits());
        }
    }
}

#[test]
fn peak_is_converged_and_matches_the_reference_integrator() {
    for (name, m) in default_cases() {
        let d = Design::new(&m).unwrap();
        let base = d.run(&m.pedestrian);
        let tight = d.run_with(&m.pedestrian, Integrator::Fast, m.solver.rtol / 100.0);
        let rel = (base.responses.max_defl_m - tight.responses.max_defl_m).abs()
            / tight.responses.max_defl_m;
        assert!(
            rel < 1e-6,
            "{name}: tolerance/100 moved max_defl by {rel:e}"
        );
        let reference = d.run_with(&m.pedestrian, Integrator::Reference, TIGHT);
        let rel = (base.responses.max_defl_m - reference.responses.max_defl_m).abs()
            / reference.responses.max_defl_m;
        assert!(rel < 1e-6, "{name}: fast vs reference {rel:e}");
    }
}

#[test]
fn ideal_qzs_sags_under_the_walkers_weight() {
    // docs/model.md §2: at the ideal QZS point the support's force about its equilibrium is
    // cubic, P − S ≈ k3·Δ³ with k3 = n·k_h·cos θ0 / (2·L_bar²) (the tangent P′ expanded to
    // second order in s/L_bar). Quasi-statically the walker's weight W moves the support by
    // (W/k3)^(1/3) when it stands over it and the deck's middle by (W/(2·k3))^(1/3) when it
    // stands at mid-span (the deck's own bending is 1 % of that). The crossing must reach
    // those sags (5 % for the walker's transfer and the cubic's truncation) and not exceed
    // them by more than a dynamic amplification of 2.
    let m = default_qzs();
    let r = run(&m, Integrator::Fast, 1e-8);
    let d = Design::new(&m).unwrap();
    let st = &d.statics().left;
    let sup = &m.left;
    let k3 = f64::from(sup.bars) * st.k_h_n_per_m * sup.theta0_rad.cos()
        / (2.0 * sup.bar_length_m.powi(2));
    let w = m.pedestrian.mass_kg * m.bridge.gravity_m_per_s2;
    let stroke_static = (w / k3).cbrt();
    let defl_static = (w / (2.0 * k3)).cbrt();
    let (defl, stroke) = (r.responses.max_defl_m, r.responses.max_stroke_left_m);
    assert!(
        defl > 0.95 * defl_static && defl < 2.0 * defl_static,
        "max_defl {defl} against the quasi-static sag {defl_static}"
    );
    assert!(
        stroke > 0.95 * stroke_static && stroke < 2.0 * stroke_static,
        "max stroke {stroke} against the quasi-static stroke {stroke_static}"
    );
    assert!(r.responses.max_flex_m < 0.02 * r.responses.max_defl_m);
}

#[test]
fn a_transfer_ending_inside_a_step_matches_the_reference_integrator() {
    // docs/model.md §4: the envelope's second derivative jumps where the transfer ends and
    // where it begins again before exit; a transfer in seconds puts both inside steps
    // (also inside the crossing's last, shorter step). Step-length walkers run in
    // lockstep, constant-speed ones on the per-run scheme: both are held to the
    // reference, for the moving force and the moving mass, on supports where the
    // arrival on the support spring matters.
    let cases = [
        ("linear-490kN", linear(490.5e3, 19811.0)),
        ("qzs-0.85", qzs_beta(0.85, 30.0, 19811.0)),
        ("rigid", rigid()),
    ];
    for (name, mut m) in cases {
        m.pedestrian.transfer = qzs_solver::Transfer::Seconds(0.43);
        for lm in [LoadModel::Force, LoadModel::Mass] {
            for speed in [None, Some(1.4)] {
                let mut m = m.clone();
                m.pedestrian.load_model = lm;
                if let Some(v) = speed {
                    m.pedestrian.speed = qzs_solver::Speed::Constant(v);
                }
                let d = Design::new(&m).unwrap();
                for fp in [1.56, 1.95] {
                    let mut p = m.pedestrian.clone();
                    p.fp_hz = fp;
                    // The bound: 1e-6, but for a walker and their mass that arrive within a
                    // fraction of one step (the reaction then changes faster than the node
                    // quadratic follows: 2.4e-6 on the linear springs).
                    let mut bound = 1e-6;
                    if fp > 1.9 && speed.is_none() {
                        // This one begins its departure inside the crossing's last step: a
                        // transfer shorter than a step, corrected in every step it touches.
                        let (h, t_cross) = (1.0 / (16.0 * fp), 50.0 / (0.75 * fp));
                        let h_last = t_cross - (t_cross / h).floor() * h;
                        assert!(h_last > 0.1 * h, "pick another f_p: last step {h_last} s");
                        p.transfer = qzs_solver::Transfer::Seconds(0.5 * h_last);
                        if lm == LoadModel::Mass {
                            bound = 5e-6;
                        }
                    }
                    let fast = d.run_many(std::slice::from_ref(&p)).pop().unwrap();
                    let reference = d.run_with(&p, Integrator::Reference, TIGHT);
                    let rel = (fast.responses.max_defl_m - reference.responses.max_defl_m).abs()
                        / reference.responses.max_defl_m;
                    assert!(
                        rel < bound,
                        "{name} {lm:?} speed {speed:?} f_p {fp}: fast vs reference {rel:e}"
                    );
                }
            }
        }
    }
}

/// At 8 steps per period the step of the lowest pacing frequencies spans about one period
/// of the highest mode. The walker's reaction carries that mode's ringing (rung by the
/// step arrival at the elastic support); interpolated through the step's three nodes it
/// aliases into a steady force on the slow modes (peak errors of 3e-5 on these designs
/// before the ringing was split off and integrated exactly).
#[test]
fn coarse_steps_resonant_with_the_highest_mode_keep_the_peak_under_a_moving_mass() {
    let cases = [
        ("qzs-0.85", qzs_beta(0.85, 30.0, 19811.0), [1.5, 1.56, 1.62]),
        ("linear-490kN", linear(490.5e3, 19811.0), [1.86, 1.98, 2.22]),
    ];
    for (name, mut m, fps) in cases {
        m.solver.rtol = 1.6e-6; // 8 steps per period
        for fp in fps {
            m.pedestrian.fp_hz = fp;
            let fast = run(&m, Integrator::Fast, m.solver.rtol)
                .responses
                .max_defl_m;
            let reference = run(&m, Integrator::Reference, 1e-11).responses.max_defl_m;
            let err = (fast - reference).abs() / reference;
            assert!(
                err < 2e-6,
                "{name} at {fp} Hz: {fast} vs {reference} ({err:.2e})"
            );
        }
    }
    // The convective mass runs in the per-run scheme, which splits the ringing alike.
    let mut m = qzs_beta(0.85, 30.0, 19811.0);
    m.solver.rtol = 1.6e-6;
    m.pedestrian.load_model = LoadModel::MassConvective;
    m.pedestrian.fp_hz = 1.56;
    let fast = run(&m, Integrator::Fast, m.solver.rtol)
        .responses
        .max_defl_m;
    let reference = run(&m, Integrator::Reference, 1e-11).responses.max_defl_m;
    let err = (fast - reference).abs() / reference;
    assert!(err < 2e-6, "convective: {fast} vs {reference} ({err:.2e})");
}

/// The scheme keeps its order where a strongly nonlinear support meets the moving mass:
/// the walker's reaction moves the support ends within a step, and remainders taken at
/// nodes that had not yet felt it left an O(h²) error of the whole scheme (at 90 steps
/// per period 1.3e-7 of the peak and 5.5e-8 of the RMS on this design, 1.6e-5 of the
/// peak at the default 16). With the reaction predicted at the nodes the error there is
/// of the order of the reference's own.
#[test]
fn a_stiff_nonlinear_support_under_the_moving_mass_converges_at_the_schemes_order() {
    let mut m = qzs_beta(0.7, 5.0, 0.0);
    m.pedestrian.fp_hz = 2.22;
    for model in [LoadModel::Mass, LoadModel::MassConvective] {
        m.pedestrian.load_model = model;
        let reference = run(&m, Integrator::Reference, 1e-11).responses;
        let fast = run(&m, Integrator::Fast, 1e-10).responses;
        for (name, f, r) in [
            ("max_defl_m", fast.max_defl_m, reference.max_defl_m),
            ("rms_defl_m", fast.rms_defl_m, reference.rms_defl_m),
        ] {
            let err = (f - r).abs() / r;
            assert!(err < 1e-8, "{model:?} {name}: {f} vs {r} ({err:.2e})");
        }
    }
}
