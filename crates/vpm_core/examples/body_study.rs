//! Body-representation study (docs/fluid.md, "Body representation"): regenerates its tables.
//!
//! `cargo run --release -p vpm_core --example body_study -- TABLE [ARGS]`, TABLE one of
//!
//! * `cyl RE D_OVER_H T_END SX SY [LX LY XC]` — one cylinder run (nondimensional: D = 1, U = 1,
//!   ν = 1/RE, domain LX × LY diameters, centre XC diameters behind the inflow on the centreline,
//!   shifted by (SX, SY) cells); prints mean Cd, St, Cl amplitude over whole shedding periods in
//!   t ≥ T_END/2 (Re ≥ 47; symmetry broken by spinning at 0.5 U/D for t < 2).
//! * `pcyl RE D_OVER_H T_END SX SY LX LY XC RATIO [UP DOWN HALF]` — `cyl` with a refinement patch
//!   (`PatchedSolver`, docs/refinement.md) of ratio RATIO around the cylinder: from UP diameters
//!   upstream to DOWN downstream of its centre and HALF diameters either side (2.5, 7.5, 2.5 by
//!   default), in whole coarse cells; ε, the offset and Δt as `cyl` on the fine level.
//! * `pshifts RE D_OVER_H T_END LX LY XC RATIO` — `pcyl` at the shifts of `shifts`.
//! * `shifts RE D_OVER_H T_END [LX LY XC]` — `cyl` at the shifts 0, h/4, h/2, 3h/4 in x and
//!   h/4, h/2 in y: the table row with the spread (max − min)/mean of the mean Cd.
//! * `link TWO_B_OVER_H ANGLE_DEG [T_END]` — Table II link (a = 31.25 mm, b = 0.2a) in a
//!   0.16 m/s stream, ν = 1e-4 m²/s (Re = U·2a/ν = 100), impulsive start; SI units and the
//!   solver defaults (Δt_max = 1 ms, λf = 1e4); prints the mean drag per unit depth over
//!   t ∈ [T_END/3, T_END] (T_END = 1.5 s by default) and Cd on the chord 2a.
//! * `links [T_END]` — `link` at 0°, 45°, 90° for 2b/h = 2, 3.2 (the paper's grid), 4, 6 and the
//!   references 12, 16 (the grid-converged value is the Richardson extrapolation of 12 and 16).
//! * `plinks RATIO [T_END]` — `link` at the paper's 3.2 cells with a refinement patch of RATIO
//!   around the link and its near wake, at 0°, 45°, 90°, against the `links` references.
//! * `pcross ANGLE_DEG RATIO` — `cross` (NX = 256) with a refinement patch over the link's path;
//!   amplitudes at the coarse and the fine crossing frequencies.
//! * `cross ANGLE_DEG [NX]` — the link *moving* at 0.16 m/s along x through fluid at rest on the
//!   paper's grid spacing h = 2/512 m (`set_pose` every step); prints the amplitude of the force
//!   at the cell-crossing frequency U/h relative to the mean, after a quadratic detrend.
//!
//! Environment overrides (all tables): `EPS` (eps_factor), `OFF` (surface_offset), `IMPLICIT=1`
//! (the former implicit update, with `OFF=0` the former representation), `LAMBDA` (λf),
//! `DTMAX` (Δt_max; the `cyl` default 0.02 as in the validation), `PRECISION=f32` (the
//! single-precision Poisson transforms), `PATCH_POISSON=dirichlet` (the patch's Dirichlet solve,
//! docs/refinement.md "Patch Poisson methods"), `LOAD=total` (`pcross`: the total load).
use std::f64::consts::PI;
use vpm_core::penalize::Penalization;
use vpm_core::{Flow, FluidSolver, Grid, Params, PatchedSolver, Pose, Shape};

fn env(name: &str) -> Option<f64> {
    std::env::var(name).ok().map(|s| s.parse().expect(name))
}

