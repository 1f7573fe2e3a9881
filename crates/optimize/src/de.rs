//! Differential evolution: the settings, the state (a plain serializable
//! value) and one synchronous generation.
//!
//! The variant is chosen by [`Strategy`] (default DE/rand/1/bin) with
//! binomial crossover. Generation 0 is a Latin-hypercube initial population;
//! every later generation builds one trial per member, evaluates all trials
//! (in parallel, in a fixed order) and keeps, slot by slot, the trial when it
//! is no worse than its target under Deb's feasibility rules. All random
//! numbers of a generation are drawn serially before its evaluation, so the
//! trajectory does not depend on the number of threads.
//!
//! Bounds: a mutant component outside its bounds is reflected once at the
//! violated bound; if still outside, it is re-sampled uniformly inside.
//!
//! ## References
//! - R. Storn, K. Price, "Differential evolution – a simple and efficient
//!   heuristic for global optimization over continuous spaces", J. Global
//!   Optim. 11 (1997) 341–359.
//! - K. Price, R. Storn, J. Lampinen, *Differential Evolution: A Practical
//!   Approach to Global Optimization*, Springer 2005 (dither, bounce-back).

use crate::evolution::{evaluate_all, Evolution};
use crate::problem::{Evaluation, Problem};
use crate::rng::Rng;
use serde::{Deserialize, Serialize};

/// The DE mutation strategy (all with binomial crossover).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Strategy {
    /// DE/rand/1/bin: v = x_r0 + F·(x_r1 − x_r2).
    #[serde(rename = "rand/1/bin")]
    Rand1Bin,
    /// DE/best/1/bin: v = x_best + F·(x_r0 − x_r1).
    #[serde(rename = "best/1/bin")]
    Best1Bin,
    /// DE/current-to-best/1/bin: v = x_i + F·(x_best − x_i) + F·(x_r0 − x_r1).
    #[serde(rename = "current-to-best/1/bin")]
    CurrentToBest1Bin,
}

impl Strategy {
    /// Every strategy with its job-file name.
    pub const ALL: [(Strategy, &'static str); 3] = [
        (Strategy::Rand1Bin, "rand/1/bin"),
        (Strategy::Best1Bin, "best/1/bin"),
        (Strategy::CurrentToBest1Bin, "current-to-best/1/bin"),
    ];

    /// The job-file name.
    pub fn name(self) -> &'static str {
        Strategy::ALL
            .iter()
            .find(|(s, _)| *s == self)
            .map(|(_, n)| *n)
            .unwrap_or("?")
    }

    /// Parses a job-file name.
    pub fn from_name(name: &str) -> Option<Strategy> {
        Strategy::ALL
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(s, _)| *s)
    }
}

/// The differential weight F.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Weight {
    /// A constant F.
    Constant(f64),
    /// Dither: F drawn uniformly from [low, high) once per generation.
    Dither(f64, f64),
}

/// Settings of the differential evolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DeSettings {
    /// Population size NP (≥ 4).
    pub population: usize,
    /// Number of generations, counting the initial population as generation 0.
    pub generations: usize,
    /// Seed of the random number generator.
    pub seed: u64,
    /// Mutation strategy.
    pub strategy: Strategy,
    /// Differential weight F.
    pub f: Weight,
    /// Crossover probability CR, in [0, 1].
    pub cr: f64,
}

impl Default for DeSettings {
    fn default() -> Self {
        DeSettings {
            population: 50,
            generations: 50,
            seed: 1,
            strategy: Strategy::Rand1Bin,
            f: Weight::Constant(0.7),
            cr: 0.9,
        }
    }
}

/// One evaluated point of the search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// DE generation (0 = initial population); `generations` for the local refinement.
    pub generation: usize,
    /// Index within the generation, counting from 0 (the population slot in DE;
    /// the evaluation order in the local refinement).
    pub index: usize,
    /// The point.
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: Evaluation,
}

/// The state of the DE between generations: everything needed to continue.
#[derive(Debug, Clone, PartialEq)]
pub struct DeState {
    /// The population, its evaluations, the random state and the counters.
    pub evolution: Evolution<Evaluation>,
    /// The best record so far (first found among equals).
    pub best: Option<Record>,
}

