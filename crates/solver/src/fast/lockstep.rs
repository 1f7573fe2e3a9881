//! The fast scheme run for up to [`LANES`] pacing frequencies of one design at
//! once (docs/model.md §6a). With the walking speed tied to the pacing frequency
//! (v = step length · f_p) and h = T_p / M, every lane sits at the same load
//! positions at the same step index, so the mode-shape data of a step is
//! shared; only the step weights (which depend on h) differ per lane. The lanes
//! are laid out as arrays of [`LANES`] numbers, so the arithmetic of a step is
//! vectorized across pacing frequencies. No operation mixes lanes: a lane's
//! result does not depend on its neighbours, and a single run gives the same
//! bits as the same run inside a batch.
//!
//! The mathematics is that of [`super::integrate`]: exact exponential
//! propagation in the eigenbasis, the load integrated against a quadratic
//! interpolant of the mode shapes at three Gauss nodes, the support remainders
//! from a predictor and one correction at the nodes, and the moving-mass
//! reaction solved exactly (3×3) at the nodes. Each step also forms the full
//! samples at its three Gauss nodes, so peaks are searched on intervals of
//! about a quarter step, and the RMS integrals use the Gauss rule of the step.

use super::{
    harmonic_phase, resolvent, ring_rotation, ring_weight, rings, transfer_correction,
    transfer_steps, FastSystem, PosEntry, C, MAX_HARMONICS, NODES, RING_FLOOR, RING_TEST_EVERY,
    THETAS,
};
use crate::acc::AccTrack;
use crate::dense::{EndData, Refiner, FLEX, FORCE, REFINE_MARGIN, TRAVEL, W};
use crate::dynamics::{End, System};
use crate::load::PedestrianLoad;
use crate::model::LoadModel;
use crate::results::{Responses, Status};
use crate::support::SupportLaw;
use crate::track::{hermite_bound, locate, locate_force, locate_node, ForceLaw, Running};
use crate::InstructionSet;
use std::sync::atomic::{AtomicU8, Ordering};

mod block;
mod weights;
use block::run_block_with;
use weights::{coord_weights_v, Rotations};

/// Pacing frequencies integrated together.
pub(crate) const LANES: usize = 8;
const ZERO: V = V([0.0; LANES]);

/// One number per lane, aligned to a cache line; arithmetic is lane by lane.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[repr(C, align(64))]
struct V([f64; LANES]);

impl V {
    #[inline(always)]
    fn splat(x: f64) -> V {
        V([x; LANES])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> V {
        V(each(f))
    }
}

/// `each` for the kernel: element k is `f(k)`, in order, always inlined.
/// (The standard one is not inlined everywhere, and out of line it runs without the
/// kernel's instruction set: it cost 3 % of the instructions per run where the block's
/// steps became functions of their own.)
#[inline(always)]
fn each<T: Copy + Default, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut out = [T::default(); N];
    for (k, o) in out.iter_mut().enumerate() {
        *o = f(k);
    }
    out
}

impl std::ops::Index<usize> for V {
    type Output = f64;
    #[inline(always)]
    fn index(&self, k: usize) -> &f64 {
        &self.0[k]
    }
}

impl std::ops::IndexMut<usize> for V {
    #[inline(always)]
    fn index_mut(&mut self, k: usize) -> &mut f64 {
        &mut self.0[k]
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl std::ops::$tr for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: V) -> V {
                let mut r = self;
                for k in 0..LANES {
                    r.0[k] = self.0[k] $op o.0[k];
                }
                r
            }
        }
        impl std::ops::$tr<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $f(self, o: f64) -> V {
                let mut r = self;
                for k in 0..LANES {
                    r.0[k] = self.0[k] $op o;
                }
                r
            }
        }
        impl std::ops::$tra for V {
            #[inline(always)]
            fn $fa(&mut self, o: V) {
                for k in 0..LANES {
                    self.0[k] = self.0[k] $op o.0[k];
                }
            }
        }
    };
}
lane_op!(Add, add, +, AddAssign, add_assign);
lane_op!(Sub, sub, -, SubAssign, sub_assign);
lane_op!(Mul, mul, *, MulAssign, mul_assign);
lane_op!(Div, div, /, DivAssign, div_assign);

impl V {
    #[inline(always)]
    fn sqrt(self) -> V {
        V::from_fn(|k| self.0[k].sqrt())
    }

    #[inline(always)]
    fn abs(self) -> V {
        V::from_fn(|k| self.0[k].abs())
    }

    /// Lanes where live and self > o (false for NaN, so NaN never raises a maximum).
    #[inline(always)]
    fn gt_live(&self, o: &V, live: &[bool; LANES]) -> [bool; LANES] {
        std::array::from_fn(|k| live[k] & (self.0[k] > o.0[k]))
    }

    /// self where `m`, else o.
    #[inline(always)]
    fn select(self, m: &[bool; LANES], o: V) -> V {
        V::from_fn(|k| if m[k] { self.0[k] } else { o.0[k] })
    }
}

/// Gauss–Legendre weights on [0, 1] of [`NODES`].
const GAUSS_W: [f64; 3] = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];

/// Mode-shape data of every step of the crossing, shared by all lanes.
#[derive(Debug, Clone)]
pub(crate) struct StepData {
    m: usize,
    /// Load travel per step, m.
    delta_m: f64,
    /// Full steps of the crossing.
    n_cross: usize,
    /// A last, shorter step ends the crossing.
    has_last: bool,
    /// ψ = V⁻¹Bφ(x) at [(step·4 + slot)·m + i].
    psi: [Vec<f64>; 2],
    /// ξ = φ(x)ᵀV_botΛ at [(step·4 + slot)·m + i].
    xi: [Vec<f64>; 2],
    /// [φ·φ, φ·φ(0), φ·φ(L), φ·φ(L/2)] at [step·4 + slot].
    sc: Vec<[f64; 4]>,
    /// The entry at x = 0 (the first sample).
    start: PosEntry,
}