/// Applies the environment overrides; returns whether the implicit update was asked for.
fn overrides(p: &mut Params) -> bool {
    if let Some(e) = env("EPS") {
        p.eps_factor = e;
    }
    if let Some(o) = env("OFF") {
        p.surface_offset = o;
    }
    if let Some(l) = env("LAMBDA") {
        p.lambda_f = l;
    }
    if let Some(d) = env("DTMAX") {
        p.dt_max = d;
    }
    if let Some(pr) = std::env::var("PRECISION")
        .ok()
        .and_then(|v| vpm_core::Precision::from_name(&v))
    {
        p.precision = pr;
    }
    env("IMPLICIT").is_some_and(|v| v != 0.0)
}

fn label(p: &Params, implicit: bool) -> String {
    format!(
        "{} eps={:.3}h off={:.3} lambda={:.3e} dt_max={:.3e} poisson={}",
        if implicit { "implicit" } else { "explicit" },
        p.eps_factor,
        p.surface_offset,
        p.lambda_f,
        p.dt_max,
        p.precision.name()
    )
}

/// A study's refinement patch: the box `[x0, x1] × [y0, y1]` (m, extended to whole coarse
/// cells) refined `ratio` times (docs/refinement.md).
#[derive(Debug, Clone, Copy)]
struct PatchBox {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    ratio: usize,
}

/// The study's solver on `g` with `p` (after the environment's overrides): one level, or two
/// with `patch`; and its label.
fn solver_on(g: Grid, mut p: Params, patch: Option<PatchBox>) -> (Box<dyn Flow>, String) {
    let implicit = overrides(&mut p);
    let lab = label(&p, implicit);
    let Some(b) = patch else {
        let mut s = FluidSolver::new(g, p).unwrap();
        if implicit {
            s.set_penalization(Penalization::Implicit);
        }
        return (Box::new(s), lab);
    };
    assert!(!implicit, "IMPLICIT is not supported with a patch");
    let h = g.h;
    let (i0, j0) = (
        ((b.x0 - g.x0) / h).floor() as usize,
        ((b.y0 - g.y0) / h).floor() as usize,
    );
    let (mx, my) = (
        ((b.x1 - g.x0) / h).ceil() as usize - i0,
        ((b.y1 - g.y0) / h).ceil() as usize - j0,
    );
    let mut s = PatchedSolver::new(g, (i0, j0), (mx, my), b.ratio, p).unwrap();
    if std::env::var("PATCH_POISSON").is_ok_and(|v| v == "dirichlet") {
        s.set_patch_poisson(vpm_core::patch_dirichlet::PatchPoisson::Dirichlet)
            .unwrap();
    }
    let lab = format!(
        "{lab} patch {mx}x{my} coarse cells x{} ({}x{} fine)",
        b.ratio,
        mx * b.ratio,
        my * b.ratio
    );
    (Box::new(s), lab)
}

/// A body at rest or in rigid motion, as the studies add it.
fn pose(x: f64, y: f64, angle: f64, vx: f64) -> Pose {
    Pose {
        x,
        y,
        angle,
        vx,
        ..Default::default()
    }
}

