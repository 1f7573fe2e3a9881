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
use crate::results::{Accuracy, History, Responses, RunResult, Statics, Status};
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

/// The fewest steps per pacing period the fast scheme takes.
pub const MIN_STEPS_PER_PERIOD: usize = 5;

/// The step counts per pacing period error control chooses from, coarsest first
/// (docs/numerics.md, "Error control").
pub const STEP_LADDER: [usize; 18] = [
    5, 6, 8, 10, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 160, 192, 256,
];

/// Runs of a design that error control integrates at two step counts: one lockstep block.
pub const PROBES: usize = crate::fast::lockstep::LANES;

/// The error of a run at step count M estimated from the change of its responses when
/// integrated at the ladder's next count M′ (M′/M from 1.2 to 1.33): for a scheme of order
/// p the error at M is the change times 1/(1 − (M/M′)^p), 1.5 to 1.9 for p = 4 and up to
/// 2.8 for p = 2 (a peak between two samples); 3 covers both, and the acceptance test
/// (tests/tolerance.rs) measures how much margin it leaves.
pub const ERROR_FACTOR: f64 = 3.0;

/// Accelerations are held to 100·rtol: their relative errors count at 1/100.
pub const ACC_WEIGHT: f64 = 0.01;

/// Steps per pacing period at the tolerance [`RTOL_OF_16_STEPS`] of the fixed rule
/// ([`steps_per_period`]); other tolerances scale them with the scheme's fourth order.
const STEPS_AT_RTOL: f64 = 16.0;
const RTOL_OF_16_STEPS: f64 = 1e-7;

/// The relative tolerance that engine 0.5's fixed rule, 16·(1e-7/rtol)^¼ steps per pacing
/// period, mapped to `m` steps (for benchmarks that compare with its figures). Error
/// control does not use it.
pub fn rtol_for_steps_per_period(m: usize) -> f64 {
    RTOL_OF_16_STEPS * (STEPS_AT_RTOL / m as f64).powi(4)
}

/// The estimated relative error of responses `a` (at some step count) against `b` (at
/// the ladder's next): [`ERROR_FACTOR`] times the largest relative change of a deflection,
/// bending deflection, stroke, support force or RMS deflection, or [`ACC_WEIGHT`] times
/// that of an acceleration (peak, MTVV, RMS). The time of the peak is not a response
/// error controls (a second peak of nearly the same height may take over).
pub fn estimated_error(a: &Responses, b: &Responses) -> f64 {
    let rel = |x: f64, y: f64| {
        let d = (x - y).abs();
        if d == 0.0 {
            0.0
        } else {
            d / y.abs()
        }
    };
    let defl = [
        rel(a.max_defl_m, b.max_defl_m),
        rel(a.max_flex_m, b.max_flex_m),
        rel(a.rms_defl_m, b.rms_defl_m),
        rel(a.max_stroke_left_m, b.max_stroke_left_m),
        rel(a.max_stroke_right_m, b.max_stroke_right_m),
        rel(a.max_support_force_left_n, b.max_support_force_left_n),
        rel(a.max_support_force_right_n, b.max_support_force_right_n),
    ];
    let acc = [
        rel(a.max_acc_m_s2, b.max_acc_m_s2),
        rel(a.mtvv_acc_m_s2, b.mtvv_acc_m_s2),
        rel(a.rms_acc_m_s2, b.rms_acc_m_s2),
    ];
    let d = defl.iter().fold(0.0f64, |m, &x| m.max(x));
    let c = acc.iter().fold(0.0f64, |m, &x| m.max(x));
    let e = ERROR_FACTOR * d.max(ACC_WEIGHT * c);
    if e.is_nan() {
        f64::INFINITY
    } else {
        e
    }
}

/// The probed runs of a design: up to [`PROBES`] of the runs, spread evenly over them
/// (the first and the last always), as indices into them.
fn probe_indices(n: usize) -> Vec<usize> {
    if n <= PROBES {
        return (0..n).collect();
    }
    let mut v: Vec<usize> = (0..PROBES)
        .map(|k| (k * (n - 1) + (PROBES - 1) / 2) / (PROBES - 1))
        .collect();
    v.dedup();
    v
}

