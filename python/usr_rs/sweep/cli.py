"""``usr-rs sweep SCENARIO --grid k=0.025,0.05,0.1,0.2,0.4 --out DIR [--backend local|dask] ...``."""

from __future__ import annotations

import argparse
import json
import math


def _cmd_sweep(args: argparse.Namespace) -> int:
    from usr_rs.sweep import get_scenario, monotone, parse_grid, run_sweep

    sc = get_scenario(args.scenario)
    grid = parse_grid(sc.params_cls, args.grid)
    backend = args.backend or ("dask" if args.scheduler else "local")
    tails = args.tail or [100.0, 50.0]

    def show(row: dict) -> None:
        pt = ", ".join(f"{k}={row[k]}" for k in grid)
        ub = ", ".join(f"{k}={v:.4g}" for k, v in row.items() if k.startswith("ub_") and isinstance(v, float))
        print(f"done {pt}: {row.get('status')} {ub} ({row.get('wall_time_s', math.nan):.1f} s)", flush=True)

    tab = run_sweep(
        args.scenario,
        grid,
        out_dir=args.out,
        backend=backend,
        scheduler=args.scheduler,
        workers=args.workers,
        sets=args.set,
        duration=args.duration,
        tails=tails,
        resume=not args.no_resume,
        batch=args.batch,
        on_point=show,
    )
    key = next(iter(grid))
    mono = {f"ub_ey_{w:g}s": monotone(tab.rows, key, f"ub_ey_{w:g}s") for w in tails}
    print(
        json.dumps(
            {
                "csv": str(tab.csv_path),
                "points": len(tab),
                "computed": tab.computed,
                "wall_time_s": round(tab.wall_time_s, 2),
                "backend": backend,
                "monotone": {k: v["monotone_decreasing"] for k, v in mono.items()},
            },
            indent=2,
        )
    )
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="sweep parameters of a scenario (local pool or Dask)")
    p.add_argument("scenario")
    p.add_argument(
        "--grid", action="append", required=True, metavar="KEY=V1,V2,...", help="swept values (repeatable)"
    )
    p.add_argument("--out", required=True, help="output directory (resumed if it holds the same sweep)")
    p.add_argument("--backend", choices=("local", "dask", "serial"), default=None, help="default: local")
    p.add_argument("--scheduler", default=None, help="Dask scheduler tcp://HOST:PORT (implies dask)")
    p.add_argument("--workers", type=int, default=None, help="pool / LocalCluster size (default: CPUs)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="fixed parameter override")
    p.add_argument("--duration", type=float, default=None, help="simulated time per point [s]")
    p.add_argument("--tail", type=float, action="append", default=None, help="tail window [s] (repeatable)")
    p.add_argument("--batch", type=int, default=1, help="points per task (batched scenarios: one run)")
    p.add_argument("--no-resume", action="store_true", help="recompute every point")
    p.set_defaults(func=_cmd_sweep)
