//! The equations of motion of docs/model.md §5 in modal coordinates, assembled once
//! per design: M(t)·q̈ + D·q̇ + Ω²·q = −φ(0)·r_L(u_0) − φ(L)·r_R(u_L) + φ(x_p)·G(t),
//! with D = diag(2ξω) + λ_L·φ(0)φ(0)ᵀ + λ_R·φ(L)φ(L)ᵀ and r(u) = f(u) − k_lin·u
//! the nonlinear remainder of each support.

use crate::load::PedestrianLoad;
use crate::modal::ModalBasis;
use crate::model::{LoadModel, Model, SupportKind};
use crate::results::Statics;
use crate::support::SupportLaw;
use nalgebra::DMatrix;

/// One elastic end as the dynamics see it.
#[derive(Debug, Clone)]
pub(crate) struct End {
    /// False for a rigid end (φ = 0 there, no force).
    pub active: bool,
    /// Dynamic law f(u).
    pub law: SupportLaw,
    /// k_lin used in the modal basis, N/m.
    pub k_lin: f64,
    /// Dashpot λ, N·s/m.
    pub lambda: f64,
    /// Allowed travel down (u > 0) and up (u < 0), m.
    pub stroke_down: f64,
    pub stroke_up: f64,
    /// φ_r at this end.
    pub phi: Vec<f64>,
}

impl End {
    /// Nonlinear remainder r(u) = f(u) − k_lin·u, N.
    #[inline]
    pub fn remainder(&self, u: f64) -> f64 {
        match self.law {
            SupportLaw::Qzs { .. } => self.law.force_n(u) - self.k_lin * u,
            _ => 0.0,
        }
    }
    /// Total support force deviation f(u) + λ·u̇, N.
    #[inline]
    pub fn force(&self, u: f64, du: f64) -> f64 {
        if self.active {
            self.law.force_n(u) + self.lambda * du
        } else {
            0.0
        }
    }
    /// The rate of the support force, d/dt (f(u) + λu̇) = f′(u)·u̇ + λ·ü, N/s, from
    /// [u, u̇, ü] (zero for a rigid end).
    #[inline]
    pub fn force_rate(&self, u: &[f64; 3]) -> f64 {
        if self.active {
            self.law.stiffness_n_per_m(u[0]) * u[1] + self.lambda * u[2]
        } else {
            0.0
        }
    }
    /// True if u is outside the usable stroke.
    #[inline]
    pub fn exceeded(&self, u: f64) -> bool {
        self.active && (u >= self.stroke_down || -u >= self.stroke_up)
    }
    /// True when the remainder is identically zero (linear or rigid).
    pub fn is_linear(&self) -> bool {
        !matches!(self.law, SupportLaw::Qzs { .. })
    }
}

/// The assembled modal system of one design.
#[derive(Debug, Clone)]
pub(crate) struct System {
    pub n: usize,
    pub length_m: f64,
    pub omega: Vec<f64>,
    pub omega2: Vec<f64>,
    /// Damping matrix D, N×N row-major.
    pub damp: Vec<f64>,
    pub ends: [End; 2],
    /// φ_r(L/2).
    pub phi_mid: Vec<f64>,
    pub basis: ModalBasis,
}

impl System {
    /// The modal coordinates' first-order matrix A = [[0, I], [−Ω², −D]] (q̇ = A·q for
    /// q = [η, η̇]) in the top-left 2n × 2n block of a `size` × `size` zero matrix, so that
    /// a caller can append states of its own (`size` ≥ 2n).
    pub fn state_matrix(&self, size: usize) -> DMatrix<f64> {
        let n = self.n;
        let mut a = DMatrix::<f64>::zeros(size, size);
        for r in 0..n {
            a[(r, n + r)] = 1.0;
            a[(n + r, r)] = -self.omega2[r];
            for s in 0..n {
                a[(n + r, n + s)] = -self.damp[r * n + s];
            }
        }
        a
    }

    /// Assembles the system of an integrable design.
    pub fn new(model: &Model, statics: &Statics, basis: ModalBasis) -> System {
        let n = basis.len();
        let l = model.bridge.length_m;
        let omega = basis.omega_rad_s().to_vec();
        let omega2: Vec<f64> = omega.iter().map(|w| w * w).collect();
        let mut phi_mid = vec![0.0; n];
        basis.shapes_at(0.5 * l, &mut phi_mid);
        let mk_end = |x: f64, sup: &crate::model::Support, st: &crate::results::SupportStatics| {
            let mut phi = vec![0.0; n];
            let active = sup.kind != SupportKind::Rigid;
            if active {
                basis.shapes_at(x, &mut phi);
            }
            End {
                active,
                law: SupportLaw::new(sup, st),
                k_lin: if active { st.k_lin_n_per_m } else { 0.0 },
                lambda: if active { sup.lambda_n_s_per_m } else { 0.0 },
                stroke_down: st.stroke_down_m,
                stroke_up: st.stroke_up_m,
                phi,
            }
        };
        let ends = [
            mk_end(0.0, &model.left, &statics.left),
            mk_end(l, &model.right, &statics.right),
        ];
        let xi = model.bridge.damping_ratio;
        let mut damp = vec![0.0; n * n];
        for r in 0..n {
            damp[r * n + r] = 2.0 * xi * omega[r];
        }
        for e in &ends {
            if e.active && e.lambda != 0.0 {
                for r in 0..n {
                    for s in 0..n {
                        damp[r * n + s] += e.lambda * e.phi[r] * e.phi[s];
                    }
                }
            }
        }
        System {
            n,
            length_m: l,
            omega,
            omega2,
            damp,
            ends,
            phi_mid,
            basis,
        }
    }

