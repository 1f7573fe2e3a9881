//! The lockstep kernel against itself and against the per-run scheme: a batch gives the
//! bits of its runs alone, in any order and grouping; the kernel and the per-run fast
//! scheme (the same mathematics written for one run) agree to rounding, also where the
//! highest modes ring, a stroke limit stops a run or lanes differ in harmonics and load
//! model; runs the kernel cannot take fall back in place; error control reports the
//! results of the counts it names.
//!
//! These are integration tests, not unit tests of the kernel's module: a unit test that
//! reaches the kernel compiles all its copies again into the crate's test binary
//! (docs/testing.md, "Build time").

use qzs_solver::test_models::{bench_pacing_hz, default_cases, default_qzs};
use qzs_solver::{Design, LoadModel};

/// 11 pacing frequencies: a full block of lanes and a padded one.
const FPS: [f64; 11] = [1.5, 1.65, 1.8, 1.95, 2.0, 2.1, 2.25, 2.4, 2.55, 2.7, 3.0];

/// Step counts per period the batch tests run at: the coarsest and a fine one.
const COUNTS: [usize; 2] = [5, 16];

/// One run alone through the lockstep kernel at `mm` steps per period.
fn alone(d: &Design, p: &qzs_solver::Pedestrian, mm: usize) -> qzs_solver::RunResult {
    d.run_at(std::slice::from_ref(p), mm).pop().unwrap()
}

#[test]
fn a_batch_gives_the_bits_of_single_runs() {
    for ((name, m), mm) in default_cases().into_iter().zip(COUNTS.into_iter().cycle()) {
        let d = Design::new(&m).unwrap();
        let peds = m.pedestrians_at(&FPS);
        let batch = d.run_at(&peds, mm);
        // The same runs in another order and grouping.
        let mut rev = peds.clone();
        rev.reverse();
        let batch_rev = d.run_at(&rev, mm);
        for (i, p) in peds.iter().enumerate() {
            let single = alone(&d, p, mm);
            let other = &batch_rev[peds.len() - 1 - i];
            for r in [&batch[i], other] {
                assert_eq!(r.status, single.status, "{name} {}", p.fp_hz);
                for ((k, a), (_, b)) in r
                    .responses
                    .named()
                    .iter()
                    .zip(single.responses.named().iter())
                {
                    assert_eq!(
                        a.to_bits(),
                        b.to_bits(),
                        "{name} f_p {} {k}: {a} vs {b}",
                        p.fp_hz
                    );
                }
            }
        }
    }
}

#[test]
fn lockstep_matches_the_single_run_scheme() {
    // The per-run fast integrator (the same mathematics, written for one run), on the
    // default cases and on walkers with a short and a long transfer, the study's sudden
    // one, phases and fewer harmonics: every response agrees.
    let mut cases = default_cases();
    let mut ramped = default_qzs();
    ramped.pedestrian.transfer = qzs_solver::model::Transfer::Seconds(1.5);
    ramped.pedestrian.harmonics = 3;
    ramped.pedestrian.phases_rad = vec![0.3, -1.2, 2.0];
    cases.push(("qzs-ramped-phased", ramped));
    let mut short = qzs_solver::test_models::linear(490.5e3, 19811.0);
    short.pedestrian.transfer = qzs_solver::model::Transfer::Seconds(0.05);
    cases.push(("linear-short-transfer", short));
    let mut sudden = qzs_solver::test_models::qzs_beta(0.85, 30.0, 0.0);
    sudden.pedestrian.transfer = qzs_solver::model::Transfer::Seconds(0.0);
    cases.push(("qzs-sudden", sudden));
    let mut lin = qzs_solver::test_models::linear(490.5e3, 19811.0);
    lin.pedestrian.harmonics = 1;
    lin.pedestrian.tail_s = 0.7;
    cases.push(("linear-1-harmonic", lin));
    // Each at the fewest steps per period (qzs_solver::design::MIN_STEPS_PER_PERIOD), where
    // the highest modes ring, and at a fine count.
    for ((name, m), mm) in cases
        .into_iter()
        .flat_map(|c| COUNTS.into_iter().map(move |mm| (c.clone(), mm)))
    {
        let d = Design::new(&m).unwrap();
        for p in m.pedestrians_at(&[1.5, 2.0, 2.07, 3.0]) {
            let a = alone(&d, &p, mm);
            let b = d.run_single_at(&p, mm);
            assert_eq!(a.status, b.status);
            let r = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-300);
            // The same mathematics, and every response taken from the same samples
            // (peaks between them by the same interpolants): only the order of the sums
            // differs, and where a peak is searched (every step there, near peaks here).
            for ((n, x), (_, y)) in a.responses.named().into_iter().zip(b.responses.named()) {
                let tol = if n == "t_at_max_s" { 1e-6 } else { 1e-8 };
                assert!(
                    r(x, y) < tol || x == y,
                    "{name} {mm} steps {}: {n} {x} vs {y}",
                    p.fp_hz
                );
            }
        }
    }
}

