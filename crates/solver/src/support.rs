//! End supports: the QZS force law, its analytic design and the static
//! equilibrium and stability of every support kind (docs/model.md §2).
//!
//! ## References
//! - Saber, Zippo, Samani, Pellicano, "Enhancing Bridge Vibration Control
//!   through Optimized Quasi-Zero-Stiffness Supports under Moving Mass",
//!   Eqs. 8–13 (force law, tangent, analytic design).

use crate::model::{HorizontalStiffness, Support, SupportKind, VerticalStiffness};
use crate::results::SupportStatics;

/// Relative size below which a linearized stiffness counts as exactly zero
/// (the ideal QZS point β_s = 1 computed in floating point).
const ZERO_STIFFNESS_REL: f64 = 1e-9;

/// Analytic vertical stiffness k_v* = S / (L_bar·sin θ0), N/m (study Eq. 10).
pub fn k_v_star(static_load_n: f64, bar_length_m: f64, theta0_rad: f64) -> f64 {
    static_load_n / (bar_length_m * theta0_rad.sin())
}

/// Horizontal stiffness of the ideal QZS design k_h,QZSS = S / (n·L_bar·sin θ0·(1 − cos θ0)), N/m (study Eq. 12).
pub fn k_h_qzss(static_load_n: f64, bar_length_m: f64, bars: u32, theta0_rad: f64) -> f64 {
    static_load_n / (bars as f64 * bar_length_m * theta0_rad.sin() * (1.0 - theta0_rad.cos()))
}

/// Stiffness ratio γ = k_h,QZSS / k_v* = 1 / (n·(1 − cos θ0)) (study Eq. 13).
pub fn gamma(bars: u32, theta0_rad: f64) -> f64 {
    1.0 / (bars as f64 * (1.0 - theta0_rad.cos()))
}

/// The resolved force law of one QZS mechanism: P(z) = k_v·z + n·k_h·(b − L_bar·cos θ0)·s/b.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QzsLaw {
    /// Vertical spring stiffness k_v, N/m.
    pub k_v_n_per_m: f64,
    /// Horizontal spring stiffness k_h, N/m.
    pub k_h_n_per_m: f64,
    /// Number of bars n.
    pub bars: u32,
    /// Bar length L_bar, m.
    pub bar_length_m: f64,
    /// Initial bar angle θ0, rad.
    pub theta0_rad: f64,
}

impl QzsLaw {
    /// Vertical offset of the bar s(z) = L_bar·sin θ0 − z, m.
    #[inline]
    pub fn s_m(&self, z_m: f64) -> f64 {
        self.bar_length_m * self.theta0_rad.sin() - z_m
    }

    /// The same law with sin θ0 and cos θ0 evaluated once, for hot loops.
    pub fn prepared(&self) -> PreparedQzs {
        PreparedQzs {
            k_v: self.k_v_n_per_m,
            nk_h: self.bars as f64 * self.k_h_n_per_m,
            l: self.bar_length_m,
            s0: self.bar_length_m * self.theta0_rad.sin(),
            c: self.theta0_rad.cos(),
        }
    }

    /// Geometric range of z: |s| < L_bar, as (z_min, z_max), m.
    pub fn z_range_m(&self) -> (f64, f64) {
        let s0 = self.bar_length_m * self.theta0_rad.sin();
        (s0 - self.bar_length_m, s0 + self.bar_length_m)
    }

    /// Upward force P(z), N (study Eq. 8). NaN outside the geometric range.
    #[inline]
    pub fn force_n(&self, z_m: f64) -> f64 {
        let l = self.bar_length_m;
        let s = self.s_m(z_m);
        let b2 = l * l - s * s;
        if b2 <= 0.0 {
            return f64::NAN;
        }
        let b = b2.sqrt();
        self.k_v_n_per_m * z_m
            + self.bars as f64 * self.k_h_n_per_m * (b - l * self.theta0_rad.cos()) * s / b
    }

    /// Tangent stiffness P'(z), N/m (study Eq. 9). NaN outside the geometric range.
    #[inline]
    pub fn stiffness_n_per_m(&self, z_m: f64) -> f64 {
        let r = self.s_m(z_m) / self.bar_length_m;
        let q = 1.0 - r * r;
        if q <= 0.0 {
            return f64::NAN;
        }
        self.k_v_n_per_m
            + self.bars as f64 * self.k_h_n_per_m * (self.theta0_rad.cos() / (q * q.sqrt()) - 1.0)
    }
}

