//! The mid-span acceleration's responses (docs/model.md §6): its peak located between
//! samples, its RMS over the crossing and its maximum transient vibration value (the
//! largest 1 s running RMS), from a chain of polynomial pieces of a(t) = w_tt(L/2, t).
//!
//! The fast scheme samples a(t) at the start, the three Gauss nodes and the end of each
//! step, and a step's piece is the quartic through those five samples; the reference
//! integrator's piece between two of its (much shorter) steps is the cubic through those
//! points and their neighbours (`PointPieces`). Every
//! integral of a² over a piece, or over part of one, is exact for the piece (five-point
//! Gauss–Legendre integrates p² of a quartic exactly).
//!
//! ## References
//! - ISO 2631-1:1997, §6.3.1: the running RMS with integration time τ = 1 s and the
//!   maximum transient vibration value MTVV = max_t a_rms(t).
//! - HiVoSS, "Design of Footbridges: Guideline" (2008), §4.2 and Sétra, "Footbridges:
//!   assessment of vibrational behaviour" (2006): comfort classes on the peak
//!   acceleration.

use std::collections::VecDeque;

/// Integration time τ of the running RMS whose maximum is the MTVV, s (ISO 2631-1).
pub const MTVV_WINDOW_S: f64 = 1.0;

/// The three Gauss–Legendre nodes on [0, 1] (the fast scheme's node fractions).
const G: [f64; 3] = [0.112_701_665_379_258_3, 0.5, 0.887_298_334_620_741_7];

/// The fractions of a fast-scheme step at which a(t) is sampled for its piece.
pub(crate) const STEP_FRACTIONS: [f64; 5] = [0.0, G[0], G[1], G[2], 1.0];

/// Five-point Gauss–Legendre nodes and weights on [0, 1] (exact to degree 9).
const GX: [f64; 5] = [
    0.046_910_077_030_668,
    0.230_765_344_947_158_5,
    0.5,
    0.769_234_655_052_841_5,
    0.953_089_922_969_332,
];
const GW: [f64; 5] = [
    0.118_463_442_528_094_5,
    0.239_314_335_249_683_2,
    0.284_444_444_444_444_4,
    0.239_314_335_249_683_2,
    0.118_463_442_528_094_5,
];

/// max over [0, 1] of Σ|L_i(θ)| for the Lagrange basis on [`STEP_FRACTIONS`] (2.1427…),
/// rounded up: no point of a step's quartic exceeds this times its largest sample.
const LEBESGUE_STEP: f64 = 2.1428;

/// The monomial coefficients of the Lagrange basis polynomials on `x`:
/// `m[i][k]` is the coefficient of θ^k in L_i(θ).
const fn lagrange_monomials(x: [f64; 5]) -> [[f64; 5]; 5] {
    let mut m = [[0.0; 5]; 5];
    let mut i = 0;
    while i < 5 {
        // Π_{j≠i} (θ − x_j) / (x_i − x_j), expanded one factor at a time.
        let mut c = [0.0; 5];
        c[0] = 1.0;
        let mut deg = 0;
        let mut j = 0;
        while j < 5 {
            if j != i {
                let d = x[i] - x[j];
                let mut k = deg + 1;
                while k > 0 {
                    c[k] = (c[k - 1] - x[j] * c[k]) / d;
                    k -= 1;
                }
                c[0] = -x[j] * c[0] / d;
                deg += 1;
            }
            j += 1;
        }
        m[i] = c;
        i += 1;
    }
    m
}

/// [`lagrange_monomials`] of [`STEP_FRACTIONS`].
const STEP_BASIS: [[f64; 5]; 5] = lagrange_monomials(STEP_FRACTIONS);

/// One piece of a(t): p(θ) = Σ c_k θ^k on [t0, t0 + h], θ = (t − t0)/h.
#[derive(Debug, Clone, Copy)]
struct Piece {
    t0: f64,
    h: f64,
    c: [f64; 5],
    /// ∫ a² from 0 to t0.
    cum0: f64,
}

