//! Accumulates the responses of docs/model.md §6 from a stream of samples; peaks of
//! the mid-span deflection and bending deflection are located between samples
//! by quintic Hermite interpolation (value, slope and curvature at both ends), and
//! the acceleration's responses by [`AccTrack`] from the integrator's pieces. Fed step
//! by step by the fast scheme ([`Tracker::push_step`]), the located peaks take their
//! values from the step ends around them ([`crate::dense`]).

use crate::acc::AccTrack;
use crate::dense::{EndData, Peaks, Refiner, FLEX, FORCE, REFINE_MARGIN, STEP_SAMPLES, TRAVEL, W};
use crate::results::Responses;
use crate::support::SupportLaw;

/// One sample of the mid-span and support quantities at time `t_s`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sample {
    pub t_s: f64,
    /// w(L/2), its first and second time derivatives.
    pub w: [f64; 3],
    /// w(L/2) − (w(0)+w(L))/2 and its first two time derivatives.
    pub flex: [f64; 3],
    /// Support travel u at the left and right ends, m, and its first two time derivatives.
    pub u: [[f64; 3]; 2],
    /// Support force F = f(u) + λu̇ at the left and right ends (signed), N, and its rate
    /// F′ = f′(u)·u̇ + λ·ü, N/s.
    pub force: [[f64; 2]; 2],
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

/// The quintic Hermite interpolant of [`hermite5`] in monomial form, p(θ) = Σ c_k θ^k.
#[derive(Debug, Clone, Copy)]
struct Quintic([f64; 6]);

impl Quintic {
    fn new(a: &[f64; 3], b: &[f64; 3], h: f64) -> Quintic {
        let (p0, v0, a0) = (a[0], a[1] * h, a[2] * h * h);
        let (p1, v1, a1) = (b[0], b[1] * h, b[2] * h * h);
        let d = p1 - p0;
        Quintic([
            p0,
            v0,
            0.5 * a0,
            10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1,
            -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1,
            6.0 * d - 3.0 * (v0 + v1) - 0.5 * (a0 - a1),
        ])
    }

    /// p(θ), p'(θ) and p''(θ) by Horner's rule.
    #[inline]
    fn eval(&self, t: f64) -> [f64; 3] {
        let c = &self.0;
        let (mut p, mut d1, mut d2) = (c[5], 0.0, 0.0);
        for k in (0..5).rev() {
            d2 = d2 * t + 2.0 * d1;
            d1 = d1 * t + p;
            p = p * t + c[k];
        }
        [p, d1, d2]
    }
}

/// The root in [lo, hi] of a function monotone there, with f(lo) and f(hi) of opposite
/// signs: Newton steps from the midpoint, replaced by bisection whenever they would
/// leave the shrinking bracket. `f` returns (value, derivative).
pub(crate) fn bracketed_root(
    f: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    f_lo: f64,
) -> f64 {
    let rising = f_lo < 0.0;
    let mut x = 0.5 * (lo + hi);
    for _ in 0..80 {
        let (fx, dfx) = f(x);
        if fx == 0.0 {
            return x;
        }
        if (fx < 0.0) == rising {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - fx / dfx;
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let step = (next - x).abs();
        x = next;
        if step <= 1e-14 || hi - lo <= 1e-14 {
            break;
        }
    }
    x
}

/// The roots inside (0, 1) of a·θ² + b·θ + c, in no particular order, into `out` from
/// `n` on; returns the new count.
pub(crate) fn unit_quadratic_roots(a: f64, b: f64, c: f64, out: &mut [f64], mut n: usize) -> usize {
    let mut push = |t: f64, n: &mut usize| {
        if t > 0.0 && t < 1.0 {
            out[*n] = t;
            *n += 1;
        }
    };
    let scale = a.abs().max(b.abs()).max(c.abs());
    if a.abs() > 1e-12 * scale {
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            // The stable pair of formulas (no cancellation between −b and √disc).
            let r = -0.5 * (b + b.signum() * disc.sqrt());
            if r != 0.0 {
                push(r / a, &mut n);
                push(c / r, &mut n);
            }
        }
    } else if b != 0.0 {
        push(-c / b, &mut n);
    }
    n
}

