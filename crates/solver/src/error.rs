//! Errors of the solver crate.

use thiserror::Error;

/// Everything that can go wrong inside the solver.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolverError {
    /// A model value is outside its allowed range.
    #[error("invalid value {value} for {name}: {allowed}")]
    InvalidInput {
        /// Dotted job key of the value, e.g. `support.theta0_deg`.
        name: String,
        /// The offending value.
        value: f64,
        /// What is allowed.
        allowed: String,
    },
    /// The frequency equation did not give the requested number of roots.
    #[error("modal basis: found {found} of {wanted} modes for end stiffnesses {k_left_n_per_m} / {k_right_n_per_m} N/m")]
    ModalRoots {
        /// Modes found.
        found: usize,
        /// Modes wanted.
        wanted: usize,
        /// Left end stiffness, N/m.
        k_left_n_per_m: f64,
        /// Right end stiffness, N/m.
        k_right_n_per_m: f64,
    },
}
