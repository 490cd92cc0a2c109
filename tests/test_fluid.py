"""FluidSolver (usr_rs.fluid): input validation, error contract, fields, forces, GIL release.

The numerics (operator convergence, conservation, penalization, Taylor–Green, Lamb–Oseen,
zero-allocation step) are tested in Rust (``cargo test -p vpm_core --release``); here we test the
Python contract and a few end-to-end physical properties through the binding.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from usr_rs.fluid import FluidSolver


def small(**kw):
    kw.setdefault("free_stream", (0.1, 0.0))
    return FluidSolver(64, 32, 2.0, 1.0, 1e-4, **kw)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"nx": 4}, "nx"),
        ({"ny": 100000}, "ny"),
        ({"nu": 0.0}, "nu"),
        ({"nu": -1e-3}, "nu"),
        ({"nu": float("nan")}, "nu"),
        ({"ly": 0.7}, "ly"),
        ({"lcfl": 2.0}, "lcfl"),
        ({"dt_max": 0.0}, "dt_max"),
        ({"lambda_f": -1.0}, "lambda_f"),
        ({"threshold": 1.5}, "threshold"),
        ({"taper_cells": 100}, "taper_cells"),
        ({"precision": "f16"}, "precision"),
    ],
)
def test_invalid_parameters_raise_value_error_naming_them(kwargs, name):
    args = {"nx": 64, "ny": 32, "lx": 2.0, "ly": 1.0, "nu": 1e-4}
    args.update(kwargs)
    pos = [args.pop(k) for k in ("nx", "ny", "lx", "ly", "nu")]
    with pytest.raises(ValueError, match=name):
        FluidSolver(*pos, **args)


def test_rust_side_validates_too():
    from usr_rs import _core

    with pytest.raises(ValueError, match="precision"):
        _core.FluidSolver(64, 32, 2.0, 1.0, 1e-3, precision="half")

    with pytest.raises(ValueError, match="nu"):
        _core.FluidSolver(64, 32, 2.0, 1.0, -1.0)
    with pytest.raises(ValueError, match="nx"):
        _core.FluidSolver(2, 32, 2.0, 1.0, 1e-3)
    s = _core.FluidSolver(64, 32, 2.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match="body index"):
        s.set_pose(3, (1.0, 0.5, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="dt"):
        s.step(1.0)  # above h²/(4ν)


def test_body_outside_domain_is_value_error():
    fs = small()
    with pytest.raises(ValueError, match="not inside the domain"):
        fs.add_circle(0.02, 0.5, 0.05)
    with pytest.raises(ValueError, match="not inside the domain"):
        fs.add_ellipse(1.0, 0.98, 0.2, 0.05, angle=math.pi / 2)
    k = fs.add_circle(1.0, 0.5, 0.05)
    with pytest.raises(ValueError, match="not inside the domain"):
        fs.set_pose(k, 1.99, 0.5, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="boundary"):
        fs.add_body_sdf(lambda X, Y: X - 0.1)


def test_non_finite_field_is_runtime_error_naming_step_and_time():
    fs = small()
    w = np.zeros((32, 64))
    w[10:20, 10:20] = 1e307  # overflows in the Poisson solve
    fs.vorticity = w
    with pytest.raises(RuntimeError, match=r"non-finite .* at step 0, t = 0"):
        fs.step()
    with pytest.raises(ValueError, match="finite"):
        fs.vorticity = np.full((32, 64), np.nan)


def test_fields_shapes_chi_range_and_forces_dict():
    fs = small()
    k = fs.add_circle(0.5, 0.5, 0.08)
    e = fs.add_ellipse(1.2, 0.5, 0.15, 0.03, angle=0.4, velocity=(0.0, 0.05, 1.0))
    assert (k, e) == (0, 1)
    dt = fs.step()
    assert 0 < dt <= 1e-3 and fs.t == pytest.approx(dt)
    chi = fs.chi
    assert chi.shape == (32, 64) and chi.min() >= 0.0 and chi.max() == pytest.approx(1.0)
    u, v = fs.velocity
    assert u.shape == v.shape == (32, 64) and np.all(np.isfinite(u))
    f = fs.forces(k)
    assert set(f) == {"fx_pen", "fy_pen", "m_pen", "fx_proj", "fy_proj", "m_proj"}
    assert f["fx_pen"] > 0.0  # drag on a fixed cylinder in a +x stream points along +x
    with pytest.raises(ValueError):
        fs.forces(5)


def test_chi_is_one_inside_and_area_matches_circle():
    fs = FluidSolver(256, 128, 2.0, 1.0, 1e-4)
    fs.add_circle(1.0, 0.5, 0.1)
    chi = fs.chi
    X, Y = np.meshgrid(fs.x, fs.y)
    r = np.hypot(X - 1.0, Y - 0.5)
    assert np.all(chi[r < 0.1 - 2 * fs.h] == 1.0) and np.all(chi[r > 0.1 + 2 * fs.h] == 0.0)
    assert chi.sum() * fs.h**2 == pytest.approx(math.pi * 0.01, rel=5e-3)


def test_sdf_body_equals_builtin_circle():
    a, b = FluidSolver(128, 64, 2.0, 1.0, 1e-4), FluidSolver(128, 64, 2.0, 1.0, 1e-4)
    a.add_circle(0.7, 0.4, 0.1)
    b.add_body_sdf(lambda X, Y: np.hypot(X - 0.7, Y - 0.4) - 0.1, center=(0.7, 0.4))
    np.testing.assert_allclose(a.chi, b.chi, atol=1e-12)


def test_penalization_drives_biot_savart_velocity_inside_spinning_disc_to_rigid_rotation():
    # A spinning disc in fluid at rest, one step: the velocity induced by the new vorticity ω_λ
    # (through Poisson, what the next step sees) approaches Ω × r inside the body as λΔt grows.
    # (Rotation only: a translating body's normal velocity is not representable by ω_λ alone —
    # the Biot–Savart velocity of U·χ is U/2 inside a disc — and is established by the flow.)
    def err(lam):
        fs = FluidSolver(128, 64, 2.0, 1.0, 1e-4, lambda_f=lam)
        fs.add_circle(1.0, 0.5, 0.15, velocity=(0.0, 0.0, 3.0))
        fs.step(1e-3)
        u, v = fs.velocity
        X, Y = np.meshgrid(fs.x, fs.y)
        inside = np.hypot(X - 1.0, Y - 0.5) < 0.1
        us, vs = -3.0 * (Y - 0.5), 3.0 * (X - 1.0)
        return np.max(np.hypot(u - us, v - vs)[inside])

    # β = min(1, λfΔt) (docs/fluid.md, "Body representation"): the slip shrinks with λf up to
    # λfΔt = 1 and is the same for any larger λf (the projection limit, independent of λfΔt)
    e = [err(lam) for lam in (10.0, 1e3, 1e6)]
    assert e[0] > e[1] and e[1] == e[2], e
    # 0.52 % of the largest body speed (0.3 % with the implicit update: the penalized core of the
    # offset mask ends δ = 0.35ε inside the surface, closer to r = 0.1)
    assert e[2] < 0.006 * 0.45, e


def test_time_varying_free_stream_callable_is_used():
    calls = []

    def stream(t):
        calls.append(t)
        return (0.1, 0.02 * math.sin(t))

    fs = small(free_stream=stream)
    n = fs.advance(0.01)
    assert n >= 10 and len(calls) >= n and fs.t == pytest.approx(0.01)


def test_step_releases_the_gil():
    fs = FluidSolver(512, 256, 2.0, 1.0, 1e-4, free_stream=(0.1, 0.0))
    fs.add_circle(0.5, 0.5, 0.05)
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    th = threading.Thread(target=ticker)
    th.start()
    t0 = time.perf_counter()
    for _ in range(20):
        fs.step(1e-3)
    t1 = time.perf_counter()
    stop.set()
    th.join()
    during = [t for t in ticks if t0 < t < t1]
    # With the GIL held the ticker could not run during the 20 steps at all.
    assert len(during) >= 3, (len(during), t1 - t0)


def test_lamb_oseen_circulation_conserved_and_decay_through_binding():
    # Lamb–Oseen vortex from t0 = 2 s to 4 s (ν = 2e-3 m²/s): peak ω ∝ 1/t, Γ conserved.
    nu, n = 2e-3, 96
    fs = FluidSolver(n, n, 2.0, 2.0, nu, origin=(-1.0, -1.0), dt_max=0.01)
    X, Y = np.meshgrid(fs.x, fs.y)

    def lo(t):
        return np.exp(-(X**2 + Y**2) / (4 * nu * t)) / (4 * math.pi * nu * t)

    fs.vorticity = lo(2.0)
    fs.advance(2.0)
    w = fs.vorticity
    assert w.sum() * fs.h**2 == pytest.approx(1.0, abs=1e-9)
    assert np.max(np.abs(w - lo(4.0))) / lo(4.0).max() < 5e-3


def test_step_until_lands_on_the_end_time_without_exceeding_the_stable_step():
    fs = small(dt_max=0.02)
    fs.add_circle(0.5, 0.5, 0.05)
    while fs.t < 0.1:
        dt = fs.step_until(0.1)
        assert 0 < dt <= 0.9 * fs.h**2 / (4 * 1e-4) * (1 + 1e-12) or fs.t == pytest.approx(0.1)
    assert fs.t == pytest.approx(0.1, abs=1e-12)


def test_f32_poisson_transforms_follow_the_f64_cylinder_to_single_precision():
    # The opt-in precision="f32": a started cylinder wake, 60 adaptive steps. The drag
    # and the vorticity follow f64 to a relative 2e-6 (measured: 4e-8 and 2e-7; ψ carries ~1e-7
    # and the steps amplify it little), but are not bit-identical (the f32 pipeline really ran).
    def run(precision):
        fs = FluidSolver(128, 64, 2.0, 1.0, 1e-4, free_stream=(0.1, 0.0), precision=precision)
        assert fs.precision == precision
        fs.add_circle(0.5, 0.5, 0.05)
        fx = []
        for _ in range(60):
            fs.step()
            fx.append(fs.drag_lift(0, 0.1, 0.1)[0])
        return np.array(fx), fs.vorticity.copy(), fs.t

    a, wa, ta = run("f64")
    b, wb, tb = run("f32")
    assert ta == pytest.approx(tb, rel=1e-9)
    assert np.max(np.abs(b - a)) <= 2e-6 * np.max(np.abs(a)), (a[-3:], b[-3:])
    assert np.max(np.abs(wb - wa)) <= 2e-6 * np.max(np.abs(wa))
    assert not np.array_equal(wa, wb)


_SIMD_RUN = """
import hashlib, sys
import numpy as np
from usr_rs.fluid import FluidSolver
fs = FluidSolver(128, 64, 2.0, 1.0, 3e-4, free_stream=(0.5, 0.0), precision=sys.argv[1])
fs.add_circle(0.5, 0.5, 0.06)
fs.advance(0.2)
print(hashlib.sha256(np.asarray(fs.vorticity).tobytes()).hexdigest(), repr(fs.drag_lift(0, 0.5, 0.12)))
"""


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_avx2_paths_give_the_baseline_bits_over_a_whole_run(precision: str) -> None:
    """The run-time AVX2 paths (particle loop, maxima, real-FFT untangling, diffusion rows) and the
    baseline code (``USR_RS_SIMD=0``) give the same vorticity bits and forces after 0.2 s of a
    cylinder start (docs/fluid.md, "AVX2 step kernels"). On a CPU without AVX2 both runs take the
    baseline code and the test checks determinism only."""
    import os
    import subprocess
    import sys

    out = []
    for flag in ("1", "0"):
        env = dict(os.environ, USR_RS_SIMD=flag, RAYON_NUM_THREADS="1")
        r = subprocess.run(
            [sys.executable, "-c", _SIMD_RUN, precision], env=env, capture_output=True, text=True
        )
        assert r.returncode == 0, r.stderr
        out.append(r.stdout.strip())
    assert out[0] == out[1]
