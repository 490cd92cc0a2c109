"""A trained policy on the tuner's ensemble (model (10)) and in one coupled run (``PositionHoldHifi-v0``).

Ensemble: the B cases of :func:`usr_rs.tune.ensemble.sample_ensemble` (the tuner's held-out cases:
``seed = ensemble_seed + 1``), one column each of :class:`~usr_rs.learn.currents.CurrentsVectorEnv`,
started from the ensemble's initial states, the deterministic policy for ``duration`` s. The run is
recorded every ``record_dt`` (the joint forces u of (13) and the joint rates v_φ at the state, under the
action held from that instant) as an :class:`usr_rs.ideal.IdealRun`, and its metrics are the tuner's
(:func:`usr_rs.tune.cost.run_metrics`): mean P⁺, P⁺ on station and in transit, the tail max |ey|. A
case that terminates is a failed case (status 1; its samples after the end are nan).

Coupled flow: the policy's action is what ``PositionHoldHifi-v0``'s action is — the gait frequency λ̇*
and the turning offset g2* as fractions of their bounds (:class:`usr_rs.learn.vec_env.CommandLaw`) —
so :class:`HifiTransfer` passes it on, held for the training's ``control_dt``. It reads the signals of
:data:`usr_rs.learn.vec_env.POLICY_OBS` from the hi-fi controller (position point (44), heading error
to the guidance heading, the filtered body velocities, Vd, λ̇, and g2 as the same fraction of
TableII's φ0,max that the model's g2 is of TableI's).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs import ideal
from usr_rs.learn import require_sb3
from usr_rs.learn.currents import CurrentsVectorEnv
from usr_rs.learn.vec_env import POLICY_OBS, SB3VecEnv
from usr_rs.params.ideal import TableI
from usr_rs.tune.cost import run_metrics
from usr_rs.tune.ensemble import Ensemble


def load_policy(path: str | Path) -> Any:
    """The PPO policy saved by :func:`usr_rs.learn.train.train` (an SB3 zip), on the CPU."""
    sb3 = require_sb3("loading a learned policy")
    return sb3.PPO.load(str(path), device="cpu")


def _record(env: CurrentsVectorEnv, a: np.ndarray, rec: dict[str, list], alive: np.ndarray) -> None:
    """Append the signals of every column at its state under the held env action ``a`` (N, 2)."""
    n, X = env.n, env.X
    u_cmd = np.clip(a, -1.0, 1.0) * env.action_scale
    scratch = np.zeros_like(X)
    u = env._inner_loops(X, np.ascontiguousarray(u_cmd[:, 0]), np.ascontiguousarray(u_cmd[:, 1]), scratch)
    ex, ey = env._signals()[:2]
    dead = ~alive
    for key, v in (("ex", ex), ("ey", ey), ("px", X[2 * n + 1]), ("py", X[2 * n + 2])):
        v = np.array(v, dtype=float)
        v[dead] = np.nan
        rec[key].append(v)
    for key, v in (("u", u.T), ("vphi", X[n : 2 * n].T)):
        v = np.array(v, dtype=float)
        v[dead] = np.nan
        rec[key].append(v)


def rollout_ensemble(
    model: Any,
    ensemble: Ensemble,
    *,
    duration: float = 100.0,
    control_dt: float = 0.05,
    record_dt: float = 0.1,
    params: TableI | None = None,
) -> ideal.IdealRun:
    """The deterministic policy on every case of ``ensemble`` (module docstring), recorded as a run."""
    ratio = record_dt / control_dt
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"record_dt must be a multiple of control_dt = {control_dt:g} s, got {record_dt!r}")
    env = CurrentsVectorEnv(ensemble=ensemble, params=params, control_dt=control_dt, duration=duration)
    adapter = SB3VecEnv(env)
    obs, _ = env.reset(options={"initial_state": ensemble.initial})
    B, every = env.num_envs, round(ratio)
    alive, fail_time = np.ones(B, dtype=bool), np.full(B, np.nan)
    rec: dict[str, list] = {k: [] for k in ("ex", "ey", "px", "py", "u", "vphi")}
    t: list[float] = []
    k, steps = 0, round(duration / control_dt)
    a = np.zeros((B, 2))
    while True:
        if k < steps:
            a = adapter.law.env_action(env, model.predict(adapter.policy_obs(obs), deterministic=True)[0])
        if k % every == 0:
            t.append(k * control_dt)
            _record(env, a, rec, alive)
        if k == steps:
            break
        obs, _, terminated, _, _ = env.step(a)
        k += 1
        ended = alive & terminated
        fail_time[ended] = k * control_dt
        alive &= ~terminated
    p = env.params
    return ideal.IdealRun(
        params=[p] * B,
        t=np.array(t),
        arrays={key: np.stack(v, axis=1) for key, v in rec.items()},
        status=np.where(alive, 0, 1),
        reason=["" if ok else "terminated" for ok in alive],
        fail_time=fail_time,
        final_state=env.X.T.copy(),
    )


def evaluate_ensemble(model: Any, ensemble: Ensemble, *, tail: float = 30.0, **kwargs: Any) -> dict[str, Any]:
    """The tuner's metrics (:func:`usr_rs.tune.cost.run_metrics`) of :func:`rollout_ensemble`."""
    return run_metrics(rollout_ensemble(model, ensemble, **kwargs), tail)


