//! Analytic problems with known minima, for tests of the search and for the
//! CLI's hidden `--test-problem` flag (fast stand-ins for the bridge).

use crate::problem::{Evaluation, Problem};

/// Which analytic function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestFunction {
    /// Σ (x_i − c_i)², minimum 0 at c.
    Sphere,
    /// Rosenbrock in y = x − c + 1: minimum 0 at x = c.
    Rosenbrock,
    /// A mild Rastrigin, Σ [(x_i − c_i)² + 2·(1 − cos 2π(x_i − c_i))], minimum 0 at c.
    Rastrigin,
    /// Sphere around c subject to Σ x_i ≥ Σ c_i + 1: minimum on the
    /// constraint, at c + 1/n in every coordinate, value 1/n.
    ConstrainedSphere,
}

impl TestFunction {
    /// Parses `sphere`, `rosenbrock`, `rastrigin` or `constrained-sphere`.
    pub fn from_name(name: &str) -> Option<TestFunction> {
        match name {
            "sphere" => Some(TestFunction::Sphere),
            "rosenbrock" => Some(TestFunction::Rosenbrock),
            "rastrigin" => Some(TestFunction::Rastrigin),
            "constrained-sphere" => Some(TestFunction::ConstrainedSphere),
            _ => None,
        }
    }
}

/// An analytic test problem in `dim` variables on [−5, 5]ⁿ with its minimum
/// at a shifted centre c_i = 0.5 + 0.25·i (inside the bounds).
#[derive(Debug, Clone)]
pub struct TestProblem {
    /// The function.
    pub function: TestFunction,
    /// Number of variables.
    pub dim: usize,
    /// Artificial cost of one evaluation, ms (to make runs long enough to interrupt in tests).
    pub delay_ms: u64,
}

impl TestProblem {
    /// A problem without artificial delay.
    pub fn new(function: TestFunction, dim: usize) -> TestProblem {
        TestProblem {
            function,
            dim,
            delay_ms: 0,
        }
    }

    /// The shifted centre c.
    pub fn centre(&self) -> Vec<f64> {
        (0..self.dim).map(|i| 0.5 + 0.25 * i as f64).collect()
    }

    /// The known minimizer.
    pub fn minimizer(&self) -> Vec<f64> {
        let c = self.centre();
        match self.function {
            TestFunction::ConstrainedSphere => {
                c.iter().map(|ci| ci + 1.0 / self.dim as f64).collect()
            }
            _ => c,
        }
    }

    /// The known minimum value.
    pub fn minimum(&self) -> f64 {
        match self.function {
            TestFunction::ConstrainedSphere => 1.0 / self.dim as f64,
            _ => 0.0,
        }
    }
}

impl Problem for TestProblem {
    fn dim(&self) -> usize {
        self.dim
    }

    fn bounds(&self) -> Vec<[f64; 2]> {
        vec![[-5.0, 5.0]; self.dim]
    }

    fn evaluate(&self, x: &[f64]) -> Evaluation {
        if self.delay_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.delay_ms));
        }
        let c = self.centre();
        let d: Vec<f64> = x.iter().zip(&c).map(|(xi, ci)| xi - ci).collect();
        match self.function {
            TestFunction::Sphere => Evaluation::feasible(d.iter().map(|v| v * v).sum()),
            TestFunction::Rosenbrock => {
                let y: Vec<f64> = d.iter().map(|v| v + 1.0).collect();
                let f = y
                    .windows(2)
                    .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
                    .sum();
                Evaluation::feasible(f)
            }
            TestFunction::Rastrigin => {
                let f = d
                    .iter()
                    .map(|v| v * v + 2.0 * (1.0 - (2.0 * std::f64::consts::PI * v).cos()))
                    .sum();
                Evaluation::feasible(f)
            }
            TestFunction::ConstrainedSphere => {
                let f: f64 = d.iter().map(|v| v * v).sum();
                let g = 1.0 - d.iter().sum::<f64>(); // ≤ 0 when feasible
                if g <= 1e-12 {
                    Evaluation::feasible(f)
                } else {
                    Evaluation {
                        objective: f,
                        feasible: false,
                        violation: g,
                        status: "inadmissible".into(),
                        derived: Vec::new(),
                    }
                }
            }
        }
    }
}

