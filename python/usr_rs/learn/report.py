"""The report source of a learned policy: its metrics on the tuner's ensemble beside the tuned and
Table I rows of the tuning report, and one coupled run beside the paper's controller in the same
sitting, with the command, commit, date and machine (docs/reports.md)."""

from __future__ import annotations

import datetime as _dt
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs import machine
from usr_rs.learn.evaluate import HifiTransfer, load_policy, rollout_ensemble
from usr_rs.params.base import Params, param
from usr_rs.tune.cost import run_metrics
from usr_rs.tune.ensemble import sample_ensemble
from usr_rs.tune.optimise import finite_json
from usr_rs.tune.report import git_commit


@dataclass(frozen=True)
class HifiSettings(Params):
    """The coupled run: ``TableIIWeakCurrent`` on a reduced grid (with its ×2 refinement patch)."""

    duration: float = param(2.0, "s", "simulated time of the coupled run (0: none)", ge=0.0)
    nx: int = param(256, "", "grid cells in x", ge=16, integer=True)
    ny: int = param(128, "", "grid cells in y", ge=16, integer=True)


def hifi_episode(policy_of: Any, s: HifiSettings, *, seed: int = 0) -> dict[str, Any]:
    """One ``PositionHoldHifi-v0`` episode of ``policy_of(env)``: mean P⁺ and energy from the Rust joint
    law's torques and rates (``info["power_pos"]``), RMS and final position error, status."""
    import gymnasium as gym

    import usr_rs.envs  # noqa: F401  (registers the ids)
    from usr_rs.envs import HifiEnvConfig
    from usr_rs.envs.baseline import run_episode
    from usr_rs.params import TableIIWeakCurrent

    env = gym.make(
        "usr_rs/PositionHoldHifi-v0",
        params=TableIIWeakCurrent(nx=s.nx, ny=s.ny),
        config=HifiEnvConfig(duration=s.duration, action_repeat=1),
    )
    t0 = time.perf_counter()
    ep = run_episode(env, policy_of(env), seed=seed)
    wall = time.perf_counter() - t0
    dt = env.unwrapped.params.control_dt
    e = np.hypot(ep["ex"], ep["ey"])
    power = np.asarray(ep["power_pos"], dtype=float)
    return {
        "simulated_s": float(len(power) * dt),
        "energy": float(np.sum(power) * dt),
        "mean_power": float(np.mean(power)) if power.size else math.nan,
        "rms_error": float(np.sqrt(np.mean(e * e))),
        "final_ex": float(ep["ex"][-1]),
        "final_ey": float(ep["ey"][-1]),
        "status": str(ep["status"]),
        "wall_s": wall,
    }


def make_report(
    policy: str | Path,
    *,
    ensemble_size: int = 64,
    ensemble_seed: int = 1,
    duration: float = 100.0,
    tail: float = 30.0,
    compare: str | Path | None = None,
    hifi: HifiSettings | None = None,
) -> dict[str, Any]:
    """The report source (module docstring) of the policy saved at ``policy``."""
    from usr_rs.envs import PaperHifiPolicy

    model = load_policy(policy)
    ens = sample_ensemble(ensemble_size, seed=ensemble_seed)
    t0 = time.perf_counter()
    run = rollout_ensemble(model, ens, duration=duration)
    failed = run.fail_time[np.isfinite(run.fail_time)]
    rows = [
        {
            "design": "learned (PPO)",
            **run_metrics(run, tail),
            "fail_time_median": float(np.median(failed)) if failed.size else None,
        }
    ]
    wall = time.perf_counter() - t0
    if compare is not None:
        rows += [_row(r) for r in json.loads(Path(compare).read_text())["data"]["rows"]]
    h = HifiSettings() if hifi is None else hifi
    hifi_rows = []
    if h.duration > 0:
        for name, of in (("learned (PPO)", lambda env: HifiTransfer(model, env)), ("paper", PaperHifiPolicy)):
            hifi_rows.append({"policy": name, "grid": f"{h.nx}×{h.ny} + ×2 patch", **hifi_episode(of, h)})
    train_json = Path(policy).with_name("train.json")
    return finite_json(
        {
            "command": " ".join(["usr-rs", *sys.argv[1:]]) if sys.argv and "usr-rs" in sys.argv[0] else None,
            "commit": git_commit(),
            "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "machine": machine.describe(),
            "source": "JSON output of usr-rs learn evaluate; the tuned and Table I rows are those of "
            f"{compare} (the tuner's verification on the same ensemble)"
            if compare
            else "JSON output of usr-rs learn evaluate",
            "data": {
                "ensemble": {
                    "size": ensemble_size,
                    "seed": ensemble_seed,
                    "duration": duration,
                    "tail": tail,
                },
                "evaluation_wall_s": wall,
                "training": json.loads(train_json.read_text()) if train_json.exists() else None,
                "rows": rows,
                "hifi": hifi_rows,
            },
            "notes": hifi_notes(hifi_rows, h),
        }
    )


def hifi_notes(rows: list[dict[str, Any]], h: HifiSettings) -> str:
    """One paragraph of the coupled runs' numbers (printed under the report's table)."""
    if not rows:
        return ""
    parts = [
        f"{r['policy']}: mean P⁺ {r['mean_power']:.3g} W/m, energy {r['energy']:.3g} J/m, RMS ‖e‖ "
        f"{r['rms_error']:.3g} m, final (ex, ey) = ({r['final_ex']:.3f}, {r['final_ey']:.3f}) m, "
        f"{r['simulated_s']:.2f} s simulated ({r['status']})"
        for r in rows
    ]
    return (
        f"Coupled flow (`PositionHoldHifi-v0`, TableIIWeakCurrent on {h.nx} × {h.ny} with its ×2 "
        f"patch, {h.duration:g} s from the env's seeded start, the same sitting): " + "; ".join(parts) + "."
    )


_ROW_KEYS = (
    "mean_power",
    "station_power",
    "transit_power",
    "tail_ey_mean",
    "tail_ey_max",
    "u_max",
    "cases_failed",
)


def _row(r: dict[str, Any]) -> dict[str, Any]:
    return {"design": r["design"], **{k: r[k] for k in _ROW_KEYS}, "fail_time_median": None}
