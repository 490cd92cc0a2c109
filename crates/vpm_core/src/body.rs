//! Bodies as fields (Algorithm 1, step 3, the mappings `G` and `H` of eq. 54a): a mollified
//! characteristic function `χ` from a signed distance `d` (negative inside) and a rigid-body
//! velocity `u_s = V + Ω × (x − x_c)`.
//!
//! `χ = ½ + ½ cos(π · clamp((d + ε/2)/ε, 0, 1))` — 1 for `d ≤ −ε/2` (inside), 0 for `d ≥ ε/2`,
//! ½ on the surface; `ε = eps_factor · h` with `eps_factor = 2√2` by default.
//!
//! Each body is rasterised only inside its bounding box (bounding radius + ε + one cell) into a
//! box-local buffer whose capacity is fixed when the body is added, so pose updates
//! ([`crate::FluidSolver::set_pose`]) and re-rasterisation allocate nothing.

use crate::error::VpmError;
use crate::grid::Grid;

/// Signed-distance callback in the body frame (`x`, `y` relative to the body centre, before
/// rotation by the body angle); negative inside.
pub type SdfFn = Box<dyn Fn(f64, f64) -> f64 + Send + Sync>;

/// Body geometry.
pub enum Shape {
    /// Circle of radius `r` (exact signed distance).
    Circle {
        /// Radius (m).
        r: f64,
    },
    /// Ellipse with semi-axes `a` (body x) and `b` (body y).
    ///
    /// Signed distance: the first-order approximation `d ≈ k0 (k0 − 1)/k1`, `k0 = |(x/a, y/b)|`,
    /// `k1 = |(x/a², y/b²)|` (exact on the surface and to first order across it, which is all the
    /// mollification band of width ε needs; error `O(d²κ)`).
    Ellipse {
        /// Semi-axis along the body x axis (m).
        a: f64,
        /// Semi-axis along the body y axis (m).
        b: f64,
    },
    /// Any shape from a signed-distance callback in the body frame.
    Sdf {
        /// Signed distance, negative inside.
        f: SdfFn,
        /// Bounding radius about the centre (m); `None` rasterises the whole grid.
        radius: Option<f64>,
    },
    /// A static shape given as signed distances sampled at the cell centres (world frame, e.g.
    /// evaluated by a vectorised Python callable). The pose only sets the reference point for
    /// `u_s` and moments; the shape does not move.
    Sampled {
        /// `nx·ny` signed distances.
        d: Vec<f64>,
    },
}

impl Shape {
    /// Signed distance at body-frame coordinates.
    #[inline]
    pub fn sdf(&self, x: f64, y: f64) -> f64 {
        match self {
            Shape::Circle { r } => (x * x + y * y).sqrt() - r,
            Shape::Ellipse { a, b } => {
                let k0 = ((x / a).powi(2) + (y / b).powi(2)).sqrt();
                let k1 = ((x / (a * a)).powi(2) + (y / (b * b)).powi(2)).sqrt();
                if k1 == 0.0 {
                    -a.min(*b)
                } else {
                    k0 * (k0 - 1.0) / k1
                }
            }
            Shape::Sdf { f, .. } => f(x, y),
            Shape::Sampled { .. } => f64::NAN,
        }
    }

    /// Smallest half-thickness (inscribed radius) of a built-in shape; `None` for callbacks and
    /// sampled shapes.
    pub fn half_thickness(&self) -> Option<f64> {
        match self {
            Shape::Circle { r } => Some(*r),
            Shape::Ellipse { a, b } => Some(a.min(*b)),
            Shape::Sdf { .. } | Shape::Sampled { .. } => None,
        }
    }

