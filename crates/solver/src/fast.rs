//! The fast integrator (docs/model.md §6a): the linear modal part, dashpots
//! included, is propagated exactly in the eigenbasis of the 2N×2N first-order
//! system; the pedestrian force is integrated exactly against a quadratic
//! interpolant of the mode shapes at three Gauss nodes per step, with its
//! harmonics integrated in closed form; the nonlinear support remainder and
//! the moving-mass reaction come from a predictor–corrector on their values
//! at the step ends. Steps are a fixed fraction of the pacing period, so the
//! harmonic phases repeat and the load positions coincide for every pacing
//! frequency (step-length speed), which lets the lockstep kernel
//! ([`lockstep`]) run several pacing frequencies of a design together.
//!
//! ## References
//! - M. Hochbruck, A. Ostermann, "Exponential integrators", Acta Numerica 19
//!   (2010) 209–286 (exponential quadrature, φ-functions).
//! - S. M. Cox, P. C. Matthews, "Exponential time differencing for stiff
//!   systems", J. Comput. Phys. 176 (2002) 430–455.

use crate::dynamics::System;
use crate::load::PedestrianLoad;
use crate::model::LoadModel;
use crate::results::{Responses, Status};
use crate::track::{Sample, Tracker};
use nalgebra::{Complex, DMatrix};

pub(crate) mod lockstep;

pub(crate) type C = Complex<f64>;

/// Gauss–Legendre nodes on [0, 1].
pub(crate) const NODES: [f64; 3] = [0.112_701_665_379_258_3, 0.5, 0.887_298_334_620_741_7];

/// Coefficients L[j][p] of the Lagrange basis ℓ_j(θ) = Σ_p L[j][p]·θ^p on `NODES`.
const LAGRANGE: [[f64; 3]; 3] = lagrange_coefficients();

/// [`LAGRANGE`], evaluated at compile time.
const fn lagrange_coefficients() -> [[f64; 3]; 3] {
    let mut l = [[0.0; 3]; 3];
    let mut j = 0;
    while j < 3 {
        // The two other nodes, in order.
        let (a, b) = match j {
            0 => (NODES[1], NODES[2]),
            1 => (NODES[0], NODES[2]),
            _ => (NODES[0], NODES[1]),
        };
        let den = (NODES[j] - a) * (NODES[j] - b);
        // (θ − a)(θ − b) = θ² − (a + b)θ + ab
        l[j] = [a * b / den, -(a + b) / den, 1.0 / den];
        j += 1;
    }
    l
}

/// Gauss–Legendre nodes and weights on [0, 1], 8 points (exact for degree 15).
#[allow(clippy::excessive_precision)]
pub(crate) const GL8: [(f64, f64); 8] = [
    (0.019_855_071_751_231_856, 0.050_614_268_145_188_13),
    (0.101_666_761_293_186_63, 0.111_190_517_226_687_24),
    (0.237_233_795_041_835_5, 0.156_853_322_938_943_65),
    (0.408_282_678_752_175_1, 0.181_341_891_689_180_99),
    (0.591_717_321_247_824_9, 0.181_341_891_689_180_99),
    (0.762_766_204_958_164_5, 0.156_853_322_938_943_65),
    (0.898_333_238_706_813_4, 0.111_190_517_226_687_24),
    (0.980_144_928_248_768_1, 0.050_614_268_145_188_13),
];

/// The fractions of a step at which [`transfer_correction`] takes ψ.
pub(crate) const CORRECTION_PSI_AT: [f64; 5] = [0.0, NODES[0], NODES[1], NODES[2], 1.0];

/// Transfers (docs/model.md §4) shorter than this many steps are not followed by the node
/// quadratic of a step; the steps they touch take [`transfer_correction`].
const TRANSFER_RESOLVED_STEPS: f64 = 4.0;

/// The loaded steps (index, start, length) whose node quadratic cannot follow the transfer
/// envelope: every step that a short transfer touches (one of fewer than
/// [`TRANSFER_RESOLVED_STEPS`] steps), and otherwise the steps that hold one of the
/// envelope's joins strictly inside (where its second derivative jumps: the end of the
/// rise, the start of the fall). `n_cross` full steps of length `h`, then a last step of
/// `h_last` (0: none); empty for a sudden transfer (0).
pub(crate) fn transfer_steps(
    load: &PedestrianLoad,
    h: f64,
    n_cross: usize,
    h_last: f64,
) -> Vec<(usize, f64, f64)> {
    let tau = load.transfer_s;
    if tau <= 0.0 {
        return Vec::new();
    }
    let t_cross = load.t_cross_s;
    let steps = n_cross + usize::from(h_last > 0.0);
    let step = |n: usize| -> (usize, f64, f64) {
        if n < n_cross {
            (n, n as f64 * h, h)
        } else {
            (n, n_cross as f64 * h, h_last)
        }
    };
    let index_of = |t: f64| ((t / h).floor().max(0.0) as usize).min(steps.saturating_sub(1));
    if tau < TRANSFER_RESOLVED_STEPS * h {
        let rise_end = ((tau / h).ceil() as usize).min(steps);
        let fall_start = index_of(t_cross - tau);
        return (0..rise_end)
            .chain(fall_start.max(rise_end)..steps)
            .map(step)
            .collect();
    }
    let breaks = load.envelope_breaks();
    let mut out: Vec<(usize, f64, f64)> = breaks
        .iter()
        .map(|&b| step(index_of(b)))
        .filter(|&(_, t0, hs)| {
            let inside = |b: &f64| b - t0 > 1e-9 * hs && t0 + hs - b > 1e-9 * hs;
            breaks.iter().any(inside)
        })
        .collect();
    out.dedup_by_key(|s| s.0);
    out
}

/// What the step scheme misses of the load in a step that a short transfer touches.
///
/// The scheme integrates g(τ)·Σ_k ℓ_k(τ/h)·ψ_k·K_k (the product ψ·K interpolated at the
/// nodes, the harmonic factor g exactly), with K = W·e the load under the transfer
/// envelope e (docs/model.md §4). Where e rises or falls within a few steps no quadratic
/// follows it, so the state at each fraction θ of `THETAS` gets
/// J_i(θ) = ∫₀^{θh} e^{μ_i(θh−τ)} g(τ)·[ψ_i(τ)·K(τ) − Σ_k ℓ_k ψ_ik K_k] dτ added:
/// Gauss–Legendre on the pieces between the fractions and the envelope's joins, with
/// ψ(τ) the quartic through `psi` (ψ at the fractions [`CORRECTION_PSI_AT`]).
///
/// With a moving mass the reaction's direct part −m_p·e·φ²·(K + p) follows e too; the
/// sum is then K/(1 + m_p·e·φ²), which takes K's place (φ² = `phi2` at the same
/// fractions; `mass_kg` 0 for the force model).
pub(crate) fn transfer_correction(
    mu: &[C],
    load: &PedestrianLoad,
    t0: f64,
    hs: f64,
    psi: [&[C]; 5],
    phi2: [f64; 5],
    mass_kg: f64,
) -> [Vec<C>; 4] {
    let m2 = mu.len();
    let lc = LAGRANGE;
    let k_eff = |t: f64, phi2: f64| {
        let e = load.envelope(t);
        load.weight_n * e / (1.0 + mass_kg * e * phi2)
    };
    let kn: [f64; 3] = std::array::from_fn(|k| k_eff(t0 + NODES[k] * hs, phi2[k + 1]));
    // The integrand's coordinate values at τ.
    let integrand = |tau: f64, out: &mut [C]| {
        let th = tau / hs;
        let l5: [f64; 5] = std::array::from_fn(|q| {
            let mut c = 1.0;
            for (r, &x) in CORRECTION_PSI_AT.iter().enumerate() {
                if r != q {
                    c *= (th - x) / (CORRECTION_PSI_AT[q] - x);
                }
            }
            c
        });
        let l3: [f64; 3] = std::array::from_fn(|k| lc[k][0] + th * (lc[k][1] + th * lc[k][2]));
        let phi2_tau: f64 = (0..5).map(|q| phi2[q] * l5[q]).sum();
        let k_true = k_eff(t0 + tau, phi2_tau);
        let g = load.harmonic_factor(t0 + tau);
        for (i, o) in out.iter_mut().enumerate() {
            let mut psi_tau = C::new(0.0, 0.0);
            for q in 0..5 {
                psi_tau += psi[q][i] * l5[q];
            }
            let mut interp = C::new(0.0, 0.0);
            for k in 0..3 {
                interp += psi[k + 1][i] * (l3[k] * kn[k]);
            }
            *o = (psi_tau * k_true - interp) * g;
        }
    };
    // Pieces between the fractions and the envelope's joins inside the step.
    let mut cuts: Vec<f64> = THETAS.iter().map(|&th| th * hs).collect();
    cuts.push(0.0);
    cuts.extend(
        load.envelope_breaks()
            .into_iter()
            .map(|b| b - t0)
            .filter(|&b| b > 0.0 && b < hs),
    );
    cuts.sort_by(f64::total_cmp);
    let mut out: [Vec<C>; 4] = std::array::from_fn(|_| vec![C::new(0.0, 0.0); m2]);
    let mut f = vec![C::new(0.0, 0.0); m2];
    for piece in cuts.windows(2) {
        let (a, b) = (piece[0], piece[1]);
        if b - a <= 0.0 {
            continue;
        }
        // ∫_a^b e^{μ(b−τ)} F(τ) dτ, then carried to each θh ≥ b by e^{μ(θh−b)}.
        let mut part = vec![C::new(0.0, 0.0); m2];
        for &(x, w) in &GL8 {
            let tau = a + x * (b - a);
            integrand(tau, &mut f);
            for i in 0..m2 {
                part[i] += (mu[i] * (b - tau)).exp() * f[i] * (w * (b - a));
            }
        }
        for (th, o) in THETAS.iter().zip(out.iter_mut()) {
            let end = th * hs;
            if end >= b * (1.0 - 1e-15) {
                for i in 0..m2 {
                    o[i] += (mu[i] * (end - b).max(0.0)).exp() * part[i];
                }
            }
        }
    }
    out
}

