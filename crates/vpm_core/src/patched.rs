//! Local refinement: a [`FluidSolver`] on the whole domain (coarse level) and one on a refinement
//! patch around the bodies (fine level), advanced together (docs/refinement.md).
//!
//! Ownership: the fine level owns the vorticity in the patch minus a ring of
//! [`PatchedSolver::ring`] coarse cells along its edge, the coarse level owns the rest (the ring
//! included). The total vorticity is the sum of the two fields. Advection in a given velocity
//! and diffusion are linear in ω, so each level advects and diffuses its own field, and the
//! transfers that keep the ownership move vorticity between the levels exactly conservatively.
//! One step (Algorithm 1 on each level, one common `Δt`):
//!
//! 1. coarse Poisson on the composite `ω_c + R ω_f` ([`Patch::restrict_add`], undone after the
//!    solve) → `ψ_c`, `u_c`; the coarse level has no bodies;
//! 2. `ψ_out = P(ψ_c − G∗_box R ω_f)` becomes the fine level's background streamfunction
//!    ([`OuterStreamfunction`]); fine Poisson → `ψ_f = G∗_f ω_f + ψ_out`, `u_f`; projection
//!    momenta (52) on the fine level;
//! 3. `Δt` = the smaller of the two levels' steps (the fine one, in practice);
//! 4. fine level: penalization (55), forces, advection, diffusion of `ω_f`; coarse level:
//!    advection, diffusion and the outer taper of `ω_c`;
//! 5. transfers: the fine vorticity that reached the ring goes to the coarse level
//!    ([`Patch::ring_to_coarse`]), the coarse vorticity that reached the fine-owned cells to the
//!    fine level ([`Patch::owned_to_fine`]). The ring is wider than one step's reach (advection
//!    + the M4′ stencil + diffusion), so fine vorticity never reaches the fine grid's edge.
//!
use crate::body::{Pose, Shape};
use crate::error::{check, VpmError};
use crate::forces::BodyForces;
use crate::grid::Grid;
use crate::par;
use crate::params::{closed, Params, EPS_FACTOR_RANGE};
use crate::patch::{check_ratio, Patch};
use crate::patch_dirichlet::{PatchDirichlet, PatchPoisson};
use crate::patch_follow::Follow;
use crate::patch_poisson::OuterStreamfunction;
use crate::poisson::Boundary;
use crate::solver::{DtRule, FluidSolver, Streamfunction};

/// Two-level VPM solver (module docs).
pub struct PatchedSolver {
    coarse: FluidSolver,
    fine: FluidSolver,
    outer: OuterStreamfunction,
    /// The fine level's outer streamfunction `ψ_out` (step 2; ghosted layout), written by `outer`
    /// or `dirichlet` before every fine Poisson solve.
    outer_psi: Vec<f64>,
    /// Coarse cells along the patch edge owned by the coarse level.
    ring: usize,
    /// The re-placement rule when the patch follows its bodies ([`Self::follow`]).
    follow: Option<Follow>,
    /// A [`Self::follow`] trigger waiting for the bodies (anchored at the next step).
    follow_request: Option<f64>,
    /// Fine field for a re-placement (allocated by [`Self::follow`]).
    moved: Vec<f64>,
    /// Re-placements so far.
    shifts: u64,
    /// The fine streamfunction by a Dirichlet solve ([`PatchPoisson::Dirichlet`]); `None` is
    /// the superposition of `outer`.
    dirichlet: Option<PatchDirichlet>,
    /// Wall-clock time of the two-level parts of the step ([`LevelTimes`]).
    times: LevelTimes,
}

/// Wall-clock time of the parts of a two-level step that neither level's
/// [`crate::phases::PhaseTimes`] holds, accumulated over steps (profiling; benches/).
#[derive(Debug, Clone, Copy, Default)]
pub struct LevelTimes {
    /// `R ω_f` on the coarse grid (added and removed) and `ψ_out`: the box solve and `P` (step 2).
    pub coupling: std::time::Duration,
    /// The two ownership transfers after the step (step 5).
    pub transfers: std::time::Duration,
    /// Re-placements of a following patch.
    pub replace: std::time::Duration,
}

/// Last value of [`PatchedSolver::export_state`] for a patch solved by
/// [`PatchPoisson::Dirichlet`].
pub const DIRICHLET_TAG: f64 = 1.0;

/// Default ring width (coarse cells).
pub const RING: usize = 2;

/// Fine cells a body's raster box keeps from the edge of a patch refined `ratio` times with a
/// ring of `ring` coarse cells: the ring plus 4 fine cells (the vorticity a body makes stays on
/// the fine level).
pub fn clearance_cells(ring: usize, ratio: usize) -> usize {
    ring * ratio + 4
}

/// Distance (m) from the patch edge that the centre of a body of bounding radius `r` keeps on a
/// patch refined `ratio` times (default ring [`RING`]) with fine cell `h_fine` and mollification
/// width ε = `eps_factor`·`h_fine`: the half-width of its raster box
/// ([`crate::body::box_half_width`]) plus [`clearance_cells`] fine cells. This is the rule
/// [`PatchedSolver::add_body`] and [`PatchedSolver::set_pose`] enforce; callers check a set-up
/// against it before a run. [`VpmError::InvalidParameter`] names an argument out of range (the
/// ranges of [`Patch::new`] and [`Params::eps_factor`]).
pub fn body_inset(r: f64, ratio: usize, h_fine: f64, eps_factor: f64) -> Result<f64, VpmError> {
    check(
        r.is_finite() && r >= 0.0,
        "r",
        r,
        "a finite bounding radius >= 0 (m)",
    )?;
    check_ratio(ratio)?;
    check(
        h_fine.is_finite() && h_fine > 0.0,
        "h_fine",
        h_fine,
        "a finite cell size > 0 (m)",
    )?;
    check(
        EPS_FACTOR_RANGE.contains(&eps_factor),
        "eps_factor",
        eps_factor,
        closed(&EPS_FACTOR_RANGE),
    )?;
    let eps = eps_factor * h_fine;
    Ok(crate::body::box_half_width(r, eps, h_fine) + clearance_cells(RING, ratio) as f64 * h_fine)
}

