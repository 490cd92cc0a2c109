//! Validation of the coupled solver: towed-ellipse drag and its grid convergence,
//! penalization force vs. vortex-impulse momentum balance, a free body accelerating to a uniform
//! stream, a self-propelled swimmer, and the largest stable coupled Δt.
//!
//! The plain `#[test]`s are the CI variants (coarse grids, < 1 min in release on two cores).
//! The `#[ignore]`d `study_*` tests are the heavy studies; they print one `ROW {json}` line per
//! case and are run and tabulated by `benches/validate_coupled.py` (results in docs/coupling.md):
//!
//! ```text
//! cargo test --release -p fsi --test validation -- --ignored --nocapture --test-threads=1
//! ```

use std::f64::consts::PI;

use fsi::{CoupledSim, Current, JointPd};
use nalgebra::Vector2;
use snake_mbs::{AddedMass, LinkGeometry, SnakeMbs};
use vpm_core::{Flow, FluidSolver, Grid, Params, PatchedSolver, Pose, Precision};

const RHO: f64 = 997.0;
const NU: f64 = 1e-4;

fn fluid(nx: usize, lx: f64, ly: f64, nu: f64) -> FluidSolver {
    let ny = (nx as f64 * ly / lx).round() as usize;
    let grid = Grid::new(nx, ny, lx, ly, (0.0, 0.0)).unwrap();
    let mut p = Params::new(nu);
    p.rho_f = RHO;
    FluidSolver::new(grid, p).unwrap()
}

/// Vortex impulse `I = ∫ (y ω, −x ω) dA` (free space: the momentum of the whole penalized fluid
/// per unit density, exact for a field of zero total circulation).
fn impulse(f: &FluidSolver) -> [f64; 2] {
    let g = f.grid();
    let w = f.vorticity();
    let (mut ix, mut iy) = (0.0, 0.0);
    for j in 0..g.ny {
        let y = g.y(j);
        for i in 0..g.nx {
            let o = w[j * g.nx + i];
            ix += y * o;
            iy -= g.x(i) * o;
        }
    }
    [ix * g.h * g.h, iy * g.h * g.h]
}

// ---------------------------------------------------------------------------------------------
// 1 + 3. Towed ellipse: drag, and penalization force vs. momentum balance.

/// Towed-ellipse geometry: semi-axes a = 0.08 m, b = 0.2a (the links' aspect ratio), domain
/// [0, 1] × [0, 0.5] m, towed at U = 0.16 m/s (the paper's Vm) in −x from (0.75, 0.25) through
/// still fluid, ν = 1e-4 m²/s (Re = U·2a/ν = 256).
const TOW_A: f64 = 0.08;
const TOW_U: f64 = 0.16;

#[derive(Debug)]
struct Tow {
    nx: usize,
    broadside: bool,
    /// Cd from the total force (penalization + projection), window mean.
    cd: f64,
    /// Cd from the penalization force alone.
    cd_pen: f64,
    /// Window mean of the penalization force and of `−ρ dI/dt` along the tow (N/m).
    f_pen: f64,
    f_impulse: f64,
    /// Largest per-step |F_pen − (−ρ ΔI/Δt)| in the window, relative to the mean |F_pen|.
    max_step_dev: f64,
    mean_dt: f64,
    cells_thick: f64,
}