/// Where error control starts a design's runs, and what its probes gave there.
#[derive(Debug, Clone)]
pub struct StepPlan {
    /// The probes' step count (the finer of the pair they were compared at) and their
    /// largest error estimate.
    pub accuracy: Accuracy,
    /// The ladder index of the coarser count of the pair every run starts at.
    start: usize,
    /// The probed runs (indices into the runs planned for) and their results at the
    /// pair's two counts.
    probes: Vec<(usize, [RunResult; 2])>,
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
        self.steps = self.step_data(STEP_LADDER[0]);
    }

    /// The lockstep kernel's tabulation of the crossing at `m` steps per pacing period
    /// (None when the model's walker does not walk at step length × f_p).
    fn step_data(&self, m: usize) -> Option<crate::fast::lockstep::StepData> {
        match (&self.fast, &self.system, self.model.pedestrian.speed) {
            (Some(fs), Some(sys), Speed::StepLength(l)) => {
                Some(crate::fast::lockstep::StepData::new(fs, sys, l / m as f64))
            }
            _ => None,
        }
    }

    /// The model the design was built from.
    pub fn model(&self) -> &Model {
        &self.model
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
    /// bridge, results in order, under error control: probes pick where on
    /// [`STEP_LADDER`] the design's runs start ([`Design::plan`]), and every run is then
    /// verified on its own ([`Design::run_planned`]); the step count and the estimated
    /// error are recorded in each result's `accuracy`. Runs that walk at step
    /// length × f_p are integrated together, several pacing frequencies per step
    /// (docs/numerics.md); a run's result depends on the set of runs only through the
    /// count its verification starts at, and is bit-identical to [`Design::run_at`] of it
    /// alone at the count it reports.
    pub fn run_many(&self, pedestrians: &[Pedestrian]) -> Vec<RunResult> {
        let plan = self.plan(pedestrians);
        self.run_planned(pedestrians, &plan)
    }

    /// Chooses the step count for `pedestrians` (error control, docs/numerics.md): up to
    /// [`PROBES`] of them, spread over the set, are integrated at neighbouring counts of
    /// [`STEP_LADDER`] from the coarsest; the error of a count is estimated from the change
    /// of the probes' responses at the next count ([`estimated_error`]). A count whose
    /// estimate exceeds the tolerance is left for the count that the fourth order of the
    /// scheme predicts to hold it (at least the next), and that one is estimated in turn.
    /// Probes that do not end `ok` at both counts are not compared. When no count below
    /// the ladder's finest holds the tolerance, the finest is taken with the estimate of
    /// the count below it scaled by the fourth order, flagged as not met when that is
    /// above the tolerance. A pair that holds the tolerance after such a jump is followed
    /// down the ladder while the pair below it holds too (the prediction from a coarse
    /// pair overshoots where the error is not yet asymptotic there).
    pub fn plan(&self, pedestrians: &[Pedestrian]) -> StepPlan {
        let rtol = self.model.solver.rtol;
        let valid: Vec<usize> = (0..pedestrians.len())
            .filter(|&i| validate_pedestrian(&pedestrians[i], "pedestrian").is_ok())
            .collect();
        let probe_idx: Vec<usize> = probe_indices(valid.len())
            .into_iter()
            .map(|k| valid[k])
            .collect();
        let probe_peds: Vec<Pedestrian> =
            probe_idx.iter().map(|&i| pedestrians[i].clone()).collect();
        let mut at: Vec<Option<Vec<RunResult>>> = vec![None; STEP_LADDER.len()];
        let results = |level: usize, at: &mut Vec<Option<Vec<RunResult>>>| {
            if at[level].is_none() {
                at[level] = Some(self.run_at(&probe_peds, STEP_LADDER[level]));
            }
        };
        // The largest estimate over the probes that run to the end at both counts of the
        // pair (level, level + 1).
        let pair_estimate = |at: &[Option<Vec<RunResult>>], level: usize| -> f64 {
            let (a, b) = (at[level].as_ref().unwrap(), at[level + 1].as_ref().unwrap());
            a.iter()
                .zip(b)
                .filter(|(x, y)| x.status == Status::Ok && y.status == Status::Ok)
                .map(|(x, y)| estimated_error(&x.responses, &y.responses))
                .fold(0.0f64, f64::max)
        };
        let top = STEP_LADDER.len() - 1;
        let mut level = 0;
        // The highest level whose pair was estimated above rtol.
        let mut failed: Option<usize> = None;
        let (mut level, mut est, met) = loop {
            results(level, &mut at);
            results(level + 1, &mut at);
            let est = pair_estimate(&at, level);
            if est <= rtol {
                break (level, est, true);
            }
            if level + 1 == top {
                // The finest count can be reached but not checked against a finer one: it
                // is taken, its error the measured estimate of the count below scaled by
                // the fourth order, and flagged as not met unless that holds the tolerance.
                let scale = (STEP_LADDER[level] as f64 / STEP_LADDER[top] as f64).powi(4);
                let e = est * scale;
                break (top, e, e <= rtol);
            }
            failed = Some(level);
            let target = STEP_LADDER[level] as f64 * (est / rtol).powf(0.25);
            // The next count to estimate: the predicted one, at most the one below the
            // finest (the finest has nothing to be compared with).
            level = STEP_LADDER
                .iter()
                .position(|&m| m as f64 >= target)
                .unwrap_or(top)
                .clamp(level + 1, top - 1);
        };
        // The fourth order's prediction from a coarse pair overshoots where the error is
        // not yet asymptotic there (on soft supports, from 5 and 6 steps): a pair that
        // holds rtol after a jump is followed down the ladder while the pair below it
        // holds too, down to the highest pair that failed.
        if met {
            while level > failed.map_or(0, |f| f + 1) {
                let l = level - 1;
                results(l, &mut at);
                let e = pair_estimate(&at, l);
                if e > rtol {
                    break;
                }
                (level, est) = (l, e);
            }
        }
        let start = level.min(top - 1);
        let coarse = at[start].take().unwrap_or_default();
        let fine = at[start + 1].take().unwrap_or_default();
        StepPlan {
            accuracy: Accuracy {
                steps_per_period: STEP_LADDER[start + 1] as u32,
                est_rel_err: est,
                met,
            },
            start,
            probes: probe_idx
                .into_iter()
                .zip(coarse.into_iter().zip(fine))
                .map(|(i, (c, f))| (i, [c, f]))
                .collect(),
        }
    }

    /// Runs `pedestrians` under error control from `plan` (made by [`Design::plan`] for
    /// the same pedestrians), every run verified on its own: each is integrated at the
    /// plan's pair of counts (M, M′) of [`STEP_LADDER`] (the probes' results reused), its
    /// error estimated from the change of its responses ([`estimated_error`]); a run whose
    /// estimate holds `solver.rtol` reports its results at M′ (the finer, so the estimate
    /// of M bounds them with room), the others move up the ladder one count at a time.
    /// A run still above the tolerance at the finest count gets the status
    /// [`Status::ToleranceNotMet`].
    pub fn run_planned(&self, pedestrians: &[Pedestrian], plan: &StepPlan) -> Vec<RunResult> {
        self.verified(pedestrians, plan, |peds, m| self.run_at(peds, m))
    }

    /// The verification of [`Design::run_planned`] with the runs of a count made by `run`.
    fn verified(
        &self,
        pedestrians: &[Pedestrian],
        plan: &StepPlan,
        run: impl Fn(&[Pedestrian], usize) -> Vec<RunResult>,
    ) -> Vec<RunResult> {
        let n = pedestrians.len();
        let rtol = self.model.solver.rtol;
        let top = STEP_LADDER.len() - 1;
        let mut out: Vec<Option<RunResult>> = vec![None; n];
        let mut coarse: Vec<Option<RunResult>> = vec![None; n];
        let mut fine: Vec<Option<RunResult>> = vec![None; n];
        for (i, [c, f]) in &plan.probes {
            if *i < n {
                coarse[*i] = Some(c.clone());
                fine[*i] = Some(f.clone());
            }
        }
        // Runs the pending runs that lack a result of `level` into `slot`.
        let fill = |slot: &mut Vec<Option<RunResult>>, pending: &[usize], level: usize| {
            let need: Vec<usize> = pending
                .iter()
                .copied()
                .filter(|&i| slot[i].is_none())
                .collect();
            if need.is_empty() {
                return;
            }
            let peds: Vec<Pedestrian> = need.iter().map(|&i| pedestrians[i].clone()).collect();
            for (i, r) in need.into_iter().zip(run(&peds, STEP_LADDER[level])) {
                slot[i] = Some(r);
            }
        };
        let mut pending: Vec<usize> = (0..n).collect();
        let mut level = plan.start.min(top - 1);
        fill(&mut coarse, &pending, level);
        loop {
            fill(&mut fine, &pending, level + 1);
            let m = STEP_LADDER[level + 1];
            let mut still = Vec::new();
            for i in pending {
                let f = fine[i].take().expect("a result at the finer count");
                let c = coarse[i].take().expect("a result at the coarser count");
                if f.accuracy.is_none() {
                    // Not integrated by the fast scheme (invalid input, a design that is
                    // not integrable, the reference integrator).
                    out[i] = Some(f);
                    continue;
                }
                let mut r = f;
                if c.status != r.status && level + 1 < top {
                    // One count stops the run (stroke limit, divergence) and the other does
                    // not, or they stop it differently: the status itself is not resolved,
                    // so neither result is reported; go up the ladder.
                    coarse[i] = Some(r);
                    still.push(i);
                    continue;
                }
                if c.status != Status::Ok || r.status != Status::Ok {
                    let resolved = c.status == r.status || r.status != Status::Ok;
                    r.accuracy = Some(Accuracy {
                        steps_per_period: m as u32,
                        est_rel_err: f64::NAN,
                        met: resolved,
                    });
                    if resolved {
                        // Stopped at both counts alike (or at the finest count of the
                        // ladder): the partial responses are not bounded; the status says
                        // why.
                    } else {
                        // At the top of the ladder the finest count runs through and the
                        // one below stops: an `ok` that nothing verifies.
                        r.error = Some(format!(
                            "the finest two step counts of the ladder disagree: {} at {} and \
                             ok at {m} steps per pacing period",
                            c.status.name(),
                            STEP_LADDER[level]
                        ));
                        r.status = Status::ToleranceNotMet;
                    }
                    out[i] = Some(r);
                    continue;
                }
                let est = estimated_error(&c.responses, &r.responses);
                if est <= rtol || level + 1 == top {
                    let met = est <= rtol;
                    r.accuracy = Some(Accuracy {
                        steps_per_period: m as u32,
                        est_rel_err: est,
                        met,
                    });
                    if !met {
                        r.status = Status::ToleranceNotMet;
                        r.error = Some(format!(
                            "estimated relative error {est:.2e} above solver.rtol = {rtol:e} at \
                             {m} steps per pacing period, the finest of the ladder"
                        ));
                    }
                    out[i] = Some(r);
                } else {
                    coarse[i] = Some(r);
                    still.push(i);
                }
            }
            if still.is_empty() {
                break;
            }
            pending = still;
            level += 1;
        }
        out.into_iter()
            .map(|r| r.expect("every run computed"))
            .collect()
    }

    /// Runs `pedestrians` with the fast scheme at `m` steps per pacing period, without
    /// error control (each result's `accuracy` names `m` and an unknown error, NaN).
    /// Lockstep-able runs go through the lockstep kernel; each result is bit-identical
    /// to this call with that pedestrian alone.
    pub fn run_at(&self, pedestrians: &[Pedestrian], m: usize) -> Vec<RunResult> {
        let m = m.max(MIN_STEPS_PER_PERIOD);
        let mut out: Vec<Option<RunResult>> = vec![None; pedestrians.len()];
        let tab;
        let sd = match &self.steps {
            Some(sd) if m == STEP_LADDER[0] => Some(sd),
            _ => {
                tab = self.step_data(m);
                tab.as_ref()
            }
        };
        if let (Some(fs), Some(sys), Some(sd)) = (&self.fast, &self.system, sd) {
            // One lockstep batch per load model and per kind of transfer: the kernel
            // restarts a sudden departure's tail (τ = 0) for a whole block of lanes.
            let groups = [LoadModel::Force, LoadModel::Mass]
                .into_iter()
                .flat_map(|model| [(model, false), (model, true)]);
            for (model, sudden) in groups {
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
                    if (load.transfer_s <= 0.0) != sudden {
                        continue;
                    }
                    if sd.accepts(&load, model, m) {
                        idx.push(i);
                        loads.push(load);
                    }
                }
                if loads.is_empty() {
                    continue;
                }
                let widest = crate::fast::lockstep::widest();
                let results =
                    crate::fast::lockstep::integrate(fs, sys, sd, &loads, model, m, widest);
                for ((i, load), (status, responses, error)) in
                    idx.into_iter().zip(&loads).zip(results)
                {
                    out[i] = Some(RunResult {
                        status,
                        speed_m_per_s: load.speed_m_per_s,
                        responses,
                        error,
                        accuracy: Some(unknown_accuracy(m)),
                    });
                }
            }
        }
        out.into_iter()
            .zip(pedestrians)
            .map(|(r, p)| r.unwrap_or_else(|| self.run_inner(p, Integrator::Fast, None, m).0))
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
        let (r, h) = self.run_inner(pedestrian, Integrator::Fast, Some(sample_dt_s), 0);
        (r, h.unwrap_or_default())
    }

    /// Runs with the per-run fast scheme, never the lockstep kernel, at the step count
    /// error control chooses for this pedestrian alone: the path that constant-speed and
    /// convective walkers take, here for any walker, so that tests can hold both paths to
    /// the same results.
    pub fn run_single_scheme(&self, pedestrian: &Pedestrian) -> RunResult {
        let peds = std::slice::from_ref(pedestrian);
        let mut plan = self.plan(peds);
        plan.probes.clear();
        self.verified(peds, &plan, |peds, m| {
            peds.iter()
                .map(|p| self.run_inner(p, Integrator::Fast, None, m).0)
                .collect()
        })
        .pop()
        .expect("one result")
    }

    /// Runs with the per-run fast scheme at `m` steps per pacing period, without error
    /// control: [`Design::run_at`] for one run, never through the lockstep kernel (tests
    /// hold the two paths to the same results at one step count).
    pub fn run_single_at(&self, pedestrian: &Pedestrian, m: usize) -> RunResult {
        self.run_inner(pedestrian, Integrator::Fast, None, m).0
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
            Integrator::Fast => d.run(pedestrian),
            Integrator::Reference => d.run_inner(pedestrian, integrator, None, 0).0,
        }
    }

    fn run_inner(
        &self,
        pedestrian: &Pedestrian,
        integrator: Integrator,
        history_dt: Option<f64>,
        steps_per_period: usize,
    ) -> (RunResult, Option<History>) {
        let speed = pedestrian.speed_m_per_s();
        let fail = |status: Status, error: String| RunResult {
            status,
            speed_m_per_s: speed,
            responses: Responses::NAN,
            error: Some(error),
            accuracy: None,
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
        let mut accuracy = None;
        let (out, hist) = match (integrator, &self.fast, history_dt) {
            (Integrator::Fast, Some(fs), None) => {
                let m = steps_per_period.max(MIN_STEPS_PER_PERIOD);
                let (status, responses, error) =
                    crate::fast::integrate(fs, sys, &load, pedestrian.load_model, m);
                accuracy = Some(unknown_accuracy(m));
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
                accuracy,
            },
            hist,
        )
    }
}

