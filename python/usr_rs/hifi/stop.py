"""Why a high-fidelity run stopped, and the parameters most likely at fault.

The solver and the controller refuse a step with an error (links overlapping or leaving the domain,
an indefinite mass matrix, non-finite values, a controller singularity). :func:`stop_reason` turns
such an error into the one line a run reports, ``"<reason>; likely cause: <parameters>"``. The
solver's typed errors (:class:`usr_rs._core.LinkOverlapError`, :class:`usr_rs._core.PatchEdgeError`)
are recognised by their class; the others by their text (:func:`stop_hint`), this module being
the one place that reads it.
"""

from __future__ import annotations

from usr_rs import _core
from usr_rs.params.hifi import TableII

#: Measured top speed [m/s] of the 8-link swimmer through the water (Table II gait, up to 2 Hz;
#: docs/hifi.md): a current faster than this carries it away whatever the controller does.
SWIMMER_TOP_SPEED = 0.22


def stop_reason(error: BaseException, p: TableII) -> str:
    """The line a run reports for ``error`` (raised by the solver or the controller): its message,
    and the likely cause among the parameters of ``p`` when one is known."""
    hint = stop_hint(error, p)
    return f"{error}; likely cause: {hint}" if hint else str(error)


def _which_body(k: int | None, n_links: int) -> str:
    """Body ``k`` of the solver: the links come first (bodies 0 … n_links − 1), then obstacles and
    spring bodies in the order they were added."""
    if k is None:
        return "a body (link, obstacle or spring body)"
    if k < n_links:
        return f"link {k + 1} of {n_links} of the swimmer"
    return f"body {k} (an obstacle or a spring body, added after the {n_links} links)"


def _start_or_target(p: TableII) -> str:
    return f"the start (x0, y0) = ({p.x0:g}, {p.y0:g}) m or the target (xd, yd) = ({p.xd:g}, {p.yd:g}) m"


def _carried_out(p: TableII) -> str | None:
    """A body left the domain or the patch: the current, when the swimmer cannot beat it."""
    fast = abs(p.Vx) > SWIMMER_TOP_SPEED
    why = f"the current Vx = {p.Vx:g} m/s is faster than the swimmer (top speed ≈ {SWIMMER_TOP_SPEED} m/s)"
    return f"{why} and carries it out; otherwise {_start_or_target(p)}" if fast else None


def stop_hint(error: BaseException, p: TableII) -> str | None:
    """The parameters most likely at fault for a run that stopped with ``error`` (None: unknown)."""
    if isinstance(error, _core.LinkOverlapError):
        cells = p.link_cells
        return (
            f"the joint gains or the gait amplitude (k_phi1 = {p.k_phi1:g}, k_phi2 = {p.k_phi2:g}, "
            f"alpha_deg = {p.alpha_deg:g}), or the grid (nx = {p.nx}, ny = {p.ny}: {cells:.1f} cells "
            "across a link; under ~2 the forces on the links are unresolved)"
        )
    if isinstance(error, _core.PatchEdgeError):
        if (current := _carried_out(p)) is not None:
            return current
        box = f"[{p.patch_x0:g}, {p.patch_x1:g}]×[{p.patch_y0:g}, {p.patch_y1:g}] m"
        return (
            f"{_which_body(getattr(error, 'body', None), p.n_links)} reached the edge of the "
            f"refinement patch {box} (bodies stay a few cells inside it): widen it (patch_x0 … "
            f"patch_y1), or set patch_ratio=0 for one level; otherwise {_start_or_target(p)}"
        )
    message = str(error)
    if "not positive definite" in message:
        return (
            f"lambda_f = {p.lambda_f:g} 1/s (the penalization factor; Table II: 1e4): too stiff a "
            "penalization makes the coupled MBS step indefinite"
        )
    if "not inside the domain" in message:
        if (current := _carried_out(p)) is not None:
            return current
        return (
            f"{_start_or_target(p)} too close to the domain's edge [0, {p.lx:g}]×[0, {p.ly:g}] m, "
            f"or the current Vx = {p.Vx:g} m/s against the swimmer's speed (top ≈ "
            f"{SWIMMER_TOP_SPEED} m/s)"
        )
    if "ux - Vx" in message:
        return (
            f"the guidance gain kx = {p.kx:g} 1/s with the current Vx = {p.Vx:g} m/s: the position point "
            f"is more than |Vx|/kx = {abs(p.Vx) / p.kx:.2f} m upstream of the target xd = {p.xd:g} m"
        )
    if "Vd = " in message:
        return f"the target (xd, yd) = ({p.xd:g}, {p.yd:g}) m was reached exactly (Vd -> 0); vd_max"
    if "Xλ" in message:
        return f"the gait amplitude alpha_deg = {p.alpha_deg:g} or phase shift delta_deg = {p.delta_deg:g}"
    if "non-finite" in message:
        return (
            f"the time step (dt_max = {p.dt_max:g} s, lcfl = {p.lcfl:g}, n_sub = {p.n_sub}) or the "
            f"stiffness of the gains (k_phi1 = {p.k_phi1:g}, k_phi2 = {p.k_phi2:g}, "
            f"lambda_f = {p.lambda_f:g})"
        )
    return None
