"""Table I: parameters of the ideal-case study (control-oriented model, eq. 10).

Joint coordinates in this model are prismatic displacements in metres (Sec. IV), so the gait
amplitude ``alpha`` and the turning bound ``phi0_max`` are lengths (docs/ideal.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usr_rs.params.base import Params, param
from usr_rs.params.compose import Changed, Composite, part
from usr_rs.params.parts import MAX_LINKS as MAX_LINKS  # largest N: dense N×N matrices
from usr_rs.params.parts import (
    CurrentParams,
    LinkChain,
    ModelCoefficients,
    Target,
    check_model_epsilon,
    model_epsilon,
)

#: Largest batch of guidance gains ``k_cases`` run together.
MAX_CASES = 100
#: Largest number of RK4 steps of one run (``duration / dt``): 10⁷ steps are ~10 h of wall time.
MAX_STEPS = 10**7
#: Largest number of recorded samples of one run (``duration / record_dt``): ~0.5 GB per case.
MAX_RECORDS = 10**6


def check_plan(t_end: float, dt: float, record_dt: float, t_name: str = "t_end") -> None:
    """Refuse a fixed-step run plan that cannot finish or cannot be recorded (``ValueError`` naming
    ``record_dt`` or ``t_name``): ``record_dt > t_end`` (no recorded interval; the step count would be
    rounded up to one interval), more than :data:`MAX_STEPS` RK4 steps of ``dt`` or more than
    :data:`MAX_RECORDS` recorded samples."""
    if record_dt > t_end * (1.0 + 1e-9):
        raise ValueError(
            f"record_dt must be <= {t_name} = {t_end:g} s (at least one recorded interval), got {record_dt!r}"
        )
    steps = t_end / dt
    if steps > MAX_STEPS * (1.0 + 1e-9):
        raise ValueError(
            f"{t_name} must be <= {MAX_STEPS * dt:g} s ({MAX_STEPS:.0e} RK4 steps of dt = {dt:g} s, the "
            f"step cap), got {t_end!r} ({steps:.3g} steps): shorten {t_name} or increase dt"
        )
    records = t_end / max(record_dt, dt)
    if records > MAX_RECORDS * (1.0 + 1e-9):
        raise ValueError(
            f"record_dt must be >= {t_end / MAX_RECORDS:g} s (at most {MAX_RECORDS:.0e} recorded samples "
            f"over {t_name} = {t_end:g} s), got {record_dt!r}"
        )


@dataclass(frozen=True)
class IdealGait(Params):
    """Lateral-undulation gait (12) of prismatic joints: α and φ0,max are lengths (Table II's
    :class:`~usr_rs.params.parts.Gait` has angles)."""

    alpha: float = param(0.07, "m", "gait amplitude α (prismatic joints)", gt=0.0)
    gamma1: float = param(1.0, "", "joint amplitude scaling γ1(i) (uniform)", gt=0.0)
    delta_deg: float = param(40.0, "deg", "phase shift δ between joints", gt=0.0, lt=180.0)
    phi0_max: float = param(
        0.126, "m", "turning offset bound of g2 = φ0,max·tanh(φ0/φ0,max) (40° on the link)", gt=0.0
    )

    @property
    def delta(self) -> float:
        """Phase shift δ in radians."""
        return math.radians(self.delta_deg)


@dataclass(frozen=True)
class IdealGains(Params):
    """Gains of the model-based controllers (13), (17), (19), (24), (30) and the Vd saturation."""

    k_phi1: float = param(3.0, "1/s", "joint controller gain Kφ,1 (13)", gt=0.0)
    k_phi2: float = param(6.0, "1/s²", "joint controller gain Kφ,2 (13)", gt=0.0)
    k_lambda1: float = param(2.0, "1/s", "velocity controller gain Kλ,1 (17)", gt=0.0)
    k_lambda2: float = param(2.0, "1/s", "velocity controller gain Kλ,2 (19)", gt=0.0)
    k_R: float = param(1.0, "1/s²", "attitude gain KR (30)", gt=0.0)
    K1: float = param(2.0, "1/s", "attitude gain K1 (30)", gt=0.0)
    K2: float = param(1.0, "1/s", "attitude gain K2 (30)", gt=0.0)
    K3: float = param(1.0, "1/s", "attitude gain K3 (30)", gt=0.0)
    k: float = param(
        0.05,
        "1/s",
        "guidance gain k: ux = -k ex, uy = -k ey (24); single-case runs, stability checks",
        gt=0.0,
    )
    k_cases: tuple[float, ...] = param(
        (0.025, 0.05, 0.1),
        "1/s",
        f"guidance gains run as one batch by the paper-ideal scenario (Fig. 5; 1 to {MAX_CASES} cases)",
        gt=0.0,
        min_len=1,
        max_len=MAX_CASES,
    )
    vd_max: float | None = param(
        0.3,
        "m/s",
        "bound of the C² saturation of Vd for far targets (Sec. VIII-A); None: no saturation",
        gt=0.0,
    )
    vd_knee: float = param(
        0.5,
        "",
        "Vd is left unchanged below vd_knee·vd_max (no steady-state bias near the target)",
        gt=0,
        lt=1,
    )

    @property
    def kx(self) -> float:
        """Guidance gain along x of (24), ``ux = -kx ex``: the ideal case's one gain ``k``."""
        return self.k

    @property
    def ky(self) -> float:
        """Guidance gain along y of (24), ``uy = -ky ey``: ``k`` (TableII's ``ky``)."""
        return self.k


