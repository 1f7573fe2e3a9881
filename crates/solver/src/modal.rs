//! Modal basis of the beam on end springs (docs/model.md §3).
//!
//! Euler–Bernoulli beam of span `L`, mass per length `m`, bending stiffness
//! `EI`, zero bending moment at both ends and a vertical spring at each end:
//!
//! ```text
//! EI·φ'''' = ω²·m·φ,  φ''(0) = φ''(L) = 0,
//! EI·φ'''(0) = −k_L·φ(0),   EI·φ'''(L) = +k_R·φ(L)
//! ```
//!
//! with `k ∈ [0, ∞]` (`f64::INFINITY` is a rigid end, φ = 0 there).
//!
//! # Method
//! Everything is done in the dimensionless coordinate ξ = x/L with the
//! eigenvalue parameter λ = βL (ω = β²·sqrt(EI/m)) and the dimensionless end
//! stiffness κ = k·L³/EI. Each end condition is written as the well-scaled
//! row `s·φ'''/λ³ ± t·φ = 0` with weights `s = λ³/(λ³+κ)`, `t = κ/(λ³+κ)`
//! (`s = 1, t = 0` free, `s = 0, t = 1` rigid), so no row overflows for any κ.
//!
//! * **Frequency function.** Eliminating the left end analytically (Krylov–
//!   Duncan functions S, T, U, V) gives
//!   `F(λ) = s_L s_R P_ff − (s_L t_R + t_L s_R) P_m + t_L t_R P_pp` with
//!   `P_ff = (1 − cosh λ cos λ)/2`, `P_m = (cosh λ sin λ − sinh λ cos λ)/2`,
//!   `P_pp = sin λ sinh λ`. For λ < 2 the reduced functions `P_ff/λ⁴`,
//!   `P_m/λ³`, `P_pp/λ²` are summed from their power series in λ⁴ (no
//!   cancellation near λ = 0, so the tiny roots of soft supports keep full
//!   relative precision); for λ ≥ 2, `2e^(−λ)·F` is evaluated from
//!   `e^(−λ)`, `cos λ`, `sin λ` (bounded, no overflow up to any λ).
//! * **Counting roots (Wittrick–Williams).** Taking the beam with
//!   moment-free ends as one element with the two end deflections as
//!   degrees of freedom, the number of eigenvalues below λ is
//!   `J(λ) = J₀(λ) + s{K(λ)}`: `J₀ = #{n ≥ 1 : nπ < λ}` counts the
//!   pinned–pinned eigenvalues (all element DOFs fixed) and `s{K}` the
//!   negative eigenvalues of the 2×2 dynamic stiffness
//!   `K = [[a + κ_L, b], [b, a + κ_R]]`, `a = −λ³ P_m/P_pp`,
//!   `a² − b² = λ⁶ P_ff/P_pp` (rigid ends remove their row). The signs of
//!   det K and of a diagonal entry follow from `F` and `t·P_pp − s·P_m`, so
//!   the count is exact and cheap. Every root is bracketed by bisecting on
//!   this count until the bracket holds exactly one root, then refined with
//!   Brent's method on `F`: no root can be missed or found twice, whatever κ.
//! * **Zero-frequency modes** are set analytically: both ends free gives
//!   heave and pitch; one free end gives the rotation about the other end.
//! * **Mode shapes.** For λ < 2, `φ = c_S S(βx) + c_T T(βx) + c_U U(βx) +
//!   c_V V(βx)` with the Krylov–Duncan functions summed from their (all
//!   positive) power series; for λ ≥ 2, the well-conditioned basis
//!   `cos βx, sin βx, e^(−βx), e^(−β(L−x))` (never cosh/sinh, which cancel
//!   catastrophically at βL ≈ 60). Coefficients come from the null vector of
//!   the scaled boundary matrix (largest cofactor row), the modal mass from
//!   closed-form Gram integrals (exponential basis) or 20-point
//!   Gauss–Legendre quadrature (series basis, where it is exact to rounding).
//!
//! # Sign convention
//! Each mode is normalized to unit modal mass, ∫ m φ_r² dx = 1, and signed so
//! that the left support carries a positive reaction: `φ_r(0) > 0`, or, for
//! a rigid left end, `φ_r'''(0) < 0` (equivalently `s_L·φ(0) − t_L·φ'''/β³ >
//! 0`). This quantity never vanishes for a mode with ω > 0 and any
//! k_L ∈ [0, ∞] (if it did, φ would be a multiple of T(βx), which cannot
//! satisfy φ''(L) = 0), so the sign is continuous in both k_L and k_R,
//! including k → 0 and k → ∞. Consequences: rigid–rigid modes are exactly
//! `+sqrt(2/(mL))·sin(rπx/L)`; the free–free pitch mode is
//! `sqrt(12/(mL³))·(L/2 − x)` (the negative of the expression written in
//! docs/model.md, which fixes the shape but not the sign); a free left end over a
//! stiff right end gives `sqrt(3/(mL³))·(L − x)`, a free right end gives
//! `sqrt(3/(mL³))·x`.
//!
//! # References
//! * W. H. Wittrick, F. W. Williams, "A general algorithm for computing
//!   natural frequencies of elastic structures", Q. J. Mech. Appl. Math. 24
//!   (1971) 263–284.
//! * R. P. Brent, *Algorithms for Minimization without Derivatives*,
//!   Prentice-Hall 1973, ch. 4 (zeroin).
//! * A. N. Krylov's functions S, T, U, V: e.g. S. Timoshenko, *Vibration
//!   Problems in Engineering*, §5.

use crate::error::SolverError;
use crate::model::Bridge;
use std::f64::consts::PI;
use std::sync::OnceLock;

/// κ = k·L³/EI below this is treated as an exactly free end: the two roots it
/// would give are below 1e-37 in λ, indistinguishable from zero.
const KAPPA_FREE: f64 = 1e-150;
/// λ below which series (Krylov) forms are used, above which the exponential forms.
const LAMBDA_SWITCH: f64 = 2.0;
/// Gauss–Legendre order used to normalize series-form modes.
const NORM_GAUSS_POINTS: usize = 20;

/// One end of the beam in dimensionless form.
#[derive(Debug, Clone, Copy, PartialEq)]
enum End {
    /// k = 0.
    Free,
    /// 0 < κ < ∞, κ = k·L³/EI.
    Spring(f64),
    /// k = ∞.
    Rigid,
}

impl End {
    fn from_stiffness(k_n_per_m: f64, scale_m3_per_n_m2: f64) -> End {
        if k_n_per_m == f64::INFINITY {
            return End::Rigid;
        }
        let kappa = k_n_per_m * scale_m3_per_n_m2;
        if kappa == f64::INFINITY {
            End::Rigid
        } else if kappa < KAPPA_FREE {
            End::Free
        } else {
            End::Spring(kappa)
        }
    }

    /// Row weights (s, t), s + t = 1, for λ³.
    #[inline]
    fn weights(self, lam3: f64) -> (f64, f64) {
        match self {
            End::Free => (1.0, 0.0),
            End::Rigid => (0.0, 1.0),
            End::Spring(k) => {
                let d = lam3 + k;
                (lam3 / d, k / d)
            }
        }
    }
}

