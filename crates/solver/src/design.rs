//! A prepared design: statics, modal basis and assembled system, ready to run
//! at any pacing frequency.

use crate::dynamics::System;
use crate::error::SolverError;
use crate::load::PedestrianLoad;
use crate::modal::ModalBasis;
use crate::model::{
    HorizontalStiffness, LoadModel, Model, Pedestrian, Speed, Support, SupportKind,
    VerticalStiffness,
};
use crate::results::{History, Responses, RunResult, Statics, Status};
use crate::support::support_statics;

/// Which time integrator a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// The fast exponential scheme (default).
    Fast,
    /// Adaptive Dormand–Prince 5(4) on the full equations (slow; for validation).
    Reference,
}

/// A design (bridge + supports + solver options) prepared once and run at many pacing frequencies.
#[derive(Debug, Clone)]
pub struct Design {
    model: Model,
    statics: Statics,
    system: Option<System>,
    fast: Option<crate::fast::FastSystem>,
    /// The crossing's shape data for the lockstep kernel (step-length speed only).
    steps: Option<crate::fast::lockstep::StepData>,
    basis_error: Option<String>,
}

/// The fewest steps per pacing period the fast scheme takes (any `solver.rtol` from
/// 7.2e-6 up).
pub const MIN_STEPS_PER_PERIOD: usize = 5;

/// Steps per pacing period at the tolerance [`RTOL_OF_16_STEPS`] (the default); other
/// tolerances scale them with the scheme's fourth order.
const STEPS_AT_RTOL: f64 = 16.0;
const RTOL_OF_16_STEPS: f64 = 1e-7;

/// Steps per pacing period of the fast scheme for a relative tolerance: 16·(1e-7/rtol)^¼,
/// rounded, at least [`MIN_STEPS_PER_PERIOD`].
pub(crate) fn steps_per_period(rtol: f64) -> usize {
    (STEPS_AT_RTOL * (RTOL_OF_16_STEPS / rtol).powf(0.25))
        .round()
        .max(MIN_STEPS_PER_PERIOD as f64) as usize
}

/// The fewest steps per pacing period for a model of `modes` modes: more than six modes
/// take 16·N/6 (32 at 12 modes), so that the acceleration's peak, which the higher modes'
/// ringing moves between the samples, holds 1e-4 of the reference (at 16 steps it was off
/// by up to 4e-4 with 12 modes, at 32 by 3e-5). A floor by the mode count, not an error
/// estimate; six modes and fewer keep the tolerance's count.
fn mode_floor(modes: usize) -> usize {
    if modes > 6 {
        (16.0 * modes as f64 / 6.0).round() as usize
    } else {
        0
    }
}

/// Steps per pacing period of a design: the tolerance's count
/// ([`steps_per_period`]), at least the mode count's floor.
pub(crate) fn design_steps_per_period(rtol: f64, modes: usize) -> usize {
    steps_per_period(rtol).max(mode_floor(modes))
}

/// The relative tolerance that gives `m` steps per pacing period (the inverse of the
/// tolerance's step count, for `m` from [`MIN_STEPS_PER_PERIOD`] up), e.g. for a
/// work-precision benchmark.
pub fn rtol_for_steps_per_period(m: usize) -> f64 {
    RTOL_OF_16_STEPS * (STEPS_AT_RTOL / m as f64).powi(4)
}