/// A [`QzsLaw`] with its trigonometry done once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreparedQzs {
    k_v: f64,
    nk_h: f64,
    l: f64,
    s0: f64,
    c: f64,
}

impl PreparedQzs {
    /// (k_v, bars·k_h, L_bar, s at z = 0, cos θ0): the constants of [`PreparedQzs::force_n`].
    pub(crate) fn coefficients(&self) -> [f64; 5] {
        [self.k_v, self.nk_h, self.l, self.s0, self.c]
    }

    /// P'(z), N/m (NaN outside the geometric range).
    #[inline]
    pub fn stiffness_n_per_m(&self, z_m: f64) -> f64 {
        let r = (self.s0 - z_m) / self.l;
        let q = 1.0 - r * r;
        if q <= 0.0 {
            return f64::NAN;
        }
        self.k_v + self.nk_h * (self.c / (q * q.sqrt()) - 1.0)
    }

    /// P(z), N (NaN outside the geometric range).
    #[inline]
    pub fn force_n(&self, z_m: f64) -> f64 {
        let s = self.s0 - z_m;
        let b2 = self.l * self.l - s * s;
        if b2 <= 0.0 {
            return f64::NAN;
        }
        let b = b2.sqrt();
        self.k_v * z_m + self.nk_h * (b - self.l * self.c) * s / b
    }
}

/// Resolves k_v and k_h of a QZS support as (k_v, k_h, k_h,QZSS), N/m.
fn resolve_qzs(support: &Support, static_load_n: f64) -> (f64, f64, f64) {
    let k_v = match support.k_v {
        VerticalStiffness::Analytic => {
            k_v_star(static_load_n, support.bar_length_m, support.theta0_rad)
        }
        VerticalStiffness::Value(k) => k,
    };
    let k_hq = k_h_qzss(
        static_load_n,
        support.bar_length_m,
        support.bars,
        support.theta0_rad,
    );
    let k_h = match support.k_h {
        HorizontalStiffness::BetaS(b) => b * k_hq,
        HorizontalStiffness::Value(k) => k,
    };
    (k_v, k_h, k_hq)
}

/// Brent's method on a bracket [a, b] with f(a)·f(b) ≤ 0, to `xtol` absolute.
///
/// ## References
/// - R. P. Brent, "Algorithms for Minimization without Derivatives", 1973, ch. 4.
pub(crate) fn brent_root(f: impl Fn(f64) -> f64, a: f64, b: f64, xtol: f64) -> f64 {
    let (fa, fb) = (f(a), f(b));
    brent(f, a, b, fa, fb, xtol)
}

/// Brent's method with the end values f(a), f(b) already known; `xtol` 0 means machine precision.
pub(crate) fn brent(
    f: impl Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    xtol: f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol + 1e-300;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = d;
            }
        } else {
            d = m;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b);
    }
    b
}

/// Number of grid cells used to bracket the first root of P(z) = S.
const BRACKET_CELLS: usize = 4000;

/// Static equilibrium, stability and admissibility of one support under its static load `static_load_n`.
pub fn support_statics(support: &Support, static_load_n: f64) -> SupportStatics {
    match support.kind {
        SupportKind::Rigid => SupportStatics {
            kind: SupportKind::Rigid,
            k_v_n_per_m: f64::INFINITY,
            k_h_n_per_m: f64::NAN,
            beta_s: f64::NAN,
            static_load_n,
            z_s_m: 0.0,
            equilibrium_found: true,
            stable: true,
            k_lin_n_per_m: f64::INFINITY,
            negative_stiffness_in_stroke: false,
            admissible: true,
            stroke_down_m: f64::INFINITY,
            stroke_up_m: f64::INFINITY,
        },
        SupportKind::Linear => {
            let k_v = match support.k_v {
                VerticalStiffness::Value(k) => k,
                // "analytic" is a QZS notion; for a linear spring it means the same k_v* formula.
                VerticalStiffness::Analytic => {
                    k_v_star(static_load_n, support.bar_length_m, support.theta0_rad)
                }
            };
            let found = k_v > 0.0;
            let lim = support.stroke_limit_m.unwrap_or(f64::INFINITY);
            SupportStatics {
                kind: SupportKind::Linear,
                k_v_n_per_m: k_v,
                k_h_n_per_m: f64::NAN,
                beta_s: f64::NAN,
                static_load_n,
                z_s_m: if found { static_load_n / k_v } else { f64::NAN },
                equilibrium_found: found,
                stable: found,
                k_lin_n_per_m: k_v,
                negative_stiffness_in_stroke: false,
                admissible: true,
                stroke_down_m: lim,
                stroke_up_m: lim,
            }
        }
        SupportKind::Qzs => qzs_statics(support, static_load_n),
    }
}

