//! The bodies a level holds (Sec. VI-B): adding them, posing them with their rigid velocity
//! (eq. 54a is rasterised at the next use), and their forces of the last step (52, 55c–d).

use super::FluidSolver;
use crate::body::{Body, Pose, Shape};
use crate::error::{check, check_positive, VpmError};
use crate::forces::BodyForces;

impl FluidSolver {
    /// Add a body with a rigid motion; returns its index.
    pub fn add_body(&mut self, shape: Shape, pose: Pose) -> Result<usize, VpmError> {
        let k = self.bodies.len();
        check_pose(&pose)?;
        match &shape {
            Shape::Circle { r }
            | Shape::Sdf {
                radius: Some(r), ..
            } => check_positive("radius", *r)?,
            Shape::Ellipse { a, b } => {
                check_positive("a", *a)?;
                check_positive("b", *b)?;
            }
            _ => {}
        }
        let mut b = Body::new(shape, pose, &self.grid, self.eps(), k)?;
        b.rasterise(&self.grid, self.eps(), self.surface_delta(), k)?;
        if b.chi.iter().all(|&c| c == 0.0) {
            return Err(VpmError::InvalidParameter {
                name: "body",
                value: format!("{k}"),
                allowed: "a shape covering at least one cell (χ > 0 somewhere on the grid)".into(),
            });
        }
        self.bodies.push(b);
        self.dirty = true;
        Ok(k)
    }

    /// Circle of radius `r` at `(x, y)` with rigid velocity `(vx, vy, omega)`.
    pub fn add_circle(
        &mut self,
        x: f64,
        y: f64,
        r: f64,
        vel: (f64, f64, f64),
    ) -> Result<usize, VpmError> {
        self.add_body(Shape::Circle { r }, Pose::moving(x, y, 0.0, vel))
    }

    /// Ellipse with semi-axes `a`, `b` at `(x, y)`, angle `angle` (rad), rigid velocity.
    #[allow(clippy::too_many_arguments)]
    pub fn add_ellipse(
        &mut self,
        x: f64,
        y: f64,
        a: f64,
        b: f64,
        angle: f64,
        vel: (f64, f64, f64),
    ) -> Result<usize, VpmError> {
        self.add_body(Shape::Ellipse { a, b }, Pose::moving(x, y, angle, vel))
    }

    /// Move body `k` to `pose` and set its rigid velocity (cheap: marks the bodies for
    /// re-rasterisation at the next use). Errors if the body would leave the domain.
    pub fn set_pose(&mut self, k: usize, pose: Pose) -> Result<(), VpmError> {
        let count = self.bodies.len();
        let eps = self.eps();
        let b = self
            .bodies
            .get_mut(k)
            .ok_or(VpmError::UnknownBody { index: k, count })?;
        check_pose(&pose)?;
        let old = b.pose;
        b.pose = pose;
        if let Err(e) = b.cell_box(&self.grid, eps, k) {
            b.pose = old;
            return Err(e);
        }
        self.dirty = true;
        Ok(())
    }

    /// Forces on body `k` in the last step.
    pub fn body_forces(&self, k: usize) -> Result<BodyForces, VpmError> {
        let b = self.bodies.get(k).ok_or(VpmError::UnknownBody {
            index: k,
            count: self.bodies.len(),
        })?;
        Ok(BodyForces {
            penalization: b.f_pen,
            projection: b.f_proj,
        })
    }
}

fn check_pose(p: &Pose) -> Result<(), VpmError> {
    check(p.x.is_finite(), "x", p.x, "finite")?;
    check(p.y.is_finite(), "y", p.y, "finite")?;
    check(p.angle.is_finite(), "angle", p.angle, "finite")?;
    check(p.vx.is_finite(), "vx", p.vx, "finite")?;
    check(p.vy.is_finite(), "vy", p.vy, "finite")?;
    check(p.omega.is_finite(), "omega", p.omega, "finite")
}
