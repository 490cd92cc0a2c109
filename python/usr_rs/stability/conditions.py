"""The UPAS gain conditions of Sec. V (Props. 3–7) and App. D (Props. 8–9), checked for any gains.

Every condition is reported as a :class:`Condition` row: holds / fails / not evaluable, a signed
margin (positive = holds, in the units of the inequality), the equation label and a one-line meaning.

Conventions and corrections (derivations in docs/stability.md §2):

- a = λ1 + K1 (the printed "(λ1 − K1)" in (42) is a typo), a′ = λ1 + Kθ in App. D.
- V3 = V2 + β eR y1 (the printed "½β" is inconsistent with (39) and (41); App. D's Vθ,2 has no ½).
- Along the nominal loop (31) with V3, the eR–y2 cross term is β λ2 Vd eR y2 (the printed (41) drops
  the β). (36) as printed is therefore sufficient but conservative; the tight sufficient condition is
  Q(β) ≻ 0 for some β > 0, Q = [[βKR, −βa/2, −βλ2Vm/2], [−βa/2, a−β, 0], [−βλ2Vm/2, 0, K2]]. Q is
  affine in β, so λmin(Q(β)) is concave: the admissible set is an interval (0, β_Q), found on a grid
  and refined by bisection; det Q(β)/β is a quadratic whose smaller root is β_Q (checked in the tests).
- Vm (the bound on Vd) is the argument ``vm`` if given, else ``vd_max`` of the parameters, else sup Vd
  of the trajectory, else Vd(0) from the initial condition (a lower estimate). The report says which.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from usr_rs.controllers.guidance import approach, guidance, position_point
from usr_rs.params import TableI
from usr_rs.stability import bounds as _b
from usr_rs.stability.gait import gait_bounds
from usr_rs.stability.inputs import loop_inputs
from usr_rs.trajectory import arrays_of, select_case, time_axis

SQRT2 = math.sqrt(2.0)


# ---------------------------------------------------------------------------------------------
# matrices of the proofs
# ---------------------------------------------------------------------------------------------
def m_phi1(beta: float, kR: float) -> np.ndarray:
    """(eR, y1) block of Mφ,1 in (39): ½[[KR, −β], [−β, 1]] (the y2, y3 block is ½I)."""
    return 0.5 * np.array([[kR, -beta], [-beta, 1.0]])


def m_phi2(beta: float, kR: float, psi_bar: float) -> np.ndarray:
    """(eR, y1) block of Mφ,2 in (39): ½[[2KR/(2−ψ), β], [β, 1]], Ψ ≤ ψ < 2."""
    return 0.5 * np.array([[2.0 * kR / (2.0 - psi_bar), beta], [beta, 1.0]])


def m_phi3(beta: float, kR: float, a: float) -> np.ndarray:
    """Mφ,3 of (41): [[βKR, −βa/2], [−βa/2, a − β]], a = λ1 + K1."""
    return np.array([[beta * kR, -beta * a / 2.0], [-beta * a / 2.0, a - beta]])


def q_matrix(beta: float, kR: float, a: float, lambda2: float, vm: float, K2: float) -> np.ndarray:
    """Q(β) on (|eR|, |y1|, |y2|): V̇3 ≤ −xᵀQx − K3 y3² along the nominal loop (31)."""
    c = -beta * lambda2 * vm / 2.0
    return np.array(
        [[beta * kR, -beta * a / 2.0, c], [-beta * a / 2.0, a - beta, 0.0], [c, 0.0, K2]], dtype=float
    )


def lambda_min(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(M)[0])


def beta_42(kR: float, a: float) -> float:
    """(42): Mφ,3 ≻ 0 iff 0 < β < 4KR a/(4KR + a²) (the min with a is redundant)."""
    return 4.0 * kR * a / (4.0 * kR + a * a)


def beta_q_analytic(kR: float, a: float, lambda2: float, vm: float, K2: float) -> float:
    """Upper end of the admissible β interval of Q(β) ≻ 0, closed form.

    det Q(β)/β = w β² − (KR K2 + a²K2/4 + a w) β + KR a K2 with w = (λ2Vm/2)²; Q ≻ 0 on (0, smaller root).
    """
    w = (lambda2 * vm / 2.0) ** 2
    b = kR * K2 + a * a * K2 / 4.0 + a * w
    c = kR * a * K2
    if w == 0.0:
        return c / b
    disc = b * b - 4.0 * w * c
    return (b - math.sqrt(disc)) / (2.0 * w) if disc >= 0 else math.nan


def beta_q_small(kR: float, a: float, lambda2: float, vm: float, K2: float) -> float:
    """Small-β limit of the Q(β) condition: β < KR a K2/(KR K2 + a²K2/4 + a(λ2Vm/2)²)."""
    return kR * a * K2 / (kR * K2 + a * a * K2 / 4.0 + a * (lambda2 * vm / 2.0) ** 2)


def m3_threshold_analytic(kR: float, a: float) -> float:
    """max_β λmin(Mφ,3(β)) in closed form when the β < √KR cap is inactive.

    λmin(Mφ,3(β)) ≥ μ for some β iff max_β det(Mφ,3 − μI) ≥ 0; at equality
    ((1+KR)² + a²) μ² − a(2KR(1+KR) + a²) μ + KR²a² = 0 (smaller root).
    """
    A = (1.0 + kR) ** 2 + a * a
    B = -a * (2.0 * kR * (1.0 + kR) + a * a)
    C = (kR * a) ** 2
    return (-B - math.sqrt(B * B - 4.0 * A * C)) / (2.0 * A)


def admissible_interval(
    fn: Callable[[float], float], hi: float, *, n: int = 801, rtol: float = 1e-12
) -> tuple[float, float] | None:
    """The interval of β ∈ (0, hi) where fn(β) > 0: a log grid, then bisection at both ends."""
    grid = np.geomspace(hi * 1e-9, hi * (1.0 - 1e-12), n)
    vals = np.array([fn(b) for b in grid])
    pos = np.flatnonzero(vals > 0)
    if pos.size == 0:
        return None
    i0 = pos[0]
    i1 = i0
    while i1 + 1 < n and vals[i1 + 1] > 0:
        i1 += 1

    def bisect(lo: float, up: float, inside_is_lo: bool) -> float:
        while up - lo > rtol * max(up, 1e-300):
            mid = 0.5 * (lo + up)
            if (fn(mid) > 0) == inside_is_lo:
                lo = mid
            else:
                up = mid
        return lo if inside_is_lo else up

    lo = 0.0 if i0 == 0 else bisect(grid[i0 - 1], grid[i0], inside_is_lo=False)
    up = hi if i1 == n - 1 else bisect(grid[i1], grid[i1 + 1], inside_is_lo=True)
    return lo, up


def maximise(fn: Callable[[float], float], lo: float, hi: float) -> tuple[float, float]:
    """argmax and max of a concave fn on (lo, hi) (grid + bounded Brent)."""
    grid = np.linspace(lo, hi, 201)[1:-1]
    vals = np.array([fn(b) for b in grid])
    j = int(np.argmax(vals))
    a_, b_ = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
    if b_ > a_:
        r = minimize_scalar(lambda b: -fn(b), bounds=(a_, b_), method="bounded", options={"xatol": 1e-12})
        if -r.fun >= vals[j]:
            return float(r.x), float(-r.fun)
    return float(grid[j]), float(vals[j])


# ---------------------------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------------------------
@dataclass
class Condition:
    """One condition: ``holds`` is None when it cannot be evaluated (e.g. needs a trajectory)."""

    label: str
    name: str
    holds: bool | None
    margin: float
    detail: str
    meaning: str
    source: str = "params"

    @property
    def status(self) -> str:
        return "n/a" if self.holds is None else ("holds" if self.holds else "FAILS")


@dataclass
class GainReport:
    """Outcome of :func:`check_gains`: rows in the paper's order plus the Vm and β that were used."""

    model: str
    vm: float
    vm_source: str
    beta: float | None
    rows: list[Condition] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def __getitem__(self, label: str) -> Condition:
        for r in self.rows:
            if r.label == label:
                return r
        raise KeyError(f"no condition {label!r}; have {', '.join(r.label for r in self.rows)}")

    @property
    def labels(self) -> list[str]:
        return [r.label for r in self.rows]

    def table(self) -> str:
        head = f"UPAS gain conditions — {self.model}; Vm = {self.vm:.4g} m/s ({self.vm_source})"
        if self.beta is not None:
            head += f"; β = {self.beta:.4g}"
        w = max(len(r.label) for r in self.rows) if self.rows else 6
        lines = [head, f"{'eq.':{w}s}  {'status':6s}  {'margin':>11s}  detail  —  meaning"]
        for r in self.rows:
            m = "" if not math.isfinite(r.margin) else f"{r.margin:+.4g}"
            lines.append(f"{r.label:{w}s}  {r.status:6s}  {m:>11s}  {r.detail}  —  {r.meaning}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for r, row in zip(self.rows, d["rows"], strict=True):
            row["status"] = r.status
            row["margin"] = r.margin if math.isfinite(r.margin) else None
        return d

    def to_json(self, indent: int = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)


def _row(label, name, margin, detail, meaning, source="params") -> Condition:
    if margin is None or not np.isfinite(margin):
        return Condition(label, name, None, math.nan, detail, meaning, "n/a")
    return Condition(label, name, bool(margin > 0), float(margin), detail, meaning, source)


def _na(label, name, meaning, why="needs a trajectory") -> Condition:
    return Condition(label, name, None, math.nan, why, meaning, "n/a")


def initial_guidance(params) -> dict[str, float]:
    """ex, ey, ux − Vx (``a``), uy (``b``), Vd (unsaturated), ηd, Ψ at t = 0 from the initial pose and
    the guidance law (24) at the position point (44) — the controllers' own functions."""
    inp = loop_inputs(params)
    eta0 = math.radians(params.eta0_deg)
    ex, _, _, ey, _, _ = position_point(
        params.x0, params.y0, math.cos(eta0), math.sin(eta0), eps=params.epsilon, xd=params.xd, yd=params.yd
    )
    with np.errstate(divide="ignore", invalid="ignore"):  # only the values are used: no derivatives
        g = guidance(np.float64(ex), 0.0, 0.0, np.float64(ey), 0.0, 0.0, kx=inp.kx, ky=inp.ky, Vx=params.Vx)
    psi = 1.0 - math.cos(eta0 - g.etad)
    return {"ex": ex, "ey": ey, "a": float(g.a), "b": float(g.b), "Vd": float(g.Vd),
            "eta_d": float(g.etad), "Psi": psi}  # fmt: skip


def resolve_vm(params, vm: float | None, traj: dict[str, np.ndarray] | None) -> tuple[float, str]:
    """Vm and where it came from (see the module docstring)."""
    if vm is not None:
        if not (isinstance(vm, (int, float)) and math.isfinite(vm) and vm > 0):
            raise ValueError(f"vm must be a finite number > 0 [m/s], got {vm!r}")
        return float(vm), "user value (vm)"
    if params.vd_max is not None:
        return float(params.vd_max), "vd_max of the parameters (Vd saturation)"
    if traj is not None and "Vd" in traj:
        v = np.asarray(traj["Vd"], dtype=float)
        if np.any(np.isfinite(v)):
            return float(np.nanmax(v)), "sup Vd along the trajectory"
    return initial_guidance(params)["Vd"], "Vd(0) from the initial condition (lower estimate of sup Vd)"


def _g3_along(params, tr: dict[str, np.ndarray], alpha_bar_max: float) -> np.ndarray | None:
    """|g3(t)| of (29a), or its bound from ‖φ̃‖ when the run does not record ēᵀφ̃."""
    if "g3" in tr:
        return np.abs(np.asarray(tr["g3"], dtype=float))
    need = ("z1", "Vd", "phi_tilde_norm")
    if not all(k in tr for k in need):
        return None
    n = params.n_links - 1
    z1 = np.asarray(tr["z1"], float)
    vd = np.asarray(tr["Vd"], float)
    pt = np.asarray(tr["phi_tilde_norm"], float)
    g2 = np.abs(np.asarray(tr["g2"], float)) if "g2" in tr else loop_inputs(params).phi0_max
    # |ēᵀφ̃| ≤ √n‖φ̃‖, |ēᵀφd| ≤ n(sup|ᾱ| + |g2|)
    return params.lambda2 / n * (np.abs(z1 + vd) * math.sqrt(n) * pt + np.abs(z1) * n * (alpha_bar_max + g2))


def check_gains(
    params,
    *,
    vm: float | None = None,
    trajectory: Any = None,
    case: int | None = None,
    tail: float = 100.0,
    much_less: float = 0.1,
) -> GainReport:
    """Check the UPAS conditions for ``params`` (TableI: Sec. V; TableII: App. D).

    Args:
        params: a :class:`~usr_rs.params.TableI` or :class:`~usr_rs.params.TableII`.
        vm: bound on Vd [m/s]; see :func:`resolve_vm` for the default.
        trajectory: a Result / IdealRun / dict of arrays; enables the rows evaluated along a run
            ((33), (34) with the run's g3, (23), (47), (48), Vd > 0, ux − Vx > 0).
        case: which case of a multi-case trajectory.
        tail: window [s] for lim sup estimates in (23) and (47).
        much_less: "≪" in (34)/(113) read as "at most this fraction of".
    """
    if not (0 < much_less <= 1):
        raise ValueError(f"much_less must be in (0, 1], got {much_less!r}")
    tr = None
    notes = []
    if trajectory is not None:
        tr = select_case(arrays_of(trajectory), case)
        k_case = _case_gain(trajectory, case)
        if k_case is not None and isinstance(params, TableI) and k_case != params.k:
            params = params.replace(k=k_case)
            notes.append(f"guidance gain k = {k_case:g} taken from the trajectory's case")
    vm_val, vm_src = resolve_vm(params, vm, tr)
    gb = gait_bounds(params)
    inp = loop_inputs(params)
    rep = GainReport(model=inp.model, vm=vm_val, vm_source=vm_src, beta=None, notes=notes)
    if inp.hifi:
        _rows_hifi(rep, params, vm_val, tr, gb, much_less)
    else:
        _rows_ideal(rep, params, vm_val, tr, gb, much_less, tail)
    _rows_trajectory(rep, params, tr, gb, tail)
    return rep


def _case_gain(trajectory: Any, case: int | None) -> float | None:
    """The guidance gain k of the selected case: Result.cases["k"] or IdealRun.params[case].k."""
    i = 0 if case is None else case
    cases = getattr(trajectory, "cases", None)
    if isinstance(cases, dict) and isinstance(cases.get("k"), (list, tuple)) and len(cases["k"]) > i:
        return float(cases["k"][i])
    plist = getattr(trajectory, "params", None)
    if isinstance(plist, (list, tuple)) and len(plist) > i and isinstance(plist[i], TableI):
        return float(plist[i].k)
    return None


def _psi0_y0(params, tr):
    if tr is not None and "Psi" in tr:
        psi0 = float(np.asarray(tr["Psi"])[0])
        src = "trajectory"
    else:
        psi0 = initial_guidance(params)["Psi"]
        src = "params"
    ys = None
    if tr is not None and all(k in tr for k in ("y1",)):
        ys = [float(np.asarray(tr[k])[0]) for k in ("y1", "y2", "y3") if k in tr]
    return psi0, src, ys


def _bound_row(label, name, pred, obs, detail, meaning) -> Condition:
    """(23) / (47): an observed lim sup against the predicted practical bound (margin pred − obs)."""
    return _row(
        label, name, pred - obs, f"observed {obs:.3g} vs predicted {pred:.3g} {detail}", meaning, "trajectory"
    )


def _level_set_row(label, name, ysq, kR, psi0, meaning) -> Condition:
    """(33b) / (112b): Σy²(0) < 2KR(2 − Ψ(0)), i.e. V(0) < 2KR — the start keeps Ψ < 2."""
    rhs = 2 * kR * (2 - psi0)
    return _row(label, name, rhs - ysq, f"{ysq:.4g} vs {rhs:.4g}", meaning, "trajectory")


def _rows_ideal(rep, p, vm, tr, gb, much_less, tail) -> None:
    kR, a, l2, K2 = p.k_R, loop_inputs(p).a(p.lambda1), p.lambda2, p.K2
    thr = l2 * vm / 2.0
    _rows_33(rep, p, tr, kR)
    _row_34(rep, p, tr, gb, kR, a, much_less)
    rep.rows.append(
        _row(
            "(36a)",
            "K2 > λ2Vm/2",
            K2 - thr,
            f"K2 = {K2:g} vs λ2Vm/2 = {thr:.4g}",
            "damping of y2 dominates the λ2Vd eR y2 coupling (Young split in (43))",
        )
    )
    bcap = min(beta_42(kR, a), math.sqrt(kR))
    b3, l3 = maximise(lambda b: lambda_min(m_phi3(b, kR, a)), 0.0, bcap)
    rep.rows.append(
        _row(
            "(36b)",
            "max_β λmin(Mφ,3) > λ2Vm/2",
            l3 - thr,
            f"max λmin(Mφ,3) = {l3:.4g} (β = {b3:.4g}) vs {thr:.4g}",
            "(eR, y1) decay rate dominates the eR y2 coupling",
        )
    )
    _rows_beta(rep, kR, a, l2, vm, K2, b3)
    _row_23(rep, p, tr, gb, tail)


def _rows_33(rep, p, tr, kR) -> None:
    """(33a), (33b): the start inside the region where Ψ < 2 is kept."""
    psi0, src, ys = _psi0_y0(p, tr)
    rep.rows.append(
        _row("(33a)", "Ψ(0) < 2", 2.0 - psi0, f"Ψ(0) = {psi0:.4g}", "initial heading not opposite to Rd", src)
    )
    if ys is not None and len(ys) == 3:
        rep.rows.append(
            _level_set_row(
                "(33b)",
                "y1²+y2²+y3² (0) < 2KR(2−Ψ(0))",
                sum(y * y for y in ys),
                kR,
                psi0,
                "V2(0) < 2KR: the start lies inside the level set keeping Ψ < 2",
            )
        )
    else:
        rep.rows.append(_na("(33b)", "y1²+y2²+y3² (0) < 2KR(2−Ψ(0))", "V2(0) < 2KR (needs y1..y3 at t = 0)"))


def _row_34(rep, p, tr, gb, kR, a, much_less) -> None:
    """(34): the y1 ultimate bound well inside the ball of radius 2KR (needs a trajectory)."""
    # (34) bounds g3,m = sup|g3| along the run: without a trajectory it is not checked (the nominal
    # g3 = 0 would make it hold trivially)
    g3 = _g3_along(p, tr, gb.alpha_bar_max) if tr is not None else None
    name34 = "g3,m/(λ1+K1) ≪ 2KR"
    meaning34 = "the y1 ultimate bound g3,m/a of (35) stays well inside the ball of radius 2KR"
    if g3 is None:
        why = (
            "not checked (needs a trajectory: --result DIR or --simulate)"
            if tr is None
            else "not checked (the trajectory records neither g3 nor z1, Vd, phi_tilde_norm)"
        )
        rep.rows.append(_na("(34)", name34, meaning34, why=why))
    else:
        g3m = float(np.nanmax(g3))
        rep.rows.append(
            _row(
                "(34)",
                name34,
                much_less * 2 * kR - g3m / a,
                f"g3,m/a = {g3m / a:.4g} vs {much_less:g}·2KR = {much_less * 2 * kR:.4g}",
                meaning34,
                "trajectory",
            )
        )


def _rows_beta(rep, kR, a, l2, vm, K2, b3) -> None:
    """Q(β) ≻ 0 (the tight condition), then (39)/(40) and (42) at the β found (or ``b3``)."""
    # the tight condition Q(β) ≻ 0
    qf = lambda b: lambda_min(q_matrix(b, kR, a, l2, vm, K2))  # noqa: E731
    b42 = beta_42(kR, a)
    iv = admissible_interval(qf, b42)
    if iv is not None:
        bq, lq = maximise(qf, iv[0], iv[1])
        rep.beta = bq
        detail = (
            f"Q(β) ≻ 0 for β ∈ ({iv[0]:.4g}, {iv[1]:.5g}); "
            f"closed form {beta_q_analytic(kR, a, l2, vm, K2):.5g}, "
            f"small-β limit {beta_q_small(kR, a, l2, vm, K2):.5g}; max λmin(Q) = {lq:.3g} at β = {bq:.4g}"
        )
        marg = lq
    else:
        _, marg = maximise(qf, 0.0, b42)
        detail = "no β with Q(β) ≻ 0"
    rep.rows.append(
        _row(
            "Q(β)",
            "∃β > 0: Q(β) ≻ 0",
            marg,
            detail,
            "tight sufficient condition for UAS of (31) (V3 with the β eR y2 term kept)",
        )
    )
    beta = rep.beta if rep.beta is not None else b3
    rep.rows.append(
        _row(
            "(39)/(40)",
            "Mφ,1, Mφ,2 ≻ 0 ⇔ β < √KR",
            math.sqrt(kR) - beta,
            f"β = {beta:.4g} vs √KR = {math.sqrt(kR):.4g}",
            "V3 is positive definite and decrescent",
        )
    )
    rep.rows.append(
        _row(
            "(42)",
            "β < 4KR a/(4KR + a²)",
            b42 - beta,
            f"β = {beta:.4g} vs {b42:.4g} (a = λ1+K1 = {a:g})",
            "Mφ,3 ≻ 0",
        )
    )


def _row_23(rep, p, tr, gb, tail) -> None:
    """(23): the practical bound of x1 = (z1, z2) against the observed lim sup."""
    # (23) practical bound of x1 = (z1, z2)
    if tr is not None and all(k in tr for k in ("uphi", "z1", "z2", "t")):
        t = time_axis(tr)
        w = min(tail, 0.5 * (t[-1] - t[0]))
        uphi_m = _b.ultimate_bound(t, np.asarray(tr["uphi"], float), w)
        pred = _b.norm_bound_23(
            g1_m=0.0,
            ct=p.ct,
            m=p.m,
            k_lambda1=p.k_lambda1,
            k_lambda2=p.k_lambda2,
            x_ratio=gb.ratio,
            uphi_m=uphi_m,
        )
        obs = _b.ultimate_bound(t, np.hypot(tr["z1"], tr["z2"]), w)
        rep.rows.append(
            _bound_row(
                "(23)",
                "lim sup |x1| ≤ g1,m/(ct/m+Kλ1) + (Xφ,m/Xλ,m)uφ,m/Kλ2",
                pred,
                obs,
                f"(last {w:g} s; g1,m = 0 as φ̃ → 0, Xφ,m/Xλ,m = {gb.ratio:.3g}, uφ,m = {uphi_m:.3g})",
                "practical bound of the velocity-loop errors (Prop. 3)",
            )
        )
    else:
        rep.rows.append(_na("(23)", "practical bound of |(z1, z2)|", "practical bound of the velocity loop"))


def _rows_hifi(rep, p, vm, tr, gb, much_less) -> None:
    kR, a1 = p.k_R, loop_inputs(p).a(p.lambda1)
    psi0, src, ys = _psi0_y0(p, tr)
    rep.rows.append(
        _row("(112a)", "Ψ(0) < 2", 2.0 - psi0, f"Ψ(0) = {psi0:.4g}", "heading not opposite to Rd", src)
    )
    if ys:
        rep.rows.append(
            _level_set_row("(112b)", "y1(0)² < 2KR(2−Ψ(0))", ys[0] ** 2, kR, psi0, "Vθ,1(0) < 2KR")
        )
    else:
        rep.rows.append(_na("(112b)", "y1(0)² < 2KR(2−Ψ(0))", "Vθ,1(0) < 2KR (needs y1 at t = 0)"))
    g3 = _g3_along(p, tr, gb.alpha_bar_max) if tr is not None else None
    g3m = float(np.nanmax(g3)) if g3 is not None else 0.0
    G = p.lambda2 * vm * gb.alpha_bar_max + g3m
    rep.rows.append(
        _row(
            "(113)",
            "Gθ/(λ1+Kθ) ≪ 2KR",
            much_less * 2 * kR - G / a1,
            f"Gθ/(λ1+Kθ) = {G / a1:.4g} vs {much_less:g}·2KR = {much_less * 2 * kR:.4g} "
            f"(Gθ = λ2Vm sup|ᾱ| + g3,m, sup|ᾱ| = {gb.alpha_bar_max:.3g}, g3,m = {g3m:.3g})",
            "the y1 ultimate bound of (114) stays well inside the ball of radius 2KR",
            "trajectory" if g3 is not None else "params",
        )
    )
    rep.rows.append(
        _row(
            "(115)",
            "KR > (λ1+Kθ)/2",
            kR - a1 / 2,
            f"KR = {kR:g} vs {a1 / 2:g}",
            "eR decays after the Young split of the β a′ eR y1 term in (119)",
        )
    )
    C = 1.0
    b120 = min(a1 / (a1 + C), math.sqrt(kR), 2.0)
    b120_tight = min(2 * a1 / (a1 + 2 * C), math.sqrt(kR))
    rep.beta = 0.5 * b120
    rep.rows.append(
        _row(
            "(120)",
            "β < min{(λ1+Kθ)/(λ1+Kθ+C), √KR, 2}",
            b120,
            f"β ∈ (0, {b120:.4g}) with |C| ≤ 1 (derived from (118): (0, {b120_tight:.4g})); "
            f"reported β = {rep.beta:.4g}",
            "an admissible cross-term weight exists: Vθ,2 decreases outside a ball",
        )
    )
    rep.rows.append(
        _row(
            "(116)/(117)",
            "Mθ,1, Mθ,2 ≻ 0 ⇔ β < √KR",
            math.sqrt(kR) - rep.beta,
            f"β = {rep.beta:.4g} vs √KR = {math.sqrt(kR):.4g}",
            "Vθ,2 is positive definite and decrescent",
        )
    )


def guidance_geometry_margin(params) -> tuple[float, str]:
    """Margin of the position-point geometry: 1 − ky|ε|/(ux − Vx), worst of t = 0 and the target.

    With ηd = atan2(uy, ux − Vx) and uy = −ky(py + ε sin η − yd) (24, 44), turning the robot moves
    the position point sideways and with it ηd: ∂ηd/∂η = −ky ε cos η (ux − Vx)/((ux − Vx)² + uy²),
    at most ky|ε|/(ux − Vx). When that reaches 1, turning toward ηd moves ηd away as fast and the
    heading error cannot decrease. At the target ux = 0, so ux − Vx = |Vx| (found in the
    high-fidelity study: with ε = −0.85 m and a −0.05 m/s current, ky = 0.2 fails at once and
    ky = 0.05 (gain 0.85) starts a growing heading oscillation on reaching the target).
    """
    ky = loop_inputs(params).ky
    ax0 = initial_guidance(params)["a"]
    if ax0 <= 0:
        return -math.inf, f"ux − Vx = {ax0:.4g} m/s ≤ 0 at t = 0"
    ax = min(ax0, -params.Vx) if params.Vx < 0 else ax0
    gain = ky * abs(params.epsilon) / ax
    where = "at the target (ux = 0)" if ax < ax0 else "at t = 0"
    return 1.0 - gain, f"ky|ε|/(ux − Vx) = {ky:g}·{abs(params.epsilon):.3g}/{ax:.3g} = {gain:.3g} ({where})"


def _rows_trajectory(rep, p, tr, gb, tail) -> None:
    inp = loop_inputs(p)
    margin, detail = guidance_geometry_margin(p)
    rep.rows.append(
        _row(
            "geom",
            "ky|ε| < ux − Vx (position-point geometry)",
            margin,
            detail,
            "turning reduces the heading error instead of moving ηd away (derived, not in the paper)",
        )
    )
    if tr is None:
        rep.rows.append(_na("(47)", "practical bound of |v̄n|", "sway velocity is ultimately bounded"))
        rep.rows.append(_na("(48)", "|η̃| < √2 ∀t", "attitude error small enough for V̇5 < 0"))
        rep.rows.append(_na("Vd>0", "Vd > 0 ∀t", "guidance law well defined"))
        a0 = initial_guidance(p)["a"]
        rep.rows.append(
            _row(
                "ux−Vx>0",
                "ux − Vx > 0 (t = 0)",
                a0,
                f"at t = 0: {a0:.4g} m/s (whole run needs a trajectory)",
                "approach against the current (Prop. 7)",
            )
        )
        rep.notes.append("rows marked n/a need a trajectory: check_gains(params, trajectory=run)")
        return
    t = time_axis(tr)
    w = min(tail, 0.5 * (t[-1] - t[0]))
    if w < tail:
        rep.notes.append(f"tail window shortened to {w:g} s (half the run)")
    if all(k in tr for k in ("vbar_n", "rd", "y1")):
        r_m = max(_b.ultimate_bound(t, tr["rd"], w), _b.ultimate_bound(t, tr["y1"], w))
        x_m = _b.x_m_bound(epsilon=p.epsilon, cn=p.cn, m=p.m, lambda1=p.lambda1, Vx=p.Vx, vy_amp=p.vy_amp)
        pred = _b.sway_bound_47(v_alpha=p.vy_amp * p.vy_freq, x_m=x_m, r_m=r_m, cn=p.cn, m=p.m)
        obs = _b.ultimate_bound(t, tr["vbar_n"], w)
        rep.rows.append(
            _bound_row(
                "(47)",
                "lim sup |v̄n| ≤ (|Vα| + 2|XM||rM|)/Y",
                pred,
                obs,
                f"m/s (last {w:g} s; Vα = sup|V̇y| = {p.vy_amp * p.vy_freq:.3g}, XM = {x_m:.3g}, "
                f"rM = {r_m:.3g})",
                "sway velocity is ultimately bounded (Prop. 6)",
            )
        )
    else:
        rep.rows.append(_na("(47)", "practical bound of |v̄n|", "sway velocity is ultimately bounded"))
    if "eR" in tr and "Psi" in tr:
        eta_t = np.arctan2(np.asarray(tr["eR"], float), 1.0 - np.asarray(tr["Psi"], float))
        sup = float(np.nanmax(np.abs(eta_t))) if np.any(np.isfinite(eta_t)) else math.inf
        rep.rows.append(
            _row(
                "(48)",
                "|η̃| < √2 ∀t",
                SQRT2 - sup,
                f"sup|η̃| = {sup:.4g} rad vs √2",
                "attitude error small enough for V̇5 < 0 (Prop. 7)",
                "trajectory",
            )
        )
    if "Vd" in tr:
        v = np.asarray(tr["Vd"], float)
        mn = float(np.nanmin(v)) if np.any(np.isfinite(v)) else -math.inf
        rep.rows.append(
            _row("Vd>0", "Vd > 0 ∀t", mn, f"min Vd = {mn:.4g} m/s", "guidance law well defined", "trajectory")
        )
    if "ex" in tr:
        d = approach(np.asarray(tr["ex"], float), 0.0, kx=inp.kx, ky=inp.ky, Vx=p.Vx)[0]
        mn = float(np.nanmin(d)) if np.any(np.isfinite(d)) else -math.inf
        rep.rows.append(
            _row(
                "ux−Vx>0",
                "ux − Vx > 0 ∀t",
                mn,
                f"min(ux − Vx) = {mn:.4g} m/s",
                "approach against the current (Prop. 7)",
                "trajectory",
            )
        )