impl PatchedSolver {
    /// Coarse level on `coarse`, patch over coarse cells `cells.0 .. cells.0 + size.0` (x) and
    /// `cells.1 .. cells.1 + size.1` (y) refined `ratio` times ([`Patch::new`]), both levels
    /// with `params` (ε = `eps_factor`·h of each level; the fine level has no taper). Free space
    /// only.
    pub fn new(
        coarse: Grid,
        cells: (usize, usize),
        size: (usize, usize),
        ratio: usize,
        params: Params,
    ) -> Result<Self, VpmError> {
        check(
            params.boundary == Boundary::FreeSpace,
            "boundary",
            f64::NAN,
            "free space (a refinement patch needs the free-space Poisson solver)",
        )?;
        let patch = Patch::new(coarse, cells, size, ratio)?;
        let mut fine_params = params;
        fine_params.taper_cells = 0;
        let coarse_solver = FluidSolver::new(coarse, params)?;
        let fine = FluidSolver::new(*patch.fine(), fine_params)?;
        let outer_psi = vec![0.0; fine.psi_ext().len()];
        check(
            2 * RING + 2 <= size.0.min(size.1),
            "patch size",
            size.0.min(size.1) as f64,
            format!(
                ">= {} coarse cells (the ring of {RING} cells on each side and 2 cells inside)",
                2 * RING + 2
            ),
        )?;
        Ok(PatchedSolver {
            coarse: coarse_solver,
            fine,
            outer: OuterStreamfunction::new_in(patch, params.precision),
            outer_psi,
            ring: RING,
            follow: None,
            follow_request: None,
            moved: Vec::new(),
            shifts: 0,
            times: LevelTimes::default(),
            dirichlet: None,
        })
    }

    /// Choose how the fine level gets its streamfunction ([`PatchPoisson`]; the default is the
    /// superposition), on a fixed patch or one that follows its bodies. The Dirichlet solver's
    /// plans and buffers are allocated here.
    pub fn set_patch_poisson(&mut self, method: PatchPoisson) -> Result<(), VpmError> {
        self.dirichlet = match method {
            PatchPoisson::Superposition => None,
            PatchPoisson::Dirichlet => Some(PatchDirichlet::new(self.patch().clone())),
        };
        Ok(())
    }

    /// How the fine level gets its streamfunction.
    pub fn patch_poisson(&self) -> PatchPoisson {
        if self.dirichlet.is_some() {
            PatchPoisson::Dirichlet
        } else {
            PatchPoisson::Superposition
        }
    }

    /// The patch geometry.
    pub fn patch(&self) -> &Patch {
        self.outer.patch()
    }

    /// The coarse level (its vorticity: everything outside the fine-owned cells).
    pub fn coarse(&self) -> &FluidSolver {
        &self.coarse
    }

    /// The fine level (the bodies and their forces).
    pub fn fine(&self) -> &FluidSolver {
        &self.fine
    }

    /// Width (coarse cells) of the ring along the patch edge that the coarse level owns.
    pub fn ring(&self) -> usize {
        self.ring
    }

    /// Fine cells a body's box (bounding radius + ε/2 + one cell) keeps from the patch edge:
    /// the ring plus 4 fine cells (the vorticity a body makes stays on the fine level).
    pub fn body_clearance(&self) -> usize {
        clearance_cells(self.ring, self.patch().ratio())
    }

    /// Simulation time (s).
    pub fn t(&self) -> f64 {
        self.fine.t()
    }

    /// From now on the patch follows its bodies (docs/moving-patch.md, [`crate::patch_follow`]):
    /// before every step, when the bodies' box comes within `trigger` (m) of the region they
    /// must stay in, the patch moves by whole coarse cells to put them back where they are now
    /// relative to it. Without bodies yet (a coupled run adds its links later) the rule is
    /// anchored at the next step. [`VpmError::InvalidParameter`] names `trigger` when it is out
    /// of range (finite, ≥ 0, and leaving the bodies room to move).
    pub fn follow(&mut self, trigger: f64) -> Result<(), VpmError> {
        crate::patch_follow::check_trigger(trigger)?;
        let f = *self.patch().fine();
        let Some(bodies) = self.bodies_box() else {
            self.follow_request = Some(trigger);
            self.moved = f.zeros();
            return Ok(());
        };
        let clearance = self.body_clearance() as f64 * f.h;
        self.follow = Some(Follow::new(trigger, bodies, f.extent(), clearance)?);
        self.follow_request = None;
        self.moved = f.zeros();
        Ok(())
    }

    /// The re-placement rule, if the patch follows its bodies.
    pub fn following(&self) -> Option<&Follow> {
        self.follow.as_ref()
    }

    /// Re-placements of the patch so far.
    pub fn shifts(&self) -> u64 {
        self.shifts
    }

    /// Time spent in the two-level parts of the steps since the last [`Self::reset_times`]
    /// (each level's own phases: [`FluidSolver::phase_times`] of [`Self::coarse`], [`Self::fine`]).
    pub fn level_times(&self) -> &LevelTimes {
        &self.times
    }

    /// Zero [`Self::level_times`] and both levels' phase times.
    pub fn reset_times(&mut self) {
        self.times = LevelTimes::default();
        self.coarse.reset_phase_times();
        self.fine.reset_phase_times();
    }

    /// Union of the bodies' raster boxes `[x0, x1, y0, y1]` (m); `None` without bodies.
    fn bodies_box(&self) -> Option<[f64; 4]> {
        let h = self.fine.grid().h;
        let eps = self.fine.eps();
        self.fine.bodies().iter().fold(None, |acc, b| {
            let rr = crate::body::box_half_width(b.shape.radius().unwrap_or(0.0), eps, h);
            let (x, y) = (b.pose.x, b.pose.y);
            let bb = [x - rr, x + rr, y - rr, y + rr];
            Some(match acc {
                None => bb,
                Some(a) => [
                    a[0].min(bb[0]),
                    a[1].max(bb[1]),
                    a[2].min(bb[2]),
                    a[3].max(bb[3]),
                ],
            })
        })
    }

    /// Re-place the patch if its bodies reached the trigger band ([`crate::patch_follow`]);
    /// a move that the coarse grid's edge clamps so far that a body would lose its clearance is
    /// not made (the body's next [`Self::set_pose`] reports the edge).
    fn follow_bodies(&mut self) -> Result<(), VpmError> {
        if let Some(trigger) = self.follow_request {
            if self.bodies_box().is_some() {
                self.follow(trigger)?;
            }
        }
        let (Some(rule), Some(bodies)) = (self.follow, self.bodies_box()) else {
            return Ok(());
        };
        let p = self.patch();
        let f = *p.fine();
        let clearance = self.body_clearance() as f64 * f.h;
        let (di, dj) = rule.shift(bodies, f.extent(), clearance, p.coarse().h);
        let ((i0, j0), (mx, my)) = p.cells();
        let c = *p.coarse();
        let m = crate::patch::MARGIN as isize;
        let clamp = |d: isize, o: usize, size: usize, n: usize| {
            (o as isize + d).clamp(m, (n - size) as isize - m) - o as isize
        };
        let (di, dj) = (clamp(di, i0, mx, c.nx), clamp(dj, j0, my, c.ny));
        if (di, dj) == (0, 0) {
            return Ok(());
        }
        let (x0, y0) = (f.x0 + di as f64 * c.h, f.y0 + dj as f64 * c.h);
        let e = [x0, x0 + f.nx as f64 * f.h, y0, y0 + f.ny as f64 * f.h];
        if bodies[0] < e[0] + clearance
            || bodies[1] > e[1] - clearance
            || bodies[2] < e[2] + clearance
            || bodies[3] > e[3] - clearance
        {
            return Ok(());
        }
        self.shift_by(di, dj)
    }

