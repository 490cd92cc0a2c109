"""Every fluid numerics field of a scenario's parameters reaches every solver the scenario builds.

The Rust constructors are replaced by a spy that records their keyword arguments and stops; each
scenario's solver builder is then called with numerics that differ from every default."""

from __future__ import annotations

import dataclasses

import pytest
from usr_rs import _core
from usr_rs.coupled import CoupledSim
from usr_rs.params import TableII, TableIIWeakCurrent
from usr_rs.params.parts import FluidNumerics
from usr_rs.params.wake import WakeParams
from usr_rs.scenarios.cylinder import CylinderParams, simulate_cylinder
from usr_rs.scenarios.viv import VivParams, simulate_viv
from usr_rs.scenarios.wake import cylinder_solver

#: A value for every FluidNumerics field, none of them a default of any scenario.
NUMERICS = dict(lcfl=0.2, dt_max=0.002, lambda_f=2e4, rho_f=990.0, threshold=1e-5, taper_cells=4,
                eps_factor=2.5, surface_offset=0.3, precision="f32")  # fmt: skip


class _Built(Exception):
    """Raised by the spy: the solver's arguments are recorded, nothing is allocated."""


@pytest.fixture
def built(monkeypatch):
    calls: list[tuple[str, dict]] = []

    def spy(kind):
        def ctor(*args, **kw):
            calls.append((kind, kw))
            raise _Built

        return ctor

    monkeypatch.setattr(_core, "FluidSolver", spy("FluidSolver"))
    monkeypatch.setattr(_core, "PatchedSolver", spy("PatchedSolver"))
    return calls


def test_the_numerics_cover_every_field():
    assert set(NUMERICS) == {f.name for f in dataclasses.fields(FluidNumerics)}
    for cls in (TableII, WakeParams, CylinderParams, VivParams):
        p = cls()
        assert all(getattr(p, k) != v for k, v in NUMERICS.items()), cls


def _patched(cls, ratio):
    return cls(**NUMERICS, patch_ratio=ratio)


#: scenario (and level) -> (the solver builder it runs, the Rust class it builds)
CASES = {
    "cylinder-re100": (lambda: simulate_cylinder(_patched(CylinderParams, 0)), "FluidSolver"),
    "cylinder-re100 patched": (lambda: simulate_cylinder(_patched(CylinderParams, 2)), "PatchedSolver"),
    "paper-hifi": (lambda: CoupledSim.from_params(TableIIWeakCurrent(**NUMERICS)), "PatchedSolver"),
    "paper-hifi one level": (lambda: CoupledSim.from_params(_patched(TableIIWeakCurrent, 0)), "FluidSolver"),
    "paper-hifi-as-printed": (lambda: CoupledSim.from_params(TableII(**NUMERICS)), "PatchedSolver"),
    "wake-station-keeping": (lambda: CoupledSim.from_params(WakeParams(**NUMERICS).hifi()), "PatchedSolver"),
    "viv-cylinder": (lambda: simulate_viv(VivParams(**NUMERICS)), "FluidSolver"),
}


@pytest.mark.parametrize("case", CASES)
def test_every_numerics_field_reaches_the_solver(built, case):
    build, expected = CASES[case]
    with pytest.raises(_Built):
        build()
    (kind, kw), *_ = built
    assert kind == expected
    assert {k: kw[k] for k in NUMERICS} == NUMERICS


def test_the_wake_spin_up_gets_every_numerics_field_and_its_own_step(built):
    p = WakeParams(**NUMERICS, fluid_dt_max=0.01)
    with pytest.raises(_Built):
        cylinder_solver(p)
    (kind, kw), *_ = built
    assert kind == "FluidSolver" and {k: kw[k] for k in NUMERICS} == {**NUMERICS, "dt_max": 0.01}