    /// The effective-surface offset used for this shape: `min(δ, max(0, t − 0.356 ε))`, `t` its
    /// half-thickness, so that the mask `mollify(d + δ, ε)` keeps a core with `w ≥ 0.95`
    /// (`w(s = 0.144) = 0.95`): on bodies only ~3 cells thick (Table II links) a larger shift
    /// leaves no rigid core and the force ripples at the cell-crossing frequency
    /// (docs/fluid.md, "Body representation").
    pub fn offset(&self, delta: f64, eps: f64) -> f64 {
        match self.half_thickness() {
            Some(t) => delta.min((t - 0.356 * eps).max(0.0)),
            None => delta,
        }
    }

    pub fn radius(&self) -> Option<f64> {
        match self {
            Shape::Circle { r } => Some(*r),
            Shape::Ellipse { a, b } => Some(a.max(*b)),
            Shape::Sdf { radius, .. } => *radius,
            Shape::Sampled { .. } => None,
        }
    }
}

/// Mollified characteristic function of a signed distance.
#[inline]
pub fn mollify(d: f64, eps: f64) -> f64 {
    let s = (d + 0.5 * eps) / eps;
    // Outside the band the value is exactly 1 or 0 (what cos(0) and cos(π) give in f64), without
    // the cosine: most cells of a body's box are inside or outside it.
    if s <= 0.0 {
        1.0
    } else if s >= 1.0 {
        0.0
    } else {
        0.5 + 0.5 * (std::f64::consts::PI * s).cos()
    }
}

/// Rigid-body pose and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// Centre (m), the reference point of the rigid motion and of the moments.
    pub x: f64,
    /// Centre (m).
    pub y: f64,
    /// Orientation (rad) of the body x axis.
    pub angle: f64,
    /// Velocity of the centre (m/s).
    pub vx: f64,
    /// Velocity of the centre (m/s).
    pub vy: f64,
    /// Angular velocity (rad/s), counter-clockwise.
    pub omega: f64,
}

impl Pose {
    /// The pose at `(x, y)`, angle `angle` (rad), with rigid velocity `vel = (vx, vy, omega)`.
    pub const fn moving(x: f64, y: f64, angle: f64, vel: (f64, f64, f64)) -> Self {
        Pose {
            x,
            y,
            angle,
            vx: vel.0,
            vy: vel.1,
            omega: vel.2,
        }
    }

    /// The pose at `(x, y)`, angle `angle` (rad), at rest.
    pub const fn at(x: f64, y: f64, angle: f64) -> Self {
        Self::moving(x, y, angle, (0.0, 0.0, 0.0))
    }
}

/// Half-width (m) of the square raster box of a body of bounding radius `r`: the body, the
/// mollification band ε/2 of Eq. (54a) and one cell of stencil reach `h`.
pub fn box_half_width(r: f64, eps: f64, h: f64) -> f64 {
    r + 0.5 * eps + h
}

/// Cell range of a body's box: columns `i0..i1`, rows `j0..j1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CellBox {
    /// First column.
    pub i0: usize,
    /// One past the last column.
    pub i1: usize,
    /// First row.
    pub j0: usize,
    /// One past the last row.
    pub j1: usize,
}

