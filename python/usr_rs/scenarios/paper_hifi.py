"""Scenarios ``paper-hifi`` and ``paper-hifi-as-printed``: Table II / Figs. 7–8 — the swimmer in a
2-D Navier–Stokes flow.

The Rust coupled solver (VPM fluid + N-link MBS, Algorithm 1) driven by the implementation-adjusted
controllers (Sec. VI-C, App. D), 512×256 on [0, 2]×[0, 1] m, Re = 100 as the paper defines it
(ν = Vm·2a/Re = 1e-4 m²/s), Vy = -0.01 sin(0.1 t) m/s.

- ``paper-hifi`` (:class:`~usr_rs.params.hifi.TableIIWeakCurrent`; old name
  ``paper-hifi-weak-current``, still accepted): the reproducible Fig. 8 case — a −0.05 m/s current
  that matches the paper's ±0.16 m/s velocity range, position point ε = −0.2 m, kx = ky = 0.1,
  KR = Kθ = 5, target (0.95, 0.5) for the position point (44) (the CM settles near x = 1.15 m).
- ``paper-hifi-as-printed`` (:class:`~usr_rs.params.hifi.TableII`): Table II literally, Vx = −0.5 m/s,
  kx = 0.1, ky = 0.2, target (0.3, 0.5), |ε| = 0.85 m. Table II is not self-consistent (docs/hifi.md):
  the current is faster than the swimmer can swim (measured top speed ≈ 0.22 m/s), so it is carried
  downstream. The scenario says so before it starts (a logged warning, also in the result's
  warnings) and then runs as far as it can; the result states the measured maximum sustained vt.

Metrics and energy: :mod:`usr_rs.hifi.metrics` (:func:`~usr_rs.hifi.metrics.hifi_metrics`,
:func:`~usr_rs.hifi.metrics.hifi_energy_metrics`, :func:`~usr_rs.hifi.metrics.synced_joint_signals`;
still importable from here).
"""

from __future__ import annotations

import logging
from pathlib import Path

from usr_rs import energy as en
from usr_rs.hifi.metrics import (  # noqa: F401 (re-exported: the metrics used to live here)
    STATION_RADIUS,
    hifi_energy_metrics,
    hifi_metrics,
    period_energy_arrays,
    synced_joint_signals,
)
from usr_rs.hifi.run import SWIMMER_TOP_SPEED, run_hifi
from usr_rs.params.hifi import TableII, TableIIWeakCurrent
from usr_rs.params.parts import CurrentParams
from usr_rs.plots.hifi import fig8, vorticity_figure
from usr_rs.results import Result
from usr_rs.scenarios import register

log = logging.getLogger(__name__)


def _register(name: str, params_cls: type, description: str):
    """``register`` for a hi-fi scenario: resumable from its checkpoint, writes into ``--out``."""
    return register(name, params_cls, description, resumable=True, writes_out_dir=True)


def current_warning(stream: CurrentParams) -> str | None:
    """The warning for a current faster than the swimmer can swim (None otherwise)."""
    if abs(stream.Vx) <= SWIMMER_TOP_SPEED:
        return None
    return (
        f"the current |Vx| = {abs(stream.Vx):g} m/s exceeds the swimmer's top speed (measured ≈ "
        f"{SWIMMER_TOP_SPEED} m/s): it cannot hold station and will be carried downstream; the run "
        "goes on as far as it can (paper-hifi is the reproducible -0.05 m/s case)"
    )


def _run(name: str, params: TableII, *, progress: bool, out_dir: Path | None, resume: bool) -> Result:
    warnings = []
    early = current_warning(params.stream)
    if early is not None:  # said before the (long) run starts
        log.warning("%s: %s", name, early)
        warnings.append(early)
    snaps = tuple(params.duration * f for f in (0.1, 0.5, 1.0))
    frame_every = params.animation_every if out_dir is not None else None
    run = run_hifi(params, progress=progress, out_dir=out_dir, resume=resume, snapshot_times=snaps,
                   dump_every=params.duration / 10 if out_dir is not None else None,
                   frame_every=frame_every, scenario=name, desc=name)  # fmt: skip
    a = run.arrays
    if frame_every is not None and out_dir is not None:
        from usr_rs.plots.animation import write_animation

        write_animation(Path(out_dir) / "frames", Path(out_dir) / "animation.gif", a=params.a, b=params.b,
                        target=(params.xd, params.yd))  # fmt: skip
    metrics = hifi_metrics(a, params)
    metrics.update({"status": run.status, "fluid_steps": run.steps, "sim_wall_time_s": run.wall_time_s,
                    "cells_across_link": params.link_cells,
                    "patch_ratio": params.patch_ratio})  # fmt: skip
    warnings += run.warnings
    need = abs(params.Vx)
    # the sustained speed is a 1-s moving average: meaningless for shorter runs
    lasted = float(a["t"][-1] - a["t"][0]) if a["t"].size else 0.0
    if lasted >= 1.0 and metrics.get("max_sustained_vt", 0.0) < need:
        warnings.append(
            f"the swimmer did not hold station against Vx = {params.Vx} m/s with this gait: maximum "
            f"sustained vt = {metrics.get('max_sustained_vt', 0.0):.3f} m/s < |Vx|"
        )
    arrays = {k: v for k, v in a.items() if k not in ("loads", "obstacle_forces")}
    arrays["link_forces"] = a["loads"]
    x0, x1 = 0.0, params.lx
    figs = {"fig8": fig8(a, params)} if a["t"].size > 1 else {}
    if a["t"].size > 2:
        e = period_energy_arrays(a)
        # "power" stays the recorded (exact) per-period power; power_pos and energy from the synced signals
        arrays.update(power_pos=e["power_pos"], energy=e["energy"])
        figs["power"] = en.power_figure(a["t"], arrays["power"], arrays["power_pos"])
    if run.snapshots:
        target, extent = (params.xd, params.yd), (x0, x1, 0.0, params.ly)
        figs["fig7"] = vorticity_figure(run.snapshots, params.swimmer, target, extent=extent)
    return Result(scenario=name, params=params.to_dict(), arrays=arrays, metrics=metrics,
                  figures=figs, warnings=warnings)  # fmt: skip


def _scenario(name: str, params_cls: type[TableII], description: str, doc: str):
    """Register the hi-fi scenario ``name``: :func:`_run` under that name (``doc`` its docstring)."""

    def scenario(params: TableII, *, progress: bool = False, out_dir: Path | None = None,
                 resume: bool = False) -> Result:  # fmt: skip
        return _run(name, params, progress=progress, out_dir=out_dir, resume=resume)

    scenario.__name__ = scenario.__qualname__ = name.replace("-", "_")
    scenario.__doc__ = doc
    return _register(name, params_cls, description)(scenario)


paper_hifi = _scenario(
    "paper-hifi",
    TableIIWeakCurrent,
    "Figs. 7-8 reproduced: -0.05 m/s current, controller tuned to the coupled model (docs/hifi.md)",
    "The reproducible Fig. 8 case (see the module docstring).",
)
paper_hifi_as_printed = _scenario(
    "paper-hifi-as-printed",
    TableII,
    "Table II as printed: -0.5 m/s current, faster than the swimmer (warned; runs as far as it can)",
    "Table II literally (see the module docstring).",
)