impl DeState {
    /// The state before the first generation.
    pub fn new(settings: &DeSettings) -> DeState {
        DeState {
            evolution: Evolution::new(settings.seed),
            best: None,
        }
    }

    /// Index of the best member of the population (lowest index among equals).
    pub fn best_index(&self) -> usize {
        let mut b = 0;
        for i in 1..self.evolution.fitness.len() {
            if self.evolution.fitness[i].deb_cmp(&self.evolution.fitness[b])
                == std::cmp::Ordering::Less
            {
                b = i;
            }
        }
        b
    }

    /// Whether all generations are done.
    pub fn finished(&self, settings: &DeSettings) -> bool {
        self.evolution.finished(settings.generations)
    }

    fn note(&mut self, r: &Record) {
        let better = match &self.best {
            None => true,
            Some(b) => r.eval.deb_cmp(&b.eval) == std::cmp::Ordering::Less,
        };
        if better {
            self.best = Some(r.clone());
        }
    }
}

/// Latin-hypercube sample of `n` points in `bounds`.
pub fn latin_hypercube(bounds: &[[f64; 2]], n: usize, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![0.0; bounds.len()]; n];
    for (j, b) in bounds.iter().enumerate() {
        let perm = rng.permutation(n);
        for (i, p) in pts.iter_mut().enumerate() {
            let u = (perm[i] as f64 + rng.uniform()) / n as f64;
            p[j] = b[0] + u * (b[1] - b[0]);
        }
    }
    pts
}

fn into_bounds(v: f64, b: [f64; 2], rng: &mut Rng) -> f64 {
    let mut y = v;
    if y < b[0] {
        y = 2.0 * b[0] - y;
    } else if y > b[1] {
        y = 2.0 * b[1] - y;
    }
    if !(b[0]..=b[1]).contains(&y) || !y.is_finite() {
        y = rng.uniform_in(b[0], b[1]);
    }
    y
}

/// The trial points of the next generation (draws from `state.evolution.rng`).
pub fn trials(settings: &DeSettings, bounds: &[[f64; 2]], state: &mut DeState) -> Vec<Vec<f64>> {
    let np = state.evolution.population.len();
    let dim = bounds.len();
    let f = match settings.f {
        Weight::Constant(f) => f,
        Weight::Dither(lo, hi) => state.evolution.rng.uniform_in(lo, hi),
    };
    let best = state.best_index();
    let mut out = Vec::with_capacity(np);
    for i in 0..np {
        let pop = &state.evolution.population;
        let r = state.evolution.rng.distinct_excluding(np, 3, i);
        let mutant: Vec<f64> = (0..dim)
            .map(|j| match settings.strategy {
                Strategy::Rand1Bin => pop[r[0]][j] + f * (pop[r[1]][j] - pop[r[2]][j]),
                Strategy::Best1Bin => pop[best][j] + f * (pop[r[0]][j] - pop[r[1]][j]),
                Strategy::CurrentToBest1Bin => {
                    pop[i][j] + f * (pop[best][j] - pop[i][j]) + f * (pop[r[0]][j] - pop[r[1]][j])
                }
            })
            .collect();
        let jrand = state.evolution.rng.below(dim);
        let mut trial = pop[i].clone();
        for j in 0..dim {
            let u = state.evolution.rng.uniform();
            if u < settings.cr || j == jrand {
                trial[j] = into_bounds(mutant[j], bounds[j], &mut state.evolution.rng);
            }
        }
        out.push(trial);
    }
    out
}