impl CellBox {
    /// Columns in the box.
    pub fn width(&self) -> usize {
        self.i1 - self.i0
    }
    /// Cells in the box.
    pub fn len(&self) -> usize {
        (self.i1 - self.i0) * (self.j1 - self.j0)
    }
    /// True if the box has no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A body: shape, pose and its rasterised `χ` on a box of the grid.
pub struct Body {
    /// Geometry.
    pub shape: Shape,
    /// Current pose and rigid velocity.
    pub pose: Pose,
    /// Box of the last rasterisation.
    pub cells: CellBox,
    /// `χ` on `cells` (row-major within the box); capacity fixed at creation.
    pub chi: Vec<f64>,
    /// Penalization mask `w = mollify(d + δ, ε)` on `cells` (the body shrunk by the
    /// effective-surface offset δ, see [`crate::Params::surface_offset`]); same capacity.
    pub pen: Vec<f64>,
    /// Linear momentum `ρ∫χu` (52a) of the previous evaluation and its time.
    pub(crate) p_prev: Option<(f64, [f64; 3])>,
    /// Projection force/moment of the last step (52a–b), about the centre.
    pub(crate) f_proj: [f64; 3],
    /// Penalization force/moment of the last step (55c–d), about the centre.
    pub(crate) f_pen: [f64; 3],
}

impl Body {
    /// New body; checks the pose against the domain and reserves its box buffer.
    pub fn new(
        shape: Shape,
        pose: Pose,
        grid: &Grid,
        eps: f64,
        index: usize,
    ) -> Result<Self, VpmError> {
        if let Shape::Sampled { d } = &shape {
            grid.check_field("sdf", d)?;
        }
        let mut b = Body {
            shape,
            pose,
            cells: CellBox::default(),
            chi: Vec::new(),
            pen: Vec::new(),
            p_prev: None,
            f_proj: [0.0; 3],
            f_pen: [0.0; 3],
        };
        let cb = b.cell_box(grid, eps, index)?;
        let cap = match b.shape.radius() {
            // Box side is at most ceil(2(R + ε)/h) + 3 cells whatever the centre position.
            Some(r) => {
                let side = (2.0 * (r + eps) / grid.h).ceil() as usize + 3;
                (side * side).min(grid.len())
            }
            None => grid.len(),
        };
        b.chi = Vec::with_capacity(cap.max(cb.len()));
        b.pen = Vec::with_capacity(cap.max(cb.len()));
        Ok(b)
    }

    /// Bounding box of the body incl. the band `ε/2` (+ one cell); error if it leaves the grid.
    pub fn cell_box(&self, grid: &Grid, eps: f64, index: usize) -> Result<CellBox, VpmError> {
        let Some(r) = self.shape.radius() else {
            return Ok(CellBox {
                i0: 0,
                i1: grid.nx,
                j0: 0,
                j1: grid.ny,
            });
        };
        let ext = grid.extent();
        let rr = box_half_width(r, eps, grid.h);
        let bbox = [
            self.pose.x - rr,
            self.pose.x + rr,
            self.pose.y - rr,
            self.pose.y + rr,
        ];
        let finite = bbox.iter().all(|v| v.is_finite());
        if !finite || bbox[0] < ext[0] || bbox[1] > ext[1] || bbox[2] < ext[2] || bbox[3] > ext[3] {
            return Err(VpmError::BodyOutsideDomain {
                body: index,
                bbox,
                domain: ext,
            });
        }
        let to_i = |x: f64, x0: f64, n: usize| (((x - x0) / grid.h - 0.5).max(0.0) as usize).min(n);
        Ok(CellBox {
            i0: to_i(bbox[0], grid.x0, grid.nx),
            i1: (to_i(bbox[1], grid.x0, grid.nx) + 2).min(grid.nx),
            j0: to_i(bbox[2], grid.y0, grid.ny),
            j1: (to_i(bbox[3], grid.y0, grid.ny) + 2).min(grid.ny),
        })
    }

    /// Rasterise `χ = mollify(d, ε)` and the penalization mask `w = mollify(d + δ, ε)` on the
    /// body's box (Eq. 54a, mapping `G`); `delta ∈ [0, ε/2]` (the mask lies inside `χ`'s box).
    /// Allocation-free.
    pub fn rasterise(
        &mut self,
        grid: &Grid,
        eps: f64,
        delta: f64,
        index: usize,
    ) -> Result<(), VpmError> {
        let cb = self.cell_box(grid, eps, index)?;
        self.cells = cb;
        self.chi.clear();
        self.pen.clear();
        let delta = self.shape.offset(delta, eps);
        let (c, s) = (self.pose.angle.cos(), self.pose.angle.sin());
        for j in cb.j0..cb.j1 {
            let dy = grid.y(j) - self.pose.y;
            for i in cb.i0..cb.i1 {
                let d = match &self.shape {
                    Shape::Sampled { d } => d[j * grid.nx + i],
                    sh => {
                        let dx = grid.x(i) - self.pose.x;
                        // Rotate into the body frame: R(−θ)(x − x_c).
                        sh.sdf(c * dx + s * dy, -s * dx + c * dy)
                    }
                };
                self.chi.push(mollify(d, eps));
                self.pen.push(mollify(d + delta, eps));
            }
        }
        Ok(())
    }

