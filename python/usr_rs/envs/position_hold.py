"""``usr_rs/PositionHold-v0``: hold the position point (44) of the snake at a target against a current,
on the control-oriented model (10). See docs/envs.md for the full specification.

What the environment simulates (one step = ``control_dt``, RK4 sub-steps of ``TableI.dt``):

- model (10) with the current V = (Vx, Vy(t)) of Table I;
- the gait generator λ̈ = uλ, φ̈0 = uφ and the joint controller (13) tracking the gait (12) — the
  inner loops of the paper's controller, kept inside the environment;
- the guidance reference of (24)/(44) with the third-order reference filter on rd (the signals the
  paper's attitude controller uses), offered as observations.

The **action** replaces the paper's outer loops (velocity controller (19), attitude controller (30)):
a ∈ [-1, 1]², uλ = u_lambda_max·a[0] (rad/s²), uφ = u_phi_max·a[1] (m/s²), held over the step. The
paper's controller is then the state-feedback policy a = (uλ, uφ)(X)/scale evaluated at the step
start (:mod:`usr_rs.envs.baseline`); the only difference from :func:`usr_rs.ideal.simulate` is the
zero-order hold.

**Reward** (an integral cost, independent of ``control_dt``): r_k = -∫_{t_k}^{t_k+Δt} (w_e‖e‖² + w_p P⁺) dt,
with e = (ex, ey) of (44) and P⁺ = Σᵢ max(uᵢ v_φ,ᵢ, 0) the positive joint power of (13) (usr_rs.energy),
integrated with the RK4 stage weights.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usr_rs.controllers import filters as _filt
from usr_rs.controllers import gait as _gait
from usr_rs.controllers import guidance as _gd
from usr_rs.controllers import joint as _joint
from usr_rs.envs._render import draw, make_figure
from usr_rs.ideal import ClosedLoop
from usr_rs.model import model_rhs
from usr_rs.params.base import Params, param
from usr_rs.params.compose import Composite, part
from usr_rs.params.ideal import TableI


@dataclass(frozen=True)
class Episode(Params):
    """An episode of station keeping (both position-hold environments): its length, the reward
    weights and the region whose leaving ends it."""

    duration: float = param(300.0, "s", "episode length in simulated time (then truncated)", gt=0.0)
    w_e: float = param(1.0, "1/(m² s)", "reward weight of the squared position error ‖e‖²", ge=0.0)
    w_p: float = param(0.01, "1/(W s)", "reward weight of the positive joint power P⁺", ge=0.0)
    region: float = param(5.0, "m", "terminate when the position error ‖e‖ exceeds this", gt=0.0)


@dataclass(frozen=True)
class IdealEnvSettings(Params):
    """The model environment's control period, action scales, random start and drawing."""

    control_dt: float = param(
        0.01, "s", "control period: the action is held over it (a multiple of TableI.dt)", gt=0.0, le=1.0
    )
    u_lambda_max: float = param(25.0, "rad/s²", "action scale: uλ = u_lambda_max·a[0]", gt=0.0)
    u_phi_max: float = param(2.5, "m/s²", "action scale: uφ = u_phi_max·a[1]", gt=0.0)
    start_ex: tuple[float, float] = param(
        (-3.0, -1.0), "m", "reset: CM x relative to the target, uniform in this range"
    )
    start_ey: tuple[float, float] = param((-1.0, 1.0), "m", "reset: CM y relative to the target, uniform")
    start_eta_deg: tuple[float, float] = param((-30.0, 30.0), "deg", "reset: heading, uniform in this range")
    render_size: tuple[int, int] = param(
        (480, 640), "px", "render(): image (height, width)", gt=0, integer=True
    )
    render_link_length: float = param(0.18, "m", "render(): drawn link length (model (10) has none)", gt=0.0)

    def validate(self) -> None:
        for name in ("start_ex", "start_ey", "start_eta_deg", "render_size"):
            v = getattr(self, name)
            if len(v) != 2:
                raise ValueError(f"{name} must be a pair, got {v!r}")
        for name in ("start_ex", "start_ey", "start_eta_deg"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name} must be (low, high) with low <= high, got {(lo, hi)!r}")
        if not -90.0 < self.start_eta_deg[0] <= self.start_eta_deg[1] < 90.0:
            raise ValueError(f"start_eta_deg must lie in (-90, 90), got {self.start_eta_deg!r}")


@dataclass(frozen=True)
class PositionHoldConfig(Composite):
    """Environment settings (the robot, gains of the inner loops and the current come from TableI):
    the ``env`` settings (:class:`IdealEnvSettings`) and the ``episode`` (:class:`Episode`)."""

    env: IdealEnvSettings = part(IdealEnvSettings)
    episode: Episode = part(Episode)


