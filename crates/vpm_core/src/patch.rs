//! A refinement patch: a fine grid nested in a rectangle of whole coarse cells, and the two
//! transfers between the levels (docs/refinement.md).
//!
//! The patch covers coarse cells `i ∈ [i0, i0 + mx)`, `j ∈ [j0, j0 + my)`; each coarse cell holds
//! `r × r` fine cells of size `h_f = h_c / r`, so fine node `(k, l)` sits at
//! `x = x_c0 + i0 h_c + (k + ½) h_f` (cell-centred, as [`Grid`]).
//!
//! * **Restriction** `R`: a coarse cell of the patch gets the mean of its `r²` children. It
//!   conserves the circulation `Σ ω h²` exactly and is second-order accurate at the coarse node
//!   (the children's centroid is the parent's centre).
//! * **Transfers** between the levels that own the vorticity (docs/refinement.md): the fine
//!   level owns the patch minus a ring of `ring` coarse cells along its edge, the coarse level the
//!   rest. [`Patch::ring_to_coarse`] moves the fine vorticity in the ring onto the coarse nodes
//!   (cloud-in-cell), [`Patch::owned_to_fine`] moves the coarse vorticity in the fine-owned cells
//!   into their children (injection). Both conserve the circulation and the linear impulse
//!   exactly; a transfer into the parent cell's centre instead would shift vorticity leaving the
//!   fine level forward by up to `h_c/2` (measured: a vortex carried through the patch came out
//!   0.22 `h_c` ahead).
//! * **Prolongation** `P`: tensor-product 4-point Lagrange (cubic) interpolation from coarse
//!   nodes to fine nodes, exact for cubics, fourth-order for smooth fields. It reads the *box*:
//!   the patch's coarse cells plus a margin of [`MARGIN`] cells on each side, which is what the
//!   stencil of the outermost fine nodes (the ghost layer of a ghosted fine field) reaches.

use crate::error::{check, VpmError};
use crate::grid::Grid;
use crate::par;

/// Rows per block of a row loop over `n` rows on the pool (four blocks per thread).
pub(crate) fn row_block(n: usize) -> usize {
    n.div_ceil(4 * par::threads().max(1)).max(1)
}

/// Coarse cells around the patch that the prolongation stencil reads (and that the patch must
/// keep from the coarse domain's edge).
pub const MARGIN: usize = 2;

/// Smallest accepted refinement ratio.
pub const MIN_RATIO: usize = 2;
/// Largest accepted refinement ratio.
pub const MAX_RATIO: usize = 16;

/// Per fine node along one axis: first box node of the 4-point stencil and its weights.
#[derive(Debug, Clone)]
struct Axis {
    first: Vec<usize>,
    w: Vec<[f64; 4]>,
}

/// Lagrange weights of the nodes at −1, 0, 1, 2 for a point at `t ∈ [0, 1)`.
#[inline]
fn cubic_weights(t: f64) -> [f64; 4] {
    [
        -t * (t - 1.0) * (t - 2.0) / 6.0,
        (t + 1.0) * (t - 1.0) * (t - 2.0) / 2.0,
        -(t + 1.0) * t * (t - 2.0) / 2.0,
        (t + 1.0) * t * (t - 1.0) / 6.0,
    ]
}

impl Axis {
    /// Stencils of fine nodes `k = k_lo .. k_lo + n` (k may be −1 for a ghost node) of a patch
    /// with ratio `r`, in box coordinates (box node `a` is coarse node `i0 − MARGIN + a`).
    fn new(k_lo: isize, n: usize, r: usize) -> Self {
        let mut first = Vec::with_capacity(n);
        let mut w = Vec::with_capacity(n);
        for m in 0..n {
            let k = k_lo + m as isize;
            // Box coordinate of fine node k: g = MARGIN − ½ + (k + ½)/r = num / (2r), exactly.
            let num = (2 * MARGIN as isize - 1) * r as isize + 2 * k + 1;
            let den = 2 * r as isize;
            let base = num.div_euclid(den);
            let t = num.rem_euclid(den) as f64 / den as f64;
            first.push((base - 1) as usize);
            w.push(cubic_weights(t));
        }
        Axis { first, w }
    }
}

