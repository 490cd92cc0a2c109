"""``usr_rs/PositionHold-v0`` as a native :class:`gymnasium.vector.VectorEnv`: N robots advanced by one
batched right-hand side per RK4 stage (the state is the (nx, N) column stack of the ideal-case state).

    envs = gym.make_vec("usr_rs/PositionHold-v0", num_envs=256, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0)           # sub-env i seeded with seed + i, as SyncVectorEnv does
    obs, reward, terminated, truncated, info = envs.step(actions)     # actions (N, 2) in [-1, 1]

Same dynamics, observation, reward, termination and truncation as
:class:`usr_rs.envs.position_hold.PositionHoldEnv` (docs/envs.md), column by column; sub-env i equals a
single env reset with seed + i step for step (``tests/test_vector_env.py``). A sub-env whose episode
ended is reset on the next call of ``step`` (gymnasium's next-step autoreset): that step returns its
first observation, reward 0 and no termination. ``info`` holds (N,) arrays: ``t``, ``ex``, ``ey``,
``e_norm``, ``power``, ``power_pos``, ``status`` (strings) and ``state`` (N, nx).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from usr_rs.controllers import filters as _filt
from usr_rs.controllers import gait as _gait
from usr_rs.controllers import guidance as _gd
from usr_rs.controllers import joint as _joint
from usr_rs.envs.position_hold import PositionHoldConfig, PositionHoldEnv
from usr_rs.ideal import ClosedLoop
from usr_rs.model import model_rhs
from usr_rs.params.ideal import TableI


class PositionHoldVectorEnv(VectorEnv):
    """N position-holding robots on model (10), stepped together (see the module docstring).

    Args:
        num_envs: N >= 1.
        params, config, **overrides: as for :class:`PositionHoldEnv` (shared by every sub-env).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        params: TableI | None = None,
        config: PositionHoldConfig | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(
                f"render_mode must be None for the vector env (render a single env), got {render_mode!r}"
            )
        # one single env holds the checked settings, spaces and constants the columns share
        self.single = single = PositionHoldEnv(params, config, **overrides)
        self.params, self.config, self.loop = single.params, single.config, single.loop
        self.num_envs = N = int(num_envs)
        self.n, self.nx, self.mats = single.n, single.nx, single.mats
        self.current, self.n_sub, self.h = single.current, single.n_sub, single.h
        self.action_scale = single.action_scale
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(single.observation_space, N)
        self.action_space = batch_space(single.action_space, N)
        self.render_mode = None
        n = self.n
        self._j = np.arange(n, dtype=float)[:, None] * self.params.delta
        self._joint_gains = _joint.joint_gains(self.params, self.mats)
        self._obs_lo = single._obs_lo[:, None]
        self._obs_hi = single._obs_hi[:, None]
        # state and work buffers (nx, N)
        self.X = np.zeros((self.nx, N))
        self._k = np.zeros((4, self.nx, N))
        self._Xs = np.zeros((self.nx, N))
        self._obs = np.zeros((len(single._obs_lo), N))
        self._n_steps = np.zeros(N, dtype=np.int64)
        self.t = np.zeros(N)  # (N,) simulated time of each sub-env [s], = _n_steps·h
        self._autoreset = np.zeros(N, dtype=bool)
        self._rngs = [seeding.np_random(None)[0] for _ in range(N)]

    # ------------------------------------------------------------------------------------------
    # dynamics of the N columns

    def _rhs(self, X: np.ndarray, t: np.ndarray, ulam: np.ndarray, uphi: np.ndarray, out: np.ndarray):
        """Ẋ of every column into ``out``; returns the running cost, P and P⁺ at X, each (N,)."""
        n, c = self.n, self.config
        model_rhs(X, None, t, self.loop.coef, self.current, self.mats, out=out[: 2 * n + 6])
        w = self._inner_loops(X, ulam, uphi, out) * X[n : 2 * n]  # uᵢ v_φ,ᵢ
        ex, ey = self._reference_filter(X, out)
        Pp = np.maximum(w, 0.0).sum(axis=0)
        return c.w_e * (ex * ex + ey * ey) + c.w_p * Pp, w.sum(axis=0), Pp

    def _inner_loops(self, X, ulam, uphi, out) -> np.ndarray:
        """Gait (12) with λ̈ = uλ, φ̈0 = uφ and the joint controller (13): writes their rows of Ẋ,
        returns the joint forces u (n, N)."""
        p, n = self.params, self.n
        lam, dlam, phi0, dphi0 = X[2 * n + 6 : 2 * n + 10]
        gt = _gait.gait(lam, phi0, j=self._j, alpha_gamma=p.alpha * p.gamma1, delta=1.0, phi0_max=p.phi0_max)
        dphid, ddphid = _joint.reference_derivatives(gt, dlam, dphi0, ulam, uphi)
        u, _ = _joint.joint_control(
            X[:n], X[n : 2 * n], X[2 * n + 4], gt.phid, dphid, ddphid, **self._joint_gains
        )
        out[n : 2 * n] += (self.mats.DDt @ u) / p.m
        out[2 * n + 6 : 2 * n + 10] = dlam, ulam, dphi0, uphi
        return u

    def _reference_filter(self, X, out) -> tuple[np.ndarray, np.ndarray]:
        """rd of (24) at (44) (first derivatives only) into the filter rows of Ẋ; returns ex, ey."""
        p, i = self.params, 2 * self.n
        eta, r = X[i], X[i + 3]
        e = _gd.position_point(
            X[i + 1],
            X[i + 2],
            np.cos(eta),
            np.sin(eta),
            r,
            0.0,
            out[i + 1],
            out[i + 2],
            0.0,
            0.0,
            eps=p.epsilon,
            xd=p.xd,
            yd=p.yd,
        )
        rd = _gd.guidance(e[0], e[1], 0.0, e[3], e[4], 0.0, k=p.k, Vx=self.current.Vx).rd
        f0, f1, f2 = X[i + 10 : i + 13]
        out[i + 10], out[i + 11] = f1, f2
        out[i + 12] = _filt.jerk(f0, f1, f2, rd, p.filter_omega, p.filter_zeta)
        return e[0], e[3]

    #: The single env's RK4 over one control period with the commands held. It is written on the
    #: buffers X, _Xs, _k and the step counter, so with (nx, N) buffers, (N,) commands and (N,) step
    #: counters it advances every column and returns ∫cost, ∫P, ∫P⁺ as (N,) arrays.
    _advance = PositionHoldEnv._advance

    # ------------------------------------------------------------------------------------------
    # observation

    def _signals(self):
        """ex, ey, η - ηd, Vd, ux - Vx of every column (the single env's, on (N,) arrays)."""
        p, i = self.params, 2 * self.n
        eta = self.X[i]
        e = _gd.position_point(
            self.X[i + 1], self.X[i + 2], np.cos(eta), np.sin(eta), eps=p.epsilon, xd=p.xd, yd=p.yd
        )
        g = _gd.guidance(
            e[0], 0.0, 0.0, e[3], 0.0, 0.0, k=p.k, Vx=self.current.Vx, vd_max=p.vd_max, knee=p.vd_knee
        )
        return e[0], e[3], eta - g.etad, g.Vd, g.a

    def _observe(self, sig) -> np.ndarray:
        n, X, o, p = self.n, self.X, self._obs, self.params
        ex, ey, de, Vd, _ = sig
        o[0], o[1], o[2], o[3] = ex, ey, np.sin(de), np.cos(de)
        o[4], o[5], o[6], o[7], o[8] = X[2 * n + 4], X[2 * n + 5], X[2 * n + 3], Vd, X[2 * n + 10]
        o[9], o[10] = self.current.Vx, self.current.vy(self.t)[0]
        lam = X[2 * n + 6]
        o[11], o[12], o[13] = np.sin(lam), np.cos(lam), X[2 * n + 7]
        o[14] = p.phi0_max * np.tanh(X[2 * n + 8] / p.phi0_max)
        o[15] = X[2 * n + 9]
        o[16 : 16 + n] = X[:n]
        o[16 + n :] = X[n : 2 * n]
        return np.clip(o.astype(np.float32), self._obs_lo, self._obs_hi).T.copy()

    def _info(self, sig, status: np.ndarray, P: np.ndarray, Pp: np.ndarray) -> dict[str, Any]:
        return {
            "t": self.t.copy(),
            "state": self.X.T.copy(),
            "ex": sig[0].copy(),
            "ey": sig[1].copy(),
            "e_norm": np.hypot(sig[0], sig[1]),
            "power": P,
            "power_pos": Pp,
            "status": status,
        }

    # ------------------------------------------------------------------------------------------
    # gym API

    def _start(self, i: np.ndarray, init: dict[str, Any] | None) -> None:
        """Initial state of the columns ``i``: drawn from their generators, or from ``init`` (values
        scalars or (N,) arrays, of which the entries ``i`` are taken)."""
        p, c, N = self.params, self.config, self.num_envs
        if init is None:
            d = np.array(
                [
                    (g.uniform(*c.start_ex), g.uniform(*c.start_ey), g.uniform(*c.start_eta_deg))
                    for g in (self._rngs[j] for j in i)
                ]
            )
            init = {"px": p.xd + d[:, 0], "py": p.yd + d[:, 1], "eta": np.radians(d[:, 2])}
        else:
            init = {
                k: (
                    np.asarray(v, dtype=float)[i]
                    if np.ndim(v) >= 1 and np.shape(v)[0] == N and k not in ("phi", "vphi")
                    else v
                )
                for k, v in init.items()
            }
        with np.errstate(all="ignore"):
            self.X[:, i] = ClosedLoop([p] * len(i), self.current).initial_state(init)
        self._n_steps[i] = 0
        self.t = self._n_steps * self.h

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env. ``seed``: an int (sub-env i gets seed + i) or one seed per sub-env.
        ``options["initial_state"]``: ``"params"`` (TableI's start) or a dict of
        :data:`usr_rs.ideal.STATE_NAMES` values (scalars or (N,) arrays); default: drawn as in the
        single env."""
        N = self.num_envs
        if seed is not None:
            seeds = [seed + i for i in range(N)] if isinstance(seed, (int, np.integer)) else list(seed)
            if len(seeds) != N:
                raise ValueError(f"seed must be an int or a list of {N} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        init = (options or {}).get("initial_state")
        if isinstance(init, str):
            if init != "params":
                raise ValueError(f"options['initial_state'] must be 'params' or a dict, got {init!r}")
            init = {}
        elif init is not None and not isinstance(init, dict):
            raise ValueError(f"options['initial_state'] must be 'params' or a dict, got {init!r}")
        self._start(np.arange(N), init)
        self._autoreset[:] = False
        sig = self._signals()
        if not np.all(sig[4] > 0):
            j = int(np.flatnonzero(~(sig[4] > 0))[0])
            raise ValueError(
                f"sub-env {j} starts with ux - Vx = {sig[4][j]:.3g} m/s <= 0: the guidance reference (24) "
                f"needs an "
                f"approach against the current, ex(0) < -Vx/k = {-self.current.Vx / self.params.k:.3g} m"
            )
        zeros = np.zeros(N)
        return self._observe(sig), self._info(sig, np.full(N, "ok", dtype=object), zeros, zeros.copy())

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        N, dt, c = self.num_envs, self.config.control_dt, self.config
        if a.shape != (N, 2):
            raise ValueError(f"actions must have shape ({N}, 2), got {np.shape(actions)}")
        if not np.all(np.isfinite(a)):
            raise ValueError("actions must be finite")
        u = np.clip(a, -1.0, 1.0) * self.action_scale
        X_old = self.X.copy()
        with np.errstate(all="ignore"):
            J, E, Ep = self._advance(np.ascontiguousarray(u[:, 0]), np.ascontiguousarray(u[:, 1]))
        status = np.full(N, "ok", dtype=object)
        bad = ~(np.isfinite(self.X).all(axis=0) & np.isfinite(J))
        if np.any(bad):
            self.X[:, bad] = X_old[:, bad]
            status[bad] = "non-finite"
            J[bad] = dt * c.w_e * c.region**2
            E[bad] = Ep[bad] = 0.0
        sig = self._signals()
        ok = ~bad
        left = ok & (np.hypot(sig[0], sig[1]) > c.region)
        sing = ok & ~left & ((sig[3] < self.params.vd_min) | ~(sig[4] > 0))
        status[left] = "left region"
        status[sing] = "guidance singular"
        terminated = bad | left | sing
        truncated = ~terminated & (self.t >= c.duration - 1e-9)
        reward = -J
        P, Pp = E / dt, Ep / dt
        # next-step autoreset: the sub-envs whose episode ended at the previous call start again now
        r = np.flatnonzero(self._autoreset)
        if r.size:
            self._start(r, None)
            sig = self._signals()
            reward[r] = 0.0
            terminated[r] = truncated[r] = False
            P[r] = Pp[r] = 0.0
            status[r] = "ok"
        self._autoreset = terminated | truncated
        return self._observe(sig), reward, terminated, truncated, self._info(sig, status, P, Pp)
