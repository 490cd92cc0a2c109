"""CMA-ES over the design space (``cma``, the reference implementation of N. Hansen's CMA-ES).

Why CMA-ES and not scipy's differential evolution: the cost is a noisy-free but expensive simulation
(one generation = one batched run of the ensemble), with about ten continuous, log-scaled variables.
CMA-ES adapts a full covariance (the gains are strongly coupled: K2 against vd_max in (36a), k_phi1
against k_phi2) and needs far fewer evaluations than DE's population of 15·d; its ask/tell interface
lets every generation go to a backend of :mod:`usr_rs.sweep.backends` as one set of tasks, and be
written to a journal before the next one is asked for.

Reproducibility and resume: the search is seeded (``cma``'s ``seed`` option seeds its sampler); the
journal ``generations.jsonl`` holds every generation's points and scores. A resumed search builds a
fresh strategy with the same seed and *replays* the journal (ask, check that the asked points are the
journaled ones bit for bit, tell the journaled scores): its state is then exactly the interrupted
one, with no pickled objects. The evaluation of a design does not depend on the backend; it does on
``chunks`` (designs run side by side share BLAS calls), which is part of the configuration.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs.extras import missing
from usr_rs.params import TableI
from usr_rs.params.base import Params, param
from usr_rs.sweep import backends
from usr_rs.tune.constraints import required_margins
from usr_rs.tune.cost import CostSettings, evaluate_batch
from usr_rs.tune.ensemble import Ensemble, EnsembleRanges, sample_ensemble
from usr_rs.tune.space import DesignSpace

JOURNAL = "generations.jsonl"
CONFIG = "tune.json"


@dataclass(frozen=True)
class SearchSettings(Params):
    """CMA-ES settings and where the evaluations run."""

    seed: int = param(1, "", "seed of the CMA-ES sampler (>= 1)", ge=1, integer=True)
    generations: int = param(20, "", "number of generations", ge=1, integer=True)
    popsize: int = param(10, "", "designs per generation (λ of CMA-ES)", ge=2, integer=True)
    sigma0: float = param(0.2, "", "initial step size in the unit box", gt=0.0, le=1.0)
    ensemble_size: int = param(64, "", "cases of the ensemble", ge=1, integer=True)
    ensemble_seed: int = param(0, "", "seed of the ensemble draw", ge=0, integer=True)
    chunks: int = param(2, "", "tasks per generation (designs are split among them)", ge=1, integer=True)


@dataclass
class Search:
    """The outcome of :func:`tune`: every evaluated design, in order, and the configuration."""

    config: dict[str, Any]
    records: list[dict[str, Any]] = field(default_factory=list)

    @property
    def feasible(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["feasible"]]

    @property
    def best(self) -> dict[str, Any] | None:
        """The feasible design of lowest cost (None if no design was feasible)."""
        f = self.feasible
        return min(f, key=lambda r: r["cost"]) if f else None


def evaluate(
    params: list[TableI],
    ensemble: Ensemble,
    settings: CostSettings,
    margins: dict[str, float],
    *,
    chunks: int = 1,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
) -> list[dict[str, Any]]:
    """:func:`usr_rs.tune.cost.evaluate_batch` of ``params`` split into ``chunks`` tasks on a backend."""
    n = max(1, min(chunks, len(params)))
    parts = [list(a) for a in np.array_split(np.arange(len(params)), n)]
    tasks = [
        dict(params=[params[i] for i in ix], ensemble=ensemble, settings=settings, margins=margins)
        for ix in parts
    ]
    out = backends.map_tasks(evaluate_batch, tasks, backend=backend, workers=workers, scheduler=scheduler)
    return [row for rows in out for row in rows]


def _configuration(space, cost, search, ranges, margins, x0) -> dict[str, Any]:
    return {
        "variables": [{"name": v.name, "lo": v.lo, "hi": v.hi} for v in space.variables],
        "base": space.base.to_dict(),
        "cost": cost.to_dict(),
        "search": search.to_dict(),
        "ensemble": ranges.to_dict(),
        "margins": margins,
        "x0": [float(v) for v in x0],
    }


def tune(
    out: str | Path,
    *,
    space: DesignSpace | None = None,
    cost: CostSettings | None = None,
    search: SearchSettings | None = None,
    ranges: EnsembleRanges | None = None,
    margins: dict[str, float] | None = None,
    x0: np.ndarray | None = None,
    backend: str = "serial",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Search:
    """Minimise the cost of :mod:`usr_rs.tune.cost` with CMA-ES; journal and configuration in ``out``.

    ``x0``: start point in the unit box (default: the base parameters' coordinates, i.e. Table I's
    gains). With ``resume`` an existing journal in ``out`` of the same configuration is replayed and
    the search continues (``ValueError`` if the configuration differs); without it the journal is
    started anew. ``progress(line)`` receives one line per generation (default: stderr).
    """
    try:
        import cma
    except ImportError:
        raise missing("usr_rs.tune", "cma", "tune") from None
    space = DesignSpace() if space is None else space
    cost = CostSettings() if cost is None else cost
    search = SearchSettings() if search is None else search
    ranges = EnsembleRanges() if ranges is None else ranges
    req = required_margins(margins)
    x0 = space.coordinates(space.base) if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (space.dim,) or not np.all((x0 >= 0) & (x0 <= 1)):
        raise ValueError(f"x0 must be a point of the unit box of shape ({space.dim},), got {x0!r}")
    say = progress or (lambda line: print(line, file=sys.stderr, flush=True))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    config = _configuration(space, cost, search, ranges, req, x0)
    journal = out / JOURNAL
    done: list[dict[str, Any]] = []
    if resume and (out / CONFIG).exists():
        old = json.loads((out / CONFIG).read_text())
        if _identity(old) != _identity(json.loads(json.dumps(config))):
            raise ValueError(f"{out} holds a search of another configuration; use a new --out or --no-resume")
        if journal.exists():
            done = [json.loads(line) for line in journal.read_text().splitlines() if line.strip()]
    else:
        journal.unlink(missing_ok=True)
    (out / CONFIG).write_text(json.dumps(config, indent=2, ensure_ascii=False) + "\n")
    ens = sample_ensemble(
        search.ensemble_size, seed=search.ensemble_seed, ranges=ranges, target=(space.base.xd, space.base.yd)
    )
    opts = {"seed": search.seed, "popsize": search.popsize, "bounds": [0.0, 1.0], "verbose": -9}
    es = cma.CMAEvolutionStrategy(list(x0), search.sigma0, opts)
    result = Search(config)
    t_start = time.perf_counter()
    for g in range(search.generations):
        X = [np.asarray(x, dtype=float) for x in es.ask()]
        if g < len(done):  # replay
            rec = done[g]
            if [x.tolist() for x in X] != rec["x"]:
                raise ValueError(f"journal {journal} does not replay (generation {g}): not this search's")
            rows = rec["designs"]
        else:
            plist = [space.params(x) for x in X]
            rows = evaluate(
                plist,
                ens,
                cost,
                req,
                chunks=search.chunks,
                backend=backend,
                workers=workers,
                scheduler=scheduler,
            )
            for x, row in zip(X, rows, strict=True):
                row["values"] = space.values(x)
            with journal.open("a") as fh:
                rows = finite_json(rows)
                fh.write(json.dumps({"generation": g, "x": [x.tolist() for x in X], "designs": rows}) + "\n")
        es.tell(X, [r["score"] for r in rows])
        for r in rows:
            result.records.append({"generation": g, **r})
        best = result.best
        msg = (
            f"generation {g + 1}/{search.generations}: {len(result.records)} designs, "
            f"{len(result.feasible)} feasible"
        )
        if best is not None:
            msg += (
                f"; best J = {best['cost']:.4g} W (P = {best['mean_power']:.4g} W, "
                f"tail |ey| = {best['tail_ey_mean']:.3g} m, binding {best['binding']})"
            )
        msg += f" [{'replayed' if g < len(done) else f'{time.perf_counter() - t_start:.0f} s'}]"
        say(msg)
    return result


def _identity(config: dict[str, Any]) -> dict[str, Any]:
    """What a journal must match to be resumed: everything but the number of generations (a search
    can be extended)."""
    return {**config, "search": {k: v for k, v in config["search"].items() if k != "generations"}}


def load(out: str | Path) -> Search:
    """The designs journaled in ``out`` (a finished or interrupted search)."""
    out = Path(out)
    config = json.loads((out / CONFIG).read_text())
    res = Search(config)
    for line in (out / JOURNAL).read_text().splitlines():
        if line.strip():
            rec = json.loads(line)
            res.records.extend({"generation": rec["generation"], **r} for r in rec["designs"])
    if not res.records:
        raise ValueError(f"no designs in {out / JOURNAL}")
    return res


def finite_json(x: Any) -> Any:
    """``x`` with non-finite floats as None (standard JSON)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_json(v) for v in x]
    return x