impl Piece {
    #[inline]
    fn end(&self) -> f64 {
        self.t0 + self.h
    }

    /// p(θ) and dp/dθ.
    #[inline]
    fn eval(&self, th: f64) -> (f64, f64) {
        let c = &self.c;
        let (mut p, mut d) = (c[4], 0.0);
        for k in (0..4).rev() {
            d = d * th + p;
            p = p * th + c[k];
        }
        (p, d)
    }

    /// ∫ a² from t0 to t0 + θ·h (exact for the piece).
    #[inline]
    fn int_sq(&self, th: f64) -> f64 {
        let mut s = 0.0;
        for k in 0..5 {
            let v = self.eval(th * GX[k]).0;
            s += GW[k] * v * v;
        }
        s * th * self.h
    }
}

/// Largest |p| at a stationary point of p inside (0, 1), if any, as (value, θ).
///
/// The roots of p″ (at most a quadratic) split [0, 1] into pieces on which p′ is
/// monotone; each holds at most one root of p′, located by safeguarded Newton iteration.
fn interior_peak(c: &[f64; 5]) -> Option<(f64, f64)> {
    let d1 = |t: f64| c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * 4.0 * c[4]));
    let d2 = |t: f64| 2.0 * c[2] + t * (6.0 * c[3] + t * 12.0 * c[4]);
    let p = |t: f64| c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * c[4])));
    let mut cuts = [0.0; 4];
    let n = crate::track::unit_quadratic_roots(12.0 * c[4], 6.0 * c[3], 2.0 * c[2], &mut cuts, 1);
    cuts[n] = 1.0;
    let cuts = &mut cuts[..=n];
    cuts.sort_by(f64::total_cmp);
    let mut best: Option<(f64, f64)> = None;
    for w in cuts.windows(2) {
        let fl = d1(w[0]);
        if fl * d1(w[1]) < 0.0 {
            let t = crate::track::bracketed_root(|t| (d1(t), d2(t)), w[0], w[1], fl);
            let v = p(t).abs();
            if best.is_none_or(|(bv, _)| v > bv) {
                best = Some((v, t));
            }
        }
    }
    best
}

/// The acceleration responses of one run, accumulated piece by piece.
#[derive(Debug, Clone)]
pub(crate) struct AccTrack {
    t_cross_s: f64,
    max_acc: f64,
    /// ∫ a² from 0 to the last piece's end.
    cum: f64,
    /// ∫ a² over the crossing (up to the last piece that ends inside it).
    cum_cross: f64,
    t_last: f64,
    /// The pieces that a window ending in a pending step, or at the last piece end, can
    /// reach.
    pieces: VecDeque<Piece>,
    /// The index in `pieces` of the piece holding the start of the last end's window
    /// (window starts only move forward, so it is found by walking, not searching).
    lag: usize,
    /// The window integral ∫_{t−τ}^{t} a² at the last piece end.
    w_last: f64,
    /// Pieces pushed so far.
    n_pieces: u64,
    /// Steps (pieces) inside which the window integral may exceed the largest found,
    /// oldest first, waiting [`WINDOW_LAG`] pieces before they are searched.
    pending: VecDeque<WindowStep>,
    /// Largest window integral found.
    max_window: f64,
}

/// A piece inside which the window integral may peak above the largest found so far.
#[derive(Debug, Clone, Copy)]
struct WindowStep {
    t_a: f64,
    t_b: f64,
    /// W(t_a) + ∫ a² over the piece: no W inside it is larger (the window's start only
    /// takes away).
    bound: f64,
    /// Its index among the pieces pushed.
    piece: u64,
}

/// Samples of W(t) = ∫_{t−τ}^{t} a² per piece in the search for its maximum there.
/// W′ = a(t)² − a(t − τ)² ripples at twice the frequencies in a: on supports without a
/// dashpot the deck's upper modes keep ringing, and W's largest ripple lies between piece
/// ends (the undamped β_s = 0.8, θ0 = 40° design at 16 steps per period: MTVV 5.6× its
/// allowed error with W located from the piece ends only, 0.13× with this search).
const WINDOW_SAMPLES: usize = 16;

