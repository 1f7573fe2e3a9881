//! The walking pedestrian's vertical force (docs/model.md §4, study Eqs. 14–16).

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

/// The raised-cosine step s(u) = (1 − cos(π·clamp(u, 0, 1)))/2 of docs/model.md §4.
#[inline(always)]
fn smooth_step(u: f64) -> f64 {
    if u >= 1.0 {
        1.0
    } else if u <= 0.0 {
        0.0
    } else {
        0.5 * (1.0 - (PI * u).cos())
    }
}

/// The walker's transfer envelope e(t) = s(t/τ)·s((T − t)/τ) (docs/model.md §4) for a crossing
/// that ends at T = `t_cross_s`; 1 throughout when τ = `transfer_s` is 0 (the study's
/// sudden arrival and departure). e and its derivative are continuous.
#[inline(always)]
pub fn envelope(t_s: f64, transfer_s: f64, t_cross_s: f64) -> f64 {
    if transfer_s <= 0.0 || (t_s >= transfer_s && t_s <= t_cross_s - transfer_s) {
        return 1.0;
    }
    smooth_step(t_s / transfer_s) * smooth_step((t_cross_s - t_s) / transfer_s)
}

/// The resolved load of one run: G(t) = W·e(t)·(1 + Σ η_k cos(2π k f_p t + φ_k)) while
/// 0 ≤ t ≤ L/v, with the walker's mass m_p·e(t) on the deck (docs/model.md §4).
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
    /// Transfer time τ of the envelope e(t), s (0: sudden arrival and departure).
    pub transfer_s: f64,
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
            transfer_s: p.transfer.seconds(p.fp_hz),
            t_cross_s,
            t_end_s: t_cross_s + p.tail_s,
        }
    }

    /// The transfer envelope e(t) in [0, 1] ([`envelope`]).
    #[inline]
    pub fn envelope(&self, t_s: f64) -> f64 {
        envelope(t_s, self.transfer_s, self.t_cross_s)
    }

    /// The walker's mass on the deck at time t, m_p·e(t), kg.
    #[inline]
    pub fn mass_on_deck_kg(&self, t_s: f64) -> f64 {
        self.mass_kg * self.envelope(t_s)
    }

    /// The times at which the envelope's second derivative jumps inside the crossing
    /// (where the transfer ends and where it begins again), in order.
    pub fn envelope_breaks(&self) -> Vec<f64> {
        let tau = self.transfer_s;
        let mut b: Vec<f64> = [tau, self.t_cross_s - tau]
            .into_iter()
            .filter(|&t| tau > 0.0 && t > 0.0 && t < self.t_cross_s)
            .collect();
        b.sort_by(f64::total_cmp);
        b.dedup();
        b
    }

    /// The times across which the forcing is not smooth and a step-end window of the peak
    /// refinement ([`crate::dense`]) may not reach: the envelope's joins and the end of the
    /// crossing.
    pub(crate) fn peak_breaks(&self) -> Vec<f64> {
        let mut b = self.envelope_breaks();
        b.push(self.t_cross_s);
        b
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
        self.weight_n * self.envelope(t_s) * self.harmonic_factor(t_s)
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
        // The default transfer is one step: nothing at entry and exit, all of it between.
        assert_relative_eq!(l.transfer_s, 0.5);
        assert_eq!(l.force_n(0.0), 0.0);
        assert_eq!(l.force_n(l.t_cross_s), 0.0);
        assert_eq!(l.force_n(l.t_cross_s + 1e-9), 0.0);
        let sum: f64 = 1.0 + l.eta.iter().sum::<f64>();
        assert_relative_eq!(l.force_n(1.0), l.weight_n * sum);
        assert_eq!(l.envelope_breaks(), vec![0.5, l.t_cross_s - 0.5]);
        // The study's sudden arrival: the whole load from t = 0.
        let sudden = Pedestrian {
            transfer: crate::model::Transfer::Seconds(0.0),
            ..Pedestrian::default()
        };
        let l = PedestrianLoad::new(&sudden, 50.0, 9.81);
        assert_relative_eq!(l.force_n(0.0), l.weight_n * sum);
        assert!(l.envelope_breaks().is_empty());
    }

    /// e rises from 0 to 1 over τ and falls back over the last τ, with a continuous
    /// derivative (one-sided differences agree at the joins), also when 2τ > T.
    #[test]
    fn envelope_is_smooth_and_symmetric() {
        for (tau, t_cross) in [(0.5, 33.3), (2.0, 3.0), (0.25, 10.0)] {
            let e = |t: f64| envelope(t, tau, t_cross);
            assert_eq!(e(0.0), 0.0);
            assert_eq!(e(t_cross), 0.0);
            for i in 0..=200 {
                let t = t_cross * i as f64 / 200.0;
                assert!((0.0..=1.0).contains(&e(t)));
                assert_relative_eq!(e(t), e(t_cross - t), epsilon = 1e-12);
            }
            let d = 1e-6;
            for join in [tau.min(t_cross), (t_cross - tau).max(0.0)] {
                let left = (e(join) - e(join - d)) / d;
                let right = (e(join + d) - e(join)) / d;
                assert!(
                    (left - right).abs() < 1e-4,
                    "kink at {join}: {left} vs {right}"
                );
            }
        }
        assert_eq!(envelope(0.0, 0.0, 5.0), 1.0);
    }

    /// Values of e against §4's formula worked by hand: s(1/3) = 1/4, s(1/2) = 1/2, and
    /// when 2τ > T both factors act at once and e stays below 1 (τ = 2 s, T = 3 s: e(1.5)
    /// = s(3/4)² = ((1 + √2/2)/2)² = 0.728553…, e(1) = s(1/2)·s(1) = 1/2).
    #[test]
    fn envelope_values() {
        assert_relative_eq!(envelope(0.5 / 3.0, 0.5, 33.3), 0.25, max_relative = 1e-14);
        assert_relative_eq!(envelope(0.25, 0.5, 33.3), 0.5, max_relative = 1e-14);
        assert_relative_eq!(envelope(33.3 - 0.25, 0.5, 33.3), 0.5, max_relative = 1e-12);
        assert_eq!(envelope(10.0, 0.5, 33.3), 1.0);
        let half = (1.0 + 0.5f64.sqrt()) / 2.0;
        assert_relative_eq!(envelope(1.5, 2.0, 3.0), half * half, max_relative = 1e-14);
        assert_relative_eq!(envelope(1.0, 2.0, 3.0), 0.5, max_relative = 1e-14);
        let peak = (0..=300)
            .map(|i| envelope(3.0 * i as f64 / 300.0, 2.0, 3.0))
            .fold(0.0, f64::max);
        assert_relative_eq!(peak, half * half, max_relative = 1e-14);
    }

    #[test]
    fn transfer_and_phases() {
        let p = Pedestrian {
            transfer: crate::model::Transfer::Seconds(1.0),
            harmonics: 1,
            phases_rad: vec![PI / 2.0],
            ..Pedestrian::default()
        };
        let l = PedestrianLoad::new(&p, 50.0, 9.81);
        // Half-way through the rise the envelope is one half.
        assert_relative_eq!(
            l.force_n(0.5),
            0.5 * l.weight_n * (1.0 + l.eta[0] * (2.0 * PI * 2.0 * 0.5 + PI / 2.0).cos()),
            max_relative = 1e-15
        );
        assert_eq!(l.harmonics, 1);
        assert_eq!(l.eta[1], 0.0);
    }
}
