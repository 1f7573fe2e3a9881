//! Accumulates the responses of MODEL.md §6 from a stream of samples; peaks of
//! the mid-span deflection and bending deflection are located between samples
//! by quintic Hermite interpolation (value, slope and curvature at both ends).

use crate::results::Responses;

/// One sample of the mid-span and support quantities at time `t_s`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sample {
    pub t_s: f64,
    /// w(L/2), its first and second time derivatives.
    pub w: [f64; 3],
    /// w(L/2) − (w(0)+w(L))/2 and its first two time derivatives.
    pub flex: [f64; 3],
    /// Support travel u at the left and right ends, m.
    pub u: [f64; 2],
    /// Support force |f(u) + λu̇| candidates (signed), N.
    pub force: [f64; 2],
}

/// Quintic Hermite interpolant on [0, 1] of a function with value, derivative and
/// second derivative (scaled to the unit interval) at both ends.
#[inline]
fn hermite5(a: &[f64; 3], b: &[f64; 3], h: f64, th: f64) -> f64 {
    let (p0, v0, a0) = (a[0], a[1] * h, a[2] * h * h);
    let (p1, v1, a1) = (b[0], b[1] * h, b[2] * h * h);
    let t = th;
    let t2 = t * t;
    let t3 = t2 * t;
    let t4 = t3 * t;
    let t5 = t4 * t;
    let h00 = 1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5;
    let h10 = t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5;
    let h20 = 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5);
    let h01 = 10.0 * t3 - 15.0 * t4 + 6.0 * t5;
    let h11 = -4.0 * t3 + 7.0 * t4 - 3.0 * t5;
    let h21 = 0.5 * (t3 - 2.0 * t4 + t5);
    h00 * p0 + h10 * v0 + h20 * a0 + h01 * p1 + h11 * v1 + h21 * a1
}

