//! On the footbridge with a reduced budget, the search's best is feasible and
//! at least as good as the best feasible point of a coarse grid over the same bounds.
//!
//! The budget is the issue's (population 12, 10 generations) with the default
//! DE/rand/1/bin; the optimum sits on three active limits (λ and k_h at their
//! upper bounds, β_s at 0.7), which the bounded local step has to reach.

use qzs_job::Job;
use qzs_optimize::bridge::BridgeProblem;
use qzs_optimize::config::OptimizeConfig;
use qzs_optimize::search::{run_search, Identity, SearchSpec};
use qzs_optimize::{Evaluation, Problem};
use std::ops::ControlFlow;

const JOB: &str = r#"
[pedestrian]
load_model = "force"
[solver]
modes = 4
[optimize]
population = 12
generations = 10
seed = 1
strategy = "rand/1/bin"
fp_hz = { from = 1.5, to = 3.0, count = 4 }
local_max_evaluations = 200
[optimize.variables]
"support.theta0_deg" = [5.0, 60.0]
"support.k_h_n_per_m" = [1.0e5, 2.0e6]
"support.lambda_n_s_per_m" = [0.0, 5.0e4]
[optimize.constraints]
beta_s = [0.7, 1.0]
"#;

fn lin(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

#[test]
fn reduced_search_beats_a_coarse_grid_and_is_feasible() {
    let job = Job::parse(JOB, &[]).unwrap();
    let config = OptimizeConfig::parse(job.optimize_table()).unwrap();
    let problem = BridgeProblem::new(job.clone(), config.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let spec = SearchSpec {
        dir: dir.path().to_path_buf(),
        de: config.de.clone(),
        local: config.local.clone(),
        identity: Identity {
            job_hash: job.hash(),
            settings: config.fingerprint(),
            problem: "bridge".into(),
        },
        metadata: vec![],
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let lock = qzs_optimize::lock_folder(&spec.dir).unwrap();
    let outcome = pool
        .install(|| run_search(&problem, &spec, &lock, &mut |_| ControlFlow::Continue(())))
        .unwrap();
    let best = outcome.best;
    assert!(best.eval.feasible, "{best:?}");
    let beta = best.eval.derived[2];
    assert!((0.7..=1.0).contains(&beta), "β_s = {beta}");

    // The grid: 4 × 4 × 3 over (θ0, k_h, λ); since the β_s window is a thin band of that box,
    // also 4 × 3 × 3 over (θ0, β_s, λ) mapped to k_h = β_s·k_h,QZSS(θ0) inside the k_h bounds.
    let s_n = 500.0 * 50.0 * 9.81 / 2.0;
    let k_qzss = |theta_deg: f64| {
        let t = theta_deg.to_radians();
        s_n / (3.0 * 0.5 * t.sin() * (1.0 - t.cos()))
    };
    let mut points = Vec::new();
    for th in lin(5.0, 60.0, 4) {
        for l in lin(0.0, 5.0e4, 3) {
            for kh in lin(1.0e5, 2.0e6, 4) {
                points.push(vec![th, kh, l]);
            }
            for b in [0.7, 0.8, 0.9] {
                let kh = b * k_qzss(th);
                if (1.0e5..=2.0e6).contains(&kh) {
                    points.push(vec![th, kh, l]);
                }
            }
        }
    }
    let evals: Vec<Evaluation> =
        pool.install(|| qzs_optimize::evolution::evaluate_all(&points, |x| problem.evaluate(x)));
    let grid_best = evals
        .iter()
        .filter(|e| e.feasible)
        .map(|e| e.objective)
        .fold(f64::INFINITY, f64::min);
    assert!(grid_best.is_finite(), "the grid has feasible points");
    assert!(
        best.eval.objective <= grid_best,
        "search best {} vs grid best {grid_best}",
        best.eval.objective
    );
    assert_eq!(problem.dim(), 3);
}
