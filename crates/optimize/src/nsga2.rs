//! NSGA-II: the multi-objective search of `[optimize] objectives` (two to four
//! objectives, each minimized), as a plain serializable state and one
//! synchronous generation.
//!
//! Generation 0 is a Latin-hypercube population of N points. Every later
//! generation draws N offspring, pairs of parents chosen by binary tournament
//! (constraint violation, then rank, then crowding distance, then a coin),
//! crossed by simulated binary crossover (SBX) and mutated by polynomial
//! mutation, as in Deb's reference code and pymoo. Parents and offspring (2N)
//! are sorted into fronts by the fast non-dominated sort under Deb's
//! constraint-domination (a feasible point dominates an infeasible one; of two
//! infeasible points the one with the smaller violation dominates; of two
//! feasible points Pareto dominance decides), and the next population is
//! filled front by front, the last front by decreasing crowding distance.
//!
//! All random numbers of a generation are drawn serially before its
//! evaluations, which run in parallel in a fixed order, so the trajectory is
//! the same for any thread count. Ties are broken by index.
//!
//! Besides the population the state keeps the *archive*: every feasible
//! evaluation so far that no other feasible evaluation dominates (the Pareto
//! set of the whole search), and the hypervolume of the archive after every
//! generation with respect to a fixed reference point.
//!
//! ## References
//! - K. Deb, A. Pratap, S. Agarwal, T. Meyarivan, "A fast and elitist
//!   multiobjective genetic algorithm: NSGA-II", IEEE Trans. Evol. Comput. 6
//!   (2002) 182–197.
//! - K. Deb, R. B. Agrawal, "Simulated binary crossover for continuous search
//!   space", Complex Systems 9 (1995) 115–148.
//! - K. Deb, M. Goyal, "A combined genetic adaptive search (GeneAS) for
//!   engineering design", Comput. Sci. Informatics 26 (1996) 30–45 (polynomial
//!   mutation).
//! - J. Blank, K. Deb, "pymoo: Multi-objective optimization in Python", IEEE
//!   Access 8 (2020) 89497–89509.

use crate::de::latin_hypercube;
use crate::evolution::{evaluate_all, Evolution};
use crate::rng::Rng;
use qzs_table::pareto::{dominates, hypervolume};
use serde::{Deserialize, Serialize};

/// Settings of NSGA-II.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Settings {
    /// Population size N (≥ 4).
    pub population: usize,
    /// Number of generations, counting the initial population as generation 0.
    pub generations: usize,
    /// Seed of the random number generator.
    pub seed: u64,
    /// Probability that a pair of parents is crossed (SBX), in [0, 1].
    pub crossover_probability: f64,
    /// Distribution index η_c of SBX (> 0; larger: children nearer their parents).
    pub crossover_eta: f64,
    /// Probability that one variable is mutated, in [0, 1]; `None`: 1 / number of variables.
    pub mutation_probability: Option<f64>,
    /// Distribution index η_m of the polynomial mutation (> 0).
    pub mutation_eta: f64,
    /// Reference point of the hypervolume, one value per objective; `None`: from the first
    /// generation with a feasible evaluation (see [`reference_from`]).
    pub reference_point: Option<Vec<f64>>,
}

impl Default for Nsga2Settings {
    fn default() -> Self {
        Nsga2Settings {
            population: 100,
            generations: 100,
            seed: 1,
            crossover_probability: 0.9,
            crossover_eta: 15.0,
            mutation_probability: None,
            mutation_eta: 20.0,
            reference_point: None,
        }
    }
}

/// The result of evaluating one candidate on several objectives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiEvaluation {
    /// The objective values (each minimized), in the order of [`MultiProblem::objective_names`]; NaN where not computed.
    pub objectives: Vec<f64>,
    /// The candidate satisfies every constraint.
    pub feasible: bool,
    /// Total constraint violation, ≥ 0 (0 when feasible).
    pub violation: f64,
    /// Outcome name (`ok`, `inadmissible`, `unstable`, ...).
    pub status: String,
    /// Derived quantities, in the order of [`MultiProblem::derived_names`].
    pub derived: Vec<f64>,
}

