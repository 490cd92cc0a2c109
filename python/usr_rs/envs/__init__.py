"""Gymnasium environments on the usr_rs models (optional extra: ``pip install usr_rs[gym]``).

Registered ids (importing this module registers them)::

    usr_rs/PositionHold-v0       hold position against a current, control-oriented model (10)
                                 (:class:`usr_rs.envs.position_hold.PositionHoldEnv`, docs/envs.md;
                                 vectorised natively: :class:`usr_rs.envs.vector.PositionHoldVectorEnv`)
    usr_rs/PositionHoldHifi-v0   the same in the 2-D Navier–Stokes flow (VPM + N-link MBS)
                                 (:class:`usr_rs.envs.position_hold_hifi.PositionHoldHifiEnv`)

    import gymnasium as gym
    import usr_rs.envs                                   # registers the ids
    env = gym.make("usr_rs/PositionHold-v0", render_mode="rgb_array")
    envs = gym.make_vec("usr_rs/PositionHold-v0", num_envs=256, vectorization_mode="vector_entry_point")
    # or without the import: gym.make("usr_rs.envs:usr_rs/PositionHold-v0")

The paper's controller as a baseline policy of the same action space: :mod:`usr_rs.envs.baseline`.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as e:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "usr_rs.envs needs gymnasium (the optional 'gym' extra): pip install 'usr_rs[gym]' "
        "or pip install 'gymnasium>=0.29'"
    ) from e

ENV_IDS = ("usr_rs/PositionHold-v0", "usr_rs/PositionHoldHifi-v0")
_ENTRY = {
    "usr_rs/PositionHold-v0": "usr_rs.envs.position_hold:PositionHoldEnv",
    "usr_rs/PositionHoldHifi-v0": "usr_rs.envs.position_hold_hifi:PositionHoldHifiEnv",
}

_VECTOR_ENTRY = {"usr_rs/PositionHold-v0": "usr_rs.envs.vector:PositionHoldVectorEnv"}

for _id in ENV_IDS:
    if _id not in gymnasium.registry:
        # episodes are truncated by the env itself after config.duration simulated seconds
        gymnasium.register(id=_id, entry_point=_ENTRY[_id], vector_entry_point=_VECTOR_ENTRY.get(_id),
                           max_episode_steps=None)  # fmt: skip

from usr_rs.envs.position_hold import PositionHoldConfig, PositionHoldEnv  # noqa: E402
from usr_rs.envs.position_hold_hifi import HifiEnvConfig, PaperHifiPolicy, PositionHoldHifiEnv  # noqa: E402

__all__ = ["ENV_IDS", "HifiEnvConfig", "PaperHifiPolicy", "PositionHoldConfig", "PositionHoldEnv",
           "PositionHoldHifiEnv"]  # fmt: skip
