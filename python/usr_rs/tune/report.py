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
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from usr_rs import machine
from usr_rs.params import TableI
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
    verify_dt: float | None = None,
    backend: str = "serial",
    workers: int | None = None,
    max_candidates: int = 5,
) -> dict[str, Any]:
    """The report dict (JSON-ready) of a finished search against ``base`` (default: the search's base).

    The search checks the condition rows on its first ``check_cases`` cases; here the
    ``max_candidates`` best candidates are checked on every case first, then the first that passes is
    verified at ``verify_dt`` (default ``base.dt``) beside ``base``."""
    cfg = search.config
    base = TableI.from_dict(cfg["base"]) if base is None else base
    cost = CostSettings.from_dict(cfg["cost"])
    s = cfg["search"]
    ens = sample_ensemble(
        s["ensemble_size"],
        seed=s["ensemble_seed"],
        ranges=EnsembleRanges.from_dict(cfg["ensemble"]),
        target=(base.xd, base.yd),
    )
    margins = cfg["margins"]
    ref = evaluate([base], ens, cost.replace(check_cases=0), margins)[0]
    chosen = None
    for cand in candidates(search.records, ref)[:max_candidates]:  # every case's rows checked now
        full = evaluate([base.replace(**cand["values"])], ens, cost.replace(check_cases=0), margins)[0]
        if choose([full], ref) is not None:
            chosen = {**full, "values": cand["values"], "generation": cand["generation"]}
            break
    out: dict[str, Any] = {
        "command": " ".join(["usr-rs", *sys.argv[1:]]) if sys.argv and "usr-rs" in sys.argv[0] else None,
        "commit": git_commit(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine.info(),
        "machine_line": machine.describe(),
        "configuration": cfg,
        "designs_evaluated": len(search.records),
        "designs_feasible": len(search.feasible),
        "reference": {"label": "Table I", "search_dt": ref},
    }
    fr = fronts(search.records)
    out["fronts"] = {k: [_point(r) for r in v] for k, v in fr.items()}
    if chosen is None:
        near = sorted(search.records, key=lambda r: r["score"])[:10]
        out["chosen"] = None
        out["binding"] = (
            Counter(r["binding"] for r in near if r["binding"]).most_common(1)[0][0] if near else None
        )
        out["verdict"] = (
            "no evaluated design is feasible at Table I's tail |ey|; the fronts bound what the search found"
        )
        return finite_json(out)
    vdt = base.dt if verify_dt is None else verify_dt
    vcost = cost.replace(dt=vdt, check_cases=0)
    tuned_params = base.replace(**chosen["values"])
    ver = evaluate([tuned_params, base], ens, vcost, margins, chunks=2, backend=backend, workers=workers)
    v_tuned, v_ref = ver
    saving = 1.0 - v_tuned["mean_power"] / v_ref["mean_power"]
    out["chosen"] = {"values": chosen["values"], "search_dt": chosen, "verified": v_tuned}
    out["reference"]["verified"] = v_ref
    out["verification_dt"] = vdt
    out["saving"] = saving
    out["claims"] = {
        f"mean joint power at least {TARGET_SAVING:.0%} below Table I": bool(saving >= TARGET_SAVING),
        "tail max |ey| no larger (ensemble mean)": bool(v_tuned["tail_ey_mean"] <= v_ref["tail_ey_mean"]),
        "tail max |ey| no larger (worst case)": bool(v_tuned["tail_ey_max"] <= v_ref["tail_ey_max"]),
        "every evaluated condition at its margin, every case": bool(v_tuned["feasible"]),
    }
    out["binding"] = v_tuned["binding"]
    out["verdict"] = (
        f"tuned gains: {saving:.1%} less mean joint power than Table I "
        f"({v_tuned['mean_power']:.3g} W vs {v_ref['mean_power']:.3g} W), tail |ey| "
        f"{v_tuned['tail_ey_mean']:.3g} m vs {v_ref['tail_ey_mean']:.3g} m "
        f"(worst {v_tuned['tail_ey_max']:.3g} "
        f"vs {v_ref['tail_ey_max']:.3g}); binding condition {v_tuned['binding']}"
    )
    return finite_json(out)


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