/// Geometry of a refinement patch and its transfer operators (module docs).
#[derive(Debug, Clone)]
pub struct Patch {
    coarse: Grid,
    fine: Grid,
    i0: usize,
    j0: usize,
    mx: usize,
    my: usize,
    r: usize,
    /// Stencils of the fine nodes, ghost layer included (`nx_f + 2` and `ny_f + 2` entries).
    ext_x: Axis,
    ext_y: Axis,
}

/// The refinement ratio `ratio` in [`MIN_RATIO`, `MAX_RATIO`], or the error naming it.
pub(crate) fn check_ratio(ratio: usize) -> Result<(), VpmError> {
    check(
        (MIN_RATIO..=MAX_RATIO).contains(&ratio),
        "ratio",
        ratio as f64,
        format!("an integer in [{MIN_RATIO}, {MAX_RATIO}]"),
    )
}

impl Patch {
    /// Patch over coarse cells `[i0, i0 + mx) × [j0, j0 + my)` of `coarse`, refined `ratio`
    /// times. The patch keeps [`MARGIN`] coarse cells from every edge of `coarse`, spans at least
    /// 4 coarse cells per direction, and the fine grid obeys [`Grid::new`]'s limits.
    pub fn new(
        coarse: Grid,
        (i0, j0): (usize, usize),
        (mx, my): (usize, usize),
        ratio: usize,
    ) -> Result<Self, VpmError> {
        check_ratio(ratio)?;
        for (name, m, n, axis) in [("mx", mx, coarse.nx, "nx"), ("my", my, coarse.ny, "ny")] {
            let hi = n.saturating_sub(2 * MARGIN);
            check(
                (4..=hi).contains(&m),
                name,
                m as f64,
                format!(
                    "an integer in [4, {hi}] (coarse cells: the patch keeps {MARGIN} cells from \
                     each edge of {axis} = {n})"
                ),
            )?;
        }
        for (name, o, m, n, axis) in [
            ("i0", i0, mx, coarse.nx, "nx"),
            ("j0", j0, my, coarse.ny, "ny"),
        ] {
            check(
                o >= MARGIN && o + m + MARGIN <= n,
                name,
                o as f64,
                format!(
                    "an integer in [{MARGIN}, {}] (patch of {m} cells {MARGIN} cells inside \
                     {axis} = {n})",
                    n as isize - (m + MARGIN) as isize
                ),
            )?;
        }
        let hc = coarse.h;
        let fine = Grid::new(
            mx * ratio,
            my * ratio,
            mx as f64 * hc,
            my as f64 * hc,
            (coarse.x0 + i0 as f64 * hc, coarse.y0 + j0 as f64 * hc),
        )?;
        Ok(Patch {
            coarse,
            fine,
            i0,
            j0,
            mx,
            my,
            r: ratio,
            ext_x: Axis::new(-1, fine.nx + 2, ratio),
            ext_y: Axis::new(-1, fine.ny + 2, ratio),
        })
    }

    /// The coarse grid.
    pub fn coarse(&self) -> &Grid {
        &self.coarse
    }

    /// The fine grid of the patch.
    pub fn fine(&self) -> &Grid {
        &self.fine
    }

    /// Refinement ratio `h_c / h_f`.
    pub fn ratio(&self) -> usize {
        self.r
    }

    /// First coarse cell `(i0, j0)` and size `(mx, my)` in coarse cells.
    pub fn cells(&self) -> ((usize, usize), (usize, usize)) {
        ((self.i0, self.j0), (self.mx, self.my))
    }

