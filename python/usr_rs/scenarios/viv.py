"""Scenarios ``viv-cylinder`` and ``viv-response``: transverse vortex-induced vibration (VIV) of an
elastically mounted circular cylinder, the published two-way FSI benchmark of docs/validation.md.

A cylinder of diameter ``d`` on a transverse spring (free in y only; :mod:`usr_rs.spring`, crate
``fsi::spring_body``) sits ``x_cyl`` behind the inflow edge of a free-space domain of ``length ×
width`` diameters in a uniform stream ``u``; ν = u d / Re. In the units D, D/U its motion is

    Ÿ + (4πζ / U_red) Ẏ + (4π² / U_red²) Y = C_Y / (2 M_red)

with the reduced mass ``M_red = m / (ρ D²)``, the reduced velocity ``U_red = U / (f_n D)`` (f_n the
natural frequency in vacuum, √(k/m)/2π), the damping ratio ``ζ = c / (2√(k m))`` and
``C_Y = 2 F_y / (ρ U² D)`` (the benchmark's definitions; ``M_red = 2`` is m* = m/(ρπD²/4) = 8/π).
F_y is the projection + penalization load of Algorithm 1 (52)-(55), the one the snake's links get.
The cylinder starts ``y_offset`` diameters off its anchor (which breaks the symmetry).

Metrics over the window ``t ≥ window_start`` (the saturated response): ``amplitude_max`` = max |Y − Ȳ|
over whole periods (the references' "maximum amplitude"), ``amplitude_mean`` = mean |peak| of Y − Ȳ,
``frequency_ratio`` = f/f_n and ``strouhal_osc`` = f D/U from the upward zero crossings of Y − Ȳ,
``cd_mean``, ``cl_rms``.

References (Re = 150, M_red = 2, ζ = 0; maximum amplitude A/D at U_red = 3…8, read off the figures of
Ahn & Kallinderis 2006, J. Comput. Phys. 219, 671-696, and Borazjani, Ge & Sotiropoulos 2008, J.
Comput. Phys. 227, 7587-7620, as tabulated in the validation data of Minar & Niemeyer's GPU
immersed-boundary study; ±0.01-0.02 from the digitisation): :data:`REFERENCE_AMPLITUDE`.
"""

from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usr_rs import _core
from usr_rs.params.base import Params, param
from usr_rs.params.budget import check_period_resolved, check_work_budget, fluid_step_limits
from usr_rs.params.compose import Changed, Composite, part
from usr_rs.params.hifi import MAX_FLUID_STEPS
from usr_rs.params.parts import FluidNumerics
from usr_rs.results import Result, atomic_savez, atomic_write_bytes
from usr_rs.scenarios import register
from usr_rs.scenarios.cylinder import CylinderDomain, CylinderStream
from usr_rs.spring import SpringMount, SpringSim
from usr_rs.stationarity import drift_warning, halves

#: U_red of the reference points.
REFERENCE_U_RED = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
#: Maximum amplitude A/D at REFERENCE_U_RED (Re = 150, M_red = 2, ζ = 0), per reference.
REFERENCE_AMPLITUDE = {
    "Ahn & Kallinderis 2006": (0.0714, 0.5616, 0.5234, 0.451, 0.371, 0.0696),
    "Borazjani et al. 2008": (0.0714, 0.5286, 0.4894, 0.435, 0.381, 0.0696),
}


@dataclass(frozen=True)
class TransverseMount(Params):
    """The cylinder's transverse spring in the benchmark's reduced units, and its start."""

    m_red: float = param(2.0, "", "reduced mass m / (ρ D²)", gt=0.0)
    u_red: float = param(5.0, "", "reduced velocity U / (f_n D), f_n in vacuum", gt=0.0)
    zeta: float = param(0.0, "", "damping ratio c / (2 √(k m))", ge=0.0)
    added_mass_correction: bool = param(False, "", "partitioned-coupling correction ρπD²/4 in y")
    y_offset: float = param(0.05, "diameters", "initial displacement from the anchor", ge=-1.0, le=1.0)


