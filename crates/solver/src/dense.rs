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
//! (the larger of the errors in value and in slope/ω, as fractions of the mode's
//! amplitude) is 1e-11 at ω·h = 1.46 (the default design's top mode at 32 steps per
//! period), 2e-9 at 1.95, 1e-6 at 2.9.
//!
//! The window needs equal steps and smooth forcing over all six ends. Where the centred
//! window would cross the walker's arrival or departure, a join of the transfer envelope
//! or a change of step length, a window shifted to one side of the step is taken instead
//! (the step fourth or second of the window's five, then last or first, in that order): so the
//! steps beside the end of the crossing, the run's first and last steps and the steps
//! beside a join are refined too. Only a step that no window of equal steps without a
//! break can hold (the short last step of the crossing, a step with a join inside) keeps
//! its located values. A peak is refined once its window's last end is known, up to four
//! steps after its own (two for the centred window): [`Refiner`] holds the candidates until then.

use crate::fast::NODES;
use crate::track::{illinois, ForceLaw};

/// The fractions of a step at which its five samples are taken.
pub(crate) const STEP_SAMPLES: [f64; 5] = [0.0, NODES[0], NODES[1], NODES[2], 1.0];

/// Step ends in a window: two before the step, its own two, two after (centred).
const ENDS: usize = 6;

/// Step ends a refiner holds: a window may start four ends before its step's first end
/// and end five after it.
const RING: usize = 10;

/// Where a step may sit in its window, in order of preference: the window starts k ends
/// before the step's first end (k = 2: centred; 0 and 4: the step at an edge of it). The
/// interpolation error grows towards the window's edges (of a mode's amplitude, in value
/// and slope/ω: at ω·h = 1.46 radians per step 1e-11 centred, 4e-11 one end off, 2e-9 at
/// the edge; at 2.9, 1e-6, 3e-6 and 1.5e-4), so the nearest to centred that forms is taken.
const OFFSETS: [usize; 5] = [2, 3, 1, 4, 0];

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
/// evaluated on the step that starts `k` ends into the window (k = 2: the middle step,
/// between the third and fourth end).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WindowPoly {
    /// Monomial coefficients in x.
    c: [f64; N],
    /// dx/dt.
    dxdt: f64,
    /// x at the step's start (θ = 0): (k − 2.5) / 2.5.
    x0: f64,
}

impl WindowPoly {
    pub fn new(ends: &[[f64; 3]; ENDS], h: f64, k: usize) -> WindowPoly {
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
            x0: (k as f64 - HALF_SPAN) / HALF_SPAN,
        }
    }

    /// y, ẏ, ÿ and the third rate at the fraction θ of its step (Horner's rule:
    /// (x·q + c)′ = x·q′ + q, ″ = x·q″ + 2q′, ‴ = x·q‴ + 3q″).
    #[inline]
    pub fn eval(&self, th: f64) -> [f64; 4] {
        let x = self.x0 + th / HALF_SPAN;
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
/// still be refined: the node samples' own error near the run's maximum, below 1e-4 of a
/// peak down to 16 steps per period on the default grid's designs, with a margin.
/// Refining every located peak instead changed no response by more than 1.2e-13 on eight
/// designs × 51 f_p × two load models at 5–20 steps (docs/numerics.md, "The 1e-3 gate").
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
    /// The last [`RING`] step ends, by index modulo [`RING`].
    ends: [EndData; RING],
    /// Step ends pushed so far.
    n_ends: usize,
    /// An end replaced after it was pushed (the departure's, without the load), and the
    /// end as first pushed: the steps before it see that one, the steps after the other.
    replaced: Option<(usize, EndData)>,
    pending: Vec<Candidate>,
    laws: [Option<ForceLaw>; 2],
}

/// What a candidate's window is, as far as the ends pushed so far tell.
enum Window {
    /// The window starts this many ends before the candidate's step.
    Ready(usize),
    /// The preferred window that may still form needs ends not yet pushed.
    Wait,
    /// No window forms: the candidate keeps its located value.
    Never,
}