/// An upper bound of |p(θ)| on [0, 1] for the quintic Hermite interpolant of the end
/// samples `a`, `b` ([value, rate, second rate], `h` apart): where it is at most the
/// running maximum, no point of the interpolant can beat it and the interval need not be
/// searched.
///
/// In the Hermite basis, p(θ) = Σ_ends p·H0 ± h·p′·H1 + h²·p″·H2 with H0(θ) = 1 − 10θ³ +
/// 15θ⁴ − 6θ⁵ in [0, 1] (and H0(θ) + H0(1 − θ) = 1), H1(θ) = θ(1 − θ)³(1 + 3θ), at most
/// 16/81 (at θ = 1/3), and H2(θ) = θ²(1 − θ)³/2, at most 54/3125 (at θ = 2/5); the bound is
/// the triangle inequality on that sum, with a margin of 1e-9 for the rounding of the
/// interpolant's own evaluation.
#[inline(always)]
pub(crate) fn hermite_bound(a: &[f64; 3], b: &[f64; 3], h: f64) -> f64 {
    const H1_MAX: f64 = 16.0 / 81.0;
    const H2_MAX: f64 = 54.0 / 3125.0;
    let ends = a[0].abs().max(b[0].abs());
    let rates = H1_MAX * h * (a[1].abs() + b[1].abs());
    let curvs = H2_MAX * h * h * (a[2].abs() + b[2].abs());
    (ends + rates + curvs) * (1.0 + 1e-9)
}

/// Largest |p(θ)| on [0, 1] of the quintic Hermite interpolant, as (value, θ); only
/// searched when a cheap bound says it can exceed `beat`. `None` when no interior
/// stationary point of p rises above both ends (samples the caller has counted).
///
/// No stationary point is missed: the roots of the quadratic p‴ split [0, 1] into
/// pieces on which p″ is monotone, so each holds at most one root of p″; those roots
/// split it into pieces on which p′ is monotone, each holding at most one root of p′,
/// which safeguarded Newton iteration locates to ~1e-14 in θ.
pub(crate) fn interval_peak(a: &[f64; 3], b: &[f64; 3], h: f64, beat: f64) -> Option<(f64, f64)> {
    if hermite_bound(a, b, h) <= beat {
        return None;
    }
    let q = Quintic::new(a, b, h);
    let c = q.0;
    let d3 = |t: f64| 6.0 * c[3] + t * (24.0 * c[4] + t * 60.0 * c[5]);
    // Pieces on which p'' is monotone: cut at the roots of p'''.
    let mut cuts3 = [0.0; 4];
    let n3 = unit_quadratic_roots(60.0 * c[5], 24.0 * c[4], 6.0 * c[3], &mut cuts3, 1);
    cuts3[n3] = 1.0;
    let cuts3 = &mut cuts3[..=n3];
    cuts3.sort_by(f64::total_cmp);
    // Pieces on which p' is monotone: cut at the roots of p''.
    let mut cuts2 = [0.0; 5];
    let mut n2 = 1;
    for w in cuts3.windows(2) {
        let fl = q.eval(w[0])[2];
        if fl * q.eval(w[1])[2] < 0.0 {
            cuts2[n2] = bracketed_root(|t| (q.eval(t)[2], d3(t)), w[0], w[1], fl);
            n2 += 1;
        }
    }
    cuts2[n2] = 1.0;
    // The stationary points of p, and the largest |p| among them.
    let ends = a[0].abs().max(b[0].abs());
    let mut best: Option<(f64, f64)> = None;
    for w in cuts2[..=n2].windows(2) {
        let fl = q.eval(w[0])[1];
        if fl * q.eval(w[1])[1] < 0.0 {
            let root = |t: f64| {
                let [_, d1, d2] = q.eval(t);
                (d1, d2)
            };
            let t = bracketed_root(root, w[0], w[1], fl);
            let v = q.eval(t)[0].abs();
            if v > ends && best.is_none_or(|(bv, _)| v > bv) {
                best = Some((v, t));
            }
        }
    }
    best
}

/// An upper bound of |p(θ)| on [0, 1] for the cubic Hermite interpolant of the end
/// samples `a`, `b` ([value, rate], `h` apart): H00 + H01 = 1 with both non-negative, and
/// the rate basis θ(1 − θ)² peaks at 4/27 (θ = 1/3); with a margin of 1e-9 for rounding.
#[inline(always)]
pub(crate) fn cubic_bound(a: &[f64; 2], b: &[f64; 2], h: f64) -> f64 {
    const H1_MAX: f64 = 4.0 / 27.0;
    (a[0].abs().max(b[0].abs()) + H1_MAX * h * (a[1].abs() + b[1].abs())) * (1.0 + 1e-9)
}

