"""Constraints of the tuning problem: the UPAS gain conditions of :func:`usr_rs.stability.check_gains`,
each held at a chosen margin, and the actuator limits.

A condition row of ``check_gains`` has a signed margin in the units of its inequality (positive =
holds). A design satisfies row L when, on every case of the ensemble, margin_L >= required_L
(:data:`DEFAULT_MARGINS`, overridable). Rows that cannot be evaluated (n/a) are not constraints, and
the report says which were evaluated. Each case is checked with its own current and start
(:meth:`usr_rs.tune.ensemble.Ensemble.case_params`) and its own trajectory, so the rows that read a
run ((33b), (34), (23), (47), (48), Vd > 0) are evaluated too.

Actuator limits: the largest joint force max_t,i |u_i| of (13) [N] and the speed reference: Vd never
exceeds the design's ``vd_max`` (the saturation is part of the guidance law), so the Vd limit is the
upper bound of the ``vd_max`` design variable (:mod:`usr_rs.tune.space`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

#: Required margin of each condition row, in the row's units (see docs/stability.md for the rows).
DEFAULT_MARGINS: dict[str, float] = {
    "(33a)": 0.1,  # Ψ(0) <= 1.9: the start heading keeps away from the singular Ψ = 2
    "(33b)": 0.0,
    "(34)": 0.0,  # already a 10 % "≪" (much_less = 0.1)
    "(36a)": 0.5,  # K2 - λ2Vm/2 [1/s]
    "(36b)": 0.5,  # max λmin(Mφ,3) - λ2Vm/2 [1/s]
    "Q(β)": 1e-4,  # max λmin(Q(β)) (Table I: 7.7e-4)
    "(39)/(40)": 0.01,
    "(42)": 0.01,
    "(23)": 0.0,
    "geom": 0.1,  # ky|ε|/(ux - Vx) <= 0.9
    "(47)": 0.0,
    "(48)": 0.0,
    "Vd>0": 0.0,
    "ux−Vx>0": 0.0,
}

#: Default largest joint force |u_i| of (13) [N] (Table I peaks at 33–80 N in the start transient).
U_LIMIT = 100.0


#: The tight condition in place of its conservative sufficient form: (36a) and (36b) are what the
#: printed proof needs; Q(β) ≻ 0 gives the same UAS of (31) (docs/stability.md §2), so with these
#: margins (36a), (36b) are reported but not enforced.
TIGHT: dict[str, float | None] = {"(36a)": None, "(36b)": None}


def required_margins(overrides: Mapping[str, float | None] | None = None) -> dict[str, float | None]:
    """:data:`DEFAULT_MARGINS` with ``overrides`` (labels must be rows of ``check_gains``; the value
    None reports the row without enforcing it)."""
    out: dict[str, float | None] = dict(DEFAULT_MARGINS)
    for k, v in (overrides or {}).items():
        if k not in out:
            raise ValueError(f"unknown condition {k!r} in margins; valid: {', '.join(out)}")
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
            raise ValueError(f"margin of {k} must be a finite number or None (not enforced), got {v!r}")
        out[k] = None if v is None else float(v)
    return out


def violations(
    margins: Mapping[str, float], required: Mapping[str, float], *, u_max: float, u_limit: float
) -> dict[str, float]:
    """How far each constraint is from holding (> 0: violated; 0: holds), keyed by row label and "u".

    ``margins``: the smallest margin of each evaluated row over the ensemble (nan rows are skipped).
    Condition violations are in the row's units; the force limit's is relative, (u_max - u_limit)/u_limit.
    """
    out = {}
    for label, m in margins.items():
        if m is None or not math.isfinite(m) or required.get(label, 0.0) is None:
            continue
        out[label] = max(0.0, required.get(label, 0.0) - m)
    out["u"] = max(0.0, (u_max - u_limit) / u_limit) if math.isfinite(u_max) else math.inf
    return out


def slacks(margins: Mapping[str, float], required: Mapping[str, float | None]) -> dict[str, float]:
    """Margin minus required margin of every enforced, evaluated row (row units; < 0: violated)."""
    return {
        k: m - required.get(k, 0.0)
        for k, m in margins.items()
        if m is not None and math.isfinite(m) and required.get(k, 0.0) is not None
    }


def binding(margins: Mapping[str, float], required: Mapping[str, float | None]) -> str | None:
    """The enforced row with the smallest slack (the active constraint; slacks are in row units)."""
    s = slacks(margins, required)
    return min(s, key=lambda k: s[k]) if s else None