fn qzs_statics(support: &Support, static_load_n: f64) -> SupportStatics {
    let (k_v, k_h, k_hq) = resolve_qzs(support, static_load_n);
    let law = QzsLaw {
        k_v_n_per_m: k_v,
        k_h_n_per_m: k_h,
        bars: support.bars,
        bar_length_m: support.bar_length_m,
        theta0_rad: support.theta0_rad,
    };
    // A β_s given is the β_s in force, to the bit (k_h/k_h,QZSS would give back
    // 0.8999999999999999 for 0.9 at some θ0, and `WHERE beta_s = 0.9` would miss it).
    let beta_s = match support.k_h {
        HorizontalStiffness::BetaS(b) => b,
        _ => k_h / k_hq,
    };
    let [lo, hi] = support.admissible_beta_s;
    let admissible = beta_s >= lo && beta_s <= hi;
    let (_, z_max) = law.z_range_m();
    let fast = law.prepared();
    let g = |z: f64| fast.force_n(z) - static_load_n;
    // The analytic design (k_v = k_v*) puts the bars horizontal at equilibrium for
    // every k_h (docs/model.md §2): P(L_bar·sin θ0) = S exactly, and the stability is judged
    // there (k_lin = k_v*·(1 − β_s), negative for β_s > 1). Any other k_v: load
    // quasi-statically from z = 0 and take the first sign change of P − S on a fine grid.
    let analytic = support.k_v == VerticalStiffness::Analytic;
    let mut root = analytic.then(|| law.s_m(0.0));
    let dz = z_max / BRACKET_CELLS as f64;
    let mut z_prev = 0.0;
    let mut g_prev = g(0.0);
    for i in (1..BRACKET_CELLS).filter(|_| !analytic) {
        let z = dz * i as f64;
        let gz = g(z);
        if gz >= 0.0 && g_prev < 0.0 {
            let xtol = 1e-12 * z.abs().max(support.bar_length_m * 1e-3);
            root = Some(brent_root(g, z_prev, z, xtol));
            break;
        }
        z_prev = z;
        g_prev = gz;
    }
    let scale = k_v.abs() + support.bars as f64 * k_h.abs();
    let mut out = SupportStatics {
        kind: SupportKind::Qzs,
        k_v_n_per_m: k_v,
        k_h_n_per_m: k_h,
        beta_s,
        static_load_n,
        z_s_m: f64::NAN,
        equilibrium_found: false,
        stable: false,
        k_lin_n_per_m: f64::NAN,
        negative_stiffness_in_stroke: false,
        admissible,
        stroke_down_m: f64::NAN,
        stroke_up_m: f64::NAN,
    };
    let Some(mut z_s) = root else {
        return out;
    };
    // The analytic design puts the bars exactly horizontal (s = 0). Near β_s = 1
    // that root is (almost) triple, so bisection only finds it to the cube root
    // of rounding; when P(z) = S holds at s = 0 to rounding, take that point.
    let s0 = law.s_m(0.0);
    if (z_s - s0).abs() <= 1e-4 * support.bar_length_m && g(s0).abs() <= 1e-10 * static_load_n {
        z_s = s0;
    }
    let mut k_lin = law.stiffness_n_per_m(z_s);
    if k_lin.abs() <= ZERO_STIFFNESS_REL * scale {
        k_lin = 0.0;
    }
    // Stable: positive tangent, or zero tangent with a restoring (hardening) force.
    let stable = if k_lin > 0.0 {
        true
    } else if k_lin == 0.0 {
        let dz = 1e-4 * support.bar_length_m;
        g(z_s + dz) > 0.0 && g(z_s - dz) < 0.0
    } else {
        false
    };
    // Usable stroke: the geometric range |s| < L_bar, intersected with the optional travel limit.
    let s_s = law.s_m(z_s);
    let lim = support.stroke_limit_m.unwrap_or(f64::INFINITY);
    let stroke_down = (s_s + support.bar_length_m).min(lim); // u > 0 lowers s
    let stroke_up = (support.bar_length_m - s_s).min(lim);
    // P' is smallest where the bar is horizontal (s = 0); otherwise at the stroke end nearest to it.
    let s_lo = s_s - stroke_down;
    let s_hi = s_s + stroke_up;
    let s_star = 0.0f64.clamp(s_lo, s_hi);
    let q = 1.0 - (s_star / support.bar_length_m).powi(2);
    let p_min = if q > 0.0 {
        k_v + support.bars as f64 * k_h * (support.theta0_rad.cos() / (q * q.sqrt()) - 1.0)
    } else {
        f64::INFINITY
    };
    out.z_s_m = z_s;
    out.equilibrium_found = true;
    out.stable = stable;
    out.k_lin_n_per_m = k_lin;
    out.negative_stiffness_in_stroke = p_min < -ZERO_STIFFNESS_REL * scale;
    out.stroke_down_m = stroke_down;
    out.stroke_up_m = stroke_up;
    out
}