/// Pieces a step waits before it is searched: by then W has usually grown past the
/// step's bound where the response still grows, and the search is skipped.
const WINDOW_LAG: u64 = 4;

impl AccTrack {
    /// A tracker for a run whose crossing ends at `t_cross_s`; the first piece starts at 0.
    pub fn new(t_cross_s: f64) -> AccTrack {
        AccTrack {
            t_cross_s,
            max_acc: 0.0,
            cum: 0.0,
            cum_cross: 0.0,
            t_last: 0.0,
            pieces: VecDeque::new(),
            lag: 0,
            w_last: 0.0,
            n_pieces: 0,
            pending: VecDeque::new(),
            max_window: 0.0,
        }
    }

    /// Takes a fast-scheme step from `t0_s` of length `h_s` with a(t) sampled at
    /// [`STEP_FRACTIONS`].
    pub fn push_step(&mut self, t0_s: f64, h_s: f64, a: &[f64; 5]) {
        let mut c = [0.0; 5];
        for (ai, li) in a.iter().zip(&STEP_BASIS) {
            for k in 0..5 {
                c[k] += ai * li[k];
            }
        }
        let top = a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.max_acc = self.max_acc.max(top);
        if top * LEBESGUE_STEP > self.max_acc {
            if let Some((v, _)) = interior_peak(&c) {
                self.max_acc = self.max_acc.max(v);
            }
        }
        self.push_piece(t0_s, h_s, c);
    }

    /// Takes a straight piece of a(t) from (`t0_s`, `a0`) to (`t1_s`, `a1`) (the
    /// reference integrator's steps).
    pub fn push_line(&mut self, t0_s: f64, a0: f64, t1_s: f64, a1: f64) {
        self.max_acc = self.max_acc.max(a0.abs()).max(a1.abs());
        self.push_piece(t0_s, t1_s - t0_s, [a0, a1 - a0, 0.0, 0.0, 0.0]);
    }

    /// Takes a single sample (the start of a run): its value counts for the peak.
    pub fn observe(&mut self, a: f64) {
        self.max_acc = self.max_acc.max(a.abs());
    }

    fn push_piece(&mut self, t0: f64, h: f64, c: [f64; 5]) {
        if !(h > 0.0) {
            return;
        }
        let piece = Piece {
            t0,
            h,
            c,
            cum0: self.cum,
        };
        let int_piece = piece.int_sq(1.0);
        self.cum += int_piece;
        let end = piece.end();
        if end <= self.t_cross_s * (1.0 + 1e-12) {
            self.cum_cross = self.cum;
        } else if t0 < self.t_cross_s * (1.0 - 1e-12) {
            // The piece that holds the end of the crossing counts up to it. The
            // integrators end a piece at t_cross (to rounding: the same tolerance as
            // above, so that their results keep their bits); this is for other feeds.
            self.cum_cross = piece.cum0 + piece.int_sq((self.t_cross_s - t0) / h);
        }
        self.t_last = end;
        self.pieces.push_back(piece);
        // The window at this end; the piece waits to be searched if W may peak above the
        // largest so far inside it.
        let w_end = self.cum - self.cum_at_window_start(end - MTVV_WINDOW_S);
        let bound = self.w_last + int_piece;
        self.max_window = self.max_window.max(w_end);
        if bound > self.max_window {
            self.pending.push_back(WindowStep {
                t_a: t0,
                t_b: end,
                bound,
                piece: self.n_pieces,
            });
        }
        self.w_last = w_end;
        self.n_pieces += 1;
        while let Some(&s) = self.pending.front() {
            if s.bound > self.max_window {
                if self.n_pieces - s.piece <= WINDOW_LAG {
                    break;
                }
                self.max_window = self.max_window.max(self.window_max_in(s.t_a, s.t_b));
            }
            self.pending.pop_front();
        }
        // Pieces no window from the oldest pending step or the last end on can reach.
        let keep_from = self.pending.front().map_or(end, |s| s.t_a) - MTVV_WINDOW_S;
        while self.pieces.len() > 1 && self.pieces[0].end() <= keep_from {
            self.pieces.pop_front();
            self.lag = self.lag.saturating_sub(1);
        }
    }