impl StepData {
    /// Tabulates the crossing for steps that move the load by `delta_m`.
    pub fn new(fs: &FastSystem, sys: &System, delta_m: f64) -> StepData {
        let m = fs.m2;
        let delta = delta_m;
        let ratio = sys.length_m / delta;
        let n_cross = (ratio * (1.0 + 1e-12)).floor() as usize;
        let frac = ratio - n_cross as f64;
        let has_last = frac > 1e-9;
        let steps = n_cross + usize::from(has_last);
        let mut phi = vec![0.0; fs.n];
        let zero = nalgebra::Complex::new(0.0, 0.0);
        let (mut psi_c, mut xi_c) = (vec![zero; m], vec![zero; m]);
        let len = steps * 4 * m;
        let mut psi = [Vec::with_capacity(len), Vec::with_capacity(len)];
        let mut xi = [Vec::with_capacity(len), Vec::with_capacity(len)];
        let mut sc = Vec::with_capacity(steps * 4);
        for n in 0..steps {
            for th in THETAS {
                let x = if n < n_cross {
                    delta * (n as f64 + th)
                } else {
                    (n_cross as f64 + th * frac) * delta
                };
                let x = x.min(sys.length_m);
                sc.push(fs.entry_into(sys, x, &mut phi, &mut psi_c, &mut xi_c));
                for i in 0..m {
                    psi[0].push(psi_c[i].re);
                    psi[1].push(psi_c[i].im);
                    xi[0].push(xi_c[i].re);
                    xi[1].push(xi_c[i].im);
                }
            }
        }
        StepData {
            m,
            delta_m: delta,
            n_cross,
            has_last,
            psi,
            xi,
            sc,
            start: fs.entry(sys, 0.0, false, &mut phi),
        }
    }

    /// True when `load` (integrated with `steps_per_period` steps per period) can run in lockstep.
    pub fn accepts(
        &self,
        load: &PedestrianLoad,
        model: LoadModel,
        steps_per_period: usize,
    ) -> bool {
        let tp = 1.0 / load.fp_hz;
        let mm = super::steps_in_period(tp, steps_per_period);
        if model == LoadModel::MassConvective || mm != steps_per_period {
            return false;
        }
        let h = tp / mm as f64;
        let n_cross = ((load.t_cross_s / h) * (1.0 + 1e-12)).floor() as usize;
        let h_last = load.t_cross_s - n_cross as f64 * h;
        (self.delta_m - load.speed_m_per_s * h).abs() <= 1e-12 * self.delta_m
            && n_cross == self.n_cross
            && (h_last > 1e-9 * h) == self.has_last
    }
}

/// The step weights of one kind of step (full, last or tail), lane by lane. The buffers are
/// kept from block to block ([`Scratch`]), so that a block allocates nothing here.
#[derive(Default)]
struct KindW {
    /// e^{μθh} at [θ·m + i].
    e: [Vec<V>; 2],
    /// Plain weights at [(θ·3 + k)·m + i].
    w: [Vec<V>; 2],
    /// Harmonic weights at [((r·4 + θ)·3 + k)·m + i].
    wg: [Vec<V>; 2],
    /// Re(hp + hm), Im(hp − hm), Im(hp + hm), Re(hp − hm) of harmonic k + 1 at
    /// [((θ·nh + k)·3 + j)·m + i]: what the harmonic weights are combined from.
    sums: [Vec<V>; 4],
    /// The ringing split ([`ring_weight`]) of a loaded step with a moving mass: U± of
    /// ringing coordinate i at fraction θ for coordinate k at [((θ·m + k)·mc + i)·2 + s]
    /// (s = 0: e^{μ_i τ}, 1: e^{conj(μ_i) τ}), and per coordinate i < mc 1 in the lanes
    /// where it rings (0 elsewhere). Empty when no lane rings.
    ring: [Vec<V>; 2],
    ring_on: Vec<V>,
    /// The coordinates that ring in some lane.
    ring_idx: Vec<usize>,
}

impl KindW {
    /// Fills the weights of steps of length `hs` (per lane) for the loads of the first
    /// `count` lanes (the others copy the last of them), with `nh` harmonics (0: an unloaded
    /// step). `phases[r·nh + k]` (re, im per lane) are the phase factors of harmonic k + 1 at
    /// residue r, from which the harmonic weights of the `residues` step starts are combined
    /// lane-parallel.
    /// (Inlined, so that its lane-parallel arithmetic gets the kernel's instruction set.)
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn fill<'l>(
        &mut self,
        fs: &FastSystem,
        hs: &V,
        load: &dyn Fn(usize) -> &'l PedestrianLoad,
        count: usize,
        nh: usize,
        residues: usize,
        phases: &[[V; 2]],
        ring: bool,
    ) {
        let m = fs.m2;
        let mc = fs.mc;
        let size = |v: &mut Vec<V>, len: usize| {
            v.clear();
            v.resize(len, ZERO);
        };
        // e, w, wg and the sums are written in full below: they need the length only.
        let fit = |v: &mut Vec<V>, len: usize| v.resize(len, ZERO);
        for c in 0..2 {
            fit(&mut self.e[c], 4 * m);
            fit(&mut self.w[c], 12 * m);
            fit(&mut self.wg[c], residues * 12 * m);
        }
        for c in 0..4 {
            fit(&mut self.sums[c], 4 * nh * 3 * m);
        }
        // The ringing split, in the lanes (and coordinates) where a step spans half a period.
        let rings_at = |i: usize, l: usize| rings(fs.mu[i], hs[l.min(count - 1)]);
        let any_ring = ring && (0..mc).any(|i| (0..count).any(|l| rings_at(i, l)));
        for c in 0..2 {
            size(&mut self.ring[c], if any_ring { 4 * m * mc * 2 } else { 0 });
        }
        size(&mut self.ring_on, if any_ring { mc } else { 0 });
        self.ring_idx.clear();
        if any_ring {
            self.ring_idx
                .extend((0..mc).filter(|&i| (0..count).any(|l| rings_at(i, l))));
        }
        if any_ring {
            for i in 0..mc {
                self.ring_on[i] = V::from_fn(|l| if rings_at(i, l) { 1.0 } else { 0.0 });
            }
            for l in 0..count {
                for (th, &theta) in THETAS.iter().enumerate() {
                    for i in (0..mc).filter(|&i| rings_at(i, l)) {
                        let mu = fs.mu[i];
                        for (sg, nu) in [mu, mu.conj()].into_iter().enumerate() {
                            // e^{νθh} once for all the coordinates k.
                            let e_nu = ring_rotation(nu, hs[l], theta);
                            for k in 0..m {
                                let u = ring_weight(fs.mu[k], nu, hs[l], theta, e_nu);
                                let idx = ((th * m + k) * mc + i) * 2 + sg;
                                self.ring[0][idx][l] = u.re;
                                self.ring[1][idx][l] = u.im;
                            }
                        }
                    }
                }
            }
        }
        // The weights of every lane at once (padding lanes from `count` on have the last
        // real lane's load and steps, so they get its weights); harmonics beyond a lane's
        // own stay zero.
        let fp = V::from_fn(|l| load(l.min(count - 1)).fp_hz);
        let has: [[bool; LANES]; MAX_HARMONICS] =
            std::array::from_fn(|k| std::array::from_fn(|l| k < load(l.min(count - 1)).harmonics));
        for (th, &theta) in THETAS.iter().enumerate() {
            let rot = Rotations::new(hs, &fp, nh, theta);
            for (i, &mu) in fs.mu.iter().enumerate() {
                let cw = coord_weights_v(mu, &rot);
                self.e[0][th * m + i] = cw.e.re;
                self.e[1][th * m + i] = cw.e.im;
                for j in 0..3 {
                    let idx = (th * 3 + j) * m + i;
                    self.w[0][idx] = cw.w[j].re;
                    self.w[1][idx] = cw.w[j].im;
                    for (k, (a, b)) in cw.harm.iter().enumerate().take(nh) {
                        let hidx = ((th * nh + k) * 3 + j) * m + i;
                        let (a, b) = (a[j], b[j]);
                        let on = &has[k];
                        self.sums[0][hidx] = (a.re + b.re).select(on, ZERO);
                        self.sums[1][hidx] = (a.im - b.im).select(on, ZERO);
                        self.sums[2][hidx] = (a.im + b.im).select(on, ZERO);
                        self.sums[3][hidx] = (a.re - b.re).select(on, ZERO);
                    }
                }
            }
        }
        // The ringing split's padding lanes copy the last real lane.
        for v in self.ring.iter_mut() {
            for x in v.iter_mut() {
                for l in count..LANES {
                    x[l] = x[count - 1];
                }
            }
        }
        // wg[r] = w + Σ_k (ph_k(r)·hp_k + conj(ph_k(r))·hm_k).
        let [s0, s1, s2, s3] = &self.sums;
        let (wg_r, wg_i) = {
            let [a, b] = &mut self.wg;
            (a, b)
        };
        for r in 0..residues {
            let ph = &phases[r * nh..(r + 1) * nh];
            for th in 0..4 {
                for jm in 0..3 * m {
                    let idx = th * 3 * m + jm;
                    let mut gr = self.w[0][idx];
                    let mut gi = self.w[1][idx];
                    for (k, &[pr, pi]) in ph.iter().enumerate() {
                        let hidx = (th * nh + k) * 3 * m + jm;
                        gr += pr * s0[hidx] - pi * s1[hidx];
                        gi += pr * s2[hidx] + pi * s3[hidx];
                    }
                    wg_r[r * 12 * m + idx] = gr;
                    wg_i[r * 12 * m + idx] = gi;
                }
            }
        }
    }
}

