"""Where sweep points run: in-process (``serial``), a local process pool (``local``, default) or a Dask
cluster (``dask``: an existing scheduler at ``tcp://HOST:PORT``, or a LocalCluster started here).

Every backend calls the same pure function :func:`evaluate_point` on a picklable spec, so the numbers
do not depend on the backend. Results are handed to ``on_done`` as they finish (any order).
"""

from __future__ import annotations

import importlib
import math
import os
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

BACKENDS = ("serial", "local", "dask")


def default_metrics(result, params, tails: Iterable[float]) -> dict[str, Any]:
    """Ultimate bounds lim sup |ex|, |ey| over each tail window, plus the scenario's status."""
    from usr_rs.stability._traj import arrays_of, select_case, time_axis
    from usr_rs.stability.bounds import ultimate_bound

    arrs = select_case(arrays_of(result), 0)
    t = time_axis(arrs)
    out: dict[str, Any] = {}
    for sig in ("ex", "ey"):
        if sig not in arrs:
            continue
        x = np.asarray(arrs[sig], dtype=float)
        for w in tails:
            ww = min(float(w), float(t[-1] - t[0]))
            out[f"ub_{sig}_{w:g}s"] = float(ultimate_bound(t, x, ww))
    status = "ok"
    if "status" in arrs:
        s = np.asarray(arrs["status"]).reshape(-1)
        status = str(s[0]) if s.size else "ok"
    m = getattr(result, "metrics", {}) or {}
    cases = m.get("cases") if isinstance(m, dict) else None
    if isinstance(cases, list) and cases and isinstance(cases[0], dict):
        status = str(cases[0].get("status", status))
        if cases[0].get("reason"):
            out["reason"] = str(cases[0]["reason"])
    elif isinstance(m, dict) and "status" in m:
        status = str(m["status"])
    out["status"] = status
    return out


def evaluate_point(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one grid point (in a worker): build the parameters, run the scenario, compute metrics."""
    from usr_rs import scenarios

    if spec.get("module"):
        importlib.import_module(spec["module"])
    sc = scenarios.get(spec["scenario"])
    p = sc.params_cls.from_dict(spec["base"]).replace(**spec["changes"])
    t0 = time.perf_counter()
    row: dict[str, Any] = dict(spec["point"])
    try:
        res = sc.fn(p, progress=False)
        row.update(default_metrics(res, p, spec["tails"]))
        for fn in spec.get("metric_fns") or ():
            row.update(fn(res, p))
    except (ArithmeticError, np.linalg.LinAlgError, FloatingPointError) as e:
        row.update(status="failed", reason=f"{type(e).__name__}: {e}")
    row["wall_time_s"] = time.perf_counter() - t0
    row["point_id"] = spec["point_id"]
    return row


def _cpus() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def run_serial(specs: list[dict], on_done: Callable[[dict], None], **_: Any) -> None:
    for s in specs:
        on_done(evaluate_point(s))


def run_local(specs: list[dict], on_done: Callable[[dict], None], *, workers: int | None = None, **_) -> None:
    """A process pool (spawned workers, one point per task)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    n = min(workers or _cpus(), max(len(specs), 1))
    if n <= 1:
        return run_serial(specs, on_done)
    with ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn")) as ex:
        futs = [ex.submit(evaluate_point, s) for s in specs]
        for f in as_completed(futs):
            on_done(f.result())


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise ImportError(
            "backend='dask' needs dask.distributed, an optional extra: pip install 'usr_rs[dask]'"
        ) from None
    return distributed


def run_dask(
    specs: list[dict],
    on_done: Callable[[dict], None],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    retries: int = 3,
    **_: Any,
) -> None:
    """Dask: connect to ``scheduler`` or start a LocalCluster of ``workers`` single-threaded processes.

    Tasks are submitted with ``retries``; a task running on a worker that dies is rescheduled by the
    scheduler, and every finished point is already in the store, so nothing is lost or recomputed.
    """
    distributed = _import_distributed()
    cluster = None
    if scheduler:
        if not isinstance(scheduler, str) or "://" not in scheduler:
            raise ValueError(f"scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}")
        client = distributed.Client(scheduler, timeout="20s")
    else:
        cluster = distributed.LocalCluster(
            n_workers=workers or _cpus(), threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = distributed.Client(cluster)
    try:
        futs = [
            client.submit(
                evaluate_point, s, key=f"usr-rs-{_hash(s['point_id'])}", retries=retries, pure=False
            )
            for s in specs
        ]
        for f in distributed.as_completed(futs):
            on_done(f.result())
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _hash(s: str) -> str:
    import hashlib

    return hashlib.sha1(s.encode()).hexdigest()[:16]


def run(backend: str, specs: list[dict], on_done: Callable[[dict], None], **kw: Any) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    {"serial": run_serial, "local": run_local, "dask": run_dask}[backend](specs, on_done, **kw)


def is_finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
