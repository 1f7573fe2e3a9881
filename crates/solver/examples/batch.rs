//! Runs the default design's 51 pacing frequencies (`Design::run_many`, per-design setup
//! included) a given number of times, for profilers and instruction counters: wall time
//! on a shared machine is too noisy to compare kernel changes of a few per cent, an
//! instruction count is not (`scripts/count-instructions.sh` takes the difference of two
//! counts, so start-up and the first setup cancel).
//!
//! ```text
//! cargo run --release -p qzs-solver --example batch -- [REPEATS] [STEPS_PER_PERIOD]
//! ```
//! Prints the sum of the runs' `max_defl_m` to every digit, so that two builds can be
//! checked for the same results as well.

use qzs_solver::test_models::bench_pacing_hz;
use qzs_solver::{rtol_for_steps_per_period, Design, Model};

fn main() {
    let mut args = std::env::args().skip(1);
    let mut num = |name: &str, default: usize| -> usize {
        args.next().map_or(default, |s| {
            s.parse()
                .unwrap_or_else(|_| panic!("{name}: not a whole number: {s}"))
        })
    };
    let repeats = num("REPEATS", 1);
    let steps = num("STEPS_PER_PERIOD", 16);
    let mut model = Model::default();
    model.solver.rtol = rtol_for_steps_per_period(steps);
    let peds = model.pedestrians_at(&bench_pacing_hz());
    let mut sum = 0.0;
    for _ in 0..repeats {
        let design = Design::new(&model).expect("the default design builds");
        for r in design.run_many(&peds) {
            sum += r.responses.max_defl_m;
        }
    }
    println!("{sum:?}");
}
