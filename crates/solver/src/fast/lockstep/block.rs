//! One block of up to [`LANES`] runs through the lockstep scheme, in named steps: the
//! block's set-up ([`lane_loads`], [`Harmonics`], [`transfer_corrections`]), then per step
//! the times ([`Spans::times`]), the loads at the nodes ([`node_loads`]), the predictor
//! ([`predict`]), the ringing split ([`ring_part`], [`add_ring`]), the node states and the
//! corrector ([`correct`], with the moving mass's 3×3 solve in [`solve_reaction`]), the
//! step end, the samples for the tracker ([`track_step`]) and the lanes' limits
//! ([`Lanes`]).
//!
//! Every helper is `#[inline(always)]` and takes the coordinate counts `mc` and `m` as
//! plain arguments, never in a struct or a closure's capture: the kernel's copies
//! (`kernel_copies!` in the parent module) call [`run_block_with`] with constant counts in
//! the common cases, and only while they stay
//! constants through the inlining do the loops over the coordinates unroll without bounds
//! checks (a closure that borrowed them cost 13 % of the instructions per run at 16 steps
//! per period). Inlined, the helpers also get the instruction set of the target-feature
//! function that calls the block. The arithmetic is that of the single function this
//! was, in the same order: the same bits (`examples/response_bits`).

use super::*;

/// The step counts of one lane: full steps of `h`, the last (shorter) step of the
/// crossing, and the tail after it.
struct LaneLoad {
    h: f64,
    h_last: f64,
    n_tail: usize,
    h_tail: f64,
    t_cross: f64,
}

/// Lane `k`'s load: the block is padded with copies of its last load (their results are
/// dropped).
#[inline(always)]
fn lane(loads: &[PedestrianLoad], k: usize) -> &PedestrianLoad {
    &loads[k.min(loads.len() - 1)]
}

/// The step counts of every lane at `mm` steps per period.
#[inline(always)]
fn lane_loads(loads: &[PedestrianLoad], sd: &StepData, mm: usize) -> [LaneLoad; LANES] {
    std::array::from_fn(|k| {
        let load = lane(loads, k);
        let h = 1.0 / load.fp_hz / mm as f64;
        let t_cross = load.t_cross_s;
        let h_last = t_cross - sd.n_cross as f64 * h;
        let tail = load.t_end_s - t_cross;
        let n_tail = if tail > 0.0 {
            (tail / h).ceil().max(1.0) as usize
        } else {
            0
        };
        LaneLoad {
            h,
            h_last,
            n_tail,
            h_tail: if n_tail > 0 {
                tail / n_tail as f64
            } else {
                0.0
            },
            t_cross,
        }
    })
}

/// The step lengths and crossing times of the lanes.
struct Spans {
    h_full: V,
    h_last: V,
    h_tail: V,
    t_cross: V,
}

impl Spans {
    #[inline(always)]
    fn new(lanes: &[LaneLoad; LANES]) -> Spans {
        Spans {
            h_full: V::from_fn(|k| lanes[k].h),
            h_last: V::from_fn(|k| lanes[k].h_last),
            h_tail: V::from_fn(|k| lanes[k].h_tail),
            t_cross: V::from_fn(|k| lanes[k].t_cross),
        }
    }

    /// Step `step`'s length, start and end per lane; `tail_k` is its index within the
    /// tail (tail steps only).
    #[inline(always)]
    fn times(&self, kind: Kind, step: usize, tail_k: usize, sd: &StepData) -> (V, V, V) {
        let h_full = self.h_full;
        match kind {
            Kind::Full => {
                let (a, b) = (step as f64, (step + 1) as f64);
                let t_next = if step + 1 == sd.n_cross && !sd.has_last {
                    self.t_cross
                } else {
                    V::from_fn(|k| b * h_full[k])
                };
                (h_full, V::from_fn(|k| a * h_full[k]), t_next)
            }
            Kind::Last => {
                let a = sd.n_cross as f64;
                (self.h_last, V::from_fn(|k| a * h_full[k]), self.t_cross)
            }
            Kind::Tail => {
                let (a, b) = (tail_k as f64, (tail_k + 1) as f64);
                let (h_tail, t_cross) = (self.h_tail, self.t_cross);
                (
                    h_tail,
                    V::from_fn(|k| t_cross[k] + a * h_tail[k]),
                    V::from_fn(|k| t_cross[k] + b * h_tail[k]),
                )
            }
        }
    }
}

/// The walker's lane-parallel numbers: weight, mass and the transfer envelope's times.
struct Walker {
    wn: V,
    mp: V,
    tau: V,
    t_cross: V,
}

impl Walker {
    /// The transfer envelope e(t).
    #[inline(always)]
    fn env(&self, t: &V) -> V {
        envelope_v(&self.tau, &self.t_cross, t)
    }
}

/// The harmonic factor g of the loads at the step fractions, lane-parallel.
struct Harmonics {
    /// Harmonics of the load with the most (a lane's missing ones are zero).
    nh: usize,
    /// Phase factors per residue r of a full step's start and harmonic k, at [r·nh + k]
    /// (re, im).
    full_phases: Vec<[V; 2]>,
    /// The same at the start of the last step.
    last_phases: Vec<[V; 2]>,
    /// g at fraction THETAS[slot] of a full step of residue r, at [r·4 + slot].
    g_full: Vec<V>,
    /// g at fraction THETAS[slot] of the last step.
    g_last: [V; 4],
}

