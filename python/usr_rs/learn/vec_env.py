"""The adapter from :class:`~usr_rs.learn.currents.CurrentsVectorEnv` to stable-baselines3's ``VecEnv``.

What it changes, and only this:

- **action**: the policy chooses what the paper's outer loops compute and what
  ``PositionHoldHifi-v0``'s action is — a gait frequency λ̇* = λ̇max (a[0] + 1)/2 and a turning offset
  g2* = φ0,max a[1] — and :class:`CommandLaw` turns them into ``PositionHold-v0``'s (uλ, uφ) at the
  start of each step: λ̈ = Kλ,2 (λ̇* − λ̇) (the gait-frequency loop of (19)) and a critically damped
  φ̈0 = ω² (φ0* − φ0) − 2ω φ̇0 towards φ0* = φ0,max artanh(a[1]) (g2(φ0*) = g2*). A policy that
  chose (uλ, uφ) itself would have to stabilise two integrators, one of them behind the saturation
  of g2, before it could learn to swim;

- **autoreset**: gymnasium's vector env resets an ended column on the *next* step; SB3 expects the
  reset observation in the same step, with the last one in ``info["terminal_observation"]`` and
  ``info["TimeLimit.truncated"]`` on a truncation (so that PPO bootstraps the value there);
- **observation**: the entries of :data:`POLICY_OBS` only, each divided by its Box bound (values in
  [-1, 1]). They are the signals the high-fidelity env also provides (position error, heading error,
  body velocities, guidance speed, current) and the states of the gait generator the policy drives
  (λ̇, g2), so the same policy can be run in the coupled flow; the joint states φ, v_φ, the gait
  phase, φ̇0 and the reference filter are left out;
- **terminal cost**: a terminated episode (left the region, guidance singular, non-finite) costs
  ``terminal_cost`` once more (:func:`terminal_cost`): without it, ending an episode would be the
  cheapest way to stop paying the running cost.

Rewards are the env's otherwise, so the adapter equals the vector env stepped with
:meth:`CommandLaw.env_action`, step for step (``tests/test_learn.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from usr_rs.envs.position_hold import PositionHoldConfig, observation_names
from usr_rs.learn import require_sb3
from usr_rs.learn.currents import CurrentsVectorEnv
from usr_rs.params.base import Params, param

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
)


#: |a[1]| is kept below this before artanh (φ0* ≤ 2.65 φ0,max: g2 within 1 % of its bound).
_A1_MAX = 0.99


@dataclass(frozen=True)
class CommandLaw(Params):
    """The policy's (λ̇*, g2*) as ``PositionHold-v0``'s (uλ, uφ) (module docstring); ``None``: the
    default of the parameter sets (TableII's λ̇max, TableI's Kλ,2)."""

    lam_dot_max: float | None = param(None, "rad/s", "gait frequency of a[0] = 1", gt=0.0)
    k_lambda: float | None = param(None, "1/s", "gain of λ̈ = Kλ (λ̇* − λ̇)", gt=0.0)
    omega_phi0: float = param(3.0, "rad/s", "bandwidth of the critically damped φ0 loop", gt=0.0)

    def resolved(self, params: Any) -> CommandLaw:
        """With the ``None`` fields taken from the parameter sets (``params``: the env's TableI)."""
        from usr_rs.params import TableIIWeakCurrent

        lam = TableIIWeakCurrent().lam_dot_max if self.lam_dot_max is None else self.lam_dot_max
        k = params.k_lambda2 if self.k_lambda is None else self.k_lambda
        return self.replace(lam_dot_max=lam, k_lambda=k)

    def env_action(self, env: CurrentsVectorEnv, a: np.ndarray) -> np.ndarray:
        """``PositionHold-v0``'s actions (N, 2) for the policy's ``a`` (N, 2) at ``env``'s state."""
        n, X, p = env.n, env.X, env.params
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        dlam_target = self.lam_dot_max * (a[:, 0] + 1.0) / 2.0
        phi0_target = p.phi0_max * np.arctanh(np.clip(a[:, 1], -_A1_MAX, _A1_MAX))
        w = self.omega_phi0
        ulam = self.k_lambda * (dlam_target - X[2 * n + 7])
        uphi = w * w * (phi0_target - X[2 * n + 8]) - 2.0 * w * X[2 * n + 9]
        return np.clip(np.stack([ulam, uphi], axis=1) / env.action_scale, -1.0, 1.0)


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
        self,
        env: CurrentsVectorEnv,
        *,
        terminal_cost: float = 0.0,
        seed: int | None = None,
        law: CommandLaw | None = None,
    ) -> None:
        if not isinstance(env, CurrentsVectorEnv):
            raise TypeError(f"env must be a CurrentsVectorEnv, got {type(env).__name__}")
        if not terminal_cost >= 0.0:
            raise ValueError(f"terminal_cost must be >= 0, got {terminal_cost!r}")
        self.env, self.terminal_cost = env, float(terminal_cost)
        self.law = (CommandLaw() if law is None else law).resolved(env.params)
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
        self._actions = self.law.env_action(self.env, actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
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
