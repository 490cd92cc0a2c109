"""Energy accounting of the joint actuators: power, energy, power on station, cost of transport.

Pure numpy; every function takes sampled signals with an optional leading case axis::

    t      (T,) or (..., T)        sample times [s], strictly increasing
    u      (..., T, n)             joint forces/torques (N in model (10), N·m/m in the MBS)
    φ̇      (..., T, n)             joint rates (m/s in model (10), rad/s in the MBS)
    P      (..., T)                joint power, from :func:`joint_power`

Definitions (docs/energy.md):

- joint power            P(t) = Σᵢ uᵢ φ̇ᵢ  (the rate of work the joints do on the body; for the MBS
  this is exactly the power of the ``-Dᵀu`` term of (57a), ``SnakeMBS.joint_power``);
- positive power         P⁺(t) = Σᵢ max(uᵢ φ̇ᵢ, 0) (per joint: an actuator cannot pass the energy
  one joint absorbs to another; ``per_joint=False`` gives max(P, 0));
- mean power             P̄ = ∫ P dt / (t1 - t0) over a window (trapezoid rule);
- power on station       ∫ P 1[|e| < R] dt / ∫ 1[|e| < R] dt, the energy per unit time spent while
  the position error is inside a disc of radius R (nan if the robot is never on station);
- cost of transport      CoT = E / (N m · d), E = ∫ P⁺ dt, d = path length of the CM, N m the total
  mass: J/(kg·m) = m/s² (no weight term: a neutrally buoyant robot has none; divide by g for the
  usual dimensionless number).

Integration is the trapezoid rule on the samples. For loads held constant over each step (zero-order
hold, as in ``SnakeMBS.step``) the exact work is Σ u_k·(φ_{k+1} - φ_k): :func:`held_work` computes it
from sampled angles, :func:`joint_energy` with ``hold=True`` a second-order estimate from sampled rates;
the plain trapezoid rule of u_k·φ̇_k is then only first-order accurate in the step.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

__all__ = [
    "EnergyMetrics",
    "cost_of_transport",
    "cumulative_energy",
    "energy",
    "energy_arrays",
    "energy_metrics",
    "held_work",
    "joint_energy",
    "joint_power",
    "mean_power",
    "path_length",
    "positive_power",
    "station_power",
    "time_on_station",
]


# ------------------------------------------------------------------------------------------------
# input checks (ValueError naming the argument)


def _arr(x: npt.ArrayLike, name: str, min_ndim: int = 1) -> Array:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be a numeric array, got {x!r}") from e
    if a.ndim < min_ndim:
        raise ValueError(f"{name} must have at least {min_ndim} dimension(s), got shape {a.shape}")
    return a


def _joint_pair(u: npt.ArrayLike, phi_dot: npt.ArrayLike) -> tuple[Array, Array]:
    u_, v_ = _arr(u, "u"), _arr(phi_dot, "phi_dot")
    if u_.shape != v_.shape:
        raise ValueError(f"u and phi_dot must have the same shape (..., T, n), got {u_.shape} and {v_.shape}")
    return u_, v_


def _time(t: npt.ArrayLike, shape: tuple[int, ...], name: str = "signal") -> Array:
    """t as an array broadcastable to ``shape`` (..., T); checks length and monotonicity."""
    t_ = _arr(t, "t")
    if t_.shape[-1] != shape[-1]:
        raise ValueError(f"t must have {shape[-1]} samples (the last axis of {name}), got shape {t_.shape}")
    if t_.shape[-1] < 2:
        raise ValueError(f"t must have at least 2 samples, got {t_.shape[-1]}")
    try:
        np.broadcast_shapes(t_.shape, shape)
    except ValueError:
        msg = f"t of shape {t_.shape} does not broadcast against {name} of shape {shape}"
        raise ValueError(msg) from None
    dt = np.diff(t_, axis=-1)
    if not np.all(dt > 0):
        raise ValueError("t must be strictly increasing (and finite)")
    return t_


def _window_mask(t: Array, window: tuple[float, float] | None) -> Array:
    if window is None:
        return np.ones(t.shape, dtype=bool)
    try:
        t0, t1 = (float(w) for w in window)
    except (TypeError, ValueError):
        raise ValueError(f"window must be a pair (t0, t1) of times [s], got {window!r}") from None
    if not t1 > t0:
        raise ValueError(f"window must satisfy t1 > t0, got {window!r}")
    return (t >= t0) & (t <= t1)


def _trapz_masked(y: Array, t: Array, mask: Array) -> Array:
    """∫ y dt over the intervals whose both ends are in ``mask`` (trapezoid), along the last axis."""
    seg = mask[..., 1:] & mask[..., :-1]
    dt = np.diff(t, axis=-1)
    return np.sum(np.where(seg, 0.5 * (y[..., 1:] + y[..., :-1]) * dt, 0.0), axis=-1)


def _duration(t: Array, mask: Array) -> Array:
    seg = mask[..., 1:] & mask[..., :-1]
    return np.sum(np.where(seg, np.diff(t, axis=-1), 0.0), axis=-1)


# ------------------------------------------------------------------------------------------------
# power


def joint_power(u: npt.ArrayLike, phi_dot: npt.ArrayLike, *, per_joint: bool = False) -> Array:
    """Joint power P = Σᵢ uᵢ φ̇ᵢ, shape (..., T) (``per_joint``: the terms uᵢ φ̇ᵢ, (..., T, n)) [W]."""
    u_, v_ = _joint_pair(u, phi_dot)
    p = u_ * v_
    return p if per_joint else p.sum(axis=-1)


def positive_power(u: npt.ArrayLike, phi_dot: npt.ArrayLike, *, per_joint: bool = True) -> Array:
    """Positive (actuator) power, shape (..., T) [W].

    ``per_joint=True`` (default): P⁺ = Σᵢ max(uᵢ φ̇ᵢ, 0), no regeneration and no transfer between
    joints (each actuator pays for the work it does). ``per_joint=False``: max(Σᵢ uᵢ φ̇ᵢ, 0), a common
    power bus that passes energy between joints but does not recover it. Always P⁺ >= max(P, 0).
    """
    u_, v_ = _joint_pair(u, phi_dot)
    p = u_ * v_
    if per_joint:
        return np.maximum(p, 0.0).sum(axis=-1)
    return np.maximum(p.sum(axis=-1), 0.0)


def energy(P: npt.ArrayLike, t: npt.ArrayLike, *, window: tuple[float, float] | None = None) -> Array:
    """E = ∫ P dt over the samples (within ``window`` = (t0, t1) if given), trapezoid rule; (...,) [J]."""
    P_ = _arr(P, "P")
    t_ = _time(t, P_.shape, "P")
    mask = np.broadcast_to(_window_mask(t_, window), P_.shape)
    return _trapz_masked(P_, np.broadcast_to(t_, P_.shape), mask)


def cumulative_energy(P: npt.ArrayLike, t: npt.ArrayLike) -> Array:
    """Running energy E(t_k) = ∫_{t_0}^{t_k} P dt (trapezoid), same shape as P, E(t_0) = 0 [J]."""
    P_ = _arr(P, "P")
    t_ = np.broadcast_to(_time(t, P_.shape, "P"), P_.shape)
    inc = 0.5 * (P_[..., 1:] + P_[..., :-1]) * np.diff(t_, axis=-1)
    out = np.zeros(P_.shape)
    np.cumsum(inc, axis=-1, out=out[..., 1:])
    return out


def mean_power(P: npt.ArrayLike, t: npt.ArrayLike, *, window: tuple[float, float] | None = None) -> Array:
    """P̄ = ∫ P dt / duration over the samples in ``window`` (default: all), (...,) [W]."""
    P_ = _arr(P, "P")
    t_ = _time(t, P_.shape, "P")
    mask = np.broadcast_to(_window_mask(t_, window), P_.shape)
    tb = np.broadcast_to(t_, P_.shape)
    dur = _duration(tb, mask)
    if np.any(dur <= 0):
        raise ValueError(f"window {window!r} contains fewer than two samples")
    return _trapz_masked(P_, tb, mask) / dur


def joint_energy(u: npt.ArrayLike, phi_dot: npt.ArrayLike, t: npt.ArrayLike, *, hold: bool = False) -> Array:
    """∫ P dt from sampled u, φ̇ (..., T, n) at times t, trapezoid rule, (...,) [J].

    ``hold=False``: u is a continuous signal (the ideal closed loop, where u is state feedback inside
    the integrator): trapezoid of P_k = u_k·φ̇_k, second order in the sampling step.
    ``hold=True``: u_k is held over [t_k, t_{k+1}) (a sampled controller, ``SnakeMBS.step``); the
    power jumps at every sample, and the trapezoid of its one-sided limits, Σ u_k·(φ̇_k + φ̇_{k+1})/2 Δt_k,
    is second order, whereas the plain trapezoid of u_k·φ̇_k is only first order
    (its error is ≈ -(Δt/2)∫ u̇·φ̇ dt).
    """
    u_, v_ = _joint_pair(u, phi_dot)
    if u_.ndim < 2:
        raise ValueError(f"u and phi_dot must have shape (..., T, n), got {u_.shape}")
    t_ = _time(t, u_.shape[:-1], "u")
    if not hold:
        shape = u_.shape[:-1]
        return _trapz_masked((u_ * v_).sum(-1), np.broadcast_to(t_, shape), np.ones(shape, bool))
    vm = 0.5 * (v_[..., 1:, :] + v_[..., :-1, :])
    return np.sum((u_[..., :-1, :] * vm).sum(-1) * np.diff(t_, axis=-1), axis=-1)


def held_work(u: npt.ArrayLike, phi: npt.ArrayLike) -> Array:
    """Exact work Σ_k u_k·(φ_{k+1} - φ_k) of joint loads held constant over each sample interval.

    ``u`` (..., T, n) — only its first T-1 samples are used (u_k acts on [t_k, t_{k+1})); ``phi``
    (..., T, n) sampled joint coordinates. This is what ``SnakeMBS.step`` reports as ``StepWork.joint``.
    """
    u_, p_ = _arr(u, "u", 2), _arr(phi, "phi", 2)
    if u_.shape != p_.shape:
        raise ValueError(f"u and phi must have the same shape (..., T, n), got {u_.shape} and {p_.shape}")
    return np.sum(u_[..., :-1, :] * np.diff(p_, axis=-2), axis=(-2, -1))


# ------------------------------------------------------------------------------------------------
# station keeping and transport


def _error_norm(ex: npt.ArrayLike, ey: npt.ArrayLike | None, shape: tuple[int, ...]) -> Array:
    ex_ = _arr(ex, "ex")
    e = ex_ if ey is None else np.hypot(ex_, _arr(ey, "ey"))
    try:
        return np.broadcast_to(e, shape)
    except ValueError:
        raise ValueError(f"position error of shape {e.shape} does not match P of shape {shape}") from None


def _positive(value: Any, name: str, unit: str) -> float:
    """``value`` as a float, ``ValueError`` naming ``name`` unless it is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = np.nan
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return v