/// Phase factors per residue and harmonic, lane-parallel (zero for a lane's missing
/// harmonics), at [r·nh + k]; `t0(l, r)` is lane l's time of residue r.
#[inline(always)]
fn phases(
    loads: &[PedestrianLoad],
    nh: usize,
    residues: usize,
    t0: &dyn Fn(usize, usize) -> f64,
) -> Vec<[V; 2]> {
    let count = loads.len();
    let mut out = vec![[ZERO; 2]; residues * nh];
    for r in 0..residues {
        for k in 0..nh {
            let o = &mut out[r * nh + k];
            for l in 0..count {
                if k < lane(loads, l).harmonics {
                    let ph = harmonic_phase(lane(loads, l), k, t0(l, r));
                    o[0][l] = ph.re;
                    o[1][l] = ph.im;
                }
            }
            // Padding lanes copy the last real one.
            for l in count..LANES {
                o[0][l] = o[0][count - 1];
                o[1][l] = o[1][count - 1];
            }
        }
    }
    out
}

impl Harmonics {
    #[inline(always)]
    fn new(
        loads: &[PedestrianLoad],
        lanes: &[LaneLoad; LANES],
        sd: &StepData,
        mm: usize,
    ) -> Harmonics {
        let nh = loads.iter().map(|l| l.harmonics).max().unwrap_or(0);
        let full_phases = phases(loads, nh, mm, &|l, r| r as f64 * lanes[l].h);
        let last_phases = phases(loads, nh, 1, &|l, _| sd.n_cross as f64 * lanes[l].h);
        // g((r + θ)h) = 1 + Σ_k 2·Re(ph_k(r)·e^{iω_k θh}) from the phase factors of the
        // weights.
        let rot: Vec<[V; 2]> = (0..nh)
            .flat_map(|k| {
                THETAS.map(|th| {
                    let mut out = [ZERO; 2];
                    for l in 0..LANES {
                        let om = 2.0 * std::f64::consts::PI * (k + 1) as f64 * lane(loads, l).fp_hz;
                        let (s, c) = (om * th * lanes[l].h).sin_cos();
                        out[0][l] = c;
                        out[1][l] = s;
                    }
                    out
                })
            })
            .collect();
        let g_full: Vec<V> = (0..mm)
            .flat_map(|r| {
                let (rot, full_phases) = (&rot, &full_phases);
                (0..4).map(move |slot| {
                    let mut g = V::splat(1.0);
                    for k in 0..nh {
                        let [pr, pi] = &full_phases[r * nh + k];
                        let [cr, ci] = &rot[k * 4 + slot];
                        for l in 0..LANES {
                            g[l] += 2.0 * (pr[l] * cr[l] - pi[l] * ci[l]);
                        }
                    }
                    g
                })
            })
            .collect();
        let g_last: [V; 4] = std::array::from_fn(|s| {
            V::from_fn(|k| {
                let t = sd.n_cross as f64 * lanes[k].h;
                lane(loads, k).harmonic_factor(t + THETAS[s] * lanes[k].h_last)
            })
        });
        Harmonics {
            nh,
            full_phases,
            last_phases,
            g_full,
            g_last,
        }
    }

    /// g at fraction THETAS[slot] of a step of `kind` (residue `r`); zero in the tail.
    #[inline(always)]
    fn g(&self, kind: Kind, r: usize, slot: usize) -> V {
        match kind {
            Kind::Full => self.g_full[r * 4 + slot],
            Kind::Last => self.g_last[slot],
            Kind::Tail => ZERO,
        }
    }

    /// g's phases at the start of a loaded step of `kind` (residue `r`): those of its
    /// weights.
    #[inline(always)]
    fn step_phases(&self, kind: Kind, r: usize) -> &[[V; 2]] {
        let nh = self.nh;
        match kind {
            Kind::Full => &self.full_phases[r * nh..(r + 1) * nh],
            _ => &self.last_phases[..nh],
        }
    }
}

/// Per lane: the steps a short transfer touches, and what the scheme misses there (the
/// state increments at the fractions THETAS of the step).
type Corrections = Vec<Vec<(usize, [Vec<C>; 4])>>;

/// The transfer corrections of every lane ([`transfer_correction`]).
#[inline(always)]
fn transfer_corrections(
    ctx: &Ctx,
    loads: &[PedestrianLoad],
    lanes: &[LaneLoad; LANES],
    m: usize,
) -> Corrections {
    let (fs, sd) = (ctx.fs, ctx.sd);
    (0..LANES)
        .map(|k| {
            let load = lane(loads, k);
            let h_last = if sd.has_last { lanes[k].h_last } else { 0.0 };
            let steps = transfer_steps(load, lanes[k].h, sd.n_cross, h_last);
            steps
                .into_iter()
                .map(|(n, t0, hs)| {
                    // ψ and φ² at fraction CORRECTION_PSI_AT[q] of step n (its start: the
                    // previous end).
                    let at = |q: usize| -> (Vec<C>, f64) {
                        let ix = match q {
                            0 if n == 0 => {
                                return (sd.start.psi.clone(), sd.start.phi2);
                            }
                            0 => (n - 1) * 4 + 3,
                            _ => n * 4 + q - 1,
                        };
                        (
                            (0..m)
                                .map(|i| C::new(sd.psi[0][ix * m + i], sd.psi[1][ix * m + i]))
                                .collect(),
                            sd.sc[ix][0],
                        )
                    };
                    let pts: Vec<(Vec<C>, f64)> = (0..5).map(at).collect();
                    let j = transfer_correction(
                        &fs.mu,
                        load,
                        t0,
                        hs,
                        std::array::from_fn(|q| &pts[q].0[..]),
                        std::array::from_fn(|q| pts[q].1),
                        if ctx.mass { load.mass_kg } else { 0.0 },
                    );
                    (n, j)
                })
                .collect()
        })
        .collect()
}

