"""usr_rs.envs: Gymnasium's checker, seeding, the paper's controller as a baseline policy reproducing
the ideal-case simulation, the reward as an integral cost, termination, render() and input checks."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import usr_rs.envs  # noqa: E402,F401  (registers the ids)
from gymnasium.utils.env_checker import check_env  # noqa: E402
from usr_rs import energy as en  # noqa: E402
from usr_rs.envs.baseline import PaperControllerPolicy, run_episode  # noqa: E402
from usr_rs.envs.position_hold import PositionHoldConfig, PositionHoldEnv, observation_names  # noqa: E402
from usr_rs.ideal import simulate  # noqa: E402
from usr_rs.params import TableI  # noqa: E402

ID = "usr_rs/PositionHold-v0"


def test_gymnasium_env_checker_passes_without_warnings() -> None:
    env = gym.make(ID, render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [str(w.message) for w in caught]
    n = env.unwrapped.n
    assert env.observation_space.shape == (16 + 2 * n,) == (len(observation_names(n + 1)),)
    assert env.action_space.shape == (2,)


def _rollout(env, seed: int, steps: int = 60):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    O, R = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        O.append(obs)
        R.append(r)
        assert not (term or trunc)
    return np.array(O), np.array(R)


def test_seeded_episode_is_reproducible() -> None:
    o1, r1 = _rollout(gym.make(ID), seed=7)
    o2, r2 = _rollout(gym.make(ID), seed=7)
    assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
    o3, _ = _rollout(gym.make(ID), seed=8)
    assert not np.array_equal(o1[0], o3[0])  # a different seed samples a different start
    env = gym.make(ID)
    a, _ = env.reset(seed=7)
    b, _ = env.reset()  # the generator continues: the next start differs
    assert not np.array_equal(a, b)


def test_baseline_policy_holds_position_with_the_error_of_the_scenario_run() -> None:
    """Paper's controller in the env (zero-order hold over control_dt = 10 ms) vs the ideal-case
    simulator (controller evaluated inside every RK4 stage), same case (Table I, k = 0.1 — one of
    paper-ideal's gains — from paper-ideal's start), 50 s: same trajectory to a few mm, same tail
    errors, same mean positive joint power."""
    T, p = 50.0, TableI(k=0.1)
    run = simulate(p, t_end=T, record_dt=0.05, record=("ex", "ey", "u", "vphi"))
    env = gym.make(ID, params=p, duration=T)
    policy = PaperControllerPolicy(env)
    ep = run_episode(env, policy, options={"initial_state": "params"})
    assert ep["truncated"] and not ep["terminated"] and policy.clipped == 0
    assert np.allclose(ep["t"][::5], run.t)
    ex, ey = ep["ex"][::5], ep["ey"][::5]
    sx, sy = run["ex"][0], run["ey"][0]
    # the start is 2.7 m from the target; the two runs agree to a few mm throughout
    assert np.hypot(ex - sx, ey - sy).max() < 5e-3
    tail = run.t >= T - 10.0
    for a, b in ((ex, sx), (ey, sy)):
        assert np.abs(a[tail]).max() == pytest.approx(np.abs(b[tail]).max(), abs=2e-3)
    assert np.hypot(sx, sy)[tail].max() < 0.25  # on station (|ey| follows the Vy oscillation)
    # energy: the env's RK4-quadrature of P⁺ vs usr_rs.energy on the simulator's recorded u, v_φ
    p_sim = en.mean_power(en.positive_power(run["u"][0], run["vphi"][0]), run.t)
    p_env = np.sum(ep["power_pos"]) * 0.01 / T
    assert p_env == pytest.approx(float(p_sim), rel=0.02)


def test_env_dynamics_with_the_paper_commands_are_the_ideal_closed_loop() -> None:
    """At random states, Ẋ of the env with (uλ, uφ) = the paper's commands equals ClosedLoop's Ẋ."""
    env = PositionHoldEnv()
    rng = np.random.default_rng(4)
    n = env.n
    for _ in range(5):
        _, info = env.reset(seed=int(rng.integers(1000)))
        X = info["state"]
        X[:n] = rng.normal(0, 0.05, n)
        X[n : 2 * n] = rng.normal(0, 0.1, n)
        X[2 * n + 3 :] += rng.normal(0, 0.1, 10)
        t = float(rng.uniform(0, 100))
        ref = env.loop(X[:, None], t)[:, 0]
        out = np.empty(env.nx)
        env._rhs(X, t, ref[2 * n + 7], ref[2 * n + 9], out)
        assert np.allclose(out, ref, rtol=1e-12, atol=1e-12)


def test_reward_is_minus_the_integral_cost() -> None:
    env = PositionHoldEnv(w_p=0.0)
    env.reset(seed=1)
    _, r, _, _, info = env.step(np.zeros(2, np.float32))
    # e changes by < 1 mm over 10 ms: -∫ w_e‖e‖² dt ≈ -Δt w_e‖e‖²
    assert r == pytest.approx(-0.01 * info["e_norm"] ** 2, rel=1e-3)
    env = PositionHoldEnv(w_e=0.0, w_p=0.5)
    obs, info = env.reset(seed=1)
    policy = PaperControllerPolicy(env)
    for _ in range(5):
        obs, r, _, _, info = env.step(policy(obs, info))
    assert info["power_pos"] > 0 and r == pytest.approx(-0.01 * 0.5 * info["power_pos"], rel=1e-12)


def test_drifting_out_of_the_region_terminates_and_episodes_truncate() -> None:
    env = PositionHoldEnv(region=3.0, start_ex=(-2.5, -2.5), start_ey=(0.0, 0.0), start_eta_deg=(0, 0))
    env.reset(seed=0)
    term, k = False, 0
    while not term and k < 400:  # no propulsion: the current Vx = -0.08 m/s carries the robot away
        _, _, term, trunc, info = env.step(np.zeros(2, np.float32))
        k += 1
    assert term and not trunc and info["status"] == "left region" and 50 < k < 400
    env = PositionHoldEnv(duration=0.1)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_render_returns_an_rgb_array_of_the_robot() -> None:
    env = PositionHoldEnv(render_mode="rgb_array", render_size=(240, 320))
    env.reset(seed=2)
    img = env.render()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    blue = (img[..., 2] > 150) & (img[..., 0] < 80)  # the links (tab:blue)
    assert blue.sum() > 50
    for _ in range(100):
        env.step(np.array([1.0, 0.0], np.float32))
    assert not np.array_equal(env.render(), img)
    env.close()
    quiet = PositionHoldEnv()
    quiet.reset(seed=0)
    assert quiet.render() is None


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: PositionHoldEnv(control_dt=-0.01), "control_dt"),
        (lambda: PositionHoldEnv(control_dt=0.013), "control_dt"),
        (lambda: PositionHoldEnv(TableI(derivatives="lpf")), "derivatives"),
        (lambda: PositionHoldEnv(render_mode="human"), "render_mode"),
        (lambda: PositionHoldEnv(start_ex=(1.0, -1.0)), "start_ex"),
        (lambda: PositionHoldEnv(w_p=-1.0), "w_p"),
        (lambda: PositionHoldConfig(region=0.0), "region"),
    ],
)
def test_bad_configuration_raises_value_error_naming_the_parameter(make, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_actions_and_starts_raise_value_error() -> None:
    env = PositionHoldEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="initial_state"):
        env.reset(options={"initial_state": "paper"})
    with pytest.raises(ValueError, match="ux - Vx"):  # 2 m ahead of the target: ex(0) > -Vx/k
        env.reset(options={"initial_state": {"px": 2.5, "py": 0.0}})


# ---- usr_rs/PositionHoldHifi-v0 (coarse 256×128 grid: contract and reproduction, not physics) ----


def _hifi_env(duration: float = 0.3, **cfg):
    from usr_rs.envs import HifiEnvConfig
    from usr_rs.params import TableIIWeakCurrent

    p = TableIIWeakCurrent(nx=256, ny=128)
    return gym.make("usr_rs/PositionHoldHifi-v0", params=p, config=HifiEnvConfig(duration=duration, **cfg),
                    render_mode="rgb_array")  # fmt: skip


def test_hifi_env_checker_passes_without_warnings_and_renders() -> None:
    env = _hifi_env()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [str(w.message) for w in caught]
    env.reset(seed=1)
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 1.0


def test_hifi_seeded_episode_is_reproducible_and_seeds_differ() -> None:
    from usr_rs.envs import PaperHifiPolicy

    env = _hifi_env(duration=0.1)
    a = run_episode(env, PaperHifiPolicy(env), seed=3)
    b = run_episode(env, PaperHifiPolicy(env), seed=3)
    c = run_episode(env, PaperHifiPolicy(env), seed=4)
    assert np.array_equal(a["obs"], b["obs"]) and np.array_equal(a["reward"], b["reward"])
    assert not np.array_equal(a["obs"][0], c["obs"][0])


def test_hifi_baseline_policy_reproduces_the_scenario_loop() -> None:
    from usr_rs.envs import PaperHifiPolicy
    from usr_rs.hifi.run import run_hifi

    env = _hifi_env(duration=0.3, start_dy=(0.0, 0.0), start_eta_deg=(0.0, 0.0))
    ep = run_episode(env, PaperHifiPolicy(env), seed=0)
    assert bool(ep["truncated"]) and str(ep["status"]) == "ok" and ep["t"][-1] == pytest.approx(0.3)
    run = run_hifi(env.unwrapped.params.replace(duration=0.3)).arrays
    # same times t_k = k·control_dt; only the float32 rounding of the action differs
    assert np.allclose(ep["t"][:30], run["t"])
    # the env reports the controller's estimates, which run_hifi records as ex_hat, ey_hat
    assert np.max(np.abs(ep["ex"][:30] - run["ex_hat"])) < 1e-3
    assert np.max(np.abs(ep["ey"][:30] - run["ey_hat"])) < 1e-3
    # and the reward is the integral cost: −∫‖e‖² dt dominates at w_p = 0.01
    assert np.all(ep["reward"] < 0.0)


def test_hifi_bad_action_and_configuration() -> None:
    from usr_rs.envs import HifiEnvConfig

    env = _hifi_env()
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(np.zeros(2, np.float32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be finite"):
        env.unwrapped.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="action_repeat"):
        HifiEnvConfig(action_repeat=0)


def test_hifi_env_observes_the_controllers_current() -> None:
    from usr_rs.hifi.controller import current

    env = _hifi_env(duration=0.1)
    obs, _ = env.reset(seed=0)
    u = env.unwrapped
    assert u.ctl.current == current(u.params)
    assert obs[9] == np.float32(u.params.Vx) and obs[10] == np.float32(u.ctl.current.vy(0.0)[0])


def test_both_environments_hold_one_episode_part():
    """The episode's length, reward weights and region are declared once (Episode) and held by both
    environments' settings, each with its own defaults; the flat names stay the keywords."""
    from usr_rs.envs import HifiEnvConfig
    from usr_rs.envs.position_hold import Episode

    ideal, hifi = PositionHoldConfig(w_e=2.0), HifiEnvConfig(duration=0.5)
    assert isinstance(ideal.episode, Episode) and isinstance(hifi.episode, Episode)
    assert (ideal.w_e, ideal.duration, hifi.duration, hifi.region) == (2.0, 300.0, 0.5, 1.0)
    assert PositionHoldConfig.from_json(ideal.to_json()) == ideal
    with pytest.raises(ValueError, match="w_p"):
        HifiEnvConfig(w_p=-1.0)
