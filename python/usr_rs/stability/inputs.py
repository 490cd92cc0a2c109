"""The one place that knows how the two parameter tables name what the stability conditions read.

Sec. V checks the ideal loop (30) with :class:`~usr_rs.params.TableI` (prismatic joints in metres, one
guidance gain k, attitude gain K1); App. D checks the implementation-adjusted loop (109) with
:class:`~usr_rs.params.TableII` (revolute joints in degrees, gains kx, ky, heading-rate gain K1 of
(109), App. D's Kθ).
:func:`loop_inputs` maps either to :class:`LoopInputs`; the conditions use nothing else to tell them
apart (docs/stability.md §2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from usr_rs.params import TableI, TableII


@dataclass(frozen=True)
class LoopInputs:
    """Condition inputs under one set of names (angles in rad, joint quantities in the joints' units)."""

    hifi: bool  # App. D loop (TableII) rather than the Sec. V loop (TableI)
    kx: float  # guidance gains of (24): ux = -kx ex, uy = -ky ey
    ky: float
    K_heading: float  # K1 of (30) or of (109) (App. D's Kθ): a = λ1 + K1, a′ = λ1 + Kθ
    alpha: float  # gait amplitude α (m or rad)
    phi0_max: float  # turning-offset bound φ0,max (m or rad)
    delta: float  # phase shift δ [rad]

    @property
    def model(self) -> str:
        return "App. D implementation-adjusted loop (109)" if self.hifi else "Sec. V ideal loop (30)"

    def a(self, lambda1: float) -> float:
        """a = λ1 + K1 (Sec. V) or a′ = λ1 + Kθ (App. D)."""
        return lambda1 + self.K_heading


def loop_inputs(params: TableI | TableII) -> LoopInputs:
    """:class:`LoopInputs` of a TableI or TableII (or a subclass); ``TypeError`` for anything else."""
    if isinstance(params, TableII):  # revolute joints: angles in degrees
        g = params.gait
        gait = (math.radians(g.alpha_deg), math.radians(g.phi0_max_deg))
    elif isinstance(params, TableI):  # prismatic joints: lengths in metres
        g = params.gait
        gait = (g.alpha, g.phi0_max)
    else:
        raise TypeError(f"params must be a TableI or a TableII, got {type(params).__name__}")
    k = params.gains
    return LoopInputs(isinstance(params, TableII), k.kx, k.ky, k.K1, *gait, delta=math.radians(g.delta_deg))


def params_from_dict(d: dict[str, Any]) -> TableI | TableII:
    """The table a saved parameter dict (``params.json``) belongs to: TableII if its gait is in degrees."""
    cls = TableII if "alpha_deg" in d else TableI
    names = {f.name for f in (*cls.flat_fields(), *cls.derived_fields())}
    return cls.from_dict({k: v for k, v in d.items() if k in names})
