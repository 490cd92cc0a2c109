"""Batched closed-loop simulator of the ideal case: model (10) + controllers (13), (19), (30), (44).

    run = simulate(TableI(), initial_states={"px": np.full(200, -2.0), "py": rng.uniform(-1, 1, 200)})
    run["ex"]        # (B, T) recorded signals, leading case axis
    run.status       # (B,) 0 = ok, else a singular point was reached (run.reason, run.fail_time)

State of one case (column of X, shape (nx, B), nx = 2n + 13), see :data:`STATE_NAMES`:

    φ (n), v_φ (n), η, px, py, r, vt, vn | λ, λ̇, φ0, φ̇0 | f0, f1, f2

The last three are the third-order reference filter (:mod:`usr_rs.controllers.filters`): on rd in
``derivatives="exact"`` mode (f = r_f, ṙ_f, r̈_f), on χ1 in ``"lpf"`` mode (f = χ̂1, χ̂̇1, χ̂̈1).
Integration: fixed-step classical RK4 (TableI.dt, default 5 ms), every case of the batch advanced
together with one evaluation of the vectorised right-hand side per stage.

Singular points (Vd → 0, |Xλ| → 0, g2' → 0, Ψ → 2, ux - Vx ≤ 0, non-finite state) are checked at
every step: the case is stopped at its last good state (frozen) and reported in ``status``/``reason``
(``on_singularity="mark"``, default) or :class:`SingularityError` is raised (``"raise"``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from usr_rs.controllers import attitude as _att
from usr_rs.controllers import gait as _gait
from usr_rs.controllers import guidance as _gd
from usr_rs.controllers import joint as _joint
from usr_rs.controllers import velocity as _vel
from usr_rs.current import SinusoidalCurrent, check_current
from usr_rs.model import Coefficients, matrices, model_rhs
from usr_rs.params.base import _show
from usr_rs.params.ideal import TableI, check_plan
from usr_rs.progress import sim_progress

#: Names of the user-settable initial states (``phi``/``vphi`` are length-n vectors).
STATE_NAMES = ("phi", "vphi", "eta", "px", "py", "r", "vt", "vn", "lam", "dlam", "phi0", "dphi0")

#: Status codes of a case; 0 = running/finished normally.
STATUS = {
    0: "ok",
    1: "Vd < vd_min (guidance reference speed vanishes; chi1 divides by lambda2*Vd)",
    2: "|X_lambda| < x_lambda_min (velocity controller loses control authority; zeta1 divides by X_lambda)",
    3: "g2'(phi0) < g2_prime_min (turning offset saturated; chi2 divides by g2')",
    4: "Psi > 2 - psi_margin (heading error reaches pi)",
    5: "ux - Vx <= 0 (approach against the current violated; eta_d = atan2 flips)",
    6: "non-finite state (stepped through a singular point)",
}


class SingularityError(ValueError):
    """The closed loop reached a singular point. Attributes: ``quantity``, ``case``, ``time``."""

    def __init__(self, quantity: str, case: int, time: float, detail: str = ""):
        self.quantity, self.case, self.time = quantity, case, time
        super().__init__(f"singular point in case {case} at t = {time:.3f} s: {quantity}{detail}")


# ------------------------------------------------------------------------------------------------
# batch of parameter sets


_COMMON = ("n_links", "derivatives", "dt", "record_dt")


def _as_list(params: TableI | list[TableI] | tuple[TableI, ...]) -> list[TableI]:
    plist = [params] if isinstance(params, TableI) else list(params)
    if not plist:
        raise ValueError("params must be a TableI or a non-empty list of TableI")
    for i, p in enumerate(plist):
        if not isinstance(p, TableI):
            raise TypeError(f"params[{i}] must be a TableI, got {type(p).__name__}")
    for name in _COMMON:
        vals = {getattr(p, name) for p in plist}
        if len(vals) > 1:
            raise ValueError(f"{name} must be the same for every case of a batch, got {sorted(vals)}")
    return plist


class _Batch:
    """Per-case parameters as floats (when equal across the batch) or (B,) arrays."""

    def __init__(self, plist: list[TableI]):
        self.B = len(plist)
        self.plist = plist
        p0 = plist[0]
        for f in TableI.flat_fields():
            if f.name in _COMMON or f.name in ("k_cases",):
                setattr(self, f.name, getattr(p0, f.name))
                continue
            vals = [getattr(p, f.name) for p in plist]
            if f.name == "vd_max":
                if all(v is None for v in vals):
                    self.vd_max = None
                    continue
                vals = [1e9 if v is None else v for v in vals]  # effectively unsaturated
            setattr(self, f.name, _collapse(vals))
        self.delta = _collapse([p.delta for p in plist])
        self.eta0 = _collapse([p.eta0 for p in plist])
        self.epsilon = _collapse([p.epsilon for p in plist])


def _collapse(vals: list[Any]) -> Any:
    if all(v == vals[0] for v in vals):
        return vals[0]
    return np.asarray(vals, dtype=float)


# ------------------------------------------------------------------------------------------------
# the closed loop


class ClosedLoop:
    """Vectorised right-hand side of model (10) in closed loop with the full controller stack.

    ``f(X, t)`` returns Ẋ for the column-stacked batch X (nx, B); ``f.signals(X, t)`` returns every
    internal signal (errors, references, inputs) as a dict of (B,) or (n, B) arrays.
    """

    def __init__(self, params: TableI | list[TableI], current: Any = None):
        plist = _as_list(params)
        self.bp = bp = _Batch(plist)
        self.B = bp.B
        self.mats = matrices(bp.n_links)
        self.n = n = self.mats.n
        self.nx = 2 * n + 13
        self.mode = bp.derivatives
        self.current = current if current is not None else SinusoidalCurrent(bp.Vx, bp.vy_amp, bp.vy_freq)
        check_current(self.current)
        self.coef = Coefficients(bp.n_links, bp.m, bp.ct, bp.cn, bp.cp, bp.lambda1, bp.lambda2)
        self.cpNm = bp.cp / (bp.n_links * bp.m)
        self.jdelta = np.arange(n, dtype=float)[:, None] * bp.delta  # (n, 1) or (n, B)
        self.alpha_gamma = bp.alpha * bp.gamma1
        self._joint_gains = _joint.joint_gains(bp, self.mats)

    # the right-hand side -------------------------------------------------------------------------
    def __call__(self, X: np.ndarray, t: float) -> np.ndarray:
        return self._eval(X, t, False, False)

    def signals(self, X: np.ndarray, t: float) -> dict[str, np.ndarray]:
        return self._eval(X, t, True, False)

    def rhs_and_check(self, X: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Ẋ and the status code (B,) of each case at X (0 = regular; see :data:`STATUS`)."""
        return self._eval(X, t, False, True)

    def _eval(self, X, t, want, check):
        bp, mats, n = self.bp, self.mats, self.n
        Nm1 = n
        phi, vphi = X[:n], X[n : 2 * n]
        eta, px, py, r, vt, vn, lam, dlam, phi0, dphi0 = X[2 * n : 2 * n + 10]
        filt = X[2 * n + 10 : 2 * n + 13]
        cur = self.current
        Vx = cur.Vx
        Vy, dVy, ddVy = cur.vy(t)
        d = np.empty((self.nx,) + X.shape[1:])
        model_rhs(X, None, t, self.coef, cur, mats, out=d)
        dpx, dpy, dr, dvt, dvn = d[2 * n + 1 : 2 * n + 6]
        se, ce = np.sin(eta), np.cos(eta)
        sum_phi = phi.sum(axis=0)
        sum_vphi = vphi.sum(axis=0)
        # position point (44) and guidance (24), with two time derivatives
        ddpx = (dvt - vn * r) * ce - (vt * r + dvn) * se
        ddpy = (dvt - vn * r) * se + (vt * r + dvn) * ce + dVy
        ex, dex, ddex, ey, dey, ddey = _gd.position_point(
            px, py, ce, se, r, dr, dpx, dpy, ddpx, ddpy, eps=bp.epsilon, xd=bp.xd, yd=bp.yd
        )
        g = _gd.guidance(ex, dex, ddex, ey, dey, ddey, k=bp.k, Vx=Vx, vd_max=bp.vd_max, knee=bp.vd_knee)
        de = eta - g.etad
        eR, cR = np.sin(de), np.cos(de)
        rt = r - g.rd
        deR = cR * rt
        # gait (12) and the velocity controller's gains Xλ, X̃φ with their time derivatives
        gt = _gait.gait(
            lam, phi0, j=self.jdelta, alpha_gamma=self.alpha_gamma, delta=1.0, phi0_max=bp.phi0_max
        )
        dphid = _gait.phid_rate(gt, dlam, dphi0)
        cpNm = self.cpNm
        X_l, dX_l, X_t, dX_t = _gait.velocity_gains(gt, dphid, dlam, dphi0, mats.B_bar, mats.Bbar_e, cpNm)
        v = _vel.velocity_control(
            vt=vt, dvt=dvt, vn=vn, dvn=dvn, r=r, dr=dr, ce=ce, se=se, sum_phi=sum_phi, sum_vphi=sum_vphi,
            dlam=dlam, dphi0=dphi0, Vd=g.Vd, dVd=g.dVd, ddVd=g.ddVd, Vx=Vx, Vy=Vy, dVy=dVy, ddVy=ddVy,
            X_l=X_l, dX_l=dX_l, X_t=X_t, dX_t=dX_t, ct_m=bp.ct / bp.m, cpNm=cpNm,
            k_lambda1=bp.k_lambda1, k_lambda2=bp.k_lambda2,
        )  # fmt: skip
        abar, dabar_dl = _gait.alpha_bar(gt, Nm1)
        gains = dict(lambda1=bp.lambda1, lambda2=bp.lambda2, k_R=bp.k_R, K1=bp.K1, K2=bp.K2, K3=bp.K3)
        fl = dict(omega=bp.filter_omega, zeta=bp.filter_zeta)
        if self.mode == "exact":
            ddr = -bp.lambda1 * dr + bp.lambda2 / Nm1 * (dvt * sum_phi + vt * sum_vphi)
            ddeR = -eR * rt * rt + cR * (dr - g.drd)
            a = _att.attitude_exact(
                r=r, dr=dr, ddr=ddr, eR=eR, deR=deR, ddeR=ddeR, rd=g.rd, filt=filt, abar=abar,
                dabar_dl=dabar_dl, dlam=dlam, ulam=v.ulam, Vd=g.Vd, dVd=g.dVd,
                ddVd=g.ddVd, g2=gt.g2, g2p=gt.g2p, g2pp=gt.g2pp, dphi0=dphi0, **gains, **fl,
            )  # fmt: skip
        else:
            a = _att.attitude_lpf(
                r=r, dr=dr, eR=eR, rd=g.rd, drd=g.drd, filt=filt, abar=abar, Vd=g.Vd, dVd=g.dVd,
                g2=gt.g2, g2p=gt.g2p, g2pp=gt.g2pp, dphi0=dphi0, **gains, **fl,
            )  # fmt: skip
        # joint controller (13); the model's input term closes the loop
        _, ddphid = _joint.reference_derivatives(gt, dlam, dphi0, v.ulam, a.uphi)
        u, ubar = _joint.joint_control(phi, vphi, vt, gt.phid, dphid, ddphid, **self._joint_gains)
        d[n : 2 * n] += (mats.DDt @ u) / bp.m
        i = 2 * n + 6
        d[i] = dlam
        d[i + 1] = v.ulam
        d[i + 2] = dphi0
        d[i + 3] = a.uphi
        d[i + 4] = filt[1]
        d[i + 5] = filt[2]
        d[i + 6] = a.filter_jerk
        if check:
            return d, self._singular(d, g, cR, gt.g2p, X_l)
        if not want:
            return d
        phit = phi - gt.phid
        dphit = vphi - dphid
        g1 = -cpNm * ((phi * (mats.B_bar @ vphi)).sum(axis=0) - (gt.phid * (mats.B_bar @ dphid)).sum(axis=0))
        g3 = bp.lambda2 / Nm1 * ((v.z1 + g.Vd) * phit.sum(axis=0) + v.z1 * gt.phid.sum(axis=0))
        bc = lambda x: np.broadcast_to(x, (self.B,)).astype(float)  # noqa: E731
        return {
            "dX": d, "t": t, "px": bc(px), "py": bc(py), "eta": bc(eta), "r": bc(r), "vt": bc(vt),
            "vn": bc(vn), "ex": ex, "ey": ey, "dex": dex, "dey": dey, "a": g.a, "b": g.b,
            "Vd_raw": g.rho, "Vd": g.Vd, "dVd": g.dVd, "ddVd": g.ddVd, "etad": g.etad, "rd": g.rd,
            "drd": g.drd, "eR": eR, "Psi": 1.0 - cR, "vbar_n": vn + bp.epsilon * r,
            "z1": v.z1, "z2": v.z2, "zeta1": v.zeta1, "ulambda": bc(v.ulam),
            "y1": a.y1, "y2": a.y2, "y3": a.y3, "chi1": a.chi1, "chi2": a.chi2, "uphi": bc(a.uphi),
            "filter_input": bc(a.filter_input), "f0": bc(filt[0]), "f1": bc(filt[1]), "f2": bc(filt[2]),
            "X_lambda": bc(X_l), "X_phi_tilde": bc(X_t), "g1": bc(g1), "g3": bc(g3),
            "g2": bc(gt.g2), "g2_prime": bc(gt.g2p), "lam": bc(lam), "dlam": bc(dlam),
            "phi0": bc(phi0), "dphi0": bc(dphi0), "phi": phi, "vphi": vphi, "phid": gt.phid,
            "dphid": dphid, "ddphid": ddphid, "phi_tilde": phit, "dphi_tilde": dphit,
            "phi_tilde_norm": np.sqrt((phit * phit).sum(axis=0)), "u": u, "ubar": ubar,
            "u_norm": np.sqrt((u * u).sum(axis=0)),
        }  # fmt: skip

    def _singular(self, d: np.ndarray, g: Any, cR: Any, g2p: Any, X_l: Any) -> np.ndarray:
        """The singular point (:data:`STATUS` code, 0 for none) each case's state has reached."""
        bp = self.bp
        code = np.zeros(self.B, dtype=np.int8)
        conds = (
            (6, ~np.isfinite(d).all(axis=0)),
            (5, g.a <= 0.0),
            (4, cR < bp.psi_margin - 1.0),
            (3, g2p < bp.g2_prime_min),
            (2, np.abs(X_l) < bp.x_lambda_min),
            (1, g.Vd < bp.vd_min),
        )
        for c, mask in conds:
            code[np.broadcast_to(mask, (self.B,))] = c
        return code

    def check(self, X: np.ndarray, t: float) -> np.ndarray:
        """Status code (B,) of each case at state X (0 = regular; see :data:`STATUS`)."""
        code = self._eval(X, t, False, True)[1]
        code[~np.isfinite(X).all(axis=0)] = 6
        return code

    # initial state -------------------------------------------------------------------------------
    def initial_state(self, initial_states: dict[str, Any] | None = None) -> np.ndarray:
        """Column-stacked X0 (nx, B) from TableI (x0, y0, eta0; everything else at rest, φ = 0) and
        the overrides in ``initial_states`` (scalars, (B,) arrays, or (B, n) for φ and v_φ). The filter
        starts at rest at its input: (rd(0), 0, 0) or (χ1(0), 0, 0)."""
        n, B, bp = self.n, self.B, self.bp
        X = np.zeros((self.nx, B))
        X[2 * n] = bp.eta0
        X[2 * n + 1] = bp.x0
        X[2 * n + 2] = bp.y0
        index = {"eta": 2 * n, "px": 2 * n + 1, "py": 2 * n + 2, "r": 2 * n + 3, "vt": 2 * n + 4}
        index.update({"vn": 2 * n + 5, "lam": 2 * n + 6, "dlam": 2 * n + 7, "phi0": 2 * n + 8})
        index["dphi0"] = 2 * n + 9
        for key, val in (initial_states or {}).items():
            if key not in STATE_NAMES:
                raise ValueError(f"unknown initial state {key!r}; valid: {', '.join(STATE_NAMES)}")
            val = np.asarray(val, dtype=float)
            if not np.all(np.isfinite(val)):
                raise ValueError(f"initial state {key} must be finite")
            if key in ("phi", "vphi"):
                rows = slice(0, n) if key == "phi" else slice(n, 2 * n)
                if val.ndim == 2:
                    if val.shape != (B, n):
                        raise ValueError(f"initial state {key} must have shape ({B}, {n}), got {val.shape}")
                    X[rows] = val.T
                elif val.ndim == 1 and val.shape == (n,):
                    X[rows] = val[:, None]
                elif val.ndim == 0:
                    X[rows] = val
                else:
                    raise ValueError(
                        f"initial state {key} must be a scalar, ({n},) or ({B}, {n}); got {val.shape}"
                    )
            else:
                if val.ndim > 1 or (val.ndim == 1 and val.shape[0] != B):
                    raise ValueError(f"initial state {key} must be a scalar or shape ({B},), got {val.shape}")
                X[index[key]] = val
        with np.errstate(all="ignore"):
            s = self.signals(X, 0.0)
        X[2 * n + 10] = s["filter_input"]
        return X


