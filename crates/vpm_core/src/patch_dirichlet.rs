//! The patch streamfunction as a Dirichlet problem (eq. 51 on the patch; docs/refinement.md,
//! "Patch Poisson methods"): `−∇²ψ_f = ω` on the fine nodes, with `ω` the whole vorticity the
//! patch sees and `ψ_f` on the boundary taken from the coarse solution, solved by the fast sine
//! transform of [`crate::sine_transform::DirichletPoisson`] (5-point operator; why that
//! operator: that module's docs).
//!
//! With `ψ_c = G∗_c(ω_c + R ω_f)` the coarse level's streamfunction (it sees every vorticity, the
//! patch's through the restriction `R`) and `P` the tensor-product cubic prolongation of
//! [`Patch::prolong_ext`] (fourth order for smooth fields):
//!
//! * boundary values: `ψ_f = P ψ_c` on the Dirichlet boundary and on every ghosted fine node
//!   outside the Dirichlet box (below);
//! * right-hand side: `ω_f + I ω_c` — the fine level's vorticity plus the coarse level's, whose
//!   only non-zero values over the patch are the ring along its edge (the coarse-owned band),
//!   injected: `I` gives each fine node its parent coarse cell's value. Injection keeps each
//!   coarse cell's circulation and centroid (the children's centroid is the coarse node), so the
//!   injected field differs from the coarse samples by charges without monopole or dipole, whose
//!   field is second order; the cubic `P` applied to `ω_c` instead smears the jump between the
//!   ring and the fine-owned cells over the interpolation stencil, a first-order error in the
//!   velocity (measured: orders 1.0–1.4 in the convergence test, against 2 with injection).
//!
//! The boundary data carry the coarse discretisation error of the field at the patch edge
//! (second order in `h_c`); the patch's own vorticity sits at least the ring (2 coarse cells)
//! inside, so the data are smooth there, and the error they bring in is a harmonic function,
//! largest at the edge and smooth inside. The tests measure it against the superposition of
//! [`crate::patch_poisson`] and against the exact field.
//!
//! The Dirichlet box: a sine transform of length `N` handles `N − 1` unknowns; `N` is the largest
//! even 7-smooth length (fast rustfft butterflies, as [`crate::poisson::fft_len`]) with
//! `N − 1 ≤ n + 2 − 2` for the `n + 2` ghosted fine nodes of an axis, and the box is centred. The
//! boundary is the ghost layer when `n + 1` is 7-smooth; otherwise it lies a few fine nodes
//! inside (in the ring, which the fine level does not own) and the nodes between it and the ghost
//! layer keep `P ψ_c`.
//!
//! Cost: one transform of each kind per axis and no zero padding, against the superposition's
//! padded `2n_f × 2n_f` fine solve and padded box solve. Plans and buffers are allocated in
//! [`PatchDirichlet::new`]; [`PatchDirichlet::compute`] allocates nothing. f64 transforms only.

use crate::grid::Grid;
use crate::par;
use crate::patch::{row_block, Patch};
use crate::poisson::ext_index;
use crate::sine_transform::DirichletPoisson;

/// The largest even 7-smooth `N ≤ n` (at least 2).
fn dst_len(n: usize) -> usize {
    let smooth = |mut m: usize| {
        for f in [2, 3, 5, 7] {
            while m % f == 0 {
                m /= f;
            }
        }
        m == 1
    };
    let mut m = (n.max(2)) & !1;
    while !smooth(m) {
        m -= 2;
    }
    m
}

/// `ψ_f` on the ghosted fine nodes by the Dirichlet solve (module docs).
pub struct PatchDirichlet {
    patch: Patch,
    dirichlet: DirichletPoisson,
    /// Ghosted fine index of the first unknown, `(ax, ay)` (`−1 ≤ ax − 1`).
    first: (isize, isize),
    /// The four edge strips of the patch (bottom, top, left, right; `STRIP`-wide or wider),
    /// each a [`Patch`] of its own: `P ψ_c` is needed on the nodes outside the Dirichlet box only,
    /// and the prolongation of a strip gives the patch's values on its nodes (the stencil of a
    /// fine node depends on its place in its coarse cell only).
    strips: Vec<Strip>,
}

