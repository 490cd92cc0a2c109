"""Scenario ``cylinder-re100``: flow past a fixed circular cylinder (fluid-solver validation).

A cylinder of diameter ``d`` sits ``x_cyl`` behind the inflow edge of a free-space domain of
``length × width`` (in diameters) in a uniform stream ``u``; ν = u d / Re. The body is a mollified
χ with Brinkman penalization (eq. 55); drag and lift come from the penalization force (55c).
Shedding is triggered by spinning the cylinder at Ω = 0.5 u/d for the first ``kick`` seconds
(an exactly symmetric start would shed only once round-off grows).

Metrics over the converged window ``t ≥ window_start`` (whole shedding periods only):
``strouhal`` = d/(T u) with T the mean period between upward zero crossings of Cl − mean(Cl);
``cd_mean`` the mean of Cd over those periods; ``cl_amplitude`` = (max Cl − min Cl)/2.
References (docs/fluid.md, Validation): St 0.164–0.165, Cd 1.33–1.35, Cl ±0.33–0.34 (Liu et al.
1998; Park et al. 1998).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from usr_rs.fluid import FluidSolver
from usr_rs.params.base import Params, param
from usr_rs.params.compose import Changed, Composite, part
from usr_rs.params.parts import PATCH_MARGIN, PATCH_RATIO, FluidNumerics, Refinement
from usr_rs.patched import PatchedSolver
from usr_rs.results import Result
from usr_rs.scenarios import register


@dataclass(frozen=True)
class CylinderStream(Params):
    """A circular cylinder in a uniform stream and the grid's resolution: what every
    cylinder-in-a-stream scenario (``cylinder-re100``, ``viv-*``) is made of."""

    re: float = param(100.0, "", "Reynolds number u d / ν", gt=0.0, le=2000.0)
    d: float = param(0.1, "m", "cylinder diameter", gt=0.0)
    u: float = param(0.1, "m/s", "free-stream speed (along +x)", gt=0.0)
    d_over_h: int = param(32, "", "resolution: cells per diameter", ge=8, le=512, integer=True)

    @property
    def nu(self) -> float:
        """Kinematic viscosity ν = u d / Re (m²/s)."""
        return self.u * self.d / self.re

    @property
    def h(self) -> float:
        """Cell size h = d / d_over_h (m)."""
        return self.d / self.d_over_h

    def cells(self, length: float, width: float) -> tuple[int, int]:
        """Grid cells (nx, ny) of a domain of ``length × width`` diameters, ny made even (the
        cylinder on the centre line between two rows of cells)."""
        nx, ny = round(length * self.d_over_h), round(width * self.d_over_h)
        return nx, ny + ny % 2


@dataclass(frozen=True)
class CylinderDomain(Params):
    """The domain (in diameters) around the cylinder, the run and its window."""

    length: float = param(20.0, "diameters", "domain length (x)", gt=2.0)
    width: float = param(5.0, "diameters", "domain width (y)", gt=2.0)
    x_cyl: float = param(2.5, "diameters", "cylinder centre behind the inflow edge", gt=1.0)
    duration: float = param(60.0, "s", "simulated time", gt=0.0)
    window_start: float = param(30.0, "s", "start of the converged averaging window", ge=0.0)
    snapshot: bool = param(True, "", "draw the vorticity snapshot figure")

    def check(self, wake: float, *, windowed: bool = True) -> None:
        """``ValueError`` unless the cylinder keeps ``wake`` diameters of domain behind it and, when
        ``windowed``, the averaging window starts before the end of the run."""
        if self.x_cyl + wake > self.length:
            raise ValueError(f"x_cyl must be < length - {wake:g} = {self.length - wake}, got {self.x_cyl}")
        if windowed and self.window_start >= self.duration:
            raise ValueError(f"window_start must be < duration = {self.duration}, got {self.window_start}")


@dataclass(frozen=True)
class SpinUp(Params):
    """How the fixed cylinder's shedding is started."""

    kick: float = param(2.0, "s", "spin-up time that breaks the symmetry (0: none)", ge=0.0)
    impulsive: bool = param(False, "", "record from t = 0 without kick (impulsive start)")


@dataclass(frozen=True)
class CylinderPatch(Params):
    """The refinement patch around the cylinder, in diameters from its centre."""

    patch_up: float = param(1.5, "diameters", "refinement patch: extent upstream of the centre", gt=0.5)
    patch_down: float = param(7.5, "diameters", "refinement patch: extent downstream of the centre", gt=0.5)
    patch_half: float = param(1.5, "diameters", "refinement patch: half-width across the stream", gt=0.5)