impl Refiner {
    /// A refiner for a run whose forcing has joins at `breaks` (s), with the ends' laws.
    pub fn new(mut breaks: Vec<f64>, laws: [Option<ForceLaw>; 2]) -> Refiner {
        breaks.sort_by(f64::total_cmp);
        Refiner {
            breaks,
            ends: [EndData::default(); RING],
            n_ends: 0,
            replaced: None,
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
        self.ends[self.n_ends % RING] = e;
        self.n_ends += 1;
    }

    /// Replaces the last end pushed (the departure's sample without the load) for the
    /// windows that start on it; those that end on it keep the end as pushed.
    pub fn replace_last_end(&mut self, e: EndData) {
        if self.n_ends > 0 {
            let i = self.n_ends - 1;
            let slot = &mut self.ends[i % RING];
            self.replaced = Some((i, *slot));
            *slot = e;
        }
    }

    /// Whether any candidate waits.
    #[inline]
    pub fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Settles every pending candidate whose window is decided (all of them with `all`:
    /// the run is over, and a window short of ends will not form) into `peaks`, in the
    /// order they were taken. A candidate that can no longer beat its running peak (the
    /// peak has grown since it was taken, by [`REFINE_MARGIN`] at least) is not refined.
    pub fn drain(&mut self, all: bool, peaks: &mut Peaks) {
        let mut keep = 0;
        for i in 0..self.pending.len() {
            let c = self.pending[i];
            if c.value <= peaks.v[c.what] * (1.0 - REFINE_MARGIN) {
                continue;
            }
            let (v, t) = match self.window(c.step, all) {
                Window::Wait => {
                    self.pending[keep] = c;
                    keep += 1;
                    continue;
                }
                Window::Never => (c.value, c.t),
                Window::Ready(k) => self.refine(&c, k).unwrap_or((c.value, c.t)),
            };
            peaks.apply(c.what, v, t);
        }
        self.pending.truncate(keep);
    }

    /// The window of step `n`: the first of [`OFFSETS`] whose six ends are equally spaced
    /// with no break strictly inside, unless one before it still waits for its ends.
    fn window(&self, n: usize, all: bool) -> Window {
        for k in OFFSETS {
            let Some(s) = n.checked_sub(k) else { continue };
            if s + ENDS > self.n_ends {
                if all {
                    continue;
                }
                return Window::Wait;
            }
            if s + RING < self.n_ends {
                continue;
            }
            let w = self.ends_from(s);
            let h = w[1].t - w[0].t;
            if !(h > 0.0) || (1..ENDS).any(|j| ((w[j].t - w[j - 1].t) - h).abs() > 1e-9 * h) {
                continue;
            }
            let (a, b) = (w[0].t + 1e-9 * h, w[ENDS - 1].t - 1e-9 * h);
            if self.breaks.iter().any(|&x| x > a && x < b) {
                continue;
            }
            return Window::Ready(k);
        }
        Window::Never
    }

    /// The six held ends from end `s` on (a replaced end as first pushed when it is the
    /// last of them).
    fn ends_from(&self, s: usize) -> [EndData; ENDS] {
        std::array::from_fn(|j| match self.replaced {
            Some((i, e)) if j == ENDS - 1 && i == s + j => e,
            _ => self.ends[(s + j) % RING],
        })
    }

    /// The candidate's value on its window polynomial, and its time.
    fn refine(&self, c: &Candidate, k: usize) -> Option<(f64, f64)> {
        let w = self.ends_from(c.step - k);
        let h = w[1].t - w[0].t;
        let t0 = w[k].t;
        let q = if c.what >= FORCE {
            TRAVEL + c.what - FORCE
        } else {
            c.what
        };
        let p = WindowPoly::new(&std::array::from_fn(|j| w[j].q[q]), h, k);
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
        let p = WindowPoly::new(&ends_of(|t| [y(t)[0], y(t)[1], y(t)[2]], t0, h), h, 2);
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

    /// A mode of ω·h radians per step: the window polynomial's errors (in value and in
    /// slope, as fractions of the mode's amplitude) on the step k ends into the window
    /// are those the module's documentation and [`OFFSETS`] quote; on the middle step
    /// the polynomial of a shifted window gives what the centred one does.
    #[test]
    fn the_window_polynomial_follows_a_mode_to_its_quoted_accuracy() {
        let cases = [
            (1.46, [5e-9, 1e-10, 3e-11, 1e-10, 5e-9]),
            (1.95, [5e-7, 1e-8, 3e-9, 1e-8, 5e-7]),
            (2.9, [3e-4, 7e-6, 2e-6, 7e-6, 3e-4]),
        ];
        for (wh, bounds) in cases {
            let h = 0.02;
            let w: f64 = wh / h;
            for (k, bound) in bounds.into_iter().enumerate() {
                let mut worst = 0.0f64;
                for ph in 0..9 {
                    let phi = ph as f64 * 0.37;
                    let f = |t: f64| {
                        let a = w * t + phi;
                        [a.sin(), w * a.cos(), -w * w * a.sin()]
                    };
                    // The window's ends t0 − 2h … t0 + 3h; the step k ends into it
                    // starts at t0 + (k − 2)·h.
                    let p = WindowPoly::new(&ends_of(f, 1.0, h), h, k);
                    let ts = 1.0 + (k as f64 - 2.0) * h;
                    for i in 0..=400 {
                        let th = i as f64 / 400.0;
                        let a = w * (ts + th * h) + phi;
                        let [y, dy, _, _] = p.eval(th);
                        worst = worst.max((dy / w - a.cos()).abs());
                        worst = worst.max((y - a.sin()).abs());
                    }
                }
                println!("ω·h = {wh}, step {k} into the window: {worst:.1e}");
                assert!(
                    worst < bound,
                    "ω·h = {wh}, k = {k}: {worst:e} against {bound:e}"
                );
            }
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

    /// Running peaks of 0.5, below the test sines' peaks of 1.
    fn half_peaks() -> Peaks {
        Peaks {
            v: [0.5; 6],
            t_w: 0.0,
        }
    }

    #[test]
    fn a_candidate_is_refined_once_its_window_is_complete() {
        // sin(ωt + φ) peaks at 1 at t_peak, inside step 3 of steps h long (ω·h = 2). With
        // no break the centred window (ends 1 … 6) refines it; with a break inside step 5,
        // which rules out that window and the one after it, the window of ends 0 … 5
        // does, as soon (once end 6 shows the centred one is ruled out).
        let (h, w, phi) = peaked_sine(0.05, 3.31 * 0.05);
        for breaks in [vec![], vec![5.5 * h]] {
            let mut r = Refiner::new(breaks.clone(), [None, None]);
            let mut peaks = half_peaks();
            // Step 3 is tracked after end 3: a peak located a little off, with a wrong value.
            feed(
                &mut r,
                &mut peaks,
                (h, w, phi),
                9,
                |r| r.add(W, 0.33, NODES[0], NODES[1], 0.99, 0.0),
                |n, p| assert_eq!(p.v[W] == 0.5, n < 6, "after end {n}, breaks {breaks:?}"),
            );
            // To the true peak.
            let (v, t) = (peaks.v[W], peaks.t_w);
            assert!((v - 1.0).abs() < 5e-8, "{v}, breaks {breaks:?}");
            assert!((t - 3.31 * h).abs() < 1e-8, "{t}, breaks {breaks:?}");
            assert_eq!(peaks.v[FLEX], 0.5);
        }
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
    /// sin(ωt + φ) with its peak of 1 at `t_peak`, ω·h = 2.
    fn peaked_sine(h: f64, t_peak: f64) -> (f64, f64, f64) {
        let w = 2.0 / h;
        (h, w, std::f64::consts::FRAC_PI_2 - w * t_peak)
    }

    #[test]
    fn the_last_steps_of_a_run_are_refined_on_the_window_before_them() {
        // The peak in step 7 of a run that ends on end 8: only the window of ends 3 … 8
        // holds the step, once the run is over.
        let (h, w, phi) = peaked_sine(0.05, 7.6 * 0.05);
        let mut r = Refiner::new(vec![], [None, None]);
        let mut peaks = half_peaks();
        for n in 0..=8 {
            r.push_end(sine_end(w, phi, n as f64 * h));
            r.drain(false, &mut peaks);
            if n == 7 {
                r.add(W, 0.6, NODES[1], NODES[2], 0.99, 0.0);
            }
        }
        assert_eq!(peaks.v[W], 0.5);
        r.drain(true, &mut peaks);
        // The step at the window's edge: its error at ω·h = 2 is 2.5e-7 of the amplitude
        // at most (the accuracy test above).
        assert!((peaks.v[W] - 1.0).abs() < 3e-7, "{}", peaks.v[W]);
        assert!(!r.has_pending());
    }

    #[test]
    fn a_window_that_ends_on_a_replaced_end_takes_the_end_as_first_pushed() {
        // The departure at end 8 (a break), its end replaced after it was pushed by the
        // sample without the load (here: nonsense). The peak in step 6 is refined on the
        // window of ends 3 … 8, with end 8 as it was pushed.
        let (h, w, phi) = peaked_sine(0.05, 6.4 * 0.05);
        let mut r = Refiner::new(vec![8.0 * h], [None, None]);
        let mut peaks = half_peaks();
        for n in 0..=12 {
            r.push_end(sine_end(w, phi, n as f64 * h));
            if n == 8 {
                r.replace_last_end(EndData {
                    t: 8.0 * h,
                    q: [[7.0, -3.0, 2.0]; 4],
                });
            }
            r.drain(false, &mut peaks);
            if n == 6 {
                r.add(W, 0.4, NODES[0], NODES[2], 0.99, 0.0);
            }
        }
        assert!((peaks.v[W] - 1.0).abs() < 5e-8, "{}", peaks.v[W]);
    }
}
