"""The tuning result against Table I on the same ensemble: the chosen design, the saving, the fronts,
and where the numbers came from (command, commit, date, machine).

The chosen design is the feasible design of least mean joint power whose tail |ey| (ensemble mean
and worst case) is no larger than the reference's, with every condition row checked on every case.
It and the reference are then evaluated again with the reference's own RK4 step (TableI.dt = 5 ms;
the search may use a coarser one): the verified numbers are the ones reported. When no design
qualifies, the report names the binding condition of the designs nearest to it.
"""

from __future__ import annotations

import datetime as _dt
import math
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from usr_rs import machine
from usr_rs.params import TableI
from usr_rs.tune.constraints import required_margins
from usr_rs.tune.cost import CostSettings
from usr_rs.tune.ensemble import EnsembleRanges, sample_ensemble
from usr_rs.tune.optimise import Search, evaluate, finite_json
from usr_rs.tune.pareto import fronts

#: The saving the study is asked to show (fraction of Table I's mean joint power).
TARGET_SAVING = 0.2


def git_commit(path: Path | None = None) -> str | None:
    """The commit of the checkout holding ``path`` (this package by default), or None."""
    where = Path(__file__).resolve().parent if path is None else Path(path)
    try:
        r = subprocess.run(
            ["git", "-C", str(where), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
        dirty = subprocess.run(
            ["git", "-C", str(where), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout.strip() + ("-dirty" if dirty else "")


def candidates(records: list[dict[str, Any]], reference: dict[str, Any]) -> list[dict[str, Any]]:
    """Feasible designs with tail |ey| (ensemble mean and worst case) <= the reference's, by mean power."""
    ok = [
        r
        for r in records
        if r["feasible"]
        and r["tail_ey_mean"] <= reference["tail_ey_mean"]
        and r["tail_ey_max"] <= reference["tail_ey_max"]
    ]
    return sorted(ok, key=lambda r: r["mean_power"])


def choose(records: list[dict[str, Any]], reference: dict[str, Any]) -> dict[str, Any] | None:
    """The first of :func:`candidates` (None if there is none)."""
    c = candidates(records, reference)
    return c[0] if c else None


def compare(
    search: Search,
    *,
    base: TableI | None = None,
    verify_size: int = 64,
    verify_dt: float | None = None,
    backend: str = "serial",
    workers: int | None = None,
    max_candidates: int = 3,
) -> dict[str, Any]:
    """The report dict (JSON-ready) of a finished search against ``base`` (default: the search's base).

    Candidates are picked on the search's ensemble; then judged on a held-out ensemble of
    ``verify_size`` cases (same ranges, seed ``ensemble_seed + 1``) with every condition row checked
    on every case: the first that still uses less power at no larger tail |ey| than ``base`` is
    chosen, and it and ``base`` are run again at ``verify_dt`` (default ``base.dt``)."""
    cfg = search.config
    base = TableI.from_dict(cfg["base"]) if base is None else base
    cost = CostSettings.from_dict(cfg["cost"])
    full = cost.replace(check_cases=0)
    s = cfg["search"]
    ranges = EnsembleRanges.from_dict(cfg["ensemble"])
    target = (base.xd, base.yd)
    ens = sample_ensemble(s["ensemble_size"], seed=s["ensemble_seed"], ranges=ranges, target=target)
    held = sample_ensemble(verify_size, seed=s["ensemble_seed"] + 1, ranges=ranges, target=target)
    margins = cfg["margins"]
    run = {"backend": backend, "workers": workers}
    ref_search = evaluate([base], ens, cost, margins)[0]
    ref_held = evaluate([base], held, full, margins, **run)[0]
    out: dict[str, Any] = {
        "command": " ".join(["usr-rs", *sys.argv[1:]]) if sys.argv and "usr-rs" in sys.argv[0] else None,
        "commit": git_commit(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine.info(),
        "machine_line": machine.describe(),
        "configuration": cfg,
        "verification_ensemble": {"size": verify_size, "seed": s["ensemble_seed"] + 1},
        "designs_evaluated": len(search.records),
        "designs_feasible": len(search.feasible),
        "every_row": every_row(search.records),
        "reference": {"label": "Table I", "search": ref_search, "held_out": ref_held},
    }
    fr = fronts(search.records)
    out["fronts"] = {k: [_point(r) for r in v] for k, v in fr.items()}
    chosen = None
    tried = []
    for cand in candidates(search.records, ref_search)[:max_candidates]:
        row = evaluate([base.replace(**cand["values"])], held, full, margins, **run)[0]
        tried.append({"values": cand["values"], "held_out": row})
        if choose([row], ref_held) is not None:
            chosen = {
                "values": cand["values"],
                "generation": cand["generation"],
                "search": cand,
                "held_out": row,
            }
            break
    out["candidates_tried"] = tried
    if chosen is None:
        near = sorted(search.records, key=lambda r: r["score"])[:10]
        top = Counter(r["binding"] for r in near if r["binding"]).most_common(1)
        out["chosen"] = None
        out["binding"] = top[0][0] if top else None
        out["verdict"] = (
            "no evaluated design is feasible at Table I's tail |ey| on the held-out ensemble; "
            "the fronts bound what the search found"
        )
        return finite_json(out)
    vdt = base.dt if verify_dt is None else verify_dt
    vcost = full.replace(dt=vdt)
    tuned_params = base.replace(**chosen["values"])
    v_tuned, v_ref = evaluate([tuned_params, base], held, vcost, margins, chunks=2, **run)
    saving = 1.0 - v_tuned["mean_power"] / v_ref["mean_power"]
    chosen["verified"] = v_tuned
    out["chosen"] = chosen
    out["reference"]["verified"] = v_ref
    out["verification_dt"] = vdt
    out["saving"] = saving
    out["claims"] = {
        f"mean joint power at least {TARGET_SAVING:.0%} below Table I": bool(saving >= TARGET_SAVING),
        "tail max |ey| no larger (ensemble mean)": bool(v_tuned["tail_ey_mean"] <= v_ref["tail_ey_mean"]),
        "tail max |ey| no larger (worst case)": bool(v_tuned["tail_ey_max"] <= v_ref["tail_ey_max"]),
        "every enforced condition at its margin, every case": bool(v_tuned["feasible"]),
    }
    out["binding"] = v_tuned["binding"]
    out["verdict"] = (
        f"tuned gains: {saving:.1%} less mean joint power than Table I "
        f"({v_tuned['mean_power']:.3g} W vs {v_ref['mean_power']:.3g} W), tail |ey| "
        f"{v_tuned['tail_ey_mean']:.3g} m vs {v_ref['tail_ey_mean']:.3g} m "
        f"(worst {v_tuned['tail_ey_max']:.3g} vs {v_ref['tail_ey_max']:.3g}); binding {v_tuned['binding']}"
    )
    return finite_json(out)


def every_row(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Whether any evaluated design meets *every* condition row at :data:`DEFAULT_MARGINS` (also the
    rows a search did not enforce), and, among the designs feasible otherwise, which rows fail and
    the best margin reached on each (the binding condition when none meets them all)."""
    req = required_margins()
    meets, fails = 0, Counter()
    best: dict[str, float] = {}
    for r in records:
        if r.get("cases_failed") or any(k in r.get("violations", {}) for k in ("u", "cases_ok", "ey_limit")):
            continue
        bad = [k for k, m in r["margins"].items() if m is not None and req.get(k) is not None and m < req[k]]
        if not bad:
            meets += 1
        for k in bad:
            fails[k] += 1
        for k, m in r["margins"].items():
            if m is not None:
                best[k] = max(best.get(k, -math.inf), m)
    return {
        "designs_meeting_every_row": meets,
        "rows_failing": dict(fails.most_common()),
        "best_margin": best,
        "required": req,
    }


def _point(r: dict[str, Any]) -> dict[str, Any]:
    keys = (
        "generation",
        "mean_power",
        "station_power",
        "transit_power",
        "tail_ey_mean",
        "tail_ey_max",
        "min_slack",
        "binding",
        "values",
    )
    return {k: r.get(k) for k in keys}