    /// Modal displacement projection Σ φ_r q_r.
    #[inline]
    pub fn dot(a: &[f64], b: &[f64]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }
}

/// Per-run workspace for evaluating the right-hand side.
#[derive(Debug, Clone)]
pub(crate) struct Rhs<'a> {
    sys: &'a System,
    load: &'a PedestrianLoad,
    model: LoadModel,
    phi_p: Vec<f64>,
    dphi_p: Vec<f64>,
    ddphi_p: Vec<f64>,
    /// The time the walker's terms below were computed for (NaN: none yet). A
    /// Dormand–Prince step evaluates its last two stages at the same time, so the
    /// second one reuses them: the same values, bit for bit.
    walker_t: f64,
    /// G(t), N, and the walker's mass on the deck, kg, at `walker_t`.
    walker_force_n: f64,
    walker_mass_kg: f64,
}

/// What the right-hand side computes besides q̈.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct RhsInfo {
    /// Pedestrian force G(t), N.
    pub load_n: f64,
}

impl<'a> Rhs<'a> {
    /// A right-hand side for one run.
    pub fn new(sys: &'a System, load: &'a PedestrianLoad, model: LoadModel) -> Rhs<'a> {
        let n = sys.n;
        Rhs {
            sys,
            load,
            model,
            phi_p: vec![0.0; n],
            dphi_p: vec![0.0; n],
            ddphi_p: vec![0.0; n],
            walker_t: f64::NAN,
            walker_force_n: 0.0,
            walker_mass_kg: 0.0,
        }
    }

    /// The mode shapes (and for the convective model their slopes and curvatures) at
    /// the walker's position, G(t) and the mass on the deck, for `t` on the bridge.
    fn walker_terms(&mut self, t: f64) {
        if t == self.walker_t {
            return;
        }
        let sys = self.sys;
        let x = self.load.position_m(t).min(sys.length_m);
        if self.model == LoadModel::MassConvective {
            sys.basis.shapes_and_derivatives_at(
                x,
                &mut self.phi_p,
                &mut self.dphi_p,
                &mut self.ddphi_p,
            );
        } else {
            sys.basis.shapes_at(x, &mut self.phi_p);
        }
        self.walker_force_n = self.load.force_n(t);
        self.walker_mass_kg = self.load.mass_on_deck_kg(t);
        self.walker_t = t;
    }

    /// q̈ = M⁻¹·(forces) for state (q, q̇) at time t, written to `acc`.
    pub fn eval(&mut self, t: f64, q: &[f64], dq: &[f64], acc: &mut [f64]) -> RhsInfo {
        let sys = self.sys;
        let n = sys.n;
        for r in 0..n {
            let mut d = 0.0;
            for s in 0..n {
                d += sys.damp[r * n + s] * dq[s];
            }
            acc[r] = -sys.omega2[r] * q[r] - d;
        }
        for e in &sys.ends {
            if e.active && !e.is_linear() {
                let u = System::dot(&e.phi, q);
                let rem = e.remainder(u);
                for r in 0..n {
                    acc[r] -= e.phi[r] * rem;
                }
            }
        }
        let mut info = RhsInfo::default();
        if self.load.on_bridge(t) {
            self.walker_terms(t);
            let g = self.walker_force_n;
            info.load_n = g;
            for r in 0..n {
                acc[r] += self.phi_p[r] * g;
            }
            let mp = self.walker_mass_kg;
            match self.model {
                LoadModel::Force => {}
                LoadModel::Mass | LoadModel::MassConvective => {
                    // Sherman–Morrison: (I + m_p φφᵀ)⁻¹ R = R − φ·m_p·(φᵀR)/(1 + m_p φᵀφ).
                    if self.model == LoadModel::MassConvective {
                        let v = self.load.speed_m_per_s;
                        let c = 2.0 * v * System::dot(&self.dphi_p, dq)
                            + v * v * System::dot(&self.ddphi_p, q);
                        for r in 0..n {
                            acc[r] -= mp * self.phi_p[r] * c;
                        }
                    }
                    let pp = System::dot(&self.phi_p, &self.phi_p);
                    let a = System::dot(&self.phi_p, acc) / (1.0 + mp * pp);
                    for r in 0..n {
                        acc[r] -= mp * self.phi_p[r] * a;
                    }
                }
            }
        }
        info
    }
}