/// An edge strip: its patch, `ψ_c` on its box, `P ψ_c` on its ghosted fine nodes.
struct Strip {
    patch: Patch,
    boxed: Vec<f64>,
    psi: Vec<f64>,
}

/// Narrowest strip, coarse cells ([`Patch::new`]'s minimum size).
const STRIP: usize = 4;

impl PatchDirichlet {
    /// Plans and buffers for `patch`.
    pub fn new(patch: Patch) -> Self {
        let f = *patch.fine();
        // n + 2 ghosted nodes: at most n unknowns, N − 1 ≤ n.
        let (tx, ty) = (dst_len(f.nx + 1), dst_len(f.ny + 1));
        let dirichlet = DirichletPoisson::new(tx, ty, f.h);
        let (mx, my) = dirichlet.unknowns();
        let first = (((f.nx - mx) / 2) as isize, ((f.ny - my) / 2) as isize);
        // A strip holds the ghost layer and the nodes up to the Dirichlet boundary.
        let r = patch.ratio();
        let ((i0, j0), (pmx, pmy)) = patch.cells();
        let gap = (f.nx - mx).max(f.ny - my);
        let k = STRIP.max((gap + 1).div_ceil(r)).min(pmx.min(pmy));
        let strips = [
            ((i0, j0), (pmx, k)),
            ((i0, j0 + pmy - k), (pmx, k)),
            ((i0, j0), (k, pmy)),
            ((i0 + pmx - k, j0), (k, pmy)),
        ]
        .into_iter()
        .map(|(cells, size)| {
            let sp = Patch::new(*patch.coarse(), cells, size, r).expect("a strip of a valid patch");
            let sf = *sp.fine();
            Strip {
                boxed: sp.box_grid().zeros(),
                psi: vec![0.0; (sf.nx + 2) * (sf.ny + 2)],
                patch: sp,
            }
        })
        .collect();
        PatchDirichlet {
            strips,
            dirichlet,
            first,
            patch,
        }
    }

    /// The patch geometry.
    pub fn patch(&self) -> &Patch {
        &self.patch
    }

    /// Move the patch by `(di, dj)` whole coarse cells ([`Patch::translate`]; a patch that
    /// follows its bodies, docs/moving-patch.md), its edge strips with it. The Dirichlet box, its
    /// sine-transform plans and every buffer depend on the sizes only, which a shift keeps, so
    /// nothing is allocated. [`crate::VpmError::InvalidParameter`] (nothing moved) if the moved
    /// patch would come closer than [`crate::patch::MARGIN`] cells to the coarse grid's edge.
    pub fn translate(&mut self, di: isize, dj: isize) -> Result<(), crate::error::VpmError> {
        self.patch.translate(di, dj)?;
        // Each strip lies inside the patch, so it keeps the margin wherever the patch does.
        for st in &mut self.strips {
            st.patch.translate(di, dj)?;
        }
        Ok(())
    }

    /// Unknowns of the Dirichlet box along x and y.
    pub fn unknowns(&self) -> (usize, usize) {
        self.dirichlet.unknowns()
    }

    /// `out = ψ_f` (ghosted fine layout) from the coarse streamfunction `psi_c_ext` (ghosted
    /// coarse layout) of the composite `omega_c + R omega_f`, the coarse level's own vorticity
    /// `omega_c` and the fine level's `omega_f`: [`Self::prepare`] then [`Self::write`].
    pub fn compute(
        &mut self,
        psi_c_ext: &[f64],
        omega_c: &[f64],
        omega_f: &[f64],
        out: &mut [f64],
    ) {
        self.prepare(omega_c, omega_f);
        self.write(psi_c_ext, out);
    }

    /// The right-hand side `ω_f + I ω_c` on the unknowns, kept for [`Self::write`].
    pub fn prepare(&mut self, omega_c: &[f64], omega_f: &[f64]) {
        let p = &self.patch;
        let (c, f) = (*p.coarse(), *p.fine());
        assert_eq!(omega_c.len(), c.len(), "coarse vorticity size");
        assert_eq!(omega_f.len(), f.len(), "fine vorticity size");
        let r = p.ratio();
        let ((i0, j0), _) = p.cells();
        let (mx, my) = self.dirichlet.unknowns();
        let (ax, ay) = (self.first.0 as usize, self.first.1 as usize);
        let nx = f.nx;
        let rhs = self.dirichlet.rhs_mut();
        let per = row_block(my);
        par::for_chunks(rhs, per * mx, |k, rows| {
            for (rr, row) in rows.chunks_mut(mx).enumerate() {
                let j = ay + k * per + rr;
                let wc = &omega_c[(j0 + j / r) * c.nx..];
                for (ii, (d, w)) in row.iter_mut().zip(&omega_f[j * nx + ax..]).enumerate() {
                    *d = w + wc[i0 + (ax + ii) / r];
                }
            }
        });
    }