impl MultiEvaluation {
    /// A feasible evaluation with these objectives and no derived values.
    pub fn feasible(objectives: Vec<f64>) -> MultiEvaluation {
        MultiEvaluation {
            objectives,
            feasible: true,
            violation: 0.0,
            status: "ok".into(),
            derived: Vec::new(),
        }
    }

    /// The constraint violation used by the search: 0 for a feasible evaluation with finite
    /// objectives; otherwise the violation (at least the smallest positive number), infinite
    /// when it is NaN or the objectives of a "feasible" evaluation are not finite.
    pub fn cv(&self) -> f64 {
        let finite = self.objectives.iter().all(|v| v.is_finite());
        match (self.feasible, finite) {
            (true, true) => 0.0,
            (true, false) => f64::INFINITY,
            (false, _) if self.violation.is_nan() => f64::INFINITY,
            (false, _) => self.violation.max(f64::MIN_POSITIVE),
        }
    }
}

/// A bounded multi-objective minimization problem. `evaluate` must be pure.
pub trait MultiProblem: Sync {
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Bounds `[low, high]` of each variable, low < high.
    fn bounds(&self) -> Vec<[f64; 2]>;
    /// Names of the objectives (columns in outputs).
    fn objective_names(&self) -> Vec<String>;
    /// Evaluates one candidate `x` (inside the bounds).
    fn evaluate(&self, x: &[f64]) -> MultiEvaluation;
    /// Column names of the variables in outputs.
    fn variable_names(&self) -> Vec<String> {
        (0..self.dim()).map(|i| format!("x{}", i + 1)).collect()
    }
    /// Names of [`MultiEvaluation::derived`] entries.
    fn derived_names(&self) -> Vec<String> {
        Vec::new()
    }
}

/// One evaluated point of the search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiRecord {
    /// Generation (0 = initial population).
    pub generation: usize,
    /// Index within the generation, counting from 0.
    pub index: usize,
    /// The point.
    pub x: Vec<f64>,
    /// Its evaluation.
    pub eval: MultiEvaluation,
    /// Its non-domination rank, counting up from 1, among the points sorted in the generation
    /// that created it (the initial population, or parents and offspring together).
    pub rank: usize,
}

/// The state of NSGA-II between generations: everything needed to continue.
#[derive(Debug, Clone, PartialEq)]
pub struct Nsga2State {
    /// The population, its evaluations, the random state and the counters.
    pub evolution: Evolution<MultiEvaluation>,
    /// Rank of each member (counting up from 1).
    pub rank: Vec<usize>,
    /// Crowding distance of each member within its front.
    pub crowding: Vec<f64>,
    /// Every feasible evaluation no other feasible evaluation dominates, in the order found.
    pub archive: Vec<MultiRecord>,
    /// Reference point of the hypervolume (fixed once set).
    pub reference: Option<Vec<f64>>,
    /// Hypervolume of the archive after each generation (NaN before the reference is set).
    pub hypervolume: Vec<f64>,
}

impl Nsga2State {
    /// The state before the first generation.
    pub fn new(settings: &Nsga2Settings) -> Nsga2State {
        Nsga2State {
            evolution: Evolution::new(settings.seed),
            rank: Vec::new(),
            crowding: Vec::new(),
            archive: Vec::new(),
            reference: settings.reference_point.clone(),
            hypervolume: Vec::new(),
        }
    }

    /// Whether all generations are done.
    pub fn finished(&self, settings: &Nsga2Settings) -> bool {
        self.evolution.finished(settings.generations)
    }

    fn note(&mut self, r: &MultiRecord) {
        if r.eval.cv() > 0.0 {
            return;
        }
        let o = &r.eval.objectives;
        if self
            .archive
            .iter()
            .any(|a| dominates(&a.eval.objectives, o))
        {
            return;
        }
        self.archive.retain(|a| !dominates(o, &a.eval.objectives));
        self.archive.push(r.clone());
    }
}

/// Deb's constraint-domination of `a` over `b`.
pub fn constrained_dominates(a: &MultiEvaluation, b: &MultiEvaluation) -> bool {
    let (ca, cb) = (a.cv(), b.cv());
    match (ca == 0.0, cb == 0.0) {
        (true, true) => dominates(&a.objectives, &b.objectives),
        (true, false) => true,
        (false, true) => false,
        (false, false) => ca < cb,
    }
}

