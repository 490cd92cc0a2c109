"""Implementation-adjusted controllers for the high-fidelity study (Sec. VI-C, App. D).

Differences from the ideal-case stack (DESIGN.md §4):

(i)   no cancellation of the drag terms (ct, cn) in the joint, velocity and attitude laws;
(ii)  integral action in the velocity loop: ζ1* = ψ1 + Kλ1 z1 + Ki ∫z1;
(iii) the turning offset is commanded directly, g2 := uθ with (109)
      uθ = (λ1 r̂d − Kθ r̃ + r̂̇d − KR eR)/(λ2 Vd),  r̃ = r − r̂d;
(iv)  a third-order low-pass filter gives ĝ2 and its first two derivatives for the joint references,
      and (as in Sec. VII-A) a second one gives r̂d and r̂̇d from the measured rd;
(v)   Vd saturated smoothly for far targets: Vd ← Vmax·tanh(Vd/Vmax).

Heading is the mean link angle (62); velocities are relative to the current, as in (10).
The controller's own states (λ, λ̇, ∫z1, filter states) are advanced once per control call with
exact discretisations of their linear parts, so the very stiff λ̇ loop of Table II (Kλ2 = 2000 1/s)
stays stable at any control period.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from usr_rs._core import snake_matrices
from usr_rs.controllers import gait
from usr_rs.controllers.filters import state_space
from usr_rs.params.hifi import TableII


class ControllerError(RuntimeError):
    """The controller met a singular point (Vd → 0, |Xλ| → 0) or produced a non-finite torque."""


@dataclass
class ReferenceFilter3:
    """Third-order reference model ω³/((s+ω)(s²+2ζωs+ω²)) (ζ = 1) in state-space form.

    The state (y, ẏ, ÿ) is advanced exactly (zero-order hold on the input) with a cached
    matrix exponential, so the filter is stable for any step.
    """

    omega: float
    zeta: float = 1.0
    x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    _cache: dict = field(default_factory=dict, repr=False)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of the filter, from :func:`usr_rs.controllers.filters.state_space`."""
        a, b, _, _ = state_space(self.omega, self.zeta)
        return a, b[:, 0]

    def reset(self, y0: float) -> None:
        self.x = np.array([y0, 0.0, 0.0])

    def step(self, u: float, dt: float) -> None:
        key = round(dt, 15)
        if key not in self._cache:
            from scipy.linalg import expm

            a, b = self.matrices()
            m = np.zeros((4, 4))
            m[:3, :3] = a * dt
            m[:3, 3] = b * dt
            e = expm(m)
            self._cache[key] = (e[:3, :3], e[:3, 3])
        ad, bd = self._cache[key]
        self.x = ad @ self.x + bd * u


@dataclass
class Measurement:
    """What the controller sees at one instant (all SI units).

    ``theta``/``theta_dot``: absolute link angles and rates (N,); ``phi``/``phi_dot``: joint angles
    and rates (N-1,); ``p``/``p_dot``: CM position and velocity (2,).
    """

    t: float
    p: np.ndarray
    p_dot: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    phi: np.ndarray
    phi_dot: np.ndarray


