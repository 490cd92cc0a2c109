"""The paper's controller as a policy of ``usr_rs/PositionHold-v0``, and the episode loop.

The environment keeps the paper's inner loops (gait generator, joint controller (13), reference
filter on rd); its action is the pair of virtual inputs (uλ, uφ), scaled to [-1, 1]. The baseline
evaluates the paper's velocity controller (19) and attitude controller (30) — the very functions
:class:`usr_rs.ideal.ClosedLoop` uses — at the state the step starts from::

    env = gym.make("usr_rs/PositionHold-v0")
    policy = PaperControllerPolicy(env)
    ep = run_episode(env, policy, seed=0)      # arrays: t, obs, action, reward, ex, ey, power...

It is a state-feedback policy of the *full* closed-loop state (``info["state"]``): the backstepping
laws need φ, v_φ, λ, λ̇, φ0, φ̇0 and the filter states, not only the observation. With the zero-order
hold over ``control_dt`` it reproduces :func:`usr_rs.ideal.simulate` up to the hold error
(docs/envs.md gives the measured difference).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usr_rs.ideal import ClosedLoop


class PaperControllerPolicy:
    """a = (uλ, uφ)(X, t) / (u_lambda_max, u_phi_max) of the paper's controller, clipped to [-1, 1].

    ``clipped`` counts the calls where a command exceeded the action scale (then the baseline is no
    longer the paper's controller; widen ``u_lambda_max``/``u_phi_max``).
    """

    def __init__(self, env: Any) -> None:
        base = env.unwrapped
        self.scale = np.asarray(base.action_scale, dtype=float)
        self.loop = ClosedLoop(base.params, base.current)
        self.clipped = 0
        n = base.n
        self._i_ulam, self._i_uphi = 2 * n + 7, 2 * n + 9

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        X = np.asarray(info["state"], dtype=float)[:, None]
        with np.errstate(all="ignore"):
            dX = self.loop(X, float(info["t"]))  # the closed loop's Ẋ holds λ̈ = uλ and φ̈0 = uφ
        a = np.array([dX[self._i_ulam, 0], dX[self._i_uphi, 0]]) / self.scale
        if not np.all(np.isfinite(a)):
            raise ValueError(f"the paper's controller is singular at t = {info['t']:.3f} s (commands {a})")
        if np.any(np.abs(a) > 1.0):
            self.clipped += 1
        return np.clip(a, -1.0, 1.0).astype(np.float32)


def run_episode(
    env: Any,
    policy: Any,
    *,
    seed: int | None = None,
    options: dict[str, Any] | None = None,
    max_steps: int | None = None,
) -> dict[str, np.ndarray]:
    """Run one episode with ``action = policy(obs, info)``; returns the recorded arrays.

    Keys: ``t`` (T+1,), ``obs`` (T+1, n_obs), ``action`` (T, 2), ``reward`` (T,), ``ex``, ``ey``
    (T+1,) position error (44) (unclipped, float64), ``power``, ``power_pos`` (T,) mean P, P⁺
    over each step [W],
    ``terminated``, ``truncated`` (bool), ``status`` (str) of the last step.
    """
    obs, info = env.reset(seed=seed, options=options)
    t, O, A, R, P, Pp = [info["t"]], [obs], [], [], [], []
    ex, ey = [info["ex"]], [info["ey"]]
    terminated = truncated = False
    status = "ok"
    k = 0
    while not (terminated or truncated) and (max_steps is None or k < max_steps):
        a = policy(obs, info)
        obs, r, terminated, truncated, info = env.step(a)
        t.append(info["t"])
        O.append(obs)
        ex.append(info["ex"])
        ey.append(info["ey"])
        A.append(a)
        R.append(r)
        P.append(info["power"])
        Pp.append(info["power_pos"])
        status = info["status"]
        k += 1
    O_ = np.asarray(O)
    return {
        "t": np.asarray(t), "obs": O_, "action": np.asarray(A).reshape(-1, 2), "reward": np.asarray(R),
        "ex": np.asarray(ex), "ey": np.asarray(ey), "power": np.asarray(P),
        "power_pos": np.asarray(Pp), "terminated": np.bool_(terminated), "truncated": np.bool_(truncated),
        "status": np.str_(status),
    }  # fmt: skip