@dataclass(frozen=True)
class VivParams(Composite):
    """Elastically mounted cylinder, transverse only (defaults: the benchmark, Re = 150, M_red = 2,
    ζ = 0, U_red = 5; D/h = 32 on 16 D × 8 D).

    Parts: the solver ``numerics`` (:class:`~usr_rs.params.parts.FluidNumerics`), the cylinder's
    ``stream`` (:class:`~usr_rs.scenarios.cylinder.CylinderStream`), its ``spring``
    (:class:`TransverseMount`) and the ``run`` (:class:`~usr_rs.scenarios.cylinder.CylinderDomain`)."""

    # Δt·U/D = 0.0028 with d = u = 0.1: the production hi-fi step, where the body representation is
    # calibrated (docs/fluid.md, "Body representation"); the same as cylinder-re100
    numerics: FluidNumerics = part(
        FluidNumerics,
        dt_max=Changed(0.0028, doc="largest time step (0.0028 D/U)"),
        rho_f=Changed(1000.0, unit="kg/m³", doc="fluid density"),
    )
    stream: CylinderStream = part(CylinderStream, re=150.0)
    spring: TransverseMount = part(TransverseMount)
    run: CylinderDomain = part(
        CylinderDomain,
        length=Changed(16.0, gt=4.0),
        width=Changed(8.0, gt=3.0),
        x_cyl=Changed(3.0, doc="cylinder anchor behind the inflow edge"),
        duration=Changed(150.0, doc="simulated time (150 D/U with the defaults)"),
        window_start=Changed(90.0, doc="start of the saturated-response window"),
    )

    def validate(self) -> None:
        n, s, r = self.numerics, self.stream, self.run
        r.check(2.0)
        nx, ny = self.grid
        n.check_body_flow(nx, ny, r.duration, s.d, s.u)
        n.check_taper(nx, ny)
        limits = fluid_step_limits(lcfl=n.lcfl, velocity=s.u, thickness=s.d, h=s.h, nu=s.nu,
                                   dt_max=n.dt_max, viscosity_name="re", thickness_name="d")  # fmt: skip
        check_work_budget(r.duration, limits, MAX_FLUID_STEPS)
        check_period_resolved(self.u_red * s.d / s.u, limits, "u_red", "u_red·d/u")

    @property
    def grid(self) -> tuple[int, int]:
        """Grid cells (nx, ny) = (length, width)·d_over_h, ny even."""
        return self.stream.cells(self.run.length, self.run.width)

    def mount(self) -> SpringMount:
        """The transverse mount: m = M_red ρ D², k = m (2π U / (U_red D))², c = 2ζ√(k m)."""
        m = self.m_red * self.rho_f * self.d**2
        k = m * (2.0 * math.pi * self.u / (self.u_red * self.d)) ** 2
        ma = self.rho_f * math.pi * self.d**2 / 4.0 if self.added_mass_correction else 0.0
        return SpringMount.transverse(m, k, 2.0 * self.zeta * math.sqrt(k * m), added_mass=ma)


def simulate_viv(p: VivParams, *, progress: bool = False):
    """Run the benchmark; returns ``(arrays, sim, wall_seconds)``, the arrays per step: t, y
    (displacement from the anchor, m), vy, fx, fy (N/m)."""
    nx, ny = p.grid
    h = p.h
    fluid = _core.FluidSolver(nx, ny, nx * h, ny * h, p.nu, **p.solver_numerics())
    sim = SpringSim(fluid, vx=p.u)
    x0, y0 = p.x_cyl * p.d, ny * h / 2
    k = sim.add_body(p.mount(), x0, y0, r=p.d / 2, offset=(0.0, p.y_offset * p.d, 0.0))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=p.duration, desc=f"viv U_red={p.u_red:g}", unit="s")
    rows = []
    wall = time.perf_counter()
    while sim.t < p.duration - 1e-12:
        dt = sim.step_to(p.duration)
        b = sim.body(k)
        rows.append((sim.t, b["y"] - y0, b["vy"], *b["force"][:2]))
        if bar is not None:
            bar.update(dt)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall
    a = np.array(rows)
    arrays = {"t": a[:, 0], "y": a[:, 1], "vy": a[:, 2], "fx": a[:, 3], "fy": a[:, 4]}
    return arrays, sim, wall


