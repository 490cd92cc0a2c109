"""A learned station-keeping policy beside the paper's controller and the tuned gains.

- :mod:`~usr_rs.learn.currents`: ``PositionHold-v0``'s native vector env with one current per column
  (drawn from the tuning ensemble's ranges at every reset, or a fixed ensemble);
- :mod:`~usr_rs.learn.vec_env`: the adapter to stable-baselines3's ``VecEnv`` (same-step autoreset,
  the observation the policy sees, the terminal cost);
- :mod:`~usr_rs.learn.train`: PPO on one core, seeded (``usr-rs learn train``);
- :mod:`~usr_rs.learn.evaluate`: the policy on the tuner's ensemble, with the tuner's metrics, and one
  coupled run in ``PositionHoldHifi-v0`` (``usr-rs learn evaluate``).

Optional extra: ``pip install 'usr_rs[rl]'`` (stable-baselines3, torch); without it the modules that
need it raise :class:`usr_rs.extras.MissingExtra`. A learned policy carries no UPAS certificate: the
conditions of ``check_gains`` are statements about the paper's controller.
"""

from __future__ import annotations

from typing import Any

from usr_rs.extras import MissingExtra, missing


def require_sb3(feature: str) -> Any:
    """The ``stable_baselines3`` module, or :class:`MissingExtra` naming the ``rl`` extra."""
    try:
        import stable_baselines3
        import torch  # noqa: F401
    except ImportError as e:
        raise missing(feature, "stable-baselines3 and torch", "rl") from e
    return stable_baselines3


__all__ = ["MissingExtra", "require_sb3"]