/// 1/k! for k = 0..=22.
const INV_FACT: [f64; 23] = {
    let mut t = [1.0; 23];
    let mut k = 1;
    while k < 23 {
        t[k] = t[k - 1] / k as f64;
        k += 1;
    }
    t
};

/// φ_1, φ_2, φ_3 of a complex argument: φ_k(z) = Σ_n zⁿ/(n + k)!.
#[cfg(test)]
fn phi123(z: C) -> [C; 3] {
    phi123_with_exp(z, || z.exp())
}

/// As [`phi123`], with e^z supplied (only evaluated when |z| ≥ 0.5).
#[inline]
fn phi123_with_exp(z: C, exp_z: impl FnOnce() -> C) -> [C; 3] {
    if z.norm_sqr() < 0.25 {
        // φ3 by its series (16 terms: the remainder is below 0.5¹⁶/19! ≈ 1e-22), then the
        // recurrences φ2 = z·φ3 + 1/2, φ1 = z·φ2 + 1, which are stable for small z.
        let mut p3 = C::new(0.0, 0.0);
        for n in (0..16).rev() {
            p3 = p3 * z + INV_FACT[n + 3];
        }
        let p2 = p3 * z + 0.5;
        let p1 = p2 * z + 1.0;
        [p1, p2, p3]
    } else {
        let inv = z.inv();
        let p1 = (exp_z() - 1.0) * inv;
        let p2 = (p1 - 1.0) * inv;
        let p3 = (p2 - 0.5) * inv;
        [p1, p2, p3]
    }
}

/// The eigen-decomposed modal system of one design.
#[derive(Debug, Clone)]
pub(crate) struct FastSystem {
    n: usize,
    m2: usize,
    /// Coordinates [0, mc) belong to complex pairs, [mc, m2) to real eigenvalues.
    mc: usize,
    mu: Vec<C>,
    /// P = V⁻¹·B, 2N×N row-major.
    p: Vec<C>,
    /// (V_bot·Λ), N×2N row-major: row r gives q̈_r's homogeneous part.
    vbl: Vec<C>,
    /// Output rows (2N each): w, ẇ, ẅ_hom at mid-span; u, u̇, ü_hom at both ends.
    rows: [Vec<C>; 9],
    psi_end: [Vec<C>; 2],
    /// φ_mid·φ0, φ_mid·φL, φ0·φ0, φ0·φL, φL·φL.
    dots: [f64; 5],
    /// Eigenvectors V, 2N×2N row-major.
    v: Vec<C>,
}

/// Mode-shape quantities at one load position.
#[derive(Debug, Clone)]
struct PosEntry {
    psi: Vec<C>,
    xi: Vec<C>,
    phi2: f64,
    dot0: f64,
    dotl: f64,
    dotmid: f64,
    /// Convective terms: rows φ'ᵀV_bot and φ''ᵀV_top (empty unless needed).
    xi1: Vec<C>,
    xi2: Vec<C>,
}

impl FastSystem {
    /// Eigen-decomposes A = [[0, I], [−Ω², −D]]; `None` when the eigenvectors are
    /// ill-conditioned (a defective or nearly defective system: use the reference integrator).
    pub fn new(sys: &System) -> Option<FastSystem> {
        let n = sys.n;
        let m2 = 2 * n;
        let a = sys.state_matrix(m2);
        let scale = a.norm().max(1.0);
        let eig = a.clone().complex_eigenvalues();
        let mut mu: Vec<C> = eig.iter().cloned().collect();
        mu.sort_by(|x, y| (x.norm(), x.im).partial_cmp(&(y.norm(), y.im)).unwrap());
        for v in mu.iter_mut() {
            if v.norm() < 1e-12 * scale {
                *v = C::new(0.0, 0.0);
            }
        }
        let mut vmat = DMatrix::<C>::zeros(m2, m2);
        for (i, &m) in mu.iter().enumerate() {
            let shift = m + C::new(1.0, 0.7) * (1e-9 * (1.0 + m.norm()));
            let mut q = DMatrix::<C>::zeros(n, n);
            for r in 0..n {
                for s in 0..n {
                    q[(r, s)] = shift * C::new(sys.damp[r * n + s], 0.0);
                }
                q[(r, r)] += shift * shift + C::new(sys.omega2[r], 0.0);
            }
            let lu = q.lu();
            let mut x = nalgebra::DVector::<C>::from_fn(n, |r, _| {
                C::new(
                    1.0 + 0.13 * r as f64 + 0.71 * i as f64,
                    0.3 * ((r * 7 + i * 3) % 5) as f64,
                )
            });
            for _ in 0..3 {
                x = lu.solve(&x)?;
                let nr = x.norm();
                if !nr.is_finite() || nr == 0.0 {
                    return None;
                }
                x /= C::new(nr, 0.0);
            }
            let mut y = nalgebra::DVector::<C>::zeros(m2);
            for r in 0..n {
                y[r] = x[r];
                y[n + r] = m * x[r];
            }
            let same: Vec<usize> = (0..i)
                .filter(|&k| (mu[k] - m).norm() <= 1e-7 * (1.0 + m.norm()))
                .collect();
            // Orthogonalize against eigenvectors of (numerically) the same eigenvalue.
            let orthogonalize = |mut y: nalgebra::DVector<C>| {
                for &k in &same {
                    let vk = vmat.column(k).clone_owned();
                    let proj = vk.dotc(&y);
                    y -= vk * proj;
                }
                y
            };
            if m.im.abs() <= 1e-9 * scale {
                // A real eigenvalue has real eigenvectors: use the real or the imaginary
                // part of the one found (whichever is more independent of the previous
                // ones), so that its coordinate and every weight of it are real.
                let part = |f: fn(&C) -> f64| orthogonalize(y.map(|c| C::new(f(&c), 0.0)));
                let (re, im) = (part(|c| c.re), part(|c| c.im));
                y = if re.norm() >= im.norm() { re } else { im };
                for c in y.iter_mut() {
                    c.im = 0.0;
                }
            } else {
                y = orthogonalize(y);
            }
            let ny = y.norm();
            if !(ny > 0.0) {
                return None;
            }
            y /= C::new(ny, 0.0);
            // Residual check.
            let ac = a.map(|v| C::new(v, 0.0));
            let res = (&ac * &y - &y * m).norm();
            if res > 1e-7 * scale {
                return None;
            }
            vmat.set_column(i, &y);
        }
        // Complex eigenvalues come in conjugate pairs: make each partner's eigenvector the
        // conjugate of its representative, then keep one coordinate per pair (its outputs
        // count twice through Re). Real eigenvalues keep their own coordinate.
        let tol = 1e-9 * scale;
        let mut paired = vec![false; m2];
        let mut kappa = vec![1.0; m2];
        let mut rep = vec![true; m2];
        for i in 0..m2 {
            if mu[i].im > tol && !paired[i] {
                let target = mu[i].conj();
                let k = (0..m2)
                    .filter(|&k| k != i && !paired[k] && mu[k].im < -tol)
                    .min_by(|&a, &b| {
                        (mu[a] - target)
                            .norm()
                            .partial_cmp(&(mu[b] - target).norm())
                            .unwrap()
                    })?;
                if (mu[k] - target).norm() > 1e-6 * (1.0 + target.norm()) {
                    return None;
                }
                mu[k] = target;
                let col = vmat.column(i).map(|c| c.conj());
                vmat.set_column(k, &col);
                paired[i] = true;
                paired[k] = true;
                kappa[i] = 2.0;
                rep[k] = false;
            } else if mu[i].im.abs() <= tol {
                mu[i].im = 0.0;
            }
        }
        if (0..m2).any(|i| mu[i].im.abs() > tol && !paired[i]) {
            return None;
        }
        let u = vmat.clone().try_inverse()?;
        let cond = vmat.norm() * u.norm();
        if !(cond < 1e8) {
            return None;
        }
        // Coordinates of complex pairs first, then those of real eigenvalues (whose
        // weights and states are real: the lockstep kernel does real arithmetic on them).
        let mut reps: Vec<usize> = (0..m2).filter(|&i| rep[i] && mu[i].im != 0.0).collect();
        let mc = reps.len();
        reps.extend((0..m2).filter(|&i| rep[i] && mu[i].im == 0.0));
        let nr = reps.len();
        let full_mu = mu;
        let mu: Vec<C> = reps.iter().map(|&i| full_mu[i]).collect();
        let mut p = vec![C::new(0.0, 0.0); nr * n];
        for (a, &i) in reps.iter().enumerate() {
            for r in 0..n {
                p[a * n + r] = u[(i, n + r)];
            }
        }
        let mut vbl = vec![C::new(0.0, 0.0); n * nr];
        for r in 0..n {
            for (a, &i) in reps.iter().enumerate() {
                vbl[r * nr + a] = vmat[(n + r, i)] * full_mu[i] * kappa[i];
            }
        }
        let row = |phi: &[f64], block: usize, times_mu: bool| -> Vec<C> {
            reps.iter()
                .map(|&i| {
                    let mut acc = C::new(0.0, 0.0);
                    for r in 0..n {
                        acc += vmat[(block * n + r, i)] * phi[r];
                    }
                    let acc = acc * kappa[i];
                    if times_mu {
                        acc * full_mu[i]
                    } else {
                        acc
                    }
                })
                .collect()
        };
        let (pm, p0, pl) = (&sys.phi_mid, &sys.ends[0].phi, &sys.ends[1].phi);
        let rows = [
            row(pm, 0, false),
            row(pm, 1, false),
            row(pm, 1, true),
            row(p0, 0, false),
            row(p0, 1, false),
            row(p0, 1, true),
            row(pl, 0, false),
            row(pl, 1, false),
            row(pl, 1, true),
        ];
        let proj = |phi: &[f64]| -> Vec<C> {
            (0..nr)
                .map(|i| (0..n).map(|r| p[i * n + r] * phi[r]).sum())
                .collect()
        };
        let psi_end = [proj(p0), proj(pl)];
        let dot = System::dot;
        let dots = [
            dot(pm, p0),
            dot(pm, pl),
            dot(p0, p0),
            dot(p0, pl),
            dot(pl, pl),
        ];
        let v = (0..m2 * nr)
            .map(|k| vmat[(k / nr, reps[k % nr])] * kappa[reps[k % nr]])
            .collect();
        Some(FastSystem {
            n,
            m2: nr,
            mc,
            mu,
            p,
            vbl,
            rows,
            psi_end,
            dots,
            v,
        })
    }