/// Buffers a batch's blocks share, one after the other.
#[derive(Default)]
struct Scratch {
    full: KindW,
    last: KindW,
    tail: KindW,
}

/// One end's law, lane-parallel.
#[derive(Clone, Copy)]
struct EndLaw {
    active: bool,
    /// Some for a QZS end: (k_v, bars·k_h, L_bar, s at z = 0, cos θ0), z_s, S.
    qzs: Option<([f64; 5], f64, f64)>,
    k_linear: f64,
    k_lin: f64,
    lambda: f64,
    stroke_down: f64,
    stroke_up: f64,
}

impl EndLaw {
    fn new(e: &End) -> EndLaw {
        let (qzs, k_linear) = match e.law {
            SupportLaw::Qzs {
                fast,
                z_s_m,
                static_load_n,
                ..
            } => (Some((fast.coefficients(), z_s_m, static_load_n)), 0.0),
            SupportLaw::Linear { k_n_per_m } => (None, k_n_per_m),
            SupportLaw::Rigid => (None, 0.0),
        };
        EndLaw {
            active: e.active,
            qzs,
            k_linear,
            k_lin: e.k_lin,
            lambda: e.lambda,
            stroke_down: e.stroke_down,
            stroke_up: e.stroke_up,
        }
    }

    /// f(u) (without the dashpot), N.
    #[inline(always)]
    fn spring(&self, u: &V) -> V {
        match self.qzs {
            Some(([k_v, nk_h, l, s0, c], z_s, s_load)) => {
                let z = *u + z_s;
                let s = V::splat(s0) - z;
                let b2 = V::splat(l * l) - s * s;
                let b = b2.sqrt();
                let p = z * k_v + (b - l * c) * s * nk_h / b;
                V::from_fn(|k| if b2.0[k] > 0.0 { p.0[k] } else { f64::NAN }) - s_load
            }
            None => *u * self.k_linear,
        }
    }

    /// f(u) for an active end (zero otherwise: not used).
    #[inline(always)]
    fn spring_if_active(&self, u: &V) -> V {
        if self.active {
            self.spring(u)
        } else {
            ZERO
        }
    }

    /// The remainder f(u) − k_lin·u from f(u) = `spring` ([`Self::spring_if_active`]).
    #[inline(always)]
    fn remainder_from(&self, spring: &V, u: &V) -> V {
        if !self.active || self.qzs.is_none() {
            return ZERO;
        }
        *spring - *u * self.k_lin
    }

    /// f′(u), N/m (zero for an inactive end: not used).
    #[inline(always)]
    fn stiffness(&self, u: &V) -> V {
        if !self.active {
            return ZERO;
        }
        match self.qzs {
            Some(([k_v, nk_h, l, s0, c], z_s, _)) => {
                let s = V::splat(s0) - (*u + V::splat(z_s));
                let b2 = V::splat(l * l) - s * s;
                let b3 = b2 * b2.sqrt();
                V::splat(k_v) + (V::splat(c * l * l * l) / b3 - V::splat(1.0)) * nk_h
            }
            None => V::splat(self.k_linear),
        }
    }

    /// d/dt (f(u) + λ·u̇) = f′(u)·u̇ + λ·ü, N/s.
    #[inline(always)]
    fn rate(&self, u: &V, du: &V, ddu: &V) -> V {
        if !self.active {
            return ZERO;
        }
        self.stiffness(u) * *du + *ddu * self.lambda
    }

    /// f(u) + λ·u̇ from f(u) = `spring`.
    #[inline(always)]
    fn force_from(&self, spring: &V, du: &V) -> V {
        if !self.active {
            return ZERO;
        }
        *spring + *du * self.lambda
    }

    fn exceeded(&self, u: f64) -> bool {
        self.active && (u >= self.stroke_down || -u >= self.stroke_up)
    }
}

/// Scalar forcings at the three nodes of a step: p (moving mass), s0, sL (support remainders).
#[derive(Clone, Copy)]
struct Unk {
    p: [V; 3],
    s0: [V; 3],
    sl: [V; 3],
}

/// Lane-parallel samples (as [`crate::track::Sample`]).
#[derive(Clone, Copy, Default)]
struct SampleV {
    t: V,
    w: [V; 3],
    flex: [V; 3],
    /// Support travel [u, u̇, ü] per end.
    u: [[V; 3]; 2],
    /// Support force [F, F′] per end.
    force: [[V; 2]; 2],
}