/// Adds each lane's transfer correction of step `step` at fraction THETAS[th] to the
/// state at `off`.
#[inline(always)]
fn add_correction(
    corrections: &Corrections,
    step: usize,
    th: usize,
    out: &mut [Vec<V>; 2],
    off: usize,
    mc: usize,
    m: usize,
) {
    for (k, lane) in corrections.iter().enumerate() {
        if let Some((_, j)) = lane.iter().find(|(n, _)| *n == step) {
            for i in 0..m {
                out[0][off + i][k] += j[th][i].re;
                if i < mc {
                    out[1][off + i][k] += j[th][i].im;
                }
            }
        }
    }
}

/// The loads of a step at its nodes and its end.
struct NodeLoads {
    /// The load amplitudes K_j = W·e_j at the nodes (e: the transfer envelope).
    kn: [V; 3],
    /// The walker's mass on the deck m_p·e_j at the nodes.
    mpn: [V; 3],
    /// The loads K_j·g_j at the nodes.
    gk: [V; 3],
    /// m_p·e at the step end.
    mp_end: V,
    /// The load at the step end.
    k_end: V,
}

/// The loads of a step of `kind` (residue `r`) from `t` over `hs` to `t_next`; zero off
/// the bridge (`on` false).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn node_loads(
    walker: &Walker,
    harm: &Harmonics,
    kind: Kind,
    r: usize,
    on: bool,
    t: &V,
    hs: &V,
    t_next: &V,
) -> NodeLoads {
    // (Loops, not `each` with closures: the compiler left those out of line, without the
    // kernel's instruction set.)
    let (wn, mp) = (walker.wn, walker.mp);
    let mut en = [ZERO; 3];
    if on {
        for (j, e) in en.iter_mut().enumerate() {
            let mut tj = ZERO;
            for k in 0..LANES {
                tj[k] = t[k] + NODES[j] * hs[k];
            }
            *e = walker.env(&tj);
        }
    }
    let (mut kn, mut mpn, mut gk) = ([ZERO; 3], [ZERO; 3], [ZERO; 3]);
    for j in 0..3 {
        for k in 0..LANES {
            kn[j][k] = wn[k] * en[j][k];
            mpn[j][k] = mp[k] * en[j][k];
        }
    }
    for j in 0..3 {
        let gj = harm.g(kind, r, j);
        for k in 0..LANES {
            gk[j][k] = kn[j][k] * gj[k];
        }
    }
    let e_end = if on { walker.env(t_next) } else { ZERO };
    let mp_end = V::from_fn(|k| mp[k] * e_end[k]);
    let k_end: V = if on {
        let ge = harm.g(kind, r, 3);
        V::from_fn(|k| wn[k] * e_end[k] * ge[k])
    } else {
        ZERO
    };
    NodeLoads {
        kn,
        mpn,
        gk,
        mp_end,
        k_end,
    }
}

/// The predicted node unknowns: the support remainders (when nonlinear) and the reaction
/// less its ringing part (when `coupled`; the history holds the nodes' p − p_ring, which
/// is smooth), extrapolated from the previous step's nodes with `coef`.
#[inline(always)]
fn predict(hist: &Unk, coef: &[[V; 3]; 3], nonlinear: bool, coupled: bool) -> Unk {
    let mut un = Unk {
        p: [ZERO; 3],
        s0: [ZERO; 3],
        sl: [ZERO; 3],
    };
    if nonlinear {
        for j in 0..3 {
            for k in 0..LANES {
                let c = [coef[j][0][k], coef[j][1][k], coef[j][2][k]];
                un.s0[j][k] = c[0] * hist.s0[0][k] + c[1] * hist.s0[1][k] + c[2] * hist.s0[2][k];
                un.sl[j][k] = c[0] * hist.sl[0][k] + c[1] * hist.sl[1][k] + c[2] * hist.sl[2][k];
            }
        }
    }
    if coupled {
        for j in 0..3 {
            for k in 0..LANES {
                let c = [coef[j][0][k], coef[j][1][k], coef[j][2][k]];
                un.p[j][k] = c[0] * hist.p[0][k] + c[1] * hist.p[1][k] + c[2] * hist.p[2][k];
            }
        }
    }
    un
}

/// Extrapolation coefficients per lane from the previous step's nodes (of kind
/// `key.0`) to this step's (of length `hs`).
#[inline(always)]
fn extrapolation_v(lanes: &[LaneLoad; LANES], key: (Kind, Kind), hs: &V) -> [[V; 3]; 3] {
    let hprev = |k: usize| match key.0 {
        Kind::Full => lanes[k].h,
        Kind::Last => lanes[k].h_last,
        Kind::Tail => lanes[k].h_tail,
    };
    let cs: Vec<[[f64; 3]; 3]> = (0..LANES).map(|k| extrapolation(hprev(k), hs[k])).collect();
    std::array::from_fn(|j| std::array::from_fn(|n| V::from_fn(|k| cs[k][j][n])))
}

/// The ringing split of a block: 1/(±iω_k − μ_i) per lane, complex coordinate and
/// harmonic at [i·nh + k][sign][re, im] (empty when no step of the block rings), and the
/// step start's ψ (complex coordinates) and unknowns (the previous step end's).
struct Ringing {
    inv_res: Vec<[[V; 2]; 2]>,
    start_psi: Vec<C>,
    start_unk: (V, V, V),
    /// Lanes whose ringing part was above the floor in the last loaded step.
    live: [bool; LANES],
}

impl Ringing {
    #[inline(always)]
    fn new(
        ctx: &Ctx,
        loads: &[PedestrianLoad],
        any_ring: bool,
        nh: usize,
        start: (V, V, V),
    ) -> Ringing {
        let (fs, mc) = (ctx.fs, ctx.fs.mc);
        let inv_res = (0..if any_ring { mc * nh } else { 0 })
            .map(|ik| {
                let (i, k) = (ik / nh, ik % nh);
                std::array::from_fn(|sg| {
                    let mut o = [ZERO; 2];
                    for l in 0..LANES {
                        let om = 2.0 * std::f64::consts::PI * (k + 1) as f64 * lane(loads, l).fp_hz;
                        let om = if sg == 0 { om } else { -om };
                        let c = resolvent(om, fs.mu[i]);
                        o[0][l] = c.re;
                        o[1][l] = c.im;
                    }
                    o
                })
            })
            .collect();
        Ringing {
            inv_res,
            start_psi: ctx.sd.start.psi[..mc].to_vec(),
            start_unk: start,
            live: [false; LANES],
        }
    }
}