    /// ψ and ξ at x into `psi` and `xi` (m2 each); returns [φ·φ, φ·φ(0), φ·φ(L), φ·φ(L/2)].
    fn entry_into(
        &self,
        sys: &System,
        x: f64,
        phi: &mut [f64],
        psi: &mut [C],
        xi: &mut [C],
    ) -> [f64; 4] {
        let n = self.n;
        let m2 = self.m2;
        let phi = &mut phi[..n];
        sys.basis.shapes_at(x, phi);
        for i in 0..m2 {
            let (mut a, mut b) = (C::new(0.0, 0.0), C::new(0.0, 0.0));
            for r in 0..n {
                a += self.p[i * n + r] * phi[r];
                b += self.vbl[r * m2 + i] * phi[r];
            }
            psi[i] = a;
            xi[i] = b;
        }
        let dot = System::dot;
        [
            dot(phi, phi),
            dot(phi, &sys.ends[0].phi),
            dot(phi, &sys.ends[1].phi),
            dot(phi, &sys.phi_mid),
        ]
    }

    fn entry(&self, sys: &System, x: f64, convective: bool, buf: &mut [f64]) -> PosEntry {
        let n = self.n;
        let m2 = self.m2;
        let phi = &mut buf[..n];
        sys.basis.shapes_at(x, phi);
        let phi = phi.to_vec();
        let psi = (0..m2)
            .map(|i| (0..n).map(|r| self.p[i * n + r] * phi[r]).sum())
            .collect();
        let xi = (0..m2)
            .map(|i| (0..n).map(|r| self.vbl[r * m2 + i] * phi[r]).sum())
            .collect();
        let dot = System::dot;
        let (mut xi1, mut xi2) = (Vec::new(), Vec::new());
        if convective {
            let mut d1 = vec![0.0; n];
            let mut d2 = vec![0.0; n];
            sys.basis.derivatives_at(x, 1, &mut d1);
            sys.basis.derivatives_at(x, 2, &mut d2);
            // rows of q̇ and q in eigen coordinates: V_bot and V_top (recovered from vbl/μ is unstable at μ = 0, so use rows of V directly)
            xi1 = (0..m2)
                .map(|i| (0..n).map(|r| self.v_bot(r, i) * d1[r]).sum())
                .collect();
            xi2 = (0..m2)
                .map(|i| (0..n).map(|r| self.v_top(r, i) * d2[r]).sum())
                .collect();
        }
        PosEntry {
            psi,
            xi,
            phi2: dot(&phi, &phi),
            dot0: dot(&phi, &sys.ends[0].phi),
            dotl: dot(&phi, &sys.ends[1].phi),
            dotmid: dot(&phi, &sys.phi_mid),
            xi1,
            xi2,
        }
    }

    fn v_top(&self, r: usize, i: usize) -> C {
        self.v[r * self.m2 + i]
    }
    fn v_bot(&self, r: usize, i: usize) -> C {
        self.v[(self.n + r) * self.m2 + i]
    }
}

/// Exact weights of one step of length h evaluated at a fraction θ of it.
#[derive(Debug, Clone)]
struct SubWeights {
    /// e^{μ θh}.
    e: Vec<C>,
    /// w[j][i] = ∫₀^{θh} e^{μ_i(θh−τ)} ℓ_j(τ/h) dτ.
    w: [Vec<C>; 3],
    /// wg[r][j][i]: as w with the harmonic factor g(t_r + τ), one set per residue r.
    wg: Vec<[Vec<C>; 3]>,
}

/// ½·η_k·e^{i(ω_k·t0 + φ_k)}: the phase factor of harmonic k + 1 for a step starting at t0.
fn harmonic_phase(load: &PedestrianLoad, k: usize, t0: f64) -> C {
    let om = 2.0 * std::f64::consts::PI * (k + 1) as f64 * load.fp_hz;
    C::new(0.0, om * t0 + load.phase_rad[k]).exp() * (0.5 * load.eta[k])
}

/// e^z with the bits of `Complex::exp`, without its sine and cosine when z is real.
#[inline]
fn exp_c(z: C) -> C {
    if z.im == 0.0 && z.re.is_finite() {
        // e^a·(cos 0, sin ±0) = (e^a, ±0).
        C::new(z.re.exp(), z.im)
    } else {
        z.exp()
    }
}

/// Most harmonics a load carries (docs/model.md §4).
pub(crate) const MAX_HARMONICS: usize = 4;

/// The weights of one coordinate at one fraction of a step (see [`SubWeights`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CoordWeights {
    /// e^{μθh}.
    pub e: C,
    /// The plain weights of the three nodes.
    pub w: [C; 3],
    /// hp and hm of harmonic k + 1 (the first `nh` are set).
    pub harm: [([C; 3], [C; 3]); MAX_HARMONICS],
}

/// Computes the weights of a step of length `hs` at fraction `th` coordinate by coordinate,
/// with `nh` harmonics, and hands them to `f(i, weights)`: the one place they are formed, for
/// the per-run scheme ([`step_weights`]) and the lockstep kernel alike.
#[inline]
pub(crate) fn coord_weights_each(
    mu: &[C],
    hs: f64,
    fp_hz: f64,
    nh: usize,
    th: f64,
    mut f: impl FnMut(usize, &CoordWeights),
) {
    let lc = LAGRANGE;
    let fact = [1.0, 1.0, 2.0];
    let two_pi = 2.0 * std::f64::consts::PI;
    // Σ_p L[j][p]·p!·θ^{p+1}·φ_{p+1}(z θ), with e^{zθ} supplied.
    let poly = |z: C, exp_z: C, pre: C| -> [C; 3] {
        let ph = phi123_with_exp(z * th, || exp_z);
        let mut out = [C::new(0.0, 0.0); 3];
        for (j, o) in out.iter_mut().enumerate() {
            let mut acc = C::new(0.0, 0.0);
            let mut tp = th;
            for p in 0..3 {
                acc += ph[p] * (lc[j][p] * fact[p] * tp);
                tp *= th;
            }
            *o = acc * pre;
        }
        out
    };
    // (iω_k, e^{iω_k θh}) per harmonic.
    let zero = C::new(0.0, 0.0);
    let mut ips = [(zero, zero); MAX_HARMONICS];
    for (k, ip) in ips.iter_mut().enumerate().take(nh) {
        let i_om = C::new(0.0, two_pi * (k + 1) as f64 * fp_hz);
        *ip = (i_om, (i_om * (hs * th)).exp());
    }
    let mut cw = CoordWeights {
        e: zero,
        w: [zero; 3],
        harm: [([zero; 3], [zero; 3]); MAX_HARMONICS],
    };
    for (i, &m) in mu.iter().enumerate() {
        let e = exp_c(m * (hs * th));
        cw.e = e;
        cw.w = poly(m * hs, e, C::new(hs, 0.0));
        for (k, &(ip, rot)) in ips.iter().enumerate().take(nh) {
            // e^{(μ ∓ iω)θh} = e^{μθh}·e^{∓iωθh}
            let hp = poly((m - ip) * hs, e * rot.conj(), rot * hs);
            // For a real μ, every operation of hm's is the conjugate of hp's (the rounding
            // is symmetric in the sign), so hm = conj(hp) to the bit.
            let hm = if m.im == 0.0 {
                hp.map(|c| c.conj())
            } else {
                poly((m + ip) * hs, e * rot, rot.conj() * hs)
            };
            cw.harm[k] = (hp, hm);
        }
        f(i, &cw);
    }
}

/// A complex coordinate whose step spans more than this many periods of its free
/// oscillation has the ringing part of the walker's reaction split off (see
/// [`ring_weight`]): three nodes per step cannot follow it, and their quadrature aliases
/// it into a spurious slow force on the other modes. At 16 steps per pacing period the
/// highest mode of the footbridge on elastic supports stays below (h·f_4 ≤ 0.52).
pub(crate) const RING_TURNS: f64 = 0.6;

/// The ringing part of the walker's reaction is split off only where its amplitude is
/// more than this fraction of the walker's weight.
pub(crate) const RING_FLOOR: f64 = 1e-4;

/// Once below [`RING_FLOOR`], a run's ringing part is looked at again only every this
/// many steps (it comes from events, above all the step arrival at the support).
pub(crate) const RING_TEST_EVERY: usize = 4;

/// True when coordinate μ is split off in steps of length `hs` ([`RING_TURNS`]).
#[inline]
pub(crate) fn rings(mu: C, hs: f64) -> bool {
    mu.im != 0.0 && mu.im.abs() * hs >= 2.0 * std::f64::consts::PI * RING_TURNS
}

