//! Exploratory: fast vs reference peak deflection for a range of transfer times.
use qzs_solver::test_models::*;
use qzs_solver::{Design, Integrator, LoadModel, Speed, Transfer};
fn main() {
    for speed in [None, Some(1.4)] {
        for lm in [LoadModel::Force, LoadModel::Mass] {
            for tau in [None, Some(0.0), Some(0.05), Some(0.1), Some(0.2), Some(0.43), Some(1.0)] {
                let mut m = linear(490.5e3, 19811.0);
                m.pedestrian.load_model = lm;
                if let Some(v) = speed { m.pedestrian.speed = Speed::Constant(v); }
                m.pedestrian.transfer = match tau { None => Transfer::Step, Some(t) => Transfer::Seconds(t) };
                let d = Design::new(&m).unwrap();
                let mut p = m.pedestrian.clone();
                p.fp_hz = 1.95;
                let f = d.run(&p);
                let r = d.run_with(&p, Integrator::Reference, 1e-11);
                let e = |a: f64, b: f64| (a - b) / b;
                println!("speed {speed:?} {lm:?} tau {tau:?}: defl {:+.2e} acc {:+.2e} stroke {:+.2e}", e(f.responses.max_defl_m, r.responses.max_defl_m), e(f.responses.max_acc_m_s2, r.responses.max_acc_m_s2), e(f.responses.max_stroke_left_m, r.responses.max_stroke_left_m));
            }
        }
    }
}
