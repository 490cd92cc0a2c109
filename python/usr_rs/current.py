"""Ocean-current models V = (Vx, Vy(t)) with the derivatives the controllers need.

The control-oriented model (10) takes a constant Vx and a time-varying Vy(t); the velocity
controller (17)-(19) needs V̇y and, through the Lie derivative of ψ1, V̈y. A current is any object
with an attribute ``Vx`` and a method ``vy(t) -> (Vy, V̇y, V̈y)``; values may be floats or arrays of
shape (B,) (one per case of a batch).

Default (Table I; docs/ideal.md): Vx = -0.08 m/s, Vy(t) = -A sin(ω t) with A = 0.02 m/s, ω = 0.2 rad/s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


class Current(Protocol):
    """What the model and the controllers need from a current."""

    Vx: Any

    def vy(self, t: float) -> tuple[Any, Any, Any]:
        """Vy(t), V̇y(t), V̈y(t) in m/s, m/s², m/s³."""
        ...


@dataclass(frozen=True)
class SinusoidalCurrent:
    """Vx constant, Vy(t) = -A sin(ω t). ``Vx``, ``amplitude``, ``omega`` may be (B,) arrays."""

    Vx: Any = -0.08
    amplitude: Any = 0.02
    omega: Any = 0.2

    def vy(self, t: float) -> tuple[Any, Any, Any]:
        s, c = np.sin(self.omega * t), np.cos(self.omega * t)
        a, w = self.amplitude, self.omega
        return -a * s, -a * w * c, a * w * w * s


@dataclass(frozen=True)
class CallableCurrent:
    """Vx constant and Vy given by three callables: ``f(t)``, ``df(t)`` = V̇y, ``ddf(t)`` = V̈y.

    Example (a slowly drifting current)::

        CallableCurrent(-0.08, lambda t: 0.01 * t / (1 + t), lambda t: 0.01 / (1 + t) ** 2,
                        lambda t: -0.02 / (1 + t) ** 3)
    """

    Vx: Any
    f: Callable[[float], Any]
    df: Callable[[float], Any]
    ddf: Callable[[float], Any]

    def vy(self, t: float) -> tuple[Any, Any, Any]:
        return self.f(t), self.df(t), self.ddf(t)


def check_current(current: Any) -> None:
    """``TypeError`` unless ``current`` has ``Vx`` and a ``vy(t)`` returning three finite values."""
    if not hasattr(current, "Vx") or not callable(getattr(current, "vy", None)):
        raise TypeError(
            f"current must have an attribute Vx and a method vy(t) -> (Vy, dVy, ddVy); got {current!r}"
        )
    vals = current.vy(0.0)
    if len(vals) != 3:
        raise TypeError(f"current.vy(t) must return (Vy, dVy, ddVy), got {len(vals)} values")
    for name, v in zip(("Vy", "dVy", "ddVy"), vals, strict=True):
        if not np.all(np.isfinite(v)):
            raise ValueError(f"current.vy(0) returned a non-finite {name}: {v!r}")
    if not np.all(np.isfinite(current.Vx)):
        raise ValueError(f"current Vx must be finite, got {current.Vx!r}")