def _radius(radius: float) -> float:
    return _positive(radius, "radius", "m")


def time_on_station(
    t: npt.ArrayLike, ex: npt.ArrayLike, ey: npt.ArrayLike | None = None, *, radius: float
) -> Array:
    """Time [s] spent with |e| < radius (intervals whose both ends are inside), (...,)."""
    r = _radius(radius)
    ex_ = _arr(ex, "ex")
    e = _error_norm(ex_, ey, ex_.shape)
    t_ = np.broadcast_to(_time(t, e.shape, "ex"), e.shape)
    return _duration(t_, e < r)


def station_power(
    P: npt.ArrayLike,
    t: npt.ArrayLike,
    ex: npt.ArrayLike,
    ey: npt.ArrayLike | None = None,
    *,
    radius: float,
) -> Array:
    """Energy per unit time on station: ∫ P 1[|e|<R] dt / ∫ 1[|e|<R] dt, (...,) [W].

    ``ex``, ``ey`` are the position errors (same shape as P; ``ey=None``: ``ex`` is already |e|).
    Only sample intervals with both ends inside the disc count. nan where the robot never is on station.
    """
    r = _radius(radius)
    P_ = _arr(P, "P")
    e = _error_norm(ex, ey, P_.shape)
    t_ = np.broadcast_to(_time(t, P_.shape, "P"), P_.shape)
    mask = e < r
    dur = _duration(t_, mask)
    E = _trapz_masked(P_, t_, mask)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(dur > 0, E / np.where(dur > 0, dur, 1.0), np.nan)