/// Lane-parallel running maxima and integrals (as [`crate::track::Tracker`]).
///
/// It holds no copy of the previous sample: [`TrackV::push`] is handed it (the kernel keeps
/// its samples in place, so a 704-byte copy per sample is saved).
#[derive(Default)]
struct TrackV {
    run: Running<V>,
    /// The acceleration's responses per lane, fed step by step ([`TrackV::push_acc`]).
    acc: Vec<AccTrack>,
    /// The ends' force laws ([`ForceLaw`]).
    laws: [Option<ForceLaw>; 2],
    /// Per lane, the peaks located on the node samples, refined on the step ends
    /// ([`crate::dense`], as [`crate::track::Tracker::push_step`]).
    refiners: Vec<Refiner>,
}

impl TrackV {
    /// `breaks(k)`: the times no refinement window of lane k may cross
    /// ([`PedestrianLoad::peak_breaks`]).
    fn new(
        start: &SampleV,
        live: &[bool; LANES],
        t_cross_s: &V,
        laws: [Option<ForceLaw>; 2],
        breaks: impl Fn(usize) -> Vec<f64>,
    ) -> TrackV {
        let mut t = TrackV {
            acc: (0..LANES).map(|k| AccTrack::new(t_cross_s[k])).collect(),
            laws,
            refiners: (0..LANES).map(|k| Refiner::new(breaks(k), laws)).collect(),
            ..TrackV::default()
        };
        t.take_maxima(start, live);
        for k in 0..LANES {
            t.acc[k].observe(start.w[2][k]);
            t.refiners[k].push_end(end_data(start, k));
        }
        t
    }

    /// The step end `end` into the lanes' refiners, and the peaks whose windows it
    /// completes into the maxima.
    #[inline(never)]
    fn push_end(&mut self, end: &SampleV, live: &[bool; LANES]) {
        for k in 0..LANES {
            if live[k] {
                let r = &mut self.refiners[k];
                r.push_end(end_data(end, k));
                if r.has_pending() {
                    settle(r, &mut self.run, k, false);
                }
            }
        }
    }

    /// Replaces the last step end of the live lanes (the departure's sample without the
    /// load, as [`crate::track::Tracker::restart_from`]).
    fn replace_last_end(&mut self, end: &SampleV, live: &[bool; LANES]) {
        for k in 0..LANES {
            if live[k] {
                self.refiners[k].replace_last_end(end_data(end, k));
            }
        }
    }

    /// Settles every lane's peaks still waiting for their step ends, with their located
    /// values (the run is over).
    fn finish(&mut self) {
        for k in 0..LANES {
            settle(&mut self.refiners[k], &mut self.run, k, true);
        }
    }

    /// The acceleration piece of the step from `start` over the `nodes` to `end` in the
    /// live lanes (length `hs`).
    #[inline(always)]
    fn push_acc(
        &mut self,
        start: &SampleV,
        nodes: &[SampleV; 3],
        end: &SampleV,
        hs: &V,
        live: &[bool; LANES],
    ) {
        for k in 0..LANES {
            if live[k] {
                let a = [
                    start.w[2][k],
                    nodes[0].w[2][k],
                    nodes[1].w[2][k],
                    nodes[2].w[2][k],
                    end.w[2][k],
                ];
                self.acc[k].push_step(start.t[k], hs[k], &a);
            }
        }
    }

    /// Maxima at the samples themselves.
    #[inline(always)]
    fn take_maxima(&mut self, s: &SampleV, live: &[bool; LANES]) {
        let a = s.w[0].abs();
        let up = a.gt_live(&self.run.max_defl, live);
        self.run.max_defl = a.select(&up, self.run.max_defl);
        self.run.t_at_max = s.t.select(&up, self.run.t_at_max);
        let f = s.flex[0].abs();
        self.run.max_flex = f.select(&f.gt_live(&self.run.max_flex, live), self.run.max_flex);
        self.run.t_last = s.t.select(live, self.run.t_last);
        for e in 0..2 {
            let u = s.u[e][0].abs();
            self.run.max_u[e] = u.select(&u.gt_live(&self.run.max_u[e], live), self.run.max_u[e]);
            let f = s.force[e][0].abs();
            self.run.max_force[e] = f.select(
                &f.gt_live(&self.run.max_force[e], live),
                self.run.max_force[e],
            );
        }
    }

    /// Takes sample `i + 1` of a step's five (`st`: its start, the three nodes, its end) and
    /// the peaks between it and sample `i`: an end's values into the maxima, a node's and
    /// the peaks located on the quintic of the two samples to the lanes' refiners (as
    /// [`crate::track::Tracker::push_step`], in the same order lane by lane).
    #[inline(always)]
    fn push_in_step(&mut self, st: &[&SampleV; 5], i: usize, live: &[bool; LANES]) {
        let (p, s) = (st[i], st[i + 1]);
        if i == 3 {
            self.take_maxima(s, live);
        } else {
            self.nodes(st, i + 1, live);
        }
        // Which lanes may hold a new peak inside the interval (lane-parallel test), down to
        // the refinement's margin below the running maxima.
        let mut need_w = [false; LANES];
        let mut need_f = [false; LANES];
        for k in 0..LANES {
            let h = s.t[k] - p.t[k];
            let ok = live[k] & (h > 0.0);
            need_w[k] = ok
                & may_peak(
                    [p.w[0][k], p.w[1][k], p.w[2][k]],
                    [s.w[0][k], s.w[1][k], s.w[2][k]],
                    h,
                    self.run.max_defl[k] * (1.0 - REFINE_MARGIN),
                );
            need_f[k] = ok
                & may_peak(
                    [p.flex[0][k], p.flex[1][k], p.flex[2][k]],
                    [s.flex[0][k], s.flex[1][k], s.flex[2][k]],
                    h,
                    self.run.max_flex[k] * (1.0 - REFINE_MARGIN),
                );
        }
        self.support_peaks(p, s, i, live);
        for k in 0..LANES {
            if !(need_w[k] | need_f[k]) {
                continue;
            }
            let ts = (p.t[k], s.t[k]);
            let r = &mut self.refiners[k];
            if need_w[k] {
                let a = [p.w[0][k], p.w[1][k], p.w[2][k]];
                let b = [s.w[0][k], s.w[1][k], s.w[2][k]];
                locate(r, W, (&a, &b), i, ts, self.run.max_defl[k]);
            }
            if need_f[k] {
                let a = [p.flex[0][k], p.flex[1][k], p.flex[2][k]];
                let b = [s.flex[0][k], s.flex[1][k], s.flex[2][k]];
                locate(r, FLEX, (&a, &b), i, ts, self.run.max_flex[k]);
            }
        }
    }

