"""Bad input reaching the Rust core through the bindings: every case is a Python exception with a
message naming the quantity, never an abort, a panic, a silent reshape or an endless loop.

One test class per finding: the sliver final step, sizes checked before allocation, silent
corruption in the bindings (shapes, non-finite times, imported state), the caller's dt against the
Lagrangian CFL limit, and the shared conversion helpers.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from usr_rs import _core
from usr_rs.fluid import FluidSolver
from usr_rs.mbs import SnakeMBS


def _mem_available() -> float:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return 32 * 2**30


def _cylinder(t_end: float, *, old_rule: bool = False, callable_stream: bool = False):
    """Cylinder D = 1, U = 1, Re = 100, D/h = 8 at Δt = dt_max = 5 ms; Cd of every step."""
    stream = (lambda t: (1.0, 0.0)) if callable_stream else (1.0, 0.0)
    fs = FluidSolver(64, 32, 8.0, 4.0, 0.01, free_stream=stream, dt_max=5e-3, rho_f=1.0)
    k = fs.add_circle(2.0, 2.0, 0.5)
    cd = []
    while fs.t < t_end - 1e-12:
        if old_rule:  # the former step_until: the last step shortened to the rest
            s = fs._core
            dt = s.begin_step(None)
            if s.t + dt > t_end:
                s.begin_step(t_end - s.t)
            s.finish_step()
        else:
            fs.step_until(t_end)
        cd.append(fs.drag_lift(k, 1.0, 1.0)[0])
    return fs, np.array(cd)


class TestSliverFinalStep:
    T_END = 1300.001 * 5e-3  # 1300 steps and a 5 µs remainder

    def test_last_force_sample_is_continuous_with_the_ones_before(self):
        _, old = _cylinder(self.T_END, old_rule=True)
        fs, cd = _cylinder(self.T_END)
        assert fs.t == pytest.approx(self.T_END, abs=1e-12)
        spike = abs(old[-1] - old[-2])
        assert spike > 0.5 * abs(old[-2])  # the former rule's 5 µs step: β = λfΔt ≈ 0.05, Cd → 5 %
        assert abs(cd[-1] - cd[-2]) < 1e-3 * spike
        # Continuity over the whole landing (the last 1000 steps are evened out): no step-to-step
        # change of Cd there exceeds 0.2 % of the drag (the former 10-step evening: 7.5 %) or 10×
        # the largest of the 100 regular steps before it (the explicit penalization's band slip
        # relaxes over a few steps when Δt changes: ≈ 4×; docs/fluid.md "Body representation").
        jumps = np.abs(np.diff(cd))
        landing, regular = jumps[-1001:].max(), jumps[-1100:-1001].max()
        assert landing <= 10.0 * regular and landing < 2e-3 * cd[-1002], (landing, regular)

    def test_advance_with_a_callable_free_stream_uses_the_same_rust_rule(self):
        a, _ = _cylinder(0.0)
        b, _ = _cylinder(0.0, callable_stream=True)
        na, nb = a.advance(self.T_END), b.advance(self.T_END)
        assert na == nb == 1301
        assert a.t == b.t == pytest.approx(self.T_END, abs=1e-12)
        assert a.last_dt == b.last_dt and a.last_dt > 0.5 * 5e-3
        np.testing.assert_array_equal(a.vorticity, b.vorticity)

    def test_step_until_at_the_target_takes_no_step(self):
        fs, _ = _cylinder(0.01)
        n = fs.steps
        assert fs.step_until(0.01) == 0.0 and fs.steps == n

    def test_time_targets_must_be_finite_and_reachable(self):
        fs, _ = _cylinder(0.0)
        for bad in (math.nan, math.inf, -math.inf):
            with pytest.raises(ValueError, match="t_end"):
                fs.advance(bad)
            with pytest.raises(ValueError, match="t_end"):
                fs._core.advance(bad)
            with pytest.raises(ValueError, match="t_end"):
                fs._core.step_to(bad)
        with pytest.raises(ValueError, match="steps"):
            fs.advance(1e300)  # would need ~1e302 steps: refused instead of looping forever
        assert fs.t == 0.0


class TestSizesBeforeAllocation:
    @pytest.mark.parametrize("n", [10**6, 100_000, 1001, 2**40, 2**70, np.int64(5000)])
    def test_link_count_is_capped(self, n):
        with pytest.raises(ValueError, match=r"n_links must be an integer in \[2, 1000\]"):
            SnakeMBS(n, 0.03125, 0.00625, 0.01, 1000.0)
        with pytest.raises(ValueError, match="n_links"):
            _core.SnakeMBS(n, 0.03125, 0.00625, 0.01, 1000.0)
        with pytest.raises(ValueError, match="n_links"):
            _core.snake_matrices(n)

    def test_small_link_counts_keep_their_message(self):
        with pytest.raises(ValueError, match="n_links must be an integer >= 2"):
            _core.SnakeMBS(1, 0.03125, 0.00625, 0.01, 1000.0)
        assert SnakeMBS(1000, 0.03125, 0.00625, 0.01, 1000.0).n_links == 1000

    def test_coupled_sim_link_count_is_capped(self):
        for n in (100_000, 2**70, -1, 1):
            with pytest.raises(ValueError, match="n_links"):
                _coupled(n_links=n)

    def test_fluid_grid_larger_than_the_memory_is_refused_with_the_sizes(self):
        need = 160 * 16384**2  # the estimate of vpm_core::memory::solver_bytes (free space)
        if _mem_available() >= need:
            pytest.skip("this machine has the memory for a 16384² grid")
        with pytest.raises(ValueError, match=r"16384×16384 needs ≈ [\d.]+ GB of memory, [\d.]+ GB available"):
            _core.FluidSolver(16384, 16384, 1.0, 1.0, 1e-4)
        with pytest.raises(ValueError, match="GB available"):
            FluidSolver(16384, 16384, 1.0, 1.0, 1e-4)
        with pytest.raises(ValueError, match="GB available"):
            _coupled(nx=16384, ny=16384, lx=1.0, ly=1.0)


def _coupled(**kw):
    """A 3-link CoupledSim on 64×32 from its parts (keyword overrides go to the part that takes them)."""
    fl = dict(nx=64, ny=32, lx=1.0, ly=0.5, nu=1e-4, rho_f=1000.0, lambda_f=1e4, dt_max=1e-3, lcfl=0.1,
              threshold=1e-8)  # fmt: skip
    sn = dict(n_links=3, a=0.03125, b=0.00625, c=0.01, rho_s=1000.0)
    for k, v in kw.items():
        (fl if k in fl else sn)[k] = v
    grid = [fl.pop(k) for k in ("nx", "ny", "lx", "ly", "nu")]
    fluid = _core.FluidSolver(*grid, **fl)
    snake = _core.SnakeMBS(*sn.values())
    snake.set_state((0.5, 0.25), np.zeros(snake.n_links), (0.05, 0.0), np.zeros(snake.n_links))
    return _core.CoupledSim(fluid, snake, vx=0.05)


class TestBindingsRejectCorruptInput:
    def test_set_vorticity_requires_exactly_ny_nx(self):
        sim = _coupled()
        w0 = sim.vorticity()
        with pytest.raises(ValueError, match=r"shape \(32, 64\).*got \(64, 32\)"):
            sim.set_vorticity(np.zeros((64, 32)), 0.0)
        with pytest.raises(ValueError, match=r"shape \(32, 64\).*got \(2048,\)"):
            sim.set_vorticity(np.zeros(2048), 0.0)
        fs = _core.FluidSolver(64, 32, 2.0, 1.0, 1e-4)
        with pytest.raises(ValueError, match=r"shape \(32, 64\).*got \(64, 32\)"):
            fs.set_vorticity(np.zeros((64, 32)))
        np.testing.assert_array_equal(sim.vorticity(), w0)

    def test_set_vorticity_rejects_non_finite_time_and_values_and_changes_nothing(self):
        sim = _coupled()
        w = np.zeros((32, 64))
        for t in (math.nan, math.inf, -1.0, 1e300):
            with pytest.raises(ValueError, match="t"):
                sim.set_vorticity(w, t)
        w[3, 5] = math.nan
        with pytest.raises(ValueError, match=r"vorticity\[3, 5\] must be finite"):
            sim.set_vorticity(w, 0.5)
        assert sim.t == 0.0
        fs = _core.FluidSolver(64, 32, 2.0, 1.0, 1e-4)
        with pytest.raises(ValueError, match="finite"):
            fs.set_vorticity(w)
        with pytest.raises(ValueError, match="t"):
            fs.set_t(math.nan)

    def test_time_targets_of_the_coupled_loops_are_checked(self):
        sim = _coupled()
        sim.set_joint_pd(0.0767, 20.0, 100.0, 1.0)
        sim.set_joint_reference(np.zeros(2), np.zeros(2), np.zeros(2))
        for bad in (math.nan, math.inf, 1e300):
            with pytest.raises(ValueError, match="t_end"):
                sim.advance_pd(bad)
            with pytest.raises(ValueError, match="t_end"):
                sim.advance(bad, np.zeros(2))
        assert sim.t == 0.0 and sim.steps == 0

    def test_import_state_is_validated(self):
        sim = _coupled()
        sim.advance(2e-3, np.zeros(2))
        s = sim.export_state()
        sim.import_state(s)
        for k, v, what in [(0, 1e300, "t"), (0, math.nan, "finite"), (0, s[0] + 1.0, "time"),
                           (1, -3.0, "steps"), (2, -1.0, "last_dt")]:  # fmt: skip
            b = s.copy()
            b[k] = v
            with pytest.raises(ValueError, match=what):
                sim.import_state(b)
        with pytest.raises(ValueError, match=rf"shape \({s.size},\)"):
            sim.import_state(s[:-1])
        np.testing.assert_array_equal(sim.export_state(), s)

    def test_other_array_arguments_are_shape_checked_with_the_same_message(self):
        sim = _coupled()
        with pytest.raises(ValueError, match=r"joint_torques must have length 2 .*got 3"):
            sim.step(np.zeros(3))
        with pytest.raises(ValueError, match=r"theta must have length 3 .*got an array of shape \(3, 1\)"):
            sim.set_state(np.zeros(2), np.zeros((3, 1)), np.zeros(2), np.zeros(3))
        m = _core.SnakeMBS(3, 0.03125, 0.00625, 0.01, 1000.0)
        with pytest.raises(ValueError, match=r"joint_torques must have shape \(2,\)"):
            m.step(1e-3, np.zeros(3))
        with pytest.raises(ValueError, match=r"link_forces\[1, 0\] must be finite"):
            m.step(1e-3, np.zeros(2), np.array([[0, 0], [np.inf, 0], [0, 0]], float))
        with pytest.raises(ValueError, match="body index"):
            sim.body_force(99)


class TestCallerDtAgainstTheCflLimit:
    def _warm(self):
        # ν tiny: the diffusion limit h²/(4ν) ≈ 3900 s never binds, only the CFL limit does.
        fs = FluidSolver(64, 32, 8.0, 4.0, 1e-6, free_stream=(1.0, 0.0), dt_max=0.05, rho_f=1.0)
        fs.add_circle(2.0, 2.0, 0.5)
        for _ in range(10):
            dt_cfl = fs.step()
        assert dt_cfl < 0.05  # CFL-limited: lcfl/‖∇u‖∞
        return fs, dt_cfl

    def test_twenty_steps_far_beyond_the_cfl_step_raise(self):
        fs, dt_cfl = self._warm()
        t, n = fs.t, fs.steps
        with pytest.raises(ValueError, match=r"dt = .*Lagrangian CFL limit 1/‖∇u‖∞"):
            for _ in range(20):
                fs.step(40000 * dt_cfl)
        assert (fs.t, fs.steps) == (t, n)

    def test_a_step_at_the_cfl_limit_passes_and_just_above_fails(self):
        fs, dt_cfl = self._warm()
        with pytest.raises(ValueError) as e:
            fs.step(100 * dt_cfl)
        lim = float(re.search(r"Lagrangian CFL limit 1/‖∇u‖∞ = (\S+) s", str(e.value)).group(1))
        assert 5 * dt_cfl < lim < 20 * dt_cfl  # 1/‖∇u‖∞ = (lcfl/‖∇u‖∞)/lcfl, lcfl = 0.1
        with pytest.raises(ValueError, match="CFL"):
            fs.step(1.01 * lim)
        assert fs.step(0.999 * lim) == pytest.approx(0.999 * lim)
        assert fs.step(dt_cfl) == dt_cfl  # and the adaptive step always passes

    def test_coupled_step_is_checked_too(self):
        sim = _coupled()
        sim.advance(5e-3, np.zeros(2))
        with pytest.raises(ValueError, match="CFL"):
            sim.step(np.zeros(2), 40000 * sim.last_dt)
