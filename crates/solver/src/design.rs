//! A prepared design: statics, modal basis and propagators, ready to run at
//! any pacing frequency.

use crate::error::SolverError;
use crate::model::{Model, Pedestrian};
use crate::results::{History, RunResult, Statics};

/// A design (bridge + supports + solver options) prepared once and run at many pacing frequencies.
#[derive(Debug, Clone)]
pub struct Design {
    model: Model,
    statics: Statics,
}

impl Design {
    /// Validates the model, solves the statics and, if the design is integrable, its modal basis.
    pub fn new(model: &Model) -> Result<Design, SolverError> {
        let _ = model;
        unimplemented!()
    }
    /// The model the design was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Static results (both supports, natural frequencies, status).
    pub fn statics(&self) -> &Statics {
        &self.statics
    }
    /// Runs the pedestrian across the bridge; a non-integrable design gives a status-only result.
    pub fn run(&self, pedestrian: &Pedestrian) -> RunResult {
        let _ = pedestrian;
        unimplemented!()
    }
    /// As [`Design::run`], also sampling the time history every `sample_dt_s` seconds.
    pub fn run_with_history(&self, pedestrian: &Pedestrian, sample_dt_s: f64) -> (RunResult, History) {
        let _ = (pedestrian, sample_dt_s);
        unimplemented!()
    }
}

/// Checks every value of a model against its allowed range; the error names the dotted job key.
pub fn validate(model: &Model) -> Result<(), SolverError> {
    let _ = model;
    unimplemented!()
}