    /// Node sample `j` of the step `st` to the live lanes' refiners, where a peak may sit
    /// on it (as [`crate::track::Tracker::push_step`]).
    #[inline(never)]
    fn nodes(&mut self, st: &[&SampleV; 5], j: usize, live: &[bool; LANES]) {
        let (p, s, nx) = (st[j - 1], st[j], st[j + 1]);
        for k in 0..LANES {
            if !live[k] {
                continue;
            }
            let (r, run, t) = (&mut self.refiners[k], &self.run, s.t[k]);
            let rise = |a: &[V], b: &[V]| (a[0][k] * a[1][k], b[0][k] * b[1][k]);
            let node = |y: &[V]| (y[0][k].abs(), t);
            locate_node(r, W, j, node(&s.w), rise(&p.w, &nx.w), run.max_defl[k]);
            let fl = rise(&p.flex, &nx.flex);
            locate_node(r, FLEX, j, node(&s.flex), fl, run.max_flex[k]);
            for e in 0..2 {
                let (u, f) = (rise(&p.u[e], &nx.u[e]), rise(&p.force[e], &nx.force[e]));
                locate_node(r, TRAVEL + e, j, node(&s.u[e]), u, run.max_u[e][k]);
                locate_node(r, FORCE + e, j, node(&s.force[e]), f, run.max_force[e][k]);
            }
        }
    }

    /// The support travels' and forces' peaks located between `p` and `s` (sample interval
    /// `i` of a step), in the lanes where the cheap bounds allow one, to the refiners.
    /// Lane by lane in scalar code, so kept out of line: inlined into every copy of the
    /// kernel it only adds compile time and code size.
    #[inline(never)]
    fn support_peaks(&mut self, p: &SampleV, s: &SampleV, i: usize, live: &[bool; LANES]) {
        for e in 0..2 {
            for k in 0..LANES {
                let h = s.t[k] - p.t[k];
                if !(live[k] & (h > 0.0)) {
                    continue;
                }
                let ts = (p.t[k], s.t[k]);
                let r = &mut self.refiners[k];
                let a = [p.u[e][0][k], p.u[e][1][k], p.u[e][2][k]];
                let b = [s.u[e][0][k], s.u[e][1][k], s.u[e][2][k]];
                let beat = self.run.max_u[e][k];
                if may_peak(a, b, h, beat * (1.0 - REFINE_MARGIN)) {
                    locate(r, TRAVEL + e, (&a, &b), i, ts, beat);
                }
                if let Some(law) = &self.laws[e] {
                    let fa = [p.force[e][0][k], p.force[e][1][k]];
                    let fb = [s.force[e][0][k], s.force[e][1][k]];
                    let beat = self.run.max_force[e][k];
                    locate_force(r, law, e, (&a, &b), (&fa, &fb), i, ts, beat);
                }
            }
        }
    }

    fn responses(&self, k: usize, t_cross_s: f64) -> Responses {
        let span = t_cross_s.min(self.run.t_last[k]).max(f64::MIN_POSITIVE);
        Responses {
            max_defl_m: self.run.max_defl[k],
            t_at_max_s: self.run.t_at_max[k],
            max_flex_m: self.run.max_flex[k],
            max_acc_m_s2: self.acc[k].max_acc(),
            mtvv_acc_m_s2: self.acc[k].mtvv(),
            rms_defl_m: (self.run.int_w2[k] / span).sqrt(),
            rms_acc_m_s2: self.acc[k].rms_acc(),
            max_stroke_left_m: self.run.max_u[0][k],
            max_stroke_right_m: self.run.max_u[1][k],
            max_support_force_left_n: self.run.max_force[0][k],
            max_support_force_right_n: self.run.max_force[1][k],
        }
    }
}

/// False when |p| cannot exceed `beat` inside [a, b] (length h): either the
/// interpolant's bound ([`hermite_bound`]) is below it, or p is monotone there (same slope sign
/// at both ends and too little curvature for the slope to change sign in between),
/// so its extremes are the end samples, already counted.
#[inline(always)]
fn may_peak(a: [f64; 3], b: [f64; 3], h: f64, beat: f64) -> bool {
    let curv = a[2].abs().max(b[2].abs());
    let monotone = (a[1] * b[1] > 0.0) & (1.5 * curv * h < a[1].abs() + b[1].abs());
    (hermite_bound(&a, &b, h) > beat) & !monotone
}

/// Lane `k`'s step-end samples for its refiner.
#[inline(always)]
fn end_data(s: &SampleV, k: usize) -> EndData {
    let q = |y: &[V; 3]| [y[0][k], y[1][k], y[2][k]];
    EndData {
        t: s.t[k],
        q: [q(&s.w), q(&s.flex), q(&s.u[0]), q(&s.u[1])],
    }
}

/// Lane `k`'s refined peaks into its maxima ([`Refiner::drain`]).
fn settle(r: &mut Refiner, run: &mut Running<V>, k: usize, all: bool) {
    let mut p = run.peaks(|v| v[k]);
    r.drain(all, &mut p);
    run.store(&p, |v, x| v[k] = x);
}

/// Re(row q · z) for output row q of the by-coordinate table (as one row of
/// [`Eval::dots`], in the same order).
#[inline(always)]
fn re_dot_row(rows_t: &[[f64; 18]], q: usize, z: &[Vec<V>; 2], off: usize, mc: usize) -> V {
    let mut acc = ZERO;
    for (i, row) in rows_t.iter().enumerate().take(mc) {
        acc += z[0][off + i] * row[q] - z[1][off + i] * row[9 + q];
    }
    for (i, row) in rows_t.iter().enumerate().skip(mc) {
        acc += z[0][off + i] * row[q];
    }
    acc
}

/// Re(row · z) for a row given as two slices; coordinates from `mc` on are real.
#[inline(always)]
fn re_dot_s(rr: &[f64], ri: &[f64], z: &[Vec<V>; 2], off: usize, mc: usize) -> V {
    let mut acc = ZERO;
    for i in 0..mc {
        acc += z[0][off + i] * rr[i] - z[1][off + i] * ri[i];
    }
    for i in mc..rr.len() {
        acc += z[0][off + i] * rr[i];
    }
    acc
}

/// Everything a block of lanes needs from the design.
struct Ctx<'a> {
    fs: &'a FastSystem,
    sd: &'a StepData,
    ends: [EndLaw; 2],
    /// The ends' laws for the support forces' peaks between samples.
    force_laws: [Option<ForceLaw>; 2],
    /// Output rows (as FastSystem::rows) by coordinate: [re of rows 0..9, im of rows 0..9].
    rows_t: Vec<[f64; 18]>,
    mass: bool,
    nonlinear: bool,
    length_m: f64,
    /// ψ(0) and ψ(L) as (re, im) per coordinate.
    psi_end: [Vec<[f64; 2]>; 2],
}

