"""Scenario ``paper-hifi-transit``: the swimmer crosses the coupled flow to a target 1.7 m away, on a
refinement patch that follows it (docs/moving-patch.md).

The ideal case's Fig. 5 starts the swimmer far from its target; in the coupled flow the fixed patch
of ``paper-hifi`` cannot go where the robot goes. Here the domain is 3 × 1 m at the paper's cell size
(768 × 256, h = 3.9 mm), the swimmer starts at x = 0.45 m heading to the target of the position point
(44) at x = 1.95 m (1.7 m from the start point x0 + ε, ε = −0.2 m), against the −0.05 m/s current and
with the controller of ``paper-hifi`` (:class:`~usr_rs.params.hifi.TableIIWeakCurrent`), on the ×2
patch that follows it (``patch_follow``). Figures: Fig. 8's six panels and the vorticity snapshots.

Metrics besides ``paper-hifi``'s: ``start_distance`` (m, from the position point to the target),
``reached_at`` (s, the first time ‖e‖ < :data:`~usr_rs.hifi.metrics.STATION_RADIUS`; NaN if never)
and ``final_distance`` (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usr_rs.hifi.metrics import STATION_RADIUS
from usr_rs.params.compose import Changed, part
from usr_rs.params.hifi import RunPlan, TableIIWeakCurrent
from usr_rs.params.parts import Domain, Target
from usr_rs.results import Result
from usr_rs.scenarios import register
from usr_rs.scenarios.paper_hifi import _run


@dataclass(frozen=True)
class TableIITransit(TableIIWeakCurrent):
    """``paper-hifi``'s case on a 3 m domain, the swimmer 1.7 m from its target, the patch following it."""

    domain: Domain = part(Domain, nx=768, lx=3.0)
    target: Target = part(
        Target,
        x0=0.45,
        xd=Changed(1.95, doc="target x of the position point (44), 1.7 m from the start"),
    )
    plan: RunPlan = part(RunPlan, duration=40.0)


def transit_metrics(a: dict[str, np.ndarray]) -> dict[str, float]:
    """``start_distance``, ``reached_at`` and ``final_distance`` (module docs) of a hi-fi record."""
    t, e = a["t"], np.hypot(a["ex"], a["ey"])
    if t.size == 0:
        return {"start_distance": math.nan, "reached_at": math.nan, "final_distance": math.nan}
    on = np.flatnonzero(e < STATION_RADIUS)
    return {
        "start_distance": float(e[0]),
        "reached_at": float(t[on[0]]) if on.size else math.nan,
        "final_distance": float(e[-1]),
    }


@register(
    "paper-hifi-transit",
    TableIITransit,
    "Fig. 8 for a transit: the swimmer crosses 1.7 m of coupled flow to its target on a following patch",
    resumable=True,
    writes_out_dir=True,
)
def paper_hifi_transit(
    params: TableIITransit, *, progress: bool = False, out_dir: Path | None = None, resume: bool = False
) -> Result:
    """The transit (module docs): ``paper-hifi``'s run and figures plus the transit metrics;
    ``resume`` continues from ``out_dir/checkpoint.npz`` (the patch goes back where it was)."""
    res = _run("paper-hifi-transit", params, progress=progress, out_dir=out_dir, resume=resume)
    res.metrics.update(transit_metrics(res.arrays))
    return res
