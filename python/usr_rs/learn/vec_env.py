"""The adapter from :class:`~usr_rs.learn.currents.CurrentsVectorEnv` to stable-baselines3's ``VecEnv``.

What it changes, and only this:

- **autoreset**: gymnasium's vector env resets an ended column on the *next* step; SB3 expects the
  reset observation in the same step, with the last one in ``info["terminal_observation"]`` and
  ``info["TimeLimit.truncated"]`` on a truncation (so that PPO bootstraps the value there);
- **observation**: the entries of :data:`POLICY_OBS` only, each divided by its Box bound (values in
  [-1, 1]). They are the signals the high-fidelity env also provides (position error, heading error,
  body velocities, guidance speed, current) and the states of the gait generator the policy drives
  (λ̇, g2, φ̇0), so the same policy can be run in the coupled flow; the joint states φ, v_φ, the gait
  phase and the reference filter are left out;
- **terminal cost**: a terminated episode (left the region, guidance singular, non-finite) costs
  ``terminal_cost`` once more (:func:`terminal_cost`): without it, ending an episode would be the
  cheapest way to stop paying the running cost.

Rewards are the env's otherwise, so the adapter equals the vector env step for step
(``tests/test_learn.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usr_rs.envs.position_hold import PositionHoldConfig, observation_names
from usr_rs.learn import require_sb3
from usr_rs.learn.currents import CurrentsVectorEnv

require_sb3("the stable-baselines3 adapter (usr_rs.learn.vec_env)")

from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.vec_env import VecEnv  # noqa: E402

#: The observation entries the policy sees (names of :func:`usr_rs.envs.position_hold.observation_names`).
POLICY_OBS: tuple[str, ...] = (
    "ex",
    "ey",
    "sin_heading_error",
    "cos_heading_error",
    "vt",
    "vn",
    "r",
    "Vd",
    "Vx",
    "Vy",
    "dlambda",
    "g2_phi0",
    "dphi0",
)


def terminal_cost(config: PositionHoldConfig, gamma: float) -> float:
    """The discounted running cost of staying at the region's edge for ever, Σₖ γᵏ w_e region² Δt."""
    if not 0.0 < gamma < 1.0:
        raise ValueError(f"gamma must be in (0, 1), got {gamma!r}")
    return config.w_e * config.region**2 * config.control_dt / (1.0 - gamma)


def policy_obs_index(n_links: int) -> np.ndarray:
    """Positions of :data:`POLICY_OBS` in the env's observation."""
    names = observation_names(n_links)
    return np.array([names.index(k) for k in POLICY_OBS])


class SB3VecEnv(VecEnv):
    """``env`` as an SB3 ``VecEnv`` (module docstring); ``seed`` seeds the first reset (column i gets
    seed + i)."""

    def __init__(
        self, env: CurrentsVectorEnv, *, terminal_cost: float = 0.0, seed: int | None = None
    ) -> None:
        if not isinstance(env, CurrentsVectorEnv):
            raise TypeError(f"env must be a CurrentsVectorEnv, got {type(env).__name__}")
        if not terminal_cost >= 0.0:
            raise ValueError(f"terminal_cost must be >= 0, got {terminal_cost!r}")
        self.env, self.terminal_cost = env, float(terminal_cost)
        self.index = policy_obs_index(env.params.n_links)
        hi = env.single_observation_space.high[self.index].astype(np.float32)
        self.scale = hi
        lo = env.single_observation_space.low[self.index] / hi
        obs_space = spaces.Box(lo.astype(np.float32), np.ones_like(hi), dtype=np.float32)
        self.render_mode = None
        super().__init__(env.num_envs, obs_space, env.single_action_space)
        if seed is not None:
            self.seed(seed)
        self._actions: np.ndarray | None = None

    def policy_obs(self, obs: np.ndarray) -> np.ndarray:
        """The policy's observation of env observations (N, m): selected entries over their bounds."""
        return obs[:, self.index] / self.scale

    def reset(self) -> np.ndarray:
        seeds = None if self._seeds[0] is None else [int(s) for s in self._seeds]
        opts = self._options[0] or None
        obs, _ = self.env.reset(seed=seeds, options=opts)
        self._reset_seeds()
        self._reset_options()
        return self.policy_obs(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        done = terminated | truncated
        reward = reward.astype(np.float32)
        reward[terminated] -= self.terminal_cost
        last = self.policy_obs(obs)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(done)
        if ended.size:
            new = self.policy_obs(self.env.restart(ended))
            for j in ended:
                infos[j] = {
                    "terminal_observation": last[j].copy(),
                    "TimeLimit.truncated": bool(truncated[j] and not terminated[j]),
                    "status": info["status"][j],
                }
            last[ended] = new[ended]
        return last, reward, done, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
