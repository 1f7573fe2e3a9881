//! The step weights of [`super::super::coord_weights_each`], lane-parallel: the same
//! operations in the same order on every lane, so the same bits (`tests` below checks it),
//! with each complex operation done for all lanes at once. The scalar version, one lane at
//! a time, took 17 % of the instructions of a run at 5 steps per period.

#[cfg(test)]
use super::super::CoordWeights;
use super::super::{exp_c, C, INV_FACT, LAGRANGE, MAX_HARMONICS};
use super::{LANES, V, ZERO};

/// A complex number per lane, with the operations of `num_complex::Complex<f64>` (same
/// formulas, so the same rounding).
#[derive(Clone, Copy, Debug)]
pub(super) struct CV {
    pub re: V,
    pub im: V,
}

const CZERO: CV = CV { re: ZERO, im: ZERO };

impl CV {
    #[inline(always)]
    fn splat(c: C) -> CV {
        CV {
            re: V::splat(c.re),
            im: V::splat(c.im),
        }
    }

    /// Complex × complex, as `Complex::mul`.
    #[inline(always)]
    fn mul(self, o: CV) -> CV {
        CV {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }

    /// Complex × real, as `Complex * f64`.
    #[inline(always)]
    fn scale(self, s: V) -> CV {
        CV {
            re: self.re * s,
            im: self.im * s,
        }
    }

    #[inline(always)]
    fn scale_f(self, s: f64) -> CV {
        CV {
            re: self.re * s,
            im: self.im * s,
        }
    }

    #[inline(always)]
    fn add(self, o: CV) -> CV {
        CV {
            re: self.re + o.re,
            im: self.im + o.im,
        }
    }

    /// Complex + real, as `Complex + f64`.
    #[inline(always)]
    fn add_f(self, x: f64) -> CV {
        CV {
            re: self.re + x,
            im: self.im,
        }
    }

    /// Complex − real, as `Complex - f64`.
    #[inline(always)]
    fn sub_f(self, x: f64) -> CV {
        CV {
            re: self.re - x,
            im: self.im,
        }
    }

    /// As `Complex::conj`: (re, −im).
    #[inline(always)]
    fn conj(self) -> CV {
        CV {
            re: self.re,
            im: neg(self.im),
        }
    }

    /// As `Complex::inv`: (re / |z|², −im / |z|²).
    #[inline(always)]
    fn inv(self) -> CV {
        let ns = self.norm_sqr();
        CV {
            re: self.re / ns,
            im: neg(self.im) / ns,
        }
    }

    #[inline(always)]
    fn norm_sqr(self) -> V {
        self.re * self.re + self.im * self.im
    }
}

/// −v lane by lane (which `0 − v` is not for a zero: its sign).
#[inline(always)]
fn neg(v: V) -> V {
    V::from_fn(|k| -v[k])
}

/// [`CoordWeights`], lane-parallel.
#[derive(Clone, Copy)]
pub(super) struct CoordWeightsV {
    pub e: CV,
    pub w: [CV; 3],
    pub harm: [([CV; 3], [CV; 3]); MAX_HARMONICS],
}

/// φ_1, φ_2, φ_3 of z lane by lane, as `phi123_with_exp` (its series where |z| < 0.5, its
/// closed form with e^z elsewhere; a block whose lanes take both computes both).
#[inline(always)]
fn phi123_v(z: CV, exp_z: CV) -> [CV; 3] {
    let small = z.norm_sqr();
    let mut any_small = false;
    let mut any_large = false;
    let mut mask = [false; LANES];
    for (k, m) in mask.iter_mut().enumerate() {
        *m = small[k] < 0.25;
        any_small |= *m;
        any_large |= !*m;
    }
    // (Blocks, not closures: see [`poly_v`].)
    let mut series = [CZERO; 3];
    if any_small {
        let mut p3 = CZERO;
        for n in (0..16).rev() {
            p3 = p3.mul(z).add_f(INV_FACT[n + 3]);
        }
        let p2 = p3.mul(z).add_f(0.5);
        let p1 = p2.mul(z).add_f(1.0);
        series = [p1, p2, p3];
    }
    if !any_large {
        return series;
    }
    let inv = z.inv();
    let p1 = exp_z.sub_f(1.0).mul(inv);
    let p2 = p1.sub_f(1.0).mul(inv);
    let p3 = p2.sub_f(0.5).mul(inv);
    let mut closed = [p1, p2, p3];
    if any_small {
        for (c, s) in closed.iter_mut().zip(&series) {
            c.re = s.re.select(&mask, c.re);
            c.im = s.im.select(&mask, c.im);
        }
    }
    closed
}

/// Σ_p L[j][p]·p!·θ^{p+1}·φ_{p+1}(z θ)·pre, with e^{zθ} supplied (a function, not a
/// closure: a closure the compiler does not inline runs without the kernel's instruction
/// set).
#[inline(always)]
fn poly_v(z: CV, exp_z: CV, pre: CV, th: f64) -> [CV; 3] {
    let lc = LAGRANGE;
    let fact = [1.0, 1.0, 2.0];
    let ph = phi123_v(z.scale_f(th), exp_z);
    let mut out = [CZERO; 3];
    for (j, o) in out.iter_mut().enumerate() {
        let mut acc = CZERO;
        let mut tp = th;
        for p in 0..3 {
            acc = acc.add(ph[p].scale_f(lc[j][p] * fact[p] * tp));
            tp *= th;
        }
        *o = acc.mul(pre);
    }
    out
}

/// The harmonics' part of [`super::super::coord_weights_each`] that all coordinates share:
/// (iω_k, e^{iω_k θh}) per harmonic, lane by lane, for steps `hs` at fraction `th`.
pub(super) struct Rotations {
    hs: V,
    hth: V,
    th: f64,
    nh: usize,
    ips: [(CV, CV); MAX_HARMONICS],
}

impl Rotations {
    #[inline(always)]
    pub(super) fn new(hs: &V, fp_hz: &V, nh: usize, th: f64) -> Rotations {
        let two_pi = 2.0 * std::f64::consts::PI;
        let hth = *hs * th;
        let mut ips = [(CZERO, CZERO); MAX_HARMONICS];
        for (k, ip) in ips.iter_mut().enumerate().take(nh) {
            let mut om = ZERO;
            let mut rot = CZERO;
            for l in 0..LANES {
                om[l] = two_pi * (k + 1) as f64 * fp_hz[l];
                let r = (C::new(0.0, om[l]) * hth[l]).exp();
                rot.re[l] = r.re;
                rot.im[l] = r.im;
            }
            *ip = (CV { re: ZERO, im: om }, rot);
        }
        Rotations {
            hs: *hs,
            hth,
            th,
            nh,
            ips,
        }
    }
}

/// [`super::super::coord_weights_each`]'s weights of the coordinate of eigenvalue `m`, for
/// the lanes' steps and pacing frequencies of `rot`, with its `nh` harmonics in every lane.
/// (Returned, not handed to a callback: a closure the compiler does not inline runs without
/// the kernel's instruction set.)
#[inline(always)]
pub(super) fn coord_weights_v(m: C, rot: &Rotations) -> CoordWeightsV {
    let (hs, th) = (rot.hs, rot.th);
    let mut e = CZERO;
    for l in 0..LANES {
        let c = exp_c(m * rot.hth[l]);
        e.re[l] = c.re;
        e.im[l] = c.im;
    }
    let mv = CV::splat(m);
    let mut cw = CoordWeightsV {
        e,
        w: poly_v(mv.scale(hs), e, CV { re: hs, im: ZERO }, th),
        harm: [([CZERO; 3], [CZERO; 3]); MAX_HARMONICS],
    };
    for (k, &(ip, r)) in rot.ips.iter().enumerate().take(rot.nh) {
        // e^{(μ ∓ iω)θh} = e^{μθh}·e^{∓iωθh}
        let rc = r.conj();
        let minus = CV {
            re: mv.re - ip.re,
            im: mv.im - ip.im,
        };
        let hp = poly_v(minus.scale(hs), e.mul(rc), r.scale(hs), th);
        // For a real μ, hm = conj(hp) to the bit (see the scalar version).
        let hm = if m.im == 0.0 {
            [hp[0].conj(), hp[1].conj(), hp[2].conj()]
        } else {
            poly_v(mv.add(ip).scale(hs), e.mul(r), rc.scale(hs), th)
        };
        cw.harm[k] = (hp, hm);
    }
    cw
}

/// The lane's [`CoordWeights`] of `cw`, for tests.
#[cfg(test)]
fn lane(cw: &CoordWeightsV, l: usize, nh: usize) -> CoordWeights {
    let c = |v: &CV| C::new(v.re[l], v.im[l]);
    let zero = C::new(0.0, 0.0);
    let mut out = CoordWeights {
        e: c(&cw.e),
        w: cw.w.map(|v| c(&v)),
        harm: [([zero; 3], [zero; 3]); MAX_HARMONICS],
    };
    for k in 0..nh {
        out.harm[k] = (cw.harm[k].0.map(|v| c(&v)), cw.harm[k].1.map(|v| c(&v)));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fast::{coord_weights_each, THETAS};

    /// Every lane's weights have the bits of the scalar version, for eigenvalues and steps
    /// that take the series, the closed form, and both within one block.
    #[test]
    fn lane_parallel_weights_have_the_bits_of_the_scalar_ones() {
        let mu = [
            C::new(-0.31, 12.6),
            C::new(-2.5, 113.0),
            C::new(-0.8, 0.0),
            C::new(-1450.0, 0.0),
            C::new(0.0, 0.0),
            C::new(-1e-9, 3.0),
        ];
        // Steps from 0.002 s (every z small) to 0.2 s (most large), and a block that mixes.
        let blocks: [V; 3] = [
            V::from_fn(|l| 0.002 * (1.0 + 0.1 * l as f64)),
            V::from_fn(|l| 0.2 / (1.0 + 0.05 * l as f64)),
            V::from_fn(|l| 0.004 * (1.0 + l as f64)),
        ];
        let fp = V::from_fn(|l| 1.5 + 0.21 * l as f64);
        let bits = |c: C| (c.re.to_bits(), c.im.to_bits());
        for hs in blocks {
            for nh in [0, 1, 4] {
                for th in THETAS {
                    let rot = Rotations::new(&hs, &fp, nh, th);
                    let got: Vec<CoordWeightsV> =
                        mu.iter().map(|&m| coord_weights_v(m, &rot)).collect();
                    for l in 0..LANES {
                        let mut i = 0;
                        coord_weights_each(&mu, hs[l], fp[l], nh, th, |k, want| {
                            let g = lane(&got[k], l, nh);
                            assert_eq!(bits(g.e), bits(want.e), "e, lane {l}, coordinate {k}");
                            for j in 0..3 {
                                assert_eq!(bits(g.w[j]), bits(want.w[j]), "w{j}, lane {l}");
                                for h in 0..nh {
                                    let (a, b) = (g.harm[h], want.harm[h]);
                                    assert_eq!(bits(a.0[j]), bits(b.0[j]), "hp{h}, lane {l}");
                                    assert_eq!(bits(a.1[j]), bits(b.1[j]), "hm{h}, lane {l}");
                                }
                            }
                            i += 1;
                        });
                        assert_eq!(i, mu.len());
                    }
                }
            }
        }
    }
}