/// Largest |p(θ)| on [0, 1] of the cubic Hermite interpolant of [value, rate] at both
/// ends (`h` apart), as (value, θ), when an interior stationary point rises above both
/// ends and the cheap bound says it can exceed `beat`; `None` otherwise. The stationary
/// points are the roots of the quadratic p′, in closed form.
pub(crate) fn cubic_peak(a: &[f64; 2], b: &[f64; 2], h: f64, beat: f64) -> Option<(f64, f64)> {
    if cubic_bound(a, b, h) <= beat {
        return None;
    }
    let (p0, v0, v1) = (a[0], a[1] * h, b[1] * h);
    let d = b[0] - p0;
    let c2 = 3.0 * d - 2.0 * v0 - v1;
    let c3 = -2.0 * d + v0 + v1;
    let mut roots = [0.0; 2];
    let n = unit_quadratic_roots(3.0 * c3, 2.0 * c2, v0, &mut roots, 0);
    let ends = a[0].abs().max(b[0].abs());
    let mut best: Option<(f64, f64)> = None;
    for &t in &roots[..n] {
        let v = (p0 + t * (v0 + t * (c2 + t * c3))).abs();
        if v > ends && best.is_none_or(|(bv, _)| v > bv) {
            best = Some((v, t));
        }
    }
    best
}

/// One end's force law, F = f(u) + λ·u̇, for locating the support force's peaks between
/// samples on the quintic Hermite interpolant of the travel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ForceLaw {
    law: SupportLaw,
    lambda: f64,
}

/// How far above the cubic Hermite bound of |F| (from F and F′ at the ends) a peak of the
/// force between two samples may rise: the cubic's own error on a sub-step, below 1e-3
/// at the coarsest steps, with a margin.
const FORCE_BOUND_MARGIN: f64 = 1.05;

impl ForceLaw {
    /// The law of an active end (None for a rigid one: no force).
    pub fn of(end: &crate::dynamics::End) -> Option<ForceLaw> {
        end.active.then_some(ForceLaw {
            law: end.law,
            lambda: end.lambda,
        })
    }

    /// F = f(u) + λ·u̇.
    #[inline]
    pub fn force(&self, u: f64, du: f64) -> f64 {
        self.parts(u).0 + self.lambda * du
    }

    /// F′ = f′(u)·u̇ + λ·ü.
    #[inline]
    pub fn rate(&self, u: f64, du: f64, ddu: f64) -> f64 {
        self.parts(u).1 * du + self.lambda * ddu
    }

    #[inline]
    fn parts(&self, u: f64) -> (f64, f64) {
        match self.law {
            SupportLaw::Rigid => (0.0, 0.0),
            SupportLaw::Linear { k_n_per_m } => (k_n_per_m * u, k_n_per_m),
            SupportLaw::Qzs {
                fast,
                z_s_m,
                static_load_n,
                ..
            } => (
                fast.force_n(z_s_m + u) - static_load_n,
                fast.stiffness_n_per_m(z_s_m + u),
            ),
        }
    }

    /// Largest |F| inside the interval from the samples with travels `ua`, `ub` ([u, u̇,
    /// ü]) and forces `fa`, `fb` ([F, F′]), `h` apart, when it rises above both ends and
    /// can exceed `beat`: F′ = f′(u)·u̇ + λ·ü on the quintic interpolant of u changes sign
    /// in [0, ½] or [½, 1] at an interior extremum, located by the Illinois method.
    pub fn interval_peak(
        &self,
        ua: &[f64; 3],
        ub: &[f64; 3],
        fa: &[f64; 2],
        fb: &[f64; 2],
        h: f64,
        beat: f64,
    ) -> Option<(f64, f64)> {
        if cubic_bound(fa, fb, h) * FORCE_BOUND_MARGIN <= beat {
            return None;
        }
        // The cubic's own largest |value| (closed form) is much tighter than the triangle
        // bound where F′·h is large; the same margin covers the cubic's error.
        let ends = fa[0].abs().max(fb[0].abs());
        let cubic_max = cubic_peak(fa, fb, h, 0.0).map_or(ends, |(v, _)| v.max(ends));
        if cubic_max * FORCE_BOUND_MARGIN <= beat {
            return None;
        }
        let q = Quintic::new(ua, ub, h);
        let (ih, ih2) = (1.0 / h, 1.0 / (h * h));
        let rate = |t: f64| {
            let [u, d1, d2] = q.eval(t);
            let (_, k) = self.parts(u);
            k * d1 * ih + self.lambda * d2 * ih2
        };
        let force = |t: f64| {
            let [u, d1, _] = q.eval(t);
            (self.parts(u).0 + self.lambda * d1 * ih).abs()
        };
        let gm = rate(0.5);
        let mut best: Option<(f64, f64)> = None;
        for (lo, hi, glo, ghi) in [(0.0, 0.5, fa[1] * h, gm * h), (0.5, 1.0, gm * h, fb[1] * h)] {
            if glo * ghi < 0.0 {
                let t = illinois(|t| rate(t) * h, lo, hi, glo, ghi);
                let v = force(t);
                if v > ends && best.is_none_or(|(b, _)| v > b) {
                    best = Some((v, t));
                }
            }
        }
        best
    }
}