/// The fast non-dominated sort under constraint-domination: fronts of indices (first front
/// first; within a front increasing index).
pub fn fronts(evals: &[MultiEvaluation]) -> Vec<Vec<usize>> {
    let n = evals.len();
    let mut dominated_by_count = vec![0usize; n];
    let mut dominates_list: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if constrained_dominates(&evals[i], &evals[j]) {
                dominates_list[i].push(j);
                dominated_by_count[j] += 1;
            } else if constrained_dominates(&evals[j], &evals[i]) {
                dominates_list[j].push(i);
                dominated_by_count[i] += 1;
            }
        }
    }
    let mut out = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by_count[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates_list[i] {
                dominated_by_count[j] -= 1;
                if dominated_by_count[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        out.push(std::mem::replace(&mut current, next));
    }
    out
}

/// Crowding distances of the members of one front (in the order of `front`): infinite at the
/// ends of each objective's range, else the sum over objectives of the normalized gap between
/// the two neighbours. A front of infeasible points gets 0 everywhere.
pub fn crowding_distance(evals: &[MultiEvaluation], front: &[usize]) -> Vec<f64> {
    let n = front.len();
    let mut d = vec![0.0; n];
    if n == 0 || evals[front[0]].cv() > 0.0 {
        return d;
    }
    let m = evals[front[0]].objectives.len();
    for k in 0..m {
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            evals[front[a]].objectives[k]
                .total_cmp(&evals[front[b]].objectives[k])
                .then(a.cmp(&b))
        });
        let lo = evals[front[order[0]]].objectives[k];
        let hi = evals[front[order[n - 1]]].objectives[k];
        d[order[0]] = f64::INFINITY;
        d[order[n - 1]] = f64::INFINITY;
        if hi > lo {
            for w in 1..n.saturating_sub(1) {
                let gap = evals[front[order[w + 1]]].objectives[k]
                    - evals[front[order[w - 1]]].objectives[k];
                d[order[w]] += gap / (hi - lo);
            }
        }
    }
    d
}

/// Survival: the indices of `n` points of `evals` (front by front, the last front by decreasing
/// crowding distance), with their ranks and crowding distances; and the rank of every point.
pub fn survive(evals: &[MultiEvaluation], n: usize) -> (Vec<(usize, usize, f64)>, Vec<usize>) {
    let fs = fronts(evals);
    let mut rank_of = vec![0usize; evals.len()];
    let mut chosen = Vec::with_capacity(n);
    for (r, front) in fs.iter().enumerate() {
        for &i in front {
            rank_of[i] = r + 1;
        }
        if chosen.len() >= n {
            continue;
        }
        let cd = crowding_distance(evals, front);
        let mut members: Vec<usize> = (0..front.len()).collect();
        if chosen.len() + front.len() > n {
            members.sort_by(|&a, &b| cd[b].total_cmp(&cd[a]).then(a.cmp(&b)));
            members.truncate(n - chosen.len());
            members.sort_unstable();
        }
        for w in members {
            chosen.push((front[w], r + 1, cd[w]));
        }
    }
    (chosen, rank_of)
}

/// The reference point from a set of feasible objective vectors: per objective the largest
/// value plus a tenth of the range (a tenth of its magnitude, or 1, when the range is 0).
pub fn reference_from(points: &[&[f64]]) -> Option<Vec<f64>> {
    let first = points.first()?;
    let m = first.len();
    Some(
        (0..m)
            .map(|k| {
                let hi = points
                    .iter()
                    .map(|p| p[k])
                    .fold(f64::NEG_INFINITY, f64::max);
                let lo = points.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
                let margin = if hi > lo {
                    0.1 * (hi - lo)
                } else if hi != 0.0 {
                    0.1 * hi.abs()
                } else {
                    1.0
                };
                hi + margin
            })
            .collect(),
    )
}

/// Contestants for the binary tournaments: the members in random order, one shuffle of
/// the population after another (as Deb's code and pymoo draw them), so that every member
/// competes, and none against itself.
struct Contestants {
    order: Vec<usize>,
    next: usize,
}

impl Contestants {
    fn new() -> Contestants {
        Contestants {
            order: Vec::new(),
            next: 0,
        }
    }