/// Which ZDT problem (Zitzler, Deb, Thiele 2000): two objectives on [0, 1]ⁿ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zdt {
    /// Convex front f₂ = 1 − √f₁.
    Zdt1,
    /// Non-convex front f₂ = 1 − f₁².
    Zdt2,
}

/// A ZDT problem in `dim` variables, with its analytic Pareto front.
///
/// ## References
/// - E. Zitzler, K. Deb, L. Thiele, "Comparison of multiobjective evolutionary
///   algorithms: empirical results", Evol. Comput. 8 (2000) 173–195.
#[derive(Debug, Clone)]
pub struct ZdtProblem {
    /// Which problem.
    pub which: Zdt,
    /// Number of variables (30 in the original definition).
    pub dim: usize,
    /// Artificial cost of one evaluation, ms.
    pub delay_ms: u64,
}

impl ZdtProblem {
    /// A problem without artificial delay.
    pub fn new(which: Zdt, dim: usize) -> ZdtProblem {
        ZdtProblem {
            which,
            dim,
            delay_ms: 0,
        }
    }

    /// Parses `zdt1` or `zdt2`.
    pub fn from_name(name: &str) -> Option<Zdt> {
        match name {
            "zdt1" => Some(Zdt::Zdt1),
            "zdt2" => Some(Zdt::Zdt2),
            _ => None,
        }
    }

    /// `n` points of the analytic Pareto front, f₁ evenly spaced on [0, 1].
    pub fn front(&self, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let f1 = i as f64 / (n - 1).max(1) as f64;
                let f2 = match self.which {
                    Zdt::Zdt1 => 1.0 - f1.sqrt(),
                    Zdt::Zdt2 => 1.0 - f1 * f1,
                };
                [f1, f2]
            })
            .collect()
    }
}

/// Inverted generational distance: the mean, over the points of `front`, of the Euclidean
/// distance to the nearest point of `found`.
pub fn igd(front: &[[f64; 2]], found: &[Vec<f64>]) -> f64 {
    let sum: f64 = front
        .iter()
        .map(|r| {
            found
                .iter()
                .map(|p| ((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2)).sqrt())
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    sum / front.len() as f64
}

impl crate::nsga2::MultiProblem for ZdtProblem {
    fn dim(&self) -> usize {
        self.dim
    }
    fn bounds(&self) -> Vec<[f64; 2]> {
        vec![[0.0, 1.0]; self.dim]
    }
    fn objective_names(&self) -> Vec<String> {
        vec!["f1".into(), "f2".into()]
    }
    fn evaluate(&self, x: &[f64]) -> crate::nsga2::MultiEvaluation {
        if self.delay_ms > 0 {
            std::thread::sleep(std::time::Duration::from_millis(self.delay_ms));
        }
        let f1 = x[0];
        let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (self.dim - 1).max(1) as f64;
        let h = match self.which {
            Zdt::Zdt1 => 1.0 - (f1 / g).sqrt(),
            Zdt::Zdt2 => 1.0 - (f1 / g).powi(2),
        };
        crate::nsga2::MultiEvaluation::feasible(vec![f1, g * h])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_are_where_documented() {
        for f in [
            TestFunction::Sphere,
            TestFunction::Rosenbrock,
            TestFunction::Rastrigin,
            TestFunction::ConstrainedSphere,
        ] {
            let p = TestProblem::new(f, 3);
            let e = p.evaluate(&p.minimizer());
            assert!(e.feasible);
            assert!(
                (e.objective - p.minimum()).abs() < 1e-12,
                "{f:?}: {}",
                e.objective
            );
        }
    }
}