    /// Move the patch by `(di, dj)` coarse cells and its vorticity with it (docs/moving-patch.md):
    /// [`Patch::shift_fine`], then the two ownership transfers on the moved patch. Circulation
    /// and linear impulse of the two levels together are kept to rounding.
    fn shift_by(&mut self, di: isize, dj: isize) -> Result<(), VpmError> {
        let PatchedSolver {
            coarse,
            fine,
            outer,
            ring,
            moved,
            shifts,
            dirichlet,
            ..
        } = self;
        let ring = *ring;
        if !outer.patch().can_translate(di, dj) {
            return outer.translate(di, dj);
        }
        coarse.edit_vorticity(|_, wc| {
            outer
                .patch()
                .shift_fine(di, dj, fine.vorticity(), moved, wc)
        });
        outer.translate(di, dj)?;
        if let Some(d) = dirichlet {
            d.translate(di, dj)?;
        }
        let p = outer.patch();
        fine.set_origin(p.fine().x0, p.fine().y0)?;
        coarse.edit_vorticity(|_, wc| {
            fine.edit_vorticity(|_, wf| {
                wf.copy_from_slice(moved);
                p.ring_to_coarse(wf, wc, ring);
                p.owned_to_fine(wc, wf, ring);
            })
        });
        *shifts += 1;
        Ok(())
    }

    /// Uniform free stream on both levels.
    pub fn set_free_stream(&mut self, ux: f64, uy: f64) -> Result<(), VpmError> {
        self.coarse.set_free_stream(ux, uy)?;
        self.fine.set_free_stream(ux, uy)
    }

    /// Error unless a body of bounding radius `r` at `(x, y)` keeps the clearance.
    fn check_clearance(&self, k: usize, x: f64, y: f64, r: Option<f64>) -> Result<(), VpmError> {
        let f = *self.patch().fine();
        let Some(r) = r else {
            return Err(VpmError::InvalidParameter {
                name: "shape",
                value: "a shape without a bounding radius".into(),
                allowed: "a circle, an ellipse or an SDF with a radius (bodies in a refinement \
                          patch need a bounding box)"
                    .into(),
            });
        };
        let e = f.extent();
        let c = self.body_clearance() as f64 * f.h;
        let rr = crate::body::box_half_width(r, self.fine.eps(), f.h);
        let bbox = [x - rr, x + rr, y - rr, y + rr];
        let inner = [e[0] + c, e[1] - c, e[2] + c, e[3] - c];
        if bbox.iter().all(|v| v.is_finite())
            && bbox[0] >= inner[0]
            && bbox[1] <= inner[1]
            && bbox[2] >= inner[2]
            && bbox[3] <= inner[3]
        {
            Ok(())
        } else {
            Err(VpmError::BodyOutsidePatch {
                body: k,
                bbox,
                allowed: inner,
            })
        }
    }

    /// Add a body (on the fine level); it must keep [`Self::body_clearance`] from the patch edge
    /// (the error's "domain" is the patch shrunk by the clearance).
    pub fn add_body(&mut self, shape: Shape, pose: Pose) -> Result<usize, VpmError> {
        let k = self.fine.bodies().len();
        self.check_clearance(k, pose.x, pose.y, shape.radius())?;
        self.fine.add_body(shape, pose)
    }

    /// Circle of radius `r` at `(x, y)` with rigid velocity `(vx, vy, omega)`.
    pub fn add_circle(
        &mut self,
        x: f64,
        y: f64,
        r: f64,
        (vx, vy, omega): (f64, f64, f64),
    ) -> Result<usize, VpmError> {
        self.add_body(
            Shape::Circle { r },
            Pose::moving(x, y, 0.0, (vx, vy, omega)),
        )
    }

    /// Move body `k` ([`FluidSolver::set_pose`]), keeping the clearance.
    pub fn set_pose(&mut self, k: usize, pose: Pose) -> Result<(), VpmError> {
        let count = self.fine.bodies().len();
        let r = self
            .fine
            .bodies()
            .get(k)
            .ok_or(VpmError::UnknownBody { index: k, count })?
            .shape
            .radius();
        self.check_clearance(k, pose.x, pose.y, r)?;
        self.fine.set_pose(k, pose)
    }

    /// Forces on body `k` in the last step (fine level).
    pub fn body_forces(&self, k: usize) -> Result<BodyForces, VpmError> {
        self.fine.body_forces(k)
    }

    /// Total circulation `Σ ω h²` of both levels.
    pub fn circulation(&self) -> f64 {
        self.coarse.grid().integrate(self.coarse.vorticity())
            + self.fine.grid().integrate(self.fine.vorticity())
    }

    /// The total vorticity on the coarse grid, `ω_c + R ω_f` (for output).
    pub fn composite_vorticity(&self, out: &mut [f64]) -> Result<(), VpmError> {
        self.coarse.grid().check_field("out", out)?;
        crate::flow::Flow::vorticity_into(self, out);
        Ok(())
    }

    /// Set the initial vorticity from `f(x, y)`: sampled on the fine nodes of the fine-owned
    /// cells and on the coarse nodes elsewhere.
    pub fn set_vorticity_from(&mut self, f: impl Fn(f64, f64) -> f64) -> Result<(), VpmError> {
        let (mut wc, mut wf) = (self.coarse.grid().sample(&f), self.fine.grid().sample(&f));
        let p = self.patch();
        // The fine samples of the ring go, the coarse samples of the owned cells go.
        let mut scratch = self.coarse.grid().zeros();
        p.ring_to_coarse(&mut wf, &mut scratch, self.ring);
        let mut drop = self.fine.grid().zeros();
        p.owned_to_fine(&mut wc, &mut drop, self.ring);
        self.coarse.set_vorticity(&wc)?;
        self.fine.set_vorticity(&wf)
    }

    /// Steps 1–3 of a two-level step (module docs); returns the common `Δt`.
    fn begin(&mut self, rule: DtRule) -> Result<f64, VpmError> {
        let t0 = std::time::Instant::now();
        self.follow_bodies()?;
        self.times.replace += t0.elapsed();
        let PatchedSolver {
            coarse,
            fine,
            outer,
            outer_psi,
            times,
            dirichlet,
            ..
        } = self;
        let patch = outer.patch();
        // 1. The coarse Poisson solve sees the fine vorticity through R.
        let t0 = std::time::Instant::now();
        coarse.edit_vorticity(|_, w| patch.restrict_add(fine.vorticity(), w, 1.0));
        let t1 = std::time::Instant::now();
        let dt_c = coarse.begin(rule, Streamfunction::Own);
        let t2 = std::time::Instant::now();
        coarse.edit_vorticity(|_, w| patch.restrict_add(fine.vorticity(), w, -1.0));
        let dt_c = dt_c?;
        // 2. The fine level's background: the field of the coarse level's vorticity.
        if let Some(d) = dirichlet {
            d.prepare(coarse.vorticity(), fine.vorticity());
            d.write(coarse.psi_ext(), outer_psi);
        } else {
            outer.prepare(fine.vorticity());
            outer.write(coarse.psi_ext(), outer_psi);
        }
        times.coupling += (t1 - t0) + t2.elapsed();
        let source = if dirichlet.is_some() {
            Streamfunction::Given(outer_psi)
        } else {
            Streamfunction::Plus(outer_psi)
        };
        let dt_f = fine.begin(rule, source)?;
        // 3. One common step.
        let dt = dt_c.min(dt_f);
        coarse.shorten_step(dt)?;
        fine.shorten_step(dt)
    }