/// The root in [a, b] of g with g(a) = `ga` and g(b) = `gb` of opposite signs, by the
/// Illinois variant of regula falsi (superlinear; each stale end's value is halved),
/// to 1e-12 in the argument.
pub(crate) fn illinois(
    g: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    mut gb: f64,
) -> f64 {
    let mut side = 0;
    let mut c = 0.5 * (a + b);
    for _ in 0..60 {
        let next = (ga * b - gb * a) / (ga - gb);
        let done = (next - c).abs() <= 1e-12;
        c = next;
        if done || !(c > a && c < b) {
            break;
        }
        let gc = g(c);
        if gc == 0.0 {
            break;
        }
        if (gc > 0.0) == (gb > 0.0) {
            b = c;
            gb = gc;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            ga = gc;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    c.clamp(a.min(b), a.max(b))
}

/// The running maximum of |u| (quintic Hermite, as the deflection) and of |F| (on the
/// travel's interpolant when the law is known, else the cubic Hermite of F and F′) over
/// the interval from sample `p` to `s`, `h` apart, at end `e`.
#[inline]
pub(crate) fn support_peaks(
    p: &Sample,
    s: &Sample,
    h: f64,
    e: usize,
    law: Option<&ForceLaw>,
    max_u: &mut f64,
    max_force: &mut f64,
) {
    if let Some((v, _)) = interval_peak(&p.u[e], &s.u[e], h, *max_u) {
        *max_u = max_u.max(v);
    }
    let v = match law {
        Some(l) => l
            .interval_peak(&p.u[e], &s.u[e], &p.force[e], &s.force[e], h, *max_force)
            .map(|x| x.0),
        None => cubic_peak(&p.force[e], &s.force[e], h, *max_force).map(|x| x.0),
    };
    if let Some(v) = v {
        *max_force = max_force.max(v);
    }
}

/// The peak of |y| located inside sample interval `i` of a step (from sample `a` at `ta`
/// to `b` at `tb`, [y, ẏ, ÿ]), handed to the refiner as quantity `what` when it may beat
/// `beat`.
#[inline]
pub(crate) fn locate(
    r: &mut Refiner,
    what: usize,
    (a, b): (&[f64; 3], &[f64; 3]),
    i: usize,
    (ta, tb): (f64, f64),
    beat: f64,
) {
    let beat = beat * (1.0 - REFINE_MARGIN);
    if let Some((v, tl)) = interval_peak(a, b, tb - ta, beat) {
        if v > beat {
            let (lo, hi) = (STEP_SAMPLES[i], STEP_SAMPLES[i + 1]);
            r.add(what, lo + tl * (hi - lo), lo, hi, v, ta + tl * (tb - ta));
        }
    }
}

/// The support force's peak located inside sample interval `i` of a step, from the travels
/// `ua`, `ub` and forces `fa`, `fb` of its two samples, handed to the refiner as the force
/// of end `e` when it may beat `beat`.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn locate_force(
    r: &mut Refiner,
    law: &ForceLaw,
    e: usize,
    (ua, ub): (&[f64; 3], &[f64; 3]),
    (fa, fb): (&[f64; 2], &[f64; 2]),
    i: usize,
    (ta, tb): (f64, f64),
    beat: f64,
) {
    let beat = beat * (1.0 - REFINE_MARGIN);
    if let Some((v, tl)) = law.interval_peak(ua, ub, fa, fb, tb - ta, beat) {
        if v > beat {
            let (lo, hi) = (STEP_SAMPLES[i], STEP_SAMPLES[i + 1]);
            r.add(
                FORCE + e,
                lo + tl * (hi - lo),
                lo,
                hi,
                v,
                ta + tl * (tb - ta),
            );
        }
    }
}

/// A node sample `j` (1 to 3) of a step whose |value| `v` (at time `t`) may beat `beat`,
/// handed to the refiner as quantity `what` where |y| rises into the node's neighbourhood
/// and falls out of it (`rise` = y·ẏ at the samples before and after it: ≥ 0, then ≤ 0):
/// a peak there may sit at the node itself, where neither interval's quintic has it
/// inside. Elsewhere the peak near the node, if any, is inside an interval and located
/// there (a node on a rising flank is no candidate: that cost one refinement per node
/// while a quasi-static response grew).
#[inline]
pub(crate) fn locate_node(
    r: &mut Refiner,
    what: usize,
    j: usize,
    (v, t): (f64, f64),
    rise: (f64, f64),
    beat: f64,
) {
    if rise.0 >= 0.0 && rise.1 <= 0.0 && v > beat * (1.0 - REFINE_MARGIN) {
        let (lo, hi) = (STEP_SAMPLES[j - 1], STEP_SAMPLES[j + 1]);
        r.add(what, STEP_SAMPLES[j], lo, hi, v, t);
    }
}

/// A step end's samples for the refiner.
#[inline]
pub(crate) fn end_data(s: &Sample) -> EndData {
    EndData {
        t: s.t_s,
        q: [s.w, s.flex, s.u[0], s.u[1]],
    }
}

/// The running maxima and integrals both trackers keep: of one run (`T` = `f64`, in
/// [`Tracker`]), or of a block of runs, one number per lane (the lockstep kernel's). The
/// peaks of |w| at mid-span (m) and its time (s), of the bending part |w − (u0 + uL)/2|
/// (m), ∫ w² dt over the crossing (m²·s), the peaks of |u| (stroke, m) and |F| (support
/// force, N) per end, and the time of the last sample (s).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Running<T> {
    pub max_defl: T,
    pub t_at_max: T,
    pub max_flex: T,
    pub int_w2: T,
    pub max_u: [T; 2],
    pub max_force: [T; 2],
    pub t_last: T,
}

