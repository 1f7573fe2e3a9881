//! Every response of the default cases at 51 pacing frequencies (moving mass and moving
//! force) as bits, one run a line: a kernel change that must not move results is checked
//! by diffing this output before and after it.
//!
//! `cargo run --release -p qzs-solver --example response_bits > before.txt`
use qzs_solver::test_models::{bench_pacing_hz, default_cases};
use qzs_solver::{Design, LoadModel};

fn main() {
    let fps = bench_pacing_hz();
    for (name, mut model) in default_cases() {
        for lm in [LoadModel::Mass, LoadModel::Force] {
            model.pedestrian.load_model = lm;
            let peds = model.pedestrians_at(&fps);
            let d = Design::new(&model).unwrap();
            for (f, r) in fps.iter().zip(d.run_many(&peds)) {
                let x = &r.responses;
                let v = [
                    x.max_defl_m,
                    x.t_at_max_s,
                    x.max_flex_m,
                    x.max_acc_m_s2,
                    x.rms_defl_m,
                    x.rms_acc_m_s2,
                    x.max_stroke_left_m,
                    x.max_stroke_right_m,
                    x.max_support_force_left_n,
                    x.max_support_force_right_n,
                ];
                let bits: Vec<String> = v.iter().map(|y| format!("{:016x}", y.to_bits())).collect();
                println!("{name} {lm:?} {f:.2} {:?} {}", r.status, bits.join(" "));
            }
        }
    }
}
