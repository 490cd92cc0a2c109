"""``PositionHold-v0``'s vector env with one current per column.

Column i has its own :class:`usr_rs.tune.ensemble.EnsembleCurrent` entry (Vx = -|V| cos θ,
Vy(t) = |V| sin θ - A sin(ω t)). Either the currents are drawn at every reset of a column from
:class:`~usr_rs.tune.ensemble.EnsembleRanges`, with the column's own generator (training: every
episode meets a new current, and its start is drawn from the same ranges), or they are a fixed
ensemble's (evaluation: the tuner's cases, started with ``reset(options={"initial_state":
ensemble.initial})``). Everything else is :class:`usr_rs.envs.vector.PositionHoldVectorEnv`'s.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usr_rs.envs.position_hold import PositionHoldConfig
from usr_rs.envs.vector import PositionHoldVectorEnv
from usr_rs.params.ideal import TableI
from usr_rs.tune.ensemble import Ensemble, EnsembleCurrent, EnsembleRanges


class CurrentsVectorEnv(PositionHoldVectorEnv):
    """N robots of ``PositionHold-v0``, each in its own current (module docstring).

    Args:
        num_envs: N >= 1 (with ``ensemble``: its size, or None).
        ranges: draw each column's current and start from these ranges at its every reset.
        ensemble: fixed currents, case i in column i (give exactly one of ``ranges`` and ``ensemble``).
        params, config, **overrides: as for :class:`PositionHoldVectorEnv`.
    """

    def __init__(
        self,
        num_envs: int | None = None,
        *,
        ranges: EnsembleRanges | None = None,
        ensemble: Ensemble | None = None,
        params: TableI | None = None,
        config: PositionHoldConfig | None = None,
        **overrides: Any,
    ) -> None:
        if (ranges is None) == (ensemble is None):
            raise ValueError("give exactly one of ranges= (drawn currents) and ensemble= (fixed currents)")
        if ensemble is not None:
            if num_envs is not None and num_envs != ensemble.size:
                raise ValueError(f"num_envs must be the ensemble's size {ensemble.size}, got {num_envs!r}")
            num_envs = ensemble.size
        elif ranges is not None:
            overrides = {
                "start_ex": ranges.start_ex,
                "start_ey": ranges.start_ey,
                "start_eta_deg": ranges.start_eta_deg,
                **overrides,
            }
        super().__init__(num_envs, params, config, **overrides)
        self.ranges = ranges
        N = self.num_envs
        if ensemble is not None:
            c = ensemble.current
            self.current = EnsembleCurrent(*(np.array(getattr(c, f), dtype=float) for f in _FIELDS))
        else:
            self.current = EnsembleCurrent(*(np.zeros(N) for _ in _FIELDS))

    def _draw_currents(self, i: np.ndarray) -> None:
        r, c = self.ranges, self.current
        for j in i:
            g = self._rngs[j]
            speed, theta = g.uniform(*r.speed), math.radians(g.uniform(*r.direction_deg))
            c.Vx[j], c.Vy0[j] = -speed * math.cos(theta), speed * math.sin(theta)
            c.amplitude[j], c.omega[j] = g.uniform(*r.amplitude), g.uniform(*r.omega)

    def _start(self, i: np.ndarray, init: dict[str, Any] | None) -> None:
        if self.ranges is not None:
            self._draw_currents(i)
        # the start's reference filter reads the current: give it the columns' own
        full = self.current
        self.current = EnsembleCurrent(*(getattr(full, f)[i] for f in _FIELDS))
        try:
            super()._start(i, init)
        finally:
            self.current = full

    def restart(self, i: np.ndarray) -> np.ndarray:
        """Start the columns ``i`` again now (a same-step autoreset); returns every column's observation."""
        self._start(i, None)
        self._autoreset[i] = False
        return self._observe(self._signals())


_FIELDS = ("Vx", "Vy0", "amplitude", "omega")