/// ∫₀^{θh} e^{μ(θh−τ)}·e^{ντ} dτ = θh·e^{νθh}·φ1((μ − ν)θh): what a forcing that rings
/// like e^{ντ} adds to a coordinate with eigenvalue μ by fraction θ of a step of length
/// `hs`.
///
/// ## The ringing split of the walker's reaction
/// The reaction p = −m_p·ẅ(x_p) contains the free ringing of every mode, ẅ's part
/// Re(ξ_i·ζ_i·e^{μ_i τ}) with ζ_i = z_i − y_i the coordinate's departure from its
/// particular solution y_i ([`particular_solution`]). The step scheme interpolates p
/// quadratically through three Gauss nodes; for a mode whose step spans more than
/// [`RING_TURNS`] of a period that interpolant is wrong, and since the ringing keeps its
/// phase from step to step near h·f_i = 1 the error acts as a steady force on the slow
/// modes (at 8 steps per period a 3e-5 error of the peak on QZS β_s 0.85, 2.4e-5 on
/// linear springs, mostly from the walker's step arrival at the support). For such a
/// mode, while the ringing part is above [`RING_FLOOR`] of the weight, the reaction is
/// written p = p_ring + (p − p_ring), p_ring(τ) = Re(A_i·e^{μ_i τ}) with the slow factor
/// A_i = −m_p/(1 + m_p φ²)·ξ_i·ζ_i taken at the middle node: p_ring is integrated against
/// each coordinate's kernel exactly (with ψ_k at the middle node, these weights), and
/// only the rest, smooth, by the nodes.
///
/// `e_nu` is e^{νθh} ([`ring_rotation`]), which does not depend on μ: callers form it once
/// for all the coordinates.
#[inline]
pub(crate) fn ring_weight(mu: C, nu: C, hs: f64, th: f64, e_nu: C) -> C {
    let z = (mu - nu) * (hs * th);
    let [p1, _, _] = phi123_with_exp(z, || exp_c(z));
    e_nu * p1 * (hs * th)
}

/// e^{νθh}, the factor of [`ring_weight`] common to every coordinate.
#[inline]
pub(crate) fn ring_rotation(nu: C, hs: f64, th: f64) -> C {
    exp_c(nu * (hs * th))
}

/// 1/(iω − μ), the periodic response of coordinate μ to a unit forcing e^{iωt}; 0 where
/// iω is μ (an undamped mode in exact resonance has no periodic response: that harmonic's
/// response then stays in the ringing part).
#[inline]
pub(crate) fn resolvent(om: f64, mu: C) -> C {
    let d = C::new(0.0, om) - mu;
    if d.norm() <= 1e-12 * mu.norm() {
        C::new(0.0, 0.0)
    } else {
        d.inv()
    }
}

/// The particular solution at a step start of coordinate (μ, ψ at the load, ψ0, ψL at the
/// ends) under the load K·g(t) (K = W·ramp, `phases` ph_k of g at the step start), the
/// reaction p and the remainders s0, sL: the load's harmonics exactly,
/// ψK·Σ_k [ph_k/(iω_k − μ) + conj(ph_k)/(−iω_k − μ)], the rest quasi-statically,
/// −(ψ(K + p) − ψ0·s0 − ψL·sL)/μ. `inv_res[k]` are 1/(iω_k − μ) and 1/(−iω_k − μ).
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn particular_solution(
    mu: C,
    psi: C,
    psi_ends: [C; 2],
    k: f64,
    phases: &[C],
    inv_res: &[[C; 2]],
    p: f64,
    s0: f64,
    sl: f64,
) -> C {
    let forced = psi * (k + p) - psi_ends[0] * s0 - psi_ends[1] * sl;
    let y = -(forced / mu);
    let mut harm = C::new(0.0, 0.0);
    for (ph, [rp, rm]) in phases.iter().zip(inv_res) {
        harm += ph * rp + ph.conj() * rm;
    }
    y + psi * k * harm
}

/// Weights of a step of length `hs` at the fractions `thetas`, with harmonic phases at the
/// step starts `t0s` (none: a step without load).
fn step_weights(
    mu: &[C],
    hs: f64,
    load: &PedestrianLoad,
    t0s: &[f64],
    thetas: &[f64],
) -> Vec<SubWeights> {
    let m2 = mu.len();
    let nh = if t0s.is_empty() { 0 } else { load.harmonics };
    // The phase factors ph_k(t0) of the step starts.
    let phases: Vec<C> = t0s
        .iter()
        .flat_map(|&t0| (0..nh).map(move |k| harmonic_phase(load, k, t0)))
        .collect();
    thetas
        .iter()
        .map(|&th| {
            let zero = C::new(0.0, 0.0);
            let mut e = vec![zero; m2];
            let zero3 = || -> [Vec<C>; 3] { std::array::from_fn(|_| vec![zero; m2]) };
            let mut w = zero3();
            let mut wg: Vec<[Vec<C>; 3]> = t0s.iter().map(|_| zero3()).collect();
            coord_weights_each(mu, hs, load.fp_hz, nh, th, |i, cw| {
                e[i] = cw.e;
                for j in 0..3 {
                    w[j][i] = cw.w[j];
                    // wg = w + Σ_k (ph_k·hp_k + conj(ph_k)·hm_k) per step start.
                    for (r, out) in wg.iter_mut().enumerate() {
                        let mut g = cw.w[j];
                        for (k, (hp, hm)) in cw.harm.iter().enumerate().take(nh) {
                            let ph = phases[r * nh + k];
                            g += ph * hp[j] + ph.conj() * hm[j];
                        }
                        out[j][i] = g;
                    }
                }
            });
            SubWeights { e, w, wg }
        })
        .collect()
}

/// The unknown scalar forcings at one time: moving-mass reaction p = −m_p·a, support remainders s0, sL.
#[derive(Debug, Clone, Copy, Default)]
struct Unknowns {
    t: f64,
    p: f64,
    s0: f64,
    sl: f64,
}

/// Quadratic Lagrange extrapolation of the last three unknowns to time `t`.
fn interp(h: &[Unknowns], t: f64) -> Unknowns {
    let k = h.len();
    let pts = &h[k.saturating_sub(3)..];
    let mut out = Unknowns {
        t,
        ..Default::default()
    };
    for (a, pa) in pts.iter().enumerate() {
        let mut c = 1.0;
        for (b, pb) in pts.iter().enumerate() {
            if a != b {
                c *= (t - pb.t) / (pa.t - pb.t);
            }
        }
        out.p += c * pa.p;
        out.s0 += c * pa.s0;
        out.sl += c * pa.sl;
    }
    out
}

/// Solves a 3×3 system by Cramer's rule (well conditioned here: near the identity).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        *xc = det(&m) / d;
    }
    x
}

/// Sub-step fractions where states are formed: the three Gauss nodes and the step end.
const THETAS: [f64; 4] = [NODES[0], NODES[1], NODES[2], 1.0];

/// The pacing period, s, above which a step no longer grows with the period: slower walkers
/// take the step of this period (at the default 16 steps per period, h ≤ 0.1 s).
const SLOWEST_STEPPED_PERIOD_S: f64 = 1.6;

/// Steps per pacing period `tp` at `steps_per_period`: that many, and more where the period
/// is longer than [`SLOWEST_STEPPED_PERIOD_S`], so that h ≤ 1.6 s / M.
pub(crate) fn steps_in_period(tp: f64, steps_per_period: usize) -> usize {
    let h_max = SLOWEST_STEPPED_PERIOD_S / steps_per_period as f64;
    steps_per_period.max((tp / h_max).ceil() as usize)
}

/// The step lengths of one run: full steps of h = T_p / M, the last (shorter) step of the
/// crossing, and the tail after it.
#[derive(Debug, Clone, Copy)]
struct StepPlan {
    /// Steps per pacing period M: full step s has residue s mod M.
    mm: usize,
    /// The full step h, s.
    h: f64,
    /// Full steps of the crossing.
    n_cross: usize,
    /// What is left of the crossing after its full steps, s.
    h_last: f64,
    /// Whether that rest is a step of its own (longer than 1e-9·h).
    last: bool,
    /// Steps after the crossing (the walker off the bridge), of `h_tail` s each.
    n_tail: usize,
    h_tail: f64,
}

impl StepPlan {
    /// The steps of `load` at `steps_per_period` steps per pacing period.
    fn new(load: &PedestrianLoad, steps_per_period: usize) -> StepPlan {
        let tp = 1.0 / load.fp_hz;
        let mm = steps_in_period(tp, steps_per_period);
        let h = tp / mm as f64;
        let t_cross = load.t_cross_s;
        let n_cross = ((t_cross / h) * (1.0 + 1e-12)).floor() as usize;
        let h_last = t_cross - n_cross as f64 * h;
        let tail = load.t_end_s - t_cross;
        let n_tail = if tail > 0.0 {
            (tail / h).ceil().max(1.0) as usize
        } else {
            0
        };
        let h_tail = if n_tail > 0 {
            tail / n_tail as f64
        } else {
            0.0
        };
        StepPlan {
            mm,
            h,
            n_cross,
            h_last,
            last: h_last > 1e-9 * h,
            n_tail,
            h_tail,
        }
    }

    /// All the steps of the run.
    fn total(&self) -> usize {
        self.n_cross + usize::from(self.last) + self.n_tail
    }
}

/// The exact step weights at the fractions THETAS per kind of step, and the harmonic
/// factor of the full steps.
struct StepWeights {
    /// Full steps, with the harmonic phases of each residue.
    full: Vec<SubWeights>,
    /// The last step of the crossing, where it is a step of its own.
    last: Option<Vec<SubWeights>>,
    /// The tail's steps (no load), where there is a tail.
    tail: Option<Vec<SubWeights>>,
    /// g at fraction THETAS[slot] of a full step of residue r, at [r·4 + slot] (g repeats
    /// every M full steps).
    g_full: Vec<f64>,
}

impl StepWeights {
    /// The weights of the steps of `plan` for the eigenvalues `mu`, 1/s.
    fn new(mu: &[C], load: &PedestrianLoad, plan: &StepPlan) -> StepWeights {
        let (mm, h) = (plan.mm, plan.h);
        let t0s: Vec<f64> = (0..mm).map(|r| r as f64 * h).collect();
        let full = step_weights(mu, h, load, &t0s, &THETAS);
        let last = plan
            .last
            .then(|| step_weights(mu, plan.h_last, load, &[plan.n_cross as f64 * h], &THETAS));
        let tail = (plan.n_tail > 0).then(|| step_weights(mu, plan.h_tail, load, &[], &THETAS));
        let g_full = (0..mm)
            .flat_map(|r| THETAS.map(|th| load.harmonic_factor((r as f64 + th) * h)))
            .collect();
        StepWeights {
            full,
            last,
            tail,
            g_full,
        }
    }
}