/// The ringing coordinates' amplitudes A_i (re, im, zero in the lanes where the
/// coordinate does not ring or A is negligible) and the ringing reaction's node values.
type Ring = (Vec<(usize, [V; 2])>, [V; 3]);

/// The ringing part of the reaction in a loaded step ([`ring_weight`]): per complex
/// coordinate, A = −m_p/(1 + m_p φ²)·ξ·(z − y), with y the particular solution from the
/// step start, where the coordinate rings, A is above the floor and the lane is tested.
/// None when nothing rings.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn ring_part(
    ctx: &Ctx,
    kw: &KindW,
    s: &StepRef,
    ringing: &Ringing,
    step_phases: &[[V; 2]],
    k_start: V,
    mp1: &V,
    wn: V,
    z: &[Vec<V>; 2],
    ring_test: &[bool; LANES],
    m: usize,
) -> Option<Ring> {
    let fs = ctx.fs;
    let nh = step_phases.len();
    let mcoef1 = V::from_fn(|l| mp1[l] / (1.0 + mp1[l] * s.sc[1][0]));
    let floor = wn * RING_FLOOR;
    // Allocated only once something rings (most tested steps find nothing).
    let mut a: Vec<(usize, [V; 2])> = Vec::new();
    for &i in &kw.ring_idx {
        let on = kw.ring_on[i];
        // The particular solution y (fields as `particular_solution`, lane-parallel).
        let ([p0r, p0i], [plr, pli]) = (ctx.psi_end[0][i], ctx.psi_end[1][i]);
        let (psr, psi_) = (ringing.start_psi[i].re, ringing.start_psi[i].im);
        let start_unk = &ringing.start_unk;
        let (kp, s0, sl) = (k_start + start_unk.0, start_unk.1, start_unk.2);
        let fr = kp * psr - s0 * p0r - sl * plr;
        let fi = kp * psi_ - s0 * p0i - sl * pli;
        let inv = fs.mu[i].inv();
        let (mut yr, mut yi) = (
            ZERO - (fr * inv.re - fi * inv.im),
            ZERO - (fr * inv.im + fi * inv.re),
        );
        let (mut hr, mut hi) = (ZERO, ZERO);
        for (k, [pr, pim]) in step_phases.iter().enumerate() {
            let [rp, rm] = &ringing.inv_res[i * nh + k];
            hr += *pr * rp[0] - *pim * rp[1] + *pr * rm[0] + *pim * rm[1];
            hi += *pr * rp[1] + *pim * rp[0] + *pr * rm[1] - *pim * rm[0];
        }
        let (kr, ki) = (k_start * psr, k_start * psi_);
        yr += kr * hr - ki * hi;
        yi += kr * hi + ki * hr;
        // A = −m_p/(1 + m_p φ²)·ξ·(z − y), where the coordinate rings and A is not negligible.
        let (zr, zi) = (z[0][i] - yr, z[1][i] - yi);
        let (xr, xi) = (s.xi[0][m + i], s.xi[1][m + i]);
        let ar = ZERO - mcoef1 * (zr * xr - zi * xi);
        let aim = ZERO - mcoef1 * (zr * xi + zi * xr);
        let keep = V::from_fn(|l| {
            let big = ar[l] * ar[l] + aim[l] * aim[l] > floor[l] * floor[l];
            if big && ring_test[l] {
                on[l]
            } else {
                0.0
            }
        });
        if keep.0.iter().any(|&x| x != 0.0) {
            a.push((i, [ar * keep, aim * keep]));
        }
    }
    if a.is_empty() {
        return None;
    }
    let at: [V; 3] = std::array::from_fn(|j| {
        let mut acc = ZERO;
        for &(i, [ar, ai]) in &a {
            let (er, ei) = (kw.e[0][j * m + i], kw.e[1][j * m + i]);
            acc += ar * er - ai * ei;
        }
        acc
    });
    Some((a, at))
}

/// Adds the exact integral of the ringing part at fraction THETAS[th] to out[off..].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn add_ring(
    kw: &KindW,
    s: &StepRef,
    th: usize,
    out: &mut [Vec<V>; 2],
    off: usize,
    a: &[(usize, [V; 2])],
    mc: usize,
    m: usize,
) {
    for k in 0..m {
        let (mut sr, mut si) = (ZERO, ZERO);
        for &(i, [ar, ai]) in a {
            let idx = ((th * m + k) * mc + i) * 2;
            let (upr, upi) = (kw.ring[0][idx], kw.ring[1][idx]);
            let (umr, umi) = (kw.ring[0][idx + 1], kw.ring[1][idx + 1]);
            // U⁺·A + U⁻·conj(A)
            sr += upr * ar - upi * ai + umr * ar + umi * ai;
            si += upr * ai + upi * ar - umr * ai + umi * ar;
        }
        let (pr, pi) = (s.psi[0][m + k] * 0.5, s.psi[1][m + k] * 0.5);
        out[0][off + k] += sr * pr - si * pi;
        if k < mc {
            out[1][off + k] += si * pr + sr * pi;
        }
    }
}

/// What the state of a step at a fraction of it is formed from, beside the start state
/// and the unknowns.
struct Stepping<'s> {
    kw: &'s KindW,
    /// The step's residue (full steps) and index.
    r: usize,
    step: usize,
    sref: Option<&'s StepRef<'s>>,
    /// The load amplitudes at the nodes.
    kn: &'s [V; 3],
    coupled: bool,
    nonlinear: bool,
    /// The transfer corrections, where this step may have one.
    corrections: Option<&'s Corrections>,
    /// The ringing coordinates' amplitudes, where the step rings.
    ring: Option<&'s [(usize, [V; 2])]>,
}