    /// [`cum_at`](Self::cum_at) for the start `t` of the window ending at the newest piece's
    /// end: the same piece and value, found from the previous window start onwards.
    fn cum_at_window_start(&mut self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        let last = self.pieces.len() - 1;
        while self.lag < last && self.pieces[self.lag].end() < t {
            self.lag += 1;
        }
        let p = &self.pieces[self.lag];
        let th = ((t - p.t0) / p.h).clamp(0.0, 1.0);
        p.cum0 + p.int_sq(th)
    }

    /// ∫ a² from 0 to t (t at most the last piece's end; 0 before the start).
    fn cum_at(&self, t: f64) -> f64 {
        if t <= 0.0 {
            return 0.0;
        }
        let i = self
            .pieces
            .partition_point(|p| p.end() < t)
            .min(self.pieces.len() - 1);
        let p = &self.pieces[i];
        let th = ((t - p.t0) / p.h).clamp(0.0, 1.0);
        p.cum0 + p.int_sq(th)
    }

    /// a(t) and da/dt (0 before the start).
    fn acc_at(&self, t: f64) -> (f64, f64) {
        if t <= 0.0 {
            return (0.0, 0.0);
        }
        let i = self
            .pieces
            .partition_point(|p| p.end() < t)
            .min(self.pieces.len() - 1);
        let p = &self.pieces[i];
        let (v, d) = p.eval(((t - p.t0) / p.h).clamp(0.0, 1.0));
        (v, d / p.h)
    }

    /// The largest W(t) = ∫_{t−τ}^{t} a² for t in [t_a, t_b] (a piece held): the largest of
    /// [`WINDOW_SAMPLES`] + 1 samples, and where W′ = a(t)² − a(t − τ)² falls through 0
    /// beside the largest, W at that root (safeguarded Newton iteration).
    fn window_max_in(&self, t_a: f64, t_b: f64) -> f64 {
        let w = |t: f64| self.cum_at(t) - self.cum_at(t - MTVV_WINDOW_S);
        let at = |j: usize| t_a + (t_b - t_a) * j as f64 / WINDOW_SAMPLES as f64;
        let (mut best, mut best_j) = (f64::NEG_INFINITY, 0);
        for j in 0..=WINDOW_SAMPLES {
            let v = w(at(j));
            if v > best {
                (best, best_j) = (v, j);
            }
        }
        let slope = |t: f64| -> (f64, f64) {
            let (a, da) = self.acc_at(t);
            let (b, db) = self.acc_at(t - MTVV_WINDOW_S);
            (a * a - b * b, 2.0 * (a * da - b * db))
        };
        let (lo, hi) = (
            at(best_j.saturating_sub(1)),
            at((best_j + 1).min(WINDOW_SAMPLES)),
        );
        let s_lo = slope(lo).0;
        if s_lo > 0.0 && slope(hi).0 < 0.0 {
            let t = crate::track::bracketed_root(slope, lo, hi, s_lo);
            best = best.max(w(t));
        }
        best
    }

    /// Peak |a|, m/s².
    pub fn max_acc(&self) -> f64 {
        self.max_acc
    }

    /// RMS of a over the crossing, m/s².
    pub fn rms_acc(&self) -> f64 {
        let span = self.t_cross_s.min(self.t_last).max(f64::MIN_POSITIVE);
        (self.cum_cross / span).sqrt()
    }

