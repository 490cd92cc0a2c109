//! The streamfunction on a coarse grid and a refinement patch, by superposition of the
//! free-space Biot–Savart law (eq. 51; docs/refinement.md).
//!
//! Split the vorticity into the part inside the patch, `ω_in` (held on the fine grid), and the
//! rest, `ω_out` (held on the coarse cells outside the patch). The coarse level sees the
//! composite `ω_c = ω_out + R ω_in` (the restriction `R` of [`Patch`] writes the patch's cells).
//! Then, with `G∗` the free-space convolution of [`PoissonSolver::free_space`] on the grid named
//! by its subscript:
//!
//! * coarse: `ψ_c = G∗_c ω_c` on the whole coarse grid (what a one-level solver computes);
//! * fine: `ψ_f = G∗_f ω_in + ψ_out`, `ψ_out = P(ψ_c − G∗_box R ω_in)`.
//!
//! `ψ_c − G∗_box R ω_in` is the coarse field of the vorticity *outside* the patch (the patch's
//! own coarse contribution is removed exactly: the box grid has the coarse spacing, hence the
//! same discrete kernel), harmonic inside the patch and therefore well interpolated by the
//! cubic prolongation `P`; `G∗_f ω_in` is the patch's own vorticity at the fine resolution.
//! When all vorticity is inside the patch, `ψ_f = G∗_f ω_in` to rounding — a fine free-space
//! solve; when none is, `ψ_f = P ψ_c`.
//!
//! [`OuterStreamfunction`] computes `ψ_out` (one FFT solve on the box: the patch plus
//! 2 · [`crate::patch::MARGIN`] coarse cells); the two level solves are the ordinary ones of each
//! level's [`crate::FluidSolver`], the fine one with `ψ_out` added to its own solve (the outer
//! streamfunction [`crate::PatchedSolver`] owns and passes to the fine level's step). The box's transforms follow the levels'
//! precision ([`OuterStreamfunction::new_in`]).

use crate::grid::Grid;
use crate::patch::Patch;
use crate::poisson::{ext_index, PoissonSolver, Precision};

/// `ψ_out = P(ψ_c − G∗_box R ω_in)` on the ghosted fine nodes (module docs). Buffers and the
/// box's FFT plans are allocated in [`OuterStreamfunction::new`];
/// [`OuterStreamfunction::compute`] allocates nothing.
pub struct OuterStreamfunction {
    patch: Patch,
    boxed: PoissonSolver,
    /// `R ω_in` on the box (zero margin).
    box_omega: Vec<f64>,
    /// `G∗_box R ω_in`, ghosted box layout.
    box_psi: Vec<f64>,
    /// `ψ_c − G∗_box R ω_in` on the box nodes.
    outer: Vec<f64>,
}

impl OuterStreamfunction {
    /// Box solver (f64 transforms) and buffers for `patch`.
    pub fn new(patch: Patch) -> Self {
        Self::new_in(patch, Precision::F64)
    }

    /// [`Self::new`] with the box solve's transforms in `precision` (the levels' own
    /// [`crate::Params::precision`], docs/fluid.md "Single-precision Poisson").
    pub fn new_in(patch: Patch, precision: Precision) -> Self {
        let bg = patch.box_grid();
        let boxed = PoissonSolver::free_space_in(bg, precision);
        OuterStreamfunction {
            box_omega: bg.zeros(),
            box_psi: vec![0.0; boxed.ext_len()],
            outer: bg.zeros(),
            patch,
            boxed,
        }
    }

    /// The patch geometry.
    pub fn patch(&self) -> &Patch {
        &self.patch
    }

    /// Move the patch by `(di, dj)` whole coarse cells ([`Patch::translate`]); the box solve
    /// depends on the box's size and spacing only, so its plans and kernel are kept.
    pub fn translate(&mut self, di: isize, dj: isize) -> Result<(), crate::error::VpmError> {
        self.patch.translate(di, dj)
    }

    /// Length of a ghosted fine field, `(nx_f + 2)(ny_f + 2)`.
    pub fn fine_ext_len(&self) -> usize {
        let f = self.patch.fine();
        (f.nx + 2) * (f.ny + 2)
    }

    /// `out = ψ_out` (ghosted fine layout) from the coarse streamfunction `psi_c_ext` of the
    /// composite `ω_out + R omega_f` and the fine vorticity `omega_f` it was composed with:
    /// [`Self::prepare`] then [`Self::write`].
    pub fn compute(&mut self, psi_c_ext: &[f64], omega_f: &[f64], out: &mut [f64]) {
        self.prepare(omega_f);
        self.write(psi_c_ext, out);
    }

    /// `G∗_box R omega_f` (the box solve), kept for [`Self::write`].
    pub fn prepare(&mut self, omega_f: &[f64]) {
        self.patch.restrict_to_box(omega_f, &mut self.box_omega);
        self.boxed.solve(&self.box_omega, &mut self.box_psi);
    }