impl Stepping<'_> {
    /// The state at fraction THETAS[th] of the step from `z` with the unknowns `un`,
    /// written to out[off..off + m]: the scheme's [`advance`], then the transfer
    /// correction and the ringing part's exact integral where they apply.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn state_at(
        &self,
        ctx: &Ctx,
        out: &mut [Vec<V>; 2],
        off: usize,
        th: usize,
        z: &[Vec<V>; 2],
        un: &Unk,
        mc: usize,
        m: usize,
    ) {
        advance(
            out,
            off,
            z,
            self.kw,
            th,
            self.r,
            self.sref,
            self.kn,
            un,
            self.coupled,
            self.nonlinear,
            &ctx.psi_end,
            mc,
            m,
        );
        if let Some(c) = self.corrections {
            add_correction(c, self.step, th, out, off, mc, m);
        }
        if let (Some(a), Some(s)) = (self.ring, self.sref) {
            add_ring(self.kw, s, th, out, off, a, mc, m);
        }
    }
}

/// The corrector: the unknowns at the node states `zn` (which took the predicted `un`),
/// and with a moving mass (`coupled`) the reaction solved exactly ([`solve_reaction`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn correct(
    ev: &Eval,
    kw: &KindW,
    sref: Option<&StepRef>,
    zn: &mut [Vec<V>; 2],
    un: &Unk,
    loads: &NodeLoads,
    on: bool,
    coupled: bool,
    p_hat: &[V; 3],
    chi_buf: &mut [Vec<f64>; 2],
    mc: usize,
    m: usize,
) -> Unk {
    let mut cor = *un;
    for j in 0..3 {
        let ent = sref.map(move |s| {
            (
                &s.xi[0][j * m..(j + 1) * m],
                &s.xi[1][j * m..(j + 1) * m],
                s.sc[j],
            )
        });
        let (p, s0, sl) = ev.unknowns(zn, j * m, ent, &loads.gk[j], &loads.mpn[j], on);
        cor.p[j] = p;
        cor.s0[j] = s0;
        cor.sl[j] = sl;
    }
    if coupled {
        let s = sref.expect("loaded step");
        solve_reaction(s, kw, &loads.mpn, p_hat, &mut cor.p, zn, chi_buf, mc, m);
    }
    cor
}

/// The moving-mass reaction at the nodes, p_j = p0_j + Σ_k S_jk p_k, solved by Cramer's
/// rule per lane (`p` holds p0 and gets p), and the node states moved by p − p̂ (they
/// took the prediction p̂).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn solve_reaction(
    s: &StepRef,
    kw: &KindW,
    mpn: &[V; 3],
    p_hat: &[V; 3],
    p: &mut [V; 3],
    zn: &mut [Vec<V>; 2],
    chi_buf: &mut [Vec<f64>; 2],
    mc: usize,
    m: usize,
) {
    // m_p / (1 + m_p φ_j²) per node.
    let mut mcoef = [ZERO; 3];
    for j in 0..3 {
        let phi2 = s.sc[j][0];
        for k in 0..LANES {
            mcoef[j][k] = mpn[j][k] / (1.0 + mpn[j][k] * phi2);
        }
    }
    // Flat slices of known lengths (as in [`advance`]), so that the indices are checked at
    // compile time: w at [(j·3 + k)·m + i], ξ and ψ at [j·m + i]. (Arrays of per-node
    // slices kept their lengths in memory where the loop over the nodes was not unrolled:
    // each access loaded and checked one.)
    let (xr, xi) = (&s.xi[0][..3 * m], &s.xi[1][..3 * m]);
    let (pr, pi) = (&s.psi[0][..3 * m], &s.psi[1][..3 * m]);
    let (wr, wi) = (&kw.w[0][..9 * m], &kw.w[1][..9 * m]);
    // χ = ξ_j·ψ_k per coordinate: shared by the lanes, so formed once.
    let (chr, chi) = {
        let [a, b] = chi_buf;
        (&mut a[..9 * m], &mut b[..9 * m])
    };
    for j in 0..3 {
        for kk in 0..3 {
            let o = (j * 3 + kk) * m;
            for i in 0..mc {
                let (x_r, x_i) = (xr[j * m + i], xi[j * m + i]);
                let (p_r, p_i) = (pr[kk * m + i], pi[kk * m + i]);
                chr[o + i] = x_r * p_r - x_i * p_i;
                chi[o + i] = x_r * p_i + x_i * p_r;
            }
            for i in mc..m {
                chr[o + i] = xr[j * m + i] * pr[kk * m + i];
            }
        }
    }
    let mut a = [[ZERO; 3]; 3];
    for j in 0..3 {
        for kk in 0..3 {
            let o = (j * 3 + kk) * m;
            let mut acc = ZERO;
            for i in 0..mc {
                acc += wr[o + i] * chr[o + i] - wi[o + i] * chi[o + i];
            }
            for i in mc..m {
                acc += wr[o + i] * chr[o + i];
            }
            let delta = if j == kk { 1.0 } else { 0.0 };
            a[j][kk] = V::splat(delta) + mcoef[j] * acc;
        }
    }
    // The nodes took p̂ (less p_ring): p = p0 + (I − a)·(p − p̂), so a·p = p0 + (a − I)·p̂.
    for j in 0..3 {
        for kk in 0..3 {
            let d = if j == kk { 1.0 } else { 0.0 };
            p[j] += (a[j][kk] - V::splat(d)) * p_hat[kk];
        }
    }
    *p = solve3(&a, p);
    // Node states with the solved reaction (they took p̂).
    let dp = [p[0] - p_hat[0], p[1] - p_hat[1], p[2] - p_hat[2]];
    let (zn_r, zn_i) = {
        let [a, b] = zn;
        (&mut a[..3 * m], &mut b[..3 * m])
    };
    for j in 0..3 {
        let (zr_j, zi_j) = (&mut zn_r[j * m..][..m], &mut zn_i[j * m..][..m]);
        for i in mc..m {
            let mut ar = ZERO;
            for kk in 0..3 {
                let p = dp[kk];
                ar += wr[(j * 3 + kk) * m + i] * p * pr[kk * m + i];
            }
            zr_j[i] += ar;
        }
        for i in 0..mc {
            let (mut ar, mut ai) = (ZERO, ZERO);
            for kk in 0..3 {
                let p = dp[kk];
                let o = (j * 3 + kk) * m + i;
                let (tr, ti) = (wr[o] * p, wi[o] * p);
                let (p_r, p_i) = (pr[kk * m + i], pi[kk * m + i]);
                ar += tr * p_r - ti * p_i;
                ai += ti * p_r + tr * p_i;
            }
            zr_j[i] += ar;
            zi_j[i] += ai;
        }
    }
}