def viv_metrics(arrays: dict[str, np.ndarray], p: VivParams) -> dict[str, float]:
    """The response over ``t ≥ window_start`` (see the module docstring); NaN when undefined."""
    t, y = arrays["t"], arrays["y"] / p.d
    q = 0.5 * p.rho_f * p.u**2 * p.d
    sel = t >= p.window_start
    tt, yy = t[sel], y[sel]
    cd, cl = arrays["fx"][sel] / q, arrays["fy"][sel] / q
    out = {"amplitude_max": math.nan, "amplitude_mean": math.nan, "frequency_ratio": math.nan,
           "strouhal_osc": math.nan, "cd_mean": float(cd.mean()) if cd.size else math.nan,
           "cl_rms": float(np.sqrt(np.mean((cl - cl.mean()) ** 2))) if cl.size else math.nan,
           "periods": 0}  # fmt: skip
    if yy.size < 3:
        return out
    c = yy - yy.mean()
    up = np.nonzero((c[:-1] < 0) & (c[1:] >= 0))[0]
    if up.size >= 3:  # the mean over whole periods only, then the crossings again
        c = yy - yy[up[0] : up[-1]].mean()
        up = np.nonzero((c[:-1] < 0) & (c[1:] >= 0))[0]
    out["amplitude_max"] = float(np.abs(c[up[0] : up[-1]] if up.size >= 3 else c).max())
    if up.size >= 3:
        tc = tt[up] - c[up] * (tt[up + 1] - tt[up]) / (c[up + 1] - c[up])
        f = 1.0 / float(np.mean(np.diff(tc)))
        fn = p.mount().natural_frequency(1)
        out.update(frequency_ratio=f / fn, strouhal_osc=f * p.d / p.u, periods=int(up.size - 1))
        peaks = [np.abs(c[i:j]).max() for i, j in zip(up[:-1], up[1:], strict=True)]
        out["amplitude_mean"] = float(np.mean(peaks))
    return out


#: Absolute tolerance [D] between the window's halves of the amplitude (the references' digitisation).
AMPLITUDE_ATOL = 0.01


def window_warning(arrays: dict[str, np.ndarray], p: VivParams) -> str | None:
    """A warning when the amplitude drifts inside the window: max |Y − Ȳ| (Ȳ the window's mean) over
    its first half against its second half (:func:`usr_rs.stationarity.drift_warning`)."""
    t, y = arrays["t"], arrays["y"] / p.d
    first, second = halves(t, p.window_start)
    if first.sum() < 2 or second.sum() < 2:
        return None
    ybar = float(y[first | second].mean())
    a1, a2 = (float(np.abs(y[m] - ybar).max()) for m in (first, second))
    return drift_warning("amplitude_max", a1, a2, (p.window_start, p.duration), atol=AMPLITUDE_ATOL, unit="D")


def _series_figure(p: VivParams, arrays, sim, figs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    t = arrays["t"]
    q = 0.5 * p.rho_f * p.u**2 * p.d
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(8, 5))
    a1.plot(t * p.u / p.d, arrays["y"] / p.d, lw=0.8)
    a1.set(ylabel="Y = y / D")
    a2.plot(t * p.u / p.d, arrays["fy"] / q, lw=0.8, label="C_Y")
    a2.plot(t * p.u / p.d, arrays["fx"] / q, lw=0.8, label="C_D")
    a2.set(xlabel="t U / D", ylabel="force coefficient")
    a2.legend(loc="upper right", fontsize=8)
    for a in (a1, a2):
        a.axvline(p.window_start * p.u / p.d, color="0.5", ls="--", lw=0.7)
        a.grid(alpha=0.3)
    fig.suptitle(
        f"VIV, Re = {p.re:g}, M_red = {p.m_red:g}, ζ = {p.zeta:g}, U_red = {p.u_red:g}, D/h = {p.d_over_h}"
    )
    figs["response"] = fig
    if p.snapshot:
        w = sim.vorticity()
        nx, ny, h, _, _ = sim.grid()
        lim = float(np.percentile(np.abs(w), 99.5)) or 1.0
        fig, ax = plt.subplots(figsize=(10, 10 * p.width / p.length + 1.0))
        im = ax.imshow(w, origin="lower", extent=(0, nx * h, 0, ny * h), cmap="RdBu_r", vmin=-lim, vmax=lim)
        b = sim.body(0)
        ax.add_patch(Circle((b["x"], b["y"]), p.d / 2, fc="0.6", ec="k", lw=0.8))
        ax.set(xlabel="x (m)", ylabel="y (m)", title=f"vorticity at t = {sim.t:.1f} s, U_red = {p.u_red:g}")
        fig.colorbar(im, ax=ax, label="ω (1/s)", shrink=0.8)
        figs["vorticity"] = fig