    /// The maximum transient vibration value, max over t of the running RMS with
    /// integration time [`MTVV_WINDOW_S`], m/s².
    pub fn mtvv(&self) -> f64 {
        // The steps still waiting to be searched, without changing the tracker (a run's
        // responses may be read before it ends).
        let mut m = self.max_window;
        for s in &self.pending {
            if s.bound > m {
                m = m.max(self.window_max_in(s.t_a, s.t_b));
            }
        }
        (m.max(0.0) / MTVV_WINDOW_S).sqrt()
    }
}

/// The polynomial through the points `nodes` (distinct times) at `t`, in Lagrange form.
pub(crate) fn lagrange(nodes: &[(f64, f64)], t: f64) -> f64 {
    let mut v = 0.0;
    for (q, &(tq, aq)) in nodes.iter().enumerate() {
        let mut l = 1.0;
        for (r, &(tr, _)) in nodes.iter().enumerate() {
            if r != q {
                l *= (t - tr) / (tq - tr);
            }
        }
        v += aq * l;
    }
    v
}

/// Turns a stream of (t, a) points, such as the reference integrator's steps, into
/// pieces for [`AccTrack`]: each piece between two points is the cubic through them and
/// their neighbours (the quadratic through three points at the ends of a stream), so
/// that the peak, RMS and MTVV of a(t) are those of a smooth interpolant, not of the
/// broken line through the points.
#[derive(Debug, Clone, Default)]
pub(crate) struct PointPieces {
    /// The last points not yet fully used, oldest first (at most four).
    pts: Vec<(f64, f64)>,
    /// Pieces emitted so far from this stream (the first uses the quadratic).
    emitted: usize,
}

impl PointPieces {
    /// Takes the next point; emits the piece it completes into `tr`.
    pub fn push(&mut self, t: f64, a: f64, tr: &mut AccTrack) {
        if self.pts.last().is_some_and(|&(t1, _)| t <= t1) {
            // A repeated time (the left limit at a breakpoint, then the right one): the
            // stream restarts there.
            self.flush(tr);
        }
        if self.pts.is_empty() && self.emitted == 0 {
            tr.observe(a);
        }
        self.pts.push((t, a));
        match self.pts.len() {
            3 if self.emitted == 0 => {
                // The first piece, from the quadratic through the first three points.
                self.emit(0, 1, tr);
            }
            4 => {
                self.emit(1, 2, tr);
                self.pts.remove(0);
            }
            _ => {}
        }
    }

    /// Emits what is left of the stream (its last piece from the quadratic through its last
    /// three points, or a line when it has only two) and starts a new one.
    pub fn flush(&mut self, tr: &mut AccTrack) {
        let n = self.pts.len();
        if n == 2 && self.emitted == 0 {
            let [(t0, a0), (t1, a1)] = [self.pts[0], self.pts[1]];
            tr.push_line(t0, a0, t1, a1);
        } else if n >= 3 {
            // The pieces not emitted yet: the last one (and the middle one of a stream of three
            // whose first piece is out).
            let first = if self.emitted == 0 { 1 } else { n - 2 };
            let fit = [self.pts[n - 3], self.pts[n - 2], self.pts[n - 1]];
            for i in first..n - 1 {
                self.emit_with(i, i + 1, &fit, tr);
            }
        }
        self.pts.clear();
        self.emitted = 0;
    }

    fn emit(&mut self, i: usize, j: usize, tr: &mut AccTrack) {
        let pts = self.pts.clone();
        self.emit_with(i, j, &pts, tr);
    }

    /// The piece from point i to point j of the stream, from the polynomial through `fit`.
    fn emit_with(&mut self, i: usize, j: usize, fit: &[(f64, f64)], tr: &mut AccTrack) {
        let (t0, t1) = (self.pts[i].0, self.pts[j].0);
        let h = t1 - t0;
        let mut a = STEP_FRACTIONS.map(|f| lagrange(fit, t0 + f * h));
        // The ends exactly as given.
        a[0] = self.pts[i].1;
        a[4] = self.pts[j].1;
        tr.push_step(t0, h, &a);
        self.emitted += 1;
    }
}

