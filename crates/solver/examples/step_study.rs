//! Peak error of the fast scheme against the reference integrator, per tolerance, on the
//! default cases at the bench's 51 pacing frequencies: how the step count per pacing
//! period (`solver.rtol`) was chosen, and where the error comes from.
//!
//! ```text
//! cargo run --release -p qzs-solver --example step_study -- [--rtol 1e-7,1.6e-6]
//!     [--case NAME] [--modes N] [--transfer SECONDS] [--speed M_PER_S] [--force] [--per-fp]
//! ```
//! rtol 1e-7, 3.3e-7, 6.5e-7 and 1.6e-6 mean 16, 12, 10 and 8 steps per period.

use qzs_solver::test_models::{bench_pacing_hz, default_cases};
use qzs_solver::{Design, Integrator, LoadModel, Speed};

fn main() {
    let mut rtols = vec![1e-7];
    let (mut case, mut modes, mut ramp, mut speed) = (None, None, None, None);
    let (mut force, mut per_fp) = (false, false);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        let num = |s: String| -> f64 { s.parse().unwrap_or_else(|_| panic!("not a number: {s}")) };
        match a.as_str() {
            "--rtol" => rtols = val().split(',').map(|s| num(s.to_string())).collect(),
            "--case" => case = Some(val()),
            "--modes" => modes = Some(num(val()) as usize),
            "--transfer" => ramp = Some(num(val())),
            "--speed" => speed = Some(num(val())),
            "--force" => force = true,
            "--per-fp" => per_fp = true,
            _ => panic!("unknown argument {a}"),
        }
    }
    let fps = bench_pacing_hz();
    for (name, mut model) in default_cases() {
        if case.as_deref().is_some_and(|c| c != name) {
            continue;
        }
        if let Some(n) = modes {
            model.solver.modes = n;
        }
        if let Some(r) = ramp {
            model.pedestrian.transfer = qzs_solver::Transfer::Seconds(r);
        }
        if let Some(v) = speed {
            model.pedestrian.speed = Speed::Constant(v);
        }
        if force {
            model.pedestrian.load_model = LoadModel::Force;
        }
        let peds = model.pedestrians_at(&fps);
        let d = Design::new(&model).expect("a valid default case");
        let refs: Vec<f64> = peds
            .iter()
            .map(|p| {
                d.run_with(p, Integrator::Reference, 1e-11)
                    .responses
                    .max_defl_m
            })
            .collect();
        for &rtol in &rtols {
            let mut m = model.clone();
            m.solver.rtol = rtol;
            let runs = Design::new(&m)
                .expect("a valid default case")
                .run_many(&peds);
            let errs: Vec<f64> = runs
                .iter()
                .zip(&refs)
                .map(|(r, x)| (r.responses.max_defl_m - x).abs() / x)
                .collect();
            let (k, worst) =
                errs.iter()
                    .enumerate()
                    .fold((0, 0.0f64), |a, (k, &e)| if e > a.1 { (k, e) } else { a });
            println!(
                "{name:14} rtol {rtol:8.1e}  worst peak error {worst:.2e} at f_p {:.2} Hz (peak at t = {:.2} s)",
                fps[k], runs[k].responses.t_at_max_s
            );
            if per_fp {
                for ((f, e), r) in fps.iter().zip(&errs).zip(&runs) {
                    println!(
                        "    f_p {f:.2}  error {e:.2e}  t_at_max {:.3} s",
                        r.responses.t_at_max_s
                    );
                }
            }
        }
    }
}
