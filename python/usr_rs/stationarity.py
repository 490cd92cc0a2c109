"""Whether the window of a windowed metric is stationary: the metric over the window's first half
against the same metric over its second half.

A metric averaged or maximised over a window (``t ≥ window_start``) describes a saturated
response only if the response no longer drifts inside the window. The two halves are compared
with a stated tolerance, ``|m₁ − m₂| ≤ rtol·max(|m₁|, |m₂|) + atol``; beyond it the metric gets a
warning instead of being reported without a word.
"""

from __future__ import annotations

import math

import numpy as np

#: Relative tolerance between the halves (10 %).
STATIONARY_RTOL = 0.1


def halves(t: np.ndarray, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the first and second half (by time) of the window ``t ≥ t0`` of the samples ``t``."""
    t = np.asarray(t, dtype=float)
    sel = t >= t0
    if not sel.any():
        return sel, sel
    mid = 0.5 * (float(t[sel][0]) + float(t[sel][-1]))
    return sel & (t < mid), sel & (t >= mid)


def drift_warning(
    name: str, first: float, second: float, window: tuple[float, float], *, rtol: float = STATIONARY_RTOL,
    atol: float = 0.0, unit: str = "",
) -> str | None:  # fmt: skip
    """The warning for a metric ``name`` whose halves ``first``, ``second`` of ``window`` differ by
    more than ``rtol·max(|first|, |second|) + atol`` (None when they agree or are undefined)."""
    if not (math.isfinite(first) and math.isfinite(second)):
        return None
    if abs(first - second) <= rtol * max(abs(first), abs(second)) + atol:
        return None
    u = f" {unit}" if unit else ""
    return (
        f"{name} is not stationary over its window [{window[0]:g}, {window[1]:g}] s: {first:.3g}{u} in the "
        f"first half, {second:.3g}{u} in the second (tolerance {rtol:.0%} + {atol:g}{u}); the response "
        "still drifts: run longer or start the window later"
    )