/// Per-step mode-shape data of a loaded step (shared by the lanes).
#[derive(Clone, Copy)]
struct StepRef<'a> {
    psi: [&'a [f64]; 2],
    xi: [&'a [f64]; 2],
    sc: &'a [[f64; 4]],
}

impl<'a> StepRef<'a> {
    #[inline(always)]
    fn new(sd: &'a StepData, n: usize) -> StepRef<'a> {
        let m = sd.m;
        let r = |v: &'a Vec<f64>, len: usize| -> &'a [f64] {
            if v.is_empty() {
                &[]
            } else {
                &v[n * len..(n + 1) * len]
            }
        };
        StepRef {
            psi: [r(&sd.psi[0], 4 * m), r(&sd.psi[1], 4 * m)],
            xi: [r(&sd.xi[0], 4 * m), r(&sd.xi[1], 4 * m)],
            sc: &sd.sc[n * 4..(n + 1) * 4],
        }
    }
}

/// The widest instruction set the kernel may use in this process, as `InstructionSet as u8`
/// (benchmarks lower it to time the narrower kernels on a CPU that has the wider; every
/// kernel gives the same bits).
static WIDEST: AtomicU8 = AtomicU8::new(InstructionSet::Avx512 as u8);

/// Caps the instruction set of the kernel for this process (see
/// [`crate::limit_instruction_set`]).
pub(crate) fn limit_instruction_set(widest: InstructionSet) {
    WIDEST.store(widest as u8, Ordering::Relaxed);
}

/// The cap of [`limit_instruction_set`].
pub(crate) fn widest() -> InstructionSet {
    match WIDEST.load(Ordering::Relaxed) {
        2 => InstructionSet::Avx512,
        1 => InstructionSet::Avx2,
        _ => InstructionSet::Baseline,
    }
}

/// The kernel that runs when `widest` is allowed: the widest the CPU has, at most `widest`.
fn kernel(widest: InstructionSet) -> InstructionSet {
    #[cfg(target_arch = "x86_64")]
    {
        if widest >= InstructionSet::Avx512 && std::is_x86_feature_detected!("avx512f") {
            return InstructionSet::Avx512;
        }
        if widest >= InstructionSet::Avx2 && std::is_x86_feature_detected!("avx2") {
            return InstructionSet::Avx2;
        }
    }
    let _ = widest;
    InstructionSet::Baseline
}

/// The instruction set the kernel runs with on this CPU, within the cap of
/// [`limit_instruction_set`]: "avx512", "avx2" or "baseline".
pub(crate) fn instruction_set() -> &'static str {
    kernel(widest()).name()
}

/// Integrates up to [`LANES`] runs of one design in lockstep; every load must pass
/// [`StepData::accepts`]. The kernel uses at most the instruction set `widest` (what the
/// process allows: [`widest`]). Returns (status, responses,
/// error) per load, in order.
pub(crate) fn integrate(
    fs: &FastSystem,
    sys: &System,
    sd: &StepData,
    loads: &[PedestrianLoad],
    load_model: LoadModel,
    steps_per_period: usize,
    widest: InstructionSet,
) -> Vec<(Status, Responses, Option<String>)> {
    let m = fs.m2;
    let ctx = Ctx {
        fs,
        sd,
        ends: [EndLaw::new(&sys.ends[0]), EndLaw::new(&sys.ends[1])],
        force_laws: [ForceLaw::of(&sys.ends[0]), ForceLaw::of(&sys.ends[1])],
        rows_t: (0..m)
            .map(|i| {
                std::array::from_fn(|q| {
                    if q < 9 {
                        fs.rows[q][i].re
                    } else {
                        fs.rows[q - 9][i].im
                    }
                })
            })
            .collect(),
        mass: load_model != LoadModel::Force,
        nonlinear: sys.ends.iter().any(|e| e.active && !e.is_linear()),
        length_m: sys.length_m,
        psi_end: std::array::from_fn(|e| fs.psi_end[e].iter().map(|c| [c.re, c.im]).collect()),
    };
    debug_assert_eq!(m, sd.m);
    let mut out = Vec::with_capacity(loads.len());
    let mut scratch = Scratch::default();
    let kernel = kernel(widest);
    for block in loads.chunks(LANES) {
        let results = match kernel {
            // SAFETY: `kernel` chose these only where the CPU has their features.
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx512 => unsafe {
                block_avx512(&ctx, block, steps_per_period, &mut scratch)
            },
            #[cfg(target_arch = "x86_64")]
            InstructionSet::Avx2 => unsafe {
                block_avx2(&ctx, block, steps_per_period, &mut scratch)
            },
            // SAFETY: the baseline copies need no CPU feature.
            _ => unsafe { block_baseline(&ctx, block, steps_per_period, &mut scratch) },
        };
        out.extend(results);
    }
    out
}

/// `unsafe fn NAME`: a block through the kernel ([`run_block_with`]) compiled for one
/// instruction set (`FEATURE`; none: the baseline), in the copy for the design's numbers of
/// coordinates (complex pairs, real eigenvalues). There are three copies, `C4`, `C2R4` and
/// `ANY`: two with the common counts as constants, where the loops over the coordinates
/// unroll and need no bounds checks, and one for any other counts.
///
/// Each copy is a function of its own: inlined into one function per instruction set, the
/// three copies made three giant functions that took LLVM 268 s of CPU to compile; as nine
/// functions they take 83 s, with the same bits and the same speed. They stay in this
/// module, one codegen unit with the rest of the kernel: a module (codegen unit) per copy
/// or per instruction set compiled faster in parallel but ran 6 % or 2 % slower on
/// AVX-512 (docs/decisions.md).
macro_rules! kernel_copies {
    ($name:ident, [$c4:ident, $c2r4:ident, $any:ident] $(, $feature:literal)?) => {
        macro_rules! copy {
            ($copy:ident, $counts:expr) => {
                $(#[target_feature(enable = $feature)])?
                #[inline(never)]
                unsafe fn $copy(
                    ctx: &Ctx,
                    loads: &[PedestrianLoad],
                    mm: usize,
                    scratch: &mut Scratch,
                ) -> Vec<(Status, Responses, Option<String>)> {
                    // The counts, constant in the copies for common ones.
                    #[allow(clippy::redundant_closure_call)]
                    let (mc, m) = ($counts)(ctx.fs.mc, ctx.fs.m2);
                    run_block_with(ctx, loads, mm, scratch, mc, m)
                }
            };
        }
        // Every mode underdamped (elastic or rigid supports).
        copy!($c4, |_, _| (4, 4));
        // Two rigid-body modes, damped by the dashpots (ideal QZS: k_lin = 0).
        copy!($c2r4, |_, _| (2, 6));
        // Any other counts.
        copy!($any, |mc, m| (mc, m));

        /// A block in the copy for its design's coordinate counts.
        ///
        /// # Safety
        /// The CPU has the copies' target feature.
        unsafe fn $name(
            ctx: &Ctx,
            loads: &[PedestrianLoad],
            mm: usize,
            scratch: &mut Scratch,
        ) -> Vec<(Status, Responses, Option<String>)> {
            let (mc, m) = (ctx.fs.mc, ctx.fs.m2);
            // SAFETY: the caller checked the features all three copies are compiled for.
            unsafe {
                match (mc, m - mc) {
                    (4, 0) => $c4(ctx, loads, mm, scratch),
                    (2, 4) => $c2r4(ctx, loads, mm, scratch),
                    _ => $any(ctx, loads, mm, scratch),
                }
            }
        }
    };
}
#[cfg(target_arch = "x86_64")]
kernel_copies!(
    block_avx512,
    [avx512_complex4, avx512_complex2_real4, avx512_any],
    "avx512f"
);
#[cfg(target_arch = "x86_64")]
kernel_copies!(
    block_avx2,
    [avx2_complex4, avx2_complex2_real4, avx2_any],
    "avx2"
);
kernel_copies!(
    block_baseline,
    [baseline_complex4, baseline_complex2_real4, baseline_any]
);

/// Which kind of step the lanes take.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Full,
    Last,
    Tail,
}

/// Quadratic extrapolation coefficients c[j][n] from the previous step's nodes
/// (length `hp`) to this step's nodes (length `hc`), times relative to this step's start.
fn extrapolation(hp: f64, hc: f64) -> [[f64; 3]; 3] {
    let tau: [f64; 3] = std::array::from_fn(|n| (NODES[n] - 1.0) * hp);
    std::array::from_fn(|j| {
        let s = NODES[j] * hc;
        std::array::from_fn(|n| {
            let mut c = 1.0;
            for q in 0..3 {
                if q != n {
                    c *= (s - tau[q]) / (tau[n] - tau[q]);
                }
            }
            c
        })
    })
}

/// The transfer envelope e(t) per lane ([`crate::load::envelope`], the same bits): 1
/// outside the transfers, so the cosines are taken only in the steps of a transfer.
#[inline(always)]
fn envelope_v(tau: &V, t_cross: &V, t: &V) -> V {
    let mut r = V::splat(1.0);
    for k in 0..LANES {
        r[k] = crate::load::envelope(t[k], tau[k], t_cross[k]);
    }
    r
}

/// Evaluation of the unknowns and samples of a state (lane-parallel).
struct Eval<'a> {
    e0: EndLaw,
    e1: EndLaw,
    d: [f64; 5],
    rows_t: &'a [[f64; 18]],
    m: usize,
    /// Coordinates from `mc` on are real.
    mc: usize,
    mass: bool,
}