#: Observation layout: (name, unit, bound) — the Box is [-bound, bound] except where noted; values
#: are clipped into the Box (the termination region keeps ex, ey inside; see docs/envs.md).
OBS_FIELDS: tuple[tuple[str, str, float], ...] = (
    ("ex", "m", math.nan),  # bound = config.region
    ("ey", "m", math.nan),
    ("sin_heading_error", "", 1.0),  # sin(η - ηd)
    ("cos_heading_error", "", 1.0),
    ("vt", "m/s", 1.0),
    ("vn", "m/s", 1.0),
    ("r", "rad/s", 2.0),
    ("Vd", "m/s", 2.0),  # guidance reference speed (24), >= 0
    ("rd_filtered", "rad/s", 2.0),  # reference filter output r_f ≈ η̇d
    ("Vx", "m/s", 2.0),  # current (known, as in the ideal case)
    ("Vy", "m/s", 2.0),
    ("sin_lambda", "", 1.0),  # gait phase λ
    ("cos_lambda", "", 1.0),
    ("dlambda", "rad/s", 20.0),  # gait frequency λ̇
    ("g2_phi0", "m", math.nan),  # turning offset g2(φ0), bound = phi0_max
    ("dphi0", "m/s", 2.0),
)
JOINT_BOUNDS = {"phi": 0.5, "vphi": 2.0}  # m, m/s (n entries each, after OBS_FIELDS)


def observation_names(n_links: int) -> list[str]:
    """Names of the observation entries for ``n_links`` links (n = n_links - 1 joints)."""
    n = n_links - 1
    return [f[0] for f in OBS_FIELDS] + [f"phi{i}" for i in range(n)] + [f"vphi{i}" for i in range(n)]


