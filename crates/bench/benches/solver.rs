//! Criterion benchmarks of the solver on the shared test models: the 51 pacing
//! frequencies 1.5, 1.53, … 3.0 Hz of each default case (integrated in lockstep, as the
//! sweep and the optimizer run them), one single run at f_p = 2 Hz (as `qzs simulate`
//! runs it), and the per-design setup (statics, modal basis, eigen-decomposition,
//! mode-shape tables). `qzs bench` prints the 51-frequency figure with its error.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use qzs_solver::test_models::{bench_pacing_hz, default_cases};
use qzs_solver::Design;
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("run51");
    g.throughput(Throughput::Elements(51));
    g.sample_size(20);
    for (name, model) in default_cases() {
        let design = Design::new(&model).expect("valid model");
        let peds = model.pedestrians_at(&bench_pacing_hz());
        g.bench_function(name, |b| {
            b.iter(|| black_box(design.run_many(black_box(&peds))))
        });
    }
    g.finish();
    let mut g = c.benchmark_group("single");
    g.throughput(Throughput::Elements(1));
    g.sample_size(20);
    for (name, model) in default_cases() {
        let design = Design::new(&model).expect("valid model");
        g.bench_function(name, |b| {
            b.iter(|| black_box(design.run(black_box(&model.pedestrian))))
        });
    }
    g.finish();
}

fn setup(c: &mut Criterion) {
    let mut g = c.benchmark_group("design");
    g.sample_size(20);
    for (name, model) in default_cases() {
        g.bench_function(name, |b| {
            b.iter(|| black_box(Design::new(black_box(&model)).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, runs, setup);
criterion_main!(benches);