    /// First half of a step on both levels (Poisson (51) with the levels coupled, the common
    /// `Δt`, projection momenta (52) on the fine level); `dt = None` is the adaptive step.
    /// Bodies may be moved with [`Self::set_pose`] before [`Self::finish_step`].
    pub fn begin_step(&mut self, dt: Option<f64>) -> Result<f64, VpmError> {
        self.begin(dt.map_or(DtRule::Auto, DtRule::Fixed))
    }

    /// [`Self::begin_step`] with the adaptive step cut to land on `t_end`.
    pub fn begin_step_to(&mut self, t_end: f64) -> Result<f64, VpmError> {
        self.begin(DtRule::To(t_end))
    }

    /// Second half of a step: steps 4–5 (module docs).
    pub fn finish_step(&mut self) -> Result<(), VpmError> {
        let PatchedSolver {
            coarse,
            fine,
            outer,
            ring,
            times,
            ..
        } = self;
        // 4. Each level its own vorticity, particles cut relative to the largest |ω| of both.
        let wmax = coarse.omega_max().max(fine.omega_max());
        fine.finish(wmax)?;
        coarse.finish(wmax)?;
        // 5. Keep the ownership.
        let t0 = std::time::Instant::now();
        let (patch, ring) = (outer.patch(), *ring);
        coarse.edit_vorticity(|_, wc| {
            fine.edit_vorticity(|_, wf| {
                patch.ring_to_coarse(wf, wc, ring);
                patch.owned_to_fine(wc, wf, ring);
            })
        });
        times.transfers += t0.elapsed();
        Ok(())
    }

    /// Replace the vorticity by a field on the coarse grid and set the time: the fine-owned
    /// cells' values go to the fine level (injection), the rest stays on the coarse level. On
    /// error nothing changes.
    pub fn set_vorticity_at(&mut self, omega: &[f64], t: f64) -> Result<(), VpmError> {
        self.coarse.grid().check_field("vorticity", omega)?;
        if let Some(k) = omega.iter().position(|v| !v.is_finite()) {
            return Err(VpmError::InvalidParameter {
                name: "vorticity",
                value: format!("{} at index {k}", omega[k]),
                allowed: "finite values".into(),
            });
        }
        let t_c = self.coarse.t();
        self.coarse.set_t(t)?;
        if let Err(e) = self.fine.set_t(t) {
            self.coarse.set_t(t_c)?;
            return Err(e);
        }
        let mut wc = omega.to_vec();
        let mut wf = self.fine.grid().zeros();
        self.patch().owned_to_fine(&mut wc, &mut wf, self.ring);
        self.coarse.set_vorticity(&wc)?;
        self.fine.set_vorticity(&wf)
    }

    /// Exact checkpoint state: `[coarse state (4), fine state (4 + 11 per body), coarse ω, fine ω]`
    /// (each level's `FluidSolver::export_state`, then both fields: the composite of
    /// [`crate::Flow::vorticity_into`] does not determine the split), then, for a patch that
    /// follows its bodies, `[i0, j0, shifts, trigger, anchor x, anchor y]` (where it is and its
    /// rule; the anchor NaN before the first step), then, for a patch solved by
    /// [`PatchPoisson::Dirichlet`], `[DIRICHLET_TAG]` (the superposition's layout is unchanged).
    pub fn export_state(&self, out: &mut Vec<f64>) {
        let mut v = Vec::new();
        self.coarse.export_state(out);
        self.fine.export_state(&mut v);
        out.extend_from_slice(&v);
        out.extend_from_slice(self.coarse.vorticity());
        out.extend_from_slice(self.fine.vorticity());
        if self.follows() {
            let ((i0, j0), _) = self.patch().cells();
            let (trigger, (ax, ay)) = match (self.follow, self.follow_request) {
                (Some(f), _) => (f.trigger, f.anchor),
                (None, Some(t)) => (t, (f64::NAN, f64::NAN)),
                (None, None) => unreachable!("follows() checked"),
            };
            out.extend_from_slice(&[i0 as f64, j0 as f64, self.shifts as f64, trigger, ax, ay]);
        }
        if self.dirichlet.is_some() {
            out.push(DIRICHLET_TAG);
        }
    }

    /// Length of [`Self::export_state`].
    pub fn state_len(&self) -> usize {
        self.coarse.state_len()
            + self.fine.state_len()
            + self.coarse.grid().len()
            + self.fine.grid().len()
            + if self.follows() { 6 } else { 0 }
            + usize::from(self.dirichlet.is_some())
    }

    /// Whether the patch follows its bodies (or will, once they are added).
    fn follows(&self) -> bool {
        self.follow.is_some() || self.follow_request.is_some()
    }