    fn pair(&mut self, state: &mut Nsga2State, n: usize) -> (usize, usize) {
        let mut take = |state: &mut Nsga2State| {
            if self.next == self.order.len() {
                self.order = state.evolution.rng.permutation(n);
                self.next = 0;
            }
            self.next += 1;
            self.order[self.next - 1]
        };
        let a = take(state);
        let b = take(state);
        (a, b)
    }
}

/// The better of two population members by the crowded tournament (a coin on a tie).
fn tournament(state: &mut Nsga2State, n: usize, contestants: &mut Contestants) -> usize {
    let (a, b) = contestants.pair(state, n);
    let (ca, cb) = (
        state.evolution.fitness[a].cv(),
        state.evolution.fitness[b].cv(),
    );
    if ca > 0.0 || cb > 0.0 {
        if ca < cb {
            return a;
        }
        if cb < ca {
            return b;
        }
    } else {
        if state.rank[a] != state.rank[b] {
            return if state.rank[a] < state.rank[b] { a } else { b };
        }
        if state.crowding[a] != state.crowding[b] {
            return if state.crowding[a] > state.crowding[b] {
                a
            } else {
                b
            };
        }
    }
    if state.evolution.rng.uniform() < 0.5 {
        a
    } else {
        b
    }
}

/// SBX of two parents within bounds (Deb's reference implementation: each variable crossed
/// with probability 1/2, children swapped with probability 1/2).
// One index runs over both parents, both children and the bounds.
#[allow(clippy::needless_range_loop)]
fn sbx(p1: &[f64], p2: &[f64], bounds: &[[f64; 2]], eta: f64, rng: &mut Rng) -> [Vec<f64>; 2] {
    let mut c1 = p1.to_vec();
    let mut c2 = p2.to_vec();
    for j in 0..p1.len() {
        if rng.uniform() > 0.5 {
            continue;
        }
        let (a, b) = (p1[j], p2[j]);
        if (a - b).abs() <= 1e-14 {
            continue;
        }
        let [yl, yu] = bounds[j];
        let (y1, y2) = (a.min(b), a.max(b));
        let u = rng.uniform();
        let betaq = |beta: f64| {
            let alpha = 2.0 - beta.powf(-(eta + 1.0));
            if u <= 1.0 / alpha {
                (u * alpha).powf(1.0 / (eta + 1.0))
            } else {
                (1.0 / (2.0 - u * alpha)).powf(1.0 / (eta + 1.0))
            }
        };
        let bq1 = betaq(1.0 + 2.0 * (y1 - yl) / (y2 - y1));
        let bq2 = betaq(1.0 + 2.0 * (yu - y2) / (y2 - y1));
        let x1 = (0.5 * ((y1 + y2) - bq1 * (y2 - y1))).clamp(yl, yu);
        let x2 = (0.5 * ((y1 + y2) + bq2 * (y2 - y1))).clamp(yl, yu);
        if rng.uniform() <= 0.5 {
            c1[j] = x2;
            c2[j] = x1;
        } else {
            c1[j] = x1;
            c2[j] = x2;
        }
    }
    [c1, c2]
}

/// Polynomial mutation within bounds (Deb's reference implementation).
fn mutate(x: &mut [f64], bounds: &[[f64; 2]], prob: f64, eta: f64, rng: &mut Rng) {
    for (xj, &[yl, yu]) in x.iter_mut().zip(bounds) {
        if rng.uniform() >= prob {
            continue;
        }
        let y = *xj;
        let (d1, d2) = ((y - yl) / (yu - yl), (yu - y) / (yu - yl));
        let r = rng.uniform();
        let pow = 1.0 / (eta + 1.0);
        let dq = if r <= 0.5 {
            let v = 2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1).powf(eta + 1.0);
            v.powf(pow) - 1.0
        } else {
            let v = 2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2).powf(eta + 1.0);
            1.0 - v.powf(pow)
        };
        *xj = (y + dq * (yu - yl)).clamp(yl, yu);
    }
}

