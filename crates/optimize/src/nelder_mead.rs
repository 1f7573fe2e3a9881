//! Bounded Nelder–Mead refinement from the best point of the DE.
//!
//! The variables are scaled to the unit box [0, 1]ⁿ; every trial point
//! (reflection, expansion, contraction, shrink) is projected onto the box by
//! clamping. Vertices are ranked with Deb's feasibility rules instead of a
//! penalty (feasible by objective, infeasible by violation, any feasible
//! before any infeasible), which is all Nelder–Mead needs: it only compares.
//! Coefficients: reflection 1, expansion 2, contraction ½, shrink ½. The
//! initial simplex is the start point plus one step of `initial_step` (in
//! scaled units) along each axis, taken inwards at an upper bound. The
//! initial vertices and shrink steps are evaluated in parallel in a fixed
//! order; the rest is serial, so the result does not depend on threads.
//!
//! A run ends when every vertex is feasible, the objective spread is at most
//! `tolerance`·|f_best| and the simplex spread is at most `tolerance` in
//! scaled units, or when a simplex with an infeasible vertex has collapsed
//! below [`RESTART_SPREAD`] (typical against the β_s constraint). It is then restarted with a fresh
//! simplex at its best vertex, as long as a run improves on its start; the
//! whole refinement stops after `max_evaluations` evaluations.
//!
//! ## References
//! - J. A. Nelder, R. Mead, "A simplex method for function minimization",
//!   Comput. J. 7 (1965) 308–313.
//! - J. C. Lagarias et al., "Convergence properties of the Nelder–Mead
//!   simplex method in low dimensions", SIAM J. Optim. 9 (1998) 112–147.

use crate::de::Record;
use crate::problem::{Evaluation, Problem};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// Which local refinement runs after the DE.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum LocalMethod {
    /// Bounded Nelder–Mead (this module).
    #[serde(rename = "nelder-mead")]
    NelderMead,
    /// No local refinement.
    #[serde(rename = "none")]
    None,
}

impl LocalMethod {
    /// The job-file name.
    pub fn name(self) -> &'static str {
        match self {
            LocalMethod::NelderMead => "nelder-mead",
            LocalMethod::None => "none",
        }
    }
}

/// Settings of the local refinement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LocalSettings {
    /// The method.
    pub method: LocalMethod,
    /// Relative tolerance on the objective and on the simplex size (scaled units).
    pub tolerance: f64,
    /// Maximum number of evaluations.
    pub max_evaluations: usize,
    /// Initial simplex step, as a fraction of each variable's range.
    pub initial_step: f64,
}

impl Default for LocalSettings {
    fn default() -> Self {
        LocalSettings {
            method: LocalMethod::NelderMead,
            tolerance: 1e-6,
            max_evaluations: 200,
            initial_step: 0.05,
        }
    }
}

/// Simplex spread (scaled units) below which a run counts as collapsed and is restarted.
pub const RESTART_SPREAD: f64 = 1e-3;

struct Ctx<'a, P: Problem + ?Sized> {
    problem: &'a P,
    lo: Vec<f64>,
    span: Vec<f64>,
    generation: usize,
    max: usize,
    records: Vec<Record>,
}

impl<P: Problem + ?Sized> Ctx<'_, P> {
    fn to_x(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(self.lo.iter().zip(&self.span))
            .map(|(ui, (l, s))| l + ui.clamp(0.0, 1.0) * s)
            .collect()
    }
    fn left(&self) -> usize {
        self.max.saturating_sub(self.records.len())
    }
    /// Evaluates up to the budget, in parallel, in order; returns fewer when the budget runs out.
    fn eval_many(&mut self, us: &[Vec<f64>]) -> Vec<Evaluation> {
        let n = us.len().min(self.left());
        let xs: Vec<Vec<f64>> = us[..n].iter().map(|u| self.to_x(u)).collect();
        let evals: Vec<Evaluation> = xs.par_iter().map(|x| self.problem.evaluate(x)).collect();
        for (x, e) in xs.into_iter().zip(&evals) {
            let index = self.records.len();
            self.records.push(Record {
                generation: self.generation,
                index,
                x,
                eval: e.clone(),
            });
        }
        evals
    }
    fn eval(&mut self, u: &[f64]) -> Option<Evaluation> {
        self.eval_many(&[u.to_vec()]).pop()
    }
}

fn clamp01(u: Vec<f64>) -> Vec<f64> {
    u.into_iter().map(|v| v.clamp(0.0, 1.0)).collect()
}