    /// The box: the patch's coarse cells plus [`MARGIN`] on each side, as a coarse-spaced grid.
    pub fn box_grid(&self) -> Grid {
        let (bx, by) = (self.mx + 2 * MARGIN, self.my + 2 * MARGIN);
        let hc = self.coarse.h;
        Grid {
            nx: bx,
            ny: by,
            h: hc,
            x0: self.coarse.x0 + (self.i0 - MARGIN) as f64 * hc,
            y0: self.coarse.y0 + (self.j0 - MARGIN) as f64 * hc,
        }
    }

    /// Mean of the `r²` children of coarse patch cell `(a, b)` (patch-local coarse indices).
    #[inline]
    fn child_mean(&self, f: &[f64], a: usize, b: usize) -> f64 {
        let (r, nxf) = (self.r, self.fine.nx);
        let mut s = 0.0;
        for l in b * r..(b + 1) * r {
            s += f[l * nxf + a * r..l * nxf + (a + 1) * r]
                .iter()
                .sum::<f64>();
        }
        s / (r * r) as f64
    }

    /// Restriction `R` (module docs): overwrite the patch cells of the coarse field `coarse`
    /// with the means of their children in the fine field `fine`; other cells are untouched.
    pub fn restrict_into(&self, fine: &[f64], coarse: &mut [f64]) {
        self.for_each_patch_cell(fine, coarse, |_, c, m| *c = m);
    }

    /// `coarse += R fine` on the patch cells (`sign` = 1) or `coarse −= R fine` (`sign` = −1);
    /// the two undo each other exactly on cells where either term is zero.
    pub fn restrict_add(&self, fine: &[f64], coarse: &mut [f64], sign: f64) {
        self.for_each_patch_cell(fine, coarse, |_, c, m| *c += sign * m);
    }

    /// `f(ring, coarse value, mean of the children)` for every patch cell; `ring` is the cell's
    /// distance (coarse cells) from the patch's edge, 0 for the outermost cells.
    fn for_each_patch_cell(
        &self,
        fine: &[f64],
        coarse: &mut [f64],
        f: impl Fn(usize, &mut f64, f64) + Sync + Send,
    ) {
        assert_eq!(fine.len(), self.fine.len(), "fine field size");
        assert_eq!(coarse.len(), self.coarse.len(), "coarse field size");
        let nxc = self.coarse.nx;
        // The patch's coarse rows in blocks on the pool (each cell on its own: no order to keep).
        let per = row_block(self.my);
        let rows = &mut coarse[self.j0 * nxc..(self.j0 + self.my) * nxc];
        par::for_chunks(rows, per * nxc, |k, block| {
            for (r, row) in block.chunks_mut(nxc).enumerate() {
                let b = k * per + r;
                for a in 0..self.mx {
                    let d = a.min(b).min(self.mx - 1 - a).min(self.my - 1 - b);
                    let m = self.child_mean(fine, a, b);
                    f(d, &mut row[self.i0 + a], m);
                }
            }
        });
    }

    /// Whether patch cell `(a, b)` (patch-local coarse indices) lies in the ring of `ring` cells.
    #[inline]
    fn in_ring(&self, a: usize, b: usize, ring: usize) -> bool {
        a.min(b).min(self.mx - 1 - a).min(self.my - 1 - b) < ring
    }

    /// Move the fine vorticity in the ring of `ring` coarse cells into the coarse level: each
    /// fine node is a particle of circulation `ω h_f²` shared among its 2 × 2 nearest coarse
    /// nodes by area weights (cloud-in-cell, which conserves the circulation and the linear
    /// impulse); the fine nodes become zero. Weights that land on fine-owned cells are moved back
    /// by the [`Patch::owned_to_fine`] that follows.
    pub fn ring_to_coarse(&self, fine: &mut [f64], coarse: &mut [f64], ring: usize) {
        assert_eq!(fine.len(), self.fine.len(), "fine field size");
        assert_eq!(coarse.len(), self.coarse.len(), "coarse field size");
        let (r, nxf) = (self.r, self.fine.nx);
        for b in 0..self.my {
            for a in 0..self.mx {
                if !self.in_ring(a, b, ring) {
                    continue;
                }
                for l in b * r..(b + 1) * r {
                    for k in a * r..(a + 1) * r {
                        let w = std::mem::take(&mut fine[l * nxf + k]);
                        self.deposit(k, l, w, coarse);
                    }
                }
            }
        }
    }