/// The comfort class of a peak vertical acceleration (docs/model.md §6; Sétra 2006, HiVoSS
/// 2008): `"CL1"` below 0.5 m/s², `"CL2"` from 0.5 below 1.0, `"CL3"` from 1.0 to 2.5
/// inclusive, `"CL4"` above 2.5 (the guidelines' ranges 0.5–1.0 and 1.0–2.5 share their
/// ends; a class takes its lower end, and CL4 is "above 2.5"); `None` for NaN (a run that
/// was not integrated).
pub fn comfort_class(acc_m_s2: f64) -> Option<&'static str> {
    if acc_m_s2.is_nan() {
        None
    } else if acc_m_s2 < 0.5 {
        Some("CL1")
    } else if acc_m_s2 < 1.0 {
        Some("CL2")
    } else if acc_m_s2 <= 2.5 {
        Some("CL3")
    } else {
        Some("CL4")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn the_step_basis_interpolates_its_samples() {
        for (i, li) in STEP_BASIS.iter().enumerate() {
            for (j, &x) in STEP_FRACTIONS.iter().enumerate() {
                let v: f64 = (0..5).map(|k| li[k] * x.powi(k as i32)).sum();
                assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_lebesgue_bound_holds() {
        let worst = (0..=20_000)
            .map(|q| {
                let t = q as f64 / 20_000.0;
                STEP_BASIS
                    .iter()
                    .map(|li| (0..5).map(|k| li[k] * t.powi(k as i32)).sum::<f64>().abs())
                    .sum::<f64>()
            })
            .fold(0.0f64, f64::max);
        assert!(
            worst <= LEBESGUE_STEP && worst > LEBESGUE_STEP - 1e-3,
            "{worst}"
        );
    }

    /// Steps of a sinusoid: the peak between samples, its RMS and its running RMS.
    fn sine_track(amp: f64, f_hz: f64, h: f64, t_end: f64, t_cross: f64) -> AccTrack {
        let a = |t: f64| amp * (2.0 * PI * f_hz * t + 0.3).sin();
        let mut tr = AccTrack::new(t_cross);
        tr.observe(a(0.0));
        let n = (t_end / h).round() as usize;
        for s in 0..n {
            let t0 = s as f64 * h;
            let x = STEP_FRACTIONS.map(|f| a(t0 + f * h));
            tr.push_step(t0, h, &x);
        }
        tr
    }

    /// A slow mode with a fast one riding on it (an undamped deck's upper mode): W′
    /// ripples faster than the pieces, and the largest window lies between piece ends.
    /// The tracker's MTVV is that of its own pieces, searched by brute force (engine 0.7,
    /// which searched only where W peaked among three piece ends, fell 2e-3 short on the
    /// first case).
    #[test]
    fn the_largest_window_between_piece_ends_is_found_where_it_ripples() {
        for (f_fast, amp_fast) in [(9.1, 0.4), (27.2, 0.3), (13.6, 0.3), (54.4, 0.2)] {
            let a = |t: f64| {
                (2.0 * PI * 1.7 * t).sin() * (1.0 + 0.01 * t)
                    + amp_fast * (2.0 * PI * f_fast * t).sin()
            };
            let (h, t_end) = (1.0 / (16.0 * 1.7), 6.0);
            let mut tr = AccTrack::new(t_end);
            let mut pieces: Vec<Piece> = Vec::new();
            let mut cum = 0.0;
            for i in 0..(t_end / h).round() as usize {
                let t0 = i as f64 * h;
                let x = STEP_FRACTIONS.map(|f| a(t0 + f * h));
                tr.push_step(t0, h, &x);
                let mut c = [0.0; 5];
                for (xi, li) in x.iter().zip(&STEP_BASIS) {
                    for k in 0..5 {
                        c[k] += xi * li[k];
                    }
                }
                let p = Piece {
                    t0,
                    h,
                    c,
                    cum0: cum,
                };
                cum += p.int_sq(1.0);
                pieces.push(p);
            }
            let cum_at = |t: f64| -> f64 {
                if t <= 0.0 {
                    return 0.0;
                }
                let i = ((t / h) as usize).min(pieces.len() - 1);
                let p = &pieces[i];
                p.cum0 + p.int_sq(((t - p.t0) / h).clamp(0.0, 1.0))
            };
            let w = |t: f64| cum_at(t) - cum_at(t - MTVV_WINDOW_S);
            let n = pieces.len();
            let dt = t_end / (n * 400) as f64;
            let (j_best, _) = (1..=n * 400)
                .map(|j| (j, w(j as f64 * dt)))
                .fold((0, 0.0f64), |b, x| if x.1 > b.1 { x } else { b });
            // Finer around the best sample: to 1e-4 of its spacing.
            let t_best = j_best as f64 * dt;
            let brute = (0..=20_000)
                .map(|k| w((t_best - dt + 2.0 * dt * k as f64 / 20_000.0).min(t_end)))
                .fold(0.0f64, f64::max);
            let ends = (1..=n).map(|i| w(i as f64 * h)).fold(0.0f64, f64::max);
            let got = tr.mtvv().powi(2) * MTVV_WINDOW_S;
            // Between the piece ends by more than the tolerance cares for; found to the
            // brute force's resolution (which can only fall short).
            assert!(
                ends < brute * (1.0 - 1e-5),
                "{f_fast} Hz: {ends} against {brute}"
            );
            assert!(
                got >= brute * (1.0 - 1e-10) && got <= brute * (1.0 + 1e-9),
                "{f_fast} Hz: {got} against {brute} (piece ends {ends})"
            );
        }
    }

    #[test]
    fn a_sinusoid_sampled_coarsely_gives_its_peak_rms_and_mtvv() {
        // 8 Hz sampled at 48 steps per second (six per period): the samples alone miss
        // the peak by up to 3 %.
        let tr = sine_track(0.2, 8.0, 1.0 / 48.0, 10.0, 10.0);
        assert_relative_eq!(tr.max_acc(), 0.2, max_relative = 2e-5);
        assert_relative_eq!(tr.rms_acc(), 0.2 / 2f64.sqrt(), max_relative = 1e-4);
        // The running RMS of a whole number of periods is the RMS.
        assert_relative_eq!(tr.mtvv(), 0.2 / 2f64.sqrt(), max_relative = 1e-4);
    }

    /// A beat: the running RMS swings, and its maximum is located between piece ends.
    #[test]
    fn the_running_rms_maximum_is_located_between_steps() {
        let a = |t: f64| (2.0 * PI * 2.0 * t).sin() * (1.0 + 0.8 * (2.0 * PI * 0.1 * t).sin());
        let h = 1.0 / 32.0;
        let mut tr = AccTrack::new(20.0);
        for s in 0..(20.0 / h) as usize {
            let t0 = s as f64 * h;
            tr.push_step(t0, h, &STEP_FRACTIONS.map(|f| a(t0 + f * h)));
        }
        // The exact running RMS, by fine quadrature, over a fine grid of window ends.
        let n = 400;
        let window = |t: f64| -> f64 {
            let lo = (t - 1.0).max(0.0);
            let k = 4000;
            let dx = (t - lo) / k as f64;
            (0..k)
                .map(|i| a(lo + (i as f64 + 0.5) * dx).powi(2))
                .sum::<f64>()
                * dx
        };
        let best = (0..=n * 20)
            .map(|i| window(i as f64 / n as f64))
            .fold(0.0f64, f64::max);
        assert_relative_eq!(tr.mtvv(), best.sqrt(), max_relative = 2e-6);
    }

    /// The RMS covers the crossing only, up to a t_cross inside a step; the peak and the
    /// MTVV cover the whole record, tail included (docs/model.md §6): a calm crossing
    /// (0.1 m/s² at 2 Hz until 5.01 s) and a loud tail (0.3 m/s² at 3 Hz to 8 s).
    #[test]
    fn the_rms_ends_at_the_crossing_and_the_peak_and_mtvv_take_the_tail() {
        let (t_cross, t_end, h): (f64, f64, f64) = (5.01, 8.0, 1.0 / 64.0);
        let a = |t: f64| {
            if t <= 5.0 {
                0.1 * (2.0 * PI * 2.0 * t).sin()
            } else {
                0.3 * (2.0 * PI * 3.0 * (t - 5.0)).sin()
            }
        };
        let mut tr = AccTrack::new(t_cross);
        for s in 0..(t_end / h).round() as usize {
            let t0 = s as f64 * h;
            tr.push_step(t0, h, &STEP_FRACTIONS.map(|f| a(t0 + f * h)));
        }
        // ∫ a² over [0, 5] is ten whole periods of the first sine; over (5, 5.01] the
        // second one, A²/2·(t − sin(2ωt)/(2ω)).
        let w = 2.0 * PI * 3.0;
        let tail = 0.09 / 2.0 * (0.01 - (2.0 * w * 0.01).sin() / (2.0 * w));
        let rms = ((0.01 / 2.0 * 5.0 + tail) / t_cross).sqrt();
        assert_relative_eq!(tr.rms_acc(), rms, max_relative = 1e-6);
        assert_relative_eq!(tr.max_acc(), 0.3, max_relative = 1e-6);
        // A 1 s window inside the tail holds three whole periods of the loud sine.
        assert_relative_eq!(tr.mtvv(), 0.3 / 2f64.sqrt(), max_relative = 1e-6);
    }

    /// A record shorter than the 1 s window: a = 0 before t = 0, so the MTVV is
    /// √(∫ a² / 1 s), below the RMS over the crossing (docs/model.md, "The MTVV window").
    #[test]
    fn a_record_shorter_than_the_window_is_padded_with_rest() {
        let (t_end, h): (f64, f64) = (0.5, 1.0 / 64.0);
        let a = |t: f64| 0.2 * (2.0 * PI * 4.0 * t).sin();
        let mut tr = AccTrack::new(t_end);
        for s in 0..(t_end / h).round() as usize {
            let t0 = s as f64 * h;
            tr.push_step(t0, h, &STEP_FRACTIONS.map(|f| a(t0 + f * h)));
        }
        // Two whole periods: ∫ a² = 0.04/2 · 0.5 s.
        assert_relative_eq!(tr.rms_acc(), 0.2 / 2f64.sqrt(), max_relative = 1e-6);
        assert_relative_eq!(tr.mtvv(), (0.01f64 / 1.0).sqrt(), max_relative = 1e-6);
    }

    #[test]
    fn lines_give_the_trapezoid_free_integral() {
        let mut tr = AccTrack::new(2.0);
        tr.push_line(0.0, 0.0, 1.0, 1.0);
        tr.push_line(1.0, 1.0, 2.0, 1.0);
        // ∫ a² = 1/3 + 1 over 2 s.
        assert_relative_eq!(
            tr.rms_acc(),
            (4.0f64 / 3.0 / 2.0).sqrt(),
            max_relative = 1e-14
        );
        assert_eq!(tr.max_acc(), 1.0);
        assert_relative_eq!(tr.mtvv(), 1.0, max_relative = 1e-12);
    }

    #[test]
    fn comfort_classes() {
        assert_eq!(comfort_class(0.1), Some("CL1"));
        assert_eq!(comfort_class(0.5), Some("CL2"));
        assert_eq!(comfort_class(0.99), Some("CL2"));
        assert_eq!(comfort_class(1.0), Some("CL3"));
        assert_eq!(comfort_class(2.5), Some("CL3"));
        assert_eq!(comfort_class(2.5000001), Some("CL4"));
        assert_eq!(comfort_class(f64::NAN), None);
    }
}
