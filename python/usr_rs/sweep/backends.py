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

from usr_rs.extras import missing
from usr_rs.sweep.store import WORKER_DIED
from usr_rs.trajectory import arrays_of, select_case, time_axis, ultimate_bound

BACKENDS = ("serial", "local", "dask")

#: Attempts per task on the local pool before it is given up as failed (the first run included).
MAX_ATTEMPTS = 3


class WorkerDied(ChildProcessError):
    """A local-pool task whose worker process died :data:`MAX_ATTEMPTS` times (an ``OSError``)."""


def default_metrics(result, params, tails: Iterable[float]) -> dict[str, Any]:
    """Ultimate bounds lim sup |ex|, |ey| over each tail window, the scenario's status, and its scalar
    metrics (``summary.json``'s, or case 0's of a batched scenario) as columns ``m_<name>``."""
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
        status = str(s[-1]) if s.size else "ok"
    m = getattr(result, "metrics", {}) or {}
    cases = m.get("cases") if isinstance(m, dict) else None
    if isinstance(cases, list) and cases and isinstance(cases[0], dict):
        status = str(cases[0].get("status", status))
        if cases[0].get("reason"):
            out["reason"] = str(cases[0]["reason"])
        ft = cases[0].get("fail_time")
        if isinstance(ft, (int, float)) and math.isfinite(ft):
            out["fail_time"] = float(ft)
    elif isinstance(m, dict) and "status" in m:
        status = str(m["status"])
    out["status"] = status
    # the scenario's own scalar metrics (e.g. wake-station-keeping's position_error_wake), as m_<name>
    scalars = cases[0] if isinstance(cases, list) and cases and isinstance(cases[0], dict) else m
    if isinstance(scalars, dict):
        for k, v in scalars.items():
            if k != "status" and isinstance(v, (int, float, str)) and not isinstance(v, bool):
                out[f"m_{k}"] = float(v) if isinstance(v, (int, float)) else v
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


def _case_result(res, i: int):
    """Case ``i`` of a multi-case Result as a single-case Result (arrays sliced, metrics["cases"][i])."""
    from usr_rs.results import Result

    nc = len(next(iter(res.cases.values())))
    arrays = {
        k: (v[i : i + 1] if np.ndim(v) >= 1 and np.shape(v)[0] == nc else v) for k, v in res.arrays.items()
    }
    metrics = dict(res.metrics)
    if isinstance(metrics.get("cases"), list):
        metrics["cases"] = [metrics["cases"][i]]
    cases = {k: [v[i]] for k, v in res.cases.items()}
    return Result(res.scenario, res.params, arrays, metrics, cases, {}, list(res.warnings))