/// Ellipse towed at constant velocity along its major axis (`broadside = false`) or broadside,
/// set by `set_pose` between `begin_step` and `finish_step` as in Algorithm 1 (χⁿ⁺¹ for the
/// penalization). Forces are the force on the body by the fluid; drag is +x (tow is −x).
fn tow(nx: usize, broadside: bool, t_end: f64, window: (f64, f64)) -> Tow {
    let b = 0.2 * TOW_A;
    let mut f = fluid(nx, 1.0, 0.5, NU);
    let (x0, y0) = (0.75, 0.25);
    let angle = if broadside { PI / 2.0 } else { 0.0 };
    let k = f
        .add_ellipse(x0, y0, TOW_A, b, angle, (-TOW_U, 0.0, 0.0))
        .unwrap();
    let (mut fp, mut ft, mut ti) = (0.0, 0.0, 0.0);
    let mut devs = Vec::new();
    let (mut tw, mut steps) = (0.0, 0usize);
    let mut i_start = None;
    let mut i_end = [0.0; 2];
    while f.t() < t_end - 1e-12 {
        let i0 = impulse(&f);
        let t0 = f.t();
        let dt = f.begin_step(None).unwrap();
        f.set_pose(
            k,
            Pose::moving(x0 - TOW_U * (t0 + dt), y0, angle, (-TOW_U, 0.0, 0.0)),
        )
        .unwrap();
        f.finish_step().unwrap();
        let i1 = impulse(&f);
        let bf = f.body_forces(k).unwrap();
        if t0 >= window.0 - 1e-12 && f.t() <= window.1 + 1e-9 {
            i_start.get_or_insert(i0);
            i_end = i1;
            fp += bf.penalization[0] * dt;
            ft += (bf.penalization[0] + bf.projection[0]) * dt;
            ti += dt;
            devs.push(bf.penalization[0] + RHO * (i1[0] - i0[0]) / dt);
            tw += dt;
            steps += 1;
        }
    }
    let i_start = i_start.expect("window inside the run");
    let f_pen = fp / ti;
    let len = if broadside { 2.0 * TOW_A } else { 2.0 * b };
    let q = 0.5 * RHO * TOW_U * TOW_U * len;
    let max_dev = devs.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    Tow {
        nx,
        broadside,
        cd: ft / ti / q,
        cd_pen: f_pen / q,
        f_pen,
        f_impulse: -RHO * (i_end[0] - i_start[0]) / ti,
        max_step_dev: max_dev / f_pen.abs(),
        mean_dt: tw / steps as f64,
        cells_thick: 2.0 * b / f.grid().h,
    }
}

fn tow_row(r: &Tow) {
    println!(
        "ROW {{\"study\":\"tow\",\"nx\":{},\"broadside\":{},\"cd\":{:.5},\"cd_pen\":{:.5},\
         \"f_pen\":{:.6e},\"f_impulse\":{:.6e},\"max_step_dev\":{:.3e},\"mean_dt\":{:.4e},\
         \"cells_thick\":{:.2}}}",
        r.nx,
        r.broadside,
        r.cd,
        r.cd_pen,
        r.f_pen,
        r.f_impulse,
        r.max_step_dev,
        r.mean_dt,
        r.cells_thick
    );
}

#[test]
fn towed_ellipse_drag_converges_on_two_grids_broadside_above_along_axis() {
    // 128×64 and 256×128 over [0, 1] × [0, 0.5] m: the ellipse is 4.1 and 8.2 cells thick.
    // Window mean over t ∈ [0.4, 0.8] s (0.5–1 chord lengths travelled after the impulsive start).
    let mut cd = [[0.0; 2]; 2];
    for (o, broadside) in [false, true].into_iter().enumerate() {
        for (g, nx) in [128, 256].into_iter().enumerate() {
            let r = tow(nx, broadside, 0.8, (0.4, 0.8));
            tow_row(&r);
            assert!(r.cd.is_finite() && r.cd > 0.0, "{r:?}");
            cd[o][g] = r.cd;
        }
    }
    for (o, name) in ["along the axis", "broadside"].iter().enumerate() {
        let rel = (cd[o][0] - cd[o][1]).abs() / cd[o][1];
        assert!(
            rel < TOW_GRID_TOL,
            "{name}: Cd {:?}, change {rel:.3}",
            cd[o]
        );
    }
    // Drag per unit frontal length: a plate broadside has Cd ~ 2-3, streamlined ~ 0.1-1 at Re ~ 250.
    assert!(
        cd[1][1] > 1.0 && cd[1][1] < 4.0,
        "broadside Cd {}",
        cd[1][1]
    );
    let f_along = cd[0][1] * 2.0 * 0.2 * TOW_A;
    let f_broad = cd[1][1] * 2.0 * TOW_A;
    assert!(
        f_broad > 3.0 * f_along,
        "broadside drag {f_broad} vs along-axis {f_along} (per q)"
    );
}

/// Relative Cd change allowed between 128 and 256 cells (measured: 5 % broadside, 21 % along the
/// axis, where the early-time boundary layer δ ≈ √(νt) ≈ 7 mm is only ~1–2 cells at 128).
const TOW_GRID_TOL: f64 = 0.25;

