"""Windowed metrics say when their window is not stationary: the VIV amplitude over the first half
of its window against the second half (10 % + 0.01 D), on synthetic responses of a known envelope."""

from __future__ import annotations

import numpy as np
import pytest
from usr_rs.scenarios.viv import VivParams, viv_metrics, window_warning
from usr_rs.stationarity import drift_warning, halves


def _response(p: VivParams, envelope) -> dict[str, np.ndarray]:
    """Y(t) = A(t) sin(2π f t) at the benchmark's step, f the Strouhal-like 0.2 U/D, in metres."""
    t = np.arange(1, int(p.duration / p.dt_max) + 1) * p.dt_max
    y = envelope(t) * np.sin(2 * np.pi * 0.2 * p.u / p.d * t) * p.d
    zero = np.zeros_like(t)
    return {"t": t, "y": y, "vy": zero, "fx": zero + 1e-3, "fy": zero}


P = VivParams()  # window 90-150 s = 90-150 D/U


def test_a_decaying_amplitude_is_reported_not_stationary():
    # the u_red = 4, D/h = 16 case: A/D ≈ 0.57 at the window's start, ≈ 0.2 at its end
    a = _response(P, lambda t: np.interp(t, [0, 90, 150], [0.57, 0.57, 0.2]))
    m = viv_metrics(a, P)
    assert m["amplitude_max"] == pytest.approx(0.56, abs=0.01)  # the metric alone hides the decay
    w = window_warning(a, P)
    assert w is not None and w.startswith("amplitude_max is not stationary over its window [90, 150] s")
    assert "tolerance 10% + 0.01 D" in w


@pytest.mark.parametrize("change", [0.0, 0.04])
def test_a_saturated_amplitude_within_the_tolerance_passes(change):
    a = _response(P, lambda t: 0.5 - change * (t - 90.0) / 60.0)  # up to 0.04 D (8 %) of drift
    assert window_warning(a, P) is None


def test_small_amplitudes_use_the_absolute_tolerance():
    a = _response(P, lambda t: np.where(t < 120.0, 0.012, 0.004))  # 3x, but below 0.01 D apart
    assert window_warning(a, P) is None


def test_halves_and_the_rule():
    t = np.linspace(0.0, 10.0, 101)
    first, second = halves(t, 4.0)
    assert (
        t[first].min() == 4.0 and t[first].max() < 7.0 and t[second].min() == 7.0 and t[second].max() == 10.0
    )
    assert drift_warning("m", 1.0, 1.1, (0.0, 1.0)) is None  # |Δ| = 0.1 <= 10 % of 1.1
    assert drift_warning("m", 1.0, 1.2, (0.0, 1.0)) is not None
    assert drift_warning("m", float("nan"), 1.0, (0.0, 1.0)) is None  # undefined: no claim