impl Eval<'_> {
    /// Unknowns (p, s0, sL) at a state, for a slot of a loaded step (None: no load).
    #[inline(always)]
    fn unknowns(
        &self,
        z: &[Vec<V>; 2],
        off: usize,
        ent: Option<(&[f64], &[f64], [f64; 4])>,
        kload: &V,
        mp: &V,
        on: bool,
    ) -> (V, V, V) {
        let rows = &self.rows_t[..self.m];
        let u = [
            re_dot_row(rows, 3, z, off, self.mc),
            re_dot_row(rows, 6, z, off, self.mc),
        ];
        let springs = [
            self.e0.spring_if_active(&u[0]),
            self.e1.spring_if_active(&u[1]),
        ];
        self.unknowns_from(z, off, &u, &springs, ent, kload, mp, on)
    }

    /// As [`Self::unknowns`], with the end travels `u` and their springs already evaluated.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn unknowns_from(
        &self,
        z: &[Vec<V>; 2],
        off: usize,
        u: &[V; 2],
        springs: &[V; 2],
        ent: Option<(&[f64], &[f64], [f64; 4])>,
        kload: &V,
        mp: &V,
        on: bool,
    ) -> (V, V, V) {
        let s0 = self.e0.remainder_from(&springs[0], &u[0]);
        let sl = self.e1.remainder_from(&springs[1], &u[1]);
        let mut p = ZERO;
        if let (Some((xr, xi, sc)), true, true) = (ent, self.mass, on) {
            let a = re_dot_s(xr, xi, z, off, self.mc);
            let num = a + *kload * sc[0] - s0 * sc[1] - sl * sc[2];
            let c = V::from_fn(|k| -mp[k] / (1.0 + mp[k] * sc[0]));
            p = c * num;
        }
        (p, s0, sl)
    }

    /// The nine output rows of a state in one pass (each summed in coordinate order, as
    /// [`re_dot_row`]).
    #[inline(always)]
    fn dots(&self, z: &[Vec<V>; 2], off: usize) -> [V; 9] {
        let mut acc = [ZERO; 9];
        let (zr, zi) = (&z[0][off..off + self.m], &z[1][off..off + self.m]);
        let rows = &self.rows_t[..self.m];
        for i in 0..self.mc {
            let (a, b, row) = (zr[i], zi[i], &rows[i]);
            for (q, acc) in acc.iter_mut().enumerate() {
                *acc += a * row[q] - b * row[9 + q];
            }
        }
        for i in self.mc..self.m {
            let (a, row) = (zr[i], &rows[i]);
            for (q, acc) in acc.iter_mut().enumerate() {
                *acc += a * row[q];
            }
        }
        acc
    }

    /// The sample of a state with forcings (p, s0, sL) and load `kload` at a slot's position.
    #[inline(always)]
    fn sample(
        &self,
        z: &[Vec<V>; 2],
        off: usize,
        t: V,
        sc: Option<[f64; 4]>,
        kload: &V,
        u: (&V, &V, &V),
    ) -> SampleV {
        let dots = self.dots(z, off);
        let springs = [
            self.e0.spring_if_active(&dots[3]),
            self.e1.spring_if_active(&dots[6]),
        ];
        self.sample_from(&dots, &springs, t, sc, kload, u)
    }

    /// The sample from a state's rows and its end springs ([`EndLaw::spring_if_active`]).
    #[inline(always)]
    fn sample_from(
        &self,
        dots: &[V; 9],
        springs: &[V; 2],
        t: V,
        sc: Option<[f64; 4]>,
        kload: &V,
        u: (&V, &V, &V),
    ) -> SampleV {
        let (p, s0, sl) = u;
        let d = &self.d;
        let [w0, w1, w2h, u0, du0, dd0h, ul, dul, ddlh] = *dots;
        let scv = sc.unwrap_or([0.0; 4]);
        let (s0, sl) = (*s0, *sl);
        let f = *kload + *p;
        let w2 = w2h + f * scv[3] - s0 * d[0] - sl * d[1];
        let dd0 = dd0h + f * scv[1] - s0 * d[2] - sl * d[3];
        let ddl = ddlh + f * scv[2] - s0 * d[3] - sl * d[4];
        let mut s = SampleV {
            t,
            w: [w0, w1, ZERO],
            flex: [ZERO; 3],
            u: [[u0, du0, dd0], [ul, dul, ddl]],
            force: [
                [
                    self.e0.force_from(&springs[0], &du0),
                    self.e0.rate(&u0, &du0, &dd0),
                ],
                [
                    self.e1.force_from(&springs[1], &dul),
                    self.e1.rate(&ul, &dul, &ddl),
                ],
            ],
        };
        s.w[2] = w2;
        s.flex[0] = w0 - (u0 + ul) * 0.5;
        s.flex[1] = w1 - (du0 + dul) * 0.5;
        s.flex[2] = w2 - (dd0 + ddl) * 0.5;
        s
    }
}