    /// `out = P(ψ_c − G∗_box R ω_f)` with the box solve of the last [`Self::prepare`].
    pub fn write(&mut self, psi_c_ext: &[f64], out: &mut [f64]) {
        let p = &self.patch;
        let c = p.coarse();
        assert_eq!(
            psi_c_ext.len(),
            (c.nx + 2) * (c.ny + 2),
            "ghosted coarse field size"
        );
        let bg: Grid = p.box_grid();
        for b in 0..bg.ny {
            for a in 0..bg.nx {
                let (i, j) = p.box_to_coarse(a, b);
                self.outer[b * bg.nx + a] = psi_c_ext[ext_index(c.nx, i as isize, j as isize)]
                    - self.box_psi[ext_index(bg.nx, a as isize, b as isize)];
            }
        }
        p.prolong_ext(&self.outer, out, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::Blob;
    use crate::velocity::velocity_from_streamfunction;

    fn field(g: &Grid, blobs: &[Blob]) -> Vec<f64> {
        g.sample(|x, y| blobs.iter().map(|b| b.omega(x, y)).sum())
    }

    /// The two-level solve as the patched solver composes it: both level solves and `ψ_out`.
    struct TwoLevel {
        outer: OuterStreamfunction,
        coarse: PoissonSolver,
        fine: PoissonSolver,
    }

    impl TwoLevel {
        fn patch(&self) -> &Patch {
            self.outer.patch()
        }
        fn coarse_ext_len(&self) -> usize {
            self.coarse.ext_len()
        }
        fn fine_ext_len(&self) -> usize {
            self.fine.ext_len()
        }
        /// `omega_c`: the coarse field outside the patch (its patch cells are overwritten).
        fn solve(&mut self, omega_c: &mut [f64], omega_f: &[f64], pc: &mut [f64], pf: &mut [f64]) {
            self.patch().clone().restrict_into(omega_f, omega_c);
            self.coarse.solve(omega_c, pc);
            self.fine.solve(omega_f, pf);
            let mut out = vec![0.0; pf.len()];
            self.outer.compute(pc, omega_f, &mut out);
            pf.iter_mut().zip(&out).for_each(|(a, b)| *a += b);
        }
    }

    /// Coarse cells of a patch over `[-0.25, 0.25]²` on the 2 × 1 domain `[-1, 1] × [-0.5, 0.5]`
    /// with `n` coarse cells per unit length.
    fn setup(n: usize, r: usize) -> TwoLevel {
        let c = Grid::new(2 * n, n, 2.0, 1.0, (-1.0, -0.5)).unwrap();
        let p = Patch::new(c, (3 * n / 4, n / 4), (n / 2, n / 2), r).unwrap();
        TwoLevel {
            coarse: PoissonSolver::free_space(c),
            fine: PoissonSolver::free_space(*p.fine()),
            outer: OuterStreamfunction::new(p),
        }
    }

    /// `(ω_c, ω_f)`: the blobs sampled on the coarse grid outside the patch and on the fine grid
    /// inside it (the patch cells of ω_c are left for `solve` to fill).
    fn split(t: &TwoLevel, blobs: &[Blob]) -> (Vec<f64>, Vec<f64>) {
        let p = t.patch();
        (field(p.coarse(), blobs), field(p.fine(), blobs))
    }

    fn fine_velocity_error(t: &mut TwoLevel, blobs: &[Blob]) -> f64 {
        let (mut wc, wf) = split(t, blobs);
        let (mut pc, mut pf) = (vec![0.0; t.coarse_ext_len()], vec![0.0; t.fine_ext_len()]);
        t.solve(&mut wc, &wf, &mut pc, &mut pf);
        let f = *t.patch().fine();
        let (mut u, mut v) = (f.zeros(), f.zeros());
        velocity_from_streamfunction(&f, &pf, (0.0, 0.0), &mut u, &mut v);
        let mut worst: f64 = 0.0;
        for l in 0..f.ny {
            for k in 0..f.nx {
                let (ue, ve) = blobs.iter().fold((0.0, 0.0), |a, b| {
                    let (p, q) = b.vel(f.x(k), f.y(l));
                    (a.0 + p, a.1 + q)
                });
                let i = l * f.nx + k;
                worst = worst.max((u[i] - ue).abs().max((v[i] - ve).abs()));
            }
        }
        worst
    }

    #[test]
    fn vorticity_inside_the_patch_gives_the_fine_free_space_solution() {
        let mut t = setup(32, 4);
        let inside = [Blob {
            xc: 0.02,
            yc: -0.03,
            s: 0.05,
            gam: 1.0,
        }];
        let (mut wc, wf) = split(&t, &inside);
        // Nothing outside the patch (the blob is < 1e-9 of its peak at the patch's edge).
        let p = t.patch().clone();
        let ((i0, j0), (mx, my)) = p.cells();
        let c = *p.coarse();
        for j in 0..c.ny {
            for i in 0..c.nx {
                if !((i0..i0 + mx).contains(&i) && (j0..j0 + my).contains(&j)) {
                    wc[j * c.nx + i] = 0.0;
                }
            }
        }
        let (mut pc, mut pf) = (vec![0.0; t.coarse_ext_len()], vec![0.0; t.fine_ext_len()]);
        t.solve(&mut wc, &wf, &mut pc, &mut pf);
        let mut direct = vec![0.0; t.fine_ext_len()];
        PoissonSolver::free_space(*p.fine()).solve(&wf, &mut direct);
        let scale = direct.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = pf
            .iter()
            .zip(&direct)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff < 1e-12 * scale,
            "max |ψ_f − G∗_f ω| = {diff} (scale {scale})"
        );
    }

    #[test]
    fn vorticity_outside_the_patch_is_seen_through_the_coarse_solve() {
        // One blob far outside: ψ_f = P ψ_c, and the fine velocity is as accurate as the coarse
        // grid's own (second order in h_c).
        let out = [Blob {
            xc: -0.6,
            yc: 0.1,
            s: 0.12,
            gam: 1.0,
        }];
        let e: Vec<f64> = [32, 64, 128]
            .iter()
            .map(|&n| fine_velocity_error(&mut setup(n, 2), &out))
            .collect();
        let (o1, o2) = ((e[0] / e[1]).log2(), (e[1] / e[2]).log2());
        assert!(o1 > 1.8 && o2 > 1.8, "orders {o1} {o2}, errors {e:?}");
    }

    #[test]
    fn a_narrow_vortex_in_the_patch_is_resolved_at_the_fine_spacing() {
        // A core of 1.5 coarse cells inside the patch plus a wide vortex outside. The two-level
        // velocity on the patch is as accurate as a one-level solve on the fine spacing over the
        // whole domain, and far better than the coarse grid alone.
        let n = 32;
        let hc = 1.0 / n as f64;
        let blobs = [
            Blob {
                xc: 0.03,
                yc: 0.01,
                s: 1.5 * hc,
                gam: 1.0,
            },
            Blob {
                xc: -0.55,
                yc: -0.05,
                s: 0.12,
                gam: -0.7,
            },
        ];
        let two_level = fine_velocity_error(&mut setup(n, 4), &blobs);
        // One level at the fine spacing (4 n cells per unit), error on the same nodes.
        let one_level = |m: usize| {
            let g = Grid::new(2 * m, m, 2.0, 1.0, (-1.0, -0.5)).unwrap();
            let w = field(&g, &blobs);
            let mut psi = vec![0.0; (g.nx + 2) * (g.ny + 2)];
            PoissonSolver::free_space(g).solve(&w, &mut psi);
            let (mut u, mut v) = (g.zeros(), g.zeros());
            velocity_from_streamfunction(&g, &psi, (0.0, 0.0), &mut u, &mut v);
            let mut worst: f64 = 0.0;
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let (x, y) = (g.x(i), g.y(j));
                    if x.abs() < 0.25 && y.abs() < 0.25 {
                        let (ue, ve) = blobs.iter().fold((0.0, 0.0), |a, b| {
                            let (p, q) = b.vel(x, y);
                            (a.0 + p, a.1 + q)
                        });
                        let k = j * g.nx + i;
                        worst = worst.max((u[k] - ue).abs().max((v[k] - ve).abs()));
                    }
                }
            }
            worst
        };
        let fine = one_level(4 * n);
        let coarse = one_level(n);
        assert!(
            two_level < 1.1 * fine && two_level < coarse / 8.0,
            "two-level {two_level:.3e}, one-level fine {fine:.3e}, coarse {coarse:.3e}"
        );
    }

    /// `new_in(.., F32)` runs the box solve in single precision: ψ_out agrees with the f64 box to
    /// the f32 transforms' rounding (< 1e-5 of its largest value) and is not the f64 field.
    #[test]
    fn the_box_solve_follows_the_requested_precision() {
        let t = setup(32, 2);
        let p = t.patch().clone();
        let blobs = [
            Blob {
                xc: 0.02,
                yc: -0.03,
                s: 0.05,
                gam: 1.0,
            },
            Blob {
                xc: -0.6,
                yc: 0.1,
                s: 0.08,
                gam: -0.7,
            },
        ];
        let (mut wc, wf) = split(&t, &blobs);
        p.restrict_into(&wf, &mut wc);
        let mut pc = vec![0.0; t.coarse_ext_len()];
        PoissonSolver::free_space(*p.coarse()).solve(&wc, &mut pc);
        let mut out = [vec![0.0; t.fine_ext_len()], vec![0.0; t.fine_ext_len()]];
        for (o, prec) in out.iter_mut().zip([Precision::F64, Precision::F32]) {
            let mut os = OuterStreamfunction::new_in(p.clone(), prec);
            assert_eq!(os.boxed.precision(), prec);
            os.compute(&pc, &wf, o);
        }
        let scale = out[0].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let diff = out[0]
            .iter()
            .zip(&out[1])
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            diff < 1e-5 * scale && diff > 0.0,
            "diff {diff:.3e}, scale {scale:.3e}"
        );
    }
}
