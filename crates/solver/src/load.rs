//! The walking pedestrian's vertical force (MODEL.md §4, study Eqs. 14–16).

use crate::model::Pedestrian;
use std::f64::consts::PI;

/// Dynamic load factors η_1..η_4 at pacing frequency `fp_hz` (study Eqs. 15–16).
pub fn dynamic_load_factors(fp_hz: f64) -> [f64; 4] {
    [
        (0.37 * (fp_hz - 0.95)).clamp(0.0, 0.5),
        0.054 + 0.0044 * fp_hz,
        0.026 + 0.0050 * fp_hz,
        0.010 + 0.0051 * fp_hz,
    ]
}

/// The resolved load of one run: G(t) = W·ramp(t)·(1 + Σ η_k cos(2π k f_p t + φ_k)) while 0 ≤ t ≤ L/v.
#[derive(Debug, Clone, PartialEq)]
pub struct PedestrianLoad {
    /// Weight W = m_p·g, N.
    pub weight_n: f64,
    /// Pedestrian mass m_p, kg.
    pub mass_kg: f64,
    /// Pacing frequency f_p, Hz.
    pub fp_hz: f64,
    /// η_k for k = 1..h (unused entries 0).
    pub eta: [f64; 4],
    /// φ_k, rad.
    pub phase_rad: [f64; 4],
    /// Number of harmonics h.
    pub harmonics: usize,
    /// Walking speed v, m/s.
    pub speed_m_per_s: f64,
    /// Entry ramp time, s.
    pub entry_ramp_s: f64,
    /// Time the pedestrian leaves, L/v, s.
    pub t_cross_s: f64,
    /// End of the simulation, L/v + tail, s.
    pub t_end_s: f64,
}

impl PedestrianLoad {
    /// Resolves a pedestrian on a span of `length_m` under gravity `gravity_m_per_s2`.
    pub fn new(p: &Pedestrian, length_m: f64, gravity_m_per_s2: f64) -> PedestrianLoad {
        let eta_all = dynamic_load_factors(p.fp_hz);
        let harmonics = (p.harmonics as usize).min(4);
        let mut eta = [0.0; 4];
        let mut phase_rad = [0.0; 4];
        for k in 0..harmonics {
            eta[k] = eta_all[k];
            phase_rad[k] = p.phases_rad.get(k).copied().unwrap_or(0.0);
        }
        let v = p.speed_m_per_s();
        let t_cross_s = length_m / v;
        PedestrianLoad {
            weight_n: p.weight_n(gravity_m_per_s2),
            mass_kg: p.mass_kg,
            fp_hz: p.fp_hz,
            eta,
            phase_rad,
            harmonics,
            speed_m_per_s: v,
            entry_ramp_s: p.entry_ramp_s,
            t_cross_s,
            t_end_s: t_cross_s + p.tail_s,
        }
    }

    /// Ramp factor in [0, 1] at time t.
    #[inline]
    pub fn ramp(&self, t_s: f64) -> f64 {
        if self.entry_ramp_s > 0.0 {
            (t_s / self.entry_ramp_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Harmonic factor g(t) = 1 + Σ η_k cos(2π k f_p t + φ_k).
    #[inline]
    pub fn harmonic_factor(&self, t_s: f64) -> f64 {
        let mut g = 1.0;
        for k in 0..self.harmonics {
            g += self.eta[k]
                * (2.0 * PI * (k + 1) as f64 * self.fp_hz * t_s + self.phase_rad[k]).cos();
        }
        g
    }

    /// The vertical force G(t), N (0 outside 0 ≤ t ≤ L/v).
    #[inline]
    pub fn force_n(&self, t_s: f64) -> f64 {
        if !(0.0..=self.t_cross_s).contains(&t_s) {
            return 0.0;
        }
        self.weight_n * self.ramp(t_s) * self.harmonic_factor(t_s)
    }

    /// Position x_p = v·t, m (only meaningful while on the bridge).
    #[inline]
    pub fn position_m(&self, t_s: f64) -> f64 {
        self.speed_m_per_s * t_s
    }

    /// True while the pedestrian is on the bridge.
    #[inline]
    pub fn on_bridge(&self, t_s: f64) -> bool {
        (0.0..=self.t_cross_s).contains(&t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn dlf_values() {
        let e = dynamic_load_factors(2.0);
        assert_relative_eq!(e[0], 0.37 * 1.05);
        assert_relative_eq!(e[1], 0.054 + 0.0088);
        assert_relative_eq!(e[2], 0.026 + 0.010);
        assert_relative_eq!(e[3], 0.010 + 0.0102);
        assert_eq!(dynamic_load_factors(0.5)[0], 0.0);
        assert_eq!(dynamic_load_factors(5.0)[0], 0.5);
    }

    #[test]
    fn default_pedestrian_load() {
        let l = PedestrianLoad::new(&Pedestrian::default(), 50.0, 9.81);
        assert_relative_eq!(l.speed_m_per_s, 1.5);
        assert_relative_eq!(l.weight_n, 73.85 * 9.81);
        assert_relative_eq!(l.t_cross_s, 50.0 / 1.5);
        assert_relative_eq!(l.t_end_s, 50.0 / 1.5 + 2.0);
        let sum: f64 = 1.0 + l.eta.iter().sum::<f64>();
        assert_relative_eq!(l.force_n(0.0), l.weight_n * sum);
        assert_eq!(l.force_n(l.t_cross_s + 1e-9), 0.0);
    }

    #[test]
    fn ramp_and_phases() {
        let p = Pedestrian {
            entry_ramp_s: 1.0,
            harmonics: 1,
            phases_rad: vec![PI / 2.0],
            ..Pedestrian::default()
        };
        let l = PedestrianLoad::new(&p, 50.0, 9.81);
        assert_relative_eq!(
            l.force_n(0.5),
            0.5 * l.weight_n * (1.0 + l.eta[0] * (2.0 * PI * 2.0 * 0.5 + PI / 2.0).cos())
        );
        assert_eq!(l.harmonics, 1);
        assert_eq!(l.eta[1], 0.0);
    }
}