impl Design {
    /// Validates the model, solves the statics and, if the design is integrable, its modal basis.
    pub fn new(model: &Model) -> Result<Design, SolverError> {
        validate(model)?;
        let s = model.bridge.static_support_load_n();
        let left = support_statics(&model.left, model.left.static_load_n.unwrap_or(s));
        let right = support_statics(&model.right, model.right.static_load_n.unwrap_or(s));
        let status = if !left.equilibrium_found || !right.equilibrium_found {
            Status::NoEquilibrium
        } else if !left.stable || !right.stable {
            Status::Unstable
        } else {
            Status::Ok
        };
        let k_of = |st: &crate::results::SupportStatics| st.k_lin_n_per_m;
        let (kl, kr) = (k_of(&left), k_of(&right));
        let mut statics = Statics {
            left,
            right,
            frequencies_hz: Vec::new(),
            status,
        };
        let mut system = None;
        let mut basis_error = None;
        if kl >= 0.0 && kr >= 0.0 {
            match ModalBasis::new(&model.bridge, kl, kr, model.solver.modes) {
                Ok(basis) => {
                    statics.frequencies_hz = basis.frequencies_hz();
                    if status == Status::Ok {
                        system = Some(System::new(model, &statics, basis));
                    }
                }
                Err(e) => basis_error = Some(e.to_string()),
            }
        }
        let fast = system.as_ref().and_then(crate::fast::FastSystem::new);
        let mut design = Design {
            model: model.clone(),
            statics,
            system,
            fast,
            steps: None,
            basis_error,
        };
        design.tabulate();
        Ok(design)
    }

    /// Tabulates the mode shapes at the load positions of the fast scheme's steps for the
    /// lockstep kernel: they coincide for every pacing frequency when v = step length × f_p.
    fn tabulate(&mut self) {
        let model = &self.model;
        self.steps = match (&self.fast, &self.system, model.pedestrian.speed) {
            (Some(fs), Some(sys), Speed::StepLength(l)) => {
                let delta =
                    l / design_steps_per_period(model.solver.rtol, model.solver.modes) as f64;
                Some(crate::fast::lockstep::StepData::new(fs, sys, delta))
            }
            _ => None,
        };
    }

    /// The model the design was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Steps per pacing period of the fast scheme at the model's `solver.rtol` (periods
    /// longer than 1.6 s take more, so that a step stays below 1.6 s / M).
    pub fn steps_per_period(&self) -> usize {
        design_steps_per_period(self.model.solver.rtol, self.model.solver.modes)
    }

    /// Static results (both supports, natural frequencies, status).
    pub fn statics(&self) -> &Statics {
        &self.statics
    }