def path_length(px: npt.ArrayLike, py: npt.ArrayLike) -> Array:
    """Length Σ |p_{k+1} - p_k| of the sampled path (..., T) -> (...,) [m]."""
    x, y = _arr(px, "px"), _arr(py, "py")
    if x.shape != y.shape:
        raise ValueError(f"px and py must have the same shape, got {x.shape} and {y.shape}")
    if x.shape[-1] < 2:
        raise ValueError(f"px and py need at least 2 samples, got {x.shape[-1]}")
    return np.hypot(np.diff(x, axis=-1), np.diff(y, axis=-1)).sum(axis=-1)


def cost_of_transport(
    P: npt.ArrayLike,
    t: npt.ArrayLike,
    px: npt.ArrayLike,
    py: npt.ArrayLike,
    *,
    total_mass: float,
    min_distance: float = 1e-3,
) -> Array:
    """CoT = ∫ P dt / (total_mass · path length), (...,) [J/(kg·m) = m/s²].

    Pass P⁺ (:func:`positive_power`) for the energy the actuators pay. ``total_mass`` = N m [kg]
    (> 0). The path is that of the CM (px, py); where it is shorter than ``min_distance`` [m] (the
    robot holds station instead of travelling) the result is nan.
    """
    M = _positive(total_mass, "total_mass", "kg")
    if not (np.isfinite(min_distance) and min_distance >= 0):
        raise ValueError(f"min_distance must be a finite number >= 0 [m], got {min_distance!r}")
    E = energy(P, t)
    d = path_length(px, py)
    try:
        d = np.broadcast_to(d, E.shape)
    except ValueError:
        msg = f"path (px, py) of shape {np.shape(px)} does not match P of shape {np.shape(P)}"
        raise ValueError(msg) from None
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(d > min_distance, E / (M * np.where(d > 0, d, 1.0)), np.nan)


