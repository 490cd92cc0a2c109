"""Ctrl-C stops the long loops of the bindings: ``FluidSolver.advance`` and
``CoupledSim.advance_pd`` run in chunks with the GIL released and check for signals in between, so
SIGINT raises ``KeyboardInterrupt`` within a second."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

_FLUID = """
from usr_rs import _core
f = _core.FluidSolver(128, 64, 2.0, 1.0, 1e-4, free_stream=(0.1, 0.0), taper_cells=4)
f.add_circle(0.5, 0.5, 0.05)
print("ready", flush=True)
f.advance(1e4)
"""

_COUPLED = """
import numpy as np
from usr_rs import _core
fluid = _core.FluidSolver(128, 64, 4.0, 2.0, 1e-4, taper_cells=4)
snake = _core.SnakeMBS(3, 0.03125, 0.00625, 0.01, 1000.0)
snake.set_state((2.0, 1.0), np.zeros(3), (0.0, 0.0), np.zeros(3))
sim = _core.CoupledSim(fluid, snake)
sim.set_joint_pd(0.005, 100.0, 2500.0, 100.0)
print("ready", flush=True)
sim.advance_pd(1e4)
"""


@pytest.mark.parametrize("script", [_FLUID, _COUPLED], ids=["FluidSolver.advance", "CoupledSim.advance_pd"])
def test_sigint_raises_keyboard_interrupt_within_a_second(script: str):
    p = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        line = p.stdout.readline().strip()
        if line != "ready":
            pytest.fail(f"the script did not start: {line!r} {p.communicate(timeout=10)[1]}")
        time.sleep(0.5)  # inside the Rust loop
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=10)
        elapsed = time.monotonic() - t0
    finally:
        p.kill()
    assert "KeyboardInterrupt" in err, err
    assert elapsed < 1.0, f"stopped {elapsed:.2f} s after SIGINT"