def check_cylinder_patch(
    refinement: Refinement, box: CylinderPatch, stream: CylinderStream, flow: CylinderDomain
) -> None:
    """With a patch (``patch_ratio`` ≥ 2): the patch ``PATCH_MARGIN`` coarse cells inside the domain."""
    if not refinement.patch_ratio:
        return
    margin = PATCH_MARGIN / stream.d_over_h  # in diameters
    if flow.x_cyl - box.patch_up < margin or flow.x_cyl + box.patch_down > flow.length - margin:
        raise ValueError(
            f"invalid patch_up = {box.patch_up}, patch_down = {box.patch_down}: allowed "
            f"x_cyl - patch_up >= {margin:.4g} and "
            f"x_cyl + patch_down <= length - {margin:.4g} diameters"
        )
    if box.patch_half > flow.width / 2 - margin:
        raise ValueError(
            f"invalid patch_half = {box.patch_half}: allowed <= width/2 - {margin:.4g} = "
            f"{flow.width / 2 - margin:.4g} diameters"
        )


@dataclass(frozen=True)
class CylinderParams(Composite):
    """Fixed cylinder in a uniform stream (defaults: Re = 100, D/h = 32, 20 D × 5 D domain).

    Parts: the solver ``numerics`` (:class:`~usr_rs.params.parts.FluidNumerics`, vpm_core's
    defaults but the step and ρ), the cylinder's ``stream`` (:class:`CylinderStream`), the
    ``flow`` domain and run (:class:`CylinderDomain`), the ``start`` (:class:`SpinUp`), the
    ``refinement`` (off by default) and its ``patch`` (:class:`CylinderPatch`)."""

    # Δt·U/D = 0.0028 with the defaults d = u = 0.1: the production hi-fi step (1 ms) on the paper's
    # grid, where the body representation (ε = 2√2 h, surface offset 0.35ε: the production one, no
    # override) is calibrated (docs/fluid.md, "Body representation"; Cd depends on Δt at fixed h)
    numerics: FluidNumerics = part(
        FluidNumerics,
        dt_max=Changed(0.0028, doc="largest time step (0.0028 D/U)"),
        rho_f=Changed(1000.0, unit="kg/m³", doc="fluid density"),
    )
    stream: CylinderStream = part(CylinderStream)
    flow: CylinderDomain = part(CylinderDomain)
    start: SpinUp = part(SpinUp)
    refinement: Refinement = part(
        Refinement,
        patch_ratio=Changed(
            0,
            doc="local refinement around the cylinder (docs/refinement.md): 0 off, or the ratio "
            f"{PATCH_RATIO[0]}…{PATCH_RATIO[1]}",
        ),
    )
    patch: CylinderPatch = part(CylinderPatch)

    def validate(self) -> None:
        s, f = self.stream, self.flow
        f.check(1.0, windowed=not self.start.impulsive)
        self.numerics.check_body_flow(f.length * s.d_over_h, f.width * s.d_over_h, f.duration, s.d, s.u)
        self.numerics.check_taper(*self.grid)
        check_cylinder_patch(self.refinement, self.patch, s, f)

    @property
    def grid(self) -> tuple[int, int]:
        """Grid cells (nx, ny) of the domain, ny even."""
        return self.stream.cells(self.flow.length, self.flow.width)


def shedding_metrics(t: np.ndarray, cd: np.ndarray, cl: np.ndarray, t0: float, d: float, u: float):
    """St, mean Cd and Cl amplitude over whole shedding periods in ``t ≥ t0`` (NaN if < 2)."""
    m = t >= t0
    tt, cdd, cll = t[m], cd[m], cl[m]
    c = cll - cll.mean() if cll.size else cll
    up = np.nonzero((c[:-1] < 0) & (c[1:] >= 0))[0]
    if up.size < 3:
        return {"strouhal": math.nan, "cd_mean": float(cdd.mean()) if cdd.size else math.nan,
                "cl_amplitude": math.nan, "periods": 0}  # fmt: skip
    # Linear interpolation of the crossing times.
    tc = tt[up] - c[up] * (tt[up + 1] - tt[up]) / (c[up + 1] - c[up])
    period = float(np.mean(np.diff(tc)))
    sel = (tt >= tc[0]) & (tt < tc[-1])
    return {
        "strouhal": d / (period * u),
        "cd_mean": float(cdd[sel].mean()),
        "cl_amplitude": float((cll[sel].max() - cll[sel].min()) / 2),
        "periods": int(up.size - 1),
    }


def shedding_warnings(m: dict, window_start: float, duration: float) -> list[str]:
    """Why a shedding metric of :func:`shedding_metrics` is NaN, one warning per cause."""
    out = []
    if not math.isfinite(m["strouhal"]):
        out.append(
            f"no periodic vortex shedding in the window t >= {window_start:g} s (fewer than 3 upward "
            "zero crossings of Cl - mean Cl): strouhal and cl_amplitude are undefined (null in "
            "summary.json); run longer (--duration), start the window later, or keep the kick on"
        )
    if not math.isfinite(m["cd_mean"]):
        out.append(
            f"no samples in the averaging window [{window_start:g}, {duration:g}] s: cd_mean is undefined"
        )
    return out


