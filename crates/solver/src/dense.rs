//! Peaks refined on the step ends: the value of a located peak (deflection, bending
//! deflection, support travel, support force) taken from an interpolant of the six step
//! ends around its step, not from the Gauss-node samples it was located on.
//!
//! The fast scheme's state is far more accurate at the step ends than at the Gauss nodes
//! inside a step (measured on the default design, moving mass, f_p = 1.68 Hz, against the
//! same scheme at 512 steps per period: the left support force's error, as a fraction of
//! its peak, 2.3e-8 at the ends and 3.2e-6 at the nodes at 32 steps; 4.3e-7 and 4.3e-5 at
//! 16; the bending deflection's 1.1e-7 and 1.0e-6 at 32). A peak located between node
//! samples inherits the nodes' error, and on damped soft supports that error, not the
//! integration's at the ends, set the step count (docs/benchmarks.md, "Which response sets
//! the count"). So the node samples only *locate* a peak (the quintic Hermite interpolant
//! of [`crate::track`] and its cheap bounds, as before); its value comes from the
//! polynomial through the value, rate and second rate at the six step ends t_{n−2} …
//! t_{n+3} around the step n that holds it (degree 17), evaluated at its stationary point
//! found near the located one. Its interpolation error for a mode of ω·h radians per step
//! is 2e-10 of the mode's amplitude in slope at ω·h = 1.46 (the default design's top mode
//! at 32 steps per period), 2e-9 at 1.95, 1e-6 at 2.9.
//!
//! The window needs equal steps and smooth forcing over all six: where it would cross
//! the walker's arrival or departure, a join of the transfer envelope, or a change of step
//! length, the located peak keeps the value it was located with. A peak is refined once
//! the window's last end is known, two steps after its own: [`Refiner`] holds the
//! candidates until then.

use crate::fast::NODES;
use crate::track::{illinois, ForceLaw};

/// The fractions of a step at which its five samples are taken.
pub(crate) const STEP_SAMPLES: [f64; 5] = [0.0, NODES[0], NODES[1], NODES[2], 1.0];

/// Step ends in a window: two before the step, its own two, two after.
const ENDS: usize = 6;

/// Conditions of the window polynomial: value, rate and second rate at each end.
const N: usize = 3 * ENDS;

/// Half the window's span in steps: x = (t − t_mid) / (HALF_SPAN · h) ∈ [−1, 1].
const HALF_SPAN: f64 = 2.5;

/// The inverse of the confluent Vandermonde matrix of the window polynomial in x (row 3j + d:
/// the d-th x-derivative of x^0 … x^17 at end j, x_j = (j − 2.5) / 2.5), so that its
/// monomial coefficients are `WINDOW_INVERSE · data`; computed at compile time.
const WINDOW_INVERSE: [[f64; N]; N] = window_inverse();

/// [`WINDOW_INVERSE`] by Gauss–Jordan elimination with partial pivoting.
const fn window_inverse() -> [[f64; N]; N] {
    let mut a = [[0.0; N]; N];
    let mut r = 0;
    while r < N {
        let (j, d) = (r / 3, r % 3);
        let x = (j as f64 - HALF_SPAN) / HALF_SPAN;
        let mut k = d;
        while k < N {
            // The d-th derivative of x^k: k!/(k − d)! · x^(k − d).
            let mut v = 1.0;
            let mut i = 0;
            while i < d {
                v *= (k - i) as f64;
                i += 1;
            }
            let mut i = 0;
            while i < k - d {
                v *= x;
                i += 1;
            }
            a[r][k] = v;
            k += 1;
        }
        r += 1;
    }
    let mut inv = [[0.0; N]; N];
    let mut i = 0;
    while i < N {
        inv[i][i] = 1.0;
        i += 1;
    }
    let mut col = 0;
    while col < N {
        let mut piv = col;
        let mut r = col + 1;
        while r < N {
            if a[r][col].abs() > a[piv][col].abs() {
                piv = r;
            }
            r += 1;
        }
        let (ra, ri) = (a[piv], inv[piv]);
        a[piv] = a[col];
        inv[piv] = inv[col];
        a[col] = ra;
        inv[col] = ri;
        let d = a[col][col];
        let mut c = 0;
        while c < N {
            a[col][c] /= d;
            inv[col][c] /= d;
            c += 1;
        }
        let mut r = 0;
        while r < N {
            if r != col {
                let f = a[r][col];
                let mut c = 0;
                while c < N {
                    a[r][c] -= f * a[col][c];
                    inv[r][c] -= f * inv[col][c];
                    c += 1;
                }
            }
            r += 1;
        }
        col += 1;
    }
    inv
}