/// The dynamic support force deviation f(u) = P(z_s + u) − S, N, and its tangent, for a resolved support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SupportLaw {
    /// No degree of freedom (w = 0).
    Rigid,
    /// f(u) = k·u.
    Linear {
        /// Stiffness, N/m.
        k_n_per_m: f64,
    },
    /// f(u) = P(z_s + u) − S.
    Qzs {
        /// The mechanism.
        law: QzsLaw,
        /// The mechanism with its trigonometry evaluated.
        fast: PreparedQzs,
        /// Equilibrium travel z_s, m.
        z_s_m: f64,
        /// Static load S, N.
        static_load_n: f64,
    },
}

impl SupportLaw {
    /// Builds the dynamic law from a support and its statics.
    pub fn new(support: &Support, statics: &SupportStatics) -> SupportLaw {
        match support.kind {
            SupportKind::Rigid => SupportLaw::Rigid,
            SupportKind::Linear => SupportLaw::Linear {
                k_n_per_m: statics.k_lin_n_per_m,
            },
            SupportKind::Qzs => {
                let law = QzsLaw {
                    k_v_n_per_m: statics.k_v_n_per_m,
                    k_h_n_per_m: statics.k_h_n_per_m,
                    bars: support.bars,
                    bar_length_m: support.bar_length_m,
                    theta0_rad: support.theta0_rad,
                };
                SupportLaw::Qzs {
                    law,
                    fast: law.prepared(),
                    z_s_m: statics.z_s_m,
                    static_load_n: statics.static_load_n,
                }
            }
        }
    }

    /// f(u) = P(z_s + u) − S, N (NaN beyond the geometric range).
    #[inline]
    pub fn force_n(&self, u_m: f64) -> f64 {
        match *self {
            SupportLaw::Rigid => 0.0,
            SupportLaw::Linear { k_n_per_m } => k_n_per_m * u_m,
            SupportLaw::Qzs {
                fast,
                z_s_m,
                static_load_n,
                ..
            } => fast.force_n(z_s_m + u_m) - static_load_n,
        }
    }