@dataclass(frozen=True)
class ReferenceFilter(Params):
    """How the reference derivatives are obtained: exactly, or through the third-order filter."""

    derivatives: str = param(
        "exact",
        "",
        "reference derivatives: 'exact' (Lie) or 'lpf' (third-order filter)",
        choices=("exact", "lpf"),
    )
    filter_omega: float = param(10.0, "rad/s", "bandwidth ω of the third-order reference filter", gt=0.0)
    filter_zeta: float = param(1.0, "", "damping ζ of the reference filter ω³/((s+ω)(s²+2ζωs+ω²))", gt=0.0)


@dataclass(frozen=True)
class SingularGuards(Params):
    """Singular points: a case whose state reaches one of these is stopped and reported."""

    vd_min: float = param(1e-3, "m/s", "smallest admissible Vd (χ1 divides by λ2·Vd)", gt=0.0)
    g2_prime_min: float = param(1e-3, "", "smallest admissible g2'(φ0) (χ2 divides by it)", gt=0.0, lt=1.0)
    x_lambda_min: float = param(1e-4, "m²/s", "smallest admissible |Xλ| (ζ1 divides by it)", gt=0.0)
    psi_margin: float = param(1e-3, "", "stop when Ψ = 1 - cos(η - ηd) > 2 - psi_margin", gt=0.0, lt=1.0)


@dataclass(frozen=True)
class IdealPlan(Params):
    """The fixed-step RK4 run plan: step, length, recording and the tail window of the metrics."""

    dt: float = param(0.005, "s", "integration step (fixed-step RK4)", gt=0.0, le=0.1)
    duration: float = param(300.0, "s", f"simulated time (at most {MAX_STEPS:.0e} steps of dt)", gt=0.0)
    record_dt: float = param(
        0.1,
        "s",
        "recording interval (a multiple of dt; at most the tail window: metrics need 2 samples there)",
        gt=0.0,
    )
    tail_window: float = param(
        100.0,
        "s",
        "window at the end of the run over which tail metrics are taken (at most half the run)",
        gt=0,
    )

    def validate(self) -> None:
        check_plan(self.duration, self.dt, self.record_dt, "duration")
        ratio = self.record_dt / self.dt
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"record_dt must be a positive multiple of dt = {self.dt:g}, got {self.record_dt!r}"
            )
        # the tail metrics (scenarios/paper_ideal.py) use the last min(tail_window, duration/2)
        # seconds and need at least two recorded samples there
        window = min(self.tail_window, 0.5 * self.duration)
        if self.record_dt > window * (1.0 + 1e-9):
            raise ValueError(
                f"record_dt must be <= the tail window min(tail_window, duration/2) = {window:g} s "
                f"(tail_window = {self.tail_window:g} s, duration = {self.duration:g} s) so that the tail "
                f"metrics have at least two samples, got {self.record_dt!r}"
            )


@dataclass(frozen=True)
class TableI(Composite):
    """Ideal-case parameters, defaults from Table I of the paper (docs/ideal.md).

    Parts, in the order of the fields: the robot model (eq. 10; the coefficients are Table II's but
    N and the link mass), the current V = (Vx, Vy(t)), the target and initial condition (the paper
    gives none; documented choice), the gait (12), the gains, the reference derivatives, the
    singular-point guards and the run plan."""

    chain: LinkChain = part(
        LinkChain,
        n_links=Changed(10, doc="number of links N (at most 1000: the model builds dense N×N matrices)"),
    )
    model: ModelCoefficients = part(ModelCoefficients, m=Changed(1.56, doc="link mass"))
    stream: CurrentParams = part(CurrentParams, Vx=-0.08, vy_amp=0.02, vy_freq=0.2)
    target: Target = part(
        Target,
        xd=Changed(0.0, doc="target x"),
        yd=Changed(0.0, doc="target y"),
        x0=Changed(-2.34, doc="initial x of the CM (2.34 m behind the target, against the current)"),
        y0=1.0,
    )
    gait: IdealGait = part(IdealGait)
    gains: IdealGains = part(IdealGains)
    reference: ReferenceFilter = part(ReferenceFilter)
    guards: SingularGuards = part(SingularGuards)
    plan: IdealPlan = part(IdealPlan)

    def validate(self) -> None:
        check_model_epsilon(self.chain, self.model)
        if self.vd_max is not None and self.vd_max <= self.vd_min:
            raise ValueError(f"vd_max must be > vd_min = {self.vd_min:g}, got {self.vd_max!r}")

    @property
    def model_epsilon(self) -> float:
        """Position-point offset ε = -2(N-1)cp/(N m λ2), eq. (44)."""
        return model_epsilon(self.chain, self.model)

    @property
    def epsilon(self) -> float:
        """Position-point offset ε of eq. (44): the model's."""
        return self.model_epsilon