/// The offspring of the next generation (draws from `state.evolution.rng`).
pub fn offspring(
    settings: &Nsga2Settings,
    bounds: &[[f64; 2]],
    state: &mut Nsga2State,
) -> Vec<Vec<f64>> {
    let n = state.evolution.population.len();
    let pm = settings
        .mutation_probability
        .unwrap_or(1.0 / bounds.len().max(1) as f64);
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(n + 1);
    // A child equal to a member or to an earlier child is dropped and mated again (as
    // pymoo's eliminate_duplicates): it would cost an evaluation for nothing, and a copy
    // of a front member would be a second row of the Pareto set. After `n · 100` matings
    // that bring nothing new (a population collapsed onto a bound) duplicates are kept.
    let key = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    let mut seen: std::collections::HashSet<Vec<u64>> =
        state.evolution.population.iter().map(|x| key(x)).collect();
    let mut contestants = Contestants::new();
    let mut matings = 0usize;
    while out.len() < n {
        matings += 1;
        let keep_duplicates = matings > 100 * n;
        let a = tournament(state, n, &mut contestants);
        let b = tournament(state, n, &mut contestants);
        let (pa, pb) = (
            state.evolution.population[a].clone(),
            state.evolution.population[b].clone(),
        );
        let mut kids = if state.evolution.rng.uniform() <= settings.crossover_probability {
            sbx(
                &pa,
                &pb,
                bounds,
                settings.crossover_eta,
                &mut state.evolution.rng,
            )
        } else {
            [pa, pb]
        };
        for k in kids.iter_mut() {
            mutate(
                k,
                bounds,
                pm,
                settings.mutation_eta,
                &mut state.evolution.rng,
            );
        }
        for k in kids {
            if seen.insert(key(&k)) || keep_duplicates {
                out.push(k);
            }
        }
    }
    out.truncate(n);
    out
}