/// The accuracy record of a run at `m` steps per pacing period whose error has not been
/// estimated (yet).
fn unknown_accuracy(m: usize) -> Accuracy {
    Accuracy {
        steps_per_period: m as u32,
        est_rel_err: f64::NAN,
        met: false,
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
    use crate::test_models::{bench_pacing_hz, default_cases};

    /// Every pacing frequency of the bench runs in lockstep at every step count of the
    /// ladder, in every default case (a fixed cap on the step once sent the runs below
    /// 1.67 Hz to the per-run scheme at coarse counts; tests/instruction_sets.rs relies on
    /// these runs going through the kernel).
    #[test]
    fn every_bench_frequency_runs_in_lockstep_at_every_ladder_count() {
        for (name, m) in default_cases() {
            let d = Design::new(&m).unwrap();
            for mm in STEP_LADDER {
                let sd = d.step_data(mm).expect("a step-length walker is tabulated");
                for p in m.pedestrians_at(&bench_pacing_hz()) {
                    let load =
                        PedestrianLoad::new(&p, m.bridge.length_m, m.bridge.gravity_m_per_s2);
                    assert!(
                        sd.accepts(&load, p.load_model, mm),
                        "{name}, {mm} steps: f_p {} falls out of lockstep",
                        p.fp_hz
                    );
                }
            }
        }
        assert_eq!(crate::fast::steps_in_period(1.0 / 1.5, 5), 5);
        assert_eq!(crate::fast::steps_in_period(1.0 / 1.5, 6), 6);
        assert_eq!(crate::fast::steps_in_period(1.0 / 0.5, 16), 20);
    }

    /// The probes are spread over the runs, first and last included, without repeats.
    #[test]
    fn probes_spread_over_the_runs() {
        assert_eq!(probe_indices(3), vec![0, 1, 2]);
        assert_eq!(probe_indices(8), (0..8).collect::<Vec<_>>());
        let p = probe_indices(51);
        assert_eq!(p.len(), PROBES);
        assert_eq!((p[0], p[PROBES - 1]), (0, 50));
        assert!(p.windows(2).all(|w| w[0] < w[1]));
        let p = probe_indices(9);
        assert_eq!((p.len(), p[0], *p.last().unwrap()), (8, 0, 8));
    }
}