    /// Inverse of [`Self::export_state`] (each level's part validated by its `import_state`; the
    /// coupling layer checks lengths and finiteness of the whole vector first).
    pub fn import_state(&mut self, s: &[f64]) -> Result<(), VpmError> {
        let (nc, nf) = (self.coarse.state_len(), self.fine.state_len());
        let (gc, gf) = (self.coarse.grid().len(), self.fine.grid().len());
        if s.len() != self.state_len() {
            return Err(VpmError::FieldSize {
                name: "patched solver state",
                expected: self.state_len(),
                given: s.len(),
            });
        }
        let (sc, rest) = s.split_at(nc);
        let (sf, rest) = rest.split_at(nf);
        let (wc, rest) = rest.split_at(gc);
        let (wf, place) = rest.split_at(gf);
        // The method the state was exported with: its length matched, so a Dirichlet solver
        // has the tag at the end.
        let place = match (self.dirichlet.is_some(), place.split_last()) {
            (true, Some((&tag, place))) if tag == DIRICHLET_TAG => place,
            (true, last) => {
                return Err(VpmError::InvalidParameter {
                    name: "patched solver state (patch_poisson)",
                    value: format!("{:?}", last.map(|l| *l.0)),
                    allowed: format!(
                        "{DIRICHLET_TAG} (a state exported by a solver with patch_poisson \
                         dirichlet)"
                    ),
                })
            }
            (false, _) => place,
        };
        // A following patch goes where it was (the fine field below is on that patch).
        let mut shift = None;
        if let [i0, j0, shifts, trigger, ax, ay] = *place {
            let ((ci, cj), _) = self.patch().cells();
            let (di, dj) = (i0 as isize - ci as isize, j0 as isize - cj as isize);
            let whole = |v: f64| v >= 0.0 && v.fract() == 0.0 && v < 1e15;
            if !(whole(i0) && whole(j0) && whole(shifts) && self.patch().can_translate(di, dj)) {
                return Err(VpmError::InvalidParameter {
                    name: "patched solver state (patch position)",
                    value: format!("({i0}, {j0}), {shifts} shifts"),
                    allowed: "whole coarse cells keeping the patch inside the coarse grid".into(),
                });
            }
            let anchored = ax.is_finite() && ay.is_finite();
            if !(trigger.is_finite()
                && trigger >= 0.0
                && (anchored || (ax.is_nan() && ay.is_nan())))
            {
                return Err(VpmError::InvalidParameter {
                    name: "patched solver state (follow rule)",
                    value: format!("trigger {trigger}, anchor ({ax}, {ay})"),
                    allowed: "a trigger >= 0 and a finite anchor (or NaN before the first step)"
                        .into(),
                });
            }
            let rule = anchored.then_some(Follow {
                trigger,
                anchor: (ax, ay),
            });
            shift = Some((di, dj, shifts as u64, rule, trigger));
        }
        // Validate every part before changing anything.
        let mut probe_c = Vec::new();
        self.coarse.export_state(&mut probe_c);
        self.coarse.import_state(sc)?;
        if let Err(e) = self.fine.import_state(sf) {
            self.coarse.import_state(&probe_c)?;
            return Err(e);
        }
        if let Some((di, dj, shifts, rule, trigger)) = shift {
            self.outer.translate(di, dj)?;
            if let Some(d) = &mut self.dirichlet {
                d.translate(di, dj)?;
            }
            let f = *self.patch().fine();
            self.fine.set_origin(f.x0, f.y0)?;
            self.shifts = shifts;
            self.follow = rule;
            self.follow_request = rule.is_none().then_some(trigger);
        }
        // set_vorticity replaces ω only (and drops a pending step): the imported clocks and body
        // histories stay.
        self.coarse.set_vorticity(wc)?;
        self.fine.set_vorticity(wf)
    }

    fn step_with(&mut self, rule: DtRule) -> Result<f64, VpmError> {
        par::on_worker(|| {
            let dt = self.begin(rule)?;
            self.finish_step()?;
            Ok(dt)
        })
    }

    /// One step on both levels; `dt = None` uses the adaptive step (the smaller of the levels').
    pub fn step(&mut self, dt: Option<f64>) -> Result<f64, VpmError> {
        self.step_with(dt.map_or(DtRule::Auto, DtRule::Fixed))
    }

    /// Whether `t_end` is a valid target ([`FluidSolver::check_target`]).
    pub fn check_target(&self, t_end: f64) -> Result<(), VpmError> {
        self.fine.check_target(t_end)
    }

    /// One adaptive step towards `t_end` ([`FluidSolver::step_to`]); `Ok(None)` once reached.
    pub fn step_to(&mut self, t_end: f64) -> Result<Option<f64>, VpmError> {
        crate::flow::Flow::step_towards(self, t_end)
    }

    /// Adaptive steps until `t_end` ([`Self::step_to`] until it is reached; the provided
    /// [`crate::flow::Flow::advance`]). Returns the number of steps.
    pub fn advance(&mut self, t_end: f64) -> Result<u64, VpmError> {
        crate::flow::Flow::advance(self, t_end)
    }
}

