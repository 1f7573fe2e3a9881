//! Job files of qzs: the TOML format version 1 (ENGINE.md "The job file,
//! version 1"), `--set` overrides, validation with clear errors, the sweep
//! grid, the optimizer section and the canonical hash.
//!
//! INTERFACE STUB (owned by the job helper): signatures are the contract the
//! other crates code against; bodies to be implemented.
#![deny(missing_docs)]

use qzs_solver::Model;
use thiserror::Error;

/// The dotted key of the pacing-frequency axis.
pub const FP_KEY: &str = "pedestrian.fp_hz";

/// Errors in a job: every variant is "bad input" (exit code 2).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum JobError {
    /// Any invalid job content; `key` is the dotted key, `value` the offending text, `allowed` what is allowed.
    #[error("{key} = {value}: {allowed}")]
    Invalid {
        /// Dotted key (e.g. `support.theta0_deg`).
        key: String,
        /// The offending value as written.
        value: String,
        /// What is allowed (and a suggestion, if any).
        allowed: String,
    },
}

/// One value of a grid axis.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValue {
    /// A number (in the unit of the key).
    Number(f64),
    /// A string (e.g. a support kind or load model).
    Text(String),
}

/// One axis of the grid: a dotted job key and its values in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Dotted job key, e.g. `support.theta0_deg`.
    pub key: String,
    /// Values, in the declared order.
    pub values: Vec<AxisValue>,
}

/// The grid of a sweep: axes in declared order.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// All axes in declared order (the f_p axis included, if declared).
    pub axes: Vec<Axis>,
}

/// A parsed, validated job.
#[derive(Debug, Clone)]
pub struct Job {
    /// The base model (file + `--set` overrides), without grid values applied.
    pub model: Model,
    /// The grid (`[grid]`, or the study's default grid when the job has none).
    pub grid: Grid,
}

impl Job {
    /// Parses a job from TOML text with `--set key=value` overrides applied on top.
    pub fn parse(text: &str, sets: &[String]) -> Result<Job, JobError> {
        let _ = (text, sets);
        unimplemented!()
    }
    /// The built-in default job (an empty file: the study's footbridge and grid).
    pub fn default_job() -> Job {
        unimplemented!()
    }
    /// The canonical text of the job (merged and normalized TOML, overrides applied), stored with outputs.
    pub fn canonical_text(&self) -> String {
        unimplemented!()
    }
    /// SHA-256 hex of `canonical_text()`.
    pub fn hash(&self) -> String {
        unimplemented!()
    }
    /// The model of design `design_id` (base model with that design's axis values applied; f_p untouched).
    pub fn design_model(&self, design_id: u64) -> Result<Model, JobError> {
        let _ = design_id;
        unimplemented!()
    }
}

impl Grid {
    /// The axes other than f_p, in declared order.
    pub fn design_axes(&self) -> Vec<&Axis> {
        self.axes.iter().filter(|a| a.key != FP_KEY).collect()
    }
    /// Number of designs (product of design-axis lengths).
    pub fn design_count(&self) -> u64 {
        self.design_axes().iter().map(|a| a.values.len() as u64).product()
    }
}