# ------------------------------------------------------------------------------------------------
# simulation


@dataclass
class IdealRun:
    """Recorded batch run. ``arrays[name]`` has a leading case axis (B, T) or (B, T, n).

    ``status`` (B,) final status code (0 ok; :data:`STATUS`), ``reason`` (B,) text, ``fail_time``
    (B,) time the case was stopped (nan when it ran to the end), ``final_state`` (B, nx) state at
    ``t_end`` (or the frozen state of a stopped case), ``warnings`` human-readable notes.
    """

    params: list[TableI]
    t: np.ndarray
    arrays: dict[str, np.ndarray]
    status: np.ndarray
    reason: list[str]
    fail_time: np.ndarray
    final_state: np.ndarray
    warnings: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    @property
    def ok(self) -> np.ndarray:
        """(B,) True where the case ran to the end without reaching a singular point."""
        return self.status == 0


#: Signals recorded by :func:`simulate` (the state rows plus the controllers' internals).
RECORDED = (
    "px", "py", "ex", "ey", "eta", "etad", "vt", "vn", "vbar_n", "Vd", "Vd_raw", "r", "rd", "u_norm",
    "z1", "z2", "y1", "y2", "y3", "Psi", "eR", "phi", "phi_tilde_norm", "uphi", "ulambda", "g2",
    "g2_prime", "X_lambda", "lam", "dlam", "phi0", "dphi0", "chi1", "f0", "g1", "g3",
)  # fmt: skip


