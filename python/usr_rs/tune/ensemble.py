"""The ensemble a design is judged on: currents (speed, direction, oscillation amplitude and
frequency) and initial poses, drawn once from a seed and shared by every design.

Current of case i (a :class:`usr_rs.current.Current`, batched over the cases)::

    Vx = -|V| cos θ,   Vy(t) = |V| sin θ - A sin(ω t)

θ is the direction of the mean current from the -x axis (θ = 0: Table I's head-on current, Vy(t) of
Table I when |V| = 0.08 m/s, A = 0.02 m/s, ω = 0.2 rad/s). The model (10) and the controllers take any
Vy(t) with its two derivatives; the guidance law (24) compensates Vx only, so a cross-current (θ ≠ 0)
is rejected by the attitude and velocity loops alone.

Initial poses: the CM uniform in target + (ex0, ey0) ranges, heading uniform in the η0 range, the robot
straight and at rest (:func:`usr_rs.ideal.sample_initial_states`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from usr_rs.ideal import sample_initial_states
from usr_rs.params import TableI
from usr_rs.params.base import Params, param


@dataclass(frozen=True)
class EnsembleRanges(Params):
    """Uniform ranges the ensemble is drawn from (each a pair low <= high)."""

    speed: tuple[float, float] = param((0.05, 0.11), "m/s", "mean current speed |V|", ge=0.0, le=1.0)
    direction_deg: tuple[float, float] = param(
        (-10.0, 10.0), "deg", "direction θ of the mean current from the -x axis", gt=-60.0, lt=60.0
    )
    amplitude: tuple[float, float] = param((0.01, 0.03), "m/s", "amplitude A of the oscillating Vy", ge=0.0)
    omega: tuple[float, float] = param((0.15, 0.3), "rad/s", "frequency ω of the oscillating Vy", gt=0.0)
    start_ex: tuple[float, float] = param((-2.5, -1.5), "m", "initial CM x relative to the target")
    start_ey: tuple[float, float] = param((-1.0, 1.0), "m", "initial CM y relative to the target")
    start_eta_deg: tuple[float, float] = param((-30.0, 30.0), "deg", "initial heading", gt=-90.0, lt=90.0)

    def validate(self) -> None:
        for name in ("speed", "direction_deg", "amplitude", "omega", "start_ex", "start_ey", "start_eta_deg"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)!r}")


@dataclass(frozen=True)
class EnsembleCurrent:
    """Vx = -|V| cos θ, Vy(t) = |V| sin θ - A sin(ω t); every attribute a (B,) array."""

    Vx: np.ndarray
    Vy0: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray

    def vy(self, t: float) -> tuple[Any, Any, Any]:
        s, c = np.sin(self.omega * t), np.cos(self.omega * t)
        a, w = self.amplitude, self.omega
        return self.Vy0 - a * s, -a * w * c, a * w * w * s

    def tile(self, reps: int) -> EnsembleCurrent:
        """The current of ``reps`` designs run side by side (cases repeated design by design)."""
        return EnsembleCurrent(
            *(np.tile(getattr(self, f), reps) for f in ("Vx", "Vy0", "amplitude", "omega"))
        )


@dataclass(frozen=True)
class Ensemble:
    """B cases: the current's arrays and the initial states (arrays of length B)."""

    current: EnsembleCurrent
    initial: dict[str, np.ndarray]
    seed: int
    ranges: EnsembleRanges

    @property
    def size(self) -> int:
        return int(self.current.Vx.size)

    def case_params(self, p: TableI, i: int) -> TableI:
        """TableI describing case i to the gain conditions: its Vx and start, and vy_amp = |Vy0| + A (a
        bound on |Vy|, so that the bounds of (47) that read vy_amp and vy_amp·vy_freq stay upper bounds)."""
        c = self.current
        return p.replace(
            Vx=float(c.Vx[i]),
            vy_amp=float(abs(c.Vy0[i]) + c.amplitude[i]),
            vy_freq=float(c.omega[i]),
            x0=float(self.initial["px"][i]),
            y0=float(self.initial["py"][i]),
            eta0_deg=math.degrees(float(self.initial["eta"][i])),
        )

    def to_dict(self) -> dict[str, Any]:
        c = self.current
        return {
            "seed": self.seed,
            "size": self.size,
            "ranges": self.ranges.to_dict(),
            "Vx": c.Vx.tolist(),
            "Vy0": c.Vy0.tolist(),
            "amplitude": c.amplitude.tolist(),
            "omega": c.omega.tolist(),
            **{k: v.tolist() for k, v in self.initial.items()},
        }


def sample_ensemble(
    size: int,
    *,
    seed: int = 0,
    ranges: EnsembleRanges | None = None,
    target: tuple[float, float] = (0.0, 0.0),
) -> Ensemble:
    """``size`` cases drawn uniformly from ``ranges`` with ``numpy.random.default_rng(seed)``."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ValueError(f"size must be an integer >= 1, got {size!r}")
    r = EnsembleRanges() if ranges is None else ranges
    rng = np.random.default_rng(seed)
    speed = rng.uniform(*r.speed, size=size)
    theta = np.radians(rng.uniform(*r.direction_deg, size=size))
    current = EnsembleCurrent(
        Vx=-speed * np.cos(theta),
        Vy0=speed * np.sin(theta),
        amplitude=rng.uniform(*r.amplitude, size=size),
        omega=rng.uniform(*r.omega, size=size),
    )
    eta = tuple(math.radians(d) for d in r.start_eta_deg)
    init = sample_initial_states(
        size,
        rng=rng,
        px=(target[0] + r.start_ex[0], target[0] + r.start_ex[1]),
        py=(target[1] + r.start_ey[0], target[1] + r.start_ey[1]),
        eta=eta,
    )
    return Ensemble(current, init, int(seed), r)
