//! # qzs-optimize
//!
//! The qzs design search (docs/model.md §7): differential evolution followed by a
//! bounded Nelder–Mead refinement from the best point, seeded and
//! reproducible whatever the thread count, checkpointed after every
//! generation so that an interrupted search continues on the same trajectory.
//!
//! The core is generic over [`Problem`]; [`bridge::BridgeProblem`] is the
//! footbridge's worst-case response over a pacing-frequency band.
//!
//! ```
//! use qzs_optimize::{de, test_problems::{TestFunction, TestProblem}};
//! let problem = TestProblem::new(TestFunction::Sphere, 2);
//! let settings = de::DeSettings { population: 12, generations: 60, ..Default::default() };
//! let mut state = de::DeState::new(&settings);
//! while !state.finished(&settings) {
//!     de::generation(&problem, &settings, &mut state);
//! }
//! assert!(state.best.unwrap().eval.objective < 1e-4);
//! ```
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod bridge;
mod checkpoint;
pub mod config;
pub mod de;
pub mod error;
pub mod evolution;
pub mod mo_search;
pub mod nelder_mead;
pub mod nsga2;
pub mod output;
pub mod problem;
pub mod rng;
pub mod search;
pub mod test_problems;

pub use checkpoint::{lock_folder, FolderLock};
pub use error::OptimizeError;
pub use problem::{Evaluation, Problem};
