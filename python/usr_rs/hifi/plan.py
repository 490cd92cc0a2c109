"""The plan of a high-fidelity run: its check before the run and the times of its side events.

The check is the table's (:meth:`~usr_rs.params.hifi.TableII.check_run_plan`, with the work budget
of :mod:`usr_rs.params.budget`): :func:`check_plan` applies the run's own checkpoint and frame
intervals to the parameters, so that one check sees them. :func:`plan_warnings` lists what runs
but not as literally asked.

Side events (checkpoints, field dumps, animation frames, vorticity snapshots) happen at the end of
the control period that reaches their time: :class:`Every` (the multiples of an interval) and
:class:`At` (given times), both with the one tolerance :data:`TIME_TOL`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from usr_rs.params.hifi import TableII

#: Tolerance [s] of every comparison of the simulated time with an event's time (absorbs the
#: rounding of the landed time; far below any control period).
TIME_TOL = 1e-9


def check_plan(p: TableII, *, checkpoint_every: float | None, frame_every: float | None,
               dump_every: float | None, has_out_dir: bool) -> None:  # fmt: skip
    """The table's plan check of ``p`` with the run's checkpoint and frame intervals in place of its
    own (``ValueError`` naming the parameter); ``dump_every`` is a finite interval or None."""
    for name, v in (("dump_every", dump_every), ("frame_every", frame_every)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0 s or None, got {v!r}")
    if frame_every is not None and not has_out_dir:
        raise ValueError(f"frame_every needs out_dir (frames are files), got frame_every = {frame_every!r}")
    changes = {"checkpoint_every": checkpoint_every, "animation_every": frame_every}
    changes = {k: v for k, v in changes.items() if getattr(p, k) != v}
    if changes:
        p.replace(**changes)  # validates: the table's plan check with the run's intervals


def plan_warnings(p: TableII, snapshot_times: Iterable[float] = ()) -> list[str]:
    """Plans that run but not as literally asked: a duration that is not a multiple of
    ``control_dt``, snapshot times outside the run."""
    warnings = []
    n_ctrl = round(p.duration / p.control_dt)
    t_end = n_ctrl * p.control_dt
    if not math.isclose(t_end, p.duration, rel_tol=1e-9, abs_tol=1e-12):
        warnings.append(
            f"duration = {p.duration:g} s is not a multiple of control_dt = {p.control_dt:g} s: "
            f"the run ends at t = {t_end:g} s ({n_ctrl} control periods)"
        )
    late = [ts for ts in snapshot_times if not (math.isfinite(ts) and 0.0 < ts <= t_end + TIME_TOL)]
    if late:
        warnings.append(f"snapshot times {late} lie outside the run (0, {t_end:g}] s and are not taken")
    return warnings


class Every:
    """The multiples n·``interval`` after ``t0`` (none for ``interval = None``)."""

    def __init__(self, interval: float | None, t0: float) -> None:
        self.interval = interval
        self.n = self._after(t0) if interval else 0

    def _after(self, t: float) -> int:
        return math.floor((t + TIME_TOL) / self.interval) + 1  # type: ignore[operator]

    def due(self, t: float) -> int | None:
        """The index n of the event reached at ``t`` (then the next one is the first after ``t``)."""
        if not self.interval or t < self.n * self.interval - TIME_TOL:
            return None
        n, self.n = self.n, self._after(t)
        return n


class At:
    """The given ``times`` after ``t0``, but those already in ``taken``."""

    def __init__(self, times: Iterable[float], t0: float, taken: Iterable[float] = ()) -> None:
        done = list(taken)
        self.pending = sorted(
            ts for ts in times if ts > t0 + TIME_TOL and not any(abs(ts - u) < TIME_TOL for u in done)
        )

    def due(self, t: float) -> bool:
        """Whether the next time is reached at ``t`` (one per call: one per control period)."""
        if self.pending and t >= self.pending[0] - TIME_TOL:
            self.pending.pop(0)
            return True
        return False