class PositionHoldEnv(gym.Env):
    """Position holding on model (10); action (uλ, uφ)/scale, see the module docstring and docs/envs.md.

    Args:
        params: robot, inner-loop gains, current, target and integration step (``TableI``;
            ``derivatives`` must be ``"exact"``: the reference filter is on rd).
        config: environment settings (:class:`PositionHoldConfig`).
        render_mode: ``None`` or ``"rgb_array"``.
        **overrides: fields of ``config`` (e.g. ``duration=60``), as ``gym.make`` passes them.

    ``info`` of reset/step: ``t`` [s], ``state`` (the full ideal-case state X, layout of
    :data:`usr_rs.ideal.STATE_NAMES` + filter, a copy), ``ex``, ``ey``, ``e_norm`` [m] (unclipped),
    ``power``/``power_pos`` (mean P, P⁺ over the step [W]), ``status`` ("ok", "left region",
    "guidance singular", "non-finite").
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        params: TableI | None = None,
        config: PositionHoldConfig | None = None,
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        params = TableI() if params is None else params
        if not isinstance(params, TableI):
            raise TypeError(f"params must be a TableI, got {type(params).__name__}")
        if params.derivatives != "exact":
            raise ValueError(
                f"params.derivatives must be 'exact' for PositionHold (the env filters rd), got "
                f"{params.derivatives!r}"
            )
        config = PositionHoldConfig() if config is None else config
        if overrides:
            config = config.replace(**overrides)
        ratio = config.control_dt / params.dt
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(
                f"control_dt must be a positive multiple of TableI.dt = {params.dt:g} s, "
                f"got {config.control_dt!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.params, self.config, self.render_mode = params, config, render_mode
        self.loop = ClosedLoop(params)  # initial states, singular-point checks (and the baseline)
        self.current = self.loop.current
        self.mats, self.n = self.loop.mats, self.loop.n
        self.nx = self.loop.nx
        self.n_sub = round(ratio)
        self.h = config.control_dt / self.n_sub
        n = self.n
        # observation / action spaces
        hi = [b for _, _, b in OBS_FIELDS] + [JOINT_BOUNDS["phi"]] * n + [JOINT_BOUNDS["vphi"]] * n
        hi = np.array(hi, dtype=np.float64)
        hi[0] = hi[1] = config.region
        hi[14] = params.phi0_max
        lo = -hi
        lo[7] = 0.0
        self._obs_lo, self._obs_hi = lo.astype(np.float32), hi.astype(np.float32)
        self.observation_space = spaces.Box(self._obs_lo, self._obs_hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.action_scale = np.array([config.u_lambda_max, config.u_phi_max])
        # constants of the right-hand side
        p = params
        self._j = np.arange(n, dtype=float) * p.delta
        self._ag = p.alpha * p.gamma1
        self._joint_gains = _joint.joint_gains(p, self.mats)
        # work buffers (the step allocates only small temporaries)
        self.X = np.zeros(self.nx)
        self._k = np.zeros((4, self.nx))
        self._Xs = np.zeros(self.nx)
        self._obs = np.zeros(len(hi), dtype=np.float32)
        self.t, self._n_steps = 0.0, 0
        self._trail = np.full((3000, 2), np.nan)  # render(): the last 3000 CM positions
        self._fig = None

    # ------------------------------------------------------------------------------------------
    # dynamics

    def _rhs(
        self, X: np.ndarray, t: float, ulam: float, uphi: float, out: np.ndarray
    ) -> tuple[float, float, float]:
        """Ẋ into ``out``; returns the running cost w_e‖e‖² + w_p P⁺, the joint power P and P⁺ at X."""
        p, mats, n = self.params, self.mats, self.n
        model_rhs(X, None, t, self.loop.coef, self.current, mats, out=out[: 2 * n + 6])
        phi, vphi = X[:n], X[n : 2 * n]
        eta, px, py, r, vt, _vn, lam, dlam, phi0, dphi0, f0, f1, f2 = X[2 * n :]
        # gait (12) with λ̈ = uλ, φ̈0 = uφ and the joint controller (13)
        gt = _gait.gait(lam, phi0, j=self._j, alpha_gamma=self._ag, delta=1.0, phi0_max=p.phi0_max)
        dphid, ddphid = _joint.reference_derivatives(gt, dlam, dphi0, ulam, uphi)
        u, _ = _joint.joint_control(phi, vphi, vt, gt.phid, dphid, ddphid, **self._joint_gains)
        out[n : 2 * n] += (mats.DDt @ u) / p.m
        i = 2 * n + 6
        out[i], out[i + 1], out[i + 2], out[i + 3] = dlam, ulam, dphi0, uphi
        # rd = η̇d of the guidance law (24) at the position point (44): first derivatives only (the
        # zeros stand for ṙ, p̈x, p̈y, which rd does not need); Vd's saturation leaves ηd alone
        ex, dex, _, ey, dey, _ = _gd.position_point(
            px, py, math.cos(eta), math.sin(eta), r, 0.0, out[2 * n + 1], out[2 * n + 2], 0.0, 0.0,
            eps=p.epsilon, xd=p.xd, yd=p.yd,
        )  # fmt: skip
        rd = _gd.guidance(ex, dex, 0.0, ey, dey, 0.0, k=p.k, Vx=self.current.Vx).rd
        out[i + 4], out[i + 5] = f1, f2
        out[i + 6] = _filt.jerk(f0, f1, f2, rd, p.filter_omega, p.filter_zeta)
        w = u * vphi
        Pp = float(np.maximum(w, 0.0).sum())
        return self.config.w_e * (ex * ex + ey * ey) + self.config.w_p * Pp, float(w.sum()), Pp

    def _advance(self, ulam: float, uphi: float) -> tuple[float, float, float]:
        """RK4 over one control period with (uλ, uφ) held; returns ∫cost, ∫P, ∫P⁺ over it."""
        h, X, Xs, k = self.h, self.X, self._Xs, self._k
        J = E = Ep = 0.0
        for _ in range(self.n_sub):
            t = self.t
            c1, p1, q1 = self._rhs(X, t, ulam, uphi, k[0])
            np.multiply(k[0], 0.5 * h, out=Xs)
            Xs += X
            c2, p2, q2 = self._rhs(Xs, t + 0.5 * h, ulam, uphi, k[1])
            np.multiply(k[1], 0.5 * h, out=Xs)
            Xs += X
            c3, p3, q3 = self._rhs(Xs, t + 0.5 * h, ulam, uphi, k[2])
            np.multiply(k[2], h, out=Xs)
            Xs += X
            c4, p4, q4 = self._rhs(Xs, t + h, ulam, uphi, k[3])
            # X += h/6 (k1 + 2k2 + 2k3 + k4)
            k[1] += k[2]
            k[1] *= 2.0
            k[1] += k[0]
            k[1] += k[3]
            k[1] *= h / 6.0
            X += k[1]
            J += h / 6.0 * (c1 + 2.0 * (c2 + c3) + c4)
            E += h / 6.0 * (p1 + 2.0 * (p2 + p3) + p4)
            Ep += h / 6.0 * (q1 + 2.0 * (q2 + q3) + q4)
            self._n_steps += 1
            self.t = self._n_steps * h  # as in usr_rs.ideal.simulate: no drift from repeated sums
        return J, E, Ep

    # ------------------------------------------------------------------------------------------
    # observation

    def _signals(self) -> tuple[float, float, float, float, float]:
        """ex, ey, η - ηd, Vd, ux - Vx at the current state."""
        p, n, X = self.params, self.n, self.X
        eta, px, py = X[2 * n], X[2 * n + 1], X[2 * n + 2]
        ex, _, _, ey, _, _ = _gd.position_point(
            px, py, math.cos(eta), math.sin(eta), eps=p.epsilon, xd=p.xd, yd=p.yd
        )
        # values only: the derivative slots are zero
        g = _gd.guidance(
            ex, 0.0, 0.0, ey, 0.0, 0.0, k=p.k, Vx=self.current.Vx, vd_max=p.vd_max, knee=p.vd_knee
        )
        return float(ex), float(ey), float(eta - g.etad), float(g.Vd), float(g.a)

    def _observe(self, sig) -> np.ndarray:
        n, X, o = self.n, self.X, self._obs
        ex, ey, de, Vd, _ = sig
        Vy = self.current.vy(self.t)[0]
        lam = X[2 * n + 6]
        o[:16] = (
            ex, ey, math.sin(de), math.cos(de), X[2 * n + 4], X[2 * n + 5], X[2 * n + 3], Vd, X[2 * n + 10],
            self.current.Vx, Vy, math.sin(lam), math.cos(lam), X[2 * n + 7],
            self.params.phi0_max * math.tanh(X[2 * n + 8] / self.params.phi0_max), X[2 * n + 9],
        )  # fmt: skip
        o[16 : 16 + n] = X[:n]
        o[16 + n :] = X[n : 2 * n]
        np.clip(o, self._obs_lo, self._obs_hi, out=o)
        return o.copy()

    def _info(self, sig, status: str, P: float = 0.0, Pp: float = 0.0) -> dict[str, Any]:
        return {
            "t": self.t, "state": self.X.copy(), "ex": sig[0], "ey": sig[1],
            "e_norm": math.hypot(sig[0], sig[1]), "power": P, "power_pos": Pp, "status": status,
        }  # fmt: skip

    # ------------------------------------------------------------------------------------------
    # gym API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start at rest, straight, gait phase 0. ``options["initial_state"]``: ``"params"`` (TableI's
        x0, y0, eta0 — the paper-ideal start) or a dict of :data:`usr_rs.ideal.STATE_NAMES` values;
        default: CM uniform in target + (start_ex, start_ey), heading uniform in start_eta_deg."""
        super().reset(seed=seed)
        p, c = self.params, self.config
        init = (options or {}).get("initial_state")
        if init is None:
            rng = self.np_random
            init = {
                "px": p.xd + rng.uniform(*c.start_ex),
                "py": p.yd + rng.uniform(*c.start_ey),
                "eta": math.radians(rng.uniform(*c.start_eta_deg)),
            }
        elif isinstance(init, str):
            if init != "params":
                raise ValueError(f"options['initial_state'] must be 'params' or a dict, got {init!r}")
            init = {}
        elif not isinstance(init, dict):
            raise ValueError(f"options['initial_state'] must be 'params' or a dict, got {init!r}")
        with np.errstate(all="ignore"):
            X0 = self.loop.initial_state(init)
        self.X[:] = X0[:, 0]
        self.t, self._n_steps = 0.0, 0
        sig = self._signals()
        if not sig[4] > 0:
            raise ValueError(
                f"start has ux - Vx = {sig[4]:.3g} m/s <= 0: the guidance reference (24) needs an approach "
                f"against the current, ex(0) < -Vx/k = {-self.current.Vx / p.k:.3g} m; "
                f"got ex(0) = {sig[0]:.3g} m"
            )
        self._trail[:] = np.nan
        self._trail_i = 0
        self._push_trail()
        return self._observe(sig), self._info(sig, "ok")

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        ulam, uphi = np.clip(a, -1.0, 1.0) * self.action_scale
        X_old = self.X.copy()
        with np.errstate(all="ignore"):
            J, E, Ep = self._advance(float(ulam), float(uphi))
        dt = self.config.control_dt
        status = "ok"
        if not (np.all(np.isfinite(self.X)) and math.isfinite(J)):
            self.X[:] = X_old  # keep the last finite state; time has advanced
            status = "non-finite"
            J = dt * self.config.w_e * self.config.region**2
            E = Ep = 0.0
        sig = self._signals()
        if status == "ok":
            if math.hypot(sig[0], sig[1]) > self.config.region:
                status = "left region"
            elif sig[3] < self.params.vd_min or not sig[4] > 0:
                status = "guidance singular"
        terminated = status != "ok"
        truncated = not terminated and self.t >= self.config.duration - 1e-9
        self._push_trail()
        return self._observe(sig), -float(J), terminated, truncated, self._info(sig, status, E / dt, Ep / dt)

    # ------------------------------------------------------------------------------------------
    # rendering

    def _push_trail(self) -> None:
        n = self.n
        self._trail[self._trail_i % len(self._trail)] = self.X[2 * n + 1], self.X[2 * n + 2]
        self._trail_i += 1

    def render(self):
        """RGB image (H, W, 3) uint8 of the robot (links from φ), target, position point and current."""
        if self.render_mode != "rgb_array":
            return None
        if self._fig is None:
            self._fig = make_figure(self)
        return draw(self, self._fig)

    def close(self) -> None:
        self._fig = None
