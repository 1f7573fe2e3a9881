//! Every response of the default cases at 51 pacing frequencies (moving mass and moving
//! force, in lockstep), and of some runs of the per-run scheme (constant speed, the
//! convective mass) and with an entry ramp, as bits, one run a line: a kernel change that
//! must not move results is checked by diffing this output before and after it.
//!
//! `cargo run --release -p qzs-solver --example response_bits > before.txt`
use qzs_solver::test_models::{bench_pacing_hz, default_cases};
use qzs_solver::{Design, LoadModel, Model, RunResult, Speed};

fn main() {
    let fps = bench_pacing_hz();
    for (name, mut model) in default_cases() {
        for lm in [LoadModel::Mass, LoadModel::Force] {
            model.pedestrian.load_model = lm;
            print_runs(&format!("{name} {lm:?}"), &model, &fps);
        }
        // The per-run scheme, and lockstep with a transfer ending inside a step.
        let few = [1.5, 1.83, 2.2, 2.71, 3.0];
        let mut m = model.clone();
        m.pedestrian.load_model = LoadModel::Mass;
        m.pedestrian.speed = Speed::Constant(1.37);
        print_runs(&format!("{name} constant-speed"), &m, &few);
        m.pedestrian.load_model = LoadModel::MassConvective;
        print_runs(&format!("{name} convective"), &m, &few);
        let mut m = model.clone();
        m.pedestrian.load_model = LoadModel::Mass;
        m.pedestrian.transfer = qzs_solver::Transfer::Seconds(0.43);
        print_runs(&format!("{name} transfer"), &m, &few);
    }
}

fn print_runs(label: &str, model: &Model, fps: &[f64]) {
    let peds = model.pedestrians_at(fps);
    let d = Design::new(model).unwrap();
    for (f, r) in fps.iter().zip(d.run_many(&peds)) {
        print_bits(label, *f, &r);
    }
}

fn print_bits(label: &str, f: f64, r: &RunResult) {
    let x = &r.responses;
    let v = [
        x.max_defl_m,
        x.t_at_max_s,
        x.max_flex_m,
        x.max_acc_m_s2,
        x.mtvv_acc_m_s2,
        x.rms_defl_m,
        x.rms_acc_m_s2,
        x.max_stroke_left_m,
        x.max_stroke_right_m,
        x.max_support_force_left_n,
        x.max_support_force_right_n,
    ];
    let bits: Vec<String> = v.iter().map(|y| format!("{:016x}", y.to_bits())).collect();
    println!("{label} {f:.2} {:?} {}", r.status, bits.join(" "));
}