    /// f'(u), N/m.
    #[inline]
    pub fn stiffness_n_per_m(&self, u_m: f64) -> f64 {
        match *self {
            SupportLaw::Rigid => f64::INFINITY,
            SupportLaw::Linear { k_n_per_m } => k_n_per_m,
            SupportLaw::Qzs { law, z_s_m, .. } => law.stiffness_n_per_m(z_s_m + u_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const S: f64 = 122_625.0;

    fn qzs(theta0_deg: f64, k_h: HorizontalStiffness) -> Support {
        Support {
            theta0_rad: theta0_deg.to_radians(),
            k_h,
            ..Support::default()
        }
    }

    #[test]
    fn footbridge_static_load() {
        assert_relative_eq!(
            crate::model::Bridge::default().static_support_load_n(),
            S,
            max_relative = 1e-12
        );
    }

    #[test]
    fn analytic_design_matches_formulas_and_study() {
        // docs/model.md reference values: 1e-9 against the formulas, 0.7 % against the study's printed figures.
        for (deg, kv, kh, kv_study, kh_study) in [
            (30.0, 490.50e3, 1220.38e3, 490.3e3, 1220e3),
            (42.5, 363.02e3, 460.58e3, 362.78e3, 460.10e3),
        ] {
            let t = f64::to_radians(deg);
            let kv_f = S / (0.5 * t.sin());
            let kh_f = S / (3.0 * 0.5 * t.sin() * (1.0 - t.cos()));
            assert_relative_eq!(k_v_star(S, 0.5, t), kv_f, max_relative = 1e-9);
            assert_relative_eq!(k_h_qzss(S, 0.5, 3, t), kh_f, max_relative = 1e-9);
            // The docs/model.md figures are rounded to 0.01 kN/m.
            assert_relative_eq!(k_v_star(S, 0.5, t), kv, max_relative = 2e-5);
            assert_relative_eq!(k_h_qzss(S, 0.5, 3, t), kh, max_relative = 2e-5);
            assert_relative_eq!(k_v_star(S, 0.5, t), kv_study, max_relative = 7e-3);
            assert_relative_eq!(k_h_qzss(S, 0.5, 3, t), kh_study, max_relative = 7e-3);
            assert_relative_eq!(
                gamma(3, t),
                k_h_qzss(S, 0.5, 3, t) / k_v_star(S, 0.5, t),
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn tangent_is_derivative_of_force() {
        let st = support_statics(&qzs(42.5, HorizontalStiffness::BetaS(0.85)), S);
        let SupportLaw::Qzs { law, .. } =
            SupportLaw::new(&qzs(42.5, HorizontalStiffness::BetaS(0.85)), &st)
        else {
            panic!()
        };
        for z in [0.0, 0.1, 0.2, 0.3378, 0.5, 0.7] {
            let h = 1e-6;
            let fd = (law.force_n(z + h) - law.force_n(z - h)) / (2.0 * h);
            assert_relative_eq!(
                law.stiffness_n_per_m(z),
                fd,
                max_relative = 1e-6,
                epsilon = 1e-3
            );
        }
    }

    #[test]
    fn analytic_kv_puts_bars_horizontal_with_linear_stiffness_kv_times_one_minus_beta() {
        for beta in [0.7, 0.8, 0.9, 0.95, 0.999] {
            for deg in [10.0, 30.0, 42.5, 60.0] {
                let sup = qzs(deg, HorizontalStiffness::BetaS(beta));
                let st = support_statics(&sup, S);
                let t = f64::to_radians(deg);
                assert!(
                    st.equilibrium_found && st.stable && st.admissible,
                    "{beta} {deg}"
                );
                assert_relative_eq!(st.z_s_m, 0.5 * t.sin(), max_relative = 1e-11);
                assert_relative_eq!(
                    st.k_lin_n_per_m,
                    k_v_star(S, 0.5, t) * (1.0 - beta),
                    max_relative = 1e-6
                );
                assert_eq!(st.beta_s, beta, "the β_s given, to the bit");
                assert!(!st.negative_stiffness_in_stroke);
            }
        }
    }

    #[test]
    fn ideal_qzs_has_exactly_zero_linear_stiffness_and_is_stable() {
        let st = support_statics(&qzs(42.5, HorizontalStiffness::BetaS(1.0)), S);
        assert_eq!(st.k_lin_n_per_m, 0.0);
        assert!(st.stable && st.equilibrium_found && st.admissible);
        assert!(!st.negative_stiffness_in_stroke);
    }

    #[test]
    fn analytic_design_above_beta_one_is_unstable_at_the_horizontal() {
        // docs/model.md §2: with k_v = k_v* the bars are horizontal at equilibrium for every
        // k_h, and the linearized stiffness there is k_v*·(1 − β_s) < 0 for β_s > 1.
        let (deg, beta) = (42.5f64, 1.2);
        let st = support_statics(&qzs(deg, HorizontalStiffness::BetaS(beta)), S);
        assert_relative_eq!(st.z_s_m, 0.5 * deg.to_radians().sin(), max_relative = 1e-12);
        assert!(st.equilibrium_found && !st.stable);
        assert_relative_eq!(
            st.k_lin_n_per_m,
            -0.2 * k_v_star(S, 0.5, deg.to_radians()),
            max_relative = 1e-9
        );
        assert!(st.negative_stiffness_in_stroke && !st.admissible);
    }

    #[test]
    fn general_k_v_takes_the_first_root_met_from_zero() {
        // The same mechanism with k_v given as a number: loading from z = 0 stops at the
        // first root, before the bars are horizontal (cos φ = c / (1 − (1 − c)/β)), where
        // P' > 0, with negative stiffness further down the stroke (snap-through risk).
        let (deg, beta) = (42.5f64, 1.2);
        let mut sup = qzs(deg, HorizontalStiffness::BetaS(beta));
        sup.k_v = VerticalStiffness::Value(k_v_star(S, 0.5, deg.to_radians()));
        let st = support_statics(&sup, S);
        let c = deg.to_radians().cos();
        let sigma = (1.0 - (c / (1.0 - (1.0 - c) / beta)).powi(2)).sqrt();
        assert_relative_eq!(
            st.z_s_m,
            0.5 * (deg.to_radians().sin() - sigma),
            max_relative = 1e-9
        );
        assert!(st.stable && st.k_lin_n_per_m > 0.0);
        assert!(st.negative_stiffness_in_stroke);
        assert!(!st.admissible);
        // Below β_s = 1 the two rules agree: the horizontal position is the only root.
        let mut sub = qzs(deg, HorizontalStiffness::BetaS(0.9));
        let a = support_statics(&sub, S);
        sub.k_v = VerticalStiffness::Value(k_v_star(S, 0.5, deg.to_radians()));
        let b = support_statics(&sub, S);
        assert_relative_eq!(a.z_s_m, b.z_s_m, max_relative = 1e-9);
        assert_relative_eq!(a.k_lin_n_per_m, b.k_lin_n_per_m, max_relative = 1e-6);
    }

    #[test]
    fn weak_vertical_spring_has_no_equilibrium() {
        // Past the horizontal the bars stiffen without bound, so only a mechanism
        // without horizontal springs and a weak vertical spring cannot carry S.
        let mut sup = qzs(42.5, HorizontalStiffness::Value(0.0));
        sup.k_v = VerticalStiffness::Value(1.0e3);
        let st = support_statics(&sup, S);
        assert!(!st.equilibrium_found && !st.stable);
        assert!(st.z_s_m.is_nan());
    }

    #[test]
    fn ideal_qzs_force_is_a_hardening_cubic_near_equilibrium() {
        // f(u) ≈ n·k_h·cos θ0·u³ / (2·L_bar²) for β_s = 1 (expand P about s = 0).
        let sup = qzs(42.5, HorizontalStiffness::BetaS(1.0));
        let st = support_statics(&sup, S);
        let law = SupportLaw::new(&sup, &st);
        let k3 = 3.0 * st.k_h_n_per_m * 42.5f64.to_radians().cos() / (2.0 * 0.25);
        for u in [1e-3, 5e-3, -5e-3] {
            assert_relative_eq!(law.force_n(u), k3 * u * u * u, max_relative = 1e-3);
        }
        assert!(law.stiffness_n_per_m(0.0).abs() < 1e-6 * st.k_v_n_per_m);
    }

    #[test]
    fn linear_and_rigid_statics() {
        let lin = Support {
            kind: SupportKind::Linear,
            k_v: VerticalStiffness::Value(490.5e3),
            ..Support::default()
        };
        let st = support_statics(&lin, S);
        assert_relative_eq!(st.z_s_m, S / 490.5e3);
        assert_eq!(st.k_lin_n_per_m, 490.5e3);
        let free = Support {
            kind: SupportKind::Linear,
            k_v: VerticalStiffness::Value(0.0),
            ..Support::default()
        };
        let st = support_statics(&free, S);
        assert!(!st.equilibrium_found);
        assert_eq!(st.k_lin_n_per_m, 0.0);
        let rig = support_statics(
            &Support {
                kind: SupportKind::Rigid,
                ..Support::default()
            },
            S,
        );
        assert!(rig.stable && rig.k_lin_n_per_m.is_infinite());
    }

    #[test]
    fn brent_finds_roots() {
        let r = brent_root(|x| x * x - 2.0, 0.0, 2.0, 1e-15);
        assert_relative_eq!(r, 2f64.sqrt(), max_relative = 1e-14);
    }
}