impl<T> Running<T> {
    /// The running peaks the refiner settles into ([`Refiner::drain`]), of one run: `get`
    /// reads its number from a `T` (a lane of the lockstep kernel's blocks).
    pub fn peaks(&self, get: impl Fn(&T) -> f64) -> Peaks {
        Peaks {
            v: [
                get(&self.max_defl),
                get(&self.max_flex),
                get(&self.max_u[0]),
                get(&self.max_u[1]),
                get(&self.max_force[0]),
                get(&self.max_force[1]),
            ],
            t_w: get(&self.t_at_max),
        }
    }

    /// Writes the refined peaks back, as [`Running::peaks`] read them.
    pub fn store(&mut self, p: &Peaks, set: impl Fn(&mut T, f64)) {
        set(&mut self.max_defl, p.v[W]);
        set(&mut self.max_flex, p.v[FLEX]);
        set(&mut self.max_u[0], p.v[TRAVEL]);
        set(&mut self.max_u[1], p.v[TRAVEL + 1]);
        set(&mut self.max_force[0], p.v[FORCE]);
        set(&mut self.max_force[1], p.v[FORCE + 1]);
        set(&mut self.t_at_max, p.t_w);
    }
}

/// Running maxima and RMS integrals of one run.
#[derive(Debug, Clone)]
pub(crate) struct Tracker {
    t_cross_s: f64,
    prev: Option<Sample>,
    run: Running<f64>,
    /// ∫ w² is fed per step by the integrator ([`Tracker::add_step_w2`]) instead of taken
    /// from the Hermite interpolant between pushed samples.
    step_rule: bool,
    /// The acceleration's responses, fed by the integrator piece by piece.
    pub acc: AccTrack,
    /// The ends' force laws, for the force's peaks between samples (None: the cubic
    /// Hermite of F and F′ alone, as in unit tests).
    laws: [Option<ForceLaw>; 2],
    /// Where the samples come step by step ([`Tracker::push_step`]): the peaks located on
    /// a step's node samples, refined on the step ends ([`crate::dense`]).
    refiner: Option<Refiner>,
}

impl Tracker {
    /// A tracker for a run whose crossing ends at `t_cross_s`.
    pub fn new(t_cross_s: f64) -> Tracker {
        Tracker {
            t_cross_s,
            prev: None,
            run: Running::default(),
            step_rule: false,
            acc: AccTrack::new(t_cross_s),
            laws: [None; 2],
            refiner: None,
        }
    }

