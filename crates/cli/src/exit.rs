//! Documented exit codes: 0 done, 1 anything else, 2 bad input, 3 refused
//! (a changed job in an existing folder, a shard already locked, an incomplete folder).

use std::fmt;

/// Exit code for bad input.
pub const BAD_INPUT: i32 = 2;
/// Exit code for a refused operation.
pub const REFUSED: i32 = 3;

/// An error that carries its exit code.
#[derive(Debug)]
pub struct CliError {
    /// The process exit code.
    pub code: i32,
    /// What went wrong.
    pub message: String,
}

impl CliError {
    /// Bad input (exit 2).
    pub fn bad_input(message: impl Into<String>) -> anyhow::Error {
        CliError {
            code: BAD_INPUT,
            message: message.into(),
        }
        .into()
    }
    /// A refused operation (exit 3).
    #[allow(dead_code)]
    pub fn refused(message: impl Into<String>) -> anyhow::Error {
        CliError {
            code: REFUSED,
            message: message.into(),
        }
        .into()
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for CliError {}

/// The exit code of an error: a `CliError`'s own, 2 for job errors, else 1.
pub fn code_of(e: &anyhow::Error) -> i32 {
    for cause in e.chain() {
        if let Some(c) = cause.downcast_ref::<CliError>() {
            return c.code;
        }
        if cause.downcast_ref::<qzs_job::JobError>().is_some() {
            return BAD_INPUT;
        }
        if let Some(qzs_solver::SolverError::InvalidInput { .. }) =
            cause.downcast_ref::<qzs_solver::SolverError>()
        {
            return BAD_INPUT;
        }
    }
    1
}
