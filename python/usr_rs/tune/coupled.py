"""Verification of a gain set in the coupled flow: the metrics of a finished ``paper-hifi`` run.

Every number comes from the physical signals of ``result.npz`` (position point and CM velocity from
the MBS state); the controller's low-pass estimates (``ex_hat``, ``ey_hat``) go beside them:

    E         = ∫ P dt over the run, P = Σᵢ uᵢ φ̇ᵢ the joint power (Rust's exact work counter) [J/m]
    P̄         = E / (T + control period)                                        mean joint power [W/m]
    E⁺        = ∫ P⁺ dt, P⁺ = Σᵢ max(uᵢ φ̇ᵢ, 0)                     positive joint work (:mod:`usr_rs.energy`)
    RMS e     = √(mean over the tail of ex² + ey²)                  position point (44) [m]
    max |ey|  = max over the tail of |ey|                          [m]

and the App. D gain conditions of the run's parameters with its trajectory
(:func:`usr_rs.stability.check_gains`; the rows that need a run are evaluated on it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from usr_rs.hifi.metrics import hifi_metrics
from usr_rs.params import TableII
from usr_rs.stability.conditions import check_gains


def _tail_mask(t: np.ndarray, tail: float) -> np.ndarray:
    if not (math.isfinite(tail) and 0 < tail <= t[-1] - t[0]):
        raise ValueError(f"tail must be in (0, {t[-1] - t[0]:g}] s (the run's length), got {tail!r}")
    return t >= t[-1] - tail


def _rms(*signals: np.ndarray) -> float:
    return float(np.sqrt(np.mean(sum(s * s for s in signals))))


def run_metrics(arrays: Mapping[str, np.ndarray], params: TableII, tail: float) -> dict[str, Any]:
    """The verification metrics (module docstring) of one recorded run over the last ``tail`` s."""
    a = {k: np.asarray(v) for k, v in arrays.items()}
    t = a["t"]
    m = _tail_mask(t, tail)
    base = hifi_metrics(a, params, tail_fraction=tail / (t[-1] - t[0]))
    energy = float(a["joint_work"])
    out: dict[str, Any] = {
        "duration_s": float(t[-1] + params.control_dt),
        "tail_s": float(tail),
        "joint_energy_J_per_m": energy,
        "mean_joint_power_W_per_m": base["mean_joint_power_exact_W_per_m"],
        "positive_joint_work_J_per_m": base["energy_energy_pos"],
        "tail_mean_joint_power_W_per_m": base["energy_mean_power"],
        "tail_rms_e": _rms(a["ex"][m], a["ey"][m]),
        "tail_rms_ey": _rms(a["ey"][m]),
        "tail_max_abs_ey": float(np.max(np.abs(a["ey"][m]))),
        "max_abs_ey": float(np.max(np.abs(a["ey"]))),
        "tail_mean_ex": float(np.mean(a["ex"][m])),
        "tail_mean_lambda_dot": float(np.mean(a["lambda_dot"][m])) if "lambda_dot" in a else math.nan,
    }
    if "ex_hat" in a and "ey_hat" in a:
        out["tail_rms_e_hat"] = _rms(a["ex_hat"][m], a["ey_hat"][m])
        out["tail_max_abs_ey_hat"] = float(np.max(np.abs(a["ey_hat"][m])))
    return out


def conditions(arrays: Mapping[str, np.ndarray], params: TableII, tail: float) -> dict[str, float | None]:
    """App. D rows of ``params`` with the run's trajectory: label -> signed margin (None: n/a)."""
    rep = check_gains(params, trajectory=dict(arrays), tail=tail)
    return {r.label: (None if r.holds is None else float(r.margin)) for r in rep.rows}


def saving(reference: Mapping[str, Any], other: Mapping[str, Any], key: str) -> float:
    """1 - other[key]/reference[key]: the fraction of ``key`` that ``other`` saves (< 0: spends more)."""
    ref = float(reference[key])
    if ref == 0 or not math.isfinite(ref):
        raise ValueError(f"reference {key} must be finite and nonzero, got {ref!r}")
    return 1.0 - float(other[key]) / ref