    /// The assembled system (integrable designs only).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn system(&self) -> Option<&System> {
        self.system.as_ref()
    }

    /// Runs the pedestrian across the bridge; a non-integrable design gives a status-only result.
    pub fn run(&self, pedestrian: &Pedestrian) -> RunResult {
        self.run_many(std::slice::from_ref(pedestrian))
            .pop()
            .expect("one result per pedestrian")
    }

    /// Runs several pedestrians (typically the pacing frequencies of a sweep) across the
    /// bridge, results in order. Runs that walk at step length × f_p are integrated
    /// together, several pacing frequencies per step (MODEL.md §6a); each result is
    /// bit-identical to [`Design::run`] of the same pedestrian.
    pub fn run_many(&self, pedestrians: &[Pedestrian]) -> Vec<RunResult> {
        let mut out: Vec<Option<RunResult>> = vec![None; pedestrians.len()];
        if let (Some(fs), Some(sys), Some(sd)) = (&self.fast, &self.system, &self.steps) {
            let m = self.steps_per_period();
            for model in [LoadModel::Force, LoadModel::Mass] {
                let mut idx = Vec::new();
                let mut loads = Vec::new();
                for (i, p) in pedestrians.iter().enumerate() {
                    if p.load_model != model || validate_pedestrian(p, "pedestrian").is_err() {
                        continue;
                    }
                    let load = PedestrianLoad::new(
                        p,
                        self.model.bridge.length_m,
                        self.model.bridge.gravity_m_per_s2,
                    );
                    if sd.accepts(&load, model, m) {
                        idx.push(i);
                        loads.push(load);
                    }
                }
                if loads.is_empty() {
                    continue;
                }
                let results = crate::fast::lockstep::integrate(fs, sys, sd, &loads, model, m);
                for ((i, load), (status, responses, error)) in
                    idx.into_iter().zip(&loads).zip(results)
                {
                    out[i] = Some(RunResult {
                        status,
                        speed_m_per_s: load.speed_m_per_s,
                        responses,
                        error,
                    });
                }
            }
        }
        out.into_iter()
            .zip(pedestrians)
            .map(|(r, p)| r.unwrap_or_else(|| self.run_inner(p, Integrator::Fast, None).0))
            .collect()
    }

    /// Runs the pedestrian across with the reference integrator, sampling the time history
    /// every `sample_dt_s` seconds. The result is the reference integrator's, which differs
    /// from [`Design::run`]'s (the fast scheme's, as in a sweep) by that scheme's error; take
    /// the responses from [`Design::run`] and only the history from here.
    pub fn run_with_history(
        &self,
        pedestrian: &Pedestrian,
        sample_dt_s: f64,
    ) -> (RunResult, History) {
        let (r, h) = self.run_inner(pedestrian, Integrator::Fast, Some(sample_dt_s));
        (r, h.unwrap_or_default())
    }

    /// The parts the lockstep kernel runs on (tests).
    #[cfg(test)]
    pub(crate) fn lockstep_parts(
        &self,
    ) -> Option<(
        &crate::fast::FastSystem,
        &System,
        &crate::fast::lockstep::StepData,
    )> {
        Some((
            self.fast.as_ref()?,
            self.system.as_ref()?,
            self.steps.as_ref()?,
        ))
    }

    /// Runs with the per-run fast scheme, never the lockstep kernel: the path that
    /// constant-speed and convective walkers take, here for any walker, so that tests
    /// can hold both paths to the same results.
    pub fn run_single_scheme(&self, pedestrian: &Pedestrian) -> RunResult {
        self.run_inner(pedestrian, Integrator::Fast, None).0
    }

    /// Runs with a chosen integrator and relative tolerance (validation and benchmarks).
    pub fn run_with(
        &self,
        pedestrian: &Pedestrian,
        integrator: Integrator,
        rtol: f64,
    ) -> RunResult {
        let mut d = self.clone();
        d.model.solver.rtol = rtol;
        match integrator {
            Integrator::Fast => {
                if design_steps_per_period(rtol, d.model.solver.modes) != self.steps_per_period() {
                    d.tabulate();
                }
                d.run(pedestrian)
            }
            Integrator::Reference => d.run_inner(pedestrian, integrator, None).0,
        }
    }

    fn run_inner(
        &self,
        pedestrian: &Pedestrian,
        integrator: Integrator,
        history_dt: Option<f64>,
    ) -> (RunResult, Option<History>) {
        let speed = pedestrian.speed_m_per_s();
        let fail = |status: Status, error: String| RunResult {
            status,
            speed_m_per_s: speed,
            responses: Responses::NAN,
            error: Some(error),
        };
        if let Err(e) = validate_pedestrian(pedestrian, "pedestrian") {
            return (fail(Status::Diverged, e.to_string()), None);
        }
        let Some(sys) = &self.system else {
            let msg = match (&self.basis_error, self.statics.status) {
                (Some(e), Status::Ok) => {
                    return (fail(Status::Diverged, e.clone()), None);
                }
                (_, Status::NoEquilibrium) => {
                    "no static equilibrium of a support inside its geometric range".to_string()
                }
                (_, Status::Unstable) => format!(
                    "statically unstable support: k_lin = {} / {} N/m",
                    self.statics.left.k_lin_n_per_m, self.statics.right.k_lin_n_per_m
                ),
                (_, s) => format!("design not integrable ({s})"),
            };
            return (fail(self.statics.status, msg), None);
        };
        let load = PedestrianLoad::new(
            pedestrian,
            self.model.bridge.length_m,
            self.model.bridge.gravity_m_per_s2,
        );
        let rtol = self.model.solver.rtol;
        let (out, hist) = match (integrator, &self.fast, history_dt) {
            (Integrator::Fast, Some(fs), None) => {
                let (status, responses, error) = crate::fast::integrate(
                    fs,
                    sys,
                    &load,
                    pedestrian.load_model,
                    design_steps_per_period(rtol, self.model.solver.modes),
                );
                (
                    crate::run::Outcome {
                        status,
                        responses,
                        error,
                    },
                    None,
                )
            }
            _ => crate::reference::integrate(
                sys,
                &load,
                pedestrian.load_model,
                rtol.min(1e-9),
                history_dt,
            ),
        };
        (
            RunResult {
                status: out.status,
                speed_m_per_s: speed,
                responses: out.responses,
                error: out.error,
            },
            hist,
        )
    }
}

