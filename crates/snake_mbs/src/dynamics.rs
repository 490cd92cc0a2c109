//! Equations of motion (57)–(58) and the dense SPD solve for θ̈ (faer LLᵀ, preallocated workspace).
//!
//! Derivation (re-done here because the printed (57a) is garbled). With link forces `f = (fx, fy)`
//! acting at the link CMs, torques `τ` about the CMs and joint constraint forces `h`:
//! `m ẍ = fx + Dᵀhx`, `m ÿ = fy + Dᵀhy`, `J θ̈ = τ − Dᵀu − l S_θ Aᵀhx + l C_θ Aᵀhy`.
//! Eliminating `Aᵀh = K(m p̈ − f)` with `K e = 0`, `K Kᵀ = V` and the second derivative of (61) gives
//!
//! ```text
//!   M_θ θ̈ + W_θ θ̇² − l S_θ K fx + l C_θ K fy − τ = −Dᵀu                 (57a)
//!   M_θ = J I + m l² (S_θ V S_θ + C_θ V C_θ),   (M_θ)ᵢⱼ = J δᵢⱼ + m l² Vᵢⱼ cos(θᵢ − θⱼ)   (58a)
//!   W_θ = m l² (S_θ V C_θ − C_θ V S_θ),        (W_θ)ᵢⱼ = m l² Vᵢⱼ sin(θᵢ − θⱼ)          (58b)
//!   p̈_cm = (1/(N m)) [eᵀfx; eᵀfy]                                                        (57b)
//! ```
//!
//! So the paper's `Q_θ(F)` is the *sum* `−l S_θ K Fx + l C_θ K Fy` (the printed stacked vector in
//! (58c) is an extraction artefact), with `F` the forces the fluid exerts *on* the links; in these
//! terms the paper's `τ_hyd` is `−τ`. The generalised force `l S_θ K fx − l C_θ K fy` equals
//! `(∂x/∂θ)ᵀfx + (∂y/∂θ)ᵀfy` (virtual work), which the tests check. `θ̇²` is element-wise.
//! `u` is the joint torque conjugate to `φ = −Dθ` (see `kinematics.rs`), so its power is `uᵀφ̇`.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt;
use faer::{Conj, MatMut, Par};
use nalgebra::Vector2;

use crate::error::MbsError;
use crate::matrices::SnakeMatrices;

/// Constant parameters of eq. (57): sizes, effective inertia, and the structural matrices.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// Number of links N.
    pub n: usize,
    /// Half link length l (joint to CM), m.
    pub l: f64,
    /// Mass per link used in the equations (link + added), kg.
    pub mass: f64,
    /// Inertia per link used in the equations (link + added), kg·m².
    pub inertia: f64,
    /// D, A, V, K, … (shared with the control-oriented model).
    pub mats: SnakeMatrices,
    /// V, row-major copy for the inner loops.
    v: Vec<f64>,
    /// K, row-major copy.
    k: Vec<f64>,
}

/// Loads held constant over one step, already mapped through K and Dᵀ.
#[derive(Debug, Clone)]
pub struct StepLoads {
    /// K fx.
    pub kfx: Vec<f64>,
    /// K fy.
    pub kfy: Vec<f64>,
    /// τ − Dᵀu.
    pub tau: Vec<f64>,
    /// p̈_cm (57b).
    pub p_ddot: Vector2<f64>,
}

impl StepLoads {
    /// Zero loads for `n` links.
    pub fn zeros(n: usize) -> Self {
        Self {
            kfx: vec![0.0; n],
            kfy: vec![0.0; n],
            tau: vec![0.0; n],
            p_ddot: Vector2::zeros(),
        }
    }
}

/// Scratch for one evaluation of θ̈: the mass matrix (column-major), sines/cosines, the faer stack.
pub struct Workspace {
    m: Vec<f64>,
    rhs: Vec<f64>,
    s: Vec<f64>,
    c: Vec<f64>,
    stack: MemBuffer,
}

impl std::fmt::Debug for Workspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Workspace(n = {})", self.rhs.len())
    }
}

impl Workspace {
    /// Allocate everything one θ̈ evaluation needs for `n` links.
    pub fn new(n: usize) -> Self {
        let req = llt::factor::cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default())
            .or(llt::solve::solve_in_place_scratch::<f64>(n, 1, Par::Seq));
        Self {
            m: vec![0.0; n * n],
            rhs: vec![0.0; n],
            s: vec![0.0; n],
            c: vec![0.0; n],
            stack: MemBuffer::new(req),
        }
    }
}