    /// Coarse node index and weight of the upper neighbour for fine index `k` along an axis
    /// whose patch starts at coarse cell `o` (cloud-in-cell).
    #[inline]
    fn cic(&self, k: usize, o: usize) -> (usize, f64) {
        let g = o as f64 - 0.5 + (k as f64 + 0.5) / self.r as f64;
        let lo = g.floor();
        (lo as usize, g - lo)
    }

    /// Share the circulation `w h_f²` of fine node `(k, l)` among its 2 × 2 nearest coarse
    /// nodes by area weights (cloud-in-cell: moments 0 and 1 exact).
    #[inline]
    fn deposit(&self, k: usize, l: usize, w: f64, coarse: &mut [f64]) {
        if w == 0.0 {
            return;
        }
        let w = w * (1.0 / (self.r * self.r) as f64);
        let nxc = self.coarse.nx;
        let (jl, ty) = self.cic(l, self.j0);
        let (il, tx) = self.cic(k, self.i0);
        let n = jl * nxc + il;
        coarse[n] += w * (1.0 - tx) * (1.0 - ty);
        coarse[n + 1] += w * tx * (1.0 - ty);
        coarse[n + nxc] += w * (1.0 - tx) * ty;
        coarse[n + nxc + 1] += w * tx * ty;
    }

    /// Whether the patch moved by `(di, dj)` coarse cells keeps [`MARGIN`] cells from every
    /// edge of the coarse grid.
    pub fn can_translate(&self, di: isize, dj: isize) -> bool {
        let (i0, j0) = (self.i0 as isize + di, self.j0 as isize + dj);
        let m = MARGIN as isize;
        i0 >= m
            && j0 >= m
            && i0 + (self.mx + MARGIN) as isize <= self.coarse.nx as isize
            && j0 + (self.my + MARGIN) as isize <= self.coarse.ny as isize
    }

    /// Move the patch by `(di, dj)` whole coarse cells (geometry only, the fine grid's origin as
    /// [`Patch::new`] computes it, so a moved patch equals a new one at the same place).
    /// [`VpmError::InvalidParameter`] if it would come closer than [`MARGIN`] cells to the
    /// coarse grid's edge.
    pub fn translate(&mut self, di: isize, dj: isize) -> Result<(), VpmError> {
        check(
            self.can_translate(di, dj),
            "patch shift",
            (di.abs().max(dj.abs())) as f64,
            format!(
                "a shift keeping the patch {MARGIN} coarse cells inside the {} x {} grid",
                self.coarse.nx, self.coarse.ny
            ),
        )?;
        self.i0 = (self.i0 as isize + di) as usize;
        self.j0 = (self.j0 as isize + dj) as usize;
        let hc = self.coarse.h;
        self.fine.x0 = self.coarse.x0 + self.i0 as f64 * hc;
        self.fine.y0 = self.coarse.y0 + self.j0 as f64 * hc;
        Ok(())
    }