/// The window polynomial of one quantity: through [y, ẏ, ÿ] at six step ends `h` apart,
/// evaluated on the middle step (between the third and fourth end).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WindowPoly {
    /// Monomial coefficients in x.
    c: [f64; N],
    /// dx/dt.
    dxdt: f64,
}

impl WindowPoly {
    pub fn new(ends: &[[f64; 3]; ENDS], h: f64) -> WindowPoly {
        let dtdx = HALF_SPAN * h;
        let scale = [1.0, dtdx, dtdx * dtdx];
        let data: [f64; N] = std::array::from_fn(|r| ends[r / 3][r % 3] * scale[r % 3]);
        let mut c = [0.0; N];
        for (ci, row) in c.iter_mut().zip(WINDOW_INVERSE.iter()) {
            let mut acc = 0.0;
            for (r, d) in row.iter().zip(data.iter()) {
                acc += r * d;
            }
            *ci = acc;
        }
        WindowPoly {
            c,
            dxdt: 1.0 / dtdx,
        }
    }

    /// y, ẏ, ÿ and the third rate at the fraction θ of the middle step (Horner's rule:
    /// (x·q + c)′ = x·q′ + q, ″ = x·q″ + 2q′, ‴ = x·q‴ + 3q″).
    #[inline]
    pub fn eval(&self, th: f64) -> [f64; 4] {
        let x = (th - 0.5) / HALF_SPAN;
        let c = &self.c;
        let (mut p, mut d1, mut d2, mut d3) = (c[N - 1], 0.0, 0.0, 0.0);
        for k in (0..N - 1).rev() {
            d3 = d3 * x + 3.0 * d2;
            d2 = d2 * x + 2.0 * d1;
            d1 = d1 * x + p;
            p = p * x + c[k];
        }
        let s = self.dxdt;
        [p, d1 * s, d2 * s * s, d3 * s * s * s]
    }
}

/// The root of `g` near `th0` in [lo, hi]: first in a bracket of an eighth of the
/// interval around `th0`, then in the whole interval; `None` when neither brackets a sign
/// change.
pub(crate) fn root_near(g: impl Fn(f64) -> f64, lo: f64, hi: f64, th0: f64) -> Option<f64> {
    let d = 0.125 * (hi - lo);
    let (a, b) = ((th0 - d).max(lo), (th0 + d).min(hi));
    let (ga, gb) = (g(a), g(b));
    if ga * gb < 0.0 {
        return Some(illinois(g, a, b, ga, gb));
    }
    let (gl, gh) = (g(lo), g(hi));
    (gl * gh < 0.0).then(|| illinois(g, lo, hi, gl, gh))
}

/// The refined quantities, in the order of [`EndData::q`] and then the two forces.
pub(crate) const W: usize = 0;
pub(crate) const FLEX: usize = 1;
/// The travel (stroke) of end e is `TRAVEL + e`, its force `FORCE + e`.
pub(crate) const TRAVEL: usize = 2;
pub(crate) const FORCE: usize = 4;

/// How far below the running maximum a peak located on the node samples may lie and
/// still be refined: the node samples' own error, below 1e-4 of a peak down to 16 steps
/// per period on the default grid's designs, with a margin.
pub(crate) const REFINE_MARGIN: f64 = 1e-3;

/// The running peaks a refined value goes into: |w| (with its time), |flex|, the two
/// travels and the two forces, indexed by [`W`], [`FLEX`], [`TRAVEL`] + e, [`FORCE`] + e.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Peaks {
    pub v: [f64; 6],
    pub t_w: f64,
}

impl Peaks {
    fn apply(&mut self, what: usize, v: f64, t: f64) {
        if what == W {
            if v > self.v[W] {
                self.v[W] = v;
                self.t_w = t;
            }
        } else {
            self.v[what] = self.v[what].max(v);
        }
    }
}

