"""The native vector env of usr_rs/PositionHold-v0 against N single envs, step for step."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import usr_rs.envs  # noqa: E402,F401  (registers the ids)
from usr_rs.envs.position_hold import PositionHoldEnv  # noqa: E402
from usr_rs.envs.vector import PositionHoldVectorEnv  # noqa: E402


def _singles(n, seed, **kw):
    envs = [PositionHoldEnv(**kw) for _ in range(n)]
    return envs, [e.reset(seed=seed + i) for i, e in enumerate(envs)]


def test_vector_env_equals_single_envs_step_for_step_through_an_autoreset():
    N, seed = 3, 11
    venv = PositionHoldVectorEnv(N, duration=0.3)  # 30 steps, then truncation and next-step autoreset
    obs, _ = venv.reset(seed=seed)
    singles, first = _singles(N, seed, duration=0.3)
    np.testing.assert_array_equal(obs, np.array([o for o, _ in first]))
    rng = np.random.default_rng(0)
    ended = np.zeros(N, dtype=bool)
    for k in range(40):
        a = rng.uniform(-1, 1, (N, 2)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(a)
        for i, env in enumerate(singles):
            if ended[i]:  # next-step autoreset: the single env starts again from its own generator
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, inf = env.step(a[i])
            np.testing.assert_allclose(obs[i], o, rtol=1e-6, atol=1e-7)
            np.testing.assert_allclose(info["state"][i], inf["state"], rtol=1e-12, atol=1e-13)
            assert rew[i] == pytest.approx(r, rel=1e-12, abs=1e-15)
            assert (term[i], trunc[i]) == (te, tr)
            assert info["status"][i] == inf["status"]
            ended[i] = te or tr
        if k == 29:
            assert trunc.all()  # every sub-env truncated at config.duration
    assert info["t"] == pytest.approx(np.full(N, 0.09))  # step 31 reset them, 9 steps since


def test_make_vec_uses_the_native_vector_env():
    envs = gym.make_vec("usr_rs/PositionHold-v0", num_envs=4, vectorization_mode="vector_entry_point")
    assert isinstance(envs.unwrapped, PositionHoldVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, envs.unwrapped.single_observation_space.shape[0])
    assert envs.observation_space.contains(obs)
    obs, rew, *_ = envs.step(np.zeros((4, 2), np.float32))
    assert rew.shape == (4,) and np.all(rew < 0)


def test_vector_env_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        PositionHoldVectorEnv(0)
    venv = PositionHoldVectorEnv(2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 2\)"):
        venv.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.full((2, 2), np.nan))
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=[1, 2, 3])