fn bad(name: impl Into<String>, value: f64, allowed: &str) -> SolverError {
    SolverError::InvalidInput {
        name: name.into(),
        value,
        allowed: allowed.to_string(),
    }
}

fn positive(name: &str, v: f64) -> Result<(), SolverError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(name, v, "a finite number > 0"))
    }
}

fn non_negative(name: &str, v: f64) -> Result<(), SolverError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(bad(name, v, "a finite number ≥ 0"))
    }
}

fn validate_support(s: &Support, p: &str) -> Result<(), SolverError> {
    if s.kind == SupportKind::Rigid {
        return Ok(());
    }
    if let VerticalStiffness::Value(k) = s.k_v {
        non_negative(&format!("{p}.k_v_n_per_m"), k)?;
    }
    non_negative(&format!("{p}.lambda_n_s_per_m"), s.lambda_n_s_per_m)?;
    if let Some(l) = s.stroke_limit_m {
        positive(&format!("{p}.stroke_limit_m"), l)?;
    }
    if let Some(sl) = s.static_load_n {
        positive(&format!("{p}.static_load_n"), sl)?;
    }
    let needs_geometry = s.kind == SupportKind::Qzs || s.k_v == VerticalStiffness::Analytic;
    if needs_geometry {
        positive(&format!("{p}.bar_length_m"), s.bar_length_m)?;
        let deg = s.theta0_rad.to_degrees();
        if !(deg.is_finite() && deg > 0.0 && deg < 90.0) {
            return Err(bad(
                format!("{p}.theta0_deg"),
                deg,
                "an angle strictly between 0 and 90 degrees",
            ));
        }
    }
    if s.kind == SupportKind::Qzs {
        if s.bars == 0 {
            return Err(bad(format!("{p}.bars"), 0.0, "an integer ≥ 1"));
        }
        match s.k_h {
            HorizontalStiffness::BetaS(b) => non_negative(&format!("{p}.beta_s"), b)?,
            HorizontalStiffness::Value(k) => non_negative(&format!("{p}.k_h_n_per_m"), k)?,
        }
        let [lo, hi] = s.admissible_beta_s;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(bad(
                format!("{p}.admissible_beta_s"),
                lo,
                "[low, high] with finite low ≤ high",
            ));
        }
    }
    Ok(())
}

fn validate_pedestrian(p: &Pedestrian, s: &str) -> Result<(), SolverError> {
    non_negative(&format!("{s}.mass_kg"), p.mass_kg)?;
    positive(&format!("{s}.fp_hz"), p.fp_hz)?;
    if p.harmonics > 4 {
        return Err(bad(
            format!("{s}.harmonics"),
            p.harmonics as f64,
            "an integer from 0 to 4",
        ));
    }
    if let Some(v) = p.phases_rad.iter().find(|v| !v.is_finite()) {
        return Err(bad(format!("{s}.phases_rad"), *v, "finite phases in rad"));
    }
    match p.speed {
        Speed::StepLength(l) => positive(&format!("{s}.step_length_m"), l)?,
        Speed::Constant(v) => positive(&format!("{s}.speed_m_per_s"), v)?,
    }
    non_negative(&format!("{s}.tail_s"), p.tail_s)?;
    if let crate::model::Transfer::Seconds(t) = p.transfer {
        non_negative(&format!("{s}.transfer_s"), t)?;
    }
    Ok(())
}

