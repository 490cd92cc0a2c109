"""``usr_rs/PositionHoldHifi-v0``: hold station in the 2-D Navier–Stokes flow (VPM + N-link MBS).

The high-fidelity variant of ``usr_rs/PositionHold-v0``: the Rust coupled solver (Algorithm 1) of
``usr_rs.hifi`` with the inner loops of the implementation-adjusted controller (Sec. VI-C) kept in
the environment — gait generator (12), the third-order LPF on the turning command, the measurement
LPFs, and the joint law (13) closed in Rust at every MBS sub-step. See docs/envs.md.

**Action** a ∈ [-1, 1]², held for ``action_repeat`` control periods of ``TableII.control_dt``:
gait frequency λ̇ = λ̇max·(a[0] + 1)/2 and turning command g2 = φ0,max·a[1] — the two quantities the
paper's outer loops (velocity loop with integral action, attitude law (109)) compute. The baseline
:class:`PaperHifiPolicy` returns exactly those outputs, so with ``action_repeat = 1`` an episode
reproduces ``run_hifi`` (up to the float32 rounding of the action).

**Observation** (float32, 11, clipped to physical bounds): ex, ey (position point (44), ±region),
cos η, sin η, vt, vn, r (filtered, as the controller sees them), λ̇, ĝ2, Vx, Vy(t).

**Reward**: r_k = -Σ (w_e‖e‖² + w_p P⁺)·Δt over the step's control periods, P⁺ = Σᵢ max(uᵢφ̇ᵢ, 0)
[W/m] with the joint torques of the Rust joint law.

Episodes terminate when the solver or the controller refuses to go on (a link leaves the domain or
links overlap; ``info["status"]`` says why) or ‖e‖ > ``region``; they are truncated at ``duration``.
Cost: one step at 512×256 takes ≈ 0.1 s of wall time per control period (the coupled solver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usr_rs.envs.position_hold import Episode
from usr_rs.hifi.controller import AdjustedController, ControllerError, Measurement
from usr_rs.hifi.loop import STOP_ERRORS, ControlLoop, measure
from usr_rs.hifi.run import build_sim
from usr_rs.params.base import Params, param
from usr_rs.params.compose import Changed, Composite, part
from usr_rs.params.hifi import TableII, TableIIWeakCurrent


@dataclass(frozen=True)
class HifiEnvSettings(Params):
    """The coupled environment's control periods per step and its random start."""

    action_repeat: int = param(1, "", "control periods (TableII.control_dt) per env step", ge=1, integer=True)
    start_dy: tuple[float, float] = param(
        (-0.02, 0.02), "m", "reset: CM y offset from TableII.y0, uniform in this range"
    )
    start_eta_deg: tuple[float, float] = param((-5.0, 5.0), "deg", "reset: heading, uniform in this range")


@dataclass(frozen=True)
class HifiEnvConfig(Composite):
    """Environment settings; the robot, the fluid, the current and the inner loops are ``TableII``:
    the ``env`` settings (:class:`HifiEnvSettings`) and the ``episode`` (:class:`~usr_rs.envs.
    position_hold.Episode`, 20 s in a 1 m region; the joint power is per unit depth)."""

    env: HifiEnvSettings = part(HifiEnvSettings)
    episode: Episode = part(Episode, duration=20.0, region=1.0, w_p=Changed(0.01, unit="m/(W s)"))