/// How a mode shape is evaluated.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Repr {
    /// φ = c₀ + c₁·x (zero-frequency modes).
    Poly,
    /// Krylov–Duncan series in u = βx (λ < 2).
    Krylov,
    /// cos u, sin u, e^(−u), e^(−(λ−u)) with u = βx (λ ≥ 2).
    Exp,
}

/// One mode: representation and per-derivative-order coefficients.
#[derive(Debug, Clone)]
struct Mode {
    repr: Repr,
    /// β = λ/L, 1/m.
    beta_per_m: f64,
    /// e^(−βL).
    exp_neg_lambda: f64,
    /// `coef[n]` are the coefficients of the n-th x-derivative, normalization
    /// and βⁿ included, in the basis of `repr`.
    coef: [[f64; 4]; 4],
}

impl Mode {
    /// The four basis functions of `repr` at x (for `Poly`: 1 and x).
    #[inline]
    fn basis(&self, x_m: f64, length_m: f64) -> [f64; 4] {
        match self.repr {
            Repr::Poly => [1.0, x_m, 0.0, 0.0],
            Repr::Krylov => krylov(self.beta_per_m * x_m),
            Repr::Exp => {
                let u = self.beta_per_m * x_m;
                let (sn, cs) = u.sin_cos();
                let e1 = (-u).exp();
                let e2 = if e1 > 1e-290 {
                    self.exp_neg_lambda / e1
                } else {
                    (-(self.beta_per_m * (length_m - x_m))).exp()
                };
                [cs, sn, e1, e2]
            }
        }
    }

    /// Writes φ, φ', …, up to the `up_to`-th derivative at x into `out`.
    #[inline]
    fn eval_orders(&self, x_m: f64, length_m: f64, out: &mut [f64; 4], up_to: usize) {
        let b = self.basis(x_m, length_m);
        for (n, o) in out.iter_mut().enumerate().take(up_to + 1) {
            let c = &self.coef[n];
            *o = c[0] * b[0] + c[1] * b[1] + c[2] * b[2] + c[3] * b[3];
        }
    }

    /// The `order`-th x-derivative at x.
    #[inline]
    fn eval(&self, x_m: f64, length_m: f64, order: usize) -> f64 {
        let b = self.basis(x_m, length_m);
        let c = &self.coef[order];
        c[0] * b[0] + c[1] * b[1] + c[2] * b[2] + c[3] * b[3]
    }
}

/// Krylov–Duncan functions [S, T, U, V](u) = [(cosh+cos)/2, (sinh+sin)/2,
/// (cosh−cos)/2, (sinh−sin)/2], summed from their positive power series
/// (meant for 0 ≤ u ≲ 4). d/du: S→V, T→S, U→T, V→U.
#[inline]
fn krylov(u: f64) -> [f64; 4] {
    let mut out = [0.0; 4];
    let mut term = 1.0;
    let mut small = 0;
    let mut k = 0usize;
    while k < 80 {
        let j = k & 3;
        out[j] += term;
        k += 1;
        term *= u / k as f64;
        if term <= 1e-17 * out[k & 3] || term == 0.0 {
            small += 1;
            if small >= 4 && k >= 4 {
                break;
            }
        } else {
            small = 0;
        }
    }
    out
}

/// Reduced frequency functions for small λ:
/// [P_ff/λ⁴, P_m/λ³, P_pp/λ²] from their power series in λ⁴.
fn reduced_series(lam: f64) -> [f64; 3] {
    let z = lam.powi(4);
    // P_ff/λ⁴ = Σ_{n≥1} (−1)^{n+1} 4ⁿ z^{n−1} / (2·(4n)!)
    // P_m/λ³  = Σ_{n≥0} (−4)ⁿ·2 zⁿ / (4n+3)!
    // P_pp/λ² = Σ_{n≥0} (−1)ⁿ 2^{2n+1} zⁿ / (4n+2)!
    let mut pff = 0.0;
    let mut pm = 0.0;
    let mut ppp = 0.0;
    // term_ff_n = (−4z)^{n−1}·4/(2·(4n)!) ; iterate n = 1, 2, ...
    let mut tff = 4.0 / (2.0 * 24.0);
    let mut tm = 2.0 / 6.0;
    let mut tpp = 1.0;
    for n in 0..40usize {
        pff += tff;
        pm += tm;
        ppp += tpp;
        let nf = n as f64;
        // ff: index m = n+1 → m+1: multiply by −4z/((4m+1)(4m+2)(4m+3)(4m+4)), m = n+1
        let m = nf + 1.0;
        tff *= -4.0 * z / ((4.0 * m + 1.0) * (4.0 * m + 2.0) * (4.0 * m + 3.0) * (4.0 * m + 4.0));
        // m-series: (4n+3)! → (4n+7)!
        tm *=
            -4.0 * z / ((4.0 * nf + 4.0) * (4.0 * nf + 5.0) * (4.0 * nf + 6.0) * (4.0 * nf + 7.0));
        // pp-series: (4n+2)! → (4n+6)!
        tpp *=
            -4.0 * z / ((4.0 * nf + 3.0) * (4.0 * nf + 4.0) * (4.0 * nf + 5.0) * (4.0 * nf + 6.0));
        if tff.abs() <= 1e-18 * pff.abs()
            && tm.abs() <= 1e-18 * pm.abs()
            && tpp.abs() <= 1e-18 * ppp.abs()
        {
            break;
        }
    }
    [pff, pm, ppp]
}

/// Everything the root finder needs at one λ.
#[derive(Debug, Clone, Copy)]
struct FreqEval {
    /// F(λ) times a positive factor.
    f: f64,
    /// sign(P_pp) = sign(sin λ), ±1.
    pp_sign: f64,
    /// (t·P_pp − s·P_m) times a positive factor, left end.
    diag_left: f64,
    /// Same for the right end.
    diag_right: f64,
}

/// The two ends in dimensionless form.
#[derive(Debug, Clone, Copy)]
struct Problem {
    left: End,
    right: End,
}

impl Problem {
    fn free_ends(&self) -> usize {
        usize::from(self.left == End::Free) + usize::from(self.right == End::Free)
    }

    fn eval(&self, lam: f64) -> FreqEval {
        let lam3 = lam * lam * lam;
        let (sl, tl) = self.left.weights(lam3);
        let (sr, tr) = self.right.weights(lam3);
        let (pff, pm, ppp, pp_sign) = if lam < LAMBDA_SWITCH {
            // F/λ² with reduced functions: λ² p_ff, λ p_m, p_pp.
            let [a, b, c] = reduced_series(lam);
            (lam * lam * a, lam * b, c, 1.0)
        } else {
            // 2e^(−λ)·F.
            let e = (-lam).exp();
            let e2 = e * e;
            let (sn, cs) = lam.sin_cos();
            (
                e - 0.5 * (1.0 + e2) * cs,
                0.5 * ((1.0 + e2) * sn - (1.0 - e2) * cs),
                sn * (1.0 - e2),
                if sn < 0.0 { -1.0 } else { 1.0 },
            )
        };
        FreqEval {
            f: sl * sr * pff - (sl * tr + tl * sr) * pm + tl * tr * ppp,
            pp_sign,
            diag_left: tl * ppp - sl * pm,
            diag_right: tr * ppp - sr * pm,
        }
    }