/// The state at fraction THETAS[th] of a step from z, written to out[off..off + m].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn advance(
    out: &mut [Vec<V>; 2],
    off: usize,
    z: &[Vec<V>; 2],
    kw: &KindW,
    th: usize,
    r: usize,
    sref: Option<&StepRef>,
    kn: &[V; 3],
    un: &Unk,
    use_p: bool,
    use_s: bool,
    psi_end: &[Vec<[f64; 2]>; 2],
    mc: usize,
    m: usize,
) {
    let rg = r * 12 * m;
    // Flat slices of a known length (3m: [node·m + i]), so that with the counts constant
    // the compiler can check the indices below at compile time. (Arrays of slices built by
    // `each` kept the lengths in memory: each access loaded its slice and
    // checked its index at run time.)
    let (e_r, e_i) = (&kw.e[0][th * m..][..m], &kw.e[1][th * m..][..m]);
    let (z_r, z_i) = (&z[0][..m], &z[1][..m]);
    let w_r = &kw.w[0][th * 3 * m..][..3 * m];
    let w_i = &kw.w[1][th * 3 * m..][..3 * m];
    // Without a load (no `sref`) g and ψ are not read; w stands in for g.
    let (g_r, g_i) = if sref.is_some() {
        (
            &kw.wg[0][rg + th * 3 * m..][..3 * m],
            &kw.wg[1][rg + th * 3 * m..][..3 * m],
        )
    } else {
        (w_r, w_i)
    };
    let psi = sref.map(|s| (&s.psi[0][..3 * m], &s.psi[1][..3 * m]));
    let (pe0, pe1) = (&psi_end[0][..m], &psi_end[1][..m]);
    let (o_r, o_i) = {
        let [a, b] = out;
        (&mut a[off..off + m], &mut b[off..off + m])
    };
    for i in 0..mc {
        let (er, ei) = (e_r[i], e_i[i]);
        let (zr, zi) = (z_r[i], z_i[i]);
        let mut ar = er * zr - ei * zi;
        let mut ai = er * zi + ei * zr;
        for kk in 0..3 {
            if let Some((ps_r, ps_i)) = psi {
                let kv = kn[kk];
                let mut tr = g_r[kk * m + i] * kv;
                let mut ti = g_i[kk * m + i] * kv;
                if use_p {
                    let p = un.p[kk];
                    tr += w_r[kk * m + i] * p;
                    ti += w_i[kk * m + i] * p;
                }
                let (pr, pi) = (ps_r[kk * m + i], ps_i[kk * m + i]);
                ar += tr * pr - ti * pi;
                ai += ti * pr + tr * pi;
            }
        }
        if use_s {
            // Σ_k w_k·(ψ(0)·s0_k + ψ(L)·sL_k) = ψ(0)·Σ_k w_k s0_k + ψ(L)·Σ_k w_k sL_k
            let (mut s0r, mut s0i, mut slr, mut sli) = (ZERO, ZERO, ZERO, ZERO);
            for kk in 0..3 {
                let (wr, wi) = (w_r[kk * m + i], w_i[kk * m + i]);
                let (s0, sl) = (un.s0[kk], un.sl[kk]);
                s0r += wr * s0;
                s0i += wi * s0;
                slr += wr * sl;
                sli += wi * sl;
            }
            let ([p0r, p0i], [plr, pli]) = (pe0[i], pe1[i]);
            ar -= s0r * p0r - s0i * p0i + slr * plr - sli * pli;
            ai -= s0i * p0r + s0r * p0i + sli * plr + slr * pli;
        }
        o_r[i] = ar;
        o_i[i] = ai;
    }
    // Real coordinates: every weight and state is real there.
    for i in mc..m {
        let mut ar = e_r[i] * z_r[i];
        for kk in 0..3 {
            if let Some((ps_r, _)) = psi {
                let mut tr = g_r[kk * m + i] * kn[kk];
                if use_p {
                    tr += w_r[kk * m + i] * un.p[kk];
                }
                ar += tr * ps_r[kk * m + i];
            }
        }
        if use_s {
            let (mut s0, mut sl) = (ZERO, ZERO);
            for kk in 0..3 {
                s0 += w_r[kk * m + i] * un.s0[kk];
                sl += w_r[kk * m + i] * un.sl[kk];
            }
            ar -= s0 * pe0[i][0] + sl * pe1[i][0];
        }
        o_r[i] = ar;
    }
}

/// Solves a·x = b (3×3, per lane) by Cramer's rule; a is close to the identity here.
#[inline(always)]
fn solve3(a: &[[V; 3]; 3], b: &[V; 3]) -> [V; 3] {
    let mut x = [ZERO; 3];
    for k in 0..LANES {
        let m = |r: usize, c: usize| a[r][c][k];
        // Cofactors of the first row... by columns: det(a with column c replaced by b).
        let c00 = m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1);
        let c01 = m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0);
        let c02 = m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0);
        let det = m(0, 0) * c00 - m(0, 1) * c01 + m(0, 2) * c02;
        let (b0, b1, b2) = (b[0][k], b[1][k], b[2][k]);
        let d0 = b0 * c00 - m(0, 1) * (b1 * m(2, 2) - m(1, 2) * b2)
            + m(0, 2) * (b1 * m(2, 1) - m(1, 1) * b2);
        let d1 = m(0, 0) * (b1 * m(2, 2) - m(1, 2) * b2) - b0 * c01
            + m(0, 2) * (m(1, 0) * b2 - b1 * m(2, 0));
        let d2 = m(0, 0) * (m(1, 1) * b2 - b1 * m(2, 1)) - m(0, 1) * (m(1, 0) * b2 - b1 * m(2, 0))
            + b0 * c02;
        let inv = 1.0 / det;
        x[0][k] = d0 * inv;
        x[1][k] = d1 * inv;
        x[2][k] = d2 * inv;
    }
    x
}

// The kernel's tests are integration tests (tests/lockstep.rs, tests/instruction_sets.rs):
// a unit test that reaches the kernel would compile its nine copies a second time into
// the crate's test binary (two minutes of a 2-core CI machine; docs/testing.md).
