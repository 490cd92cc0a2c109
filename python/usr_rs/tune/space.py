"""The design space: the TableI fields the tuner may change, their bounds, the map x ∈ [0, 1]^d ↔ TableI.

Every variable is searched on a logarithmic scale between its bounds (the gains span decades, and a
gain's effect is relative): ``value = lo·(hi/lo)^x``. The optimiser works on x, so all coordinates
have the same scale and the bounds are the unit box.

Defaults (:data:`VARIABLES`) are the controller's free gains of Sec. III–IV and the two design choices
that set the energy budget: the gait amplitude α of (12) and the Vd saturation bound ``vd_max``
(Sec. VIII-A), which is also the bound Vm of Vd in conditions (36) and Q(β). The model coefficients
(λ1, λ2, ct, cn, cp, m) describe the robot and are not design variables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from usr_rs.params import TableI


@dataclass(frozen=True)
class Variable:
    """One design variable: a TableI field searched log-uniformly in [lo, hi] (its unit is TableI's)."""

    name: str
    lo: float
    hi: float

    def __post_init__(self) -> None:
        names = {f.name for f in TableI.flat_fields()}
        if self.name not in names:
            raise ValueError(f"design variable {self.name!r} is not a TableI field")
        if not (math.isfinite(self.lo) and math.isfinite(self.hi) and 0 < self.lo < self.hi):
            raise ValueError(
                f"bounds of {self.name} must satisfy 0 < lo < hi (finite), got ({self.lo!r}, {self.hi!r})"
            )

    def value(self, x: float) -> float:
        return self.lo * (self.hi / self.lo) ** float(np.clip(x, 0.0, 1.0))

    def coordinate(self, value: float) -> float:
        return math.log(value / self.lo) / math.log(self.hi / self.lo)


#: Default design variables and bounds (TableI's value lies inside each range).
VARIABLES: tuple[Variable, ...] = (
    Variable("k", 0.02, 0.3),  # guidance gain (24) [1/s]
    Variable("k_R", 0.2, 30.0),  # attitude gains (30)
    Variable("K1", 0.2, 30.0),
    Variable("K2", 0.2, 60.0),
    Variable("K3", 0.2, 30.0),
    Variable("k_phi1", 1.0, 30.0),  # joint controller (13)
    Variable("k_phi2", 1.0, 60.0),
    Variable("k_lambda1", 0.3, 10.0),  # velocity controller (17), (19): the gait-frequency loop
    Variable("k_lambda2", 0.3, 10.0),
    Variable("alpha", 0.03, 0.1),  # gait amplitude α of (12) [m]
    Variable("vd_max", 0.03, 0.3),  # Vd saturation = Vm of (36), Q(β) [m/s]
)


@dataclass(frozen=True)
class DesignSpace:
    """The variables searched and the base parameters every design starts from."""

    variables: tuple[Variable, ...] = VARIABLES
    base: TableI = TableI()

    def __post_init__(self) -> None:
        if not self.variables:
            raise ValueError("variables must name at least one design variable")
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ValueError(f"variables must be distinct, got {names}")
        if not isinstance(self.base, TableI):
            raise TypeError(f"base must be a TableI, got {type(self.base).__name__}")

    @property
    def names(self) -> list[str]:
        return [v.name for v in self.variables]

    @property
    def dim(self) -> int:
        return len(self.variables)

    def values(self, x: Sequence[float]) -> dict[str, float]:
        """The TableI field values of a point x of the unit box."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dim,):
            raise ValueError(f"x must have shape ({self.dim},), got {x.shape}")
        return {v.name: v.value(xi) for v, xi in zip(self.variables, x, strict=True)}

    def params(self, x: Sequence[float]) -> TableI:
        return self.base.replace(**self.values(x))

    def coordinates(self, p: TableI | Mapping[str, float]) -> np.ndarray:
        """x of a parameter set (clipped into the box: a value outside the bounds maps to the edge)."""
        get = p.get if isinstance(p, Mapping) else lambda n: getattr(p, n)
        return np.clip([v.coordinate(get(v.name)) for v in self.variables], 0.0, 1.0)

    def restrict(self, names: Sequence[str]) -> DesignSpace:
        """The same space with only the variables ``names`` (in that order)."""
        known = {v.name: v for v in self.variables}
        bad = [n for n in names if n not in known]
        if bad:
            raise ValueError(f"unknown design variable(s) {bad}; valid: {', '.join(known)}")
        return DesignSpace(tuple(known[n] for n in names), self.base)