    /// The same tracker fed step by step ([`Tracker::push_step`]), its peaks refined on the
    /// step ends; no window of the refinement crosses `breaks` (s). After
    /// [`Tracker::with_laws`].
    pub fn refined(mut self, breaks: Vec<f64>) -> Tracker {
        self.refiner = Some(Refiner::new(breaks, self.laws));
        self
    }

    /// The same tracker locating the support forces' peaks with the ends' laws.
    pub fn with_laws(mut self, ends: &[crate::dynamics::End; 2]) -> Tracker {
        self.laws = [ForceLaw::of(&ends[0]), ForceLaw::of(&ends[1])];
        self
    }

    /// A tracker whose ∫ w² the integrator feeds step by step ([`Tracker::add_step_w2`]).
    pub fn with_step_rule(t_cross_s: f64) -> Tracker {
        Tracker {
            step_rule: true,
            ..Tracker::new(t_cross_s)
        }
    }

    /// Adds a step of length `h_s` to ∫ w² over the crossing by the step's 3-point
    /// Gauss–Legendre rule on the node samples `w` (when the step ends inside the crossing).
    pub fn add_step_w2(&mut self, t_end_s: f64, h_s: f64, w: [f64; 3]) {
        if t_end_s <= self.t_cross_s * (1.0 + 1e-12) {
            const WT: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
            let s: f64 = (0..3).map(|k| WT[k] * w[k] * w[k]).sum();
            self.run.int_w2 += s * h_s;
        }
    }

    /// Takes the support travels and forces of a sample that is not pushed into the
    /// interpolation chain into their maxima.
    pub fn observe_supports(&mut self, s: &Sample) {
        for e in 0..2 {
            self.run.max_u[e] = self.run.max_u[e].max(s.u[e][0].abs());
            self.run.max_force[e] = self.run.max_force[e].max(s.force[e][0].abs());
        }
    }

    /// Adds the next sample (times must increase; a sample at exactly t_cross should be pushed).
    pub fn push(&mut self, s: Sample) {
        if s.w[0].abs() > self.run.max_defl {
            self.run.max_defl = s.w[0].abs();
            self.run.t_at_max = s.t_s;
        }
        self.run.max_flex = self.run.max_flex.max(s.flex[0].abs());
        self.observe_supports(&s);
        if let Some(p) = self.prev {
            let h = s.t_s - p.t_s;
            if h > 0.0 {
                for e in 0..2 {
                    support_peaks(
                        &p,
                        &s,
                        h,
                        e,
                        self.laws[e].as_ref(),
                        &mut self.run.max_u[e],
                        &mut self.run.max_force[e],
                    );
                }
                if let Some((v, th)) = interval_peak(&p.w, &s.w, h, self.run.max_defl) {
                    if v > self.run.max_defl {
                        self.run.max_defl = v;
                        self.run.t_at_max = p.t_s + th * h;
                    }
                }
                if let Some((v, _)) = interval_peak(&p.flex, &s.flex, h, self.run.max_flex) {
                    self.run.max_flex = self.run.max_flex.max(v);
                }
                if !self.step_rule && s.t_s <= self.t_cross_s * (1.0 + 1e-12) {
                    // ∫ w² by 3-point Gauss–Legendre on the quintic interpolant.
                    const X: [f64; 3] = [0.112_701_665_379_258_3, 0.5, 0.887_298_334_620_741_7];
                    const WT: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
                    let mut acc = 0.0;
                    for k in 0..3 {
                        let w = hermite5(&p.w, &s.w, h, X[k]);
                        acc += WT[k] * w * w;
                    }
                    self.run.int_w2 += acc * h;
                }
            }
        }
        self.run.t_last = s.t_s;
        self.prev = Some(s);
        if let Some(r) = &mut self.refiner {
            debug_assert_eq!(r.step(), 0, "only the start is pushed alone");
            r.push_end(end_data(&s));
        }
    }