    /// Frequency function (sign-changing at every eigenvalue, bounded).
    fn f(&self, lam: f64) -> f64 {
        self.eval(lam).f
    }

    /// Number of eigenvalues (zero-frequency modes included) with βL < λ, λ > 0.
    fn count_below(&self, lam: f64) -> usize {
        let ev = self.eval(lam);
        // J0 = #{n ≥ 1: nπ < λ}, made consistent with the computed sign of sin λ.
        let q = lam / PI;
        let mut i = q.floor();
        let expected = if (i as i64) % 2 == 0 { 1.0 } else { -1.0 };
        if expected != ev.pp_sign {
            if q - i < 0.5 {
                i -= 1.0;
            } else {
                i += 1.0;
            }
        }
        let j0 = i.max(0.0) as usize;
        let sp = ev.pp_sign;
        let neg = match (self.left, self.right) {
            (End::Rigid, End::Rigid) => 0,
            (End::Rigid, _) => usize::from(sp * ev.diag_right < 0.0),
            (_, End::Rigid) => usize::from(sp * ev.diag_left < 0.0),
            _ => {
                let det = sp * ev.f;
                let diag = sp
                    * if ev.diag_left.abs() >= ev.diag_right.abs() {
                        ev.diag_left
                    } else {
                        ev.diag_right
                    };
                if det < 0.0 {
                    1
                } else if det > 0.0 {
                    if diag < 0.0 {
                        2
                    } else {
                        0
                    }
                } else {
                    usize::from(diag < 0.0)
                }
            }
        };
        j0 + neg
    }
}

/// Gauss–Legendre nodes and weights on [0, 1], `n` points (Newton on Pₙ).
fn gauss_legendre_unit(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pnm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        x[i] = 0.5 * (1.0 - z);
        x[n - 1 - i] = 0.5 * (1.0 + z);
        w[i] = 0.5 * wi;
        w[n - 1 - i] = 0.5 * wi;
    }
    (x, w)
}

fn norm_rule() -> &'static (Vec<f64>, Vec<f64>) {
    static RULE: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    RULE.get_or_init(|| gauss_legendre_unit(NORM_GAUSS_POINTS))
}

fn det3(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Null vector of a rank-3 4×4 matrix: the cofactor row of largest norm.
fn null_vector4(m: &[[f64; 4]; 4]) -> [f64; 4] {
    let mut best = [0.0; 4];
    let mut best_norm = -1.0;
    for del in 0..4 {
        let rows: Vec<usize> = (0..4).filter(|&r| r != del).collect();
        let mut v = [0.0; 4];
        for (j, vj) in v.iter_mut().enumerate() {
            let cols: Vec<usize> = (0..4).filter(|&c| c != j).collect();
            let mut minor = [[0.0; 3]; 3];
            for (a, &r) in rows.iter().enumerate() {
                for (b, &c) in cols.iter().enumerate() {
                    minor[a][b] = m[r][c];
                }
            }
            let sign = if (del + j) % 2 == 0 { 1.0 } else { -1.0 };
            *vj = sign * det3(minor);
        }
        let norm: f64 = v.iter().map(|x| x * x).sum();
        if norm > best_norm {
            best_norm = norm;
            best = v;
        }
    }
    best
}

/// Builds a normalized, signed flexural mode for the root λ.
fn flexural_mode(p: &Problem, lam: f64, bridge: &Bridge) -> Result<Mode, ()> {
    flexural_mode_in(p, lam, bridge, lam < LAMBDA_SWITCH)
}

/// As [`flexural_mode`], in the series (`series = true`) or exponential basis.
fn flexural_mode_in(p: &Problem, lam: f64, bridge: &Bridge, series: bool) -> Result<Mode, ()> {
    let length_m = bridge.length_m;
    let mass = bridge.mass_per_length_kg_per_m;
    let lam3 = lam * lam * lam;
    let (sl, tl) = p.left.weights(lam3);
    let (sr, tr) = p.right.weights(lam3);
    let beta = lam / length_m;
    let e = (-lam).exp();
    let (repr, mut base) = if series {
        // φ = α(s_L S − t_L V) + β_T T satisfies the left end; right end rows at u = λ.
        let [s, t, u, v] = krylov(lam);
        let f1pp = sl * u - tl * t;
        let f2pp = v;
        let f1ppp = sl * t - tl * s;
        let f1 = sl * s - tl * v;
        let g1 = sr * f1ppp - tr * f1;
        let g2 = sr * u - tr * t;
        let (alpha, beta_t) = if f1pp * f1pp + f2pp * f2pp >= g1 * g1 + g2 * g2 {
            (f2pp, -f1pp)
        } else {
            (g2, -g1)
        };
        let sign = if alpha < 0.0 { -1.0 } else { 1.0 };
        (
            Repr::Krylov,
            [sign * alpha * sl, sign * beta_t, 0.0, -sign * alpha * tl],
        )
    } else {
        let (sn, cs) = lam.sin_cos();
        let m = [
            [-1.0, 0.0, 1.0, e],
            [tl, -sl, tl - sl, e],
            [-cs, -sn, e, 1.0],
            [sr * sn - tr * cs, -(sr * cs + tr * sn), -e, sr - tr],
        ];
        let v = null_vector4(&m);
        // α ∝ s_L φ(0) − t_L φ'''(0)/λ³ must be positive.
        let phi0 = v[0] + v[2] + v[3] * e;
        let phi3 = -v[1] - v[2] + v[3] * e;
        let sign = if sl * phi0 - tl * phi3 < 0.0 {
            -1.0
        } else {
            1.0
        };
        (
            Repr::Exp,
            [sign * v[0], sign * v[1], sign * v[2], sign * v[3]],
        )
    };
    // ∫₀¹ φ(ξ)² dξ.
    let integral = match repr {
        Repr::Krylov => {
            let (xs, ws) = norm_rule();
            xs.iter()
                .zip(ws)
                .map(|(&xi, &wi)| {
                    let b = krylov(lam * xi);
                    let phi = base[0] * b[0] + base[1] * b[1] + base[2] * b[2] + base[3] * b[3];
                    wi * phi * phi
                })
                .sum::<f64>()
        }
        _ => {
            let (sn, cs) = lam.sin_cos();
            let one_m_e2 = -(-2.0 * lam).exp_m1();
            let il = 1.0 / lam;
            // Gram matrix of [cos, sin, e1, e2] over ξ ∈ [0, 1].
            let g_cc = 0.5 + (2.0 * lam).sin() * 0.25 * il;
            let g_ss = 0.5 - (2.0 * lam).sin() * 0.25 * il;
            let g_cs = sn * sn * 0.5 * il;
            let g_11 = one_m_e2 * 0.5 * il;
            let g_22 = g_11;
            let g_12 = e;
            let g_c1 = 0.5 * il * (e * (sn - cs) + 1.0);
            let g_s1 = 0.5 * il * (1.0 - e * (sn + cs));
            let g_c2 = 0.5 * il * (sn + cs - e);
            let g_s2 = 0.5 * il * (sn - cs + e);
            let [a, b, c, d] = base;
            a * a * g_cc
                + b * b * g_ss
                + c * c * g_11
                + d * d * g_22
                + 2.0
                    * (a * b * g_cs
                        + a * c * g_c1
                        + a * d * g_c2
                        + b * c * g_s1
                        + b * d * g_s2
                        + c * d * g_12)
        }
    };
    if !(integral.is_finite() && integral > 0.0) {
        return Err(());
    }
    let scale = 1.0 / (mass * length_m * integral).sqrt();
    for c in base.iter_mut() {
        *c *= scale;
    }
    let mut coef = [[0.0; 4]; 4];
    coef[0] = base;
    for n in 1..4 {
        let p = coef[n - 1];
        coef[n] = match repr {
            Repr::Krylov => [p[1] * beta, p[2] * beta, p[3] * beta, p[0] * beta],
            _ => [p[1] * beta, -p[0] * beta, -p[2] * beta, p[3] * beta],
        };
    }
    if coef.iter().flatten().any(|c| !c.is_finite()) {
        return Err(());
    }
    Ok(Mode {
        repr,
        beta_per_m: beta,
        exp_neg_lambda: e,
        coef,
    })
}

fn poly_mode(c0: f64, c1: f64) -> Mode {
    let mut coef = [[0.0; 4]; 4];
    coef[0] = [c0, c1, 0.0, 0.0];
    coef[1] = [c1, 0.0, 0.0, 0.0];
    Mode {
        repr: Repr::Poly,
        beta_per_m: 0.0,
        exp_neg_lambda: 1.0,
        coef,
    }
}

/// Mode shapes and natural frequencies of the deck on end springs k_L, k_R,
/// normalized to unit modal mass (∫ m φ_r² dx = 1).
///
/// See the module documentation for the method and the sign convention.
#[derive(Debug, Clone)]
pub struct ModalBasis {
    omega: Vec<f64>,
    beta_l: Vec<f64>,
    modes: Vec<Mode>,
    length_m: f64,
}

fn check_positive(name: &str, value: f64) -> Result<(), SolverError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SolverError::InvalidInput {
            name: name.to_string(),
            value,
            allowed: "finite and > 0".to_string(),
        })
    }
}