/// Runs one generation (the initial population when none is done), updates the state and
/// returns the records of the new evaluations with their ranks.
pub fn generation<P: MultiProblem + ?Sized>(
    problem: &P,
    settings: &Nsga2Settings,
    state: &mut Nsga2State,
) -> Vec<MultiRecord> {
    let bounds = problem.bounds();
    let g = state.evolution.generations_done;
    let n = settings.population;
    let points = if g == 0 {
        latin_hypercube(&bounds, n, &mut state.evolution.rng)
    } else {
        offspring(settings, &bounds, state)
    };
    let evals = evaluate_all(&points, |x| problem.evaluate(x));
    state.evolution.evaluations += evals.len() as u64;
    // Parents first, then offspring: ties in the sort go to the parents.
    let parents = if g == 0 {
        0
    } else {
        state.evolution.population.len()
    };
    let mut all_x = std::mem::take(&mut state.evolution.population);
    let mut all_e = std::mem::take(&mut state.evolution.fitness);
    all_x.extend(points.iter().cloned());
    all_e.extend(evals.iter().cloned());
    let (chosen, rank_of) = survive(&all_e, n);
    state.evolution.population = chosen.iter().map(|c| all_x[c.0].clone()).collect();
    state.evolution.fitness = chosen.iter().map(|c| all_e[c.0].clone()).collect();
    state.rank = chosen.iter().map(|c| c.1).collect();
    state.crowding = chosen.iter().map(|c| c.2).collect();
    let records: Vec<MultiRecord> = points
        .into_iter()
        .zip(evals)
        .enumerate()
        .map(|(i, (x, eval))| MultiRecord {
            generation: g,
            index: i,
            x,
            eval,
            rank: rank_of[parents + i],
        })
        .collect();
    for r in &records {
        state.note(r);
    }
    if state.reference.is_none() {
        let feasible: Vec<&[f64]> = records
            .iter()
            .filter(|r| r.eval.cv() == 0.0)
            .map(|r| r.eval.objectives.as_slice())
            .collect();
        state.reference = reference_from(&feasible);
    }
    let hv = match &state.reference {
        Some(r) => {
            let pts: Vec<Vec<f64>> = state
                .archive
                .iter()
                .map(|a| a.eval.objectives.clone())
                .collect();
            hypervolume(&pts, r)
        }
        None => f64::NAN,
    };
    state.hypervolume.push(hv);
    state.evolution.generations_done += 1;
    records
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_problems::{Zdt, ZdtProblem};

    #[test]
    fn sort_and_crowding_on_a_small_set() {
        let e = |a: f64, b: f64| MultiEvaluation::feasible(vec![a, b]);
        let mut bad = e(0.0, 0.0);
        bad.feasible = false;
        bad.violation = 2.0;
        let mut worse = bad.clone();
        worse.violation = 3.0;
        let evals = vec![
            e(1.0, 4.0),
            e(2.0, 2.0),
            e(4.0, 1.0),
            e(3.0, 3.0),
            worse,
            bad,
            e(2.0, 2.0),
        ];
        let fs = fronts(&evals);
        assert_eq!(fs, vec![vec![0, 1, 2, 6], vec![3], vec![5], vec![4]]);
        let cd = crowding_distance(&evals, &fs[0]);
        assert!(cd[0].is_infinite() && cd[2].is_infinite());
        // 1 and 6 are equal: their neighbours in each objective are each other and an end.
        assert!(cd[1].is_finite() && cd[3].is_finite());
        let (chosen, ranks) = survive(&evals, 5);
        assert_eq!(ranks, vec![1, 1, 1, 2, 4, 3, 1]);
        let idx: Vec<usize> = chosen.iter().map(|c| c.0).collect();
        assert_eq!(idx, vec![0, 1, 2, 6, 3]);
        let (chosen, _) = survive(&evals, 3);
        let idx: Vec<usize> = chosen.iter().map(|c| c.0).collect();
        assert_eq!(idx.len(), 3);
        assert!(idx.contains(&0) && idx.contains(&2), "{idx:?}: ends kept");
    }

    #[test]
    fn operators_stay_in_bounds_and_are_reproducible() {
        let bounds = vec![[0.0, 1.0], [-2.0, 5.0], [10.0, 10.5]];
        let mut rng = Rng::seed_from_u64(4);
        for _ in 0..2000 {
            let p1: Vec<f64> = bounds.iter().map(|b| rng.uniform_in(b[0], b[1])).collect();
            let p2: Vec<f64> = bounds.iter().map(|b| rng.uniform_in(b[0], b[1])).collect();
            let [mut c1, c2] = sbx(&p1, &p2, &bounds, 15.0, &mut rng);
            mutate(&mut c1, &bounds, 0.5, 20.0, &mut rng);
            for c in [&c1, &c2] {
                for (v, b) in c.iter().zip(&bounds) {
                    assert!(*v >= b[0] && *v <= b[1], "{v} {b:?}");
                }
            }
        }
        let p = ZdtProblem::new(Zdt::Zdt1, 5);
        let s = Nsga2Settings {
            population: 12,
            generations: 4,
            ..Default::default()
        };
        let run = || {
            let mut st = Nsga2State::new(&s);
            while !st.finished(&s) {
                generation(&p, &s, &mut st);
            }
            st
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn offspring_repeat_no_member_and_no_other_child() {
        // Two variables with few crossovers and mutations: without the elimination about
        // a third of the children would be copies of their parents.
        let p = ZdtProblem::new(Zdt::Zdt1, 2);
        let s = Nsga2Settings {
            population: 16,
            generations: 6,
            crossover_probability: 0.5,
            mutation_probability: Some(0.2),
            ..Default::default()
        };
        let mut st = Nsga2State::new(&s);
        generation(&p, &s, &mut st);
        for _ in 0..5 {
            let parents: Vec<Vec<u64>> = st
                .evolution
                .population
                .iter()
                .map(|x| x.iter().map(|v| v.to_bits()).collect())
                .collect();
            let mut trial = st.clone();
            let kids = offspring(&s, &p.bounds(), &mut trial);
            assert_eq!(kids.len(), s.population);
            let mut all = parents.clone();
            for k in &kids {
                let bits: Vec<u64> = k.iter().map(|v| v.to_bits()).collect();
                assert!(!all.contains(&bits), "a child repeats {k:?}");
                all.push(bits);
            }
            generation(&p, &s, &mut st);
        }
    }

    #[test]
    fn every_member_enters_the_tournaments_and_never_meets_itself() {
        let s = Nsga2Settings {
            population: 10,
            ..Default::default()
        };
        let mut st = Nsga2State::new(&s);
        let mut c = Contestants::new();
        let mut count = vec![0; 10];
        for _ in 0..5 {
            let (a, b) = c.pair(&mut st, 10);
            assert_ne!(a, b);
            count[a] += 1;
            count[b] += 1;
        }
        assert_eq!(count, vec![1; 10], "one shuffle: each member once");
    }
}