    /// Adds a step: its three Gauss-node samples and its end, after its start (the last
    /// sample pushed). The end's values go into the maxima; the node samples and the peaks
    /// located between the five samples go to the refiner, which settles them on the step
    /// ends two steps later (as the lockstep kernel does, in the same order).
    pub fn push_step(&mut self, nodes: [Sample; 3], end: Sample) {
        let start = self.prev.expect("a step starts from a pushed sample");
        let mut r = self
            .refiner
            .take()
            .expect("a tracker fed step by step is refined");
        let s = [start, nodes[0], nodes[1], nodes[2], end];
        let run = &mut self.run;
        for i in 0..4 {
            let (p, q) = (&s[i], &s[i + 1]);
            if i < 3 {
                let (j, t, nx) = (i + 1, q.t_s, &s[i + 2]);
                let rise = |a: &[f64], b: &[f64]| (a[0] * a[1], b[0] * b[1]);
                let node = |y: &[f64]| (y[0].abs(), t);
                locate_node(&mut r, W, j, node(&q.w), rise(&p.w, &nx.w), run.max_defl);
                let fl = rise(&p.flex, &nx.flex);
                locate_node(&mut r, FLEX, j, node(&q.flex), fl, run.max_flex);
                for e in 0..2 {
                    let (u, f) = (rise(&p.u[e], &nx.u[e]), rise(&p.force[e], &nx.force[e]));
                    locate_node(&mut r, TRAVEL + e, j, node(&q.u[e]), u, run.max_u[e]);
                    locate_node(&mut r, FORCE + e, j, node(&q.force[e]), f, run.max_force[e]);
                }
            } else {
                if q.w[0].abs() > run.max_defl {
                    run.max_defl = q.w[0].abs();
                    run.t_at_max = q.t_s;
                }
                run.max_flex = run.max_flex.max(q.flex[0].abs());
                for e in 0..2 {
                    run.max_u[e] = run.max_u[e].max(q.u[e][0].abs());
                    run.max_force[e] = run.max_force[e].max(q.force[e][0].abs());
                }
            }
            if q.t_s - p.t_s > 0.0 {
                let ts = (p.t_s, q.t_s);
                for e in 0..2 {
                    locate(&mut r, TRAVEL + e, (&p.u[e], &q.u[e]), i, ts, run.max_u[e]);
                    if let Some(law) = &self.laws[e] {
                        let u = (&p.u[e], &q.u[e]);
                        let f = (&p.force[e], &q.force[e]);
                        locate_force(&mut r, law, e, u, f, i, ts, run.max_force[e]);
                    }
                }
                locate(&mut r, W, (&p.w, &q.w), i, ts, run.max_defl);
                locate(&mut r, FLEX, (&p.flex, &q.flex), i, ts, run.max_flex);
            }
        }
        debug_assert!(
            self.step_rule,
            "∫ w² of a step comes from the integrator's rule"
        );
        r.push_end(end_data(&end));
        if r.has_pending() {
            let mut peaks = run.peaks(|x| *x);
            r.drain(false, &mut peaks);
            run.store(&peaks, |x, v| *x = v);
        }
        self.refiner = Some(r);
        self.run.t_last = end.t_s;
        self.prev = Some(end);
    }

    /// Takes `s` as the last sample instead of the one pushed at its time: where the load
    /// jumps (a sudden departure), the next interval starts from the sample after the jump.
    pub fn restart_from(&mut self, s: Sample) {
        self.prev = Some(s);
        if let Some(r) = &mut self.refiner {
            r.replace_last_end(end_data(&s));
        }
    }