/// Re(Σ row_i·z_i): an output row applied to the state z (eigen coordinates).
#[inline]
fn re(row: &[C], z: &[C]) -> f64 {
    row.iter().zip(z).map(|(a, b)| (a * b).re).sum()
}

/// One run of the scalar scheme: the system, the load and how the load acts.
struct Scalar<'a> {
    fs: &'a FastSystem,
    sys: &'a System,
    load: &'a PedestrianLoad,
    /// The walker's mass rides on the deck (a moving-mass reaction p to solve for).
    mass: bool,
    /// With the moving mass's convective terms (2v·∂ₓ and v²·∂ₓ²).
    convective: bool,
    /// Some active support is nonlinear (its remainder is to be solved for).
    nonlinear: bool,
    /// The walking speed v, m/s.
    v: f64,
    /// The walker's weight W, N.
    w_n: f64,
}

impl<'a> Scalar<'a> {
    /// The run of `load` on `sys` (decomposed as `fs`) under `load_model`.
    fn new(
        fs: &'a FastSystem,
        sys: &'a System,
        load: &'a PedestrianLoad,
        load_model: LoadModel,
    ) -> Scalar<'a> {
        Scalar {
            fs,
            sys,
            load,
            mass: load_model != LoadModel::Force,
            convective: load_model == LoadModel::MassConvective,
            nonlinear: sys.ends.iter().any(|e| e.active && !e.is_linear()),
            v: load.speed_m_per_s,
            w_n: load.weight_n,
        }
    }

    /// The mode-shape quantities at the load position x, m (`buf`: N scratch values).
    fn entry(&self, x: f64, buf: &mut [f64]) -> PosEntry {
        self.fs.entry(self.sys, x, self.convective, buf)
    }

    /// The remainder of support `e` (0 left, 1 right) at its travel `u`, m: zero where the
    /// support is not active.
    #[inline]
    fn remainder(&self, e: usize, u: f64) -> f64 {
        let end = &self.sys.ends[e];
        if end.active {
            end.remainder(u)
        } else {
            0.0
        }
    }

    /// Row i of the moving mass's acceleration at `en`: ξ_i, with 2v·ξ'_i + v²·ξ''_i when
    /// convective.
    #[inline]
    fn xi_row(&self, en: &PosEntry, i: usize) -> C {
        let mut row = en.xi[i];
        if self.convective {
            row += en.xi1[i] * (2.0 * self.v) + en.xi2[i] * (self.v * self.v);
        }
        row
    }

    /// The unknowns at time t, s, for state z: the support remainders and the moving-mass
    /// reaction (Sherman–Morrison), with the load entry `ent` (None: no load) and the load
    /// `k_load` = G(t), N.
    fn unknowns(&self, z: &[C], t: f64, ent: Option<&PosEntry>, k_load: f64) -> Unknowns {
        let rows = &self.fs.rows;
        let u0 = re(&rows[3], z);
        let ul = re(&rows[6], z);
        let s0 = self.remainder(0, u0);
        let sl = self.remainder(1, ul);
        let mut p = 0.0;
        if let (Some(en), true) = (ent, self.mass) {
            let mut num = re(&en.xi, z) + en.phi2 * k_load - en.dot0 * s0 - en.dotl * sl;
            if self.convective {
                let v = self.v;
                num += 2.0 * v * re(&en.xi1, z) + v * v * re(&en.xi2, z);
            }
            let mpt = self.load.mass_on_deck_kg(t);
            p = -mpt * num / (1.0 + mpt * en.phi2);
        }
        Unknowns { t, p, s0, sl }
    }

    /// The mid-span acceleration, m/s², for state z with the forcing of `u` (and the load
    /// `k_load`, N, at `ent`).
    fn acc(&self, z: &[C], ent: Option<&PosEntry>, k_load: f64, u: &Unknowns) -> f64 {
        let d = &self.fs.dots;
        let fm = ent.map_or(0.0, |en| en.dotmid * (k_load + u.p));
        re(&self.fs.rows[2], z) + fm - d[0] * u.s0 - d[1] * u.sl
    }

    /// The tracker sample at time t, s, for state z with the forcing of `u` (and the load
    /// `k_load`, N, at `ent`).
    fn sample(&self, z: &[C], t: f64, ent: Option<&PosEntry>, k_load: f64, u: &Unknowns) -> Sample {
        let (rows, d) = (&self.fs.rows, &self.fs.dots);
        let [ref e0, ref e1] = self.sys.ends;
        let (f0, fl) = ent.map_or((0.0, 0.0), |en| {
            (en.dot0 * (k_load + u.p), en.dotl * (k_load + u.p))
        });
        let u0 = re(&rows[3], z);
        let ul = re(&rows[6], z);
        let dd0 = re(&rows[5], z) + f0 - d[2] * u.s0 - d[3] * u.sl;
        let ddl = re(&rows[8], z) + fl - d[3] * u.s0 - d[4] * u.sl;
        let w = [
            re(&rows[0], z),
            re(&rows[1], z),
            self.acc(z, ent, k_load, u),
        ];
        let du0 = re(&rows[4], z);
        let dul = re(&rows[7], z);
        let flex = [
            w[0] - 0.5 * (u0 + ul),
            w[1] - 0.5 * (du0 + dul),
            w[2] - 0.5 * (dd0 + ddl),
        ];
        let u = [[u0, du0, dd0], [ul, dul, ddl]];
        let force = [
            [e0.force(u0, du0), e0.force_rate(&u[0])],
            [e1.force(ul, dul), e1.force_rate(&u[1])],
        ];
        Sample {
            t_s: t,
            w,
            flex,
            u,
            force,
        }
    }

    /// The unknowns and the tracker sample at time t, s, for state z.
    fn eval(&self, z: &[C], t: f64, ent: Option<&PosEntry>, k_load: f64) -> (Unknowns, Sample) {
        let u = self.unknowns(z, t, ent, k_load);
        (u, self.sample(z, t, ent, k_load, &u))
    }
}

/// The steps a short transfer touches, and what the scheme misses of the load there: the
/// state increments at the fractions THETAS of the step ([`transfer_correction`]).
struct Corrections(Vec<(usize, [Vec<C>; 4])>);

impl Corrections {
    /// The corrections of the run's steps (`buf`: N scratch values).
    fn new(sc: &Scalar, plan: &StepPlan, buf: &mut [f64]) -> Corrections {
        let (fs, sys, load) = (sc.fs, sc.sys, sc.load);
        let h_last = if plan.last { plan.h_last } else { 0.0 };
        let steps = transfer_steps(load, plan.h, plan.n_cross, h_last);
        Corrections(
            steps
                .into_iter()
                .map(|(step, t0, hs)| {
                    let ents: Vec<PosEntry> = CORRECTION_PSI_AT
                        .iter()
                        .map(|th| {
                            let x = (sc.v * (t0 + th * hs)).min(sys.length_m);
                            fs.entry(sys, x, false, buf)
                        })
                        .collect();
                    let j = transfer_correction(
                        &fs.mu,
                        load,
                        t0,
                        hs,
                        std::array::from_fn(|q| &ents[q].psi[..]),
                        std::array::from_fn(|q| ents[q].phi2),
                        if sc.mass { load.mass_kg } else { 0.0 },
                    );
                    (step, j)
                })
                .collect(),
        )
    }

    /// Adds step `step`'s correction at fraction THETAS[th] to z, where it has one.
    #[inline]
    fn apply(&self, step: usize, th: usize, z: &mut [C]) {
        if let Some((_, j)) = self.0.iter().find(|(s, _)| *s == step) {
            for (zi, ji) in z.iter_mut().zip(&j[th]) {
                *zi += ji;
            }
        }
    }
}

/// The ringing weights of a loaded step of length `hs`, s (see [`ring_weight`]): U± of the
/// ringing coordinates i at [(θ·m2 + k)·m2 + i] for coordinate k and fraction THETAS[θ]
/// (empty: none rings, or there is no moving mass).
fn ring_table(sc: &Scalar, hs: f64) -> Vec<[C; 2]> {
    let fs = sc.fs;
    let m2 = fs.m2;
    if !sc.mass || !(0..fs.mc).any(|i| rings(fs.mu[i], hs)) {
        return Vec::new();
    }
    let mut tab = vec![[C::new(0.0, 0.0); 2]; 4 * m2 * m2];
    for (th, &theta) in THETAS.iter().enumerate() {
        for i in (0..fs.mc).filter(|&i| rings(fs.mu[i], hs)) {
            let mu = fs.mu[i];
            let rot = [mu, mu.conj()].map(|nu| ring_rotation(nu, hs, theta));
            for k in 0..m2 {
                tab[(th * m2 + k) * m2 + i] = [
                    ring_weight(fs.mu[k], mu, hs, theta, rot[0]),
                    ring_weight(fs.mu[k], mu.conj(), hs, theta, rot[1]),
                ];
            }
        }
    }
    tab
}

/// The ringing split of a run (see [`ring_weight`]), set up once.
struct RingSetup {
    /// The load's harmonics.
    nh: usize,
    /// The ringing weights of the full steps and of the last step ([`ring_table`]).
    full: Vec<[C; 2]>,
    last: Vec<[C; 2]>,
    /// 1/(±iω_k − μ_i) per complex coordinate i and harmonic k, at [i·nh + k] (empty
    /// unless some step rings).
    inv_res: Vec<[C; 2]>,
    /// g's phase factors at the start of each residue r, at [r·nh + k], then of the last
    /// step (empty unless some step rings).
    phases: Vec<C>,
}

