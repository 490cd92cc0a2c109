"""Table II: parameters of the high-fidelity study (VPM fluid + N-link multibody model, Sec. VI, VIII).

Decisions on the paper's gaps (docs/hifi.md, Decisions): Table II's "K1 = 100" is the heading-rate gain Kθ
of (109); links are ellipses with semi-axes a, b = 0.2a and joints c beyond each tip (half link length
l = a + c); joints are revolute here, so α and φ0,max are angles; ν = Vm·2a/Re with Vm = 0.16 m/s;
the target position is not printed: (0.3, 0.5) m for the position point (44), i.e. the CM
settles near x = 1.15 m (a target at (1.0, 0.5) would put the head outside the domain).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usr_rs.params.base import Params, param

#: Largest number of links (the MBS builds dense N×N matrices).
MAX_LINKS = 1000
#: Largest number of grid cells along one axis, and in the grid (~1 GB per float64 field).
MAX_CELLS_AXIS = 16384
MAX_CELLS = 2**27
#: Largest number of fluid steps of one run (``duration / dt_max``; ~10⁶ steps are ~1.5 h at 512×256).
MAX_FLUID_STEPS = 10**7
#: Largest number of animation frames of one run.
MAX_FRAMES = 100_000


@dataclass(frozen=True)
class TableII(Params):
    """High-fidelity parameters, defaults from Table II and Sec. VIII-A of the paper."""

    # --- swimmer geometry and densities ---
    n_links: int = param(
        8, "", "number of links N (at most 1000: the MBS builds dense N×N matrices)", ge=2, le=MAX_LINKS
    )
    a: float = param(0.03125, "m", "ellipse semi-major axis a", gt=0.0)
    b_ratio: float = param(0.2, "", "semi-minor axis as a fraction of a (b = b_ratio·a)", gt=0.0, le=1.0)
    c: float = param(0.01, "m", "distance from the ellipse tip to the joint", ge=0.0)
    rho_f: float = param(997.0, "kg/m²", "fluid density (per unit depth)", gt=0.0)
    rho_s: float = param(997.0, "kg/m²", "solid density (per unit depth)", gt=0.0)
    # --- model coefficients used by the controllers (Table II) ---
    m: float = param(0.61, "kg", "link mass used by the controllers", gt=0.0)
    ct: float = param(4.45, "kg/s", "tangential drag coefficient", gt=0.0)
    cn: float = param(17.3, "kg/s", "normal drag coefficient", gt=0.0)
    cp: float = param(35.7, "kg/s", "propulsion coefficient", gt=0.0)
    lambda1: float = param(6.0, "1/s", "yaw damping coefficient λ1", gt=0.0)
    lambda2: float = param(120.0, "1/(m s)", "yaw propulsion coefficient λ2", gt=0.0)
    # --- gait ---
    alpha_deg: float = param(40.0, "deg", "gait amplitude α (revolute joints)", gt=0.0, lt=90.0)
    gamma1: float = param(1.0, "", "joint amplitude scaling γ1(i)", gt=0.0)
    delta_deg: float = param(60.0, "deg", "phase shift δ between joints", gt=0.0, lt=180.0)
    phi0_max_deg: float = param(20.0, "deg", "turning offset bound φ0,max", gt=0.0, lt=90.0)
    # --- gains (Table II, App. D) ---
    # Table II prints Kφ1 = Kφ2 = 2 with the joint law scaled by m = 0.61 kg. In the multibody model
    # the link inertias are ~1e-3 kg·m²/m, so that law has a 1 rad/s slow joint pole and cannot
    # track a 1 Hz gait (measured joint error > 1 rad). Re-tuned (ω_n = 50 rad/s, ζ = 1) with the
    # law scaled by a joint inertia; set joint_scale=0.61, k_phi1=2, k_phi2=2 for the printed law.
    k_phi1: float = param(100.0, "1/s", "joint gain Kφ,1 (Table II prints 2; see comment)", gt=0.0)
    k_phi2: float = param(2500.0, "1/s²", "joint gain Kφ,2 (Table II prints 2; see comment)", gt=0.0)
    joint_scale: float = param(
        0.005, "kg·m²/m", "scale of the joint law u = s (DDᵀ)⁻¹ ū in place of m (Table II: m)", gt=0.0
    )
    u_max: float = param(100.0, "N·m/m", "joint torque saturation", gt=0.0)
    k_lambda1: float = param(1000.0, "1/s", "velocity gain Kλ,1", gt=0.0)
    k_lambda2: float = param(2000.0, "1/s", "velocity gain Kλ,2", gt=0.0)
    k_i: float = param(200.0, "1/s²", "velocity-loop integral gain (VI-C (ii); not printed)", ge=0.0)
    k_R: float = param(200.0, "1/s²", "attitude gain KR", gt=0.0)
    K_theta: float = param(100.0, "1/s", "heading-rate gain Kθ of (109) (Table II's 'K1')", gt=0.0)
    turn_gain: float = param(
        1.0,
        "",
        "scale of the turning command (109); the MBS turns ~10x slower per radian than λ2 implies",
        gt=0.0,
    )
    kx: float = param(0.1, "1/s", "guidance gain along x: ux = -kx ex", gt=0.0)
    ky: float = param(0.2, "1/s", "guidance gain along y: uy = -ky ey", gt=0.0)
    vd_max: float | None = param(0.16, "m/s", "saturation of Vd for far targets (None: off)", gt=0.0)
    epsilon_pp: float | None = param(
        None,
        "m",
        "position-point offset ε of (44) used by the guidance (None: the model value −2(N−1)cp/(Nmλ2))",
        lt=0.0,
    )
    lam_dot_max: float = param(
        4.0 * math.pi, "rad/s", "upper bound of the gait frequency λ̇ (physical actuator limit)", gt=0.0
    )
    meas_omega: float = param(
        3.0,
        "rad/s",
        "bandwidth of the third-order LPFs on the measured CM velocity and mean link rate",
        gt=0.0,
    )
    lpf_omega: float = param(
        10.0, "rad/s", "bandwidth of the third-order LPF giving ĝ2 and derivatives", gt=0.0
    )
    # --- current ---
    Vx: float = param(-0.5, "m/s", "constant current along x")
    vy_amp: float = param(0.01, "m/s", "amplitude A of Vy(t) = -A sin(ω t)", ge=0.0)
    vy_freq: float = param(0.1, "rad/s", "angular frequency ω of Vy(t)", ge=0.0)
    # --- target and start ---
    # The target is for the position point (44), |ε| = 0.85 m behind the CM for Table II: a target
    # xd = 1.0 would put the CM at 1.85 m and the head outside the 2 m domain (docs/hifi.md, item 6).
    xd: float = param(0.3, "m", "target x of the position point (44) (not printed in the paper)")
    yd: float = param(0.5, "m", "target y (not printed in the paper)")
    x0: float = param(0.50, "m", "initial x of the CM")
    y0: float = param(0.525, "m", "initial y of the CM")
    eta0_deg: float = param(0.0, "deg", "initial heading", gt=-180.0, lt=180.0)
    # --- fluid solver ---
    nx: int = param(512, "", f"grid cells along x (16 to {MAX_CELLS_AXIS})", ge=16, le=MAX_CELLS_AXIS)
    ny: int = param(256, "", f"grid cells along y (16 to {MAX_CELLS_AXIS})", ge=16, le=MAX_CELLS_AXIS)
    lx: float = param(2.0, "m", "domain length along x", gt=0.0)
    ly: float = param(1.0, "m", "domain length along y", gt=0.0)
    Re: float = param(100.0, "", "Reynolds number Vm·2a/ν as the paper defines it", gt=0.0)
    Vm: float = param(0.16, "m/s", "velocity scale of Re (maximal tangential velocity reference)", gt=0.0)
    lambda_f: float = param(1e4, "1/s", "penalization factor λf", gt=0.0)
    dt_max: float = param(0.001, "s", "maximal time step Δt_max", gt=0.0)
    lcfl: float = param(0.1, "", "Lagrangian CFL number", gt=0.0, le=1.0)
    added_mass: float = param(
        2.0, "kg/m", "added-mass estimate per link for the partitioned-coupling correction", ge=0.0
    )
    n_sub: int = param(
        10, "", "MBS sub-steps per fluid step (joint loop closed per sub-step; at most 1000)", ge=1, le=1000
    )
    control_dt: float = param(
        0.01, "s", "control period of the outer (Python) loops (at most duration/2, at least dt_max)", gt=0.0
    )
    duration: float = param(
        100.0, "s", f"simulated time (at most {MAX_FLUID_STEPS:.0e} fluid steps of dt_max)", gt=0.0
    )
    animation_every: float | None = param(
        None,
        "s",
        "interval of animation frames (None: no animation.gif; needs --out; control_dt to duration)",
        gt=0.0,
    )
    checkpoint_every: float | None = param(
        5.0, "s", "interval of checkpoints in simulated seconds (None: only at the end)", gt=0.0
    )

    @property
    def b(self) -> float:
        """Semi-minor axis b = b_ratio·a [m]."""
        return self.b_ratio * self.a

    @property
    def half_length(self) -> float:
        """Half link length l = a + c [m] (joints sit c beyond each tip)."""
        return self.a + self.c

    @property
    def nu(self) -> float:
        """Kinematic viscosity ν = Vm·2a/Re [m²/s]."""
        return self.Vm * 2.0 * self.a / self.Re

    @property
    def h(self) -> float:
        """Grid spacing [m] (square cells are required)."""
        return self.lx / self.nx

    @property
    def epsilon(self) -> float:
        """Position-point offset ε = -2(N-1)cp/(N m λ2), eq. (44), unless ``epsilon_pp`` overrides it.

        The model value decouples the sway of the control-oriented model (v̄n = vn + εr). For Table II
        it is −0.85 m, longer than the robot, and the geometry limit ky|ε| < ux − Vx then caps ky
        (``usr-rs check-gains``, row ``geom``); a shorter lever arm trades the exact decoupling of
        the model for a higher admissible ky.
        """
        if self.epsilon_pp is not None:
            return self.epsilon_pp
        n = self.n_links
        den = n * self.m * self.lambda2
        return -2.0 * (n - 1) * self.cp / den if den > 0.0 else -math.inf

    def validate(self) -> None:
        if not math.isclose(self.lx / self.nx, self.ly / self.ny, rel_tol=1e-9):
            raise ValueError(
                "grid cells must be square: "
                f"lx/nx = {self.lx / self.nx:g} m but ly/ny = {self.ly / self.ny:g} m"
            )
        nu = self.Vm * 2.0 * self.a / self.Re
        if not (math.isfinite(nu) and nu > 0.0):
            raise ValueError(
                f"Vm, a, Re must give a finite viscosity ν = Vm·2a/Re > 0, got Vm = {self.Vm!r}, "
                f"a = {self.a!r}, Re = {self.Re!r} (ν = {nu!r})"
            )
        if not math.isfinite(self.epsilon):
            raise ValueError(
                f"n_links, cp, m, lambda2 must give a finite ε = -2(N-1)cp/(N m λ2), got cp = {self.cp!r}, "
                f"m = {self.m!r}, lambda2 = {self.lambda2!r}"
            )
        if self.nx * self.ny > MAX_CELLS:
            raise ValueError(
                f"nx·ny must be <= {MAX_CELLS} cells (~1 GB per field), got nx = {self.nx}, ny = {self.ny}"
            )
        self.check_run_plan()

    def check_run_plan(self) -> None:
        """Refuse run plans that produce nothing or cannot finish (``ValueError`` naming the fields):
        fewer than two control periods in ``duration`` (no metrics, no figures), a control period
        shorter than one fluid step (``dt_max``: the requested fluid step would never be used),
        more than :data:`MAX_FLUID_STEPS` fluid steps, animation frames outside [control_dt, duration]
        (frames are written at most once per control period) and more than :data:`MAX_FRAMES` of them.
        """
        tol = 1.0 + 1e-9
        if 2.0 * self.control_dt > self.duration * tol:
            raise ValueError(
                f"control_dt must be <= duration/2 = {self.duration / 2:g} s (the metrics need at least two "
                f"control periods; duration = {self.duration:g} s), got {self.control_dt!r}"
            )
        if self.dt_max > self.control_dt * tol:
            raise ValueError(
                f"dt_max must be <= control_dt = {self.control_dt:g} s (each control period is at least one "
                f"fluid step), got {self.dt_max!r}"
            )
        steps = self.duration / self.dt_max
        if steps > MAX_FLUID_STEPS * tol:
            raise ValueError(
                f"duration must be <= {MAX_FLUID_STEPS * self.dt_max:g} s ({MAX_FLUID_STEPS:.0e} fluid "
                f"steps of dt_max = {self.dt_max:g} s, the step cap), got {self.duration!r} "
                f"({steps:.3g} steps)"
            )
        if self.animation_every is not None:
            if not self.control_dt / tol <= self.animation_every <= self.duration * tol:
                raise ValueError(
                    f"animation_every must be in [control_dt, duration] = [{self.control_dt:g}, "
                    f"{self.duration:g}] s (frames are written once per control period; none after the "
                    f"end), got {self.animation_every!r}"
                )
            if self.duration / self.animation_every > MAX_FRAMES * tol:
                raise ValueError(
                    f"animation_every must be >= {self.duration / MAX_FRAMES:g} s (at most {MAX_FRAMES} "
                    f"frames over duration = {self.duration:g} s), got {self.animation_every!r}"
                )
        if self.checkpoint_every is not None and self.checkpoint_every < self.control_dt / tol:
            raise ValueError(
                f"checkpoint_every must be >= control_dt = {self.control_dt:g} s (checkpoints are written at "
                f"the end of a control period) or None, got {self.checkpoint_every!r}"
            )


@dataclass(frozen=True)
class TableIIWeakCurrent(TableII):
    """The documented second case: a −0.05 m/s current that matches the paper's ±0.16 m/s
    forward-velocity range, with a controller tuned to the coupled model (docs/hifi.md, The two
    documented cases).

    - Position point ε = −0.2 m (``epsilon_pp``) instead of the model's −0.85 m: the geometry limit
      ky|ε| < ux − Vx (``usr-rs check-gains``, row ``geom``) with |ε| = 0.85 m caps ky at ~0.03 for
      this current (ky = 0.05 went unstable at the target); with 0.2 m, Table II's kx = 0.1 and
      ky = 0.1 give a geometry gain of 0.4. The target moves with it: xd = 0.95 m puts the CM at
      ≈ 1.15 m as before.
    - KR = 5, Kθ = 5: the heading is measured through a third-order LPF at 3 rad/s (about 1 s of
      delay, needed against the gait's oscillation of the mean link angle); Table II's KR = 200,
      Kθ = 100 saturate the turning offset on ~2° errors, and KR = 20, Kθ = 10 start a growing
      heading oscillation at ~2.9 rad/s (measured).
    """

    Vx: float = param(-0.05, "m/s", "constant current along x")
    kx: float = param(0.1, "1/s", "guidance gain along x: ux = -kx ex", gt=0.0)
    ky: float = param(0.1, "1/s", "guidance gain along y: uy = -ky ey", gt=0.0)
    k_R: float = param(5.0, "1/s²", "attitude gain KR", gt=0.0)
    K_theta: float = param(5.0, "1/s", "heading-rate gain Kθ of (109)", gt=0.0)
    epsilon_pp: float | None = param(
        -0.2, "m", "position-point offset ε of (44) (None: the model value −2(N−1)cp/(Nmλ2))", lt=0.0
    )
    xd: float = param(0.95, "m", "target x of the position point (44): the CM settles near 1.15 m")