/// Checks every value of a model against its allowed range; the error names the dotted job key.
pub fn validate(model: &Model) -> Result<(), SolverError> {
    let b = &model.bridge;
    positive("bridge.length_m", b.length_m)?;
    positive(
        "bridge.mass_per_length_kg_per_m",
        b.mass_per_length_kg_per_m,
    )?;
    positive("bridge.bending_stiffness_n_m2", b.bending_stiffness_n_m2)?;
    if !(b.damping_ratio.is_finite() && (0.0..1.0).contains(&b.damping_ratio)) {
        return Err(bad(
            "bridge.damping_ratio",
            b.damping_ratio,
            "a number in [0, 1)",
        ));
    }
    positive("bridge.gravity_m_per_s2", b.gravity_m_per_s2)?;
    let (pl, pr) = if model.left == model.right {
        ("support", "support")
    } else {
        ("support.left", "support.right")
    };
    validate_support(&model.left, pl)?;
    validate_support(&model.right, pr)?;
    validate_pedestrian(&model.pedestrian, "pedestrian")?;
    let m = model.solver.modes;
    if !(1..=60).contains(&m) {
        return Err(bad("solver.modes", m as f64, "an integer from 1 to 60"));
    }
    let r = model.solver.rtol;
    if !(r.is_finite() && r > 0.0 && r <= 1e-2) {
        return Err(bad("solver.rtol", r, "a number in (0, 0.01]"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{bench_pacing_hz, default_qzs};

    /// Every pacing frequency of the bench runs in lockstep at every step count the
    /// tolerance can give, down to the 6 of rtol 5e-6 (a fixed 0.1 s cap on the step sent
    /// the runs below 1.67 Hz to the per-run scheme there), and the 5 of rtol 1e-5.
    #[test]
    fn every_bench_frequency_runs_in_lockstep_at_coarse_steps() {
        for rtol in [1e-7, 1.6e-6, 2.7e-6, 5e-6, 1e-5, 1e-2] {
            let mut m = default_qzs();
            m.solver.rtol = rtol;
            let d = Design::new(&m).unwrap();
            let sd = d.steps.as_ref().expect("a step-length walker is tabulated");
            let mm = steps_per_period(rtol);
            for p in m.pedestrians_at(&bench_pacing_hz()) {
                let load = PedestrianLoad::new(&p, m.bridge.length_m, m.bridge.gravity_m_per_s2);
                assert!(
                    sd.accepts(&load, LoadModel::Mass, mm),
                    "rtol {rtol} ({mm} steps): f_p {} falls out of lockstep",
                    p.fp_hz
                );
            }
        }
        assert_eq!(steps_per_period(5e-6), 6);
        assert_eq!(steps_per_period(1e-5), 5);
        assert_eq!(steps_per_period(1e-2), MIN_STEPS_PER_PERIOD);
        assert_eq!(crate::fast::steps_in_period(1.0 / 1.5, 5), 5);
        assert_eq!(crate::fast::steps_in_period(1.0 / 1.5, 6), 6);
        assert_eq!(crate::fast::steps_in_period(1.0 / 0.5, 16), 20);
    }

    /// The tolerance of a step count gives that step count, from the fewest to a fine 60.
    #[test]
    fn the_tolerance_of_a_step_count_gives_it() {
        assert_eq!(rtol_for_steps_per_period(16), 1e-7);
        for m in MIN_STEPS_PER_PERIOD..=60 {
            let rtol = rtol_for_steps_per_period(m);
            assert_eq!(steps_per_period(rtol), m, "rtol {rtol}");
            // Between two counts' tolerances, one of the two.
            let between = (rtol * rtol_for_steps_per_period(m + 1)).sqrt();
            let got = steps_per_period(between);
            assert!(got == m || got == m + 1, "rtol {between}: {got} steps");
        }
    }
}