/// Mean Cd, St and Cl amplitude of one cylinder run; `patch = (ratio, up, down, half)` puts a
/// refinement patch over `[xc − up, xc + down] × [yc ± half]` diameters.
fn cylinder(
    re: f64,
    dh: f64,
    t_end: f64,
    (sx, sy): (f64, f64),
    (lx, ly, xc): (f64, f64, f64),
    patch: Option<(usize, f64, f64, f64)>,
) -> (f64, f64, f64, String) {
    let h = 1.0 / dh;
    let (nx, ny) = ((lx / h).round() as usize, (ly / h).round() as usize);
    let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h, (0.0, 0.0)).unwrap();
    let mut p = Params::new(1.0 / re);
    p.dt_max = 0.02;
    p.rho_f = 1.0;
    let (x, y) = (xc + sx * h, ny as f64 * h / 2.0 + sy * h);
    let patch = patch.map(|(ratio, up, down, half)| PatchBox {
        x0: x - up,
        x1: x + down,
        y0: y - half,
        y1: y + half,
        ratio,
    });
    let (mut s, lab) = solver_on(g, p, patch);
    s.set_free_stream(1.0, 0.0).unwrap();
    s.add_body(Shape::Circle { r: 0.5 }, pose(x, y, 0.0, 0.0))
        .unwrap();
    let (t, cd, cl) = vpm_core::fixtures::cylinder_history(&mut *s, (x, y), t_end, re > 47.0);
    let (cdm, st, amp) = shedding(&t, &cd, &cl, t_end / 2.0);
    (cdm, st, amp, lab)
}

/// [`cylinder`] at each of the sub-cell shifts, a row printed per run, then the table's row: the
/// mean Cd and its spread (and, on one level, the mean St); `t0` the study's start.
fn shifted_cylinders(
    re: f64,
    dh: f64,
    t_end: f64,
    dom: (f64, f64, f64),
    patch: Option<(usize, f64, f64, f64)>,
    t0: std::time::Instant,
) {
    let table = if patch.is_some() { "pcyl" } else { "cyl" };
    let (mut cds, mut sts) = (Vec::new(), Vec::new());
    for (sx, sy) in vpm_core::fixtures::SUB_CELL_SHIFTS {
        let (cd, st, amp, lab) = cylinder(re, dh, t_end, (sx, sy), dom, patch);
        println!("{table} Re={re} D/h={dh} shift=({sx},{sy})h: mean Cd {cd:.4} St {st:.4} Cl amp {amp:.4} [{lab}]");
        cds.push(cd);
        sts.push(st);
    }
    let (m, spread) = vpm_core::fixtures::mean_and_spread(&cds);
    let secs = t0.elapsed().as_secs_f64();
    match patch {
        Some((ratio, ..)) => println!(
            "pshifts Re={re} D/h={dh} x{ratio}: mean Cd {m:.4} (spread {:.2} %), {secs:.0} s",
            100.0 * spread
        ),
        None => println!(
            "shifts Re={re} D/h={dh}: mean Cd {m:.4} (spread {:.2} %), mean St {:.4}, {secs:.0} s",
            100.0 * spread,
            sts.iter().sum::<f64>() / sts.len() as f64
        ),
    }
}

/// Mean Cd over whole periods of Cl (upward zero crossings) in `t ≥ t0`, St = 1/period,
/// Cl amplitude = (max − min)/2 there. Without two crossings: the mean over `t ≥ t0`, St = 0.
fn shedding(t: &[f64], cd: &[f64], cl: &[f64], t0: f64) -> (f64, f64, f64) {
    let mut ups = Vec::new();
    for k in 1..t.len() {
        if t[k] >= t0 && cl[k - 1] < 0.0 && cl[k] >= 0.0 {
            let f = -cl[k - 1] / (cl[k] - cl[k - 1]);
            ups.push((k, t[k - 1] + f * (t[k] - t[k - 1])));
        }
    }
    let mean = |a: usize, b: usize| vpm_core::fixtures::trapezoid_mean(t, cd, a, b);
    if ups.len() < 3 {
        let a = t.iter().position(|&x| x >= t0).unwrap_or(0);
        return (mean(a, t.len() - 1), 0.0, 0.0);
    }
    let (a, ta) = ups[0];
    let (b, tb) = ups[ups.len() - 1];
    let st = (ups.len() - 1) as f64 / (tb - ta);
    let (lo, hi) = cl[a..=b]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    (mean(a, b), st, 0.5 * (hi - lo))
}

/// Table II link geometry and flow (SI).
const A: f64 = 0.03125;
const B: f64 = 0.2 * A;
const U: f64 = 0.16;
const NU: f64 = 1e-4;
const H_PAPER: f64 = 2.0 / 512.0;