@register("viv-cylinder", VivParams, "Vortex-induced vibration of a spring-mounted cylinder (FSI benchmark)")
def viv_cylinder(params: VivParams, *, progress: bool = False, out_dir=None) -> Result:
    """One reduced velocity; see the module docstring for the metrics."""
    arrays, sim, wall = simulate_viv(params, progress=progress)
    m = viv_metrics(arrays, params)
    figs: dict = {}
    _series_figure(params, arrays, sim, figs)
    warnings = []
    if not math.isfinite(m["frequency_ratio"]):
        warnings.append(
            f"no periodic oscillation in the window t >= {params.window_start:g} s (fewer than 3 upward "
            "zero crossings of y - mean y): frequency_ratio and amplitude_mean are undefined; run longer"
        )
    drift = window_warning(arrays, params)
    if drift is not None:
        warnings.append(drift)
    return Result(
        scenario="viv-cylinder",
        params=params.to_dict(),
        arrays={**arrays, "vorticity": sim.vorticity()},
        metrics={
            **m,
            "grid": list(params.grid),
            "steps": sim.steps,
            "wall_seconds": wall,
            "natural_frequency_hz": params.mount().natural_frequency(1),
        },  # fmt: skip
        figures=figs,
        warnings=warnings,
    )


@dataclass(frozen=True)
class ResponseSweep(Params):
    """The reduced velocities of a response curve and the processes that run them."""

    u_reds: tuple[float, ...] = param(REFERENCE_U_RED, "", "reduced velocities to run", gt=0.0, min_len=1)
    workers: int = param(
        0, "", "processes (0: the CPUs available, at most one per point)", ge=0, integer=True
    )


@dataclass(frozen=True)
class VivResponseParams(VivParams):
    """The benchmark's response curve: ``viv-cylinder`` at every ``u_reds`` value, in parallel
    (the parts of :class:`VivParams` and the ``sweep``, :class:`ResponseSweep`)."""

    sweep: ResponseSweep = part(ResponseSweep)


def _one_thread() -> None:
    """Worker initializer: one fluid thread per worker when the points run in parallel (the
    solver's own two-thread split would only contend with the other worker)."""
    os.environ.setdefault("RAYON_NUM_THREADS", "1")


def _point(args: tuple[dict, str | None]) -> dict:
    """One reduced velocity in a worker: its metrics (and, with a directory, its series saved there)."""
    d, path = args
    p = VivParams.from_dict(d)
    arrays, sim, wall = simulate_viv(p)
    m = {**viv_metrics(arrays, p), "u_red": p.u_red, "wall_seconds": wall, "steps": sim.steps,
         "window_warning": window_warning(arrays, p)}  # fmt: skip
    if path is not None:
        atomic_savez(Path(path + ".npz"), arrays)  # the series first: a .json means both are complete
        atomic_write_bytes(Path(path + ".json"), json.dumps({"params": d, "metrics": m}, indent=1).encode())
    return m


