//! The generic minimization problem the search works on, and the ordering of
//! evaluations (Deb's feasibility rules).
//!
//! ## References
//! - K. Deb, "An efficient constraint handling method for genetic
//!   algorithms", Comput. Methods Appl. Mech. Engrg. 186 (2000) 311–338.

use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// The result of evaluating one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The objective (to be minimized); NaN when it could not be computed.
    pub objective: f64,
    /// The candidate satisfies every constraint.
    pub feasible: bool,
    /// Total constraint violation, ≥ 0 (0 when feasible); larger is worse.
    pub violation: f64,
    /// Outcome name (`ok`, `inadmissible`, `unstable`, `stroke_exceeded`, ...).
    pub status: String,
    /// Derived quantities, in the order of [`Problem::derived_names`].
    pub derived: Vec<f64>,
}

impl Evaluation {
    /// A feasible evaluation with objective `objective` and no derived values.
    pub fn feasible(objective: f64) -> Evaluation {
        Evaluation {
            objective,
            feasible: true,
            violation: 0.0,
            status: "ok".into(),
            derived: Vec::new(),
        }
    }

    /// Deb's feasibility rules as a total order ("less" is better): a feasible
    /// evaluation beats an infeasible one; two feasible ones compare by
    /// objective; two infeasible ones by violation. A NaN objective or violation compares as worst.
    pub fn deb_cmp(&self, other: &Evaluation) -> Ordering {
        fn key(v: f64) -> f64 {
            if v.is_nan() {
                f64::INFINITY
            } else {
                v
            }
        }
        // A "feasible" evaluation without an objective counts as the worst infeasible one.
        fn infeasibility(e: &Evaluation) -> Option<f64> {
            match (e.feasible, e.objective.is_nan()) {
                (true, false) => None,
                (true, true) => Some(f64::INFINITY),
                (false, _) => Some(key(e.violation)),
            }
        }
        match (infeasibility(self), infeasibility(other)) {
            (None, Some(_)) => Ordering::Less,
            (Some(_), None) => Ordering::Greater,
            (None, None) => key(self.objective).total_cmp(&key(other.objective)),
            (Some(a), Some(b)) => a.total_cmp(&b),
        }
    }

    /// `self` is at least as good as `other` under Deb's rules.
    pub fn no_worse_than(&self, other: &Evaluation) -> bool {
        self.deb_cmp(other) != Ordering::Greater
    }
}

/// A bounded minimization problem. `evaluate` must be pure (the same `x`
/// gives the same evaluation) so that the search is reproducible whatever
/// the thread count.
pub trait Problem: Sync {
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Bounds `[low, high]` of each variable, low < high.
    fn bounds(&self) -> Vec<[f64; 2]>;
    /// Evaluates one candidate `x` (inside the bounds).
    fn evaluate(&self, x: &[f64]) -> Evaluation;
    /// Column names of the variables in outputs.
    fn variable_names(&self) -> Vec<String> {
        (0..self.dim()).map(|i| format!("x{}", i + 1)).collect()
    }
    /// Names of [`Evaluation::derived`] entries.
    fn derived_names(&self) -> Vec<String> {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn infeasible(v: f64) -> Evaluation {
        Evaluation {
            objective: 0.0,
            feasible: false,
            violation: v,
            status: "x".into(),
            derived: vec![],
        }
    }

    #[test]
    fn deb_rules() {
        let f1 = Evaluation::feasible(1.0);
        let f2 = Evaluation::feasible(2.0);
        assert_eq!(f1.deb_cmp(&f2), Ordering::Less);
        assert_eq!(
            f2.deb_cmp(&infeasible(0.1)),
            Ordering::Less,
            "feasible beats infeasible whatever the objective"
        );
        assert_eq!(infeasible(0.1).deb_cmp(&infeasible(0.2)), Ordering::Less);
        assert_eq!(
            Evaluation::feasible(f64::NAN).deb_cmp(&infeasible(1e9)),
            Ordering::Greater
        );
        assert!(f1.no_worse_than(&f1.clone()));
    }
}