    /// The fine vorticity of this patch re-placed on the patch moved by `(di, dj)` coarse cells
    /// (docs/moving-patch.md): a fine node that the moved patch covers keeps its value at its
    /// (unchanged) position, `moved[l − dj·r][k − di·r] = fine[l][k]`; one it does not cover goes
    /// to the coarse level by cloud-in-cell (as [`Patch::ring_to_coarse`]). `moved` is
    /// overwritten; nodes of the moved patch outside this one get zero. Circulation and linear
    /// impulse are conserved exactly (the copy moves nothing, cloud-in-cell keeps moments 0 and
    /// 1). Call [`Patch::translate`] after it, then the two ownership transfers on the moved
    /// patch.
    pub fn shift_fine(
        &self,
        di: isize,
        dj: isize,
        fine: &[f64],
        moved: &mut [f64],
        coarse: &mut [f64],
    ) {
        assert_eq!(fine.len(), self.fine.len(), "fine field size");
        assert_eq!(moved.len(), self.fine.len(), "moved fine field size");
        assert_eq!(coarse.len(), self.coarse.len(), "coarse field size");
        let (nxf, nyf) = (self.fine.nx as isize, self.fine.ny as isize);
        let r = self.r as isize;
        let (sx, sy) = (di * r, dj * r);
        moved.fill(0.0);
        for l in 0..nyf {
            let ln = l - sy;
            for k in 0..nxf {
                let w = fine[(l * nxf + k) as usize];
                let kn = k - sx;
                if (0..nxf).contains(&kn) && (0..nyf).contains(&ln) {
                    moved[(ln * nxf + kn) as usize] = w;
                } else {
                    self.deposit(k as usize, l as usize, w, coarse);
                }
            }
        }
    }

    /// Move the coarse vorticity in the fine-owned cells (the patch minus the ring of `ring`
    /// cells) into the fine level (each child gets its parent's value, the parent becomes zero).
    pub fn owned_to_fine(&self, coarse: &mut [f64], fine: &mut [f64], ring: usize) {
        assert_eq!(fine.len(), self.fine.len(), "fine field size");
        assert_eq!(coarse.len(), self.coarse.len(), "coarse field size");
        let (r, nxf, nxc) = (self.r, self.fine.nx, self.coarse.nx);
        for b in 0..self.my {
            for a in 0..self.mx {
                let n = (self.j0 + b) * nxc + self.i0 + a;
                if !self.in_ring(a, b, ring) && coarse[n] != 0.0 {
                    let w = std::mem::take(&mut coarse[n]);
                    for l in b * r..(b + 1) * r {
                        fine[l * nxf + a * r..l * nxf + (a + 1) * r]
                            .iter_mut()
                            .for_each(|f| *f += w);
                    }
                }
            }
        }
    }

    /// Restriction `R` onto the box ([`Patch::box_grid`], row-major): the patch cells get the
    /// means of their children, the margin gets zero.
    pub fn restrict_to_box(&self, fine: &[f64], boxed: &mut [f64]) {
        assert_eq!(fine.len(), self.fine.len(), "fine field size");
        let bx = self.mx + 2 * MARGIN;
        assert_eq!(boxed.len(), bx * (self.my + 2 * MARGIN), "box field size");
        boxed.fill(0.0);
        let per = row_block(self.my);
        let rows = &mut boxed[MARGIN * bx..(MARGIN + self.my) * bx];
        par::for_chunks(rows, per * bx, |k, block| {
            for (r, row) in block.chunks_mut(bx).enumerate() {
                let b = k * per + r;
                for a in 0..self.mx {
                    row[a + MARGIN] = self.child_mean(fine, a, b);
                }
            }
        });
    }

    /// Copy the box nodes of a coarse field into `boxed` (row-major box layout).
    pub fn coarse_to_box(&self, coarse: &[f64], boxed: &mut [f64]) {
        assert_eq!(coarse.len(), self.coarse.len(), "coarse field size");
        let (bx, by) = (self.mx + 2 * MARGIN, self.my + 2 * MARGIN);
        assert_eq!(boxed.len(), bx * by, "box field size");
        let nxc = self.coarse.nx;
        for b in 0..by {
            let (i, j) = self.box_to_coarse(0, b);
            boxed[b * bx..(b + 1) * bx].copy_from_slice(&coarse[j * nxc + i..j * nxc + i + bx]);
        }
    }

    /// Coarse index of box node `(a, b)`.
    #[inline]
    pub fn box_to_coarse(&self, a: usize, b: usize) -> (usize, usize) {
        (self.i0 + a - MARGIN, self.j0 + b - MARGIN)
    }

