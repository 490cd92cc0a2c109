"""PPO on ``PositionHold-v0`` through the batched vector env, seeded, on one core.

PPO rather than SAC: the batched env gives 256 transitions per call for about the cost of a few
single-env steps, and PPO learns from large on-policy batches with a few epochs of minibatch updates,
so one core spends most of its time simulating; SAC takes one gradient step per environment step
(replay ratio ≈ 1), which on one core would leave the batched env idle behind the network updates.

The policy sees :data:`usr_rs.learn.vec_env.POLICY_OBS`; every episode meets a current and a start
drawn from the tuning ensemble's ranges (:class:`usr_rs.tune.ensemble.EnsembleRanges`), so the cases
it is evaluated on come from the distribution it was trained on (the evaluation ensemble itself is
drawn from another seed). The action is held for ``control_dt`` (50 ms by default: ten RK4 steps of
TableI.dt, the horizon of the discount γ = 0.995 is then 10 s, the order of an approach).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usr_rs.learn import require_sb3
from usr_rs.params.base import Params, param

#: File name of the saved policy (an SB3 zip) in the output folder.
POLICY_FILE = "policy.zip"

#: Fields of :class:`TrainSettings` passed to ``PPO`` under their own names.
_PPO_ARGS = ("n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "learning_rate", "ent_coef", "seed")


@dataclass(frozen=True)
class TrainSettings(Params):
    """The environment seen in training and PPO's settings."""

    seed: int = param(
        0, "", "seed of the env's resets and of the network's initialisation", ge=0, integer=True
    )
    timesteps: int = param(1_600_000, "", "environment steps (all columns) to train for", ge=1, integer=True)
    num_envs: int = param(256, "", "columns of the batched env", ge=1, integer=True)
    control_dt: float = param(0.05, "s", "action hold (a multiple of TableI.dt)", gt=0.0, le=1.0)
    duration: float = param(100.0, "s", "episode length in simulated time", gt=0.0)
    gamma: float = param(0.995, "", "discount per env step", gt=0.0, lt=1.0)
    gae_lambda: float = param(0.95, "", "GAE λ", ge=0.0, le=1.0)
    n_steps: int = param(16, "", "env steps per column and rollout", ge=1, integer=True)
    batch_size: int = param(1024, "", "minibatch size of the PPO update", ge=1, integer=True)
    n_epochs: int = param(5, "", "epochs of PPO updates per rollout", ge=1, integer=True)
    learning_rate: float = param(3e-4, "", "Adam step size", gt=0.0)
    ent_coef: float = param(0.0, "", "entropy bonus", ge=0.0)
    log_std_init: float = param(-0.5, "", "initial log standard deviation of the Gaussian policy")
    hidden: tuple[int, ...] = param((64, 64), "", "hidden layer widths (policy and value nets)", gt=0)
    threads: int = param(1, "", "torch threads", ge=1, integer=True)
    max_wall_s: float | None = param(
        None, "s", "stop at the first step after this wall time (None: run all timesteps)", gt=0.0
    )


def _wall_budget(max_wall_s: float | None, t0: float) -> Any:
    """An SB3 callback that ends training once ``max_wall_s`` have passed since ``t0`` (a rollout cut
    short is discarded by SB3: the policy is the one after the last complete update)."""
    if max_wall_s is None:
        return None
    from stable_baselines3.common.callbacks import BaseCallback

    class WallBudget(BaseCallback):
        def _on_step(self) -> bool:
            return time.perf_counter() - t0 < max_wall_s

    return WallBudget()


def make_env(s: TrainSettings) -> Any:
    """The training env: ``s.num_envs`` columns, currents and starts drawn from the ensemble ranges."""
    from usr_rs.learn.currents import CurrentsVectorEnv
    from usr_rs.learn.vec_env import SB3VecEnv, terminal_cost
    from usr_rs.tune.ensemble import EnsembleRanges

    env = CurrentsVectorEnv(s.num_envs, ranges=EnsembleRanges(), control_dt=s.control_dt, duration=s.duration)
    return SB3VecEnv(env, terminal_cost=terminal_cost(env.config, s.gamma), seed=s.seed)


def train(out: str | Path, settings: TrainSettings | None = None, *, progress: bool = False) -> Path:
    """Train with ``settings`` and write ``out/policy.zip`` and ``out/train.json`` (settings, wall
    time, the last episodes' mean return); returns the policy's path."""
    s = TrainSettings() if settings is None else settings
    sb3 = require_sb3("usr_rs.learn.train")
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    torch.set_num_threads(s.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # returns scaled to about one (running estimate; the policy's inputs are not normalised, so the
    # saved policy needs no statistics beside it)
    env = VecNormalize(VecMonitor(make_env(s)), norm_obs=False, norm_reward=True, gamma=s.gamma)
    model = sb3.PPO(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": list(s.hidden), "log_std_init": s.log_std_init},
        device="cpu",
        verbose=1 if progress else 0,
        **{k: getattr(s, k) for k in _PPO_ARGS},
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=s.timesteps, progress_bar=False, callback=_wall_budget(s.max_wall_s, t0))
    wall = time.perf_counter() - t0
    path = out / POLICY_FILE
    model.save(path)
    ep = list(model.ep_info_buffer)
    # a run stopped by max_wall_s ends after its last complete update: training again with
    # timesteps = updates·num_envs·n_steps and no wall budget gives the same policy
    updates = int(model._n_updates // s.n_epochs)
    summary = {
        "settings": s.to_dict(),
        "wall_time_s": wall,
        "updates": updates,
        "timesteps": updates * s.num_envs * s.n_steps,
        "episodes_mean_return": float(sum(e["r"] for e in ep) / len(ep)) if ep else None,
    }
    (out / "train.json").write_text(json.dumps(summary, indent=2) + "\n")
    return path