/// Runs the next generation (the initial population if none yet) and returns its records.
pub fn generation<P: Problem + ?Sized>(
    problem: &P,
    settings: &DeSettings,
    state: &mut DeState,
) -> Vec<Record> {
    let bounds = problem.bounds();
    let g = state.evolution.generations_done;
    let points = if g == 0 {
        latin_hypercube(&bounds, settings.population, &mut state.evolution.rng)
    } else {
        trials(settings, &bounds, state)
    };
    let evals = evaluate_all(&points, |x| problem.evaluate(x));
    let records: Vec<Record> = points
        .into_iter()
        .zip(evals)
        .enumerate()
        .map(|(index, (x, eval))| Record {
            generation: g,
            index,
            x,
            eval,
        })
        .collect();
    if g == 0 {
        state.evolution.population = records.iter().map(|r| r.x.clone()).collect();
        state.evolution.fitness = records.iter().map(|r| r.eval.clone()).collect();
    } else {
        for r in &records {
            if r.eval.no_worse_than(&state.evolution.fitness[r.index]) {
                state.evolution.population[r.index] = r.x.clone();
                state.evolution.fitness[r.index] = r.eval.clone();
            }
        }
    }
    for r in &records {
        state.note(r);
    }
    state.evolution.evaluations += records.len() as u64;
    state.evolution.generations_done += 1;
    records
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_problems::{TestFunction, TestProblem};

    /// The default settings with `population` members and `generations` generations.
    fn sized(population: usize, generations: usize) -> DeSettings {
        DeSettings {
            population,
            generations,
            ..DeSettings::default()
        }
    }

    fn run_all(p: &TestProblem, s: &DeSettings) -> DeState {
        let mut st = DeState::new(s);
        while !st.finished(s) {
            generation(p, s, &mut st);
        }
        st
    }

    #[test]
    fn latin_hypercube_has_one_point_per_stratum() {
        let mut rng = Rng::seed_from_u64(5);
        let b = [[0.0, 1.0], [10.0, 20.0]];
        let pts = latin_hypercube(&b, 8, &mut rng);
        for (j, bj) in b.iter().enumerate() {
            let mut strata: Vec<usize> = pts
                .iter()
                .map(|p| ((p[j] - bj[0]) / (bj[1] - bj[0]) * 8.0).floor() as usize)
                .collect();
            strata.sort();
            assert_eq!(strata, (0..8).collect::<Vec<_>>());
        }
    }

    #[test]
    fn trials_stay_in_bounds() {
        let s = DeSettings {
            population: 10,
            f: Weight::Constant(1.9),
            ..DeSettings::default()
        };
        let p = TestProblem::new(TestFunction::Sphere, 3);
        let mut st = DeState::new(&s);
        generation(&p, &s, &mut st);
        for _ in 0..20 {
            for t in trials(&s, &p.bounds(), &mut st) {
                assert!(t.iter().all(|v| (-5.0..=5.0).contains(v)), "{t:?}");
            }
        }
    }

    #[test]
    fn every_strategy_converges_on_the_sphere() {
        let p = TestProblem::new(TestFunction::Sphere, 3);
        for (strategy, _) in Strategy::ALL {
            let s = DeSettings {
                strategy,
                ..sized(20, 120)
            };
            let st = run_all(&p, &s);
            let best = st.best.unwrap();
            assert!(
                best.eval.objective < 1e-6,
                "{strategy:?}: {}",
                best.eval.objective
            );
            assert_eq!(st.evolution.evaluations, 20 * 120);
        }
    }

    #[test]
    fn dithered_de_finds_the_rastrigin_minimum() {
        let p = TestProblem::new(TestFunction::Rastrigin, 2);
        let s = DeSettings {
            f: Weight::Dither(0.5, 1.0),
            ..sized(30, 150)
        };
        let best = run_all(&p, &s).best.unwrap();
        let m = p.minimizer();
        assert!(
            best.x.iter().zip(&m).all(|(a, b)| (a - b).abs() < 1e-3),
            "{:?}",
            best.x
        );
    }

    #[test]
    fn population_best_is_elitist_and_matches_overall_best() {
        let p = TestProblem::new(TestFunction::Rosenbrock, 3);
        let s = sized(12, 30);
        let mut st = DeState::new(&s);
        let mut last = f64::INFINITY;
        while !st.finished(&s) {
            generation(&p, &s, &mut st);
            let b = st.evolution.fitness[st.best_index()].objective;
            assert!(b <= last);
            last = b;
        }
        assert_eq!(st.best.unwrap().eval.objective, last);
    }
}
