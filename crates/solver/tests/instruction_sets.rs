//! Every instruction set of the lockstep kernel gives the same bits: the baseline, AVX2
//! and (where the CPU has it) AVX-512, the default. On a CPU without AVX-512 that kernel
//! cannot run here, and the test says so rather than pass as if it had compared it.
//!
//! The kernel is chosen per process ([`qzs_solver::limit_instruction_set`], as `qzs bench`
//! and `QZS_MAX_ISA` choose it), so this test has a binary of its own: no other test runs
//! while it switches. The frequencies are the bench's, which run in lockstep at every
//! step count of the ladder in every default case (the unit test
//! `every_bench_frequency_runs_in_lockstep_at_every_ladder_count`), so every run here
//! goes through the kernel.

use qzs_solver::test_models::{bench_pacing_hz, default_cases};
use qzs_solver::{
    instruction_set, limit_instruction_set, Design, InstructionSet, RunResult, Status, STEP_LADDER,
};

/// Whether this CPU has `isa` (the baseline always).
fn has_set(isa: InstructionSet) -> bool {
    match isa {
        InstructionSet::Baseline => true,
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx2 => std::is_x86_feature_detected!("avx2"),
        #[cfg(target_arch = "x86_64")]
        InstructionSet::Avx512 => std::is_x86_feature_detected!("avx512f"),
        #[cfg(not(target_arch = "x86_64"))]
        _ => false,
    }
}

#[test]
fn every_instruction_set_gives_the_same_bits() {
    for isa in [InstructionSet::Avx512, InstructionSet::Avx2] {
        if !has_set(isa) {
            eprintln!(
                "every_instruction_set_gives_the_same_bits: no {} on this CPU, its kernel is \
                 not compared",
                isa.name()
            );
        }
    }
    for (name, m) in default_cases() {
        let d = Design::new(&m).unwrap();
        let peds = m.pedestrians_at(&bench_pacing_hz());
        let runs = |isa: InstructionSet| -> Vec<RunResult> {
            limit_instruction_set(isa);
            if has_set(isa) {
                assert_eq!(instruction_set(), isa.name(), "the kernel did not switch");
            }
            let r = d.run_at(&peds, STEP_LADDER[0]);
            // Every run integrates: one that failed validation would give the same NaN on
            // every kernel and compare nothing.
            for (p, run) in peds.iter().zip(&r) {
                assert_eq!(
                    run.status,
                    Status::Ok,
                    "{name} f_p {}: {:?}",
                    p.fp_hz,
                    run.error
                );
            }
            r
        };
        let best = runs(InstructionSet::Avx512);
        for isa in [InstructionSet::Baseline, InstructionSet::Avx2] {
            for (a, b) in best.iter().zip(runs(isa)) {
                assert_eq!(a.status, b.status, "{name} {isa:?}");
                for ((k, x), (_, y)) in a.responses.named().iter().zip(b.responses.named()) {
                    assert_eq!(x.to_bits(), y.to_bits(), "{name} {isa:?} {k}");
                }
            }
        }
    }
    limit_instruction_set(InstructionSet::Avx512);
}