impl Dynamics {
    /// Build for `n` links with half length `l` and effective per-link `mass`, `inertia`.
    pub fn new(n: usize, l: f64, mass: f64, inertia: f64) -> Result<Self, MbsError> {
        let mats = SnakeMatrices::new(n)?;
        let row_major = |m: &nalgebra::DMatrix<f64>| {
            let mut out = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    out[i * n + j] = m[(i, j)];
                }
            }
            out
        };
        let v = row_major(&mats.v);
        let k = row_major(&mats.k);
        Ok(Self {
            n,
            l,
            mass,
            inertia,
            mats,
            v,
            k,
        })
    }

    /// Eq. (58a): M_θ, written column-major into `out` (N×N).
    pub fn mass_matrix(&self, theta: &[f64], out: &mut [f64]) {
        let n = self.n;
        let ml2 = self.mass * self.l * self.l;
        for j in 0..n {
            let (sj, cj) = theta[j].sin_cos();
            for i in 0..n {
                let (si, ci) = theta[i].sin_cos();
                let d = if i == j { self.inertia } else { 0.0 };
                out[j * n + i] = d + ml2 * self.v[i * n + j] * (si * sj + ci * cj);
            }
        }
    }

    /// Map link forces `fx, fy`, link torques `tau`, joint torques `u` into step-constant loads.
    pub fn prepare_loads(
        &self,
        fx: &[f64],
        fy: &[f64],
        tau: &[f64],
        u: &[f64],
        out: &mut StepLoads,
    ) {
        let n = self.n;
        let (mut sx, mut sy) = (0.0, 0.0);
        for i in 0..n {
            let (mut ax, mut ay) = (0.0, 0.0);
            for j in 0..n {
                let kij = self.k[i * n + j];
                ax += kij * fx[j];
                ay += kij * fy[j];
            }
            out.kfx[i] = ax;
            out.kfy[i] = ay;
            // (Dᵀu)ᵢ = uᵢ − uᵢ₋₁ (u₀ = u_N = 0)
            let dtu = if i < n - 1 { u[i] } else { 0.0 } - if i > 0 { u[i - 1] } else { 0.0 };
            out.tau[i] = tau[i] - dtu;
            sx += fx[i];
            sy += fy[i];
        }
        out.p_ddot = Vector2::new(sx, sy) / (n as f64 * self.mass);
    }

    /// Solve eq. (57a) for θ̈ at (θ, θ̇) under `loads`; writes `theta_ddot`. Allocation-free.
    pub fn theta_ddot(
        &self,
        ws: &mut Workspace,
        loads: &StepLoads,
        theta: &[f64],
        theta_dot: &[f64],
        theta_ddot: &mut [f64],
    ) -> Result<(), MbsError> {
        let n = self.n;
        let ml2 = self.mass * self.l * self.l;
        for i in 0..n {
            let (s, c) = theta[i].sin_cos();
            ws.s[i] = s;
            ws.c[i] = c;
        }
        for j in 0..n {
            for i in 0..n {
                let d = if i == j { self.inertia } else { 0.0 };
                ws.m[j * n + i] =
                    d + ml2 * self.v[i * n + j] * (ws.s[i] * ws.s[j] + ws.c[i] * ws.c[j]);
            }
        }
        for i in 0..n {
            // −W_θ θ̇², (W_θ)ᵢⱼ = m l² Vᵢⱼ (sᵢcⱼ − cᵢsⱼ)
            let mut w = 0.0;
            for j in 0..n {
                let sij = ws.s[i] * ws.c[j] - ws.c[i] * ws.s[j];
                w += self.v[i * n + j] * sij * theta_dot[j] * theta_dot[j];
            }
            ws.rhs[i] = -ml2 * w
                + self.l * (ws.s[i] * loads.kfx[i] - ws.c[i] * loads.kfy[i])
                + loads.tau[i];
        }
        let stack = MemStack::new(&mut ws.stack);
        let mut mat = MatMut::from_column_major_slice_mut(&mut ws.m, n, n);
        llt::factor::cholesky_in_place(
            mat.as_mut(),
            Default::default(),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map_err(|e| match e {
            llt::factor::LltError::NonPositivePivot { index } => MbsError::Factorization { index },
        })?;
        let rhs = MatMut::from_column_major_slice_mut(&mut ws.rhs, n, 1);
        llt::solve::solve_in_place_with_conj(mat.as_ref(), Conj::No, rhs, Par::Seq, stack);
        theta_ddot.copy_from_slice(&ws.rhs);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{link_accelerations, link_positions, link_velocities};
    use nalgebra::{DMatrix, DVector};

    fn setup(n: usize) -> (Dynamics, Vec<f64>, Vec<f64>) {
        let d = Dynamics::new(n, 0.04, 0.6, 2e-4).unwrap();
        let th: Vec<f64> = (0..n).map(|i| 0.4 * (0.9 * i as f64).cos()).collect();
        let om: Vec<f64> = (0..n).map(|i| 0.3 * (1.7 * i as f64).sin()).collect();
        (d, th, om)
    }

    #[test]
    fn mass_matrix_matches_closed_form_58a_and_is_spd() {
        let (d, th, _) = setup(8);
        let n = 8;
        let mut m = vec![0.0; n * n];
        d.mass_matrix(&th, &mut m);
        let s = DMatrix::from_diagonal(&DVector::from_iterator(n, th.iter().map(|t| t.sin())));
        let c = DMatrix::from_diagonal(&DVector::from_iterator(n, th.iter().map(|t| t.cos())));
        let ml2 = d.mass * d.l * d.l;
        let reference =
            DMatrix::identity(n, n) * d.inertia + (&s * &d.mats.v * &s + &c * &d.mats.v * &c) * ml2;
        let ours = DMatrix::from_column_slice(n, n, &m);
        assert!((&ours - &reference).norm() < 1e-14);
        assert!(ours.clone().cholesky().is_some());
    }

    /// Newton–Euler check: with θ̈ from (57a), the link accelerations from (61) must satisfy
    /// m a = f + Dᵀh for some h and J θ̈ = τ − Dᵀu + moments of h; reconstructing h from the
    /// translational equations and checking the rotational ones verifies the whole derivation.
    #[test]
    fn solution_satisfies_per_link_newton_euler_with_constraint_forces() {
        for n in [2, 3, 8] {
            let (d, th, om) = setup(n);
            let fx: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + 1.0).sin()).collect();
            let fy: Vec<f64> = (0..n).map(|i| -0.2 * (0.5 * i as f64).cos()).collect();
            let tau: Vec<f64> = (0..n).map(|i| 0.003 * i as f64).collect();
            let u: Vec<f64> = (0..n - 1).map(|i| 0.01 * (2.0 - i as f64)).collect();
            let mut loads = StepLoads::zeros(n);
            d.prepare_loads(&fx, &fy, &tau, &u, &mut loads);
            let mut ws = Workspace::new(n);
            let mut al = vec![0.0; n];
            d.theta_ddot(&mut ws, &loads, &th, &om, &mut al).unwrap();
            let (mut ax, mut ay) = (vec![0.0; n], vec![0.0; n]);
            link_accelerations(
                &d.mats.k,
                d.l,
                loads.p_ddot,
                &th,
                &om,
                &al,
                &mut ax,
                &mut ay,
            );
            // Joint forces: hᵢ acts on link i (front tip), −hᵢ on link i+1 (rear tip).
            // Forward recursion from link 1: m a₁ = f₁ + h₁, m aᵢ = fᵢ + hᵢ − hᵢ₋₁.
            let mut hx = vec![0.0; n];
            let mut hy = vec![0.0; n];
            let mut prev = (0.0, 0.0);
            for i in 0..n {
                hx[i] = d.mass * ax[i] - fx[i] + prev.0;
                hy[i] = d.mass * ay[i] - fy[i] + prev.1;
                prev = (hx[i], hy[i]);
            }
            // The last "joint force" is the free head end: must vanish.
            assert!(hx[n - 1].abs() < 1e-12 && hy[n - 1].abs() < 1e-12);
            for i in 0..n {
                let (s, c) = th[i].sin_cos();
                let (l, lx) = (d.l, d.l);
                let mut moment = 0.0;
                if i < n - 1 {
                    moment += l * c * hy[i] - lx * s * hx[i];
                }
                if i > 0 {
                    // rear tip r = −l(c, s), force −hᵢ₋₁
                    moment += l * c * hy[i - 1] - l * s * hx[i - 1];
                }
                let dtu = if i < n - 1 { u[i] } else { 0.0 } - if i > 0 { u[i - 1] } else { 0.0 };
                let lhs = d.inertia * al[i];
                let rhs = tau[i] - dtu + moment;
                assert!((lhs - rhs).abs() < 1e-12, "n={n} link {i}: {lhs} vs {rhs}");
            }
        }
    }

    #[test]
    fn generalised_force_equals_virtual_work_of_link_forces() {
        let n = 6;
        let (d, th, _) = setup(n);
        let fx: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let fy: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        let mut loads = StepLoads::zeros(n);
        d.prepare_loads(&fx, &fy, &vec![0.0; n], &vec![0.0; n - 1], &mut loads);
        // Q_j = Σᵢ fᵢ · ∂pᵢ/∂θⱼ by finite differences of (61).
        let h = 1e-6;
        for j in 0..n {
            let mut q = 0.0;
            for sgn in [1.0, -1.0] {
                let mut t = th.clone();
                t[j] += sgn * h;
                let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
                link_positions(&d.mats.k, d.l, Vector2::zeros(), &t, &mut x, &mut y);
                for i in 0..n {
                    q += sgn * (fx[i] * x[i] + fy[i] * y[i]) / (2.0 * h);
                }
            }
            let (s, c) = th[j].sin_cos();
            let ours = d.l * (s * loads.kfx[j] - c * loads.kfy[j]);
            assert!((q - ours).abs() < 1e-8, "{q} vs {ours}");
        }
        // velocity map consistency is used by the energy tests; check T split here
        let om: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.5).collect();
        let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
        link_velocities(&d.mats.k, d.l, Vector2::zeros(), &th, &om, &mut vx, &mut vy);
        let t_links: f64 = (0..n)
            .map(|i| {
                0.5 * d.mass * (vx[i] * vx[i] + vy[i] * vy[i]) + 0.5 * d.inertia * om[i] * om[i]
            })
            .sum();
        let mut m = vec![0.0; n * n];
        d.mass_matrix(&th, &mut m);
        let mm = DMatrix::from_column_slice(n, n, &m);
        let w = DVector::from_column_slice(&om);
        let t_quad = 0.5 * (w.transpose() * mm * &w)[0];
        assert!((t_links - t_quad).abs() < 1e-14);
    }
}