def simulate_cylinder(p: CylinderParams, *, progress: bool = False):
    """Run the flow; returns ``(t, cd, cl, solver, wall_seconds)``."""
    h = p.h
    nx, ny = p.grid
    xc, yc = p.x_cyl * p.d, ny * h / 2
    if p.patch_ratio:
        box = (
            xc - p.patch_up * p.d,
            xc + p.patch_down * p.d,
            yc - p.patch_half * p.d,
            yc + p.patch_half * p.d,
        )
        fs = PatchedSolver(
            nx,
            ny,
            nx * h,
            ny * h,
            p.nu,
            patch=box,
            ratio=p.patch_ratio,
            free_stream=(p.u, 0.0),
            **p.solver_numerics(),
        )
    else:
        fs = FluidSolver(nx, ny, nx * h, ny * h, p.nu, free_stream=(p.u, 0.0), **p.solver_numerics())
    k = fs.add_circle(xc, yc, p.d / 2)
    kick = 0.0 if p.impulsive else p.kick
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=p.duration, desc="cylinder", unit="s")
    ts, cds, cls = [], [], []
    wall = time.perf_counter()
    while fs.t < p.duration - 1e-12:
        om = 0.5 * p.u / p.d if fs.t < kick else 0.0
        fs.set_pose(k, xc, yc, 0.0, 0.0, 0.0, om)
        dt = fs.step_until(p.duration)
        cd, cl = fs.drag_lift(k, p.u, p.d)
        ts.append(fs.t)
        cds.append(cd)
        cls.append(cl)
        if bar is not None:
            bar.update(dt)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall
    return np.array(ts), np.array(cds), np.array(cls), fs, wall


def _figures(p: CylinderParams, t, cd, cl, fs: FluidSolver | PatchedSolver):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    figs = {}
    if p.snapshot:
        w = fs.vorticity
        lim = float(np.percentile(np.abs(w), 99.5)) or 1.0
        fig, ax = plt.subplots(figsize=(10, 10 * p.width / p.length + 1.0))
        ext = (0, fs.nx * fs.h, 0, fs.ny * fs.h)
        im = ax.imshow(w, origin="lower", extent=ext, cmap="RdBu_r", vmin=-lim, vmax=lim)
        ax.add_patch(Circle((p.x_cyl * p.d, fs.ny * fs.h / 2), p.d / 2, fc="0.6", ec="k", lw=0.8))
        ax.set(xlabel="x (m)", ylabel="y (m)", title=f"vorticity at t = {fs.t:.1f} s, Re = {p.re:g}")
        fig.colorbar(im, ax=ax, label="ω (1/s)", shrink=0.8)
        figs["vorticity"] = fig
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    a1.plot(t, cd, lw=0.8)
    a1.set(ylabel="Cd", ylim=(0, max(3.0, float(np.nanmax(cd[t > 0.1 * t[-1]])) * 1.2)))
    a2.plot(t, cl, lw=0.8)
    a2.set(ylabel="Cl", xlabel="t (s)")
    for a in (a1, a2):
        a.axvline(p.window_start, color="0.5", ls="--", lw=0.7)
        a.grid(alpha=0.3)
    fig.suptitle(f"fixed cylinder, Re = {p.re:g}, D/h = {p.d_over_h}")
    figs["forces"] = fig
    return figs


@register("cylinder-re100", CylinderParams, "Flow past a fixed cylinder at Re = 100 (solver validation)")
def cylinder_re100(params: CylinderParams, *, progress: bool = False, out_dir=None) -> Result:
    """Run the fixed-cylinder case; see the module docstring for the metrics."""
    t, cd, cl, fs, wall = simulate_cylinder(params, progress=progress)
    m = shedding_metrics(t, cd, cl, params.window_start, params.d, params.u)
    metrics = {
        **m,
        "d_over_h": params.d_over_h,
        "grid": [fs.nx, fs.ny],
        "h": fs.h,
        "steps": fs.steps,
        "wall_seconds": wall,
        "window": [params.window_start, params.duration],
        "reference": {"strouhal": [0.164, 0.165], "cd_mean": [1.33, 1.35], "cl_amplitude": [0.33, 0.339]},
    }
    return Result(
        scenario="cylinder-re100",
        params=params.to_dict(),
        arrays={"t": t, "cd": cd, "cl": cl, "vorticity": fs.vorticity},
        metrics=metrics,
        figures=_figures(params, t, cd, cl, fs),
        warnings=shedding_warnings(m, params.window_start, params.duration),
    )