/// Which lanes still run, and how each ended.
struct Lanes {
    live: [bool; LANES],
    status: [Status; LANES],
    error: [Option<String>; LANES],
}

impl Lanes {
    #[inline(always)]
    fn new(count: usize) -> Lanes {
        Lanes {
            live: std::array::from_fn(|k| k < count),
            status: [Status::Ok; LANES],
            error: std::array::from_fn(|_| None),
        }
    }

    /// Stops the live lanes whose step end `s` is not finite or has run away (a deflection
    /// beyond `limit`).
    #[inline(always)]
    fn diverged(&mut self, s: &SampleV, t_next: &V, limit: f64) {
        for k in 0..LANES {
            if !self.live[k] {
                continue;
            }
            let finite =
                s.w.iter().all(|x| x[k].is_finite()) && s.force.iter().all(|x| x[0][k].is_finite());
            if !finite || s.w[0][k].abs() > limit {
                self.status[k] = Status::Diverged;
                self.error[k] = Some(format!(
                    "non-finite or runaway state at t = {:.6} s",
                    t_next[k]
                ));
                self.live[k] = false;
            }
        }
    }

    /// Stops the live lanes whose support travel at the step end `s` reached a stroke
    /// limit.
    #[inline(always)]
    fn strokes(&mut self, ends: &[EndLaw; 2], s: &SampleV, t_next: &V) {
        for k in 0..LANES {
            if !self.live[k] {
                continue;
            }
            for (e, end) in ends.iter().enumerate() {
                let u = s.u[e][0][k];
                if end.exceeded(u) {
                    let side = if e == 0 { "left" } else { "right" };
                    let lim = if u > 0.0 {
                        end.stroke_down
                    } else {
                        end.stroke_up
                    };
                    self.status[k] = Status::StrokeExceeded;
                    self.error[k] = Some(format!(
                        "{side} support travel {u:.6} m reached its stroke limit {lim:.6} m at t = {:.6} s",
                        t_next[k]
                    ));
                }
            }
            if self.status[k] != Status::Ok {
                self.live[k] = false;
            }
        }
    }
}

/// The samples of a step for the tracker: the three nodes (formed here from the node
/// states `zn` and unknowns `un`), then the end; the acceleration piece; and, while the
/// walker crosses, the Gauss rule's share of ∫w².
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn track_step(
    ev: &Eval,
    tr: &mut TrackV,
    nodes: &mut [SampleV; 3],
    start: &SampleV,
    end: &SampleV,
    zn: &[Vec<V>; 2],
    un: &Unk,
    gk: &[V; 3],
    sref: Option<&StepRef>,
    t: &V,
    hs: &V,
    t_next: &V,
    lanes: &[LaneLoad; LANES],
    live: &[bool; LANES],
    m: usize,
) {
    let crossing =
        std::array::from_fn::<bool, LANES, _>(|k| t_next[k] <= lanes[k].t_cross * (1.0 + 1e-12));
    let mut wsum = ZERO;
    for j in 0..3 {
        let tj: V = V::from_fn(|k| t[k] + NODES[j] * hs[k]);
        let sc = sref.map(|s| s.sc[j]);
        nodes[j] = ev.sample(zn, j * m, tj, sc, &gk[j], (&un.p[j], &un.s0[j], &un.sl[j]));
        let s = &nodes[j];
        for k in 0..LANES {
            wsum[k] += GAUSS_W[j] * s.w[0][k] * s.w[0][k];
        }
    }
    let st = [start, &nodes[0], &nodes[1], &nodes[2], end];
    for i in 0..4 {
        tr.push_in_step(&st, i, live);
    }
    tr.push_end(end, live);
    tr.push_acc(start, nodes, end, hs, live);
    for k in 0..LANES {
        if live[k] && crossing[k] {
            tr.run.int_w2[k] += wsum[k] * hs[k];
        }
    }
}

