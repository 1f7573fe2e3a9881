//! Modal basis of the beam on end springs (MODEL.md §3).
//!
//! TODO(helper): implement. Public API below is fixed.

use crate::error::SolverError;
use crate::model::Bridge;

/// Mode shapes and natural frequencies of the deck on end springs k_L, k_R,
/// normalized to unit modal mass (∫ m φ_r² dx = 1).
#[derive(Debug, Clone)]
pub struct ModalBasis {
    omega: Vec<f64>,
}

impl ModalBasis {
    /// Computes the first `modes` modes. `k_left_n_per_m`/`k_right_n_per_m` in [0, ∞]; `f64::INFINITY` is a rigid end.
    pub fn new(
        bridge: &Bridge,
        k_left_n_per_m: f64,
        k_right_n_per_m: f64,
        modes: usize,
    ) -> Result<ModalBasis, SolverError> {
        let _ = (bridge, k_left_n_per_m, k_right_n_per_m, modes);
        unimplemented!()
    }
    /// Number of modes N.
    pub fn len(&self) -> usize {
        self.omega.len()
    }
    /// True when there are no modes.
    pub fn is_empty(&self) -> bool {
        self.omega.is_empty()
    }
    /// Circular natural frequencies ω_r, rad/s, ascending.
    pub fn omega_rad_s(&self) -> &[f64] {
        &self.omega
    }
    /// Natural frequencies f_r = ω_r/2π, Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.omega.iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect()
    }
    /// φ_r(x) for every mode r, written to `out` (length N). Unit: 1/sqrt(kg).
    pub fn shapes_at(&self, x_m: f64, out: &mut [f64]) {
        let _ = (x_m, out);
        unimplemented!()
    }
    /// The `order`-th x-derivative (0..=3) of φ_r at x for every mode.
    pub fn derivatives_at(&self, x_m: f64, order: u32, out: &mut [f64]) {
        let _ = (x_m, order, out);
        unimplemented!()
    }
}
