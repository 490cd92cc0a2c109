"""The coupled simulation: VPM fluid + N-link snake stepped together in Rust (Algorithm 1, crate ``fsi``).

Typed wrapper of :class:`usr_rs._core.CoupledSim` in the form the extension allows without restating
it: a subclass. Every method and property of the core class (typed once, in ``_core.pyi``, which a
test checks against the compiled signatures) is this class's; it adds :meth:`CoupledSim.from_params`,
the one place that decides what the Rust constructor is given for a :class:`~usr_rs.params.TableII`.

Example::

    import numpy as np
    from usr_rs.coupled import CoupledSim
    from usr_rs.params import TableII

    sim = CoupledSim.from_params(TableII(nx=128, ny=64))
    sim.set_joint_reference(np.zeros(7), np.zeros(7), np.zeros(7))
    sim.advance_pd(0.01)                      # 10 fluid steps with the in-loop joint law (13)
    sim.link_poses()                          # (N, 3): x, y, angle of every link
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from usr_rs import _core
from usr_rs.params.hifi import TableII

__all__ = ["CoupledSim"]


class CoupledSim(_core.CoupledSim):
    """Fluid (VPM, Algorithm 1) + N-link snake (eqs. 57-62); the constructor is the core's, exactly
    what ``fsi::CoupledSim::new`` takes: ``CoupledSim(fluid, snake, *, vx, vy_amp, vy_freq, n_sub)``
    with a ``usr_rs._core.FluidSolver`` and a ``usr_rs._core.SnakeMBS`` (moved in); :meth:`from_params`
    builds one from a TableII."""

    @classmethod
    def from_params(cls, p: TableII, *, obstacles: tuple[tuple[float, float, float], ...] = ()) -> CoupledSim:
        """The coupled solver for ``p``, swimmer straight at (x0, y0) moving with the current.

        Everything the Rust constructor is given is decided here: the fluid (grid, the numerics of
        ``p``'s :class:`~usr_rs.params.parts.FluidNumerics`, a refinement patch of ``patch_ratio``
        over ``patch_x0 … patch_y1`` when ``patch_ratio`` is set (docs/refinement.md), the fixed
        circular ``obstacles`` (x, y, r), fluid bodies 0..len-1 before the links), the snake and its
        initial state — a straight chain, CM at (x0, y0), every link at the heading eta0, moving
        with the current's constant part Vx (Vy(0) = 0) — the current ``SinusoidalCurrent(Vx,
        vy_amp, vy_freq)``, the same numbers the controller's current model uses, and the in-loop
        joint law (13) with ``p``'s gains.
        """
        n = p.n_links
        current = p.current()
        if p.patch_ratio:  # local refinement around the swimmer (docs/refinement.md)
            from usr_rs.patched import PatchedSolver, follow_box

            box = (p.patch_x0, p.patch_x1, p.patch_y0, p.patch_y1)
            if p.patch_follow:  # around the swimmer, moving with it (docs/moving-patch.md)
                m = 2.0 * p.h
                inside = (m, p.lx - m, m, p.ly - m)
                box = follow_box(p.x0, p.y0, math.radians(p.eta0_deg), n * p.half_length, domain=inside)
                box = _holding(box, obstacles, inside)
            patched = PatchedSolver(
                p.nx, p.ny, p.lx, p.ly, p.nu, patch=box, ratio=p.patch_ratio, patch_poisson=p.patch_poisson,
                **p.solver_numerics(),
            )  # fmt: skip
            if p.patch_follow:
                patched.follow()
            fluid = patched._core
        else:
            fluid = _core.FluidSolver(p.nx, p.ny, p.lx, p.ly, p.nu, **p.solver_numerics())
        for x, y, r in obstacles:  # fluid bodies 0..len-1, before the links
            fluid.add_circle(x, y, r)
        snake = _core.SnakeMBS(
            n, p.a, p.b, p.c, p.rho_s, added_mass=p.added_mass,
            added_inertia=p.added_mass * p.half_length**2 / 3.0, added_mass_correction=p.added_mass > 0.0,
        )  # fmt: skip
        snake.set_state([p.x0, p.y0], np.full(n, math.radians(p.eta0_deg)), [current.Vx, 0.0], np.zeros(n))
        sim = cls(fluid, snake, vx=current.Vx, vy_amp=current.amplitude, vy_freq=current.omega, n_sub=p.n_sub)
        sim.set_joint_pd(p.joint_scale, p.k_phi1, p.k_phi2, p.u_max)
        return sim

    def __repr__(self) -> str:
        nx, ny, h, _, _ = self.grid()
        size = f"{nx * h:g}x{ny * h:g} m"
        return f"CoupledSim({nx}x{ny} on {size}, h={h:g} m, t={self.t:.6g} s, steps={self.steps})"


def _holding(
    box: tuple[float, float, float, float],
    obstacles: Sequence[tuple[float, float, float]],
    inside: tuple[float, float, float, float],
) -> tuple[float, float, float, float]:
    """``box`` grown to hold every obstacle ``(x, y, r)`` with :data:`usr_rs.patched.FOLLOW_SIDE`
    around it, clipped to ``inside``: the one patch holds all bodies (docs/moving-patch.md), and
    the follow rule then moves it with their union."""
    from usr_rs.patched import FOLLOW_SIDE

    x0, x1, y0, y1 = box
    for x, y, r in obstacles:
        m = r + FOLLOW_SIDE
        x0, x1, y0, y1 = min(x0, x - m), max(x1, x + m), min(y0, y - m), max(y1, y + m)
    return max(x0, inside[0]), min(x1, inside[1]), max(y0, inside[2]), min(y1, inside[3])