    /// `out = ψ_f`: `P ψ_c` on every ghosted fine node, then the Dirichlet solve with the
    /// right-hand side of the last [`Self::prepare`] and those boundary values on the box.
    pub fn write(&mut self, psi_c_ext: &[f64], out: &mut [f64]) {
        let p = &self.patch;
        let (c, f): (Grid, Grid) = (*p.coarse(), *p.fine());
        assert_eq!(
            psi_c_ext.len(),
            (c.nx + 2) * (c.ny + 2),
            "ghosted coarse ψ size"
        );
        assert_eq!(out.len(), (f.nx + 2) * (f.ny + 2), "ghosted fine ψ size");
        let (mx, my) = self.dirichlet.unknowns();
        let (ax, ay) = self.first;
        let (nxe, nye) = (f.nx + 2, f.ny + 2);
        // P ψ_c on the ghosted fine nodes outside the Dirichlet box: the strips on the pool,
        // then their values copied out strip by strip.
        par::for_chunks(&mut self.strips, 1, |_, st| {
            let st = &mut st[0];
            let sp = &st.patch;
            let bg = sp.box_grid();
            for b in 0..bg.ny {
                for a in 0..bg.nx {
                    let (i, j) = sp.box_to_coarse(a, b);
                    st.boxed[b * bg.nx + a] = psi_c_ext[ext_index(c.nx, i as isize, j as isize)];
                }
            }
            sp.prolong_ext(&st.boxed, &mut st.psi, false);
        });
        for (side, st) in self.strips.iter().enumerate() {
            let sp = &st.patch;
            let sw = sp.fine().nx + 2;
            let sh = sp.fine().ny + 2;
            match side {
                // Bottom: ghosted rows 0 ..= ay (fine rows −1 … ay − 1), full width.
                0 => out[..(ay as usize + 1) * nxe]
                    .copy_from_slice(&st.psi[..(ay as usize + 1) * nxe]),
                // Top: the last nye − (ay + my + 1) ghosted rows.
                1 => {
                    let rows = nye - (ay as usize + my + 1);
                    out[(nye - rows) * nxe..].copy_from_slice(&st.psi[(sh - rows) * sw..]);
                }
                // Left and right: the columns outside the box on every ghosted row.
                2 => {
                    let cols = ax as usize + 1;
                    for l in 0..nye {
                        out[l * nxe..l * nxe + cols]
                            .copy_from_slice(&st.psi[l * sw..l * sw + cols]);
                    }
                }
                _ => {
                    let cols = nxe - (ax as usize + mx + 1);
                    for l in 0..nye {
                        out[(l + 1) * nxe - cols..(l + 1) * nxe]
                            .copy_from_slice(&st.psi[(l + 1) * sw - cols..(l + 1) * sw]);
                    }
                }
            }
        }
        let ih2 = 1.0 / (f.h * f.h);
        let nx = f.nx;
        let rhs = self.dirichlet.rhs_mut();
        // The boundary values folded in: the 5-point neighbours outside the box.
        for jj in 0..my {
            let j = ay + jj as isize;
            rhs[jj * mx] += out[ext_index(nx, ax - 1, j)] * ih2;
            rhs[jj * mx + mx - 1] += out[ext_index(nx, ax + mx as isize, j)] * ih2;
        }
        for ii in 0..mx {
            let i = ax + ii as isize;
            rhs[ii] += out[ext_index(nx, i, ay - 1)] * ih2;
            rhs[(my - 1) * mx + ii] += out[ext_index(nx, i, ay + my as isize)] * ih2;
        }
        let psi = self.dirichlet.solve();
        // The box's ghosted rows, in blocks on the pool.
        let (a0, per) = ((ax + 1) as usize, row_block(my));
        let box_rows = &mut out[(ay + 1) as usize * nxe..(ay as usize + 1 + my) * nxe];
        par::for_chunks(box_rows, per * nxe, |k, rows| {
            for (rr, row) in rows.chunks_mut(nxe).enumerate() {
                let jj = k * per + rr;
                row[a0..a0 + mx].copy_from_slice(&psi[jj * mx..(jj + 1) * mx]);
            }
        });
    }
}