#[test]
fn the_ringing_split_gives_the_single_run_result() {
    // At 8 steps per period the highest mode rings in every lane: the lockstep kernel
    // and the per-run scheme split it off alike (their sums run in other orders).
    for (name, m) in default_cases() {
        let d = Design::new(&m).unwrap();
        for p in m.pedestrians_at(&[1.5, 1.56, 2.07, 2.6]) {
            let (a, b) = (alone(&d, &p, 8), d.run_single_at(&p, 8));
            let (x, y) = (a.responses.max_defl_m, b.responses.max_defl_m);
            assert!((x - y).abs() < 1e-9 * y, "{name} {}: {x} vs {y}", p.fp_hz);
        }
    }
}

#[test]
fn a_stroke_limit_stops_the_run_as_in_the_single_run_scheme() {
    let mut m = qzs_solver::test_models::linear(490.5e3, 19811.0);
    m.left.stroke_limit_m = Some(1.5e-3);
    m.right.stroke_limit_m = Some(1.5e-3);
    let d = Design::new(&m).unwrap();
    for p in m.pedestrians_at(&[1.6, 2.0, 2.6]) {
        let a = d.run(&p);
        let b = d.run_single_scheme(&p);
        assert_eq!(a.status, qzs_solver::Status::StrokeExceeded, "{a:?}");
        assert_eq!(a.status, b.status);
        let msg = a.error.as_deref().unwrap();
        assert!(msg.contains("stroke limit 0.001500 m"), "{msg}");
        // Both stop at the same step end (same steps, same states to rounding).
        assert_eq!(
            msg.rsplit("t = ").next(),
            b.error.as_deref().unwrap().rsplit("t = ").next()
        );
    }
}

#[test]
fn lanes_with_different_harmonics_share_a_block() {
    let m = default_qzs();
    let d = Design::new(&m).unwrap();
    let mut peds = m.pedestrians_at(&[1.7, 1.9, 2.1, 2.3, 2.5]);
    peds[1].harmonics = 1;
    peds[3].harmonics = 0;
    peds[4].phases_rad = vec![0.5, 0.0, 0.0, 1.0];
    let batch = d.run_at(&peds, 8);
    for (i, p) in peds.iter().enumerate() {
        assert_eq!(format!("{:?}", batch[i]), format!("{:?}", alone(&d, p, 8)));
        let b = d.run_single_at(p, 8);
        let (x, y) = (batch[i].responses.max_defl_m, b.responses.max_defl_m);
        assert!((x - y).abs() < 1e-8 * y, "{i}: {x} vs {y}");
    }
}