#[test]
fn penalization_force_equals_minus_rho_d_impulse_dt_for_a_towed_ellipse() {
    // Momentum balance of the whole (penalized) fluid in free space: the penalization is the only
    // source of momentum, so F_pen (55c) = −ρ dI/dt with I = ∫(yω, −xω) dA. Advection with M4′
    // remeshing and the 5-point diffusion conserve the first moments of ω; only the particle
    // threshold and the boundary taper (far from the body here) do not.
    for broadside in [false, true] {
        let r = tow(128, broadside, 0.5, (0.1, 0.5));
        tow_row(&r);
        let rel = (r.f_pen - r.f_impulse).abs() / r.f_pen.abs();
        // Measured 3e-3 (window) and 5e-3 (per step): not exact because the vorticity is advected
        // by u_λ, which is not the Biot–Savart velocity of ω_λ, so ∫ u ω ≠ 0 discretely.
        assert!(rel < 1e-2, "window mean: {r:?} (rel {rel:.2e})");
        assert!(r.max_step_dev < 2e-2, "per step: {r:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Coupled snakes.

/// Added-mass correction with `mc` kg/m per link and `mc l²/3` rotational (as `build_sim`).
fn added(mc: f64) -> AddedMass {
    let l = LinkGeometry::table_ii().half_length();
    AddedMass::new(mc, mc * l * l / 3.0, true).unwrap()
}

/// TableII's `added_mass = 2.0` kg/m.
fn table_ii_added() -> AddedMass {
    added(2.0)
}

/// Table II links (a = 31.25 mm, b = 0.2a, c = 10 mm) on [0, 2] × [0, 1] m with `nx × nx/2`
/// cells, straight at `p0` with heading `heading`, at rest; n_sub = 10 and the in-loop JointPd of
/// `TableII` (scale 0.005, Kφ1 = 100, Kφ2 = 2500, u_max = 100) with φd = 0.
fn snake_sim(
    nx: usize,
    n: usize,
    p0: (f64, f64),
    heading: f64,
    added: AddedMass,
    current: Current,
) -> CoupledSim {
    let f = fluid(nx, 2.0, 1.0, NU);
    let mut snake = SnakeMbs::new(n, LinkGeometry::table_ii(), added).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(p0.0, p0.1);
    s.theta.fill(heading);
    snake.set_state(s).unwrap();
    let mut c = CoupledSim::new(f, snake, current).unwrap();
    c.set_substeps(10).unwrap();
    c.set_joint_pd(JointPd::new(n, 0.005, 100.0, 2500.0, 100.0).unwrap())
        .unwrap();
    let z = vec![0.0; n - 1];
    c.joint_pd_mut()
        .unwrap()
        .set_reference(0.0, &z, &z, &z)
        .unwrap();
    c
}

// ---------------------------------------------------------------------------------------------
// 2. A neutrally buoyant free body released in a uniform stream.

/// Two links held straight by the stiff JointPd, broadside to a stream `vx` (heading π/2), released
/// at rest. Returns `(t, v_cm,x, v_cm,y)` every 10 ms.
fn stream(nx: usize, vx: f64, t_end: f64) -> Vec<(f64, f64, f64)> {
    let cur = Current {
        vx,
        ..Default::default()
    };
    let mut c = snake_sim(nx, 2, (0.6, 0.5), PI / 2.0, table_ii_added(), cur);
    let mut out = Vec::new();
    let n = (t_end / 0.01).round() as usize;
    for k in 1..=n {
        c.advance_pd(k as f64 * 0.01).unwrap();
        let v = c.snake().state().p_cm_dot;
        out.push((c.t(), v.x, v.y));
    }
    out
}

fn stream_rows(nx: usize, vx: f64, s: &[(f64, f64, f64)]) {
    for &(t, v, vy) in s
        .iter()
        .filter(|r| ((r.0 * 100.0).round() as usize) % 10 == 0)
    {
        println!(
            "ROW {{\"study\":\"stream\",\"nx\":{nx},\"t\":{t:.3},\"v_over_U\":{:.4},\"vy_over_U\":{:.4}}}",
            v / vx,
            vy / vx
        );
    }
}

#[test]
fn neutrally_buoyant_body_released_in_a_uniform_stream_accelerates_to_the_stream_speed() {
    // The released body (ρs = ρf) first jumps towards U by the added-mass impulse (potential flow:
    // v = U m_a/(m + m_a), m_a ≫ m broadside) and then drag closes the slip ~ 1/(1 + k t).
    // 512×256 (links 3.2 cells thick); at 256×128 (1.6 cells) this case was unstable until the
    // added-mass correction was held over the sub-steps (docs/coupling.md section 7).
    let vx = 0.1;
    let s = stream(512, vx, 0.6);
    stream_rows(512, vx, &s);
    let at = |t: f64| s.iter().find(|r| r.0 >= t - 1e-9).unwrap().1;
    for &(t, v, vy) in s.iter().filter(|r| r.0 >= 0.1 - 1e-9) {
        assert!(
            v > 0.9 * vx && v < 1.01 * vx,
            "t = {t}: v = {v} not in [0.9, 1.01] U, U = {vx}"
        );
        assert!(vy.abs() < 0.01 * vx, "t = {t}: transverse v = {vy}");
    }
    // The slip keeps closing (measured 4.6 % at 0.1 s, 3.6 % at 0.6 s, 2.8 % at 2 s).
    assert!(vx - at(0.6) < vx - at(0.1), "slip not decreasing");
}

// ---------------------------------------------------------------------------------------------
// 4. Self-propelled swimmer with a fixed gait.

/// Fixed gait φd,i = α r(t) sin(ωt + iδ) (α = 40°, δ = 60°, Table II) with a smoothstep amplitude
/// ramp r over the first 0.5 s; references refreshed every 10 ms (the in-loop JointPd extrapolates
/// them to second order between refreshes).
fn gait(t: f64, omega: f64, out: &mut [Vec<f64>; 3]) {
    let (alpha, delta, tr) = (40f64.to_radians(), 60f64.to_radians(), 0.5);
    let s = (t / tr).min(1.0);
    let (r, r1, r2) = if s < 1.0 {
        (
            3.0 * s * s - 2.0 * s * s * s,
            6.0 * s * (1.0 - s) / tr,
            (6.0 - 12.0 * s) / (tr * tr),
        )
    } else {
        (1.0, 0.0, 0.0)
    };
    let [p, v, a] = out;
    for (i, ((p, v), a)) in p.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).enumerate() {
        let (sn, cs) = (omega * t + i as f64 * delta).sin_cos();
        *p = alpha * r * sn;
        *v = alpha * (r1 * sn + r * omega * cs);
        *a = alpha * (r2 * sn + 2.0 * r1 * omega * cs - r * omega * omega * sn);
    }
}

#[derive(Debug)]
struct Swim {
    nx: usize,
    /// Mean CM velocity over the window (m/s).
    u: f64,
    v: f64,
    mean_dt: f64,
    steps: u64,
    /// Largest joint tracking error in the window (rad).
    joint_err: f64,
    wall_s: f64,
}

/// A study knob from the environment: `None` when unset; a value that is not a number stops the
/// study with the variable's name.
fn env_f64(name: &str) -> Option<f64> {
    let v = std::env::var(name).ok()?;
    Some(
        v.trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v:?} is not a number")),
    )
}

/// 8-link swimmer, heading 0, from (0.6, 0.5) m in still fluid, gait at `omega` rad/s, until
/// `t_end`; mean velocity over `window` (whole gait periods). `dt_max`, `lcfl` as given.
fn swim(
    nx: usize,
    omega: f64,
    t_end: f64,
    window: (f64, f64),
    added: AddedMass,
    dt_max: f64,
    lcfl: f64,
) -> Result<Swim, String> {
    let n = 8;
    // SWIM_LX=L: a domain L m long (default 2 m) at the same h = 2/nx, for runs longer than the
    // ≈ 5 s the swimmer needs to cross the paper's 2 m.
    let lx = env_f64("SWIM_LX").unwrap_or(2.0);
    let cells = (nx as f64 * lx / 2.0).round() as usize;
    let grid = Grid::new(
        cells,
        nx / 2,
        cells as f64 * 2.0 / nx as f64,
        1.0,
        (0.0, 0.0),
    )
    .unwrap();
    let mut p = Params::new(NU);
    p.rho_f = RHO;
    p.dt_max = dt_max;
    p.lcfl = lcfl;
    // SWIM_PRECISION=f32: the opt-in single-precision Poisson transforms.
    if let Some(pr) = std::env::var("SWIM_PRECISION")
        .ok()
        .and_then(|v| Precision::from_name(&v))
    {
        p.precision = pr;
    }
    // SWIM_EPS=F / SWIM_OFFSET=F: eps_factor and surface_offset (the body representation study).
    p.eps_factor = env_f64("SWIM_EPS").unwrap_or(p.eps_factor);
    p.surface_offset = env_f64("SWIM_OFFSET").unwrap_or(p.surface_offset);
    let mut snake = SnakeMbs::new(n, LinkGeometry::table_ii(), added).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(0.6, 0.5);
    snake.set_state(s).unwrap();
    // SWIM_PATCH=R: a refinement patch of ratio R (docs/refinement.md) over SWIM_PATCH_BOX =
    // "x0,x1,y0,y1" m (default 0.25,1.9,0.3,0.7: the swimmer's path), in whole coarse cells.
    if let Some(r) = env_f64("SWIM_PATCH") {
        let bx: Vec<f64> = std::env::var("SWIM_PATCH_BOX")
            .unwrap_or_else(|_| "0.25,1.9,0.3,0.7".into())
            .split(',')
            .map(|v| v.trim().parse().expect("SWIM_PATCH_BOX: four numbers"))
            .collect();
        let h = grid.h;
        let (i0, j0) = ((bx[0] / h).floor() as usize, (bx[2] / h).floor() as usize);
        let (mx, my) = (
            (bx[1] / h).ceil() as usize - i0,
            (bx[3] / h).ceil() as usize - j0,
        );
        let f = PatchedSolver::new(grid, (i0, j0), (mx, my), r as usize, p)
            .map_err(|e| e.to_string())?;
        let mut c = CoupledSim::new(f, snake, Current::default()).map_err(|e| e.to_string())?;
        // SWIM_FOLLOW=D: the patch follows the swimmer (docs/moving-patch.md), re-placed when a
        // link comes within D m of the region it must stay in; SWIM_PATCH_BOX is then the
        // starting patch (the swimmer and its margins).
        if let Some(trigger) = env_f64("SWIM_FOLLOW") {
            c.fluid_mut().follow(trigger).map_err(|e| e.to_string())?;
        }
        // SWIM_POISSON=dirichlet: the patch's Dirichlet solve (docs/refinement.md).
        if std::env::var("SWIM_POISSON").is_ok_and(|v| v == "dirichlet") {
            c.fluid_mut()
                .set_patch_poisson(vpm_core::patch_dirichlet::PatchPoisson::Dirichlet)
                .map_err(|e| e.to_string())?;
        }
        return run_swim(c, nx, omega, t_end, window);
    }
    let f = FluidSolver::new(grid, p).unwrap();
    let c = CoupledSim::new(f, snake, Current::default()).map_err(|e| e.to_string())?;
    run_swim(c, nx, omega, t_end, window)
}

/// The fixed-gait run of [`swim`] on a coupled simulation of either fluid.
fn run_swim<F: Flow>(
    mut c: CoupledSim<F>,
    nx: usize,
    omega: f64,
    t_end: f64,
    window: (f64, f64),
) -> Result<Swim, String> {
    let n = c.snake().n_links();
    c.set_substeps(10).unwrap();
    c.set_joint_pd(JointPd::new(n, 0.005, 100.0, 2500.0, 100.0).unwrap())
        .unwrap();
    let mut refs = [vec![0.0; n - 1], vec![0.0; n - 1], vec![0.0; n - 1]];
    let (mut p_a, mut p_b) = (None, Vector2::zeros());
    let (mut steps, mut joint_err) = (0u64, 0.0f64);
    let mut steps_w = 0u64;
    let clock = std::time::Instant::now();
    let periods = (t_end / 0.01).round() as usize;
    for k in 0..periods {
        let t = k as f64 * 0.01;
        if (t - window.0).abs() < 1e-9 {
            p_a = Some(c.snake().state().p_cm);
            steps_w = 0;
        }
        gait(t, omega, &mut refs);
        if std::env::var("SWIM_DEBUG").is_ok() && k % 10 == 0 {
            let st = c.snake().state();
            let phi = c.snake().joint_angles();
            eprintln!(
                "t {t:.2} p {:.4} {:.4} v {:.4} {:.4} err {:.3} u {:?}",
                st.p_cm.x,
                st.p_cm.y,
                st.p_cm_dot.x,
                st.p_cm_dot.y,
                (0..n - 1)
                    .map(|i| (phi[i] - refs[0][i]).abs())
                    .fold(0.0, f64::max),
                c.last_torques()
                    .iter()
                    .map(|u| (u * 1e3).round() / 1e3)
                    .collect::<Vec<_>>()
            );
        }
        if t >= window.0 - 1e-9 {
            let phi = c.snake().joint_angles();
            for i in 0..n - 1 {
                joint_err = joint_err.max((phi[i] - refs[0][i]).abs());
            }
        }
        c.joint_pd_mut()
            .unwrap()
            .set_reference(t, &refs[0], &refs[1], &refs[2])
            .unwrap();
        let m = c
            .advance_pd((k + 1) as f64 * 0.01)
            .map_err(|e| format!("t = {t:.3}: {e}"))?;
        steps += m;
        steps_w += m;
        let v = c.snake().state().p_cm_dot;
        if v.norm().is_nan() || v.norm() >= 2.0 {
            return Err(format!("t = {t:.3}: |v_cm| = {}", v.norm()));
        }
        if (c.t() - window.1).abs() < 1e-9 {
            p_b = c.snake().state().p_cm;
        }
    }
    let d = p_b - p_a.expect("window start inside the run");
    let tw = window.1 - window.0;
    Ok(Swim {
        nx,
        u: d.x / tw,
        v: d.y / tw,
        mean_dt: tw / steps_w as f64,
        steps,
        joint_err,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

fn swim_row(r: &Swim, omega: f64) {
    println!(
        "ROW {{\"study\":\"swim\",\"nx\":{},\"omega\":{omega:.4},\"u\":{:.7},\"v\":{:.7},\
         \"mean_dt\":{:.4e},\"steps\":{},\"joint_err\":{:.4},\"wall_s\":{:.1}}}",
        r.nx, r.u, r.v, r.mean_dt, r.steps, r.joint_err, r.wall_s
    );
}

/// Gait frequency of the swimmer studies: 1 Hz.
const GAIT_OMEGA: f64 = 2.0 * PI;

#[test]
fn head_is_the_last_link_at_plus_x_for_heading_zero() {
    let snake = SnakeMbs::new(8, LinkGeometry::table_ii(), AddedMass::default()).unwrap();
    let (mut x, mut y, mut a) = (vec![0.0; 8], vec![0.0; 8], vec![0.0; 8]);
    snake.link_poses_into(&mut x, &mut y, &mut a);
    assert!(x.windows(2).all(|w| w[1] > w[0]), "{x:?}");
}

#[test]
fn self_propelled_swimmer_with_a_fixed_gait_swims_towards_its_head() {
    // The gait's wave runs from the head (link N, +x) to the tail, so thrust points to +x.
    // 512×256 (links 3.2 cells thick). At 256×128 the coupling had bursts (joint errors of 2 rad,
    // |v| kicks of 0.5 m/s) until the added-mass correction was held over the sub-steps
    // (docs/coupling.md section 7); it now swims at 0.17 m/s there, 21 % below 512×256.
    let r = swim(
        512,
        GAIT_OMEGA,
        2.0,
        (1.0, 2.0),
        table_ii_added(),
        1e-3,
        0.1,
    )
    .unwrap();
    swim_row(&r, GAIT_OMEGA);
    assert!(r.u > 0.05, "mean forward speed {} m/s: {r:?}", r.u);
    assert!(r.u > 3.0 * r.v.abs(), "{r:?}");
    assert!(r.joint_err < 0.2, "gait not tracked: {r:?}");
}

// ---------------------------------------------------------------------------------------------
// 6. Largest stable Δt.

/// Straight 8-link snake coasting at 0.1 m/s through still fluid (free joints, no torques) with a
/// fixed Δt for 0.2 s; returns the largest |v_cm| seen, or ∞ if the step failed / went non-finite.
fn coast(nx: usize, dt: f64, added: AddedMass) -> f64 {
    let f = fluid(nx, 2.0, 1.0, NU);
    let mut snake = SnakeMbs::new(8, LinkGeometry::table_ii(), added).unwrap();
    let mut s = snake.state().clone();
    s.p_cm = Vector2::new(1.0, 0.5);
    s.p_cm_dot = Vector2::new(0.1, 0.0);
    snake.set_state(s).unwrap();
    let mut c = CoupledSim::new(f, snake, Current::default()).unwrap();
    c.set_substeps(10).unwrap();
    let mut vmax: f64 = 0.0;
    let n = (0.2 / dt).round() as usize;
    for _ in 0..n {
        if c.step(&[0.0; 7], Some(dt)).is_err() {
            return f64::INFINITY;
        }
        let st = c.snake().state();
        let v = st.p_cm_dot.norm().max(st.theta_dot.amax() * 0.04);
        if !v.is_finite() {
            return f64::INFINITY;
        }
        vmax = vmax.max(v);
    }
    vmax
}

#[test]
fn coasting_is_bounded_with_the_added_mass_correction_at_two_ms_and_without_it_at_a_quarter() {
    // With the implicit penalization of the first solver the uncorrected coasting diverged even at
    // Δt = 0.25 ms; the explicit projection-limit penalization (docs/fluid.md, "Body
    // representation") makes it bounded (docs/coupling.md, section 6).
    let on = coast(256, 2e-3, table_ii_added());
    assert!(
        on < 0.1 * 1.01,
        "with correction, Δt = 2 ms: max |v| = {on}"
    );
    let off = coast(256, 2.5e-4, AddedMass::default());
    assert!(
        off < 0.1 * 1.01,
        "without correction, Δt = 0.25 ms: max |v| = {off}"
    );
}

// ---------------------------------------------------------------------------------------------
// Heavy studies (run by benches/validate_coupled.py).

#[test]
#[ignore]
fn study_tow_three_grids() {
    for broadside in [false, true] {
        for nx in [128, 256, 512] {
            tow_row(&tow(nx, broadside, 0.8, (0.4, 0.8)));
        }
    }
}

#[test]
#[ignore]
fn study_stream() {
    for nx in [256, 512] {
        let s = stream(nx, 0.1, 2.0);
        stream_rows(nx, 0.1, &s);
    }
}

#[test]
#[ignore]
fn study_swim_grids() {
    let grids: Vec<usize> = std::env::var("SWIM_GRIDS")
        .ok()
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|| vec![256, 512]);
    for nx in grids {
        // SWIM_T_END=T: run T s and average over [T/2, T] (default 4 s, window [2, 4]).
        let t_end = env_f64("SWIM_T_END").unwrap_or(4.0);
        // SWIM_DT_MAX=S: the largest step in s (default 1e-3, Table II), for the Δt study.
        let dt_max = env_f64("SWIM_DT_MAX").unwrap_or(1e-3);
        match swim(
            nx,
            GAIT_OMEGA,
            t_end,
            (t_end / 2.0, t_end),
            table_ii_added(),
            dt_max,
            0.1,
        ) {
            Ok(r) => swim_row(&r, GAIT_OMEGA),
            Err(e) => println!("ROW {{\"study\":\"swim\",\"nx\":{nx},\"error\":\"{e}\"}}"),
        }
    }
}

#[test]
#[ignore]
fn study_stable_dt() {
    for nx in [256, 512] {
        for (name, added) in [
            ("on", table_ii_added()),
            ("off", AddedMass::default()),
            (
                "physical_no_correction",
                AddedMass::new(2.0, 2.0 * 0.041_25f64.powi(2) / 3.0, false).unwrap(),
            ),
        ] {
            for dt in [1.25e-4, 2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3, 8e-3] {
                let v = coast(nx, dt, added);
                println!(
                    "ROW {{\"study\":\"dt_coast\",\"nx\":{nx},\"correction\":\"{name}\",\"dt\":{dt:e},\
                     \"vmax\":{}}}",
                    if v.is_finite() { format!("{v:.4}") } else { "null".into() }
                );
            }
            // Swimming: Δt = min(LCFL/‖∇u‖, Δt_max) with LCFL = 1 so that Δt_max binds.
            for dt in [5e-4, 1e-3, 2e-3, 4e-3] {
                let r = swim(nx, GAIT_OMEGA, 0.6, (0.4, 0.6), added, dt, 1.0);
                let (ok, u, mdt) = match &r {
                    Ok(s) => (true, s.u, s.mean_dt),
                    Err(_) => (false, f64::NAN, f64::NAN),
                };
                println!(
                    "ROW {{\"study\":\"dt_swim\",\"nx\":{nx},\"correction\":\"{name}\",\"dt_max\":{dt:e},\
                     \"bounded\":{ok},\"u\":{},\"mean_dt\":{}}}",
                    if ok { format!("{u:.5}") } else { "null".into() },
                    if ok { format!("{mdt:.4e}") } else { "null".into() }
                );
            }
        }
    }
}