    /// Rigid-body velocity `u_s = V + Ω × (x − x_c)` at a point (Eq. 54a, mapping `H`).
    #[inline]
    pub fn velocity_at(&self, x: f64, y: f64) -> (f64, f64) {
        let p = &self.pose;
        (p.vx - p.omega * (y - p.y), p.vy + p.omega * (x - p.x))
    }

    /// Calls `f(χ, n, x, y)` for every cell of the box with `χ > 0`, row by row (the order in
    /// which the χ-weighted sums over the body are taken): `n` is the cell's index in the grid
    /// field and `(x, y)` its centre.
    #[inline]
    pub fn for_each_covered_cell(&self, grid: &Grid, f: impl FnMut(f64, usize, f64, f64)) {
        self.for_each_positive(&self.chi, grid, f);
    }

    /// As [`Self::for_each_covered_cell`] for the penalization mask: `f(w, n, x, y)` for every
    /// cell of the box with `w > 0`.
    #[inline]
    pub fn for_each_penalized_cell(&self, grid: &Grid, f: impl FnMut(f64, usize, f64, f64)) {
        self.for_each_positive(&self.pen, grid, f);
    }

    /// `f(v, n, x, y)` for every cell of the box where the box field `values` is positive.
    #[inline]
    fn for_each_positive(
        &self,
        values: &[f64],
        grid: &Grid,
        mut f: impl FnMut(f64, usize, f64, f64),
    ) {
        let c = self.cells;
        let w = c.width();
        for j in c.j0..c.j1 {
            let y = grid.y(j);
            for i in c.i0..c.i1 {
                let v = values[(j - c.j0) * w + (i - c.i0)];
                if v > 0.0 {
                    f(v, j * grid.nx + i, grid.x(i), y);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Body `index`: a circle of radius `r` at rest at `(x, y)`, angle 0.
    fn circle_at_rest(
        g: &Grid,
        x: f64,
        y: f64,
        r: f64,
        eps: f64,
        index: usize,
    ) -> Result<Body, VpmError> {
        let pose = Pose {
            x,
            y,
            ..Default::default()
        };
        Body::new(Shape::Circle { r }, pose, g, eps, index)
    }

    #[test]
    fn chi_is_one_inside_zero_outside_half_on_surface() {
        let eps = 0.1;
        assert_eq!(mollify(-1.0, eps), 1.0);
        assert_eq!(mollify(1.0, eps), 0.0);
        assert!((mollify(0.0, eps) - 0.5).abs() < 1e-15);
        assert!(mollify(-0.02, eps) > 0.5 && mollify(0.02, eps) < 0.5);
        // The band's edges are continuous with the constant parts (the cosine form there gives
        // exactly 1 and 0), and a NaN distance stays NaN.
        let cosine = |d: f64| 0.5 + 0.5 * (std::f64::consts::PI * ((d + 0.5 * eps) / eps)).cos();
        assert_eq!(cosine(-0.5 * eps), 1.0);
        assert_eq!(cosine(0.5 * eps), 0.0);
        for k in 1..100 {
            let d = eps * (k as f64 / 100.0 - 0.5);
            assert_eq!(mollify(d, eps), cosine(d));
        }
        assert!(mollify(f64::NAN, eps).is_nan());
    }

    #[test]
    fn circle_area_from_chi_is_second_order_accurate() {
        // ∫χ = πr² + O(ε²) for a symmetric mollifier on a curved boundary.
        for &n in &[64usize, 128] {
            let g = Grid::new(n, n, 1.0, 1.0, (0.0, 0.0)).unwrap();
            let eps = 2.0 * 2f64.sqrt() * g.h;
            let mut b = circle_at_rest(&g, 0.5, 0.5, 0.2, eps, 0).unwrap();
            b.rasterise(&g, eps, 0.0, 0).unwrap();
            let area: f64 = b.chi.iter().sum::<f64>() * g.h * g.h;
            let exact = std::f64::consts::PI * 0.04;
            assert!(
                ((area - exact) / exact).abs() < 0.5 * (eps / 0.2).powi(2),
                "n={n}: {area} vs {exact}"
            );
        }
    }

    #[test]
    fn ellipse_sdf_exact_on_axes_and_sign_correct() {
        let s = Shape::Ellipse { a: 0.3, b: 0.06 };
        assert!(s.sdf(0.3, 0.0).abs() < 1e-15 && s.sdf(0.0, 0.06).abs() < 1e-15);
        assert!((s.sdf(0.35, 0.0) - 0.05).abs() < 1e-3);
        assert!((s.sdf(0.0, 0.07) - 0.01).abs() < 1e-4);
        assert!(s.sdf(0.1, 0.01) < 0.0 && s.sdf(0.0, 0.0) < 0.0 && s.sdf(0.2, 0.2) > 0.0);
        // Against a brute-force distance to the boundary, within the mollification band.
        for k in 0..50 {
            let t = k as f64 * 0.123;
            for &off in &[-0.01, 0.005, 0.01] {
                // Point offset along the normal from the surface point at parameter t.
                let (px, py) = (0.3 * t.cos(), 0.06 * t.sin());
                let (nx, ny) = (t.cos() / 0.3, t.sin() / 0.06);
                let nn = (nx * nx + ny * ny).sqrt();
                let (x, y) = (px + off * nx / nn, py + off * ny / nn);
                let d = s.sdf(x, y);
                assert!(
                    (d - off).abs() < 0.35 * off.abs() + 1e-12,
                    "t={t} off={off}: {d}"
                );
            }
        }
    }

    #[test]
    fn sdf_callback_body_equals_builtin_ellipse_when_rotated() {
        let g = Grid::new(64, 64, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let eps = 2.0 * 2f64.sqrt() * g.h;
        let pose = Pose {
            x: 0.45,
            y: 0.55,
            angle: 0.7,
            ..Default::default()
        };
        let ell = Shape::Ellipse { a: 0.2, b: 0.05 };
        let f: SdfFn = Box::new(|x, y| Shape::Ellipse { a: 0.2, b: 0.05 }.sdf(x, y));
        let mut b1 = Body::new(ell, pose, &g, eps, 0).unwrap();
        let mut b2 = Body::new(
            Shape::Sdf {
                f,
                radius: Some(0.2),
            },
            pose,
            &g,
            eps,
            1,
        )
        .unwrap();
        b1.rasterise(&g, eps, 0.0, 0).unwrap();
        b2.rasterise(&g, eps, 0.0, 1).unwrap();
        assert_eq!(b1.cells, b2.cells);
        assert!(b1.chi.iter().zip(&b2.chi).all(|(a, b)| a == b));
        // The rotation is applied: χ = 1 along the rotated major axis, 0 along the unrotated one.
        let at = |b: &Body, x: f64, y: f64| {
            let (i, j) = (((x - g.x0) / g.h) as usize, ((y - g.y0) / g.h) as usize);
            b.chi[(j - b.cells.j0) * b.cells.width() + (i - b.cells.i0)]
        };
        assert_eq!(
            at(&b1, 0.45 + 0.15 * 0.7f64.cos(), 0.55 + 0.15 * 0.7f64.sin()),
            1.0
        );
        assert_eq!(at(&b1, 0.45 + 0.15, 0.55), 0.0);
    }

    #[test]
    fn body_outside_domain_is_an_error() {
        let g = Grid::new(32, 32, 1.0, 1.0, (0.0, 0.0)).unwrap();
        let e = circle_at_rest(&g, 0.05, 0.5, 0.1, 0.09, 3).err().unwrap();
        assert!(e.to_string().contains("body 3"), "{e}");
    }
}