fn lin(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    // a + t·(b − a)
    clamp01(a.iter().zip(b).map(|(ai, bi)| ai + t * (bi - ai)).collect())
}

/// Refines `start` with bounded Nelder–Mead; returns the records of its evaluations
/// (generation `generation`, index in evaluation order). `on_step` is called after
/// each iteration with the evaluations so far and the best evaluation.
pub fn nelder_mead<P: Problem + ?Sized>(
    problem: &P,
    settings: &LocalSettings,
    start: &Record,
    generation: usize,
    on_step: &mut dyn FnMut(usize, &Evaluation),
) -> Vec<Record> {
    let bounds = problem.bounds();
    let n = bounds.len();
    let lo: Vec<f64> = bounds.iter().map(|b| b[0]).collect();
    let span: Vec<f64> = bounds.iter().map(|b| b[1] - b[0]).collect();
    let mut ctx = Ctx {
        problem,
        lo,
        span,
        generation,
        max: settings.max_evaluations,
        records: Vec::new(),
    };
    if settings.method == LocalMethod::None || n == 0 || settings.max_evaluations == 0 {
        return ctx.records;
    }
    let u0: Vec<f64> = clamp01(
        start
            .x
            .iter()
            .zip(ctx.lo.iter().zip(&ctx.span))
            .map(|(x, (l, s))| (x - l) / s)
            .collect(),
    );
    let h = settings.initial_step;
    let mut start_u = u0;
    let mut start_e = start.eval.clone();
    'outer: loop {
        let u0 = start_u.clone();
        let others: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut u = u0.clone();
                u[i] = if u[i] + h <= 1.0 { u[i] + h } else { u[i] - h };
                u
            })
            .collect();
        let evals = ctx.eval_many(&others);
        let mut simplex: Vec<(Vec<f64>, Evaluation)> = vec![(u0, start_e.clone())];
        simplex.extend(others.into_iter().zip(evals));
        if simplex.len() < n + 1 {
            break 'outer;
        }
        loop {
            simplex.sort_by(|a, b| a.1.deb_cmp(&b.1));
            on_step(ctx.records.len(), &simplex[0].1);
            if ctx.left() == 0 {
                break 'outer;
            }
            let f0 = simplex[0].1.objective;
            let converged = simplex
                .iter()
                .all(|v| v.1.feasible && v.1.objective.is_finite())
                && simplex.iter().all(|v| {
                    (v.1.objective - f0).abs()
                        <= settings.tolerance * f0.abs().max(f64::MIN_POSITIVE)
                })
                && simplex.iter().all(|v| {
                    v.0.iter()
                        .zip(&simplex[0].0)
                        .all(|(a, b)| (a - b).abs() <= settings.tolerance)
                });
            let collapsed = simplex.iter().any(|v| !v.1.feasible)
                && simplex.iter().all(|v| {
                    v.0.iter()
                        .zip(&simplex[0].0)
                        .all(|(a, b)| (a - b).abs() <= RESTART_SPREAD)
                });
            if converged || collapsed {
                break;
            }
            let centroid: Vec<f64> = (0..n)
                .map(|j| simplex[..n].iter().map(|v| v.0[j]).sum::<f64>() / n as f64)
                .collect();
            let worst = simplex[n].clone();
            let xr = lin(&centroid, &worst.0, -1.0);
            let Some(er) = ctx.eval(&xr) else { break };
            if er.deb_cmp(&simplex[0].1) == Ordering::Less {
                let xe = lin(&centroid, &worst.0, -2.0);
                let Some(ee) = ctx.eval(&xe) else {
                    simplex[n] = (xr, er);
                    break 'outer;
                };
                simplex[n] = if ee.deb_cmp(&er) == Ordering::Less {
                    (xe, ee)
                } else {
                    (xr, er)
                };
                continue;
            }
            if er.deb_cmp(&simplex[n - 1].1) == Ordering::Less {
                simplex[n] = (xr, er);
                continue;
            }
            let outside = er.deb_cmp(&worst.1) == Ordering::Less;
            let xc = if outside {
                lin(&centroid, &xr, 0.5)
            } else {
                lin(&centroid, &worst.0, 0.5)
            };
            let Some(ec) = ctx.eval(&xc) else { break };
            let accept = if outside {
                ec.no_worse_than(&er)
            } else {
                ec.deb_cmp(&worst.1) == Ordering::Less
            };
            if accept {
                simplex[n] = (xc, ec);
                continue;
            }
            // Shrink towards the best vertex.
            let best_u = simplex[0].0.clone();
            let shrunk: Vec<Vec<f64>> = simplex[1..]
                .iter()
                .map(|v| lin(&best_u, &v.0, 0.5))
                .collect();
            let evals = ctx.eval_many(&shrunk);
            for (k, (u, e)) in shrunk.into_iter().zip(evals).enumerate() {
                simplex[k + 1] = (u, e);
            }
        }
        simplex.sort_by(|a, b| a.1.deb_cmp(&b.1));
        // Restart from the best vertex while a run improves on its start.
        if simplex[0].1.deb_cmp(&start_e) != Ordering::Less {
            break;
        }
        start_u = simplex[0].0.clone();
        start_e = simplex[0].1.clone();
    }
    ctx.records
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_problems::{TestFunction, TestProblem};

    fn start(p: &TestProblem, x: Vec<f64>) -> Record {
        let eval = p.evaluate(&x);
        Record {
            generation: 0,
            index: 0,
            x,
            eval,
        }
    }

    fn best(records: &[Record], s: &Record) -> Record {
        let mut b = s.clone();
        for r in records {
            if r.eval.deb_cmp(&b.eval) == Ordering::Less {
                b = r.clone();
            }
        }
        b
    }

    #[test]
    fn converges_on_shifted_rosenbrock_from_nearby() {
        let p = TestProblem::new(TestFunction::Rosenbrock, 2);
        let s = start(&p, vec![0.0, 1.5]);
        let settings = LocalSettings {
            max_evaluations: 2000,
            tolerance: 1e-10,
            ..LocalSettings::default()
        };
        let recs = nelder_mead(&p, &settings, &s, 7, &mut |_, _| {});
        let b = best(&recs, &s);
        assert!(b.eval.objective < 1e-8, "{}", b.eval.objective);
        assert!(recs.iter().all(|r| r.generation == 7));
        assert!(recs.iter().enumerate().all(|(i, r)| r.index == i));
    }

    #[test]
    fn respects_bounds_and_budget_with_minimum_on_a_bound() {
        // Sphere centred at 0.5, 0.75 but the box is cut at x1 ≤ 0 via a wrapper.
        struct Cut(TestProblem);
        impl Problem for Cut {
            fn dim(&self) -> usize {
                2
            }
            fn bounds(&self) -> Vec<[f64; 2]> {
                vec![[-5.0, 0.0], [-5.0, 5.0]]
            }
            fn evaluate(&self, x: &[f64]) -> Evaluation {
                self.0.evaluate(x)
            }
        }
        let p = Cut(TestProblem::new(TestFunction::Sphere, 2));
        let x = vec![-2.0, -2.0];
        let s = Record {
            generation: 0,
            index: 0,
            eval: p.evaluate(&x),
            x,
        };
        let settings = LocalSettings {
            max_evaluations: 150,
            ..LocalSettings::default()
        };
        let recs = nelder_mead(&p, &settings, &s, 1, &mut |_, _| {});
        assert!(recs.len() <= 150);
        assert!(recs.iter().all(|r| r.x[0] <= 0.0 && r.x[0] >= -5.0));
        let mut b = s.clone();
        for r in &recs {
            if r.eval.deb_cmp(&b.eval) == Ordering::Less {
                b = r.clone();
            }
        }
        assert!(
            b.x[0].abs() < 1e-4 && (b.x[1] - 0.75).abs() < 1e-3,
            "{:?}",
            b.x
        );
    }

    #[test]
    fn moves_from_infeasible_to_the_constrained_minimum() {
        let p = TestProblem::new(TestFunction::ConstrainedSphere, 2);
        let s = start(&p, vec![0.0, 0.0]);
        assert!(!s.eval.feasible);
        let settings = LocalSettings {
            max_evaluations: 400,
            ..LocalSettings::default()
        };
        let recs = nelder_mead(&p, &settings, &s, 1, &mut |_, _| {});
        let b = best(&recs, &s);
        assert!(b.eval.feasible);
        assert!(
            (b.eval.objective - p.minimum()).abs() < 1e-3,
            "{}",
            b.eval.objective
        );
    }

    #[test]
    fn none_method_evaluates_nothing() {
        let p = TestProblem::new(TestFunction::Sphere, 2);
        let s = start(&p, vec![1.0, 1.0]);
        let settings = LocalSettings {
            method: LocalMethod::None,
            ..LocalSettings::default()
        };
        assert!(nelder_mead(&p, &settings, &s, 1, &mut |_, _| {}).is_empty());
    }
}
