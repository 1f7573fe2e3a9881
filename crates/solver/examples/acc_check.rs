//! Exploratory: the fast scheme's acceleration responses against the reference integrator.
use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel, Model};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let modes: Vec<usize> = args
        .get(1)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![4, 12]);
    let fps: Vec<f64> = args
        .get(2)
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1.5, 2.0, 2.49, 3.0]);
    let rt: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(1e-11);
    let steps: Option<usize> = args.get(4).map(|s| s.parse().unwrap());
    let cases: Vec<(&str, Model)> = vec![
        ("default", default_qzs()),
        ("linear", linear(490.5e3, 19811.0)),
        ("qzs0.85", qzs_beta(0.85, 30.0, 0.0)),
    ];
    for (name, base) in cases {
        for lm in [LoadModel::Force, LoadModel::Mass] {
            for &n in &modes {
                let mut m = base.clone();
                m.pedestrian.load_model = lm;
                m.solver.modes = n;
                let d = Design::new(&m).unwrap();
                for &fp in &fps {
                    let mut p = m.pedestrian.clone();
                    p.fp_hz = fp;
                    let t0 = std::time::Instant::now();
                    let f = match steps {
                        Some(m) => d.run_with(
                            &p,
                            Integrator::Fast,
                            qzs_solver::rtol_for_steps_per_period(m),
                        ),
                        None => d.run(&p),
                    };
                    let r = d.run_with(&p, Integrator::Reference, rt);
                    let e = |a: f64, b: f64| (a - b) / b;
                    println!(
                        "{name:8} {lm:?} N={n:2} fp={fp:.2} acc {:.6} err {:+.2e}  mtvv {:.6} err {:+.2e}  rmsacc err {:+.2e}  defl err {:+.2e} flex {:+.2e} stroke {:+.2e} force {:+.2e} rmsd {:+.2e} ({:.1}s)",
                        r.responses.max_acc_m_s2,
                        e(f.responses.max_acc_m_s2, r.responses.max_acc_m_s2),
                        r.responses.mtvv_acc_m_s2,
                        e(f.responses.mtvv_acc_m_s2, r.responses.mtvv_acc_m_s2),
                        e(f.responses.rms_acc_m_s2, r.responses.rms_acc_m_s2),
                        e(f.responses.max_defl_m, r.responses.max_defl_m),
                        e(f.responses.max_flex_m, r.responses.max_flex_m),
                        e(f.responses.max_stroke_left_m, r.responses.max_stroke_left_m),
                        e(f.responses.max_support_force_left_n, r.responses.max_support_force_left_n),
                        e(f.responses.rms_defl_m, r.responses.rms_defl_m),
                        t0.elapsed().as_secs_f64()
                    );
                }
            }
        }
    }
}
