"""The learned-policy stack: per-column currents, the SB3 adapter against the vector env step for step,
a seeded training run repeated, and the missing extra."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from usr_rs.envs.vector import PositionHoldVectorEnv  # noqa: E402
from usr_rs.learn.currents import CurrentsVectorEnv  # noqa: E402
from usr_rs.tune.ensemble import EnsembleRanges, sample_ensemble  # noqa: E402


def _table_i_current_ensemble(N: int):
    """An ensemble of N cases in Table I's current (θ = 0, |V| = 0.08 m/s, A = 0.02 m/s, ω = 0.2 rad/s)."""
    one = (0.08, 0.08)
    r = EnsembleRanges(speed=one, direction_deg=(0.0, 0.0), amplitude=(0.02, 0.02), omega=(0.2, 0.2))
    return sample_ensemble(N, seed=3, ranges=r)


def test_currents_env_in_table_i_current_is_the_vector_env():
    N = 3
    ens = _table_i_current_ensemble(N)
    a_env, b_env = CurrentsVectorEnv(ensemble=ens), PositionHoldVectorEnv(N)
    oa, _ = a_env.reset(options={"initial_state": ens.initial})
    ob, _ = b_env.reset(options={"initial_state": ens.initial})
    np.testing.assert_array_equal(oa, ob)
    rng = np.random.default_rng(1)
    for _ in range(20):
        act = rng.uniform(-1, 1, (N, 2))
        oa, ra, *_ = a_env.step(act)
        ob, rb, *_ = b_env.step(act)
        np.testing.assert_allclose(oa, ob, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(ra, rb, rtol=1e-12, atol=1e-15)


def test_drawn_currents_lie_in_the_ranges_and_change_at_a_reset():
    r = EnsembleRanges()
    env = CurrentsVectorEnv(4, ranges=r, duration=0.02)
    env.reset(seed=5)
    speed = np.hypot(env.current.Vx, env.current.Vy0)
    assert np.all((speed >= r.speed[0] - 1e-12) & (speed <= r.speed[1] + 1e-12))
    first = env.current.Vx.copy()
    for _ in range(3):  # truncation after 2 steps, autoreset on the third
        env.step(np.zeros((4, 2)))
    assert not np.any(env.current.Vx == first)


def test_a_missing_rl_extra_is_a_usage_error(monkeypatch, tmp_path, capsys):
    from usr_rs import cli
    from usr_rs.extras import MissingExtra
    from usr_rs.learn import require_sb3

    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import fails as if not installed
    with pytest.raises(MissingExtra, match=r"usr_rs\[rl\]"):
        require_sb3("training")
    assert cli.main(["learn", "train", "--out", str(tmp_path / "p"), "--timesteps", "8"]) == 2
    assert "pip install 'usr_rs[rl]'" in capsys.readouterr().err


sb3 = pytest.importorskip(
    "stable_baselines3", reason="the rl extra (stable-baselines3, torch) is not installed"
)

from usr_rs.learn.vec_env import SB3VecEnv, policy_obs_index  # noqa: E402


def _adapter_against_vector_env(steps: int, terminal_cost: float, **kw) -> tuple[int, int]:
    """Step the adapter and the vector env with the same actions; every column must end at the same
    step (the vector env then spends one step on its autoreset). Returns (truncations, terminations)."""
    N = 4
    ref = CurrentsVectorEnv(N, ranges=EnsembleRanges(), control_dt=0.05, **kw)
    ad = SB3VecEnv(CurrentsVectorEnv(N, ranges=EnsembleRanges(), control_dt=0.05, **kw),
                   terminal_cost=terminal_cost, seed=2)  # fmt: skip
    idx, scale = policy_obs_index(10), ad.scale
    o_ref, _ = ref.reset(seed=2)
    np.testing.assert_array_equal(ad.reset(), o_ref[:, idx] / scale)
    rng = np.random.default_rng(0)
    ends = [0, 0]
    for _ in range(steps):
        act = rng.uniform(-1, 1, (N, 2)).astype(np.float32)
        o_ad, r_ad, done, infos = ad.step(act)
        o_ref, r_ref, te, tr, _ = ref.step(ad.law.env_action(ref, act))
        cost = np.where(te, np.float32(terminal_cost), np.float32(0.0))
        np.testing.assert_array_equal(r_ad, r_ref.astype(np.float32) - cost)
        np.testing.assert_array_equal(done, te | tr)
        assert done.all() or not done.any()
        if done.any():
            for j in range(N):
                np.testing.assert_array_equal(infos[j]["terminal_observation"], o_ref[j, idx] / scale)
                assert infos[j]["TimeLimit.truncated"] == bool(tr[j] and not te[j])
            ends[0], ends[1] = ends[0] + int(tr.all()), ends[1] + int(te.all())
            o_ref, r_ref, *_ = ref.step(np.zeros((N, 2)))  # the vector env's reset step
            assert np.all(r_ref == 0.0)
        np.testing.assert_array_equal(o_ad, o_ref[:, idx] / scale)
    return ends[0], ends[1]


def test_adapter_equals_the_vector_env_step_for_step_through_truncations():
    # 0.2 s episodes at 50 ms: every column is truncated at its 4th step
    assert _adapter_against_vector_env(10, 7.0, duration=0.2) == (2, 0)


def test_adapter_adds_the_terminal_cost_to_a_terminated_episode():
    # every start lies > 1.5 m from the target: a 0.5 m region ends every episode at its first step
    assert _adapter_against_vector_env(3, 7.0, region=0.5) == (0, 3)


def test_terminal_cost_is_the_discounted_cost_at_the_region_edge():
    from usr_rs.envs.position_hold import PositionHoldConfig
    from usr_rs.learn.vec_env import terminal_cost

    c = PositionHoldConfig(control_dt=0.05, region=2.0, w_e=3.0)
    series = sum(0.9**k * 3.0 * 4.0 * 0.05 for k in range(2000))
    assert terminal_cost(c, 0.9) == pytest.approx(series, rel=1e-12)
    with pytest.raises(ValueError, match="gamma"):
        terminal_cost(c, 1.0)


def test_a_seeded_training_run_is_reproducible(tmp_path):
    import torch
    from usr_rs.learn.train import TrainSettings, train

    s = TrainSettings(timesteps=256, num_envs=4, n_steps=32, batch_size=64, n_epochs=2, seed=3)
    params = []
    for run in ("a", "b"):
        model = sb3.PPO.load(train(tmp_path / run, s), device="cpu")
        params.append({k: v.clone() for k, v in model.policy.state_dict().items()})
    assert params[0].keys() == params[1].keys()
    for k in params[0]:
        assert torch.equal(params[0][k], params[1][k]), k
    # a different seed gives a different network
    other = sb3.PPO.load(train(tmp_path / "c", s.replace(seed=4)), device="cpu").policy.state_dict()
    assert any(not torch.equal(other[k], params[0][k]) for k in other)


def test_a_run_stopped_by_its_wall_budget_is_the_run_of_its_recorded_steps(tmp_path, monkeypatch):
    import json
    import time

    import torch
    from usr_rs.learn import train as tr

    clock = iter(range(10**9))  # a clock that advances 1 s per reading: the stop is deterministic
    monkeypatch.setattr(tr.time, "perf_counter", lambda: float(next(clock)))
    s = tr.TrainSettings(timesteps=4096, num_envs=4, n_steps=16, batch_size=32, n_epochs=1, seed=1)
    stopped = tr.train(tmp_path / "budget", s.replace(max_wall_s=150.0))
    done = json.loads((tmp_path / "budget" / "train.json").read_text())["timesteps"]
    assert 0 < done < s.timesteps and done % (s.num_envs * s.n_steps) == 0
    monkeypatch.setattr(tr.time, "perf_counter", time.perf_counter)
    again = tr.train(tmp_path / "steps", s.replace(timesteps=done))
    a = sb3.PPO.load(stopped, device="cpu").policy.state_dict()
    b = sb3.PPO.load(again, device="cpu").policy.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


class _Constant:
    """A policy of constant action, with SB3's ``predict``."""

    def __init__(self, a):
        self.a = np.asarray(a, dtype=np.float32)

    def predict(self, obs, deterministic=True):
        return np.tile(self.a, (len(obs), 1)), None


def test_the_recorded_joint_power_is_the_power_the_env_integrates():
    from usr_rs.energy import positive_power
    from usr_rs.learn.evaluate import rollout_ensemble
    from usr_rs.learn.vec_env import CommandLaw

    ens = sample_ensemble(2, seed=1)
    policy = _Constant([-0.2, 0.3])
    run = rollout_ensemble(policy, ens, duration=6.0, control_dt=0.05, record_dt=0.05)
    env = CurrentsVectorEnv(ensemble=ens, control_dt=0.05, duration=6.0)
    obs, _ = env.reset(options={"initial_state": ens.initial})
    law, exact = CommandLaw().resolved(env.params), []
    for _ in range(120):
        obs, _, _, _, info = env.step(law.env_action(env, policy.predict(obs)[0]))
        exact.append(info["power_pos"])
    exact_mean = np.mean(exact, axis=0)  # RK4 quadrature of P⁺ over each step, averaged
    sampled = positive_power(run["u"], run["vphi"])  # (B, T) at the record instants
    mean = np.trapezoid(sampled, run.t, axis=1) / run.t[-1]
    assert np.all(run.status == 0)
    np.testing.assert_allclose(mean, exact_mean, rtol=0.03)
    np.testing.assert_allclose(run["ex"][:, -1], info["ex"], rtol=0, atol=1e-12)
