"""The tuning cost of a design, evaluated on an ensemble in one batched run of the ideal closed loop.

For design d and case i of the ensemble (a run of ``duration`` s of :func:`usr_rs.ideal.simulate`):

    P̄ᵢ      = ∫ P⁺ dt / duration      mean positive joint power, on station and in transit [W]
    eᵧ,ᵢ     = max |ey| over the last ``tail`` s (the ultimate bound of :mod:`usr_rs.trajectory`) [m]

    J(d) = meanᵢ P̄ᵢ + w_ey · meanᵢ eᵧ,ᵢ                                         [W]

with P⁺ = Σⱼ max(uⱼ v_φ,ⱼ, 0) (:mod:`usr_rs.energy`, the paper-ideal scenario's ``energy_*`` metrics),
subject to the constraints of :mod:`usr_rs.tune.constraints`: every enforced condition row at its
margin on the first ``check_cases`` cases (on all of them in the verification of
:mod:`usr_rs.tune.report`), max |u| <= u_limit, every case running to the end, and optionally
maxᵢ eᵧ,ᵢ <= ey_limit.
An infeasible design scores ``INFEASIBLE + Σ violations``: worse than any feasible one, and still
ordered, so the search is led back toward the feasible set.

Several designs run side by side in one batch (cases design-major), the unit of work handed to a
backend of :mod:`usr_rs.sweep.backends`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from usr_rs import ideal
from usr_rs.params import TableI
from usr_rs.params.base import Params, param
from usr_rs.scenarios.paper_ideal import energy_case_metrics
from usr_rs.stability.conditions import check_gains
from usr_rs.trajectory import ultimate_bound
from usr_rs.tune import constraints as _c
from usr_rs.tune.ensemble import Ensemble

#: Score offset of an infeasible design (any feasible J is far below it).
INFEASIBLE = 1e3

#: Signals recorded for the cost and the trajectory rows of the gain conditions.
RECORD = (
    "px",
    "py",
    "ex",
    "ey",
    "eta",
    "vt",
    "vn",
    "vbar_n",
    "Vd",
    "r",
    "rd",
    "z1",
    "z2",
    "y1",
    "y2",
    "y3",
    "Psi",
    "uphi",
    "g3",
    "g2",
    "phi_tilde_norm",
    "u",
    "vphi",
)


@dataclass(frozen=True)
class CostSettings(Params):
    """The run each design is judged on and the weights and limits of the cost."""

    duration: float = param(150.0, "s", "simulated time per case", gt=0.0)
    tail: float = param(50.0, "s", "tail window of the position error and the lim sup rows", gt=0.0)
    dt: float = param(0.02, "s", "RK4 step of the ideal closed loop (TableI: 0.005)", gt=0.0, le=0.05)
    record_dt: float = param(0.1, "s", "sampling of the recorded signals (power is integrated on it)", gt=0.0)
    weight_ey: float = param(10.0, "W/m", "weight w_ey of the tail |ey| in J", ge=0.0)
    u_limit: float = param(_c.U_LIMIT, "N", "largest admissible joint force |u_i| of (13)", gt=0.0)
    ey_limit: float | None = param(None, "m", "optional bound on max over cases of the tail |ey|", gt=0.0)
    check_cases: int = param(
        8,
        "",
        "cases whose condition rows are checked (the first ones of the ensemble; 0: all)",
        ge=0,
        integer=True,
    )

    def validate(self) -> None:
        if not self.tail <= 0.5 * self.duration:
            raise ValueError(f"tail must be <= duration/2 = {0.5 * self.duration:g} s, got {self.tail!r}")
        if not self.dt <= self.record_dt:
            raise ValueError(f"record_dt must be >= dt = {self.dt:g} s, got {self.record_dt!r}")


def evaluate_batch(task: dict[str, Any]) -> list[dict[str, Any]]:
    """Evaluate the designs ``task["params"]`` (list of TableI) on ``task["ensemble"]`` with
    ``task["settings"]`` (CostSettings) and ``task["margins"]`` (required margins); one dict per design
    (see :func:`design_metrics`). A top-level function of picklable arguments: any backend can run it."""
    plist: list[TableI] = task["params"]
    ens: Ensemble = task["ensemble"]
    s: CostSettings = task["settings"]
    B = ens.size
    cases = [p.replace(dt=s.dt, record_dt=s.record_dt, duration=s.duration) for p in plist for _ in range(B)]
    init = {k: np.tile(v, len(plist)) for k, v in ens.initial.items()}
    run = ideal.simulate(
        cases, initial_states=init, current=ens.current.tile(len(plist)), check_start=False, record=RECORD
    )
    return [design_metrics(run, j, B, plist[j], ens, s, task["margins"]) for j in range(len(plist))]


def design_metrics(
    run: ideal.IdealRun, j: int, B: int, p: TableI, ens: Ensemble, s: CostSettings, required: dict[str, float]
) -> dict[str, Any]:
    """Cost, metrics and smallest condition margins of design j (cases j·B … j·B + B - 1 of ``run``)."""
    sub = _cases(run, slice(j * B, (j + 1) * B))
    m = run_metrics(sub, s.tail)
    margins: dict[str, float] = {}
    n_check = B if s.check_cases == 0 else min(B, s.check_cases)
    for k in range(n_check):
        rep = check_gains(ens.case_params(p, k), trajectory=sub, case=k, tail=s.tail)
        for row in rep.rows:
            if row.holds is None:
                continue
            margins[row.label] = min(margins.get(row.label, math.inf), row.margin)
    viol = _c.violations(margins, required, u_max=m["u_max"], u_limit=s.u_limit)
    viol["cases_ok"] = m["cases_failed"] / B
    if s.ey_limit is not None:
        viol["ey_limit"] = max(0.0, (m["tail_ey_max"] - s.ey_limit) / s.ey_limit)
    feasible = all(v == 0.0 for v in viol.values())
    J = m["mean_power"] + s.weight_ey * m["tail_ey_mean"]
    if not math.isfinite(J):
        J = INFEASIBLE
    score = J if feasible else INFEASIBLE + sum(min(v, INFEASIBLE) for v in viol.values())
    return {
        "score": float(score),
        "cost": float(J),
        "feasible": bool(feasible),
        **m,
        "margins": {k: float(v) for k, v in margins.items()},
        "min_slack": _min_slack(margins, required),
        "binding": _c.binding(margins, required),
        "violations": {k: float(v) for k, v in viol.items() if v > 0},
    }


def run_metrics(run: ideal.IdealRun, tail: float) -> dict[str, Any]:
    """The physical metrics of a run's cases (the recorded ``u``, ``vphi``, ``ex``, ``ey``, ``px``,
    ``py``): mean P⁺ over the run, on station and in transit, the tail max |ey| (mean and worst over the
    cases), the mean tail max ‖e‖, the largest |uᵢ| and the number of failed cases."""
    t = run.t
    energy = energy_case_metrics(run, tail)
    mean_power = np.array([e["energy_energy_pos"] for e in energy]) / (t[-1] - t[0])
    tail_ey = np.asarray(ultimate_bound(t, run["ey"], tail))
    tail_e = np.asarray(ultimate_bound(t, np.hypot(run["ex"], run["ey"]), tail))
    u = run["u"]
    station = np.array([e["energy_station_power_pos"] for e in energy])
    transit = np.array([e["energy_transit_power_pos"] for e in energy])
    return {
        "mean_power": float(np.mean(mean_power)) if np.all(np.isfinite(mean_power)) else math.inf,
        "station_power": _nanmean(station),
        "transit_power": _nanmean(transit),
        "tail_ey_mean": float(np.mean(tail_ey)),
        "tail_ey_max": float(np.max(tail_ey)),
        "tail_e_mean": float(np.mean(tail_e)),
        "u_max": float(np.max(np.abs(u))) if np.all(np.isfinite(u)) else math.inf,
        "cases_failed": int(np.sum(run.status != 0)),
    }


def _nanmean(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan


def _min_slack(margins: dict[str, float], required: dict[str, float | None]) -> float:
    """Smallest margin above requirement over the enforced rows (the 'certificate margin')."""
    v = list(_c.slacks(margins, required).values())
    return float(min(v)) if v else math.nan


def _cases(run: ideal.IdealRun, sl: slice) -> ideal.IdealRun:
    """The cases ``sl`` of a batched run as a run of their own."""
    return ideal.IdealRun(
        params=run.params[sl],
        t=run.t,
        arrays={k: v[sl] for k, v in run.arrays.items()},
        status=run.status[sl],
        reason=run.reason[sl],
        fail_time=run.fail_time[sl],
        final_state=run.final_state[sl],
    )