impl RingSetup {
    /// The ringing split of the run's loaded steps.
    fn new(sc: &Scalar, plan: &StepPlan) -> RingSetup {
        let (fs, load) = (sc.fs, sc.load);
        let (mm, h, n_cross) = (plan.mm, plan.h, plan.n_cross);
        let nh = load.harmonics;
        let full = ring_table(sc, h);
        let last = if plan.last {
            ring_table(sc, plan.h_last)
        } else {
            Vec::new()
        };
        let any_ring = !full.is_empty() || !last.is_empty();
        let inv_res = (0..if any_ring { fs.mc * nh } else { 0 })
            .map(|ik| {
                let (i, k) = (ik / nh, ik % nh);
                let om = 2.0 * std::f64::consts::PI * (k + 1) as f64 * load.fp_hz;
                [resolvent(om, fs.mu[i]), resolvent(-om, fs.mu[i])]
            })
            .collect();
        let phases = (0..if any_ring { mm + 1 } else { 0 })
            .flat_map(|r| {
                let t0 = if r < mm {
                    r as f64 * h
                } else {
                    n_cross as f64 * h
                };
                (0..nh).map(move |k| harmonic_phase(load, k, t0))
            })
            .collect();
        RingSetup {
            nh,
            full,
            last,
            inv_res,
            phases,
        }
    }

    /// Some loaded step rings.
    fn any(&self) -> bool {
        !self.full.is_empty() || !self.last.is_empty()
    }

    /// The ringing weights of a full step (`full`) or of the last one.
    fn weights(&self, full: bool) -> &[[C; 2]] {
        if full {
            &self.full
        } else {
            &self.last
        }
    }

    /// g's phases at the start of a full step of residue `r` (`full`) or of the last step,
    /// from the start of its residue (as the weights).
    fn step_phases(&self, full: bool, r: usize) -> &[C] {
        let nh = self.nh;
        if full {
            &self.phases[r * nh..(r + 1) * nh]
        } else {
            &self.phases[self.phases.len() - nh..]
        }
    }
}

/// One step of the run: its place in the plan, its times, weights and loads.
struct Step<'w> {
    /// The step's index, and its residue (full steps; 0 otherwise).
    index: usize,
    r: usize,
    /// Its start, length and end, s.
    t: f64,
    hs: f64,
    t_next: f64,
    /// One of the full steps of the crossing.
    full: bool,
    /// The walker is on the bridge (a step of the crossing).
    on: bool,
    /// The weights at the fractions THETAS.
    sw: &'w [SubWeights],
    /// The load entries at the fractions THETAS (empty off the bridge).
    ents: Vec<PosEntry>,
    /// The load amplitudes K_j = W·e_j at the nodes, N (e: the transfer envelope).
    kn: [f64; 3],
    /// The loads K_j·g_j at the nodes, N.
    kg: [f64; 3],
    /// The load at the step end, N.
    k_end: f64,
}

impl<'w> Step<'w> {
    /// Step `index` of `plan`, starting at `t`, s (`buf`: N scratch values).
    fn new(
        sc: &Scalar,
        plan: &StepPlan,
        wt: &'w StepWeights,
        index: usize,
        t: f64,
        buf: &mut [f64],
    ) -> Step<'w> {
        let (load, w_n) = (sc.load, sc.w_n);
        let full = index < plan.n_cross;
        let (sw, r, hs, on) = if full {
            (&wt.full[..], index % plan.mm, plan.h, true)
        } else if index == plan.n_cross && plan.last {
            (&wt.last.as_ref().unwrap()[..], 0, plan.h_last, true)
        } else {
            (&wt.tail.as_ref().unwrap()[..], 0, plan.h_tail, false)
        };
        let t_next = if index + 1 == plan.n_cross && !plan.last {
            load.t_cross_s
        } else {
            t + hs
        };
        let mut ents = Vec::new();
        if on {
            for th in THETAS {
                ents.push(sc.entry((sc.v * (t + th * hs)).min(sc.sys.length_m), buf));
            }
        }
        let kn: [f64; 3] = std::array::from_fn(|j| {
            if on {
                w_n * load.envelope(t + NODES[j] * hs)
            } else {
                0.0
            }
        });
        // g(t) repeats every M full steps: tabulated per residue.
        let g_at = |slot: usize| -> f64 {
            if full {
                wt.g_full[r * 4 + slot]
            } else {
                load.harmonic_factor(t + THETAS[slot] * hs)
            }
        };
        let kg = std::array::from_fn(|j| if on { kn[j] * g_at(j) } else { 0.0 });
        let k_end = if on {
            w_n * load.envelope(t_next) * g_at(3)
        } else {
            0.0
        };
        Step {
            index,
            r,
            t,
            hs,
            t_next,
            full,
            on,
            sw,
            ents,
            kn,
            kg,
            k_end,
        }
    }

    /// The load entries at the nodes (None: off the bridge).
    #[inline]
    fn nodes(&self) -> Option<[&PosEntry; 3]> {
        self.on.then(|| std::array::from_fn(|j| &self.ents[j]))
    }

    /// The load entry at the step end (None: off the bridge).
    fn end_entry(&self) -> Option<&PosEntry> {
        self.on.then(|| &self.ents[3])
    }

    /// The time of node j, s.
    #[inline]
    fn node_t(&self, j: usize) -> f64 {
        self.t + NODES[j] * self.hs
    }

    /// `u` with no moving-mass reaction off the bridge.
    #[inline]
    fn fix(&self, mut u: Unknowns) -> Unknowns {
        if !self.on {
            u.p = 0.0;
        }
        u
    }

    /// The state at fraction THETAS[th] of the step from z into `out`, with the node
    /// unknowns `un`.
    #[inline]
    fn advance(&self, sc: &Scalar, z: &[C], out: &mut [C], th: usize, un: &[Unknowns; 3]) {
        let fs = sc.fs;
        let sw = &self.sw[th];
        let ents = self.nodes();
        for i in 0..fs.m2 {
            let mut acc = sw.e[i] * z[i];
            let mut s0 = C::new(0.0, 0.0);
            let mut sl = C::new(0.0, 0.0);
            for j in 0..3 {
                let wj = sw.w[j][i];
                if let Some(en) = &ents {
                    acc += en[j].psi[i] * (sw.wg[self.r][j][i] * self.kn[j] + wj * un[j].p);
                }
                s0 += wj * un[j].s0;
                sl += wj * un[j].sl;
            }
            acc -= fs.psi_end[0][i] * s0 + fs.psi_end[1][i] * sl;
            out[i] = acc;
        }
    }
}

/// The ringing part of a loaded step's reaction, Re(A_i e^{μ_i τ}) per ringing
/// coordinate i (see [`ring_weight`]).
struct Ring<'r> {
    /// The ringing coordinates and their amplitudes A_i, N (none: nothing rings above the
    /// floor, or the step is not tested).
    amps: Vec<(usize, C)>,
    /// The step's ringing weights ([`ring_table`]).
    weights: &'r [[C; 2]],
    /// Its values at the nodes, N, which the node quadrature must leave out.
    at: [f64; 3],
}

impl Ring<'_> {
    /// Adds its exact integral at fraction THETAS[th] of step `st` to the state z.
    fn add(&self, st: &Step, th: usize, z: &mut [C]) {
        let m2 = z.len();
        for (k, zk) in z.iter_mut().enumerate() {
            let mut acc = C::new(0.0, 0.0);
            for &(i, a) in &self.amps {
                let [up, um] = self.weights[(th * m2 + k) * m2 + i];
                acc += up * a + um * a.conj();
            }
            *zk += st.ents[1].psi[k] * acc * 0.5;
        }
    }
}

/// The scheme's state between steps.
struct Run {
    /// The state at the step start (eigen coordinates, 2N); after the step, its end.
    z: Vec<C>,
    /// The state at the step end (after the step: the state at its start).
    zn: Vec<C>,
    /// The states at the step's Gauss nodes.
    znode: [Vec<C>; 3],
    /// The last three node unknowns, with p less its ringing part (which is smooth).
    hist: Vec<Unknowns>,
    /// The step start's load entry and unknowns (the previous step end's), kept for the
    /// ringing split.
    prev_ent: PosEntry,
    prev_u: Unknowns,
    /// The ringing part was above the floor in the last loaded step.
    ring_live: bool,
}

impl Run {
    /// The predicted node unknowns of step `st`: the history extrapolated.
    fn predict(&self, st: &Step) -> [Unknowns; 3] {
        std::array::from_fn(|j| st.fix(interp(&self.hist, st.node_t(j))))
    }

