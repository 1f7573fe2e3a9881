//! Criterion benchmarks of the solver on the shared test models: one run of each
//! default case at f_p = 2 Hz, and the per-design setup (statics, modal basis,
//! eigen-decomposition, mode-shape table). `qzs bench` prints the 51-frequency figure.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use qzs_solver::test_models::default_cases;
use qzs_solver::Design;
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("run");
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