/// Mean drag per unit depth of the fixed link in a stream along +x over t ∈ [t_end/3, t_end];
/// `ratio`: a refinement patch around the link and its near wake (0.09 m upstream, 0.3 m
/// downstream, ±0.09 m).
fn link(two_b_over_h: f64, angle_deg: f64, t_end: f64, ratio: Option<usize>) -> (f64, String) {
    let h = 2.0 * B / two_b_over_h;
    // 10 chords × 5 chords, link 3 chords behind the inflow: ≥ 3.5 chords of wake at t_end.
    let (lx, ly) = (0.625, 0.3125);
    let (nx, ny) = ((lx / h).round() as usize, (ly / h).round() as usize);
    let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h, (0.0, 0.0)).unwrap();
    let (x, y) = (0.1875 + 0.37 * h, ny as f64 * h / 2.0 + 0.21 * h);
    let patch = ratio.map(|ratio| PatchBox {
        x0: x - 0.09,
        x1: x + 0.3,
        y0: y - 0.09,
        y1: y + 0.09,
        ratio,
    });
    let (mut s, lab) = solver_on(g, Params::new(NU), patch);
    s.set_free_stream(U, 0.0).unwrap();
    let th = angle_deg.to_radians();
    s.add_body(Shape::Ellipse { a: A, b: B }, pose(x, y, th, 0.0))
        .unwrap();
    let (mut sum, mut w) = (0.0, 0.0);
    while let Some(dt) = s.step_towards(t_end).unwrap() {
        if s.t() > t_end / 3.0 {
            sum += s.body_forces(0).unwrap().penalization[0] * dt;
            w += dt;
        }
    }
    (sum / w, lab)
}

/// The link *moving* at U along x through fluid at rest on h = H_PAPER: the mean drag and the
/// relative amplitudes of the force at the cell-crossing frequency U/h and at `ratio`·U/h (the
/// fine level's, with a refinement patch over the path and wake, x ∈ [0.1, 0.55] m, ±0.09 m).
fn cross(angle_deg: f64, nx: usize, ratio: Option<usize>) -> (f64, f64, f64, String) {
    let h = H_PAPER;
    let ny = nx / 2;
    let g = Grid::new(nx, ny, nx as f64 * h, ny as f64 * h, (0.0, 0.0)).unwrap();
    let lx = nx as f64 * h;
    let (x0, y) = (0.2 * lx, ny as f64 * h / 2.0 + 0.3 * h);
    let patch = ratio.map(|ratio| PatchBox {
        x0: 0.1,
        x1: 0.55,
        y0: y - 0.09,
        y1: y + 0.09,
        ratio,
    });
    let (mut s, lab) = solver_on(g, Params::new(NU), patch);
    let th = angle_deg.to_radians();
    s.add_body(Shape::Ellipse { a: A, b: B }, pose(x0, y, th, U))
        .unwrap();
    // Record 0.5 s after a 0.5 s start-up, over a whole number of crossings.
    let period = h / U;
    let t_rec = 0.5;
    let t_end = t_rec + (0.5 / period).round() * period;
    // `LOAD=total`: the load the MBS receives, projection (52a) + penalization (55), eq. (53a).
    let total = std::env::var("LOAD").is_ok_and(|v| v == "total");
    let (t, f) = vpm_core::fixtures::towed_drag(&mut *s, (x0, y, th), U, (t_rec, t_end), total);
    let (mean, a1, _) = crossing_amplitude(&t, &f, period);
    let (_, af, _) = crossing_amplitude(&t, &f, period / ratio.unwrap_or(2) as f64);
    (mean, a1 / mean, af / mean, lab)
}

