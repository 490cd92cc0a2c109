"""Parameter sweeps of any scenario, on a local process pool (default) or a Dask cluster.

- :func:`run_sweep`               -- the cartesian grid, run, stored, resumable
- :mod:`usr_rs.sweep.backends`    -- serial / local pool / Dask; :func:`~usr_rs.sweep.backends.evaluate_point`
- :mod:`usr_rs.sweep.store`       -- the journal (points.jsonl) and table (sweep.csv)
- :mod:`usr_rs.sweep.plot`        -- ultimate bound vs gain
- :mod:`usr_rs.sweep.toy`         -- ``toy-upas``, a system with a known ultimate bound
- :mod:`usr_rs.sweep.cli`         -- ``usr-rs sweep``

Example::

    from usr_rs.sweep import run_sweep
    tab = run_sweep("paper-ideal", {"k": [0.025, 0.05, 0.1, 0.2, 0.4]}, out_dir="out/sweep-k")
    tab.column("ub_ey_100s")          # lim sup |ey| over the last 100 s, per k
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usr_rs.sweep.store import Store, point_id

MetricFn = Callable[[Any, Any], dict[str, Any]]


def get_scenario(name: str):
    """:func:`usr_rs.scenarios.get` (kept for callers of the sweep API; ``toy-upas`` is in the registry)."""
    from usr_rs import scenarios

    return scenarios.get(name)


@dataclass
class SweepTable:
    """Rows (one dict per grid point, in grid order) and where the CSV lives."""

    rows: list[dict[str, Any]]
    csv_path: Path
    out_dir: Path
    grid: dict[str, list[Any]]
    wall_time_s: float = math.nan
    computed: int = 0
    scenario: str = ""

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    def column(self, name: str) -> list[Any]:
        if self.rows and name not in self.rows[0]:
            raise ValueError(f"no column {name!r}; have {', '.join(sorted(self.rows[0]))}")
        return [r.get(name) for r in self.rows]


def monotone(rows: Sequence[dict[str, Any]], key: str, metric: str) -> dict[str, Any]:
    """Whether ``metric`` strictly decreases as ``key`` grows; lists the pairs where it does not.

    Points whose run did not finish (``status`` other than ``ok``) have no ultimate bound: they are
    left out and listed under ``excluded`` with their status. With fewer than two finished points the
    verdict is ``None``.
    """
    good = [r for r in rows if r.get("status", "ok") == "ok"]
    excluded = [
        {key: r[key], "status": r.get("status"), "reason": r.get("reason", "")} for r in rows if r not in good
    ]
    pts = sorted((r[key], r.get(metric, math.nan)) for r in good)
    bad = [
        {key: [a[0], b[0]], metric: [a[1], b[1]]}
        for a, b in itertools.pairwise(pts)
        if not (math.isfinite(a[1]) and math.isfinite(b[1]) and b[1] < a[1])
    ]
    return {
        "key": key,
        "metric": metric,
        # None: fewer than two finished points, nothing to compare
        "monotone_decreasing": (not bad) if len(pts) >= 2 else None,
        "n_ok": len(pts),
        "violations": bad,
        "excluded": excluded,
    }


def _validate_grid(params_cls, grid: dict[str, Iterable[Any]]) -> dict[str, list[Any]]:
    if not isinstance(grid, dict) or not grid:
        raise ValueError("grid must be a non-empty dict {parameter: [values, ...]}")
    names = {f.name for f in params_cls.flat_fields()}
    out = {}
    for k, vals in grid.items():
        if k not in names:
            raise ValueError(
                f"grid: unknown parameter {k!r} for {params_cls.__name__}; valid: {', '.join(sorted(names))}"
            )
        vals = list(vals) if not isinstance(vals, (str, bytes)) else None
        if not vals:
            raise ValueError(f"grid[{k!r}] must be a non-empty list of values")
        out[k] = vals
    return out


def parse_grid(params_cls, specs: Sequence[str]) -> dict[str, list[Any]]:
    """``["k=0.025,0.05", "ky=1,2"]`` → ``{"k": [0.025, 0.05], "ky": [1.0, 2.0]}`` parsed by field type."""
    from usr_rs.params.base import parse_value

    hints = params_cls.field_types()
    grid: dict[str, list[Any]] = {}
    for s in specs:
        if "=" not in s:
            raise ValueError(f"--grid expects key=v1,v2,..., got {s!r}")
        key, text = (x.strip() for x in s.split("=", 1))
        if key not in hints:
            raise ValueError(f"--grid: unknown parameter {key!r} for {params_cls.__name__}")
        grid[key] = [parse_value(v.strip(), hints[key], key) for v in text.split(",") if v.strip()]
    return _validate_grid(params_cls, grid)


def _changes(params_cls, point: dict[str, Any]) -> dict[str, Any]:
    """The parameter changes of a point. A swept ``k`` on a batched scenario (``k_cases``) runs one case."""
    ch = dict(point)
    names = {f.name for f in params_cls.flat_fields()}
    if "k" in ch and "k_cases" in names and "k_cases" not in ch:
        ch["k_cases"] = (ch["k"],)
    return ch


def run_sweep(
    scenario: str,
    grid: dict[str, list[Any]],
    *,
    out_dir: str | os.PathLike[str],
    backend: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    metric_fns: Sequence[MetricFn] = (),
    params: Any = None,
    sets: Sequence[str] = (),
    duration: float | None = None,
    tails: Sequence[float] = (100.0, 50.0),
    resume: bool = True,
    batch: int = 1,
    plot: bool = True,
    on_point: Callable[[dict[str, Any]], None] | None = None,
) -> SweepTable:
    """Run ``scenario`` on the cartesian product of ``grid`` and tabulate ultimate bounds.

    Args:
        scenario: registered scenario name (``usr-rs list``).
        grid: ``{parameter: [values]}``; points are the cartesian product in key order.
        out_dir: directory of ``sweep.csv`` (table), ``points.jsonl`` (journal), ``sweep.json``, plots.
        backend: ``"local"`` (process pool, default), ``"dask"`` or ``"serial"`` (in-process).
        scheduler: Dask scheduler address ``tcp://HOST:PORT``; with ``backend="dask"`` and no address a
            LocalCluster of ``workers`` processes is started and closed.
        workers: pool / LocalCluster size (default: the CPUs available).
        metric_fns: extra ``fn(result, params) -> dict`` evaluated in the worker (must be picklable:
            top-level functions).
        params, sets, duration: base parameters (default: the scenario's), ``key=value`` overrides and
            the simulated time.
        tails: tail windows [s] of the lim sup estimates ``ub_ex_<w>s``, ``ub_ey_<w>s``.
        resume: skip points already in ``out_dir`` (same scenario and base parameters).
        batch: points per task. For a batched scenario (parameters with ``k_cases``, only ``k`` swept)
            a task runs its points as one batch of cases: much faster than one run per point. The
            chunks depend only on the grid order and ``batch``, so every backend computes the same
            numbers; a different ``batch`` changes results in the last bits (batched BLAS sums).

    Returns:
        a :class:`SweepTable` (list of dicts + CSV path).
    """
    import time

    from usr_rs.sweep import backends

    tails = _check_options(backends.BACKENDS, backend, scheduler, workers, batch, tails)
    sc = get_scenario(scenario)
    params = _base_params(sc, scenario, params, sets, duration)
    grid = _validate_grid(sc.params_cls, grid)
    points = [dict(zip(grid, vals, strict=True)) for vals in itertools.product(*grid.values())]
    for pt in points:  # validate every point before anything runs
        params.replace(**_changes(sc.params_cls, pt))
    order = [point_id(pt) for pt in points]
    names = [getattr(f, "__qualname__", repr(f)) for f in metric_fns]
    manifest = {
        "scenario": scenario,
        "grid": grid,
        "order": order,
        "base": params.to_dict(),
        "metrics": {"tails": tails, "metric_fns": names},
    }
    store = Store(out_dir, manifest, resume=resume)
    todo = [(pt, pid) for pt, pid in zip(points, order, strict=True) if not store.done(pid)]
    specs = _specs(sc, scenario, params.to_dict(), list(grid), todo, tails, metric_fns)

    def done(row: dict[str, Any]) -> None:
        store.add(row)
        if on_point is not None:
            on_point(row)

    t0 = time.perf_counter()
    if specs:
        chunks = [specs[i : i + batch] for i in range(0, len(specs), batch)]
        backends.run(backend, chunks, done, scheduler=scheduler, workers=workers)
    wall = time.perf_counter() - t0
    csv_path = store.write_csv(order)
    rows = store.ordered(order)
    tab = SweepTable(
        rows, csv_path, store.dir, grid, wall_time_s=wall, computed=len(specs), scenario=scenario
    )
    _write_summary(tab, tails, backend)
    if plot and rows:
        from usr_rs.sweep.plot import plot_bounds

        try:
            plot_bounds(tab, tails)
        except ValueError:
            pass
    return tab


def _specs(sc: Any, scenario: str, base: dict[str, Any], keys: list[str], todo: list[tuple[dict, str]],
           tails: list[float], metric_fns: Sequence[MetricFn]) -> list[dict[str, Any]]:  # fmt: skip
    """One task spec per point to compute (what a backend's worker runs)."""
    return [
        {
            "scenario": scenario,
            "module": sc.fn.__module__,
            "base": base,
            "point": pt,
            "changes": _changes(sc.params_cls, pt),
            "point_id": pid,
            "tails": tails,
            "metric_fns": list(metric_fns),
            "batch_key": "k" if keys == ["k"] and "k_cases" in base else None,
        }
        for pt, pid in todo
    ]


def _check_options(
    known: Iterable[str], backend: str, scheduler: str | None, workers: int | None, batch: int,
    tails: Sequence[float],
) -> list[float]:  # fmt: skip
    """``ValueError`` for options of :func:`run_sweep` out of range; the tail windows as floats."""
    if backend not in known:
        raise ValueError(f"backend must be one of {', '.join(known)}, got {backend!r}")
    if scheduler is not None and backend != "dask":
        raise ValueError(f"scheduler is only used with backend='dask' (got backend={backend!r})")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch must be an integer >= 1, got {batch!r}")
    out = [float(w) for w in tails]
    if not out or any(not (math.isfinite(w) and w > 0) for w in out):
        raise ValueError(f"tails must be positive window lengths [s], got {out!r}")
    return out


def _base_params(sc: Any, name: str, params: Any, sets: Sequence[str], duration: float | None) -> Any:
    """The sweep's base parameters: ``params`` (default: the scenario's) with ``sets`` and ``duration``."""
    cls = sc.params_cls
    if params is None:
        params = cls()
    elif not isinstance(params, cls):
        raise TypeError(f"params for {name!r} must be {cls.__name__}, got {type(params).__name__}")
    if sets:
        params = params.with_overrides(list(sets))
    if duration is not None:
        params = params.replace(duration=duration)
    return params


def _write_summary(tab: SweepTable, tails: Sequence[float], backend: str) -> None:
    """``summary.json``: monotonicity of the ultimate bounds in the first grid key, timing, backend."""
    import json

    from usr_rs.results import _jsonable, atomic_write_bytes

    key = next(iter(tab.grid))
    mono = {}
    for sig in ("ey", "ex"):
        for w in tails:
            col = f"ub_{sig}_{w:g}s"
            if tab.rows and col in tab.rows[0]:
                mono[col] = monotone(tab.rows, key, col)
    summary = {
        "points": len(tab),
        "computed_now": tab.computed,
        "wall_time_s": tab.wall_time_s,
        "backend": backend,
        "monotone_in": key,
        "monotone": mono,
    }
    atomic_write_bytes(tab.out_dir / "summary.json", json.dumps(_jsonable(summary), indent=2).encode())


__all__ = ["SweepTable", "monotone", "parse_grid", "run_sweep"]