    /// The ringing part of the reaction in step `st`: tested where it rang in the last
    /// loaded step and every RING_TEST_EVERY steps, with a moving mass on the bridge.
    fn ring<'r>(&self, sc: &Scalar, st: &Step, rs: &'r RingSetup) -> Ring<'r> {
        let coupled = sc.mass && st.on;
        let weights = rs.weights(st.full);
        let ring_test = self.ring_live || st.index.is_multiple_of(RING_TEST_EVERY);
        let amps = if coupled && !weights.is_empty() && ring_test {
            self.ring_amplitudes(sc, st, rs)
        } else {
            Vec::new()
        };
        let at = std::array::from_fn(|j| amps.iter().map(|&(i, a)| (a * st.sw[j].e[i]).re).sum());
        Ring { amps, weights, at }
    }

    /// The amplitudes A = −m_p/(1 + m_p φ²)·ξ·(z − y) of the ringing coordinates of a
    /// loaded step `st` (y: the particular solution from the step start) above the floor.
    fn ring_amplitudes(&self, sc: &Scalar, st: &Step, rs: &RingSetup) -> Vec<(usize, C)> {
        let (fs, load, nh) = (sc.fs, sc.load, rs.nh);
        let en = st.nodes().expect("a loaded step");
        let phases = rs.step_phases(st.full, st.r);
        let k_start = sc.w_n * load.envelope(st.t);
        let mp1 = load.mass_on_deck_kg(st.node_t(1));
        let mcoef = mp1 / (1.0 + mp1 * en[1].phi2);
        let (pe, pu) = (&self.prev_ent, &self.prev_u);
        (0..fs.mc)
            .filter(|&i| rings(fs.mu[i], st.hs))
            .map(|i| {
                let y = particular_solution(
                    fs.mu[i],
                    pe.psi[i],
                    [fs.psi_end[0][i], fs.psi_end[1][i]],
                    k_start,
                    phases,
                    &rs.inv_res[i * nh..(i + 1) * nh],
                    pu.p,
                    pu.s0,
                    pu.sl,
                );
                (i, -(sc.xi_row(en[1], i) * (self.z[i] - y)) * mcoef)
            })
            .filter(|(_, a)| a.norm_sqr() > (RING_FLOOR * sc.w_n).powi(2))
            .collect()
    }

    /// A step with unknowns to solve for (a moving mass on the bridge, or nonlinear
    /// supports): predictor → states at the Gauss nodes → unknowns there (the moving-mass
    /// reaction, linear in the node values, solved for exactly, 3×3) → the state at the
    /// step end into `zn`. `un` holds the predicted node unknowns and gets the corrected
    /// ones; returns the ringing part of the reaction at the nodes, N.
    fn implicit(
        &mut self,
        sc: &Scalar,
        st: &Step,
        rs: &RingSetup,
        corrections: &Corrections,
        un: &mut [Unknowns; 3],
    ) -> [f64; 3] {
        let ring = self.ring(sc, st, rs);
        if sc.mass && st.on {
            self.ring_live = !ring.amps.is_empty();
        }
        // The predicted reaction p̂: the ringing part (exact) and the predicted rest (the
        // history holds the nodes' p − p_ring, which is smooth). The nodes take p̂ less
        // its ringing part (which is added exactly); p itself is solved for exactly below,
        // and p − p̂ added. Taken without p̂, the node remainders would miss the
        // reaction's share of the node travel: an O(h²) error of the whole scheme
        // (1.6e-5 of the peak at 16 steps on QZS β_s 0.7, θ0 5°, without dashpots).
        // (Without a moving mass, or off the bridge, the predicted p is zero.)
        let p_hat: [f64; 3] = std::array::from_fn(|j| un[j].p + ring.at[j]);
        for j in 0..3 {
            st.advance(sc, &self.z, &mut self.znode[j], j, un);
            corrections.apply(st.index, j, &mut self.znode[j]);
        }
        if !ring.amps.is_empty() {
            for (j, zj) in self.znode.iter_mut().enumerate() {
                ring.add(st, j, zj);
            }
        }
        *un = correct(sc, st, &mut self.znode, un, p_hat);
        if !ring.amps.is_empty() {
            let mut rest = *un;
            for (u, pr) in rest.iter_mut().zip(ring.at) {
                u.p -= pr;
            }
            st.advance(sc, &self.z, &mut self.zn, 3, &rest);
            ring.add(st, 3, &mut self.zn);
        } else {
            st.advance(sc, &self.z, &mut self.zn, 3, un);
        }
        ring.at
    }

    /// The node states of a step without unknowns to solve for, from its start (in `zn`
    /// once the step is taken).
    fn explicit_nodes(
        &mut self,
        sc: &Scalar,
        st: &Step,
        corrections: &Corrections,
        un: &[Unknowns; 3],
    ) {
        for j in 0..3 {
            st.advance(sc, &self.zn, &mut self.znode[j], j, un);
            corrections.apply(st.index, j, &mut self.znode[j]);
        }
    }

    /// Takes the node unknowns `un` into the history, with p less the ringing part
    /// `ring_nodes`, N; keeps the last three.
    fn push_history(&mut self, un: [Unknowns; 3], ring_nodes: [f64; 3]) {
        for (mut u, pr) in un.into_iter().zip(ring_nodes) {
            u.p -= pr;
            self.hist.push(u);
        }
        if self.hist.len() > 3 {
            self.hist.drain(..self.hist.len() - 3);
        }
    }
}

/// The corrector: the unknowns at the node states `znode` (which took the predicted `un`,
/// with the reaction `p_hat`, N), and with a moving mass on the bridge the reaction solved
/// for exactly ([`solve_reaction`]).
fn correct(
    sc: &Scalar,
    st: &Step,
    znode: &mut [Vec<C>; 3],
    un: &[Unknowns; 3],
    p_hat: [f64; 3],
) -> [Unknowns; 3] {
    let ents = st.nodes();
    let mut corrected = *un;
    for j in 0..3 {
        let u = sc.unknowns(&znode[j], st.node_t(j), ents.map(|e| e[j]), st.kg[j]);
        corrected[j] = st.fix(u);
    }
    if sc.mass && st.on {
        solve_reaction(sc, st, znode, &mut corrected, p_hat);
    }
    corrected
}

/// The moving-mass reaction at the nodes of a loaded step, p_j = p0_j + Σ_k S_jk p_k,
/// solved by Cramer's rule (`un` holds p0 and gets p), and the node states moved by
/// p − p̂ (they took the prediction p̂ = `p_hat`, N).
fn solve_reaction(
    sc: &Scalar,
    st: &Step,
    znode: &mut [Vec<C>; 3],
    un: &mut [Unknowns; 3],
    p_hat: [f64; 3],
) {
    let (m2, sw) = (sc.fs.m2, st.sw);
    let en = st.nodes().expect("a loaded step");
    let mut a = [[0.0f64; 3]; 3];
    let mut b = [0.0f64; 3];
    for j in 0..3 {
        let mpj = sc.load.mass_on_deck_kg(st.node_t(j));
        let f = -mpj / (1.0 + mpj * en[j].phi2);
        for k in 0..3 {
            let mut acc = 0.0;
            for i in 0..m2 {
                let dz = en[k].psi[i] * sw[j].w[k][i];
                acc += (sc.xi_row(en[j], i) * dz).re;
            }
            a[j][k] = if j == k { 1.0 } else { 0.0 } - f * acc;
        }
        b[j] = un[j].p;
    }
    // The nodes took p̂: p = p0 + (I − a)·(p − p̂), so a·p = p0 + (a − I)·p̂.
    for j in 0..3 {
        for k in 0..3 {
            let s_jk = a[j][k] - if j == k { 1.0 } else { 0.0 };
            b[j] += s_jk * p_hat[k];
        }
    }
    let pj = solve3(a, b);
    for j in 0..3 {
        un[j].p = pj[j];
    }
    for j in 0..3 {
        for i in 0..m2 {
            let mut dz = C::new(0.0, 0.0);
            for k in 0..3 {
                dz += en[k].psi[i] * sw[j].w[k][i] * (pj[k] - p_hat[k]);
            }
            znode[j][i] += dz;
        }
    }
}

/// Gives a step's samples to the tracker: the acceleration piece over its start
/// (`acc_start`, m/s²), nodes and end, the deflection peaks where the walker is on, and
/// every sample to the interpolation chain (as in the lockstep kernel: the strokes' and
/// forces' peaks are located on the same sub-steps there).
fn track_step(tracker: &mut Tracker, st: &Step, acc_start: f64, nodes: [Sample; 3], end: Sample) {
    tracker.acc.push_step(
        st.t,
        st.hs,
        &[
            acc_start,
            nodes[0].w[2],
            nodes[1].w[2],
            nodes[2].w[2],
            end.w[2],
        ],
    );
    if st.on {
        tracker.add_step_w2(st.t_next, st.hs, std::array::from_fn(|j| nodes[j].w[0]));
    }
    tracker.push_step(nodes, end);
}

/// Why the run stops at the step end `sample` (time `t_next`, s): a non-finite state or
/// a mid-span deflection beyond `limit`, m.
fn diverged(sample: &Sample, limit: f64, t_next: f64) -> Option<String> {
    let finite =
        sample.w.iter().all(|x| x.is_finite()) && sample.force.iter().all(|x| x[0].is_finite());
    (!finite || sample.w[0].abs() > limit)
        .then(|| format!("non-finite or runaway state at t = {t_next:.6} s"))
}

/// Why the run stops at the step end `sample` (time t, s): a support's travel at its
/// stroke limit (the right one's, where both are).
fn stroke_exceeded(sys: &System, sample: &Sample, t: f64) -> Option<String> {
    let mut stop = None;
    for (e, end) in sys.ends.iter().enumerate() {
        if end.exceeded(sample.u[e][0]) {
            let side = if e == 0 { "left" } else { "right" };
            let lim = if sample.u[e][0] > 0.0 {
                end.stroke_down
            } else {
                end.stroke_up
            };
            stop = Some(format!(
                "{side} support travel {:.6} m reached its stroke limit {:.6} m at t = {:.6} s",
                sample.u[e][0], lim, t
            ));
        }
    }
    stop
}

