"""A trained policy on the tuner's ensemble (model (10)) and in one coupled run (``PositionHoldHifi-v0``).

Ensemble: the B cases of :func:`usr_rs.tune.ensemble.sample_ensemble` (the tuner's held-out cases:
``seed = ensemble_seed + 1``), one column each of :class:`~usr_rs.learn.currents.CurrentsVectorEnv`,
started from the ensemble's initial states, the deterministic policy for ``duration`` s. The run is
recorded every ``record_dt`` (the joint forces u of (13) and the joint rates v_φ at the state, under the
action held from that instant) as an :class:`usr_rs.ideal.IdealRun`, and its metrics are the tuner's
(:func:`usr_rs.tune.cost.run_metrics`): mean P⁺, P⁺ on station and in transit, the tail max |ey|. A
case that terminates is a failed case (status 1; its samples after the end are nan).

Coupled flow: the policy was trained on model (10), whose action is (uλ, uφ) = (λ̈, φ̈0);
``PositionHoldHifi-v0``'s action is the gait frequency λ̇ and the turning command g2 themselves.
:class:`HifiTransfer` integrates the policy's commands with the gait generator of the ideal env
(λ̇ += uλ Δt, φ0 += φ̇0 Δt, φ̇0 += uφ Δt) and sends λ̇ and g2 as a fraction of its bound
(g2 = φ0,max tanh(φ0/φ0,max) of Table I → the same fraction of Table II's φ0,max); it reads the signals
of :data:`usr_rs.learn.vec_env.POLICY_OBS` from the hi-fi controller's measurements (position point,
heading error to the guidance heading, filtered body velocities, Vd) and its own generator states.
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
    """Append the signals of every column at its state under the held action ``a`` (N, 2)."""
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
        a, _ = model.predict(adapter.policy_obs(obs), deterministic=True) if k < steps else (a, None)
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
        env: the hi-fi env (its ``params`` give λ̇max and φ0,max).
        control_dt: the policy's decision period [s] (its training hold; a multiple of the env's step).
        params: the Table I of training (its φ0,max and the action scales of ``PositionHold-v0``).
    """

    def __init__(
        self, model: Any, env: Any, *, control_dt: float = 0.05, params: TableI | None = None
    ) -> None:
        from usr_rs.envs.position_hold import PositionHoldEnv

        self.model, self.env = model, env.unwrapped
        ideal_env = PositionHoldEnv(params, control_dt=control_dt)
        self.scale = ideal_env.action_scale
        self.phi0_max = ideal_env.params.phi0_max
        obs_hi = ideal_env.observation_space.high
        names = list(_names(ideal_env.params.n_links))
        self.obs_scale = np.array([obs_hi[names.index(k)] for k in POLICY_OBS], dtype=np.float32)
        step = self.env.params.control_dt * self.env.config.action_repeat
        ratio = control_dt / step
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(
                f"control_dt must be a multiple of the hi-fi env's step {step:g} s, got {control_dt!r}"
            )
        self.every, self.dt = round(ratio), step
        self.reset()

    def reset(self) -> None:
        """Generator at rest: λ̇ = φ0 = φ̇0 = 0."""
        self.dlam = self.phi0 = self.dphi0 = 0.0
        self._k, self._u = 0, np.zeros(2)

    def observation(self) -> np.ndarray:
        """:data:`POLICY_OBS` from the hi-fi controller's signals and the generator's states."""
        s, cur = self.env._signals, self.env.ctl.current
        de = s["eta"] - s["eta_d"]
        g2 = self.phi0_max * math.tanh(self.phi0 / self.phi0_max)
        vals = {
            "ex": s["ex"], "ey": s["ey"], "sin_heading_error": math.sin(de),
            "cos_heading_error": math.cos(de), "vt": s["vt"], "vn": s["vn"], "r": s["r"], "Vd": s["Vd"],
            "Vx": cur.Vx, "Vy": cur.vy(self.env.sim.t)[0], "dlambda": self.dlam, "g2_phi0": g2,
            "dphi0": self.dphi0,
        }  # fmt: skip
        o = np.array([vals[k] for k in POLICY_OBS], dtype=np.float32) / self.obs_scale
        return np.clip(o, -1.0, 1.0)

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        if self._k % self.every == 0:
            a, _ = self.model.predict(self.observation()[None], deterministic=True)
            self._u = np.clip(a[0], -1.0, 1.0) * self.scale
        self._k += 1
        h = self.dt
        self.dlam += self._u[0] * h
        self.phi0 += self.dphi0 * h + 0.5 * self._u[1] * h * h
        self.dphi0 += self._u[1] * h
        p = self.env.params
        g2 = math.tanh(self.phi0 / self.phi0_max) * self.env.g2_max
        lam_dot = min(max(self.dlam, 0.0), p.lam_dot_max)
        return self.env.command_to_action((lam_dot, g2))


def _names(n_links: int) -> list[str]:
    from usr_rs.envs.position_hold import observation_names

    return observation_names(n_links)