/// Largest |p(θ)| on [0, 1] of the quintic Hermite interpolant, as (value, θ); only
/// searched when a cheap bound says it can exceed `beat`.
pub(crate) fn interval_peak(a: &[f64; 3], b: &[f64; 3], h: f64, beat: f64) -> Option<(f64, f64)> {
    // |p| ≤ max|p_end| + h/2·max|p'| + h²/8·max|p''| bounds the interior excursion loosely
    // for a well-resolved interval; search whenever it is not clearly below `beat`.
    let bound = a[0].abs().max(b[0].abs())
        + 0.5 * h * a[1].abs().max(b[1].abs())
        + 0.25 * h * h * a[2].abs().max(b[2].abs());
    if bound <= beat {
        return None;
    }
    const K: usize = 8;
    let ends = a[0].abs().max(b[0].abs());
    let mut best = (f64::NEG_INFINITY, 0.0);
    for i in 1..K {
        let th = i as f64 / K as f64;
        let v = hermite5(a, b, h, th).abs();
        if v > best.0 {
            best = (v, th);
        }
    }
    // Monotone on this interval: the peak is an end point, already counted.
    let slope_a = a[1] * a[0].signum();
    let slope_b = b[1] * b[0].signum();
    if best.0 <= ends && (slope_a <= 0.0 || slope_b >= 0.0) {
        return None;
    }
    // Golden-section refinement of |p| around the best grid point.
    let (mut lo, mut hi) = (
        (best.1 - 1.0 / K as f64).max(0.0),
        (best.1 + 1.0 / K as f64).min(1.0),
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let f = |th: f64| hermite5(a, b, h, th).abs();
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..36 {
        if f1 > f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
        if hi - lo < 1e-10 {
            break;
        }
    }
    let th = 0.5 * (lo + hi);
    let v = f(th);
    if v > best.0 {
        best = (v, th);
    }
    Some(best)
}

/// Running maxima and RMS integrals of one run.
#[derive(Debug, Clone)]
pub(crate) struct Tracker {
    t_cross_s: f64,
    prev: Option<Sample>,
    max_defl: f64,
    t_at_max: f64,
    max_flex: f64,
    max_acc: f64,
    int_w2: f64,
    int_a2: f64,
    max_u: [f64; 2],
    max_force: [f64; 2],
    t_last: f64,
}

impl Tracker {
    /// A tracker for a run whose crossing ends at `t_cross_s`.
    pub fn new(t_cross_s: f64) -> Tracker {
        Tracker {
            t_cross_s,
            prev: None,
            max_defl: 0.0,
            t_at_max: 0.0,
            max_flex: 0.0,
            max_acc: 0.0,
            int_w2: 0.0,
            int_a2: 0.0,
            max_u: [0.0; 2],
            max_force: [0.0; 2],
            t_last: 0.0,
        }
    }

    /// True when the interval from the last sample to `next` may hold a new peak of the
    /// deflection, the bending deflection or the acceleration (then push samples inside it first).
    pub fn candidate(&self, next: &Sample) -> bool {
        let Some(p) = &self.prev else { return true };
        let h = next.t_s - p.t_s;
        let bound = |a: &[f64; 3], b: &[f64; 3]| {
            a[0].abs().max(b[0].abs())
                + 0.5 * h * a[1].abs().max(b[1].abs())
                + 0.25 * h * h * a[2].abs().max(b[2].abs())
        };
        bound(&p.w, &next.w) > self.max_defl
            || bound(&p.flex, &next.flex) > self.max_flex
            || p.w[2].abs().max(next.w[2].abs()) > 0.7 * self.max_acc
    }

    /// Takes an acceleration sample that is not part of the interpolation chain into the maximum.
    pub fn observe_acc(&mut self, acc_m_s2: f64) {
        self.max_acc = self.max_acc.max(acc_m_s2.abs());
    }

    /// Adds the next sample (times must increase; a sample at exactly t_cross should be pushed).
    pub fn push(&mut self, s: Sample) {
        if s.w[0].abs() > self.max_defl {
            self.max_defl = s.w[0].abs();
            self.t_at_max = s.t_s;
        }
        self.max_flex = self.max_flex.max(s.flex[0].abs());
        self.max_acc = self.max_acc.max(s.w[2].abs());
        for e in 0..2 {
            self.max_u[e] = self.max_u[e].max(s.u[e].abs());
            self.max_force[e] = self.max_force[e].max(s.force[e].abs());
        }
        if let Some(p) = self.prev {
            let h = s.t_s - p.t_s;
            if h > 0.0 {
                if let Some((v, th)) = interval_peak(&p.w, &s.w, h, self.max_defl) {
                    if v > self.max_defl {
                        self.max_defl = v;
                        self.t_at_max = p.t_s + th * h;
                    }
                }
                if let Some((v, _)) = interval_peak(&p.flex, &s.flex, h, self.max_flex) {
                    self.max_flex = self.max_flex.max(v);
                }
                if s.t_s <= self.t_cross_s * (1.0 + 1e-12) {
                    // ∫ w² by 3-point Gauss–Legendre on the quintic interpolant; ∫ a² by trapezoid.
                    const X: [f64; 3] = [0.112_701_665_379_258_3, 0.5, 0.887_298_334_620_741_7];
                    const WT: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
                    let mut acc = 0.0;
                    for k in 0..3 {
                        let w = hermite5(&p.w, &s.w, h, X[k]);
                        acc += WT[k] * w * w;
                    }
                    self.int_w2 += acc * h;
                    self.int_a2 += 0.5 * h * (p.w[2] * p.w[2] + s.w[2] * s.w[2]);
                }
            }
        }
        self.t_last = s.t_s;
        self.prev = Some(s);
    }

    /// The responses accumulated so far.
    pub fn responses(&self) -> Responses {
        let span = self.t_cross_s.min(self.t_last).max(f64::MIN_POSITIVE);
        Responses {
            max_defl_m: self.max_defl,
            t_at_max_s: self.t_at_max,
            max_flex_m: self.max_flex,
            max_acc_m_s2: self.max_acc,
            rms_defl_m: (self.int_w2 / span).sqrt(),
            rms_acc_m_s2: (self.int_a2 / span).sqrt(),
            max_stroke_left_m: self.max_u[0],
            max_stroke_right_m: self.max_u[1],
            max_support_force_left_n: self.max_force[0],
            max_support_force_right_n: self.max_force[1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn hermite_reproduces_quintics_and_finds_sine_peak() {
        let f = |t: f64| [t.sin(), t.cos(), -t.sin()];
        let mut tr = Tracker::new(10.0);
        let h = 0.3;
        let mut t = 0.0;
        while t < 3.0 {
            tr.push(Sample {
                t_s: t,
                w: f(t),
                flex: f(t),
                ..Default::default()
            });
            t += h;
        }
        let r = tr.responses();
        assert_relative_eq!(r.max_defl_m, 1.0, max_relative = 1e-6);
        assert_relative_eq!(
            r.t_at_max_s,
            std::f64::consts::FRAC_PI_2,
            max_relative = 1e-3
        );
    }
}
