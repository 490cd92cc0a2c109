"""The Lyapunov functions of the proofs evaluated along a trajectory (from its recorded arrays).

    V1 = ½(z1² + z2²)                          Prop. 3, velocity loop (20)
    V2 = ½(y1² + y2² + y3²) + KR Ψ             Prop. 4, attitude loop (31)
    V3 = V2 + β eR y1                          Prop. 5 (β from the Q(β) condition unless given)
    V4 = ½ v̄n²                                 Prop. 6, sway (44c)
    V5 = ½(ex² + ey²)                          Prop. 7, position (44a-b)

For the implementation-adjusted loop (App. D, TableII) V2, V3 are Vθ,1 = ½y1² + KRΨ and
Vθ,2 = Vθ,1 + β eR y1. Arrays keep their shape (a leading case axis stays).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usr_rs.params import TableI
from usr_rs.stability.conditions import check_gains, resolve_vm
from usr_rs.stability.inputs import loop_inputs, params_from_dict
from usr_rs.trajectory import arrays_of, params_of


def _params(params: Any, obj: Any):
    p = params if params is not None else params_of(obj)
    if isinstance(p, (list, tuple)) and p:
        p = p[0]  # an IdealRun: one TableI per case (k_R per case is handled by the caller)
    if p is None:
        return TableI()
    if isinstance(p, dict):
        return params_from_dict(p)
    return p


def lyapunov(
    result_or_run: Any, *, params: Any = None, beta: float | None = None, vm: float | None = None
) -> dict[str, np.ndarray]:
    """V1..V5 along ``result_or_run`` (Result, IdealRun or dict of arrays); keys ``t, V1..V5``.

    A function whose inputs the run did not record is left out. ``params`` defaults to the run's own
    (Table I when unknown); ``beta`` defaults to the maximiser of λmin(Q(β)) (see ``check_gains``).
    """
    arrs = {k: np.asarray(v) for k, v in arrays_of(result_or_run).items()}
    p = _params(params, result_or_run)
    hifi = loop_inputs(p).hifi
    kR: Any = p.k_R
    plist = getattr(result_or_run, "params", None) if params is None else None
    if isinstance(plist, (list, tuple)) and len({q.k_R for q in plist}) > 1:
        kR = np.array([q.k_R for q in plist], dtype=float)[:, None]  # per case, broadcast over time
    if beta is None:
        vm_val, _ = resolve_vm(p, vm, arrs if "Vd" in arrs else None)
        beta = check_gains(p, vm=vm_val).beta
    if beta is None or not np.isfinite(beta) or beta < 0:
        raise ValueError(f"beta must be a finite number >= 0, got {beta!r}")
    out: dict[str, np.ndarray] = {}
    if "t" in arrs:
        out["t"] = arrs["t"]
    f = lambda k: np.asarray(arrs[k], dtype=float)  # noqa: E731
    has = lambda *ks: all(k in arrs for k in ks)  # noqa: E731
    if has("z1", "z2"):
        out["V1"] = 0.5 * (f("z1") ** 2 + f("z2") ** 2)
    if has("y1", "Psi"):
        if hifi or not has("y2", "y3"):
            v2 = 0.5 * f("y1") ** 2 + kR * f("Psi")
        else:
            v2 = 0.5 * (f("y1") ** 2 + f("y2") ** 2 + f("y3") ** 2) + kR * f("Psi")
        out["V2"] = v2
        if "eR" in arrs:
            out["V3"] = v2 + beta * f("eR") * f("y1")
    if has("vbar_n"):
        out["V4"] = 0.5 * f("vbar_n") ** 2
    if has("ex", "ey"):
        out["V5"] = 0.5 * (f("ex") ** 2 + f("ey") ** 2)
    out["beta"] = np.asarray(beta)
    return out