class PositionHoldHifiEnv(gym.Env):
    """Station keeping in the coupled VPM/MBS simulation (module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        params: TableII | None = None,
        config: HifiEnvConfig | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.params = params if params is not None else TableIIWeakCurrent()
        self.config = config if config is not None else HifiEnvConfig()
        self.render_mode = render_mode
        self.g2_max = math.radians(self.params.phi0_max_deg)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        # physical bounds (observations are clipped to them): errors within the region, unit
        # heading vector, speeds and rates of the robot and the current
        big = 10.0
        r = self.config.region
        lo = [-r, -r, -1, -1, -big, -big, -big, 0.0, -self.g2_max, -big, -big]
        hi = [r, r, 1, 1, big, big, big, self.params.lam_dot_max, self.g2_max, big, big]
        self._obs_lo, self._obs_hi = np.array(lo, np.float32), np.array(hi, np.float32)
        self.observation_space = spaces.Box(self._obs_lo, self._obs_hi, dtype=np.float32)
        self.sim = None
        self.ctl: AdjustedController | None = None
        self._loop: ControlLoop | None = None
        self._signals: dict[str, float] = {}
        self._status = "ok"
        self._power = (0.0, 0.0)  # mean P, P⁺ over the last step [W/m]

    # ---- helpers --------------------------------------------------------------------------------
    def _measurement(self) -> Measurement:
        return measure(self.sim)

    def _observe(self) -> np.ndarray:
        s = self._signals
        t = self.sim.t
        cur = self.ctl.current
        vy = cur.vy(t)[0]
        o = np.array([s["ex"], s["ey"], math.cos(s["eta"]), math.sin(s["eta"]), s["vt"], s["vn"], s["r"],
                         s["lambda_dot"], s["g2"], cur.Vx, vy], dtype=np.float32)  # fmt: skip
        return np.clip(o, self._obs_lo, self._obs_hi)

    def _info(self) -> dict[str, Any]:
        s = self._signals
        return {"t": float(self.sim.t), "ex": float(s["ex"]), "ey": float(s["ey"]), "status": self._status,
                "paper_command": (float(s["lam_target"]), float(s["g2_cmd"])),
                "power": self._power[0], "power_pos": self._power[1]}  # fmt: skip

    def action_to_command(self, action: np.ndarray) -> tuple[float, float]:
        """(λ̇ target [rad/s], g2 [rad]) of an action in [-1, 1]²."""
        a = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
        return self.params.lam_dot_max * (a[0] + 1.0) / 2.0, self.g2_max * a[1]

    def command_to_action(self, command: tuple[float, float]) -> np.ndarray:
        """The action whose :meth:`action_to_command` is ``command`` (clipped to [-1, 1]²)."""
        a = np.array([2.0 * command[0] / self.params.lam_dot_max - 1.0, command[1] / self.g2_max])
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    # ---- gym API --------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        c = self.config
        dy = float(self.np_random.uniform(*c.start_dy))
        eta = float(self.np_random.uniform(*c.start_eta_deg))
        p = self.params.replace(y0=self.params.y0 + dy, eta0_deg=eta)
        self.sim = build_sim(p)
        self.ctl = AdjustedController(p)
        self._loop = ControlLoop(self.sim, self.ctl, p.control_dt, loads=False)
        self._status = "ok"
        self._power = (0.0, 0.0)
        self._signals = self.ctl.peek(self._measurement())
        return self._observe(), self._info()

    def step(self, action: np.ndarray):
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action!r}")
        command = self.action_to_command(action)
        c, p = self.config, self.params
        dt = p.control_dt
        reward, terminated = 0.0, False
        work = work_pos = elapsed = 0.0
        for _ in range(c.action_repeat):
            t0 = self.sim.t
            try:
                period = self._loop.period(command=command)
            except STOP_ERRORS as e:
                self._status = f"stopped at t = {t0:.3f} s: {e}"
                terminated = True
                break
            s, u = period.signals, period.u
            # P⁺ from the torques and rates at the end of the period
            phi_dot = np.diff(period.theta_dot)
            p_pos = float(np.sum(np.maximum(u * phi_dot, 0.0)))
            reward -= (c.w_e * (s["ex"] ** 2 + s["ey"] ** 2) + c.w_p * p_pos) * dt
            work, work_pos, elapsed = work + float(u @ phi_dot) * dt, work_pos + p_pos * dt, elapsed + dt
        self._power = (work / elapsed, work_pos / elapsed) if elapsed > 0 else (0.0, 0.0)
        if not terminated:
            try:
                self._signals = self.ctl.peek(self._measurement())
            except ControllerError as e:
                self._status = f"stopped at t = {self.sim.t:.3f} s: {e}"
                terminated = True
        if not terminated and math.hypot(self._signals["ex"], self._signals["ey"]) > c.region:
            self._status = f"left the region ‖e‖ > {c.region:g} m"
            terminated = True
        truncated = not terminated and self.sim.t >= c.duration - 1e-9
        return self._observe(), float(reward), terminated, truncated, self._info()

    def render(self):
        if self.render_mode != "rgb_array" or self.sim is None:
            return None
        from usr_rs.plots.animation import render_rgb

        nx, ny, h, x0, y0 = self.sim.grid()
        p = self.params
        return render_rgb(self.sim.vorticity(), self.sim.link_poses(), (x0, x0 + nx * h, y0, y0 + ny * h),
                          a=p.a, b=p.b, target=(p.xd, p.yd), t=self.sim.t)  # fmt: skip


class PaperHifiPolicy:
    """The paper's outer loops (Sec. VI-C) as a policy of ``usr_rs/PositionHoldHifi-v0``.

    Returns the action of the commands the adjusted controller computes at the current state
    (``info["paper_command"]``): with ``action_repeat = 1`` the episode is the ``run_hifi`` run.
    """

    def __init__(self, env: Any) -> None:
        self.env = env.unwrapped

    def __call__(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        return self.env.command_to_action(info["paper_command"])