crate::flow::forward_flow!(PatchedSolver {
    fn steps(&self) -> u64 {
        self.fine.steps()
    }
    fn last_dt(&self) -> f64 {
        self.fine.last_dt()
    }
    fn domain_grid(&self) -> &Grid {
        self.coarse.grid()
    }
    fn vorticity_into(&self, out: &mut [f64]) {
        out.copy_from_slice(self.coarse.vorticity());
        self.patch().restrict_add(self.fine.vorticity(), out, 1.0);
    }
    fn set_vorticity_at(&mut self, omega: &[f64], t: f64) -> Result<(), VpmError> {
        PatchedSolver::set_vorticity_at(self, omega, t)
    }
    fn chi_into(&mut self, out: &mut [f64]) {
        out.fill(0.0);
        let PatchedSolver { fine, outer, .. } = self;
        outer.patch().restrict_into(fine.chi(), out);
    }
    fn state_len(&self) -> usize {
        PatchedSolver::state_len(self)
    }
});

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Gaussian vortex of circulation 1 and core `s` at `(xc, yc)`.
    fn blob(xc: f64, yc: f64, s: f64) -> impl Fn(f64, f64) -> f64 {
        move |x, y| (-((x - xc).powi(2) + (y - yc).powi(2)) / (s * s)).exp() / (PI * s * s)
    }

    fn params(nu: f64) -> Params {
        let mut p = Params::new(nu);
        p.dt_max = 0.01;
        p.rho_f = 1.0;
        p
    }

    #[test]
    fn bad_set_ups_name_the_parameter() {
        let g = Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut p = params(1e-3);
        p.boundary = Boundary::Periodic;
        let e = PatchedSolver::new(g, (16, 8), (32, 16), 2, p)
            .err()
            .unwrap();
        assert!(e.to_string().contains("boundary"), "{e}");
        let mut s = PatchedSolver::new(g, (16, 8), (32, 16), 2, params(1e-3)).unwrap();
        // Patch x ∈ [0.5, 1.5], y ∈ [0.25, 0.75]; clearance 2·2 + 4 = 8 fine cells = 0.125 m.
        let e = s.add_circle(0.6, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap_err();
        assert!(matches!(e, VpmError::BodyOutsidePatch { .. }), "{e}");
        let k = s.add_circle(1.0, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap();
        assert!(s.set_pose(k, Pose::at(1.0, 0.3, 0.0)).is_err());
        assert!(s.set_pose(k, Pose::at(1.1, 0.5, 0.0)).is_ok());
    }

    /// [`body_inset`] is exactly the rule `add_circle` and `set_pose` enforce: a circle whose
    /// centre sits the inset from the patch edge (to 1e-9 m) is accepted on every side, one
    /// 1e-6 m closer is refused, for ratios 2 and 4.
    #[test]
    fn body_inset_is_the_rule_the_solver_enforces() {
        let g = Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        for ratio in [2, 4] {
            let mut s = PatchedSolver::new(g, (8, 4), (48, 24), ratio, params(1e-3)).unwrap();
            let f = *s.patch().fine();
            let e = f.extent();
            let r = 0.04;
            let m = body_inset(r, ratio, f.h, params(1e-3).eps_factor).unwrap();
            let (xc, yc) = (0.5 * (e[0] + e[1]), 0.5 * (e[2] + e[3]));
            let k = s.add_circle(xc, yc, r, (0.0, 0.0, 0.0)).unwrap();
            for (x, y, dx, dy) in [
                (e[0] + m, yc, -1.0, 0.0),
                (e[1] - m, yc, 1.0, 0.0),
                (xc, e[2] + m, 0.0, -1.0),
                (xc, e[3] - m, 0.0, 1.0),
            ] {
                let ok = s.set_pose(k, Pose::at(x - 1e-9 * dx, y - 1e-9 * dy, 0.0));
                assert!(ok.is_ok(), "ratio {ratio}: ({x}, {y}) refused: {ok:?}");
                let bad = s.set_pose(k, Pose::at(x + 1e-6 * dx, y + 1e-6 * dy, 0.0));
                assert!(bad.is_err(), "ratio {ratio}: ({x}, {y}) + 1e-6 accepted");
            }
        }
    }

    /// A vortex carried by a uniform stream through the patch: its circulation is kept and it
    /// leaves the patch where a one-level run puts it, with its peak.
    #[test]
    fn a_vortex_carried_through_the_patch_keeps_its_circulation_and_its_path() {
        let (nu, u) = (5e-4, 0.5);
        let g = Grid::new(128, 64, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = PatchedSolver::new(g, (40, 16), (32, 32), 2, params(nu)).unwrap();
        s.set_free_stream(u, 0.0).unwrap();
        // Starts left of the patch (x ∈ [0.625, 1.125]), ends right of it.
        let (x0, y0, core) = (0.45, 0.5, 0.06);
        s.set_vorticity_from(blob(x0, y0, core)).unwrap();
        let gam0 = s.circulation();
        let t_end = 1.6;
        let mut worst: f64 = 0.0;
        while s.step_to(t_end).unwrap().is_some() {
            worst = worst.max((s.circulation() - gam0).abs());
        }
        // The transfers are exact; what remains is the outer taper removing remeshed tails, as in
        // the one-level run below (1.4e-9 there; 1e-9 here, 1.3e-2 with a band refilled from the
        // coarse level, the first design).
        assert!(
            worst < 5e-9 * gam0,
            "circulation drift {worst:.3e} of {gam0:.4}"
        );
        // The exact solution: a Lamb–Oseen core s² + 4νt carried to x0 + u t; the same run on the
        // coarse grid alone for comparison.
        let (xe, s2) = (x0 + u * t_end, core * core + 4.0 * nu * t_end);
        let peak_exact = 1.0 / (PI * s2);
        let centroid_and_peak = |w: &[f64]| {
            let (mut m0, mut mx, mut peak) = (0.0, 0.0, 0.0f64);
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let a = w[j * g.nx + i];
                    m0 += a;
                    mx += a * g.x(i);
                    peak = peak.max(a);
                }
            }
            (mx / m0, peak)
        };
        let mut w = g.zeros();
        s.composite_vorticity(&mut w).unwrap();
        let (xc, peak) = centroid_and_peak(&w);
        let mut one = FluidSolver::new(g, params(nu)).unwrap();
        one.set_free_stream(u, 0.0).unwrap();
        one.set_vorticity(&g.sample(blob(x0, y0, core))).unwrap();
        one.advance(t_end).unwrap();
        let (xc1, peak1) = centroid_and_peak(one.vorticity());
        assert!(
            (xc - xe).abs() < 1.5 * (xc1 - xe).abs() + 0.02 * g.h,
            "centroid two-level {xc:.5}, one-level {xc1:.5}, exact {xe:.5}"
        );
        let (e2, e1) = ((peak - peak_exact).abs(), (peak1 - peak_exact).abs());
        assert!(
            e2 < 1.5 * e1 + 1e-3 * peak_exact,
            "peak two-level {peak:.4}, one-level {peak1:.4}, exact {peak_exact:.4}"
        );
    }

    /// A solver from `make` resumed from `a`'s checkpoint (composite vorticity, then the state);
    /// the state vector for further checks.
    fn resumed(a: &PatchedSolver, make: impl Fn() -> PatchedSolver) -> (PatchedSolver, Vec<f64>) {
        use crate::flow::Flow;
        let mut w = a.coarse.grid().zeros();
        a.vorticity_into(&mut w);
        let mut st = Vec::new();
        Flow::export_state(a, &mut st);
        assert_eq!(st.len(), Flow::state_len(a));
        let mut b = make();
        b.set_vorticity_at(&w, a.t()).unwrap();
        Flow::import_state(&mut b, &st).unwrap();
        (b, st)
    }

    #[test]
    fn a_checkpoint_resumes_exactly() {
        use crate::flow::Flow;
        let g = Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let make = || {
            let mut s = PatchedSolver::new(g, (12, 6), (28, 20), 2, params(1e-3)).unwrap();
            s.set_free_stream(0.2, 0.0).unwrap();
            s.add_circle(0.7, 0.5, 0.06, (0.0, 0.0, 0.0)).unwrap();
            s
        };
        let mut a = make();
        for _ in 0..30 {
            a.step(None).unwrap();
        }
        let (mut b, st) = resumed(&a, make);
        for _ in 0..20 {
            assert_eq!(a.step(None).unwrap(), b.step(None).unwrap());
            assert_eq!(a.body_forces(0).unwrap(), b.body_forces(0).unwrap());
        }
        assert!(Flow::import_state(&mut b, &st[1..]).is_err());
    }

    /// Moments 0 and 1 (circulation, linear impulse) of both levels.
    fn moments(s: &PatchedSolver) -> [f64; 3] {
        crate::test_support::moments(&[
            (s.coarse.grid(), s.coarse.vorticity()),
            (s.fine.grid(), s.fine.vorticity()),
        ])
    }

    /// Re-placements by whole coarse cells in every direction, on random fields of both levels:
    /// circulation and linear impulse to rounding; the fine field afterwards is the old fine
    /// field where both patches own the cell, the injected coarse field where only the new one
    /// does (away from the new ring, which the transfers change by design). On either method;
    /// the Dirichlet solve's geometry moves with the patch.
    #[test]
    fn a_re_placement_conserves_circulation_and_impulse_and_moves_the_fine_field() {
        use crate::test_support::lcg;
        let g = Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let methods = [PatchPoisson::Superposition, PatchPoisson::Dirichlet];
        for (ratio, method) in [2, 3].into_iter().flat_map(|r| methods.map(|m| (r, m))) {
            let mut s = PatchedSolver::new(g, (20, 8), (20, 14), ratio, params(1e-3)).unwrap();
            s.set_patch_poisson(method).unwrap();
            s.add_circle(0.97, 0.47, 0.04, (0.0, 0.0, 0.0)).unwrap();
            s.follow(0.0).unwrap();
            let mut seed = 11;
            let wf: Vec<f64> = (0..s.fine.grid().len())
                .map(|_| lcg(&mut seed) - 0.5)
                .collect();
            let wc: Vec<f64> = (0..g.len()).map(|_| lcg(&mut seed) - 0.5).collect();
            s.coarse.set_vorticity(&wc).unwrap();
            s.fine.set_vorticity(&wf).unwrap();
            let PatchedSolver {
                coarse,
                fine,
                outer,
                ..
            } = &mut s;
            coarse.edit_vorticity(|_, wc| {
                fine.edit_vorticity(|_, wf| {
                    outer.patch().ring_to_coarse(wf, wc, RING);
                    outer.patch().owned_to_fine(wc, wf, RING);
                })
            });
            for (di, dj) in [(3, 0), (-1, 2), (0, -3), (-4, -1), (2, 2)] {
                let m0 = moments(&s);
                let (old_f, old_c) = (s.fine.vorticity().to_vec(), s.coarse.vorticity().to_vec());
                let (old_grid, ((i0, j0), (mx, my))) = (*s.fine.grid(), s.patch().cells());
                s.shift_by(di, dj).unwrap();
                if let Some(d) = &s.dirichlet {
                    assert_eq!(d.patch().cells(), s.patch().cells());
                    assert_eq!(d.patch().fine(), s.patch().fine());
                }
                let m1 = moments(&s);
                for k in 0..3 {
                    let scale = m0[0].abs().max(1.0);
                    assert!(
                        (m1[k] - m0[k]).abs() < 1e-13 * scale * 100.0,
                        "ratio {ratio}, shift ({di}, {dj}), moment {k}: {} vs {}",
                        m0[k],
                        m1[k]
                    );
                }
                let f = *s.fine.grid();
                assert_eq!(
                    (f.x0 - old_grid.x0, f.y0 - old_grid.y0),
                    (di as f64 * g.h, dj as f64 * g.h)
                );
                // Fine node (k, l) of the new patch: coarse cell (a, b) of it.
                let ((n0, m0j), _) = s.patch().cells();
                assert_eq!(
                    (n0 as isize, m0j as isize),
                    (i0 as isize + di, j0 as isize + dj)
                );
                let deep = RING + 1;
                let mut checked = [0, 0];
                for l in 0..f.ny {
                    for k in 0..f.nx {
                        let (a, b) = (k / ratio, l / ratio);
                        if a < deep || b < deep || a >= mx - deep || b >= my - deep {
                            continue;
                        }
                        // Position in the old patch's fine indices and cells.
                        let (ko, lo) = (
                            k as isize + di * ratio as isize,
                            l as isize + dj * ratio as isize,
                        );
                        let (ao, bo) =
                            (ko.div_euclid(ratio as isize), lo.div_euclid(ratio as isize));
                        let old_owned = ao >= RING as isize
                            && bo >= RING as isize
                            && ao < (mx - RING) as isize
                            && bo < (my - RING) as isize;
                        let new = s.fine.vorticity()[l * f.nx + k];
                        if old_owned {
                            assert_eq!(new, old_f[lo as usize * f.nx + ko as usize]);
                            checked[0] += 1;
                        } else {
                            let (ic, jc) = (n0 + a, m0j + b);
                            assert_eq!(new, old_c[jc * g.nx + ic], "injected ({k}, {l})");
                            checked[1] += 1;
                        }
                    }
                }
                assert!(checked[0] > 0 && checked[1] > 0, "{checked:?}");
            }
            assert_eq!(s.shifts(), 5);
        }
    }

    /// A circle towed across the domain at 0.5 m/s through a patch that follows it, the fine
    /// level's ψ by `method`, moved between the halves of each step as the coupled layer moves
    /// its bodies. Returns the solver and the largest change of moments 0 and 1 (relative to
    /// max|ω| h²) across a `begin_step` (with its re-placement, if due).
    fn tow(method: PatchPoisson, x_end: f64) -> (PatchedSolver, f64) {
        let g = Grid::new(128, 64, 2.0, 1.0, (0.0, 0.0)).unwrap();
        let mut s = PatchedSolver::new(g, (14, 16), (24, 32), 2, params(1e-3)).unwrap();
        s.set_patch_poisson(method).unwrap();
        let (r, u) = (0.05, 0.5);
        let mut x = 0.45;
        let k = s.add_circle(x, 0.5, r, (u, 0.0, 0.0)).unwrap();
        s.follow(0.02).unwrap();
        let mut worst: f64 = 0.0;
        while x < x_end {
            // `begin_step` re-places the patch (if due) and changes no vorticity otherwise.
            let before = moments(&s);
            let dt = s.begin_step(None).unwrap();
            let after = moments(&s);
            let scale = s.fine.omega_max() * g.h * g.h;
            for k in 0..3 {
                worst = worst.max((after[k] - before[k]).abs() / scale);
            }
            x += u * dt;
            s.set_pose(k, Pose::moving(x, 0.5, 0.0, (u, 0.0, 0.0)))
                .unwrap_or_else(|e| panic!("body at x = {x:.4} left the patch: {e}"));
            s.finish_step().unwrap();
        }
        (s, worst)
    }

    /// [`tow`] by either method: the body never leaves the patch (set_pose enforces the
    /// clearance), the patch moves with it, and the shifts add no vorticity (moments 0 and 1
    /// through every re-placement to rounding; bodies make vorticity only in `finish_step`).
    #[test]
    fn a_towed_body_never_leaves_a_following_patch() {
        for method in [PatchPoisson::Superposition, PatchPoisson::Dirichlet] {
            let (s, worst) = tow(method, 1.55);
            let x0_patch = 14.0 * s.coarse.grid().h;
            assert!(s.shifts() >= 5, "{method:?}: {} shifts", s.shifts());
            assert!(
                worst < 1e-10,
                "{method:?}: moments moved by {worst:.3e} of max|ω| h² at a re-placement"
            );
            assert!(
                s.patch().fine().x0 - x0_patch > 0.9,
                "{method:?}: patch moved {}",
                s.patch().fine().x0 - x0_patch
            );
            assert!(s.circulation().is_finite());
        }
    }

    /// The towed circle of [`tow`] on a following patch solved by [`PatchPoisson::Dirichlet`]
    /// tracks the superposition's run: the same re-placements (the same patch at the end), and
    /// after 2.2 s and 70 shifts the drag within 0.2 % (measured 7.3e-4) and the fine velocity
    /// and both levels' vorticity within 6 % of their maxima (measured 4.0e-2 for the velocity,
    /// inside the clearance as on the whole patch, 4.0e-2 for the fine and 3.1e-2 for the
    /// composite vorticity: the methods differ by the 5-point operator's second-order error,
    /// largest at the body's boundary layer; docs/refinement.md, "Patch Poisson methods").
    #[test]
    fn a_towed_body_on_a_following_dirichlet_patch_tracks_the_superposition() {
        let (d, _) = tow(PatchPoisson::Dirichlet, 1.55);
        let (s, _) = tow(PatchPoisson::Superposition, 1.55);
        assert_eq!(d.shifts(), s.shifts());
        assert_eq!(d.patch().cells(), s.patch().cells());
        let max = |a: &[f64]| a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let f = *s.fine.grid();
        let inset = s.body_clearance();
        let diff = |a: &[f64], b: &[f64], inner: bool| {
            let mut e = 0.0f64;
            for l in 0..f.ny {
                for k in 0..f.nx {
                    let edge = k.min(l).min(f.nx - 1 - k).min(f.ny - 1 - l);
                    if !inner || edge >= inset {
                        e = e.max((a[l * f.nx + k] - b[l * f.nx + k]).abs());
                    }
                }
            }
            e / max(b)
        };
        let (ud, vd) = d.fine.velocity();
        let (us, vs) = s.fine.velocity();
        let du = [true, false].map(|inner| diff(ud, us, inner).max(diff(vd, vs, inner)));
        let g = *s.coarse.grid();
        let (mut wd, mut ws) = (g.zeros(), g.zeros());
        d.composite_vorticity(&mut wd).unwrap();
        s.composite_vorticity(&mut ws).unwrap();
        let dw = wd
            .iter()
            .zip(&ws)
            .fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
            / max(&ws);
        let dwf = diff(d.fine.vorticity(), s.fine.vorticity(), false);
        let (fd, fs) = (d.body_forces(0).unwrap(), s.body_forces(0).unwrap());
        let (dd, ds) = (
            fd.penalization[0] + fd.projection[0],
            fs.penalization[0] + fs.projection[0],
        );
        let df = (dd - ds).abs() / ds.abs();
        eprintln!(
            "{} shifts; dirichlet vs superposition, of the maxima: fine velocity (inner, all) \
             {:.3e}, {:.3e}; fine vorticity {dwf:.3e}; composite vorticity {dw:.3e}; drag \
             {dd:.6} vs {ds:.6} ({df:.3e})",
            s.shifts(),
            du[0],
            du[1]
        );
        assert!(
            df < 2e-3 && du[0] < 6e-2 && du[1] < 6e-2 && dw < 6e-2 && dwf < 6e-2,
            "drag {df:.3e}, velocity {du:?}, vorticity {dw:.3e}, {dwf:.3e}"
        );
    }

    /// The first half of a patched step (the bodies' rasterisation, `R ω_f`, the coarse solve,
    /// the fine level's ψ by either method with its coupling, the velocities) gives the same
    /// bits on two threads as on one, after a re-placement, with eight ellipses on the patch.
    /// (The second half is not thread-count independent: the remesh's strips follow the thread
    /// count, [`crate::advect`].)
    #[cfg(feature = "parallel")]
    #[test]
    fn the_first_half_of_a_step_gives_the_same_bits_on_two_threads() {
        let g = Grid::new(128, 64, 2.0, 1.0, (0.0, 0.0)).unwrap();
        for method in [PatchPoisson::Superposition, PatchPoisson::Dirichlet] {
            let run = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut s = PatchedSolver::new(g, (30, 14), (70, 36), 2, params(1e-3)).unwrap();
                    s.set_patch_poisson(method).unwrap();
                    s.set_free_stream(0.3, 0.1).unwrap();
                    s.set_vorticity_from(|x, y| {
                        blob(0.9, 0.5, 0.08)(x, y) - 0.7 * blob(1.3, 0.45, 0.05)(x, y)
                            + 0.3 * blob(0.3, 0.5, 0.1)(x, y)
                    })
                    .unwrap();
                    for i in 0..8 {
                        let x = 0.8 + 0.0825 * i as f64;
                        s.add_body(
                            Shape::Ellipse {
                                a: 0.03125,
                                b: 0.00625,
                            },
                            Pose::moving(x, 0.5, 0.1 * i as f64, (0.1, 0.02, 0.3)),
                        )
                        .unwrap();
                    }
                    s.follow(0.0).unwrap();
                    s.shift_by(2, 1).unwrap();
                    s.begin_step(Some(1e-3)).unwrap();
                    let chi = s.fine.chi().to_vec();
                    let (u, v) = s.fine.velocity();
                    let (uc, vc) = s.coarse.velocity();
                    let psi = s.fine.psi_ext().to_vec();
                    (u.to_vec(), v.to_vec(), uc.to_vec(), vc.to_vec(), psi, chi)
                })
            };
            let (one, two) = (run(1), run(2));
            assert!(
                one.5.iter().any(|&c| c > 0.5),
                "{method:?}: no body rasterised"
            );
            assert!(one == two, "{method:?}: two threads differ from one");
        }
    }

    /// After two shifts, a resumed solver takes the same steps bit for bit through further
    /// shifts, on either method; the state carries the method, and a state of the other method
    /// is refused.
    #[test]
    fn a_following_patch_resumes_exactly_from_a_checkpoint() {
        use crate::flow::Flow;
        let g = Grid::new(64, 32, 2.0, 1.0, (0.0, 0.0)).unwrap();
        for method in [PatchPoisson::Superposition, PatchPoisson::Dirichlet] {
            let make = || {
                let mut s = PatchedSolver::new(g, (6, 6), (18, 20), 2, params(1e-3)).unwrap();
                s.set_patch_poisson(method).unwrap();
                s.set_free_stream(-0.3, 0.0).unwrap();
                s.add_circle(0.45, 0.5, 0.05, (0.0, 0.0, 0.0)).unwrap();
                s.follow(0.01).unwrap();
                s
            };
            let mut a = make();
            let mut x = 0.45;
            let go = |s: &mut PatchedSolver, x: &mut f64| {
                let dt = s.begin_step(None).unwrap();
                *x += 0.3 * dt;
                s.set_pose(0, Pose::moving(*x, 0.5, 0.0, (0.3, 0.0, 0.0)))
                    .unwrap();
                s.finish_step().unwrap();
            };
            while a.shifts() < 2 {
                go(&mut a, &mut x);
            }
            let (mut b, st) = resumed(&a, make);
            assert_eq!(b.patch_poisson(), method);
            b.set_pose(0, Pose::moving(x, 0.5, 0.0, (0.3, 0.0, 0.0)))
                .unwrap();
            assert_eq!(a.patch().cells(), b.patch().cells());
            let mut xb = x;
            for _ in 0..120 {
                go(&mut a, &mut x);
                go(&mut b, &mut xb);
                assert_eq!(a.body_forces(0).unwrap(), b.body_forces(0).unwrap());
                assert_eq!(a.fine.vorticity(), b.fine.vorticity());
            }
            assert!(a.shifts() > 2, "{method:?}");
            // The other method's solver refuses this state (its length or its tag).
            let mut other = make();
            let swap = match method {
                PatchPoisson::Superposition => PatchPoisson::Dirichlet,
                PatchPoisson::Dirichlet => PatchPoisson::Superposition,
            };
            other.set_patch_poisson(swap).unwrap();
            assert!(Flow::import_state(&mut other, &st).is_err(), "{method:?}");
            if method == PatchPoisson::Dirichlet {
                let mut bad = st.clone();
                *bad.last_mut().unwrap() = 0.0;
                let e = Flow::import_state(&mut make(), &bad).unwrap_err();
                assert!(e.to_string().contains("patch_poisson"), "{e}");
            }
        }
    }
}