    /// Whether coarse cell `(i, j)` is one of the patch's cells.
    #[inline]
    pub fn covers(&self, i: usize, j: usize) -> bool {
        (self.i0..self.i0 + self.mx).contains(&i) && (self.j0..self.j0 + self.my).contains(&j)
    }

    /// Prolongation `P` (module docs) of a box field (`box_grid()` nodes, row-major) onto the
    /// fine nodes *and* the fine ghost layer: `out` has `(nx_f + 2)(ny_f + 2)` values in the
    /// ghosted layout of [`crate::poisson::ext_index`]. `out += P(boxed)` if `add`, else `=`.
    pub fn prolong_ext(&self, boxed: &[f64], out: &mut [f64], add: bool) {
        let bx = self.mx + 2 * MARGIN;
        assert_eq!(boxed.len(), bx * (self.my + 2 * MARGIN), "box field size");
        let (ex, ey) = (&self.ext_x, &self.ext_y);
        let nxe = ex.first.len();
        assert_eq!(out.len(), nxe * ey.first.len(), "ghosted fine field size");
        // Rows in blocks on the pool; each value is computed as on one thread.
        let per = row_block(ey.first.len());
        par::for_chunks(out, per * nxe, |k, rows| {
            for (r, row) in rows.chunks_mut(nxe).enumerate() {
                let l = k * per + r;
                let (fy, wy) = (ey.first[l], &ey.w[l]);
                for (o, (&fx, wx)) in row.iter_mut().zip(ex.first.iter().zip(&ex.w)) {
                    let mut s = 0.0;
                    for (q, wyq) in wy.iter().enumerate() {
                        let base = (fy + q) * bx + fx;
                        let c = &boxed[base..base + 4];
                        s += wyq * (wx[0] * c[0] + wx[1] * c[1] + wx[2] * c[2] + wx[3] * c[3]);
                    }
                    if add {
                        *o += s;
                    } else {
                        *o = s;
                    }
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::lcg;

    fn coarse() -> Grid {
        Grid::new(32, 16, 2.0, 1.0, (-1.0, -0.5)).unwrap()
    }

    #[test]
    fn bad_geometry_names_the_parameter_and_its_range() {
        let c = coarse();
        let msg = |e: VpmError| e.to_string();
        assert!(msg(Patch::new(c, (4, 4), (8, 8), 1).unwrap_err()).contains("ratio"));
        assert!(msg(Patch::new(c, (4, 4), (3, 8), 2).unwrap_err()).contains("mx"));
        let e = msg(Patch::new(c, (1, 4), (8, 8), 2).unwrap_err());
        assert!(e.contains("i0") && e.contains("[2, 22]"), "{e}");
        let e = msg(Patch::new(c, (4, 7), (8, 8), 2).unwrap_err());
        assert!(e.contains("j0") && e.contains("[2, 6]"), "{e}");
        assert!(Patch::new(c, (2, 2), (28, 12), 4).is_ok());
    }

    #[test]
    fn fine_grid_nests_in_whole_coarse_cells() {
        let p = Patch::new(coarse(), (5, 3), (10, 6), 4).unwrap();
        let (c, f) = (p.coarse(), p.fine());
        assert_eq!((f.nx, f.ny), (40, 24));
        assert!((f.h * 4.0 - c.h).abs() < 1e-15);
        // The four children of coarse cell (5, 3) are centred on it.
        let cx = (f.x(0) + f.x(1) + f.x(2) + f.x(3)) / 4.0;
        let cy = (f.y(0) + f.y(1) + f.y(2) + f.y(3)) / 4.0;
        assert!((cx - c.x(5)).abs() < 1e-14 && (cy - c.y(3)).abs() < 1e-14);
        let b = p.box_grid();
        assert!((b.x(0) - c.x(3)).abs() < 1e-14 && (b.y(0) - c.y(1)).abs() < 1e-14);
        assert!(p.covers(5, 3) && p.covers(14, 8) && !p.covers(15, 8) && !p.covers(5, 2));
    }

    #[test]
    fn restriction_conserves_circulation_and_touches_only_the_patch_cells() {
        for r in [2, 3, 4] {
            let p = Patch::new(coarse(), (6, 4), (12, 8), r).unwrap();
            let (c, f) = (*p.coarse(), *p.fine());
            let mut seed = 7;
            let wf: Vec<f64> = (0..f.len()).map(|_| lcg(&mut seed) - 0.5).collect();
            let mut wc = vec![9.0; c.len()];
            p.restrict_into(&wf, &mut wc);
            let mut inside = 0.0;
            for j in 0..c.ny {
                for i in 0..c.nx {
                    let w = wc[j * c.nx + i];
                    if p.covers(i, j) {
                        inside += w * c.h * c.h;
                    } else {
                        assert_eq!(w, 9.0, "cell ({i}, {j}) outside the patch was written");
                    }
                }
            }
            let fine_total = f.integrate(&wf);
            assert!(
                (inside - fine_total).abs() < 1e-13,
                "r {r}: {inside} vs {fine_total}"
            );
            let bg = p.box_grid();
            let mut wb = bg.zeros();
            p.restrict_to_box(&wf, &mut wb);
            assert!((bg.integrate(&wb) - fine_total).abs() < 1e-13);
        }
    }

    /// The smooth field of the convergence tests.
    fn smooth(x: f64, y: f64) -> f64 {
        (3.0 * x).sin() * (2.0 * y + 0.3).cos()
    }

    /// The convergence tests' coarse grid of `2n × n` cells on [−1, 1] × [−0.5, 0.5] and a patch
    /// of the same extent at every `n`, refined 4 times.
    fn halving_case(n: usize) -> (Grid, Patch) {
        let c = Grid::new(2 * n, n, 2.0, 1.0, (-1.0, -0.5)).unwrap();
        let p = Patch::new(c, (n / 2, n / 4), (n, n / 2), 4).unwrap();
        (c, p)
    }

    /// `err` at n = 16, 32, 64 ([`halving_case`]) and the two observed orders.
    fn halving_orders(err: impl Fn(usize) -> f64) -> (Vec<f64>, f64, f64) {
        let e: Vec<f64> = [16, 32, 64].iter().map(|&n| err(n)).collect();
        let (o1, o2) = ((e[0] / e[1]).log2(), (e[1] / e[2]).log2());
        (e, o1, o2)
    }

    #[test]
    fn restriction_of_a_smooth_field_is_second_order_at_the_coarse_nodes() {
        let err = |n: usize| {
            let (c, p) = halving_case(n);
            let mut wc = c.zeros();
            p.restrict_into(&p.fine().sample(smooth), &mut wc);
            let mut worst: f64 = 0.0;
            for j in 0..c.ny {
                for i in 0..c.nx {
                    if p.covers(i, j) {
                        worst = worst.max((wc[j * c.nx + i] - smooth(c.x(i), c.y(j))).abs());
                    }
                }
            }
            worst
        };
        let (e, o1, o2) = halving_orders(err);
        assert!(
            (1.9..2.1).contains(&o1) && (1.9..2.1).contains(&o2),
            "orders {o1} {o2}, {e:?}"
        );
    }

    /// Value of the ghosted fine field at fine node (k, l), k, l ∈ [−1, n].
    fn at(p: &Patch, ext: &[f64], k: isize, l: isize) -> f64 {
        ext[crate::poisson::ext_index(p.fine().nx, k, l)]
    }

    #[test]
    fn prolongation_is_exact_for_cubics_on_every_fine_and_ghost_node() {
        for r in [2, 3, 4] {
            let p = Patch::new(coarse(), (5, 3), (10, 6), r).unwrap();
            let cubic =
                |x: f64, y: f64| 0.3 + x - 2.0 * y + x * x * y - 0.7 * y * y * y + x * x * x;
            let bg = p.box_grid();
            let boxed = bg.sample(cubic);
            let f = *p.fine();
            let mut ext = vec![0.0; (f.nx + 2) * (f.ny + 2)];
            p.prolong_ext(&boxed, &mut ext, false);
            let mut worst: f64 = 0.0;
            for l in -1..=f.ny as isize {
                for k in -1..=f.nx as isize {
                    let x = f.x0 + (k as f64 + 0.5) * f.h;
                    let y = f.y0 + (l as f64 + 0.5) * f.h;
                    worst = worst.max((at(&p, &ext, k, l) - cubic(x, y)).abs());
                }
            }
            assert!(worst < 1e-12, "ratio {r}: max error {worst}");
            // `add` accumulates.
            p.prolong_ext(&boxed, &mut ext, true);
            let (x, y) = (f.x(3), f.y(2));
            assert!((at(&p, &ext, 3, 2) - 2.0 * cubic(x, y)).abs() < 1e-12);
        }
    }

    #[test]
    fn transfers_between_the_levels_conserve_circulation_and_impulse_exactly() {
        let p = Patch::new(coarse(), (6, 4), (12, 8), 3).unwrap();
        let (c, f) = (*p.coarse(), *p.fine());
        let mut seed = 3;
        let mut wf: Vec<f64> = (0..f.len()).map(|_| lcg(&mut seed) - 0.5).collect();
        let mut wc: Vec<f64> = (0..c.len()).map(|_| lcg(&mut seed) - 0.5).collect();
        let moments = |wc: &[f64], wf: &[f64]| crate::test_support::moments(&[(&c, wc), (&f, wf)]);
        let m0 = moments(&wc, &wf);
        p.ring_to_coarse(&mut wf, &mut wc, 2);
        let m1 = moments(&wc, &wf);
        p.owned_to_fine(&mut wc, &mut wf, 2);
        let m2 = moments(&wc, &wf);
        for k in 0..3 {
            assert!(
                (m0[k] - m1[k]).abs() < 1e-12,
                "ring, moment {k}: {} vs {}",
                m0[k],
                m1[k]
            );
            assert!(
                (m1[k] - m2[k]).abs() < 1e-12,
                "owned, moment {k}: {} vs {}",
                m1[k],
                m2[k]
            );
        }
        // Afterwards the fine level is zero in the ring, the coarse level on the owned cells.
        for l in 0..f.ny {
            for k in 0..f.nx {
                let (a, b) = (k / 3, l / 3);
                if a < 2 || b < 2 || a >= 10 || b >= 6 {
                    assert_eq!(wf[l * f.nx + k], 0.0);
                }
            }
        }
        for b in 2..6 {
            for a in 2..10 {
                assert_eq!(wc[(4 + b) * c.nx + 6 + a], 0.0);
            }
        }
        // restrict_add(+1) then (−1) restores the coarse field where one term is zero.
        let before = wc.clone();
        p.restrict_add(&wf, &mut wc, 1.0);
        p.restrict_add(&wf, &mut wc, -1.0);
        assert_eq!(before, wc);
    }

    #[test]
    fn prolongation_of_a_smooth_field_converges_at_fourth_order() {
        // sin·cos sampled on coarse grids of halving h (patch of the same extent, ratio 4).
        let err = |n: usize| {
            let (c, p) = halving_case(n);
            let mut boxed = p.box_grid().zeros();
            p.coarse_to_box(&c.sample(smooth), &mut boxed);
            let f = *p.fine();
            let mut ext = vec![0.0; (f.nx + 2) * (f.ny + 2)];
            p.prolong_ext(&boxed, &mut ext, false);
            let mut worst: f64 = 0.0;
            for l in 0..f.ny {
                for k in 0..f.nx {
                    let e = at(&p, &ext, k as isize, l as isize) - smooth(f.x(k), f.y(l));
                    worst = worst.max(e.abs());
                }
            }
            worst
        };
        let (e, o1, o2) = halving_orders(err);
        assert!(o1 > 3.6 && o2 > 3.6, "orders {o1} {o2}, errors {e:?}");
    }
}