/// How the fine level of a [`crate::PatchedSolver`] gets its streamfunction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PatchPoisson {
    /// `ψ_f = G∗_f ω_f + P(ψ_c − G∗_box R ω_f)` ([`crate::patch_poisson`]): two padded
    /// free-space solves (patch and box) per step. The default.
    #[default]
    Superposition,
    /// The Dirichlet solve of this module: one unpadded sine-transform solve.
    Dirichlet,
}

impl PatchPoisson {
    /// Every method, the default first.
    pub const ALL: [PatchPoisson; 2] = [PatchPoisson::Superposition, PatchPoisson::Dirichlet];

    /// `"superposition"` or `"dirichlet"`.
    pub fn name(self) -> &'static str {
        match self {
            PatchPoisson::Superposition => "superposition",
            PatchPoisson::Dirichlet => "dirichlet",
        }
    }

    /// The method named `name` (inverse of [`Self::name`]); `None` otherwise.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patch_poisson::OuterStreamfunction;
    use crate::patched::RING;
    use crate::poisson::PoissonSolver;
    use crate::test_support::Blob;
    use crate::velocity::velocity_from_streamfunction;
    use std::f64::consts::PI;

    /// Pairs of errors `(interior, all)` in `e` notation.
    fn pairs(e: &[(f64, f64)]) -> String {
        e.iter()
            .map(|(a, b)| format!("({a:.3e}, {b:.3e})"))
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn dirichlet_box_length_is_the_largest_even_seven_smooth_length() {
        for (n, m) in [
            (769, 768),
            (231, 224),
            (233, 224),
            (65, 64),
            (97, 96),
            (3, 2),
            (2, 2),
        ] {
            assert_eq!(dst_len(n), m, "dst_len({n})");
        }
    }

    /// The strips give the patch's own prolongation on every ghosted fine node outside the
    /// Dirichlet box (bit for bit), on patches whose Dirichlet box is and is not the ghost layer.
    #[test]
    fn edge_strips_reproduce_the_patch_prolongation() {
        for (cells, size, r) in [
            ((10, 6), (20, 10), 2),
            ((9, 5), (23, 11), 3),
            ((8, 6), (16, 8), 4),
        ] {
            let c = Grid::new(48, 24, 2.0, 1.0, (-1.0, -0.5)).unwrap();
            let p = Patch::new(c, cells, size, r).unwrap();
            let psi_c = c.sample(|x, y| (3.0 * x).sin() * (2.0 * y).cos() + x * y * y);
            let mut psi_ext = vec![0.0; (c.nx + 2) * (c.ny + 2)];
            for j in -1..=c.ny as isize {
                for i in -1..=c.nx as isize {
                    let (x, y) = (c.x0 + (i as f64 + 0.5) * c.h, c.y0 + (j as f64 + 0.5) * c.h);
                    psi_ext[ext_index(c.nx, i, j)] = (3.0 * x).sin() * (2.0 * y).cos() + x * y * y;
                }
            }
            let _ = psi_c;
            let mut boxed = p.box_grid().zeros();
            let bg = p.box_grid();
            for b in 0..bg.ny {
                for a in 0..bg.nx {
                    let (i, j) = p.box_to_coarse(a, b);
                    boxed[b * bg.nx + a] = psi_ext[ext_index(c.nx, i as isize, j as isize)];
                }
            }
            let mut full = ghosted(&p);
            p.prolong_ext(&boxed, &mut full, false);
            let mut d = PatchDirichlet::new(p.clone());
            let f = *p.fine();
            d.prepare(&c.zeros(), &f.zeros());
            let mut out = vec![f64::NAN; full.len()];
            d.write(&psi_ext, &mut out);
            let (mx, my) = d.unknowns();
            let (ax, ay) = d.first;
            for l in -1..=f.ny as isize {
                for k in -1..=f.nx as isize {
                    let inside =
                        (ax..ax + mx as isize).contains(&k) && (ay..ay + my as isize).contains(&l);
                    let e = ext_index(f.nx, k, l);
                    if !inside {
                        assert_eq!(out[e], full[e], "node ({k}, {l}) of {size:?} x{r}");
                    }
                }
            }
        }
    }

    /// A translated solve is a new solve at the moved place, bit for bit (strips included), for
    /// shifts in every direction and patches whose Dirichlet box is and is not the ghost layer;
    /// a shift that leaves the coarse grid is refused and moves nothing.
    #[test]
    fn a_translated_solve_equals_a_new_one_at_the_same_place() {
        use crate::test_support::lcg;
        let c = Grid::new(48, 24, 2.0, 1.0, (-1.0, -0.5)).unwrap();
        let mut seed = 3;
        let wc: Vec<f64> = (0..c.len()).map(|_| lcg(&mut seed) - 0.5).collect();
        let psi_c: Vec<f64> = (0..(c.nx + 2) * (c.ny + 2))
            .map(|_| lcg(&mut seed) - 0.5)
            .collect();
        for (cells, size, r) in [((10, 6), (20, 10), 2), ((9, 5), (23, 11), 3)] {
            let mut d = PatchDirichlet::new(Patch::new(c, cells, size, r).unwrap());
            let wf: Vec<f64> = (0..d.patch().fine().len())
                .map(|_| lcg(&mut seed) - 0.5)
                .collect();
            for (di, dj) in [(3, 0), (-2, 4), (0, -5), (-4, -1)] {
                d.translate(di, dj).unwrap();
                let mut fresh = PatchDirichlet::new(d.patch().clone());
                let (mut a, mut b) = (ghosted(d.patch()), ghosted(d.patch()));
                d.compute(&psi_c, &wc, &wf, &mut a);
                fresh.compute(&psi_c, &wc, &wf, &mut b);
                assert_eq!(a, b, "{size:?} x{r} after ({di}, {dj})");
            }
            let at = d.patch().cells();
            assert!(d.translate(-40, 0).is_err());
            assert_eq!(d.patch().cells(), at);
            assert_eq!(d.strips[0].patch.cells().0, at.0);
        }
    }

    /// A patch over `[-0.25, 0.25]²` of the coarse grid `2n × n` on `[-1, 1] × [-0.5, 0.5]`.
    fn patch(n: usize, r: usize) -> Patch {
        let c = Grid::new(2 * n, n, 2.0, 1.0, (-1.0, -0.5)).unwrap();
        Patch::new(c, (3 * n / 4, n / 4), (n / 2, n / 2), r).unwrap()
    }

    /// The blobs split between the levels as the patched solver owns them: the fine level samples
    /// its owned cells (the patch minus the ring of [`RING`] coarse cells), the coarse level every
    /// other cell. Returns `(ω_c, ω_f)`.
    fn split(p: &Patch, blobs: &[Blob]) -> (Vec<f64>, Vec<f64>) {
        let (c, f, r) = (*p.coarse(), *p.fine(), p.ratio());
        let ((i0, j0), (mx, my)) = p.cells();
        let owned =
            |a: usize, b: usize| (RING..mx - RING).contains(&a) && (RING..my - RING).contains(&b);
        let total = |x: f64, y: f64| blobs.iter().map(|b| b.omega(x, y)).sum::<f64>();
        let mut wc = c.sample(total);
        for j in j0..j0 + my {
            for i in i0..i0 + mx {
                if owned(i - i0, j - j0) {
                    wc[j * c.nx + i] = 0.0;
                }
            }
        }
        let mut wf = f.sample(total);
        for l in 0..f.ny {
            for k in 0..f.nx {
                if !owned(k / r, l / r) {
                    wf[l * f.nx + k] = 0.0;
                }
            }
        }
        (wc, wf)
    }

    /// `ψ_c = G∗_c(ω_c + R ω_f)`, ghosted.
    fn coarse_psi(p: &Patch, wc: &[f64], wf: &[f64]) -> Vec<f64> {
        let mut comp = wc.to_vec();
        p.restrict_add(wf, &mut comp, 1.0);
        let mut ps = PoissonSolver::free_space(*p.coarse());
        let mut out = vec![0.0; ps.ext_len()];
        ps.solve(&comp, &mut out);
        out
    }

    fn ghosted(p: &Patch) -> Vec<f64> {
        let f = p.fine();
        vec![0.0; (f.nx + 2) * (f.ny + 2)]
    }

    /// `ψ_f` by the Dirichlet solve.
    fn dirichlet_psi(p: &Patch, wc: &[f64], wf: &[f64]) -> Vec<f64> {
        let mut out = ghosted(p);
        PatchDirichlet::new(p.clone()).compute(&coarse_psi(p, wc, wf), wc, wf, &mut out);
        out
    }

    /// `ψ_f` by the superposition `G∗_f ω_f + P(ψ_c − G∗_box R ω_f)`.
    fn superposed_psi(p: &Patch, wc: &[f64], wf: &[f64]) -> Vec<f64> {
        let mut out = ghosted(p);
        PoissonSolver::free_space(*p.fine()).solve(wf, &mut out);
        let mut outer = ghosted(p);
        OuterStreamfunction::new(p.clone()).compute(&coarse_psi(p, wc, wf), wf, &mut outer);
        out.iter_mut().zip(&outer).for_each(|(a, b)| *a += b);
        out
    }

    /// Largest velocity difference from `exact` on the fine nodes, `(interior, all)`: interior is
    /// where bodies may be (at least `RING·r + 4` fine cells from the patch edge,
    /// [`crate::patched::clearance_cells`]); all includes the edge.
    fn velocity_errors(
        p: &Patch,
        psi: &[f64],
        exact: impl Fn(f64, f64) -> (f64, f64),
    ) -> (f64, f64) {
        let f = *p.fine();
        let (mut u, mut v) = (f.zeros(), f.zeros());
        velocity_from_streamfunction(&f, psi, (0.0, 0.0), &mut u, &mut v);
        let inset = crate::patched::clearance_cells(RING, p.ratio());
        let (mut inner, mut all) = (0.0f64, 0.0f64);
        for l in 0..f.ny {
            for k in 0..f.nx {
                let (ue, ve) = exact(f.x(k), f.y(l));
                let i = l * f.nx + k;
                let e = (u[i] - ue).abs().max((v[i] - ve).abs());
                all = all.max(e);
                if (inset..f.nx - inset).contains(&k) && (inset..f.ny - inset).contains(&l) {
                    inner = inner.max(e);
                }
            }
        }
        (inner, all)
    }

    fn exact(blobs: &[Blob]) -> impl Fn(f64, f64) -> (f64, f64) + '_ {
        move |x, y| {
            blobs.iter().fold((0.0, 0.0), |a, b| {
                let (p, q) = b.vel(x, y);
                (a.0 + p, a.1 + q)
            })
        }
    }

    /// A vortex inside the patch (the body's wake), one outside it and one on the patch edge (half
    /// in the coarse-owned ring): the exact velocity of three Gaussian vortices.
    fn three(n: usize) -> [Blob; 3] {
        let hc = 1.0 / n as f64;
        [
            Blob::new(0.02, -0.03, 0.05, 1.0),
            Blob::new(-0.6, 0.1, 0.12, -0.7),
            Blob::new(0.25 - 0.5 * hc, 0.05, 0.04, 0.3),
        ]
    }

    /// The analytic case: the Dirichlet solve's velocity error against the exact field of
    /// Gaussian vortices, in the interior and up to the edge, is within 1.5× of the
    /// superposition's, and both are a small fraction of the velocity scale.
    #[test]
    fn gaussian_vortices_give_the_exact_velocity_as_closely_as_the_superposition() {
        for (n, r) in [(64, 2), (64, 4)] {
            let p = patch(n, r);
            let blobs = three(n);
            let (wc, wf) = split(&p, &blobs);
            let d = velocity_errors(&p, &dirichlet_psi(&p, &wc, &wf), exact(&blobs));
            let s = velocity_errors(&p, &superposed_psi(&p, &wc, &wf), exact(&blobs));
            // max |u| ≈ Γ/(2π · 1.12 s) = 2.8 for the inner vortex.
            eprintln!(
                "n {n} r {r}: dirichlet (interior, all) {}, superposition {}",
                pairs(&[d]),
                pairs(&[s])
            );
            assert!(
                d.0 < 1.5 * s.0 && d.1 < 1.5 * s.1 && d.1 < 4e-2,
                "n {n} r {r}: dirichlet (interior, all) {}, superposition {}",
                pairs(&[d]),
                pairs(&[s])
            );
        }
    }

    /// Second order under refinement (coarse and fine spacing halved together, ratio 2), in the
    /// interior and up to the edge, for a vortex inside the patch and one outside. With the third
    /// vortex on the patch edge (in the coarse-owned ring) both methods are limited by the ring's
    /// coarse representation near it; there the Dirichlet errors stay within 1.5× of the
    /// superposition's at every resolution.
    #[test]
    fn the_dirichlet_velocity_converges_at_second_order() {
        let errors = |k: usize, dirichlet: bool| -> Vec<(f64, f64)> {
            [32, 64, 128]
                .iter()
                .map(|&n| {
                    let p = patch(n, 2);
                    let blobs = &three(n)[..k];
                    let (wc, wf) = split(&p, blobs);
                    let psi = if dirichlet {
                        dirichlet_psi(&p, &wc, &wf)
                    } else {
                        superposed_psi(&p, &wc, &wf)
                    };
                    velocity_errors(&p, &psi, exact(blobs))
                })
                .collect()
        };
        let order = |a: f64, b: f64| (a / b).log2();
        let e = errors(2, true);
        let orders = [
            order(e[0].0, e[1].0),
            order(e[1].0, e[2].0),
            order(e[0].1, e[1].1),
            order(e[1].1, e[2].1),
        ];
        eprintln!("two vortices: errors {}, orders {orders:.2?}", pairs(&e));
        assert!(
            orders.iter().all(|&o| o > 1.8),
            "orders {orders:.2?}, errors {}",
            pairs(&e)
        );
        let (d, s) = (errors(3, true), errors(3, false));
        eprintln!(
            "three vortices: dirichlet {}, superposition {}",
            pairs(&d),
            pairs(&s)
        );
        for (a, b) in d.iter().zip(&s) {
            assert!(
                a.0 < 1.5 * b.0 && a.1 < 1.5 * b.1,
                "dirichlet {}, superposition {}",
                pairs(&d),
                pairs(&s)
            );
        }
    }

    /// Against a direct Biot–Savart sum on a small grid: `ψ(x) = Σ G(x − x_j) ω_j h_j²` over both
    /// levels' nodes (fine nodes with `h_f²`, coarse-owned nodes with `h_c²`; `G` and `G(0)` as
    /// [`crate::poisson`]), at the ghosted fine nodes, velocity by the same central differences.
    /// The superposition reproduces the sum up to the coarse interpolation of the outside field;
    /// the Dirichlet solve's difference is the 5-point operator's and the coarse boundary data's.
    #[test]
    fn the_dirichlet_velocity_matches_a_direct_biot_savart_sum() {
        let (n, r) = (24, 2);
        let p = patch(n, r);
        let (c, f) = (*p.coarse(), *p.fine());
        let hc = 1.0 / n as f64;
        let blobs = [
            Blob::new(0.03, -0.02, 3.0 * hc, 1.0),
            Blob::new(-0.55, 0.1, 0.12, -0.7),
        ];
        let (wc, wf) = split(&p, &blobs);
        let g = |dx: f64, dy: f64, h: f64| {
            let r = (dx * dx + dy * dy).sqrt();
            if r < 1e-12 {
                (1.0 - 2.0 * (h / PI.sqrt()).ln()) / (4.0 * PI)
            } else {
                -r.ln() / (2.0 * PI)
            }
        };
        let mut direct = ghosted(&p);
        for l in -1..=f.ny as isize {
            for k in -1..=f.nx as isize {
                let (x, y) = (f.x0 + (k as f64 + 0.5) * f.h, f.y0 + (l as f64 + 0.5) * f.h);
                let mut s = 0.0;
                for (grid, w) in [(f, &wf), (c, &wc)] {
                    for j in 0..grid.ny {
                        for i in 0..grid.nx {
                            let wv = w[j * grid.nx + i];
                            if wv != 0.0 {
                                s += g(x - grid.x(i), y - grid.y(j), grid.h) * wv * grid.h * grid.h;
                            }
                        }
                    }
                }
                direct[ext_index(f.nx, k, l)] = s;
            }
        }
        let (mut ud, mut vd) = (f.zeros(), f.zeros());
        velocity_from_streamfunction(&f, &direct, (0.0, 0.0), &mut ud, &mut vd);
        let at = |k: usize, l: usize| (ud[l * f.nx + k], vd[l * f.nx + k]);
        let scale = ud.iter().chain(&vd).fold(0.0f64, |m, x| m.max(x.abs()));
        let dir = velocity_errors(&p, &dirichlet_psi(&p, &wc, &wf), |x, y| {
            at(((x - f.x0) / f.h) as usize, ((y - f.y0) / f.h) as usize)
        });
        let sup = velocity_errors(&p, &superposed_psi(&p, &wc, &wf), |x, y| {
            at(((x - f.x0) / f.h) as usize, ((y - f.y0) / f.h) as usize)
        });
        eprintln!(
            "scale {scale:.3}: dirichlet − direct (interior, all) {}, superposition − direct {}",
            pairs(&[dir]),
            pairs(&[sup])
        );
        assert!(
            dir.0 < 1e-2 * scale
                && dir.1 < 1.5e-2 * scale
                && sup.0 < 1e-4 * scale
                && sup.1 < 1e-2 * scale,
            "scale {scale:.3}: dirichlet {}, superposition {}",
            pairs(&[dir]),
            pairs(&[sup])
        );
    }

    /// In the patched step: a Lamb–Oseen vortex carried through the patch by a uniform stream
    /// keeps its circulation (the transfers are the same) and ends where the superposition's run
    /// ends, within 2 % of a coarse cell, with the same peak to 0.2 %; the exact centroid is
    /// `x0 + U t`.
    #[test]
    fn a_vortex_carried_through_the_patch_follows_the_superposition_run() {
        use crate::params::Params;
        use crate::PatchedSolver;
        let (nu, u) = (5e-4, 0.5);
        let g = Grid::new(128, 64, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let (x0, y0, core, t_end) = (0.45, 0.5, 0.06, 1.6);
        let run = |m: PatchPoisson| {
            let mut prm = Params::new(nu);
            prm.dt_max = 0.01;
            prm.rho_f = 1.0;
            let mut s = PatchedSolver::new(g, (40, 16), (32, 32), 2, prm).unwrap();
            s.set_patch_poisson(m).unwrap();
            assert_eq!(s.patch_poisson(), m);
            s.set_free_stream(u, 0.0).unwrap();
            s.set_vorticity_from(|x, y| {
                (-((x - x0).powi(2) + (y - y0).powi(2)) / (core * core)).exp() / (PI * core * core)
            })
            .unwrap();
            let gam0 = s.circulation();
            let mut drift: f64 = 0.0;
            while s.step_to(t_end).unwrap().is_some() {
                drift = drift.max((s.circulation() - gam0).abs());
            }
            let mut w = g.zeros();
            s.composite_vorticity(&mut w).unwrap();
            let xs = g.sample(|x, _| x);
            let m0: f64 = w.iter().sum();
            let mx: f64 = w.iter().zip(&xs).map(|(a, x)| a * x).sum();
            let peak = w.iter().fold(0.0f64, |m, &a| m.max(a));
            (drift / gam0, mx / m0, peak)
        };
        let (d_drift, d_x, d_peak) = run(PatchPoisson::Dirichlet);
        let (s_drift, s_x, s_peak) = run(PatchPoisson::Superposition);
        let xe = x0 + u * t_end;
        eprintln!(
            "dirichlet: drift {d_drift:.2e}, centroid {d_x:.5}, peak {d_peak:.4}; \
             superposition: drift {s_drift:.2e}, centroid {s_x:.5}, peak {s_peak:.4}; exact centroid {xe:.5}"
        );
        assert!(d_drift < 5e-9, "circulation drift {d_drift:.3e}");
        assert!(
            (d_x - s_x).abs() < 0.02 * g.h && (d_peak - s_peak).abs() < 2e-3 * s_peak,
            "centroid {d_x:.5} vs {s_x:.5}, peak {d_peak:.4} vs {s_peak:.4}"
        );
    }
}