def sample_initial_states(
    B: int,
    *,
    rng: np.random.Generator | int | None = None,
    px: tuple[float, float] = (-3.0, -1.0),
    py: tuple[float, float] = (-1.0, 1.0),
    eta: tuple[float, float] = (-0.5, 0.5),
) -> dict[str, np.ndarray]:
    """B initial states with px, py, η uniform in the given ranges (m, m, rad); robot at rest."""
    rng = np.random.default_rng(rng)
    return {
        "px": rng.uniform(*px, size=B),
        "py": rng.uniform(*py, size=B),
        "eta": rng.uniform(*eta, size=B),
    }


def simulate(
    params: TableI | list[TableI],
    *,
    initial_states: dict[str, Any] | None = None,
    t_end: float | None = None,
    record_dt: float | None = None,
    progress: bool = False,
    current: Any = None,
    on_singularity: str = "mark",
    check_start: bool = True,
    record: tuple[str, ...] = RECORDED,
) -> IdealRun:
    """Simulate a batch of ideal-case closed loops with fixed-step RK4.

    Args:
        params: one :class:`TableI` (broadcast to the batch size of ``initial_states``) or a list,
            one per case. ``n_links``, ``derivatives``, ``dt``, ``record_dt`` must agree across the list.
        initial_states: overrides of the start state, see :data:`STATE_NAMES` and
            :meth:`ClosedLoop.initial_state`; values are scalars or (B,) arrays ((B, n) for φ, v_φ).
        t_end: simulated time [s] (default ``params.duration``).
        record_dt: recording interval [s] (default ``params.record_dt``; rounded to a multiple of dt).
            Plans that cannot finish or record (record_dt > t_end, more than
            :data:`usr_rs.params.ideal.MAX_STEPS` steps or :data:`~usr_rs.params.ideal.MAX_RECORDS`
            samples) raise ``ValueError`` naming the argument before anything is computed.
        current: a current model (:mod:`usr_rs.current`); default from the params (sinusoidal Vy).
        on_singularity: ``"mark"`` (stop that case, report it in ``status``) or ``"raise"``
            (:class:`SingularityError`).
        check_start: if True, ux - Vx <= 0 at t = 0 (a start the guidance law cannot handle) raises
            ``ValueError`` naming the parameters; if False such cases are marked (status 5).
        record: names of the signals to record (subset of :data:`RECORDED` / ``ClosedLoop.signals``).
    """
    if on_singularity not in ("mark", "raise"):
        raise ValueError(f"on_singularity must be 'mark' or 'raise', got {on_singularity!r}")
    plist = _broadcast(_as_list(params), initial_states)
    t_end, record_dt = _plan(plist, t_end, record_dt)
    f = ClosedLoop(plist, current)
    bp, B = f.bp, f.B
    every = max(1, round(record_dt / bp.dt))
    n_steps = max(every, math.ceil(t_end / bp.dt - 1e-9))
    n_steps = math.ceil(n_steps / every) * every
    h = t_end / n_steps
    X = f.initial_state(initial_states)
    status = np.zeros(B, dtype=np.int8)
    fail_time = np.full(B, np.nan)
    with np.errstate(all="ignore"):
        code0 = f.check(X, 0.0)
    if check_start and np.any(code0 == 5):
        _refuse_start(f, X, plist, int(np.flatnonzero(code0 == 5)[0]))
    _mark(code0, status, fail_time, 0.0, on_singularity)
    n_rec = n_steps // every + 1
    t_rec = np.arange(n_rec) * (every * h)
    store = _Recorder(f, record, n_rec, status)
    rec, status_rec = store.rec, store.status_rec
    store(0, X, 0.0)
    t = 0.0
    active = status == 0
    with sim_progress(t_end, enabled=progress, desc="paper-ideal" if B > 1 else "ideal") as bar:
        with np.errstate(all="ignore"):
            for step in range(1, n_steps + 1):
                # singular points are checked at every step, on the state the step starts from
                k1, code = f.rhs_and_check(X, t)
                if np.any(code[active]):
                    code[~active] = 0
                    _mark(code, status, fail_time, t, on_singularity)
                    active = status == 0
                k2 = f(X + (0.5 * h) * k1, t + 0.5 * h)
                k3 = f(X + (0.5 * h) * k2, t + 0.5 * h)
                k4 = f(X + h * k3, t + h)
                Xn = X + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
                t_new = step * h
                bad = ~np.isfinite(Xn).all(axis=0) & active
                if np.any(bad):  # the step crossed a singular point: stop there, keep the last state
                    _mark(np.where(bad, 6, 0).astype(np.int8), status, fail_time, t, on_singularity)
                    active = status == 0
                Xn = np.where(active, Xn, X)
                X, t = Xn, t_new
                if step % every == 0:
                    store(step // every, X, t)
                    bar.update(every * h)
                    if not np.any(active):
                        for jj in range(step // every + 1, n_rec):
                            store(jj, X, t_rec[jj])
                        break
    rec["t"] = np.broadcast_to(t_rec, (B, n_rec)).copy()
    rec["status"] = status_rec
    return _run(plist, t_rec, rec, status, fail_time, X)


def _plan(plist: list[TableI], t_end: float | None, record_dt: float | None) -> tuple[float, float]:
    """The run plan (t_end, record_dt), checked before anything is built (:func:`check_plan`: no
    hang, something recorded)."""
    p0 = plist[0]
    if t_end is None and len({p.duration for p in plist}) > 1:
        raise ValueError(
            f"duration must be the same for every case of a batch (or pass t_end), "
            f"got {sorted({p.duration for p in plist})}"
        )
    t_end = p0.duration if t_end is None else _positive("t_end", t_end)
    record_dt = p0.record_dt if record_dt is None else _positive("record_dt", record_dt)
    check_plan(t_end, p0.dt, record_dt, "t_end")
    return t_end, record_dt


def _run(
    plist: list[TableI], t_rec: np.ndarray, rec: dict[str, np.ndarray], status: np.ndarray,
    fail_time: np.ndarray, X: np.ndarray,
) -> IdealRun:  # fmt: skip
    """The :class:`IdealRun` of the recorded arrays, with a warning per stopped case."""
    run = IdealRun(
        params=plist,
        t=t_rec,
        arrays=rec,
        status=status,
        reason=[STATUS[int(c)] for c in status],
        fail_time=fail_time,
        final_state=X.T.copy(),
    )
    for i in np.flatnonzero(status):
        run.warnings.append(f"case {i} stopped at t = {fail_time[i]:.2f} s: {STATUS[int(status[i])]}")
    return run


def _broadcast(plist: list[TableI], initial_states: dict[str, Any] | None) -> list[TableI]:
    """One parameter set repeated for a batch of ``initial_states`` ((B,) arrays; (B, n) for φ, v_φ)."""
    if len(plist) == 1 and initial_states:
        sizes = {
            np.shape(v)[0]
            for k, v in initial_states.items()
            if np.ndim(v) >= (2 if k in ("phi", "vphi") else 1)
        }
        if len(sizes) > 1:
            raise ValueError(f"initial_states have inconsistent batch sizes {sorted(sizes)}")
        if sizes:
            plist = plist * sizes.pop()
    return plist


def _refuse_start(f: ClosedLoop, X: np.ndarray, plist: list[TableI], i: int) -> None:
    """``ValueError`` for case ``i``, whose start has ux - Vx <= 0 (the guidance law cannot approach)."""
    p = plist[i]
    s = f.signals(X, 0.0)
    raise ValueError(
        f"ux - Vx = {float(s['a'][i]):.4g} m/s <= 0 at t = 0 (case {i}): the guidance law (44) needs "
        f"an approach against the current, -k·ex > Vx, i.e. ex(0) < -Vx/k. Here Vx = {p.Vx:g} m/s, "
        f"k = {p.k:g} 1/s, ex(0) = x0 + ε cos η0 - xd = {float(s['ex'][i]):.4g} m "
        f"(x0 = {p.x0:g}, xd = {p.xd:g}); move the start (x0, y0) or the target (xd, yd)"
    )


class _Recorder:
    """The recorded signals (B, T) or (B, T, n) and the status (B, T) of a run, filled sample by sample."""

    def __init__(self, f: ClosedLoop, record: tuple[str, ...], n_rec: int, status: np.ndarray):
        self.f, self.record, self.n_rec, self.status = f, record, n_rec, status
        self.rec: dict[str, np.ndarray] = {}
        self.status_rec = np.zeros((f.B, n_rec), dtype=np.int8)

    def __call__(self, j: int, Xs: np.ndarray, t: float) -> None:
        B, rec = self.f.B, self.rec
        with np.errstate(all="ignore"):
            s = self.f.signals(Xs, t)
        for name in self.record:
            v = np.asarray(s[name], dtype=float)
            if v.ndim == 2:  # (n, B) vectors -> (B, T, n)
                if name not in rec:
                    rec[name] = np.empty((B, self.n_rec, v.shape[0]))
                rec[name][:, j, :] = v.T
            else:
                if name not in rec:
                    rec[name] = np.empty((B, self.n_rec))
                rec[name][:, j] = np.broadcast_to(v, (B,))
        self.status_rec[:, j] = self.status


def _positive(name: str, value: Any) -> float:
    """``value`` as a finite float > 0, else ``TypeError``/``ValueError`` naming ``name``."""
    v = value[()] if isinstance(value, np.ndarray) and value.ndim == 0 else value
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise TypeError(f"{name} must be a finite number > 0, got {type(value).__name__} {_show(value)}")
    try:
        x = float(v)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {_show(value)}")
    return x


def _mark(code, status, fail_time, t, on_singularity):
    new = (code != 0) & (status == 0)
    if not np.any(new):
        return
    if on_singularity == "raise":
        i = int(np.flatnonzero(new)[0])
        raise SingularityError(STATUS[int(code[i])], i, t)
    status[new] = code[new]
    fail_time[new] = t