#[test]
fn mixed_load_models_and_a_stopped_lane_do_not_disturb_the_others() {
    let m = default_qzs();
    let d = Design::new(&m).unwrap();
    let mut peds = m.pedestrians_at(&[1.8, 2.0, 2.2, 2.4]);
    peds[1].load_model = LoadModel::Force;
    // A very heavy walker drives the ideal QZS support out of its geometric range.
    peds[2].mass_kg = 40_000.0;
    let batch = d.run_at(&peds, 6);
    assert_eq!(
        batch[2].status,
        qzs_solver::Status::Diverged,
        "{:?}",
        batch[2]
    );
    for (i, p) in peds.iter().enumerate() {
        let single = alone(&d, p, 6);
        assert_eq!(format!("{:?}", batch[i]), format!("{single:?}"));
    }
    assert_eq!(batch[0].status, qzs_solver::Status::Ok);
    assert_ne!(batch[0].responses.max_defl_m, batch[1].responses.max_defl_m);
}

/// Walkers that step on and off at once (τ = 0) and over a step share no block with the
/// others: the kernel restarts a sudden departure's tail for a whole block, and once ran a
/// τ = 0 lane of a mixed block with the load still on at T.
#[test]
fn sudden_and_gradual_transfers_in_one_batch_give_the_bits_of_single_runs() {
    let m = default_qzs();
    let d = Design::new(&m).unwrap();
    let mut peds = m.pedestrians_at(&FPS);
    for (i, p) in peds.iter_mut().enumerate() {
        if i % 3 == 1 {
            p.transfer = qzs_solver::Transfer::Seconds(0.0);
        }
    }
    for mm in COUNTS {
        let batch = d.run_at(&peds, mm);
        for (i, p) in peds.iter().enumerate() {
            let single = alone(&d, p, mm);
            assert_eq!(
                format!("{:?}", batch[i]),
                format!("{single:?}"),
                "f_p {} transfer {:?} at {mm} steps",
                p.fp_hz,
                p.transfer
            );
        }
    }
}

#[test]
fn runs_the_kernel_cannot_take_fall_back_in_place() {
    // 0.5 Hz needs more steps per period than the table's 16; a constant speed and
    // the convective model do not run in lockstep either. The batch keeps its order.
    let m = default_qzs();
    let d = Design::new(&m).unwrap();
    let mut peds = m.pedestrians_at(&[0.5, 2.0, 2.2, 2.4]);
    peds[2].speed = qzs_solver::model::Speed::Constant(1.4);
    peds[3].load_model = LoadModel::MassConvective;
    let batch = d.run_at(&peds, 16);
    for (i, p) in peds.iter().enumerate() {
        assert_eq!(
            format!("{:?}", batch[i]),
            format!("{:?}", alone(&d, p, 16)),
            "{i}"
        );
        assert_eq!(batch[i].status, qzs_solver::Status::Ok, "{i}");
    }
    let single = d.run_single_at(&peds[0], 16);
    assert_eq!(format!("{:?}", batch[0]), format!("{single:?}"));
    assert!((batch[2].speed_m_per_s - 1.4).abs() < 1e-12);
}

/// Every run reports the results of `run_at` of it alone at the count it names, bit
/// for bit, with an estimate within the tolerance, and its count is one of the pair
/// the plan starts at or finer.
#[test]
fn verified_runs_are_the_runs_at_their_count() {
    let m = default_qzs();
    let d = Design::new(&m).unwrap();
    let peds = m.pedestrians_at(&bench_pacing_hz());
    let plan = d.plan(&peds);
    let got = d.run_planned(&peds, &plan);
    for (g, p) in got.iter().zip(&peds) {
        let a = g.accuracy.unwrap();
        assert!(a.met && a.est_rel_err <= m.solver.rtol, "{a:?}");
        assert!(a.steps_per_period >= plan.accuracy.steps_per_period);
        let alone = d.run_at(std::slice::from_ref(p), a.steps_per_period as usize);
        assert_eq!(g.responses, alone[0].responses);
    }
}
