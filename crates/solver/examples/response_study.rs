//! Which response sets a design's step count: for six designs of the default grid's range
//! and the fixed counts 16 … 128 per pacing period, the worst ratio over 17 pacing
//! frequencies of each response's true error (against the reference at rtol 1e-11) to
//! what rtol 1e-6 allows it (the accelerations 1e-4), moving mass.
//!
//! ```text
//! cargo run --release -p qzs-solver --example response_study
//! ```
//! A ratio above 1 at a count means error control must go finer for that response there
//! (docs/benchmarks.md, "What limits it").

use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel};

fn main() {
    let rtol = 1e-6;
    let band: Vec<f64> = bench_pacing_hz().into_iter().step_by(3).collect();
    let cases = vec![
        ("default (β_s 1, θ0 42.5°, λ 19 811)", default_qzs()),
        ("β_s 0.98, θ0 45°, λ 19 811", qzs_beta(0.98, 45.0, 19811.0)),
        ("β_s 0.9, θ0 30°, λ 0", qzs_beta(0.9, 30.0, 0.0)),
        ("β_s 0.8, θ0 40°, λ 0", qzs_beta(0.8, 40.0, 0.0)),
        ("β_s 0.7, θ0 5°, λ 0", qzs_beta(0.7, 5.0, 0.0)),
        ("rigid", rigid()),
    ];
    for (name, mut m) in cases {
        m.pedestrian.load_model = LoadModel::Mass;
        let peds = m.pedestrians_at(&band);
        let d = Design::new(&m).unwrap();
        let refs: Vec<_> = peds
            .iter()
            .map(|p| d.run_with(p, Integrator::Reference, 1e-11))
            .collect();
        println!("== {name}");
        for steps in [16, 24, 32, 48, 64, 96, 128] {
            let runs = d.run_at(&peds, steps);
            let names = refs[0].responses.named().map(|(n, _)| n);
            let mut worst = vec![0.0f64; names.len()];
            for (r, f) in refs.iter().zip(&runs) {
                let pairs = r.responses.named().into_iter().zip(f.responses.named());
                for (k, ((n, y), (_, x))) in pairs.enumerate() {
                    let allowed = if n.contains("acc") {
                        100.0 * rtol
                    } else {
                        rtol
                    };
                    let e = if x == y { 0.0 } else { (x - y).abs() / y.abs() };
                    worst[k] = worst[k].max(e / allowed);
                }
            }
            let cols: Vec<String> = names
                .iter()
                .zip(&worst)
                .filter(|(n, _)| **n != "t_at_max_s")
                .map(|(n, w)| format!("{n} {w:.2e}"))
                .collect();
            println!("M {steps:3}: {}", cols.join(", "));
        }
    }
}
