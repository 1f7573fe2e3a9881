//! What both generational searches (differential evolution and NSGA-II) hold
//! between generations: the population, its evaluations, the random state and
//! the counters. Each search's state adds its own part (DE the best record,
//! NSGA-II ranks, crowding distances and the archive).

use crate::rng::Rng;
use rayon::prelude::*;

/// The population of a generational search between generations, with evaluations of type `E`.
#[derive(Debug, Clone, PartialEq)]
pub struct Evolution<E> {
    /// Generations completed (0 before the initial population is evaluated).
    pub generations_done: usize,
    /// Current population (empty before generation 0).
    pub population: Vec<Vec<f64>>,
    /// Evaluation of each member.
    pub fitness: Vec<E>,
    /// The random number generator, positioned after the last completed generation.
    pub rng: Rng,
    /// Evaluations so far.
    pub evaluations: u64,
}

impl<E> Evolution<E> {
    /// The state before the first generation, the random numbers seeded by `seed`.
    pub fn new(seed: u64) -> Evolution<E> {
        Evolution {
            generations_done: 0,
            population: Vec::new(),
            fitness: Vec::new(),
            rng: Rng::seed_from_u64(seed),
            evaluations: 0,
        }
    }

    /// Whether `generations` generations are done.
    pub fn finished(&self, generations: usize) -> bool {
        self.generations_done >= generations
    }
}

/// Evaluates `points` in parallel (in the current rayon pool) with `evaluate`, results in
/// input order: a generation of either search, or any batch of points.
pub fn evaluate_all<T: Send>(points: &[Vec<f64>], evaluate: impl Fn(&[f64]) -> T + Sync) -> Vec<T> {
    points.par_iter().map(|x| evaluate(x)).collect()
}