class HifiTransfer:
    """The policy as a policy of ``PositionHoldHifi-v0`` (module docstring).

    Args:
        model: the trained policy.
        env: the hi-fi env.
        control_dt: the policy's decision period [s] (its training hold; a multiple of the env's step).
        params: the Table I of training (its φ0,max and the observation bounds).
    """

    def __init__(
        self, model: Any, env: Any, *, control_dt: float = 0.05, params: TableI | None = None
    ) -> None:
        from usr_rs.envs.position_hold import PositionHoldEnv, observation_names

        self.model, self.env = model, env.unwrapped
        ideal_env = PositionHoldEnv(params, control_dt=control_dt)
        self.phi0_max = ideal_env.params.phi0_max
        names = observation_names(ideal_env.params.n_links)
        hi = ideal_env.observation_space.high
        self.obs_scale = np.array([hi[names.index(k)] for k in POLICY_OBS], dtype=np.float32)
        step = self.env.params.control_dt * self.env.config.action_repeat
        ratio = control_dt / step
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f"control_dt must be a multiple of the env step {step:g} s, got {control_dt!r}")
        self.every = round(ratio)
        self._k, self._a = 0, np.zeros(2, dtype=np.float32)

    def observation(self) -> np.ndarray:
        """:data:`POLICY_OBS` from the hi-fi controller's signals; g2 as the same fraction of its bound."""
        s, cur = self.env._signals, self.env.ctl.current
        de = s["eta"] - s["eta_d"]
        vals = {
            "ex": s["ex"], "ey": s["ey"], "sin_heading_error": math.sin(de),
            "cos_heading_error": math.cos(de), "vt": s["vt"], "vn": s["vn"], "r": s["r"], "Vd": s["Vd"],
            "Vx": cur.Vx, "Vy": cur.vy(self.env.sim.t)[0], "dlambda": s["lambda_dot"],
            "g2_phi0": s["g2"] / self.env.g2_max * self.phi0_max,
        }  # fmt: skip
        o = np.array([vals[k] for k in POLICY_OBS], dtype=np.float32) / self.obs_scale
        return np.clip(o, -1.0, 1.0)

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The policy's (λ̇*, g2*) action, a new one every ``control_dt``: the hi-fi env's action too."""
        if self._k % self.every == 0:
            a, _ = self.model.predict(self.observation()[None], deterministic=True)
            self._a = np.clip(a[0], -1.0, 1.0).astype(np.float32)
        self._k += 1
        return self._a