/// One step end's samples of the refined quantities: time, and [y, ẏ, ÿ] of the mid-span
/// deflection, the bending deflection and the two support travels.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct EndData {
    pub t: f64,
    pub q: [[f64; 3]; 4],
}

/// A peak located on the node samples of a step, waiting for its window.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Candidate {
    /// The step, from end `step` to end `step + 1` (end 0 is the start).
    pub step: usize,
    /// [`W`], [`FLEX`], [`TRAVEL`] + e or [`FORCE`] + e.
    pub what: usize,
    /// Where it was located, and the sample interval (or pair of intervals, for a node
    /// sample) it lies in, as fractions of the step.
    pub th0: f64,
    pub lo: f64,
    pub hi: f64,
    /// Its value and time as located, kept where no window forms.
    pub value: f64,
    pub t: f64,
}

/// The step ends and pending candidates of one run.
#[derive(Debug, Clone)]
pub(crate) struct Refiner {
    /// Times no window may cross: the transfer envelope's joins and the end of the crossing.
    breaks: Vec<f64>,
    /// The last [`ENDS`] step ends, by index modulo [`ENDS`].
    ends: [EndData; ENDS],
    /// Step ends pushed so far.
    n_ends: usize,
    pending: Vec<Candidate>,
    laws: [Option<ForceLaw>; 2],
}

impl Refiner {
    /// A refiner for a run whose forcing has joins at `breaks` (s), with the ends' laws.
    pub fn new(mut breaks: Vec<f64>, laws: [Option<ForceLaw>; 2]) -> Refiner {
        breaks.sort_by(f64::total_cmp);
        Refiner {
            breaks,
            ends: [EndData::default(); ENDS],
            n_ends: 0,
            pending: Vec::new(),
            laws,
        }
    }

    /// The index of the step now being tracked (from the last end pushed).
    #[inline]
    pub fn step(&self) -> usize {
        self.n_ends.saturating_sub(1)
    }

    /// Takes a peak located in the current step.
    #[inline]
    pub fn add(&mut self, what: usize, th0: f64, lo: f64, hi: f64, value: f64, t: f64) {
        self.pending.push(Candidate {
            step: self.step(),
            what,
            th0,
            lo,
            hi,
            value,
            t,
        });
    }

    /// Takes the next step end (the first: the start).
    pub fn push_end(&mut self, e: EndData) {
        self.ends[self.n_ends % ENDS] = e;
        self.n_ends += 1;
    }

    /// Replaces the last end pushed (the departure's sample without the load): the windows
    /// that end on it were refined when it was pushed.
    pub fn replace_last_end(&mut self, e: EndData) {
        if self.n_ends > 0 {
            self.ends[(self.n_ends - 1) % ENDS] = e;
        }
    }