    /// The responses accumulated so far (the peaks still waiting for their step ends
    /// settled with their located values).
    pub fn responses(&self) -> Responses {
        let mut run = self.run;
        if let Some(r) = &self.refiner {
            let mut peaks = run.peaks(|x| *x);
            r.clone().drain(true, &mut peaks);
            run.store(&peaks, |x, v| *x = v);
        }
        let span = self.t_cross_s.min(run.t_last).max(f64::MIN_POSITIVE);
        Responses {
            max_defl_m: run.max_defl,
            t_at_max_s: run.t_at_max,
            max_flex_m: run.max_flex,
            max_acc_m_s2: self.acc.max_acc(),
            mtvv_acc_m_s2: self.acc.mtvv(),
            rms_defl_m: (run.int_w2 / span).sqrt(),
            rms_acc_m_s2: self.acc.rms_acc(),
            max_stroke_left_m: run.max_u[0],
            max_stroke_right_m: run.max_u[1],
            max_support_force_left_n: run.max_force[0],
            max_support_force_right_n: run.max_force[1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    use proptest::prelude::*;

    proptest! {
        /// The monomial form has the values of the Hermite basis form, and its derivatives
        /// match central differences of it.
        #[test]
        fn quintic_is_the_hermite_interpolant(
            a in prop::array::uniform3(-2.0f64..2.0),
            b in prop::array::uniform3(-2.0f64..2.0),
            h in 0.01f64..0.5,
            t in 0.0f64..1.0,
        ) {
            let q = Quintic::new(&a, &b, h);
            let [p, d1, d2] = q.eval(t);
            prop_assert!((p - hermite5(&a, &b, h, t)).abs() < 1e-12);
            let e = 1e-4;
            let f = |t: f64| hermite5(&a, &b, h, t);
            prop_assert!((d1 - (f(t + e) - f(t - e)) / (2.0 * e)).abs() < 1e-6);
            prop_assert!((d2 - (f(t + e) - 2.0 * f(t) + f(t - e)) / (e * e)).abs() < 1e-4);
            // End conditions, scaled to the unit interval.
            let [p0, v0, a0] = q.eval(0.0);
            let [p1, v1, a1] = q.eval(1.0);
            prop_assert!((p0 - a[0]).abs() < 1e-12 && (p1 - b[0]).abs() < 1e-12);
            prop_assert!((v0 - a[1] * h).abs() < 1e-12 && (v1 - b[1] * h).abs() < 1e-12);
            prop_assert!((a0 - a[2] * h * h).abs() < 1e-12 && (a1 - b[2] * h * h).abs() < 1e-12);
        }

        /// The located peak is the largest |p| of a dense scan (to the scan's resolution)
        /// and is never above the true maximum.
        #[test]
        fn interval_peak_finds_the_largest_value(
            a in prop::array::uniform3(-2.0f64..2.0),
            b in prop::array::uniform3(-2.0f64..2.0),
            h in 0.05f64..1.0,
        ) {
            let n = 20_000;
            let (scan, at) = (0..=n)
                .map(|i| {
                    let t = i as f64 / n as f64;
                    (hermite5(&a, &b, h, t).abs(), t)
                })
                .fold((0.0f64, 0.0), |m, x| if x.0 > m.0 { x } else { m });
            let ends = a[0].abs().max(b[0].abs());
            match interval_peak(&a, &b, h, 0.0) {
                Some((v, th)) => {
                    prop_assert!((v - hermite5(&a, &b, h, th).abs()).abs() < 1e-12);
                    // Within the scan's resolution of the largest scanned value, unless an
                    // end sample (already counted by the caller) holds the maximum.
                    prop_assert!(v >= scan - 1e-7 * scan.max(1.0) || ends >= scan - 1e-12);
                    prop_assert!(v <= scan + 1e-7 * scan.max(1.0));
                }
                None => prop_assert!(ends >= scan - 1e-9 * scan.max(1.0), "missed {scan} at {at}"),
            }
        }

        /// The skip bound is above every point of the interpolant, and it is tight where
        /// its terms say so: a pure rate or a pure curvature at one end reaches the bound's
        /// share of that term to within the scan's resolution.
        #[test]
        fn hermite_bound_is_above_the_interpolant(
            a in prop::array::uniform3(-2.0f64..2.0),
            b in prop::array::uniform3(-2.0f64..2.0),
            h in 0.01f64..2.0,
        ) {
            let bound = hermite_bound(&a, &b, h);
            let n = 4000;
            for i in 0..=n {
                let v = hermite5(&a, &b, h, i as f64 / n as f64).abs();
                prop_assert!(v <= bound, "{v} above the bound {bound}");
            }
        }
    }

    /// The bound's constants are the largest values of the rate and curvature basis
    /// functions: a lone unit rate (curvature) at one end peaks at them.
    #[test]
    fn hermite_bound_constants_are_the_basis_maxima() {
        let scan = |a: [f64; 3], b: [f64; 3]| {
            (0..=30_000)
                .map(|i| hermite5(&a, &b, 1.0, i as f64 / 30_000.0).abs())
                .fold(0.0f64, f64::max)
        };
        let tight = |v: f64, bound: f64| v <= bound && v > bound * (1.0 - 1e-6);
        for (a, b) in [([0.0, 1.0, 0.0], [0.0; 3]), ([0.0; 3], [0.0, 1.0, 0.0])] {
            assert!(tight(scan(a, b), hermite_bound(&a, &b, 1.0)));
            assert!((hermite_bound(&a, &b, 1.0) / (1.0 + 1e-9) - 16.0 / 81.0).abs() < 1e-15);
        }
        for (a, b) in [([0.0, 0.0, 1.0], [0.0; 3]), ([0.0; 3], [0.0, 0.0, 1.0])] {
            assert!(tight(scan(a, b), hermite_bound(&a, &b, 1.0)));
        }
    }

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