/// Mean of `f`, and the amplitudes at the frequencies 1/period and 2/period of `f` minus its
/// least-squares quadratic in `t`.
#[allow(clippy::needless_range_loop)]
fn crossing_amplitude(t: &[f64], f: &[f64], period: f64) -> (f64, f64, f64) {
    let n = t.len() as f64;
    let tm = t.iter().sum::<f64>() / n;
    // Quadratic fit by normal equations in τ = t − tm.
    let mut m = [[0.0; 3]; 3];
    let mut r = [0.0; 3];
    for (&ti, &fi) in t.iter().zip(f) {
        let b = [1.0, ti - tm, (ti - tm).powi(2)];
        for i in 0..3 {
            r[i] += b[i] * fi;
            for j in 0..3 {
                m[i][j] += b[i] * b[j];
            }
        }
    }
    let c = solve3(m, r);
    let res: Vec<f64> = t
        .iter()
        .zip(f)
        .map(|(&ti, &fi)| fi - c[0] - c[1] * (ti - tm) - c[2] * (ti - tm).powi(2))
        .collect();
    let amp = |k: f64| {
        let w = 2.0 * PI * k / period;
        let (mut sc, mut ss) = (0.0, 0.0);
        for (&ti, &ri) in t.iter().zip(&res) {
            sc += ri * (w * ti).cos();
            ss += ri * (w * ti).sin();
        }
        2.0 * sc.hypot(ss) / n
    };
    (f.iter().sum::<f64>() / n, amp(1.0), amp(2.0))
}