/// Integrates one run with the fast scheme; `steps_per_period` sets h = T_p / M.
pub(crate) fn integrate(
    fs: &FastSystem,
    sys: &System,
    load: &PedestrianLoad,
    load_model: LoadModel,
    steps_per_period: usize,
) -> (Status, Responses, Option<String>) {
    let sc = Scalar::new(fs, sys, load, load_model);
    let plan = StepPlan::new(load, steps_per_period);
    let weights = StepWeights::new(&fs.mu, load, &plan);
    let mut buf = vec![0.0; fs.n];
    let corrections = Corrections::new(&sc, &plan, &mut buf);
    let rs = RingSetup::new(&sc, &plan);
    let mut tracker = Tracker::with_step_rule(load.t_cross_s)
        .with_laws(&sys.ends)
        .refined(load.peak_breaks());
    let z = vec![C::new(0.0, 0.0); fs.m2];
    let ent0 = sc.entry(0.0, &mut buf);
    let (u_start, s_start) = sc.eval(&z, 0.0, Some(&ent0), load.force_n(0.0));
    let mut hist = Vec::with_capacity(4);
    hist.push(u_start);
    tracker.push(s_start);
    tracker.acc.observe(s_start.w[2]);
    let mut acc_start = s_start.w[2];
    let mut run = Run {
        zn: z.clone(),
        znode: std::array::from_fn(|_| z.clone()),
        z,
        hist,
        prev_ent: ent0,
        prev_u: u_start,
        ring_live: false,
    };
    let limit = 10.0 * sys.length_m;
    let n_on = plan.n_cross + usize::from(plan.last);
    let mut t = 0.0;
    for step in 0..plan.total() {
        let mut st = Step::new(&sc, &plan, &weights, step, t, &mut buf);
        let implicit = sc.mass && st.on || sc.nonlinear;
        let mut un = run.predict(&st);
        // The ringing part of the reaction at the nodes (the history keeps p less it).
        let ring_nodes = if implicit {
            run.implicit(&sc, &st, &rs, &corrections, &mut un)
        } else {
            st.advance(&sc, &run.z, &mut run.zn, 3, &un);
            [0.0; 3]
        };
        corrections.apply(step, 3, &mut run.zn);
        std::mem::swap(&mut run.z, &mut run.zn);
        let (u_end, sample) = sc.eval(&run.z, st.t_next, st.end_entry(), st.k_end);
        run.push_history(un, ring_nodes);
        if let Some(msg) = diverged(&sample, limit, st.t_next) {
            return (Status::Diverged, tracker.responses(), Some(msg));
        }
        // The node samples: every step's acceleration piece takes them, and the deflection
        // peaks are located on them too wherever one may lie in this step.
        if !implicit {
            run.explicit_nodes(&sc, &st, &corrections, &un);
        }
        let ents = st.nodes();
        let node_samples: [Sample; 3] = std::array::from_fn(|j| {
            let u = &un[j];
            sc.sample(&run.znode[j], st.node_t(j), ents.map(|e| e[j]), st.kg[j], u)
        });
        track_step(&mut tracker, &st, acc_start, node_samples, sample);
        acc_start = sample.w[2];
        if st.on && step + 1 == n_on && sc.load.transfer_s <= 0.0 {
            // A sudden departure (τ = 0): the load leaves at T all at once, so w_tt and
            // the ends' ü jump there. The step just taken ends on the sample with the
            // load; the tail starts from the state's sample without it (docs/numerics.md).
            let (_, off) = sc.eval(&run.z, st.t_next, None, 0.0);
            tracker.restart_from(off);
            acc_start = off.w[2];
        }
        t = st.t_next;
        if let Some(msg) = stroke_exceeded(sys, &sample, t) {
            return (Status::StrokeExceeded, tracker.responses(), Some(msg));
        }
        if st.on && rs.any() {
            run.prev_ent = st.ents.swap_remove(3);
            run.prev_u = u_end;
        }
    }
    (Status::Ok, tracker.responses(), None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_point_gauss_legendre_is_exact_to_degree_fifteen() {
        for deg in 0..=15 {
            let q: f64 = GL8.iter().map(|&(x, w)| w * x.powi(deg)).sum();
            let exact = 1.0 / (deg + 1) as f64;
            assert!((q - exact).abs() < 1e-15, "degree {deg}: {q} vs {exact}");
        }
    }

    /// Eigenvalues the weight tests use: real ones (rigid-body and overdamped: hm is taken
    /// as conj(hp) there) and complex ones, on both sides of the series' range of the
    /// φ-functions.
    const TEST_MU: [C; 4] = [
        C::new(0.0, 0.0),
        C::new(-3.2, 0.0),
        C::new(-0.4, 28.6),
        C::new(-1.1, -78.8),
    ];

    /// ∫₀^len f(τ) dτ by composite 8-point Gauss–Legendre on 64 pieces.
    fn quadrature(len: f64, f: impl Fn(f64) -> C) -> C {
        let parts = 64;
        let mut acc = C::new(0.0, 0.0);
        for p in 0..parts {
            for &(x, w) in &GL8 {
                let tau = (p as f64 + x) * len / parts as f64;
                acc += f(tau) * (w * len / parts as f64);
            }
        }
        acc
    }

    /// ∫₀^{θh} e^{μ(θh−τ)}·ℓ_j(τ/h)·e^{iωτ} dτ by [`quadrature`] (hp: +ω, the weight
    /// paired with the phase factor e^{i(ωt₀ + φ)}; hm: −ω).
    fn weight_by_quadrature(mu: C, h: f64, th: f64, j: usize, om: f64) -> C {
        let lc = LAGRANGE;
        let len = th * h;
        quadrature(len, |tau| {
            let s = tau / h;
            let l = lc[j][0] + lc[j][1] * s + lc[j][2] * s * s;
            (mu * (len - tau)).exp() * C::new(0.0, om * tau).exp() * l
        })
    }

    #[test]
    fn ring_weights_are_the_integrals_they_stand_for() {
        // ∫₀^{θh} e^{μ(θh−τ)} e^{ντ} dτ by composite Gauss quadrature, for the pairs the
        // ringing split uses: a coordinate with itself (the resonant, secular term), with
        // its conjugate, and real and complex coordinates with a ringing one.
        let mu = TEST_MU;
        let h = 0.08;
        for &th in &THETAS {
            for &m in &mu {
                for nu in [mu[3], mu[3].conj(), mu[2]] {
                    let len = th * h;
                    let q = quadrature(len, |tau| (m * (len - tau)).exp() * (nu * tau).exp());
                    let u = ring_weight(m, nu, h, th, ring_rotation(nu, h, th));
                    assert!(
                        (u - q).norm() < 1e-12 * (q.norm() + h),
                        "{m} {nu} θ {th}: {u} vs {q}"
                    );
                }
            }
        }
    }

    #[test]
    fn an_undamped_mode_in_exact_resonance_has_no_periodic_response() {
        let mu = C::new(0.0, 78.8);
        assert_eq!(resolvent(78.8, mu), C::new(0.0, 0.0));
        let r = resolvent(-78.8, mu);
        assert!((r - C::new(0.0, 1.0 / (2.0 * 78.8))).norm() < 1e-15);
        let damped = C::new(-0.3, 78.8);
        assert!((resolvent(78.8, damped) - C::new(1.0 / 0.3, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn the_particular_solution_solves_the_forced_equation() {
        // y' = μy + ψ·K·g(t) for a constant K and g = 1 + Σ η_k cos(ω_k t + φ_k), with the
        // phases taken at each t: checked by central differences along t.
        let mut ped = crate::model::Model::default().pedestrian;
        ped.phases_rad = vec![0.3, -1.1, 2.0, 0.0];
        let load = PedestrianLoad::new(&ped, 50.0, 9.81);
        let nh = load.harmonics;
        for mu in [C::new(-0.6, 78.8), C::new(-0.05, 28.6)] {
            let psi = C::new(0.013, -0.004);
            let k = 700.0;
            let inv_res: Vec<[C; 2]> = (0..nh)
                .map(|j| {
                    let om = 2.0 * std::f64::consts::PI * (j + 1) as f64 * load.fp_hz;
                    [(C::new(0.0, om) - mu).inv(), (C::new(0.0, -om) - mu).inv()]
                })
                .collect();
            let y = |t: f64| {
                let ph: Vec<C> = (0..nh).map(|j| harmonic_phase(&load, j, t)).collect();
                particular_solution(
                    mu,
                    psi,
                    [C::new(0.0, 0.0); 2],
                    k,
                    &ph,
                    &inv_res,
                    0.0,
                    0.0,
                    0.0,
                )
            };
            for t in [0.0, 0.37, 1.9] {
                let e = 1e-5;
                let dy = (y(t + e) - y(t - e)) / (2.0 * e);
                let rhs = mu * y(t) + psi * k * load.harmonic_factor(t);
                assert!(
                    (dy - rhs).norm() < 1e-6 * rhs.norm(),
                    "μ {mu} t {t}: {dy} vs {rhs}"
                );
            }
        }
    }

    #[test]
    fn step_weights_are_the_integrals_they_stand_for() {
        let mu = TEST_MU;
        let (h, fp, nh) = (0.031, 2.2, 3);
        for &th in &THETAS {
            coord_weights_each(&mu, h, fp, nh, th, |i, cw| {
                let tol = |c: C| 1e-11 * (c.norm() + h);
                assert!((cw.e - (mu[i] * (h * th)).exp()).norm() < 1e-14);
                for j in 0..3 {
                    let w = weight_by_quadrature(mu[i], h, th, j, 0.0);
                    assert!((cw.w[j] - w).norm() < tol(w), "w {i} {j} θ {th}");
                    for k in 0..nh {
                        let om = 2.0 * std::f64::consts::PI * (k + 1) as f64 * fp;
                        let (hp, hm) = cw.harm[k];
                        let p = weight_by_quadrature(mu[i], h, th, j, om);
                        let m = weight_by_quadrature(mu[i], h, th, j, -om);
                        assert!((hp[j] - p).norm() < tol(p), "hp {i} {j} {k} θ {th}");
                        assert!((hm[j] - m).norm() < tol(m), "hm {i} {j} {k} θ {th}");
                    }
                }
            });
        }
    }

    #[test]
    fn exp_c_has_the_bits_of_complex_exp() {
        for &(re, im) in &[
            (0.0, 0.0),
            (-3.7, 0.0),
            (2.5, -0.0),
            (-800.0, 0.0),
            (0.3, 1.9),
            (0.0, -2.2),
        ] {
            let z = C::new(re, im);
            let (a, b) = (exp_c(z), z.exp());
            assert_eq!(
                (a.re.to_bits(), a.im.to_bits()),
                (b.re.to_bits(), b.im.to_bits()),
                "{z}"
            );
        }
    }

    #[test]
    fn phi_functions_series_and_closed_form_agree() {
        // Just inside the series' range, against the closed form (accurate there).
        for &(re, im) in &[(0.49, 0.0), (-0.3, 0.39), (0.0, -0.499), (0.1, 0.2)] {
            let z = C::new(re, im);
            let s = phi123(z);
            let p1 = (z.exp() - 1.0) / z;
            let p2 = (p1 - 1.0) / z;
            let p3 = (p2 - 0.5) / z;
            for (a, b) in s.iter().zip([p1, p2, p3]) {
                assert!((a - b).norm() < 1e-12 * b.norm(), "{z}: {a} vs {b}");
            }
        }
        let z0 = phi123(C::new(0.0, 0.0));
        assert_eq!(
            z0,
            [C::new(1.0, 0.0), C::new(0.5, 0.0), C::new(1.0 / 6.0, 0.0)]
        );
    }
}
