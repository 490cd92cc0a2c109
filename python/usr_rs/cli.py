"""The ``usr-rs`` command line.

    usr-rs list                                   # scenarios and what they do
    usr-rs params paper-ideal                     # parameters, defaults, units, ranges
    usr-rs run paper-ideal --out out/ [--set k=0.1 ...] [--duration 60]

Further subcommands (``check-gains``, ``sweep``, ``roa``, ...) are contributed by the modules in
``_PLUGINS``: each exposes ``add_subcommands(subparsers)``. Errors in user input print one line
naming the parameter and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path

_PLUGINS = ("usr_rs.stability.cli", "usr_rs.sweep.cli")


def _cmd_list(args: argparse.Namespace) -> int:
    from usr_rs import scenarios

    for name in scenarios.available():
        sc = scenarios.get(name)
        print(f"{name:24s} {sc.description}")
    return 0


def _cmd_params(args: argparse.Namespace) -> int:
    from usr_rs import scenarios

    p = scenarios.make_params(args.scenario, sets=args.set)
    if args.json:
        print(p.to_json())
        return 0
    for row in type(p).describe():
        val = getattr(p, row["name"])
        print(f"{row['name']:14s} = {val!s:>10s} {row['unit']:8s} {row['range']:32s} {row['doc']}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from usr_rs import scenarios

    sc = scenarios.get(args.scenario)
    overrides = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    resume = getattr(args, "resume", None)
    if resume is not None:
        overrides_params = None
        summary_path = Path(resume) / "params.json"
        if summary_path.exists():
            overrides_params = sc.params_cls.from_json(summary_path.read_text())
        p = overrides_params or scenarios.make_params(args.scenario, overrides, args.set)
        out = Path(resume)
        kwargs = {"resume": True}
    else:
        p = scenarios.make_params(args.scenario, overrides, args.set)
        out = Path(args.out)
        kwargs = {}
    out.mkdir(parents=True, exist_ok=True)
    (out / "params.json").write_text(p.to_json())
    t0 = time.perf_counter()
    try:
        res = sc.fn(p, progress=not args.no_progress, out_dir=out, **kwargs)
    except TypeError as e:
        if "out_dir" not in str(e) and "resume" not in str(e):
            raise
        if kwargs:
            raise ValueError(f"scenario {args.scenario!r} does not support --resume") from None
        res = sc.fn(p, progress=not args.no_progress)
    res.metrics.setdefault("wall_time_s", time.perf_counter() - t0)
    res.save(out)
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(json.dumps({"out": str(out), "metrics": _short(res.metrics)}, indent=2))
    return 0


def _short(metrics: dict) -> dict:
    """Metrics without long lists, for the terminal."""
    return {k: v for k, v in metrics.items() if not isinstance(v, (list, dict)) or k == "cases"}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="usr-rs", description="Underwater snake robot simulator and analysis toolkit"
    )
    from usr_rs import __version__

    ap.add_argument("--version", action="version", version=f"usr_rs {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("list", help="list scenarios")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("params", help="show a scenario's parameters")
    p.add_argument("scenario")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser("run", help="run a scenario and write result.npz, summary.json, figures")
    p.add_argument("scenario")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="output directory")
    g.add_argument("--resume", metavar="DIR", help="continue an interrupted run from its checkpoint")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter (repeatable)",
    )
    p.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=_cmd_run)

    for mod in _PLUGINS:
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as e:
            if e.name and mod.startswith(e.name):
                continue
            raise
        m.add_subcommands(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError) as e:
        print(f"usr-rs: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usr-rs: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