class AdjustedController:
    """The controller of Sec. VI-C / App. D driving the N-link multibody model.

    Call :meth:`references` once per control period with a :class:`Measurement`; it returns the
    joint references (φd, φ̇d, φ̈d) for the joint law (13), which runs inside the Rust coupled loop
    at every fluid step (``CoupledSim.set_joint_pd``), and records the signals in :attr:`signals`.
    """

    def __init__(self, p: TableII, *, vy=None, vy_dot=None):
        self.p = p
        n = p.n_links
        mats = dict(snake_matrices(n))
        self.B_bar = mats["B_bar"]
        self.B_bar_e = self.B_bar.sum(axis=1, keepdims=True)  # B̄ē as an (n, 1) column
        self.e = np.ones(n - 1)
        self.alpha = math.radians(p.alpha_deg) * p.gamma1
        self.delta = math.radians(p.delta_deg)
        self.g2_max = math.radians(p.phi0_max_deg)
        self.idx = np.arange(n - 1)
        self.eps = p.epsilon
        self.vy = vy or (lambda t: -p.vy_amp * math.sin(p.vy_freq * t))
        self.vy_dot = vy_dot or (lambda t: -p.vy_amp * p.vy_freq * math.cos(p.vy_freq * t))
        self.lam = 0.0
        self.lam_dot = 0.0
        self.integral = 0.0
        self.g2_filter = ReferenceFilter3(p.lpf_omega)
        self.rd_filter = ReferenceFilter3(p.lpf_omega)
        # Measured CM velocity, mean link rate and mean link angle oscillate at the gait frequency
        # (8 links: (62) is a poor heading); the outer loops see them through third-order LPFs.
        self.meas_filters = [ReferenceFilter3(p.meas_omega) for _ in range(4)]
        self._initialised = False
        self.signals: dict[str, float] = {}

    # ---- state (checkpoints) ------------------------------------------------------------------
    def _filters(self) -> tuple[ReferenceFilter3, ...]:
        return (self.g2_filter, self.rd_filter, *self.meas_filters)

    def state_size(self) -> int:
        """Length of :meth:`state`: λ, λ̇, ∫z1, the initialised flag and 3 per filter."""
        return 4 + 3 * len(self._filters())

    def state(self) -> np.ndarray:
        """Everything the next :meth:`references` call depends on, as one float array.

        Layout: ``[λ, λ̇, ∫z1, initialised (0/1), g2 filter (y, ẏ, ÿ), rd filter (3),
        measurement filters (4 × 3)]``; :meth:`set_state` restores it exactly.
        """
        filt = [np.asarray(f.x, dtype=float) for f in self._filters()]
        return np.concatenate([[self.lam, self.lam_dot, self.integral, float(self._initialised)], *filt])

    def set_state(self, s: np.ndarray) -> None:
        """Restore a state from :meth:`state`; ``ValueError`` for a wrong length or non-finite values."""
        s = np.asarray(s, dtype=float)
        n = self.state_size()
        if s.shape != (n,):
            raise ValueError(f"controller state must have shape ({n},), got {s.shape}")
        if not np.all(np.isfinite(s)):
            raise ValueError("controller state must be finite")
        if s[3] not in (0.0, 1.0):
            raise ValueError(f"controller state[3] (initialised flag) must be 0 or 1, got {s[3]!r}")
        self.lam, self.lam_dot, self.integral = float(s[0]), float(s[1]), float(s[2])
        self._initialised = bool(s[3])
        for i, f in enumerate(self._filters()):
            f.x = np.array(s[4 + 3 * i : 7 + 3 * i])

    # ---- references ---------------------------------------------------------------------------
    def _gait(self, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """α sin(λ + (i-1)δ) and its first two λ-derivatives (eq. 12), via controllers.gait."""
        # the turning offset here is ĝ2 from the LPF, not g2(φ0): take only the sinusoid (φ0 = 0)
        t = gait.gait(np.array([lam]), np.zeros(1), j=self.idx[:, None], alpha_gamma=self.alpha,
                      delta=self.delta, phi0_max=1.0)  # fmt: skip
        return t.a1[:, 0], t.phid_l[:, 0], -t.a1[:, 0]

    def _vd_sat(self, vd: float) -> tuple[float, float]:
        """Smooth saturation of Vd and its slope."""
        vmax = self.p.vd_max
        if vmax is None:
            return vd, 1.0
        th = math.tanh(vd / vmax)
        return vmax * th, 1.0 - th * th

    def references(
        self, m: Measurement, dt: float, command: tuple[float, float] | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint references (12) for the measurement ``m``; advances the controller states by ``dt``.

        ``command = (λ̇ target [rad/s], turning command g2 [rad])`` replaces the two outputs of the
        outer loops (velocity loop and attitude law (109)), clipped to [0, λ̇max] and ±φ0,max; the
        gait generator, the LPF on g2 and the measurement filters run as usual. This is the action
        of ``usr_rs/PositionHoldHifi-v0``; ``None`` runs the paper's controller.
        """
        p = self.p
        n = p.n_links
        # (62): heading = mean link angle (unwrapped), filtered like the rates
        raw = (float(m.p_dot[0]), float(m.p_dot[1]), float(np.mean(m.theta_dot)), float(np.mean(m.theta)))
        if not self._initialised:
            for f, v in zip(self.meas_filters, raw, strict=True):
                f.reset(v)
        pdx, pdy, r, eta = (f.x[0] for f in self.meas_filters)
        self._raw = raw
        p_dot = np.array([pdx, pdy])
        vx, vy = p.Vx, self.vy(m.t)
        vy_dot = self.vy_dot(m.t)
        c, s = math.cos(eta), math.sin(eta)
        rel = p_dot - np.array([vx, vy])
        vt = rel[0] * c + rel[1] * s
        vn = -rel[0] * s + rel[1] * c
        # position point (44) and guidance (24)
        ex = m.p[0] + self.eps * c - p.xd
        ey = m.p[1] + self.eps * s - p.yd
        ex_dot = p_dot[0] - self.eps * s * r
        ey_dot = p_dot[1] + self.eps * c * r
        ux, uy = -p.kx * ex, -p.ky * ey
        ux_dot, uy_dot = -p.kx * ex_dot, -p.ky * ey_dot
        ax = ux - vx
        if ax <= 0.0:
            raise ControllerError(
                f"ux - Vx = {ax:.3g} <= 0 at t = {m.t:.3f} s: the guidance law needs the robot to approach "
                "against the current (DESIGN.md §3)"
            )
        vd_raw = math.hypot(ax, uy)
        vd_raw_dot = (ax * ux_dot + uy * uy_dot) / vd_raw
        vd, slope = self._vd_sat(vd_raw)
        vd_dot = slope * vd_raw_dot
        if vd < 1e-6:
            raise ControllerError(f"Vd = {vd:.3g} m/s -> 0 at t = {m.t:.3f} s (singular attitude law)")
        eta_d = math.atan2(uy, ax)
        rd = (ax * uy_dot - uy * ux_dot) / (ax * ax + uy * uy)
        first = not self._initialised
        if first:
            self.rd_filter.reset(rd)
            self._initialised = True
        rd_hat, rd_hat_dot = self.rd_filter.x[0], self.rd_filter.x[1]
        e_R = math.sin(eta - eta_d)
        # (109): turning offset commanded directly
        u_theta = p.turn_gain * (
            (p.lambda1 * rd_hat - p.K_theta * (r - rd_hat) + rd_hat_dot - p.k_R * e_R) / (p.lambda2 * vd)
        )
        g2_cmd = self.g2_max * math.tanh(u_theta / self.g2_max)
        if command is not None:
            g2_cmd = float(np.clip(command[1], -self.g2_max, self.g2_max))
        if first:
            self.g2_filter.reset(g2_cmd)
        g2, g2_dot, g2_ddot = self.g2_filter.x
        # velocity loop with integral action, no ct cancellation
        a_l, da_l, dda_l = self._gait(self.lam)
        phi_d = a_l + g2
        k_p = p.cp / (n * p.m)
        x_lam = float(gait.x_lambda(phi_d[:, None], da_l[:, None], self.B_bar, k_p)[0])
        # X̃φ multiplies ĝ̇2 directly here (g2 is commanded), so g2' = 1
        x_phi = float(gait.x_phi_tilde(phi_d[:, None], 1.0, self.B_bar_e, k_p)[0])
        if abs(x_lam) < 1e-9:
            raise ControllerError(f"|Xλ| = {abs(x_lam):.3g} -> 0 at t = {m.t:.3f} s")
        z1 = vt - vd
        psi1 = 2 * k_p * float(self.e @ m.phi) * vn + r * (vx * s - vy * c) - vy_dot * s - vd_dot
        zeta1 = (psi1 + p.k_lambda1 * z1 + p.k_i * self.integral - x_phi * g2_dot) / x_lam
        # joint references (12) and joint law (13) without the cn/cp cancellation
        z2 = self.lam_dot - zeta1
        # λ̈ = uλ = -Kλ2 z2 + Xλ z1 (19) without ζ̇1 (unavailable here), written as a first-order
        # lag towards the clamped target so that the feedforward φ̈d matches the λ actually used.
        lam_target = self._lam_target(zeta1, x_lam, z1)
        if command is not None:
            lam_target = float(np.clip(command[0], 0.0, p.lam_dot_max))
        # λ̇ reaches the target within 1/Kλ2 = 0.5 ms, far inside the control period: the references
        # handed to the in-loop joint law (extrapolated to second order over the period) use the
        # settled λ̇; extrapolating the initial impulse uλ over 10 ms would drive φd far off the gait.
        lam_dot_ref = lam_target
        phi_d_dot = da_l * lam_dot_ref + g2_dot
        phi_d_ddot = dda_l * lam_dot_ref**2 + g2_ddot
        refs = (phi_d, phi_d_dot, phi_d_ddot)
        if not all(np.all(np.isfinite(r)) for r in refs):
            raise ControllerError(f"non-finite joint reference at t = {m.t:.3f} s")
        self.signals = {
            "eta": eta, "r": r, "vt": vt, "vn": vn, "ex": ex, "ey": ey, "Vd": vd, "Vd_raw": vd_raw,
            "eta_d": eta_d, "rd": rd, "rd_hat": rd_hat, "eR": e_R, "g2": g2, "g2_cmd": g2_cmd,
            "z1": z1, "z2": z2, "lambda_dot": self.lam_dot, "X_lambda": x_lam, "zeta1": zeta1,
            "psi1": psi1, "lam_target": lam_target,
            "eta_raw": raw[3], "r_raw": raw[2],
        }  # fmt: skip
        self._advance(dt, lam_target, z1, g2_cmd, rd)
        return refs

    def peek(self, m: Measurement) -> dict[str, float]:
        """The signals :meth:`references` would record at ``m`` (incl. the paper's commands
        ``lam_target`` and ``g2_cmd``), without advancing this controller's states."""
        probe = copy.deepcopy(self)
        probe.references(m, 0.0)
        return probe.signals

    def _lam_target(self, zeta1: float, x_lam: float, z1: float) -> float:
        """Equilibrium of λ̈ = -Kλ2(λ̇ - ζ1) + Xλ z1, clamped to the physical range [0, λ̇max].

        The clamp is a departure from the paper: with Table II's gains a centimetre-per-second
        velocity error otherwise commands a gait of several hertz.
        """
        return float(np.clip(zeta1 + x_lam * z1 / self.p.k_lambda2, 0.0, self.p.lam_dot_max))

    def _advance(self, dt: float, target: float, z1: float, g2_cmd: float, rd: float) -> None:
        """Advance λ, λ̇ (exact for λ̈ = Kλ2(target - λ̇)), ∫z1 and the two filters."""
        k2 = self.p.k_lambda2
        decay = math.exp(-k2 * dt)
        lam_dot_new = target + (self.lam_dot - target) * decay
        # exact integral of λ̇ over the step
        self.lam += target * dt + (self.lam_dot - target) * (1.0 - decay) / k2
        self.lam_dot = lam_dot_new
        # Anti-windup: integrate only while the frequency command is not clamped.
        if 0.0 < target < self.p.lam_dot_max:
            self.integral = float(np.clip(self.integral + z1 * dt, -100.0, 100.0))
        self.g2_filter.step(g2_cmd, dt)
        self.rd_filter.step(rd, dt)
        for f, v in zip(self.meas_filters, self._raw, strict=True):
            f.step(v, dt)
