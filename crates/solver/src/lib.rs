//! # qzs-solver
//!
//! The pure numerical core of qzs: an Euler–Bernoulli footbridge on
//! quasi-zero-stiffness (or linear, or rigid) end supports under one walking
//! pedestrian, as specified in `docs/model.md`. No I/O, no threads: values in,
//! values out.
//!
//! ```no_run
//! use qzs_solver::{Design, Model};
//! let model = Model::default(); // the study's footbridge on ideal QZS supports
//! let design = Design::new(&model).unwrap();
//! let run = design.run(&model.pedestrian);
//! println!("max mid-span deflection {:.3} mm", run.responses.max_defl_m * 1e3);
//! ```
#![deny(missing_docs)]
// Numerical kernels index several arrays with one loop variable, and `!(x < y)`
// is the deliberate NaN-rejecting form of a range check.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod acc;
pub mod crowd;
mod dense;
pub mod design;
mod dynamics;
pub mod error;
mod fast;
pub mod load;
pub mod modal;
pub mod model;
mod reference;
pub mod results;
mod run;
pub mod support;
pub mod test_models;
mod track;

pub use design::{
    estimated_error, rtol_for_steps_per_period, validate, Design, Integrator, StepPlan,
    MIN_STEPS_PER_PERIOD, STEP_LADDER,
};
/// The instruction set the lockstep kernel runs with on this CPU: `"avx512"`, `"avx2"` or
/// `"baseline"` (every one gives the same bits).
pub fn instruction_set() -> &'static str {
    fast::lockstep::instruction_set()
}

/// An instruction set of the fast kernel, ordered from the narrowest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
pub enum InstructionSet {
    /// The target's baseline (SSE2 on x86-64).
    Baseline = 0,
    /// AVX2 (8 lanes in two registers).
    Avx2 = 1,
    /// AVX-512F (8 lanes in one register), where the CPU has it.
    Avx512 = 2,
}

impl InstructionSet {
    /// The set named `avx512`, `avx2` or `baseline` (as [`instruction_set`] names them).
    pub fn from_name(name: &str) -> Option<InstructionSet> {
        match name {
            "avx512" => Some(InstructionSet::Avx512),
            "avx2" => Some(InstructionSet::Avx2),
            "baseline" => Some(InstructionSet::Baseline),
            _ => None,
        }
    }

    /// Its name: `avx512`, `avx2` or `baseline`.
    pub fn name(self) -> &'static str {
        match self {
            InstructionSet::Avx512 => "avx512",
            InstructionSet::Avx2 => "avx2",
            InstructionSet::Baseline => "baseline",
        }
    }
}

/// Caps the instruction set of the fast kernel for this process (default: no cap), to
/// time a narrower kernel on a CPU that has a wider one; a set the CPU lacks falls back
/// to the next narrower. Every kernel gives the same bits, so results do not change, only
/// the speed.
pub fn limit_instruction_set(widest: InstructionSet) {
    fast::lockstep::limit_instruction_set(widest)
}

/// Pacing frequencies the fast scheme integrates together (see [`Design::run_many`]).
pub const LOCKSTEP_LANES: usize = fast::lockstep::LANES;
pub use error::SolverError;
pub use modal::ModalBasis;
pub use model::*;
pub use results::*;