def _series_grid(p: VivResponseParams, pdir: Path, figs: dict) -> None:
    """Y(t) of every reduced velocity from the saved series, the averaging window shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(p.u_reds)
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8, 1.3 * n + 0.8), squeeze=False)
    for ax, ur in zip(axes[:, 0], p.u_reds, strict=True):
        with np.load(pdir / f"u_red={ur:g}.npz") as z:
            ax.plot(z["t"] * p.u / p.d, z["y"] / p.d, lw=0.6)
        ax.axvspan(p.window_start * p.u / p.d, p.duration * p.u / p.d, color="0.9", zorder=0)
        ax.set_ylabel(f"Y, U_red={ur:g}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t U / D (shaded: the averaging window)")
    fig.suptitle(f"displacement histories, Re = {p.re:g}, M_red = {p.m_red:g}, D/h = {p.d_over_h}")
    fig.tight_layout()
    figs["viv_series"] = fig


def _checkpoint(out: Path, done: list[float]) -> None:
    """``checkpoint.npz``: the reduced velocities finished so far (their series and metrics are in
    ``points/``); what ``usr-rs run viv-response --resume DIR`` continues from."""
    atomic_savez(out / "checkpoint.npz", {"u_red_done": np.array(done, dtype=float)})


def _response_figure(p: VivResponseParams, rows: list[dict], figs: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ur = np.array([r["u_red"] for r in rows])
    fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 6.5))
    for (name, amp), mk in zip(REFERENCE_AMPLITUDE.items(), ("s", "^"), strict=True):
        a1.plot(REFERENCE_U_RED, amp, mk, mfc="none", color="0.3", label=name)
    a1.plot(
        ur, [r["amplitude_max"] for r in rows], "o-", color="C0", label=f"usr_rs, max (D/h = {p.d_over_h})"
    )
    a1.plot(
        ur,
        [r["amplitude_mean"] for r in rows],
        "o--",
        color="C0",
        mfc="none",
        lw=0.8,
        label="usr_rs, mean peak",
    )
    a1.set(ylabel="A / D")
    a1.legend(fontsize=8)
    a2.plot(ur, [r["frequency_ratio"] for r in rows], "o-", color="C0", label="f / f_n (usr_rs)")
    a2.axhline(1.0, color="0.5", lw=0.8, ls="--")
    a2.set(xlabel="U_red = U / (f_n D)", ylabel="f / f_n")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.suptitle(f"transverse VIV, Re = {p.re:g}, M_red = {p.m_red:g}, ζ = {p.zeta:g}")
    fig.tight_layout()
    figs["viv_response"] = fig


@register("viv-response", VivResponseParams, "VIV response curve A/D, f/f_n over U_red with published points",
          resumable=True)  # fmt: skip
def viv_response(
    params: VivResponseParams, *, progress: bool = False, out_dir=None, resume: bool = True
) -> Result:
    """Every reduced velocity of ``params.u_reds`` (each saved to ``out_dir/points/`` as it finishes,
    with ``checkpoint.npz`` listing them; ``--resume DIR`` reuses every point whose parameters match
    and runs the rest), the response figure with the published points."""
    base = {k: v for k, v in params.to_dict().items() if k not in ("u_reds", "workers")}
    pdir = Path(out_dir) / "points" if out_dir is not None else None
    if pdir is not None:
        pdir.mkdir(parents=True, exist_ok=True)
    rows: dict[float, dict] = {}
    todo = []
    for ur in params.u_reds:
        d = {**base, "u_red": float(ur), "snapshot": False}
        path = str(pdir / f"u_red={ur:g}") if pdir is not None else None
        if resume and path is not None and Path(path + ".json").exists():
            saved = json.loads(Path(path + ".json").read_text())
            if saved["params"] == d and Path(path + ".npz").exists():  # metrics from the saved series
                with np.load(path + ".npz") as z:
                    series, pp = dict(z), VivParams.from_dict(d)
                    m = {**viv_metrics(series, pp), "window_warning": window_warning(series, pp)}
                rows[float(ur)] = {**saved["metrics"], **m}
                continue
        todo.append((d, path))
    n = params.workers or min(
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1, len(todo) or 1
    )
    if todo:
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc="viv-response", unit="point")
        with ProcessPoolExecutor(max_workers=max(1, n), initializer=_one_thread if n > 1 else None) as ex:
            for m in ex.map(_point, todo):
                rows[m["u_red"]] = m
                if out_dir is not None:
                    _checkpoint(Path(out_dir), sorted(rows))
                if bar is not None:
                    bar.update(1)
        if bar is not None:
            bar.close()
    ordered = [rows[float(u)] for u in params.u_reds]
    figs: dict = {}
    _response_figure(params, ordered, figs)
    if pdir is not None:
        _series_grid(params, pdir, figs)
    amax = np.array([r["amplitude_max"] for r in ordered])
    i = int(np.nanargmax(amax)) if np.isfinite(amax).any() else 0
    ref_peak = {k: max(v) for k, v in REFERENCE_AMPLITUDE.items()}
    ref_mean = float(np.mean(list(ref_peak.values())))
    metrics = {
        "points": ordered,
        "peak_amplitude": float(amax[i]),
        "peak_u_red": float(params.u_reds[i]),
        "reference_peak": ref_peak,
        "peak_error_vs_reference_mean": float(amax[i] / ref_mean - 1.0),
        "lock_in_u_red": [
            float(u) for u, r in zip(params.u_reds, ordered, strict=True) if r["amplitude_max"] > 0.2
        ],  # fmt: skip
    }
    keys = (
        "u_red",
        "amplitude_max",
        "amplitude_mean",
        "frequency_ratio",
        "strouhal_osc",
        "cd_mean",
        "cl_rms",
    )
    arrays = {k: np.array([r[k] for r in ordered], dtype=float) for k in keys}
    return Result(
        scenario="viv-response",
        params=params.to_dict(),
        arrays=arrays,
        metrics=metrics,
        figures=figs,
        warnings=[
            f"U_red = {r['u_red']:g}: {r['window_warning']}" for r in ordered if r.get("window_warning")
        ],
    )