#[allow(clippy::needless_range_loop)]
fn solve3(mut m: [[f64; 3]; 3], mut r: [f64; 3]) -> [f64; 3] {
    for k in 0..3 {
        for i in k + 1..3 {
            let q = m[i][k] / m[k][k];
            for j in k..3 {
                m[i][j] -= q * m[k][j];
            }
            r[i] -= q * r[k];
        }
    }
    let mut x = [0.0; 3];
    for k in (0..3).rev() {
        let s: f64 = (k + 1..3).map(|j| m[k][j] * x[j]).sum();
        x[k] = (r[k] - s) / m[k][k];
    }
    x
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |k: usize, d: f64| a.get(k).map_or(d, |s| s.parse().unwrap());
    let t0 = std::time::Instant::now();
    match a.get(1).map(String::as_str) {
        Some("cyl") => {
            let (cd, st, amp, lab) = cylinder(
                arg(2, 100.0),
                arg(3, 16.0),
                arg(4, 60.0),
                (arg(5, 0.0), arg(6, 0.0)),
                (arg(7, 20.0), arg(8, 5.0), arg(9, 2.5)),
                None,
            );
            println!(
                "cyl Re={} D/h={} shift=({},{})h: mean Cd {cd:.4} St {st:.4} Cl amp {amp:.4} [{lab}] {:.0} s",
                arg(2, 100.0),
                arg(3, 16.0),
                arg(5, 0.0),
                arg(6, 0.0),
                t0.elapsed().as_secs_f64()
            );
        }
        Some("pcyl") => {
            let (re, dh, te) = (arg(2, 100.0), arg(3, 16.0), arg(4, 60.0));
            let (sx, sy) = (arg(5, 0.0), arg(6, 0.0));
            let dom = (arg(7, 20.0), arg(8, 5.0), arg(9, 2.5));
            let patch = (
                arg(10, 2.0) as usize,
                arg(11, 2.5),
                arg(12, 7.5),
                arg(13, 2.5),
            );
            let (cd, st, amp, lab) = cylinder(re, dh, te, (sx, sy), dom, Some(patch));
            println!(
                "pcyl Re={re} D/h={dh} shift=({sx},{sy})h: mean Cd {cd:.4} St {st:.4} Cl amp {amp:.4} [{lab}] {:.0} s",
                t0.elapsed().as_secs_f64()
            );
        }
        Some("pshifts") => {
            let (re, dh, te) = (arg(2, 100.0), arg(3, 16.0), arg(4, 60.0));
            let dom = (arg(5, 20.0), arg(6, 5.0), arg(7, 2.5));
            let patch = (arg(8, 2.0) as usize, 2.5, 7.5, 2.5);
            shifted_cylinders(re, dh, te, dom, Some(patch), t0);
        }
        Some("shifts") => {
            let (re, dh, te) = (arg(2, 100.0), arg(3, 16.0), arg(4, 60.0));
            shifted_cylinders(
                re,
                dh,
                te,
                (arg(5, 20.0), arg(6, 5.0), arg(7, 2.5)),
                None,
                t0,
            );
        }
        Some("link") => {
            let (tb, ang, te) = (arg(2, 3.2), arg(3, 90.0), arg(4, 1.5));
            let (fx, lab) = link(tb, ang, te, None);
            let cd = fx / (0.5 * 1000.0 * U * U * 2.0 * A);
            println!("link 2b/h={tb} angle={ang}: drag {fx:.5} N/m Cd(2a) {cd:.4} [{lab}]");
        }
        Some("pcross") => {
            let (ang, ratio) = (arg(2, 90.0), arg(3, 2.0) as usize);
            let (mean, r1, rf, lab) = cross(ang, 256, Some(ratio));
            println!(
                "pcross angle={ang} x{ratio}: mean drag {mean:.5} N/m, amplitude at U/h {:.2} %, at U/h_f {:.2} % [{lab}] {:.0} s",
                100.0 * r1,
                100.0 * rf,
                t0.elapsed().as_secs_f64()
            );
        }
        Some("plinks") => {
            // The paper's 3.2 cells with a patch of RATIO, against the grid-converged references
            // of `links` (docs/fluid.md).
            let (ratio, te) = (arg(2, 2.0) as usize, arg(3, 1.5));
            for (ang, fref) in [(0.0, 0.39141), (45.0, 1.13649), (90.0, 1.56088)] {
                let (fx, lab) = link(3.2, ang, te, Some(ratio));
                println!(
                    "plink 2b/h=3.2 x{ratio} angle={ang}: drag {fx:.5} N/m, {:+.1} % of {fref} [{lab}] {:.0} s",
                    100.0 * (fx / fref - 1.0),
                    t0.elapsed().as_secs_f64()
                );
            }
        }
        Some("links") => {
            let te = arg(2, 1.5);
            for ang in [0.0, 45.0, 90.0] {
                let mut row = Vec::new();
                let mut lab = String::new();
                for tb in [2.0, 3.2, 4.0, 6.0, 12.0, 16.0] {
                    let (fx, l) = link(tb, ang, te, None);
                    row.push(fx);
                    lab = l;
                }
                // Richardson (first order) from 12 and 16 cells: f∞ = (16 f16 − 12 f12)/4.
                let fref = (16.0 * row[5] - 12.0 * row[4]) / 4.0;
                let errs: Vec<String> = row[..4]
                    .iter()
                    .map(|f| format!("{:+.1} %", 100.0 * (f / fref - 1.0)))
                    .collect();
                println!(
                    "links angle={ang}: drag 2,3.2,4,6,12,16 cells {:.5?} N/m; ref {fref:.5}; errors {errs:?} [{lab}] {:.0} s",
                    row,
                    t0.elapsed().as_secs_f64()
                );
            }
        }
        Some("cross") => {
            let (ang, nx) = (arg(2, 90.0), arg(3, 256.0) as usize);
            let (mean, r1, r2, lab) = cross(ang, nx, None);
            println!(
                "cross angle={ang}: mean drag {mean:.5} N/m, amplitude at U/h {:.2} %, at 2U/h {:.2} % [{lab}] {:.0} s",
                100.0 * r1,
                100.0 * r2,
                t0.elapsed().as_secs_f64()
            );
        }
        _ => eprintln!("usage: body_study cyl|shifts|link|links|cross ARGS (see the header)"),
    }
}