impl ModalBasis {
    /// Computes the first `modes` modes. `k_left_n_per_m`/`k_right_n_per_m` in [0, ∞]; `f64::INFINITY` is a rigid end.
    pub fn new(
        bridge: &Bridge,
        k_left_n_per_m: f64,
        k_right_n_per_m: f64,
        modes: usize,
    ) -> Result<ModalBasis, SolverError> {
        check_positive("bridge.length_m", bridge.length_m)?;
        check_positive(
            "bridge.mass_per_length_kg_per_m",
            bridge.mass_per_length_kg_per_m,
        )?;
        check_positive(
            "bridge.bending_stiffness_n_m2",
            bridge.bending_stiffness_n_m2,
        )?;
        for (name, k) in [
            ("k_left_n_per_m", k_left_n_per_m),
            ("k_right_n_per_m", k_right_n_per_m),
        ] {
            if k.is_nan() || k < 0.0 {
                return Err(SolverError::InvalidInput {
                    name: name.to_string(),
                    value: k,
                    allowed: "0 ≤ k ≤ ∞ (N/m)".to_string(),
                });
            }
        }
        let length_m = bridge.length_m;
        let mass = bridge.mass_per_length_kg_per_m;
        let ei = bridge.bending_stiffness_n_m2;
        let scale = length_m.powi(3) / ei;
        let p = Problem {
            left: End::from_stiffness(k_left_n_per_m, scale),
            right: End::from_stiffness(k_right_n_per_m, scale),
        };
        let roots_err = |found: usize| SolverError::ModalRoots {
            found,
            wanted: modes,
            k_left_n_per_m,
            k_right_n_per_m,
        };
        let mut out_modes: Vec<Mode> = Vec::with_capacity(modes);
        let mut lambdas: Vec<f64> = Vec::with_capacity(modes);

        // Zero-frequency (rigid-body) modes.
        let z = p.free_ends();
        let ml = mass * length_m;
        let ml3 = ml * length_m * length_m;
        let rigid: Vec<Mode> = match (p.left, p.right) {
            (End::Free, End::Free) => {
                let c = (12.0 / ml3).sqrt();
                vec![
                    poly_mode(1.0 / ml.sqrt(), 0.0),
                    poly_mode(c * length_m / 2.0, -c),
                ]
            }
            (End::Free, _) => {
                let c = (3.0 / ml3).sqrt();
                vec![poly_mode(c * length_m, -c)]
            }
            (_, End::Free) => vec![poly_mode(0.0, (3.0 / ml3).sqrt())],
            _ => vec![],
        };
        for m in rigid.into_iter().take(modes) {
            out_modes.push(m);
            lambdas.push(0.0);
        }

        if modes > z {
            // Lower end of the first bracket: count(lo) must equal z.
            let mut lo = 1.0_f64;
            let mut guard = 0;
            while p.count_below(lo) > z {
                lo *= 0.125;
                guard += 1;
                if guard > 400 || lo == 0.0 {
                    return Err(roots_err(lambdas.len()));
                }
            }
            for r in z..modes {
                let target = r + 1;
                let lam = if let (End::Rigid, End::Rigid) = (p.left, p.right) {
                    target as f64 * PI
                } else {
                    let mut hi = target as f64 * PI + 0.5;
                    let mut c_hi = p.count_below(hi);
                    let mut it = 0;
                    while c_hi > target {
                        let mid = if hi > 4.0 * lo {
                            (lo * hi).sqrt()
                        } else {
                            0.5 * (lo + hi)
                        };
                        let cm = p.count_below(mid);
                        if cm >= target {
                            hi = mid;
                            c_hi = cm;
                        } else {
                            lo = mid;
                        }
                        it += 1;
                        if it > 300 {
                            return Err(roots_err(lambdas.len()));
                        }
                    }
                    if c_hi != target {
                        return Err(roots_err(lambdas.len()));
                    }
                    let (flo, fhi) = (p.f(lo), p.f(hi));
                    let root = if flo * fhi < 0.0 {
                        crate::support::brent(|l| p.f(l), lo, hi, flo, fhi, 0.0)
                    } else {
                        // Sign lost to rounding right at an end: bisect on the exact count.
                        let (mut a, mut b) = (lo, hi);
                        for _ in 0..200 {
                            let mid = 0.5 * (a + b);
                            if mid <= a || mid >= b {
                                break;
                            }
                            if p.count_below(mid) >= target {
                                b = mid;
                            } else {
                                a = mid;
                            }
                        }
                        0.5 * (a + b)
                    };
                    lo = hi;
                    root
                };
                let mode = flexural_mode(&p, lam, bridge).map_err(|_| roots_err(lambdas.len()))?;
                out_modes.push(mode);
                lambdas.push(lam);
            }
        }
        let wave = (ei / mass).sqrt() / (length_m * length_m);
        let omega: Vec<f64> = lambdas.iter().map(|l| l * l * wave).collect();
        if omega.iter().any(|w| !w.is_finite()) || omega.windows(2).any(|w| w[1] < w[0]) {
            return Err(roots_err(0));
        }
        Ok(ModalBasis {
            omega,
            beta_l: lambdas,
            modes: out_modes,
            length_m,
        })
    }
    /// Number of modes N.
    pub fn len(&self) -> usize {
        self.omega.len()
    }
    /// True when there are no modes.
    pub fn is_empty(&self) -> bool {
        self.omega.is_empty()
    }
    /// Circular natural frequencies ω_r, rad/s, ascending.
    pub fn omega_rad_s(&self) -> &[f64] {
        &self.omega
    }
    /// Dimensionless eigenvalue parameters β_r·L (ω_r = β_r²·sqrt(EI/m)), ascending; 0 for rigid-body modes.
    pub fn beta_l(&self) -> &[f64] {
        &self.beta_l
    }
    /// Natural frequencies f_r = ω_r/2π, Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.omega
            .iter()
            .map(|w| w / (2.0 * std::f64::consts::PI))
            .collect()
    }
    /// φ_r(x) for every mode r, written to `out` (length N). Unit: 1/sqrt(kg).
    ///
    /// `x_m` is clamped to [0, L]. No allocation.
    pub fn shapes_at(&self, x_m: f64, out: &mut [f64]) {
        self.derivatives_at(x_m, 0, out);
    }
    /// The `order`-th x-derivative (0..=3) of φ_r at x for every mode.
    ///
    /// Unit: 1/(sqrt(kg)·m^order). `x_m` is clamped to [0, L]; orders above 3
    /// panic. No allocation.
    pub fn derivatives_at(&self, x_m: f64, order: u32, out: &mut [f64]) {
        assert!(order <= 3, "derivative order {order} > 3");
        assert!(
            out.len() >= self.modes.len(),
            "output slice shorter than the number of modes"
        );
        let x = x_m.clamp(0.0, self.length_m);
        for (o, m) in out.iter_mut().zip(&self.modes) {
            *o = m.eval(x, self.length_m, order as usize);
        }
    }
    /// φ_r, φ_r' and φ_r'' at x for every mode, from one evaluation of each mode's basis
    /// functions: the bits of [`shapes_at`](Self::shapes_at) and two
    /// [`derivatives_at`](Self::derivatives_at) calls at a third of their cost (the
    /// convective load model needs all three at every evaluation). `x_m` is clamped to
    /// [0, L]. No allocation.
    pub fn shapes_and_derivatives_at(
        &self,
        x_m: f64,
        phi: &mut [f64],
        dphi: &mut [f64],
        ddphi: &mut [f64],
    ) {
        let n = self.modes.len();
        assert!(
            phi.len() >= n && dphi.len() >= n && ddphi.len() >= n,
            "output slice shorter than the number of modes"
        );
        let x = x_m.clamp(0.0, self.length_m);
        for (r, m) in self.modes.iter().enumerate() {
            let mut o = [0.0; 4];
            m.eval_orders(x, self.length_m, &mut o, 2);
            (phi[r], dphi[r], ddphi[r]) = (o[0], o[1], o[2]);
        }
    }
    /// φ_r, φ_r', φ_r'', φ_r''' at x for every mode: `out[r] = [φ, φ', φ'', φ''']`.
    ///
    /// Cheaper than four `derivatives_at` calls (the basis functions are
    /// evaluated once). `x_m` is clamped to [0, L]. No allocation.
    pub fn all_derivatives_at(&self, x_m: f64, out: &mut [[f64; 4]]) {
        assert!(
            out.len() >= self.modes.len(),
            "output slice shorter than the number of modes"
        );
        let x = x_m.clamp(0.0, self.length_m);
        for (o, m) in out.iter_mut().zip(&self.modes) {
            m.eval_orders(x, self.length_m, o, 3);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn bridge() -> Bridge {
        Bridge::default()
    }

    fn basis(k_l: f64, k_r: f64, n: usize) -> ModalBasis {
        ModalBasis::new(&bridge(), k_l, k_r, n).expect("modal basis")
    }

    /// Gauss–Legendre rule on [0, L].
    fn rule(n: usize) -> (Vec<f64>, Vec<f64>) {
        let l = bridge().length_m;
        let (x, w) = gauss_legendre_unit(n);
        (
            x.iter().map(|x| x * l).collect(),
            w.iter().map(|w| w * l).collect(),
        )
    }

    /// Values of every mode's `order`-th derivative at the points `xs`: `[point][mode]`.
    fn table(b: &ModalBasis, xs: &[f64], order: u32) -> Vec<Vec<f64>> {
        xs.iter()
            .map(|&x| {
                let mut out = vec![0.0; b.len()];
                b.derivatives_at(x, order, &mut out);
                out
            })
            .collect()
    }

    /// ODE, boundary conditions, normalization, mass and stiffness orthogonality.
    fn check_basis(b: &ModalBasis, k_l: f64, k_r: f64, tol_orth: f64) {
        let br = bridge();
        let (l, m, ei) = (
            br.length_m,
            br.mass_per_length_kg_per_m,
            br.bending_stiffness_n_m2,
        );
        let n = b.len();
        let w = b.omega_rad_s();
        let grid: Vec<f64> = (0..=200).map(|i| l * i as f64 / 200.0).collect();
        let phi = table(b, &grid, 0);
        let d3 = table(b, &grid, 3);
        for r in 0..n {
            let max_phi = phi.iter().map(|p| p[r].abs()).fold(0.0, f64::max);
            let max_d3 = d3.iter().map(|p| p[r].abs()).fold(0.0, f64::max) * ei;
            let d2 = table(b, &grid, 2);
            let max_d2 = d2.iter().map(|p| p[r].abs()).fold(0.0, f64::max);
            // ODE: EI φ'''' = ω² m φ, φ'''' from a 5-point difference of φ'''.
            let beta = b.beta_l()[r] / l;
            let h = if beta > 0.0 {
                (0.01 / beta).min(0.01 * l)
            } else {
                0.01 * l
            };
            let ode_scale = w[r] * w[r] * m * max_phi + 1e-300;
            for i in 1..20 {
                let x = l * i as f64 / 20.0;
                let f = |x: f64| {
                    let mut o = vec![0.0; n];
                    b.derivatives_at(x, 3, &mut o);
                    o[r]
                };
                let d4 = (f(x - 2.0 * h) - 8.0 * f(x - h) + 8.0 * f(x + h) - f(x + 2.0 * h))
                    / (12.0 * h);
                let mut p = vec![0.0; n];
                b.shapes_at(x, &mut p);
                let res = ei * d4 - w[r] * w[r] * m * p[r];
                if w[r] > 0.0 {
                    assert!(
                        res.abs() < 1e-8 * ode_scale,
                        "ODE mode {r} x {x}: {res} vs {ode_scale}"
                    );
                } else {
                    assert!(
                        (ei * d4).abs() < 1e-8 * (max_d3 / l + 1e-12),
                        "rigid mode {r} bends"
                    );
                }
            }
            // Boundary conditions.
            let last = grid.len() - 1;
            assert!(
                d2[0][r].abs() <= 1e-8 * max_d2 + 1e-14 * max_phi / (l * l),
                "φ''(0) mode {r}"
            );
            assert!(
                d2[last][r].abs() <= 1e-8 * max_d2 + 1e-14 * max_phi / (l * l),
                "φ''(L) mode {r}"
            );
            for (k, p0, t0, sign) in [
                (k_l, phi[0][r], d3[0][r], 1.0),
                (k_r, phi[last][r], d3[last][r], -1.0),
            ] {
                if k.is_infinite() {
                    assert!(p0.abs() <= 1e-12 * max_phi, "rigid end φ = {p0} mode {r}");
                } else {
                    let res = ei * t0 + sign * k * p0;
                    // φ at the end is a sum of O(max|φ|) terms, so k·φ carries k·ε·max|φ| of
                    // rounding: the floor for near-rigid springs.
                    let scale =
                        (ei * t0).abs() + (k * p0).abs() + max_d3 + 1e-6 * k * max_phi + 1e-300;
                    assert!(
                        res.abs() <= 1e-8 * scale,
                        "shear BC mode {r}: {res} vs {scale}"
                    );
                }
            }
        }
        // Normalization and orthogonality by Gauss–Legendre quadrature.
        let (xq, wq) = rule(240);
        let pq = table(b, &xq, 0);
        let cq = table(b, &xq, 2);
        let mut pl = vec![0.0; n];
        let mut pr = vec![0.0; n];
        b.shapes_at(0.0, &mut pl);
        b.shapes_at(l, &mut pr);
        for r in 0..n {
            for s in 0..n {
                let mass: f64 = (0..xq.len()).map(|i| wq[i] * m * pq[i][r] * pq[i][s]).sum();
                let expect = if r == s { 1.0 } else { 0.0 };
                let tol = if r == s { 1e-10 } else { tol_orth };
                assert!((mass - expect).abs() < tol, "mass ({r},{s}) = {mass}");
                let mut stiff: f64 = (0..xq.len())
                    .map(|i| wq[i] * ei * cq[i][r] * cq[i][s])
                    .sum();
                if k_l.is_finite() {
                    stiff += k_l * pl[r] * pl[s];
                }
                if k_r.is_finite() {
                    stiff += k_r * pr[r] * pr[s];
                }
                let expect = if r == s { w[r] * w[r] } else { 0.0 };
                let scale = (w[r] * w[s]).max(w[r] * w[r]).max(w[s] * w[s]).max(1e-6);
                assert!(
                    (stiff - expect).abs() < tol_orth.max(1e-10) * scale,
                    "stiffness ({r},{s}) = {stiff} vs {expect}"
                );
            }
        }
    }

    const REFERENCE: [(f64, [f64; 4]); 6] = [
        (f64::INFINITY, [2.006688, 8.026754, 18.060196, 32.107015]),
        (1.0e7, [1.857987, 5.923196, 10.098985, 15.935944]),
        (490.5e3, [0.906967, 1.702220, 4.979784, 12.699231]),
        (1.0e5, [0.441157, 0.777424, 4.637854, 12.571702]),
        (1.0e4, [0.142062, 0.246490, 4.557845, 12.542554]),
        (0.0, [0.0, 0.0, 4.548938, 12.539321]),
    ];

    #[test]
    fn modal_reference_frequencies() {
        for (k, f_ref) in REFERENCE {
            let f = basis(k, k, 4).frequencies_hz();
            for r in 0..4 {
                assert!(
                    (f[r] - f_ref[r]).abs() <= 6e-7,
                    "k = {k}: f{} = {} vs {}",
                    r + 1,
                    f[r],
                    f_ref[r]
                );
            }
        }
    }

    #[test]
    fn modal_reference_cases_satisfy_ode_bcs_and_orthogonality() {
        for (k, _) in REFERENCE {
            check_basis(&basis(k, k, 6), k, k, 1e-10);
        }
    }

    #[test]
    fn modal_rigid_body_modes_free_free() {
        let br = bridge();
        let (l, m) = (br.length_m, br.mass_per_length_kg_per_m);
        let b = basis(0.0, 0.0, 4);
        assert_eq!(b.omega_rad_s()[0], 0.0);
        assert_eq!(b.omega_rad_s()[1], 0.0);
        assert!(b.omega_rad_s()[2] > 1.0);
        let mut p = vec![0.0; 4];
        let mut d = vec![0.0; 4];
        for i in 0..=10 {
            let x = l * i as f64 / 10.0;
            b.shapes_at(x, &mut p);
            assert_relative_eq!(p[0], 1.0 / (m * l).sqrt(), max_relative = 1e-14);
            // Sign convention: φ(0) > 0, i.e. the negative of docs/model.md's (x − L/2).
            let pitch = (12.0 / (m * l.powi(3))).sqrt() * (x - l / 2.0);
            assert!((p[1] + pitch).abs() < 1e-15, "pitch at {x}");
            b.derivatives_at(x, 1, &mut d);
            assert_eq!(d[0], 0.0);
            assert_relative_eq!(d[1], -(12.0 / (m * l.powi(3))).sqrt(), max_relative = 1e-14);
            b.derivatives_at(x, 2, &mut d);
            assert_eq!((d[0], d[1]), (0.0, 0.0));
        }
    }

    #[test]
    fn modal_one_free_end_has_one_rotation_mode() {
        let br = bridge();
        let (l, m) = (br.length_m, br.mass_per_length_kg_per_m);
        let c = (3.0 / (m * l.powi(3))).sqrt();
        for (k_l, k_r) in [
            (0.0, 1e6),
            (0.0, f64::INFINITY),
            (1e6, 0.0),
            (f64::INFINITY, 0.0),
            (0.0, 1e-2),
        ] {
            let b = basis(k_l, k_r, 5);
            assert_eq!(b.omega_rad_s()[0], 0.0);
            assert!(
                b.omega_rad_s()[1] > 0.0,
                "{k_l}/{k_r}: second mode must be nonzero"
            );
            let mut p = vec![0.0; 5];
            b.shapes_at(0.3 * l, &mut p);
            let expect = if k_l == 0.0 { c * 0.7 * l } else { c * 0.3 * l };
            assert_relative_eq!(p[0], expect, max_relative = 1e-14);
            check_basis(&b, k_l, k_r, 1e-10);
        }
        // Free–pinned: tan λ = tanh λ, λ₁ = 3.926602312047919.
        let b = basis(0.0, f64::INFINITY, 2);
        assert_relative_eq!(b.beta_l()[1], 3.926602312047919, max_relative = 1e-14);
    }

    #[test]
    fn modal_rigid_ends_are_sine_modes() {
        let br = bridge();
        let (l, m, ei) = (
            br.length_m,
            br.mass_per_length_kg_per_m,
            br.bending_stiffness_n_m2,
        );
        let b = basis(f64::INFINITY, f64::INFINITY, 20);
        let mut p = vec![0.0; 20];
        for r in 0..20 {
            let lam = (r + 1) as f64 * PI;
            assert_relative_eq!(
                b.omega_rad_s()[r],
                (lam / l).powi(2) * (ei / m).sqrt(),
                max_relative = 1e-15
            );
        }
        for i in 0..=40 {
            let x = l * i as f64 / 40.0;
            b.shapes_at(x, &mut p);
            for (r, pr) in p.iter().enumerate() {
                let s = (2.0 / (m * l)).sqrt() * ((r + 1) as f64 * PI * x / l).sin();
                assert!(
                    (pr - s).abs() < 1e-12 * (2.0 / (m * l)).sqrt(),
                    "mode {r} at {x}: {pr} vs {s}"
                );
            }
        }
        check_basis(&b, f64::INFINITY, f64::INFINITY, 1e-9);
    }

    #[test]
    fn modal_asymmetric_ends() {
        for (k_l, k_r) in [
            (f64::INFINITY, 1e6),
            (1e6, f64::INFINITY),
            (1e5, 1e7),
            (1e4, 490.5e3),
            (1e-3, 1e8),
            (1e12, 1.0),
        ] {
            let b = basis(k_l, k_r, 8);
            let w = b.omega_rad_s();
            assert!(
                w[0] > 0.0 && w.windows(2).all(|p| p[1] > p[0] * (1.0 + 1e-9)),
                "{k_l}/{k_r}: {w:?}"
            );
            check_basis(&b, k_l, k_r, 1e-10);
        }
        // Mirror symmetry: swapping the ends keeps the frequencies, mirrors the shapes (up to sign).
        let a = basis(1e5, 1e7, 6);
        let b = basis(1e7, 1e5, 6);
        let l = bridge().length_m;
        let (mut pa, mut pb) = (vec![0.0; 6], vec![0.0; 6]);
        for r in 0..6 {
            assert_relative_eq!(a.omega_rad_s()[r], b.omega_rad_s()[r], max_relative = 1e-12);
        }
        for x in [0.0, 7.0, 21.0, 33.3] {
            a.shapes_at(x, &mut pa);
            b.shapes_at(l - x, &mut pb);
            for r in 0..6 {
                assert!(
                    (pa[r].abs() - pb[r].abs()).abs() < 1e-10 * 0.01,
                    "mirror mode {r}"
                );
            }
        }
    }

    #[test]
    fn modal_very_small_k_gives_two_tiny_roots_then_free_free() {
        let br = bridge();
        let ml = br.mass_per_length_kg_per_m * br.length_m;
        for k in [1e-3, 1.0] {
            let b = basis(k, k, 4);
            let w = b.omega_rad_s();
            // Rigid-body limits: heave ω² = 2k/(mL), pitch ω² = 6k/(mL).
            assert!(w[0] > 0.0 && w[1] > w[0]);
            assert_relative_eq!(w[0], (2.0 * k / ml).sqrt(), max_relative = 1e-6);
            assert_relative_eq!(w[1], (6.0 * k / ml).sqrt(), max_relative = 1e-6);
            let f = b.frequencies_hz();
            let ff = basis(0.0, 0.0, 4).frequencies_hz();
            assert!((f[2] - 4.548938).abs() < 6e-7, "{f:?}");
            assert_relative_eq!(f[2], ff[2], max_relative = 1e-6);
            assert_relative_eq!(f[3], ff[3], max_relative = 1e-6);
            assert!(f[2] > ff[2] && f[3] > ff[3]);
            check_basis(&b, k, k, 1e-10);
        }
        // Continuous as k → 0: the shapes converge to heave and pitch.
        let b = basis(1e-6, 1e-6, 2);
        let mut p = vec![0.0; 2];
        let l = br.length_m;
        b.shapes_at(0.2 * l, &mut p);
        assert_relative_eq!(p[0], 1.0 / ml.sqrt(), max_relative = 1e-9);
        assert_relative_eq!(
            p[1],
            (12.0 / (ml * l * l)).sqrt() * 0.3 * l,
            max_relative = 1e-9
        );
        // Below the documented threshold the end is exactly free.
        let b = basis(1e-160, 1e-160, 3);
        assert_eq!(&b.omega_rad_s()[..2], &[0.0, 0.0]);
    }

    #[test]
    fn modal_twenty_modes_well_conditioned() {
        for (k_l, k_r) in [
            (490.5e3, 490.5e3),
            (0.0, 0.0),
            (1e-3, 1e-3),
            (f64::INFINITY, 1e4),
            (1e12, 1e12),
            (0.0, 1e7),
        ] {
            let b = basis(k_l, k_r, 20);
            let w = b.omega_rad_s();
            assert_eq!(w.len(), 20);
            assert!(w.iter().all(|w| w.is_finite()));
            assert!(w.windows(2).all(|p| p[1] >= p[0]));
            let positive: Vec<f64> = w.iter().copied().filter(|w| *w > 0.0).collect();
            assert!(
                positive.windows(2).all(|p| p[1] > p[0] * 1.01),
                "{k_l}/{k_r}: {w:?}"
            );
            assert!(b.beta_l()[19] > 55.0 && b.beta_l()[19] < 20.0 * PI + 1e-9);
            check_basis(&b, k_l, k_r, 1e-8);
        }
    }

    #[test]
    fn modal_sign_convention_continuous_over_k() {
        let l = bridge().length_m;
        let xs: Vec<f64> = (0..=8).map(|i| l * i as f64 / 8.0).collect();
        let mut prev: Option<Vec<Vec<f64>>> = None;
        for i in 0..=600 {
            let k = 10f64.powf(-3.0 + 15.0 * i as f64 / 600.0);
            let b = basis(k, 3.0 * k, 6);
            let t = table(&b, &xs, 0);
            if let Some(p) = &prev {
                for r in 0..6 {
                    let max = t.iter().map(|v| v[r].abs()).fold(0.0, f64::max);
                    for j in 0..xs.len() {
                        assert!(
                            (t[j][r] - p[j][r]).abs() < 0.25 * max,
                            "jump in mode {r} at k = {k}"
                        );
                    }
                }
            }
            prev = Some(t);
        }
    }

    fn pinned_limit(r: usize) -> f64 {
        let br = bridge();
        ((r + 1) as f64 * PI / br.length_m).powi(2)
            * (br.bending_stiffness_n_m2 / br.mass_per_length_kg_per_m).sqrt()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn modal_frequencies_monotone_and_bounded(lg in -3.0f64..12.0, dl in 0.0f64..2.0, ratio in -2.0f64..2.0) {
            let k1 = 10f64.powf(lg);
            let k2 = 10f64.powf(lg + dl);
            let kr = 10f64.powf(lg + ratio);
            let free = basis(0.0, 0.0, 6);
            let a = basis(k1, k1, 6);
            let b = basis(k2, k2, 6);
            let c = basis(k1, kr, 6);
            let d = basis(k2, kr, 6);
            for r in 0..6 {
                let (wf, wa, wb) = (free.omega_rad_s()[r], a.omega_rad_s()[r], b.omega_rad_s()[r]);
                prop_assert!(wa <= wb * (1.0 + 1e-12), "mode {} not monotone: {} > {}", r, wa, wb);
                prop_assert!(wf <= wa * (1.0 + 1e-12) && wa <= pinned_limit(r) * (1.0 + 1e-12));
                let (wc, wd) = (c.omega_rad_s()[r], d.omega_rad_s()[r]);
                prop_assert!(wc <= wd * (1.0 + 1e-12), "asymmetric mode {} not monotone in k_L", r);
                prop_assert!(wf <= wc * (1.0 + 1e-12) && wc <= pinned_limit(r) * (1.0 + 1e-12));
            }
        }

        #[test]
        fn modal_random_ends_satisfy_bcs(lgl in -3.0f64..12.0, lgr in -3.0f64..12.0) {
            let (k_l, k_r) = (10f64.powf(lgl), 10f64.powf(lgr));
            let b = basis(k_l, k_r, 6);
            check_basis(&b, k_l, k_r, 1e-10);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        #[test]
        fn modal_random_ends_twenty_modes(lgl in -3.0f64..12.0, lgr in -3.0f64..12.0, free in 0usize..4) {
            // Also exercise exactly free or rigid ends against a spring at the other end.
            let k_l = match free { 1 => 0.0, 2 => f64::INFINITY, _ => 10f64.powf(lgl) };
            let k_r = 10f64.powf(lgr);
            let b = basis(k_l, k_r, 20);
            let w = b.omega_rad_s();
            prop_assert!(w.windows(2).all(|p| p[1] > p[0]));
            check_basis(&b, k_l, k_r, 1e-8);
        }
    }

    #[test]
    fn modal_series_match_closed_forms() {
        for lam in [0.3, 1.0, 1.5, 1.99, 2.5] {
            let [pff, pm, ppp] = reduced_series(lam);
            let (ch, sh, c, s) = (f64::cosh(lam), f64::sinh(lam), f64::cos(lam), f64::sin(lam));
            assert_relative_eq!(
                pff * lam.powi(4),
                (1.0 - ch * c) / 2.0,
                max_relative = 1e-13
            );
            assert_relative_eq!(
                pm * lam.powi(3),
                (ch * s - sh * c) / 2.0,
                max_relative = 1e-13
            );
            assert_relative_eq!(ppp * lam.powi(2), s * sh, max_relative = 1e-13);
            let k = krylov(lam);
            assert_relative_eq!(k[0], (ch + c) / 2.0, max_relative = 1e-15);
            assert_relative_eq!(k[1], (sh + s) / 2.0, max_relative = 1e-15);
            assert_relative_eq!(k[2], (ch - c) / 2.0, max_relative = 1e-13);
            assert_relative_eq!(k[3], (sh - s) / 2.0, max_relative = 1e-12);
        }
        // The two branches of the frequency function agree at the switch up to a positive factor.
        let p = Problem {
            left: End::Spring(3.0),
            right: End::Spring(40.0),
        };
        let below = p.f(LAMBDA_SWITCH * (1.0 - 1e-12));
        let above = p.f(LAMBDA_SWITCH);
        let factor = 2.0 * (-LAMBDA_SWITCH).exp() * LAMBDA_SWITCH * LAMBDA_SWITCH;
        assert_relative_eq!(below * factor, above, max_relative = 1e-9);
    }

    #[test]
    fn modal_root_count_matches_roots() {
        let br = bridge();
        let scale = br.length_m.powi(3) / br.bending_stiffness_n_m2;
        for (k_l, k_r) in [
            (0.0, 0.0),
            (1e4, 1e4),
            (490.5e3, 1e7),
            (f64::INFINITY, 1e5),
            (0.0, 1e6),
        ] {
            let b = basis(k_l, k_r, 12);
            let p = Problem {
                left: End::from_stiffness(k_l, scale),
                right: End::from_stiffness(k_r, scale),
            };
            let lams = b.beta_l();
            let zeros = lams.iter().filter(|l| **l == 0.0).count();
            assert_eq!(zeros, p.free_ends());
            assert_eq!(p.count_below(1e-30), zeros);
            for (r, &lam) in lams.iter().enumerate().skip(zeros) {
                if lam > 0.0 {
                    assert_eq!(
                        p.count_below(lam * (1.0 - 1e-9)),
                        r,
                        "{k_l}/{k_r} below root {r}"
                    );
                }
                assert_eq!(
                    p.count_below(lam * (1.0 + 1e-9) + 1e-12),
                    r + 1,
                    "{k_l}/{k_r} above root {r}"
                );
            }
        }
    }

    #[test]
    fn modal_series_and_exponential_shapes_agree() {
        // Both representations of the same root, around the switch at βL = 2.
        let br = bridge();
        let scale = br.length_m.powi(3) / br.bending_stiffness_n_m2;
        for (k_l, k_r) in [
            (1e5, 1e5),
            (0.0, 3e5),
            (f64::INFINITY, 2e3),
            (4e5, 1e12),
            (1.0, 0.0),
        ] {
            let p = Problem {
                left: End::from_stiffness(k_l, scale),
                right: End::from_stiffness(k_r, scale),
            };
            let b = basis(k_l, k_r, 3);
            for &lam in b.beta_l().iter().filter(|l| **l > 0.3 && **l < 4.0) {
                let ms = flexural_mode_in(&p, lam, &br, true).unwrap();
                let me = flexural_mode_in(&p, lam, &br, false).unwrap();
                for order in 0..4 {
                    let vals = |m: &Mode| -> Vec<f64> {
                        (0..=20)
                            .map(|i| m.eval(br.length_m * i as f64 / 20.0, br.length_m, order))
                            .collect()
                    };
                    let (vs, ve) = (vals(&ms), vals(&me));
                    let max = vs.iter().map(|v| v.abs()).fold(0.0, f64::max);
                    for (a, e) in vs.iter().zip(&ve) {
                        assert!(
                            (a - e).abs() < 1e-11 * max,
                            "{k_l}/{k_r} λ {lam} order {order}: {a} vs {e}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn modal_all_derivatives_match_single_orders() {
        let b = basis(1e5, 2e6, 8);
        let mut all = vec![[0.0; 4]; 8];
        let mut one = vec![0.0; 8];
        for x in [0.0, 1.0, 12.5, 25.0, 49.0, 50.0] {
            b.all_derivatives_at(x, &mut all);
            let mut three = [vec![0.0; 8], vec![0.0; 8], vec![0.0; 8]];
            let [p0, p1, p2] = &mut three;
            b.shapes_and_derivatives_at(x, p0, p1, p2);
            for order in 0..4u32 {
                b.derivatives_at(x, order, &mut one);
                for r in 0..8 {
                    assert_eq!(all[r][order as usize].to_bits(), one[r].to_bits());
                    if order < 3 {
                        assert_eq!(three[order as usize][r].to_bits(), one[r].to_bits());
                    }
                }
            }
        }
        // Derivatives agree with finite differences of the lower order.
        let h = 1e-3;
        let (mut lo, mut hi) = (vec![0.0; 8], vec![0.0; 8]);
        for order in 0..3u32 {
            b.derivatives_at(20.0 - h, order, &mut lo);
            b.derivatives_at(20.0 + h, order, &mut hi);
            b.derivatives_at(20.0, order + 1, &mut one);
            for r in 0..8 {
                let fd = (hi[r] - lo[r]) / (2.0 * h);
                assert!(
                    (fd - one[r]).abs() < 1e-5 * one[r].abs().max(1e-6),
                    "order {order} mode {r}"
                );
            }
        }
    }

    #[test]
    fn modal_invalid_input_and_empty() {
        let br = bridge();
        assert!(matches!(
            ModalBasis::new(&br, -1.0, 0.0, 4),
            Err(SolverError::InvalidInput { .. })
        ));
        assert!(matches!(
            ModalBasis::new(&br, 0.0, f64::NAN, 4),
            Err(SolverError::InvalidInput { .. })
        ));
        let bad = Bridge {
            length_m: 0.0,
            ..Bridge::default()
        };
        assert!(matches!(
            ModalBasis::new(&bad, 0.0, 0.0, 4),
            Err(SolverError::InvalidInput { .. })
        ));
        let b = ModalBasis::new(&br, 1e5, 1e5, 0).unwrap();
        assert!(b.is_empty());
        let b = basis(0.0, 0.0, 1);
        assert_eq!(b.len(), 1);
        assert_eq!(b.omega_rad_s(), &[0.0]);
    }
}