    /// Whether any candidate waits.
    #[inline]
    pub fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Settles every pending candidate whose window is complete (all of them with `all`:
    /// the run is over, and the rest keep their located values) into `peaks`, in the
    /// order they were taken. A candidate that can no longer beat its running peak (the
    /// peak has grown since it was taken, by [`REFINE_MARGIN`] at least) is not refined.
    pub fn drain(&mut self, all: bool, peaks: &mut Peaks) {
        let mut keep = 0;
        for i in 0..self.pending.len() {
            let c = self.pending[i];
            if !all && c.step + ENDS - 2 > self.n_ends {
                self.pending[keep] = c;
                keep += 1;
                continue;
            }
            if c.value <= peaks.v[c.what] * (1.0 - REFINE_MARGIN) {
                continue;
            }
            let (v, t) = self.refine(&c).unwrap_or((c.value, c.t));
            peaks.apply(c.what, v, t);
        }
        self.pending.truncate(keep);
    }

    /// The six ends around step `n`, and their common spacing, when they are all held,
    /// equally spaced and no break lies strictly inside them.
    fn window(&self, n: usize) -> Option<([EndData; ENDS], f64)> {
        if n < 2 || n + ENDS - 2 > self.n_ends || self.n_ends - (n - 2) > ENDS {
            return None;
        }
        let w: [EndData; ENDS] = std::array::from_fn(|j| self.ends[(n - 2 + j) % ENDS]);
        let h = w[1].t - w[0].t;
        if !(h > 0.0) || (1..ENDS).any(|j| ((w[j].t - w[j - 1].t) - h).abs() > 1e-9 * h) {
            return None;
        }
        let (a, b) = (w[0].t + 1e-9 * h, w[ENDS - 1].t - 1e-9 * h);
        if self.breaks.iter().any(|&x| x > a && x < b) {
            return None;
        }
        Some((w, h))
    }

    /// The candidate's value on its window polynomial, and its time.
    fn refine(&self, c: &Candidate) -> Option<(f64, f64)> {
        let (w, h) = self.window(c.step)?;
        let t0 = w[2].t;
        let q = if c.what >= FORCE {
            TRAVEL + c.what - FORCE
        } else {
            c.what
        };
        let p = WindowPoly::new(&std::array::from_fn(|j| w[j].q[q]), h);
        // At the stationary point found; with none bracketed (a flat peak next to another
        // stationary point, located further off than the bracket reaches), the largest of
        // the interval's ends and the located point, so never below the polynomial there.
        let best = |f: &dyn Fn(f64) -> f64, root: Option<f64>| -> (f64, f64) {
            match root {
                Some(th) => (f(th), t0 + th * h),
                None => [c.lo, c.th0, c.hi]
                    .map(|th| (f(th), t0 + th * h))
                    .into_iter()
                    .fold(
                        (f64::NEG_INFINITY, 0.0),
                        |b, x| if x.0 > b.0 { x } else { b },
                    ),
            }
        };
        if c.what < FORCE {
            let root = root_near(|t| p.eval(t)[1], c.lo, c.hi, c.th0);
            Some(best(&|t| p.eval(t)[0].abs(), root))
        } else {
            let law = self.laws[c.what - FORCE].as_ref()?;
            let rate = |t: f64| {
                let [u, du, ddu, _] = p.eval(t);
                law.rate(u, du, ddu)
            };
            let root = root_near(rate, c.lo, c.hi, c.th0);
            let force = |t: f64| {
                let [u, du, _, _] = p.eval(t);
                law.force(u, du).abs()
            };
            Some(best(&force, root))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ends_of(f: impl Fn(f64) -> [f64; 3], t0: f64, h: f64) -> [[f64; 3]; ENDS] {
        std::array::from_fn(|j| f(t0 + (j as f64 - 2.0) * h))
    }

    #[test]
    fn the_window_polynomial_reproduces_polynomials_of_degree_seventeen() {
        let a: [f64; N] = std::array::from_fn(|k| ((k * 7 + 3) % 11) as f64 / 11.0 - 0.4);
        // y(t) = Σ a_k ((t − 1) / 0.5)^k: moderate values over the window.
        let y = |t: f64| -> [f64; 4] {
            let x = (t - 1.0) / 0.5;
            let mut out = [0.0; 4];
            for (k, ak) in a.iter().enumerate() {
                for (d, o) in out.iter_mut().enumerate() {
                    if k >= d {
                        let fall: f64 = (0..d).map(|i| (k - i) as f64).product();
                        *o += ak * fall * x.powi((k - d) as i32) / 0.5f64.powi(d as i32);
                    }
                }
            }
            out
        };
        let (t0, h) = (0.95, 0.1);
        let p = WindowPoly::new(&ends_of(|t| [y(t)[0], y(t)[1], y(t)[2]], t0, h), h);
        for i in 0..=50 {
            let th = i as f64 / 50.0;
            let (got, want) = (p.eval(th), y(t0 + th * h));
            for d in 0..4 {
                let scale = (1.0 + want[d].abs()) * 10f64.powi(d as i32);
                assert!(
                    (got[d] - want[d]).abs() < 1e-9 * scale,
                    "derivative {d} at θ = {th}: {} against {}",
                    got[d],
                    want[d]
                );
            }
        }
    }

    /// A mode of ω·h radians per step: the window polynomial's errors on the middle step
    /// are those the module's documentation quotes.
    #[test]
    fn the_window_polynomial_follows_a_mode_to_its_quoted_accuracy() {
        for (wh, bound) in [(1.46, 1e-9), (1.95, 5e-9), (2.9, 2e-6)] {
            let h = 0.02;
            let w: f64 = wh / h;
            let mut worst = 0.0f64;
            for ph in 0..9 {
                let phi = ph as f64 * 0.37;
                let f = |t: f64| {
                    let a = w * t + phi;
                    [a.sin(), w * a.cos(), -w * w * a.sin()]
                };
                let p = WindowPoly::new(&ends_of(f, 1.0, h), h);
                for i in 0..=400 {
                    let th = i as f64 / 400.0;
                    let a = w * (1.0 + th * h) + phi;
                    worst = worst.max((p.eval(th)[1] / w - a.cos()).abs());
                    worst = worst.max((p.eval(th)[0] - a.sin()).abs());
                }
            }
            assert!(worst < bound, "ω·h = {wh}: {worst:e} against {bound:e}");
        }
    }

    fn sine_end(w: f64, phi: f64, t: f64) -> EndData {
        let a = w * t + phi;
        let y = [a.sin(), w * a.cos(), -w * w * a.sin()];
        EndData { t, q: [y; 4] }
    }

    /// Pushes the ends 0 … `last` of sin(ωt + φ), `h` apart, into `r`, settling after each
    /// (`check(n, peaks)` after end n), with `add` called once end 3 is in.
    fn feed(
        r: &mut Refiner,
        peaks: &mut Peaks,
        (h, w, phi): (f64, f64, f64),
        last: usize,
        add: impl Fn(&mut Refiner),
        check: impl Fn(usize, &Peaks),
    ) {
        for n in 0..=last {
            r.push_end(sine_end(w, phi, n as f64 * h));
            r.drain(false, peaks);
            check(n, peaks);
            if n == 3 {
                add(r);
            }
        }
    }

    #[test]
    fn a_candidate_is_refined_once_its_window_is_complete() {
        // sin(ωt + φ) peaks at 1 at t_peak, inside step 3 of steps h long (ω·h = 2).
        let (h, w) = (0.05, 40.0);
        let t_peak = 3.31 * h;
        let phi = std::f64::consts::FRAC_PI_2 - w * t_peak;
        let mut r = Refiner::new(vec![], [None, None]);
        let mut peaks = Peaks {
            v: [0.5; 6],
            t_w: 0.0,
        };
        // Step 3 is tracked after end 3: a peak located a little off, with a wrong value.
        feed(
            &mut r,
            &mut peaks,
            (h, w, phi),
            6,
            |r| r.add(W, 0.33, NODES[0], NODES[1], 0.99, 0.0),
            |n, p| {
                // Refined when end 6 (step 3's window t_1 … t_6) came in, not before.
                assert_eq!(p.v[W] == 0.5, n < 6, "after end {n}");
            },
        );
        // To the true peak.
        let (v, t) = (peaks.v[W], peaks.t_w);
        assert!((v - 1.0).abs() < 5e-9, "{v}");
        assert!((t - t_peak).abs() < 1e-9, "{t}");
        assert_eq!(peaks.v[FLEX], 0.5);
    }

    #[test]
    fn a_window_across_a_break_keeps_the_located_value() {
        let (h, w, phi) = (0.05, 40.0, 0.3);
        let mut r = Refiner::new(vec![4.5 * h], [None, None]);
        let mut peaks = Peaks {
            v: [0.1; 6],
            t_w: 0.0,
        };
        feed(
            &mut r,
            &mut peaks,
            (h, w, phi),
            8,
            |r| r.add(W, 0.5, 0.0, 1.0, 0.123, 0.7),
            |_, _| {},
        );
        assert_eq!((peaks.v[W], peaks.t_w), (0.123, 0.7));
        // At the run's end every candidate left is settled, with its located value, and
        // one that can no longer beat its peak is dropped.
        r.add(FLEX, 0.5, 0.0, 1.0, 0.456, 0.0);
        r.add(TRAVEL, 0.5, 0.0, 1.0, 0.05, 0.0);
        r.drain(true, &mut peaks);
        assert_eq!((peaks.v[FLEX], peaks.v[TRAVEL]), (0.456, 0.1));
        assert!(!r.has_pending());
    }
}
