"""Tuned gains for the implementation-adjusted controller of the coupled runs (Sec. VI-C, App. D).

``usr_rs.tune`` searches the ideal closed loop of :mod:`usr_rs.ideal`, whose controller is the
backstepping law (30) on the control-oriented model; the coupled runs use the implementation-adjusted
controller of App. D (:mod:`usr_rs.hifi.controller`: filtered measurements, the turning law (109), a
velocity loop with integral action). The batched ideal model cannot run that controller, so the tuned
ideal design is carried over by a fixed rule (:func:`map_gains`):

1. **Gains with a counterpart** (:data:`COUNTERPARTS`: the same term of the same law in both
   controllers) are scaled by the factor the ideal tuning applied to their counterpart,
   ``g_hifi = g_hifi,ref · (g_ideal,tuned / g_ideal,ref)``: the guidance gains kx, ky by k's factor,
   the gait-frequency loop Kλ,1, Kλ,2, the joint law Kφ,1, Kφ,2 and the heading-rate gain Kθ (the
   role of K1 in (30)) by theirs, the gait amplitude α by α's. The absolute values cannot be carried
   over: the two robots differ (Table I: 10 prismatic-joint links; Table II: 8 revolute ones) and the
   App. D joint law is scaled by a joint inertia (docs/hifi.md item 3).
2. **Quantities of the same physical meaning and unit** (:data:`SAME_QUANTITY`: the Vd bound
   ``vd_max`` [m/s], which is also Vm of the conditions) take the tuned value itself.
3. **KR from the certificate.** App. D's (115), KR > (λ1 + Kθ)/2, is the condition the reference
   gains fail; KR is set so that (115) holds at the margin :data:`MARGINS` ``["(115)"]``, and no
   higher: the heading reaches the hi-fi controller through the 3 rad/s third-order filter (about
   1 s of delay), and a faster heading loop oscillates (docs/hifi.md item 10). The ideal loop has no
   such delay, and its tuned KR (2.2 times Table I's) would make the slow heading pole four times
   faster than the reference's.
4. Everything else (filters, ε, integral gain, clamps, the numerics) stays the reference's.

The mapped gains must then meet every App. D row that :func:`usr_rs.stability.check_gains` evaluates
at the parameters at its margin in :data:`MARGINS` (:func:`hifi_conditions`); :func:`map_gains`
raises ``ValueError`` naming the rows otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from usr_rs.params import TableI, TableII
from usr_rs.stability.conditions import check_gains

#: Hi-fi field -> the ideal design variable whose tuned/reference factor scales it (rule 1).
COUNTERPARTS: dict[str, str] = {
    "kx": "k",
    "ky": "k",
    "K1": "K1",
    "k_lambda1": "k_lambda1",
    "k_lambda2": "k_lambda2",
    "k_phi1": "k_phi1",
    "k_phi2": "k_phi2",
    "alpha_deg": "alpha",
}

#: Hi-fi field -> the ideal field of the same quantity and unit, whose tuned value is taken (rule 2).
SAME_QUANTITY: dict[str, str] = {"vd_max": "vd_max"}

#: Required margin of each App. D row of ``check_gains`` (row units; the rows evaluated without a run).
MARGINS: dict[str, float] = {
    "(112a)": 0.1,  # Ψ(0) <= 1.9
    "(113)": 0.0,  # already a 10 % "≪" (much_less = 0.1)
    "(115)": 0.5,  # KR - (λ1 + Kθ)/2 [1/s²]
    "(120)": 0.1,  # width of the admissible β interval
    "(116)/(117)": 0.1,
    "geom": 0.1,  # ky|ε|/(ux - Vx) <= 0.9
    "ux−Vx>0": 0.0,
}

#: A row counts as meeting its margin to within rounding of the margin's arithmetic (row units).
ROUNDING = 1e-12


def _factor(tuned: Mapping[str, float], ideal_ref: TableI, name: str) -> float:
    if name not in tuned:
        return 1.0
    ref = float(getattr(ideal_ref, name))
    value = float(tuned[name])
    if not (math.isfinite(value) and value > 0 and ref > 0):
        raise ValueError(f"tuned {name} must be a finite number > 0, got {tuned[name]!r}")
    return value / ref


def hifi_conditions(params: TableII, margins: Mapping[str, float] | None = None) -> dict[str, Any]:
    """App. D rows of ``params`` (label -> margin; None: n/a) and the rows below their required
    margin (``short``: label -> margin - required)."""
    req = {**MARGINS, **(margins or {})}
    rows = {r.label: (None if r.holds is None else float(r.margin)) for r in check_gains(params).rows}
    short = {k: m - req[k] for k, m in rows.items() if m is not None and k in req and m < req[k] - ROUNDING}
    return {"margins": rows, "short": short}


def map_gains(
    tuned: Mapping[str, float],
    *,
    ideal_ref: TableI | None = None,
    hifi_ref: TableII,
    margins: Mapping[str, float] | None = None,
) -> dict[str, float]:
    """The App. D controller's gains for the tuned ideal design ``tuned`` (ideal field -> value; the
    ``values`` of a ``usr-rs tune`` report), by the rule of the module docstring.

    ``ideal_ref``: the ideal parameters the tuning started from (TableI); ``hifi_ref``: the coupled
    run's parameters whose gains are mapped. Returns hi-fi field -> value, every mapped field.
    """
    ideal_ref = TableI() if ideal_ref is None else ideal_ref
    if not isinstance(hifi_ref, TableII):
        raise TypeError(f"hifi_ref must be a TableII, got {type(hifi_ref).__name__}")
    unknown = sorted(set(tuned) - {f.name for f in TableI.flat_fields()})
    if unknown:
        raise ValueError(f"tuned names fields that are not TableI's: {unknown}")
    out = {h: float(getattr(hifi_ref, h)) * _factor(tuned, ideal_ref, i) for h, i in COUNTERPARTS.items()}
    for h, i in SAME_QUANTITY.items():
        out[h] = float(tuned[i]) if i in tuned else float(getattr(hifi_ref, h))
    req = {**MARGINS, **(margins or {})}
    trial = hifi_ref.replace(**out)
    m115 = check_gains(trial).rows
    margin = next(r.margin for r in m115 if r.label == "(115)")
    out["k_R"] = float(trial.k_R) - float(margin) + req["(115)"]
    short = hifi_conditions(hifi_ref.replace(**out), req)["short"]
    if short:
        raise ValueError(f"the mapped gains miss App. D rows at their margins: {short}")
    return out


def tuned_values(report: Mapping[str, Any]) -> dict[str, float]:
    """The chosen design's values of a ``usr-rs tune --report`` JSON (``ValueError`` if none was chosen)."""
    chosen = report.get("chosen")
    if not chosen or "values" not in chosen:
        raise ValueError("the tuning report has no chosen design (its verdict says why)")
    return {k: float(v) for k, v in chosen["values"].items()}


def tuning_base(report: Mapping[str, Any]) -> TableI:
    """The ideal parameters a ``usr-rs tune --report`` JSON started from (``configuration.base``)."""
    try:
        return TableI.from_dict(report["configuration"]["base"])
    except (KeyError, TypeError):
        raise ValueError("the tuning report has no configuration.base (not a usr-rs tune --report)") from None
