"""benches/bench_fluid.py runs end to end on a tiny grid: both cases and precisions, yardstick, scaling."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_fluid", ROOT / "benches" / "bench_fluid.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_fluid_prints_both_cases_both_precisions_the_yardstick_and_the_two_core_scaling(capsys) -> None:
    pytest.importorskip("usr_rs._core")
    bench = _bench()
    args = ["--installed", "--sizes", "64x32", "--cylinder-sizes", "64x32", "--threads", "1,2"]
    assert bench.main([*args, "--steps", "3", "--phases", "none", "--precision", "f64,f32"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith(("| synthetic |", "| cylinder |"))]
    assert len(rows) == 8, out  # two cases × two thread counts × two precisions
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    assert [c[2] for c in cells] == ["f64", "f32"] * 4, out
    for row, c in zip(rows, cells, strict=True):
        ms, dt_ud = float(c[5]), float(c[7])
        assert ms > 0.0 and dt_ud > 0.0, row
    # The synthetic case steps at exactly 1 ms (Δt·U/D = 1e-3 · 0.16 / 0.1); the cylinder adapts.
    assert all(float(c[7]) == pytest.approx(0.0016, abs=1e-4) for c in cells[:4])
    assert "machine two-process scaling" in out and "numpy" in out
    scaling = [line for line in out.splitlines() if line.startswith("| synthetic 64x32 |")]
    assert len(scaling) == 2, out  # one per precision