def evaluate_chunk(specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Several points in one task. Points differing only in ``k`` of a batched scenario (``k_cases``)
    run as one batch of cases; anything else runs point by point."""
    from usr_rs import scenarios

    batchable = len(specs) > 1 and all(s.get("batch_key") == "k" for s in specs)
    if not batchable:
        return [evaluate_point(s) for s in specs]
    s0 = specs[0]
    if s0.get("module"):
        importlib.import_module(s0["module"])
    sc = scenarios.get(s0["scenario"])
    ks = tuple(s["point"]["k"] for s in specs)
    p = sc.params_cls.from_dict(s0["base"]).replace(k_cases=ks)
    t0 = time.perf_counter()
    res = sc.fn(p, progress=False)
    wall = (time.perf_counter() - t0) / len(specs)
    rows = []
    for i, s in enumerate(specs):
        ri = _case_result(res, i)
        pi = p.replace(k=ks[i], k_cases=(ks[i],))
        row: dict[str, Any] = dict(s["point"])
        row.update(default_metrics(ri, pi, s["tails"]))
        for fn in s.get("metric_fns") or ():
            row.update(fn(ri, pi))
        row["wall_time_s"] = wall
        row["point_id"] = s["point_id"]
        rows.append(row)
    return rows


def _cpus() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def run_serial(chunks: list[list[dict]], on_done: Callable[[dict], None], **_: Any) -> None:
    for c in chunks:
        for row in evaluate_chunk(c):
            on_done(row)


def run_local(
    chunks: list[list[dict]],
    on_done: Callable[[dict], None],
    *,
    workers: int | None = None,
    retries: int = MAX_ATTEMPTS,
    **_,
) -> None:
    """A process pool (spawned workers, one chunk of points per task).

    A worker that dies (killed, out of memory) breaks the pool; it is rebuilt and the chunks not yet
    handed to ``on_done`` are resubmitted, each at most ``retries`` times in all; then its points are
    reported with ``status="failed"`` and the reason (see :func:`pool_map`).
    """
    n = min(workers or _cpus(), max(len(chunks), 1))
    if n <= 1:
        return run_serial(chunks, on_done)

    def ok(i: int, rows: list[dict]) -> None:
        for row in rows:
            on_done(row)

    def failed(i: int, reason: str) -> None:
        for spec in chunks[i]:
            on_done({**spec["point"], "status": "failed", "reason": reason, "point_id": spec["point_id"]})

    pool_map(evaluate_chunk, chunks, workers=n, on_result=ok, on_failure=failed, retries=retries)


def pool_map(
    fn: Callable[[Any], Any],
    items: list[Any],
    *,
    workers: int,
    on_result: Callable[[int, Any], None],
    on_failure: Callable[[int, str], None],
    retries: int = MAX_ATTEMPTS,
) -> None:
    """``fn(items[i])`` on a spawned process pool, ``on_result(i, value)`` as each finishes (any order).

    When a worker dies the pool breaks (``BrokenProcessPool``) and every unfinished task fails with
    it, the culprit unknown: all unfinished tasks are charged one attempt, the pool is rebuilt and
    they are resubmitted. A task charged ``retries - 1`` times runs alone in a one-worker pool, so its
    next break is its own; at ``retries`` attempts it is given up: ``on_failure(i, reason)``.
    An exception raised by ``fn`` itself is not retried: it propagates, as from a plain pool.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")
    attempts = [0] * len(items)
    pending = set(range(len(items)))
    reason = WORKER_DIED + " (killed by a signal or out of memory) on each of {n} attempts"

    def charge(idx: list[int]) -> None:
        for i in idx:
            attempts[i] += 1
            if attempts[i] >= retries:
                pending.discard(i)
                on_failure(i, reason.format(n=attempts[i]))

    while pending:
        shared = sorted(i for i in pending if attempts[i] < retries - 1)
        if shared:
            with ProcessPoolExecutor(max_workers=min(workers, len(shared)), mp_context=ctx) as ex:
                futs = {ex.submit(fn, items[i]): i for i in shared}
                broken = False
                for f in as_completed(futs):
                    i = futs[f]
                    try:
                        value = f.result()
                    except BrokenProcessPool:
                        broken = True  # keep collecting: tasks finished before the break count
                        continue
                    pending.discard(i)
                    on_result(i, value)
            if broken:
                charge(sorted(i for i in shared if i in pending))
            continue
        # only suspects left: one at a time, so a break is charged to the task that caused it
        for i in sorted(pending):
            with ProcessPoolExecutor(max_workers=1, mp_context=ctx) as ex:
                try:
                    value = ex.submit(fn, items[i]).result()
                except BrokenProcessPool:
                    charge([i])
                    continue
            pending.discard(i)
            on_result(i, value)


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise missing("backend='dask'", "dask.distributed", "dask") from None
    return distributed


def run_dask(
    chunks: list[list[dict]],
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
    distributed, client, cluster, own = _dask_connect(scheduler, workers)
    try:
        futs = [
            client.submit(
                evaluate_chunk, c, key=f"usr-rs-{_hash(c[0]['point_id'])}", retries=retries, pure=False
            )
            for c in chunks
        ]
        for f in distributed.as_completed(futs):
            for row in f.result():
                on_done(row)
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def _dask_connect(scheduler: str | None, workers: int | None):
    """(distributed, client, cluster or None, whether we own the client).

    An existing default client connected to ``scheduler`` (e.g. in a notebook) is reused, not closed.
    """
    distributed = _import_distributed()
    if scheduler:
        if not isinstance(scheduler, str) or "://" not in scheduler:
            raise ValueError(f"scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}")
        try:
            c = distributed.default_client()
            if c.scheduler.address == scheduler and c.status == "running":
                return distributed, c, None, False
        except ValueError:
            pass
        return distributed, distributed.Client(scheduler, timeout="20s"), None, True
    cluster = distributed.LocalCluster(
        n_workers=workers or _cpus(), threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    return distributed, distributed.Client(cluster), cluster, True


def _hash(s: str) -> str:
    import hashlib

    return hashlib.sha1(s.encode()).hexdigest()[:16]


def run(backend: str, chunks: list[list[dict]], on_done: Callable[[dict], None], **kw: Any) -> None:
    """Evaluate every chunk of point specs on ``backend``; ``on_done(row)`` per finished point."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    {"serial": run_serial, "local": run_local, "dask": run_dask}[backend](chunks, on_done, **kw)


def map_tasks(
    fn: Callable[[Any], Any],
    items: list[Any],
    *,
    backend: str = "local",
    scheduler: str | None = None,
    workers: int | None = None,
    retries: int = 3,
) -> list[Any]:
    """``[fn(x) for x in items]`` on a backend (``fn`` must be a picklable top-level function)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "serial" or len(items) <= 1:
        return [fn(x) for x in items]
    if backend == "local":
        out: list[Any] = [None] * len(items)

        def ok(i: int, value: Any) -> None:
            out[i] = value

        def failed(i: int, reason: str) -> None:
            raise WorkerDied(f"task {i} of {len(items)}: {reason}")

        pool_map(fn, items, workers=min(workers or _cpus(), len(items)), on_result=ok, on_failure=failed,
                 retries=retries)  # fmt: skip
        return out
    distributed, client, cluster, own = _dask_connect(scheduler, workers)
    try:
        futs = client.map(fn, items, retries=retries, pure=False)
        return client.gather(futs)
    finally:
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def is_finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