/// A block of lanes for `mc` complex and `m − mc` real coordinates.
#[inline(always)]
pub(super) fn run_block_with(
    ctx: &Ctx,
    loads: &[PedestrianLoad],
    mm: usize,
    scratch: &mut Scratch,
    mc: usize,
    m: usize,
) -> Vec<(Status, Responses, Option<String>)> {
    let (fs, sd) = (ctx.fs, ctx.sd);
    let count = loads.len();
    let ld = |k: usize| lane(loads, k);
    let lanes = lane_loads(loads, sd, mm);
    let spans = Spans::new(&lanes);
    let harm = Harmonics::new(loads, &lanes, sd, mm);
    let nh = harm.nh;
    // Step weights per kind (padding lanes copy the last real lane's load and steps).
    scratch.full.fill(
        fs,
        &spans.h_full,
        &ld,
        count,
        nh,
        mm,
        &harm.full_phases,
        ctx.mass,
    );
    let full = &scratch.full;
    // (`if`, not `bool::then`: a fill inside a closure ran without the kernel's
    // instruction set.)
    let last = if sd.has_last {
        scratch.last.fill(
            fs,
            &spans.h_last,
            &ld,
            count,
            nh,
            1,
            &harm.last_phases,
            ctx.mass,
        );
        Some(&scratch.last)
    } else {
        None
    };
    let max_tail = lanes.iter().map(|l| l.n_tail).max().unwrap_or(0);
    let tailw = if max_tail > 0 {
        let h = V::from_fn(|k| lanes[k].h_tail.max(f64::MIN_POSITIVE));
        scratch.tail.fill(fs, &h, &ld, count, 0, 0, &[], false);
        Some(&scratch.tail)
    } else {
        None
    };
    let corrections = transfer_corrections(ctx, loads, &lanes, m);
    let any_correction = corrections.iter().any(|x| !x.is_empty());
    let walker = Walker {
        wn: V::from_fn(|k| ld(k).weight_n),
        mp: V::from_fn(|k| ld(k).mass_kg),
        tau: V::from_fn(|k| ld(k).transfer_s),
        t_cross: spans.t_cross,
    };
    let [e0, e1] = ctx.ends;
    let (mass, nonlinear) = (ctx.mass, ctx.nonlinear);
    let limit = 10.0 * ctx.length_m;
    let ev = Eval {
        e0,
        e1,
        d: fs.dots,
        rows_t: &ctx.rows_t,
        m,
        mc,
        mass,
    };

    // State: z at [i], node states at [j·m + i].
    let mut z: [Vec<V>; 2] = [vec![ZERO; m], vec![ZERO; m]];
    let mut zn: [Vec<V>; 2] = [vec![ZERO; 3 * m], vec![ZERO; 3 * m]];
    let mut zend: [Vec<V>; 2] = [vec![ZERO; m], vec![ZERO; m]];
    // The moving mass's χ = ξ_j·ψ_k of a step, at [(j·3 + k)·m + i] (re, im).
    let mut chi_buf: [Vec<f64>; 2] = [vec![0.0; 9 * m], vec![0.0; 9 * m]];
    let mut ln = Lanes::new(count);

    // The first sample, at t = 0 with the load at x = 0.
    let st = &sd.start;
    let start_sc = [st.phi2, st.dot0, st.dotl, st.dotmid];
    let k0 = V::from_fn(|k| ld(k).force_n(0.0));
    let xi0 = [
        st.xi.iter().map(|c| c.re).collect::<Vec<_>>(),
        st.xi.iter().map(|c| c.im).collect(),
    ];
    let mp0 = V::from_fn(|k| ld(k).mass_on_deck_kg(0.0));
    let u_start = ev.unknowns(&z, 0, Some((&xi0[0], &xi0[1], start_sc)), &k0, &mp0, true);
    let s_start = ev.sample(
        &z,
        0,
        ZERO,
        Some(start_sc),
        &k0,
        (&u_start.0, &u_start.1, &u_start.2),
    );
    let mut tr = TrackV::new(&s_start, &ln.live, &spans.t_cross, ctx.force_laws, |k| {
        ld(k).peak_breaks()
    });
    // The samples of the step ends, the start's at [step % 2], and of the nodes: written in
    // place, step by step, each handed to the tracker with the one before it.
    let mut ends = [s_start, SampleV::default()];
    let mut nodes = [SampleV::default(); 3];
    let mut hist = Unk {
        p: [u_start.0; 3],
        s0: [u_start.1; 3],
        sl: [u_start.2; 3],
    };
    let any_ring = !full.ring_idx.is_empty() || last.is_some_and(|k| !k.ring_idx.is_empty());
    let mut ringing = Ringing::new(ctx, loads, any_ring, nh, (u_start.0, u_start.1, u_start.2));
    let mut coef_key: Option<(Kind, Kind)> = None;
    let mut coef: [[V; 3]; 3] = [[ZERO; 3]; 3];
    let mut prev_kind = Kind::Full;

    // The loaded steps, and whether the walker arrives and leaves all at once (τ = 0;
    // `Design::run_at` batches sudden and gradual transfers apart, so every lane agrees).
    let n_on = sd.n_cross + usize::from(sd.has_last);
    let sudden = (0..LANES).all(|k| walker.tau[k] <= 0.0);
    debug_assert!(
        (0..LANES).all(|k| (walker.tau[k] <= 0.0) == sudden),
        "a block mixes sudden and gradual transfers"
    );
    let total = n_on + max_tail;
    for step in 0..total {
        let (kind, r, kw) = if step < sd.n_cross {
            (Kind::Full, step % mm, full)
        } else if step == sd.n_cross && sd.has_last {
            (Kind::Last, 0, last.expect("last step weights"))
        } else {
            (Kind::Tail, 0, tailw.expect("tail weights"))
        };
        let on = kind != Kind::Tail;
        // Index of the step within the tail (tail steps only).
        let tail_k = if kind == Kind::Tail {
            step - sd.n_cross - usize::from(sd.has_last)
        } else {
            0
        };
        let (hs, t, t_next) = spans.times(kind, step, tail_k, sd);
        if kind == Kind::Tail {
            for k in 0..LANES {
                if tail_k >= lanes[k].n_tail {
                    ln.live[k] = false;
                }
            }
        }
        if !ln.live.iter().any(|&l| l) {
            break;
        }
        let key = (if step == 0 { Kind::Full } else { prev_kind }, kind);
        if coef_key != Some(key) {
            coef = extrapolation_v(&lanes, key, &hs);
            coef_key = Some(key);
        }
        prev_kind = kind;
        // (Not `on.then(..)`: that closure was not inlined, and it borrowed `step`.)
        let sref = if on {
            Some(StepRef::new(sd, step))
        } else {
            None
        };
        let nl = node_loads(&walker, &harm, kind, r, on, &t, &hs, &t_next);
        let coupled = mass && on;
        let mut un = predict(&hist, &coef, nonlinear, coupled);
        let ring_test: [bool; LANES] =
            std::array::from_fn(|l| ringing.live[l] || step % RING_TEST_EVERY == 0);
        let ring = if coupled && !kw.ring_on.is_empty() && ring_test.iter().any(|&x| x) {
            let s = sref.as_ref().expect("loaded step");
            let k_start = walker.env(&t) * walker.wn;
            let phases = harm.step_phases(kind, r);
            ring_part(
                ctx, kw, s, &ringing, phases, k_start, &nl.mpn[1], walker.wn, &z, &ring_test, m,
            )
        } else {
            None
        };
        if coupled {
            ringing.live = [false; LANES];
            for (_, [ar, ai]) in ring.iter().flat_map(|(a, _)| a) {
                for l in 0..LANES {
                    ringing.live[l] |= ar[l] != 0.0 || ai[l] != 0.0;
                }
            }
        }
        let ring_at = ring.as_ref().map(|r| r.1);
        // The predicted reaction p̂: the ringing part (exact) and the predicted rest.
        let mut p_hat = un.p;
        if let Some(at) = &ring_at {
            for j in 0..3 {
                p_hat[j] += at[j];
            }
        }
        // Node states from the predicted unknowns. The nodes take p̂ less its ringing part
        // (integrated exactly); p itself is solved for exactly below, and p − p̂ added.
        // (Taken without p̂, the node remainders would miss the reaction's share of the node
        // travel: an O(h²) error of the whole scheme, 1.6e-5 of the peak at 16 steps on QZS
        // β_s 0.7, θ0 5° without dashpots.)
        let stepping = Stepping {
            kw,
            r,
            step,
            sref: sref.as_ref(),
            kn: &nl.kn,
            coupled,
            nonlinear,
            corrections: (any_correction && on).then_some(&corrections),
            ring: ring.as_ref().map(|(a, _)| &a[..]),
        };
        for th in 0..3 {
            stepping.state_at(ctx, &mut zn, th * m, th, &z, &un, mc, m);
        }
        if nonlinear || coupled {
            un = correct(
                &ev,
                kw,
                sref.as_ref(),
                &mut zn,
                &un,
                &nl,
                on,
                coupled,
                &p_hat,
                &mut chi_buf,
                mc,
                m,
            );
        }
        // The step end (the nodes' p less the ringing part, which is added exactly).
        let un_rest = match &ring_at {
            Some(at) => {
                let mut u = un;
                for j in 0..3 {
                    u.p[j] -= at[j];
                }
                u
            }
            None => un,
        };
        stepping.state_at(ctx, &mut zend, 0, 3, &z, &un_rest, mc, m);
        std::mem::swap(&mut z, &mut zend);
        let ent_end = sref
            .as_ref()
            .map(move |s| (&s.xi[0][3 * m..4 * m], &s.xi[1][3 * m..4 * m], s.sc[3]));
        // The end state's rows and springs serve both its unknowns and its sample.
        let dots_end = ev.dots(&z, 0);
        let u_end = [dots_end[3], dots_end[6]];
        let springs_end = [
            e0.spring_if_active(&u_end[0]),
            e1.spring_if_active(&u_end[1]),
        ];
        let ue = ev.unknowns_from(
            &z,
            0,
            &u_end,
            &springs_end,
            ent_end,
            &nl.k_end,
            &nl.mp_end,
            on,
        );
        if let Some(s) = sref.as_ref() {
            for (i, c) in ringing.start_psi.iter_mut().enumerate() {
                *c = C::new(s.psi[0][3 * m + i], s.psi[1][3 * m + i]);
            }
            ringing.start_unk = (ue.0, ue.1, ue.2);
        }
        let (cur, nxt) = (step % 2, (step + 1) % 2);
        ends[nxt] = ev.sample_from(
            &dots_end,
            &springs_end,
            t_next,
            sref.as_ref().map(|s| s.sc[3]),
            &nl.k_end,
            (&ue.0, &ue.1, &ue.2),
        );
        ln.diverged(&ends[nxt], &t_next, limit);
        track_step(
            &ev,
            &mut tr,
            &mut nodes,
            &ends[cur],
            &ends[nxt],
            &zn,
            &un,
            &nl.gk,
            sref.as_ref(),
            &t,
            &hs,
            &t_next,
            &lanes,
            &ln.live,
            m,
        );
        // The lanes whose step end the tracker took (a lane that stops at its stroke limit
        // here still takes the departure's sample below, as the scalar integrator does).
        let pushed = ln.live;
        ln.strokes(&ctx.ends, &ends[nxt], &t_next);
        if on && step + 1 == n_on && sudden {
            // A sudden departure (τ = 0): the load leaves at T all at once, so w_tt and the
            // ends' ü jump there. The step just taken ends on the sample with the load;
            // the tail starts from the state's sample without it (docs/numerics.md).
            ends[nxt] = ev.sample_from(
                &dots_end,
                &springs_end,
                t_next,
                None,
                &ZERO,
                (&ZERO, &ue.1, &ue.2),
            );
            tr.replace_last_end(&ends[nxt], &pushed);
        }
        // The predictor's history: the node unknowns, p less its ringing part.
        hist = un_rest;
    }
    tr.finish();
    (0..count)
        .map(|k| {
            (
                ln.status[k],
                tr.responses(k, lanes[k].t_cross),
                ln.error[k].take(),
            )
        })
        .collect()
}
