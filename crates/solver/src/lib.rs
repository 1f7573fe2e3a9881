//! # qzs-solver
//!
//! The pure numerical core of qzs: an Euler–Bernoulli footbridge on
//! quasi-zero-stiffness (or linear, or rigid) end supports under one walking
//! pedestrian, as specified in `MODEL.md`. No I/O, no threads: values in,
//! values out.
#![deny(missing_docs)]

pub mod design;
pub mod error;
pub mod modal;
pub mod model;
pub mod results;
pub mod support;

pub use design::{validate, Design};
pub use error::SolverError;
pub use modal::ModalBasis;
pub use model::*;
pub use results::*;
