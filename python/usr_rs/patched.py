"""Local refinement: the VPM solver with a fine patch around the bodies (docs/refinement.md).

Thin typed wrapper over ``usr_rs._core.PatchedSolver`` (crate ``vpm_core``): the coarse grid covers
the domain (the paper's grid), a patch of whole coarse cells around the bodies is refined ``ratio``
times; the two levels are coupled by superposition (each advects its own vorticity, the velocity
by a Biot–Savart split) and take one common step. Bodies live on the fine level and must keep
``body_clearance`` fine cells from the patch's edge.

Example::

    from usr_rs.patched import PatchedSolver
    ps = PatchedSolver(256, 128, 2.0, 1.0, nu=1e-4, patch=(0.3, 1.0, 0.3, 0.7), ratio=2,
                       free_stream=(0.1, 0.0))
    k = ps.add_circle(0.5, 0.5, 0.05)
    ps.advance(0.5)
    ps.forces(k)["fx_pen"]          # drag per unit depth (N/m), from the fine level

Errors: ``ValueError`` naming the parameter and its allowed range; ``RuntimeError`` for a diverged
step (naming the step and the time).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from usr_rs import _core
from usr_rs._flow import LIMITS, FreeStream, _Flow
from usr_rs._forward import core_attr

if TYPE_CHECKING:
    from typing import Unpack

    from usr_rs._core import Numerics

_MARGIN = LIMITS["patch_margin"]
_RATIO = LIMITS["patch_ratio"]
#: The default patch Poisson method (the first of ``LIMITS["patch_poisson"]``).
PATCH_POISSON = LIMITS["patch_poisson"][0]


def body_inset(r: float, *, ratio: int, h_fine: float, eps_factor: float) -> float:
    """Distance (m) from the patch's edge that the centre of a body of bounding radius ``r`` (m)
    must keep on a patch refined ``ratio`` times with fine cell ``h_fine`` (m) and ε =
    ``eps_factor``·h_fine: the body's raster box (r + ε/2 + h_fine) plus :attr:`PatchedSolver.
    body_clearance` fine cells. The one rule the solver enforces (crate ``vpm_core``,
    ``patched::body_inset``), for checking a set-up before a run; ``ValueError`` naming the
    argument out of range."""
    return _core.patch_body_inset(float(r), int(ratio), float(h_fine), float(eps_factor))


#: Margins (m) of a patch that follows a swimmer, around its straight chain at the start
#: (docs/moving-patch.md): ahead of the head, behind the tail (the near wake), and to each side
#: (the gait's lateral excursion and its vortices).
FOLLOW_AHEAD = 0.17
FOLLOW_WAKE = 0.25
FOLLOW_SIDE = 0.2
#: Distance (m) inside the region the bodies must stay in at which a following patch is re-placed.
FOLLOW_TRIGGER = 0.02


def follow_box(
    x: float, y: float, heading: float, half_length: float, *, domain: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    """The starting box ``(x0, x1, y0, y1)`` (m) of a patch that follows a straight body of
    half-length ``half_length`` (m) centred at ``(x, y)`` with ``heading`` (rad): the body's
    rectangle extended by :data:`FOLLOW_AHEAD`, :data:`FOLLOW_WAKE` and :data:`FOLLOW_SIDE` in
    its own frame, rotated, its bounding box clipped to ``domain`` ``(x0, x1, y0, y1)``."""
    c, s = math.cos(heading), math.sin(heading)
    corners = [
        (x + c * a - s * b, y + s * a + c * b)
        for a in (-half_length - FOLLOW_WAKE, half_length + FOLLOW_AHEAD)
        for b in (-FOLLOW_SIDE, FOLLOW_SIDE)
    ]
    xs, ys = [p[0] for p in corners], [p[1] for p in corners]
    return (
        max(min(xs), domain[0]),
        min(max(xs), domain[1]),
        max(min(ys), domain[2]),
        min(max(ys), domain[3]),
    )


class PatchedSolver(_Flow):
    """Coarse grid ``nx × ny`` over ``lx × ly`` (m) with a refinement patch.

    Args:
        nx, ny, lx, ly, nu, origin, free_stream and the numerics keywords: as
            :class:`usr_rs.fluid.FluidSolver` (each level with its own h; no taper on the fine one).
        patch: ``(x0, x1, y0, y1)`` (m): the patch is the smallest block of whole coarse cells that
            covers it; it must keep ``LIMITS["patch_margin"]`` coarse cells from the domain's edge.
        ratio: refinement ratio h_coarse / h_fine, an integer in ``LIMITS["patch_ratio"]``.
        patch_poisson: how the fine level gets its streamfunction, one of
            ``LIMITS["patch_poisson"]``: ``"superposition"`` (the default: padded free-space patch
            and box solves) or ``"dirichlet"`` (a fast sine-transform solve on the patch with the
            coarse solution as boundary values; docs/refinement.md, "Patch Poisson methods").
    """

    _core: _core.PatchedSolver

    def __init__(
        self,
        nx: int,
        ny: int,
        lx: float,
        ly: float,
        nu: float,
        *,
        patch: tuple[float, float, float, float],
        ratio: int,
        origin: tuple[float, float] = (0.0, 0.0),
        free_stream: FreeStream = (0.0, 0.0),
        patch_poisson: str = PATCH_POISSON,
        **numerics: Unpack[Numerics],
    ) -> None:
        grid, kw = self._start((nx, ny, lx, ly, nu), origin, free_stream, dict(numerics))
        cells, size = _patch_cells(patch, grid, self.origin)
        if isinstance(ratio, bool) or not isinstance(ratio, (int, np.integer)):
            raise ValueError(f"invalid ratio = {ratio!r}: allowed an integer in [{_RATIO[0]}, {_RATIO[1]}]")
        self._core = _core.PatchedSolver(*grid, cells=cells, size=size, ratio=int(ratio), **kw)
        self._core.set_patch_poisson(patch_poisson)
        self.h = self._core.coarse_grid[2]

    ratio = core_attr[int]("Refinement ratio.")
    fine_grid = core_attr[tuple[int, int, float, float, float]](
        "``(nx, ny, h, x0, y0)`` of the patch's fine grid."
    )
    body_clearance = core_attr[int]("Fine cells a body keeps from the patch's edge.")
    shifts = core_attr[int]("Re-placements of a patch that follows its bodies (:meth:`follow`).")
    patch_poisson = core_attr[str]("The patch Poisson method (``superposition`` or ``dirichlet``).")

    def follow(self, trigger: float = FOLLOW_TRIGGER) -> None:
        """From now on the patch follows its bodies (docs/moving-patch.md): before a step, when a
        body comes within ``trigger`` (m) of the region it must stay in, the patch moves by whole
        coarse cells to put the bodies back where they are now relative to it, and its vorticity
        moves with it (circulation and linear impulse kept to rounding). ``ValueError`` naming
        ``trigger`` when it is negative or leaves the bodies no room."""
        self._core.follow(float(trigger))

    def phase_times(self) -> dict[str, float]:
        """Wall-clock seconds per part of the steps since :meth:`reset_phase_times`: each level's
        phases (``coarse/<phase>``, ``fine/<phase>``) and the two-level parts (``coupling``: R ω_f
        and the box solve; ``transfers``; ``replace``: re-placements of a following patch)."""
        return self._core.phase_times()

    def reset_phase_times(self) -> None:
        """Zero :meth:`phase_times`."""
        self._core.reset_phase_times()

    @property
    def fine_vorticity(self) -> np.ndarray:
        """The fine level's vorticity (1/s) on the patch, (ny_f, nx_f)."""
        return self._core.fine_vorticity()

    def circulation(self) -> float:
        """Total circulation of both levels (m²/s)."""
        return self._core.circulation()

    def __repr__(self) -> str:
        nxf, nyf = self.fine_grid[:2]
        return (
            f"PatchedSolver({self.nx}x{self.ny}, h={self.h:.4g}; "
            f"patch {nxf}x{nyf} x{self.ratio}, t={self.t:.4g})"
        )


def _patch_cells(
    patch: tuple[float, float, float, float],
    grid: tuple[int, int, float, float, float],
    origin: tuple[float, float],
) -> tuple[tuple[int, int], tuple[int, int]]:
    """The first coarse cell and the size in coarse cells of the smallest block of whole cells that
    covers ``patch`` ``(x0, x1, y0, y1)`` (m); ``ValueError`` unless it keeps the margin."""
    if len(patch) != 4 or not all(math.isfinite(float(v)) for v in patch):
        raise ValueError(f"invalid patch = {patch!r}: allowed four finite numbers (x0, x1, y0, y1) in m")
    x0, x1, y0, y1 = (float(v) for v in patch)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"invalid patch = {patch!r}: allowed x0 < x1 and y0 < y1")
    nx, ny, lx, ly, _ = grid
    h = lx / nx
    i0 = math.floor((x0 - origin[0]) / h + 1e-9)
    j0 = math.floor((y0 - origin[1]) / h + 1e-9)
    mx = math.ceil((x1 - origin[0]) / h - 1e-9) - i0
    my = math.ceil((y1 - origin[1]) / h - 1e-9) - j0
    m = _MARGIN
    if i0 < m or j0 < m or i0 + mx + m > nx or j0 + my + m > ny:
        lo, hi = (origin[0] + m * h, origin[1] + m * h), (origin[0] + lx - m * h, origin[1] + ly - m * h)
        raise ValueError(
            f"invalid patch = {patch!r}: allowed inside x in [{lo[0]:.6g}, {hi[0]:.6g}], "
            f"y in [{lo[1]:.6g}, {hi[1]:.6g}] m ({m} coarse cells from the domain's edge)"
        )
    return (i0, j0), (mx, my)