# ------------------------------------------------------------------------------------------------
# what a scenario stores


def energy_arrays(u: npt.ArrayLike, phi_dot: npt.ArrayLike, t: npt.ArrayLike) -> dict[str, Array]:
    """Arrays for ``result.npz``: ``power`` P, ``power_pos`` P⁺ (per joint), ``energy`` ∫P⁺ dt (running)."""
    P = joint_power(u, phi_dot)
    Pp = positive_power(u, phi_dot)
    return {"power": P, "power_pos": Pp, "energy": cumulative_energy(Pp, t)}


class EnergyMetrics(NamedTuple):
    """Per-case scalars (each (...,)) for ``summary.json``; see :func:`energy_metrics`."""

    mean_power: Array  # P̄ over the window [W]
    mean_power_pos: Array  # mean P⁺ over the window [W]
    energy_pos: Array  # ∫ P⁺ dt over the whole run [J]
    station_power_pos: Array  # mean P⁺ while |e| < radius [W] (nan: never on station)
    time_on_station: Array  # [s]
    cost_of_transport: Array  # ∫P⁺ dt / (N m · path) over the whole run [m/s²] (nan: no travel)

    def as_dicts(self) -> list[dict[str, float]]:
        """One plain dict per case (JSON-ready; leading case axis flattened)."""
        cols = {k: np.atleast_1d(np.asarray(v, dtype=float)).ravel() for k, v in self._asdict().items()}
        B = len(next(iter(cols.values())))
        return [{k: float(v[i]) for k, v in cols.items()} for i in range(B)]


def energy_metrics(
    *,
    t: npt.ArrayLike,
    u: npt.ArrayLike,
    phi_dot: npt.ArrayLike,
    ex: npt.ArrayLike,
    ey: npt.ArrayLike,
    px: npt.ArrayLike,
    py: npt.ArrayLike,
    total_mass: float,
    radius: float,
    window: tuple[float, float] | None = None,
) -> EnergyMetrics:
    """All energy metrics of a (batched) run; ``window`` restricts the mean powers (e.g. the tail)."""
    P = joint_power(u, phi_dot)
    Pp = positive_power(u, phi_dot)
    return EnergyMetrics(
        mean_power=mean_power(P, t, window=window),
        mean_power_pos=mean_power(Pp, t, window=window),
        energy_pos=energy(Pp, t),
        station_power_pos=station_power(Pp, t, ex, ey, radius=radius),
        time_on_station=time_on_station(t, ex, ey, radius=radius),
        cost_of_transport=cost_of_transport(Pp, t, px, py, total_mass=total_mass),
    )


def power_figure(t: npt.ArrayLike, P: npt.ArrayLike, P_pos: npt.ArrayLike, labels: Any = None):
    """Matplotlib figure of P and P⁺ (rows of a (B, T) batch as separate lines) and ∫P⁺ dt."""
    # matplotlib at plot time (the Agg backend must be chosen before its figure machinery loads)
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    P_, Pp = np.atleast_2d(_arr(P, "P")), np.atleast_2d(_arr(P_pos, "P_pos"))
    t_ = np.broadcast_to(_time(t, P_.shape, "P"), P_.shape)
    E = cumulative_energy(Pp, t_)
    fig = Figure(figsize=(7, 5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for i in range(P_.shape[0]):
        lab = None if labels is None else str(labels[i])
        (line,) = ax1.plot(t_[i], Pp[i], lw=1.0, label=lab)
        ax1.plot(t_[i], P_[i], lw=0.6, ls="--", color=line.get_color())
        ax2.plot(t_[i], E[i], lw=1.0, color=line.get_color())
    ax1.set_ylabel("joint power [W]\n(solid P⁺, dashed P)")
    ax2.set_ylabel("∫P⁺ dt [J]")
    ax2.set_xlabel("t [s]")
    if labels is not None:
        ax1.legend(fontsize=8)
    return fig
