"""Stability tooling for the UPAS results of the paper (Sec. V, App. D).

- :mod:`usr_rs.stability.conditions` -- gain conditions (33)-(48), (112)-(120): :func:`check_gains`
- :mod:`usr_rs.stability.lyapunov`   -- V1..V5 of the proofs along a trajectory: :func:`lyapunov`
- :mod:`usr_rs.stability.bounds`     -- lim sup over tail windows (from :mod:`usr_rs.trajectory`), time
  outside a ball, (23), (47)
- :mod:`usr_rs.stability.roa`        -- Monte-Carlo region of attraction: :func:`usr_rs.stability.roa.sample`
- :mod:`usr_rs.stability.gait`       -- gait coefficients Xλ, X̃φ, ᾱ bounded over the gait phase
- :mod:`usr_rs.stability.inputs`     -- what the conditions read from a TableI or a TableII, one set of names
- :mod:`usr_rs.stability.cli`        -- ``usr-rs check-gains`` and ``usr-rs roa``
"""

from usr_rs.stability import roa
from usr_rs.stability.bounds import tail_effect, time_outside_ball, ultimate_bound
from usr_rs.stability.conditions import Condition, GainReport, check_gains
from usr_rs.stability.lyapunov import lyapunov

__all__ = [
    "Condition",
    "GainReport",
    "check_gains",
    "lyapunov",
    "roa",
    "tail_effect",
    "time_outside_ball",
    "ultimate_bound",
]
