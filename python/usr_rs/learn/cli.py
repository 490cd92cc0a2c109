"""``usr-rs learn`` (plugged into :mod:`usr_rs.cli`).

    usr-rs learn train --out DIR [--seed 0] [--timesteps N] [--set KEY=VALUE ...]
    usr-rs learn evaluate --policy DIR/policy.zip --report FILE [--ensemble 64] [--ensemble-seed 1]
                          [--duration 100] [--tail 30] [--compare docs/results/tuning.json]
                          [--hifi-duration 2] [--hifi-nx 256] [--hifi-ny 128]

``train``: ``--set`` takes any field of :class:`~usr_rs.learn.train.TrainSettings` (parsed and
range-checked by it); writes ``DIR/policy.zip`` (SB3) and ``DIR/train.json``. ``evaluate``: the
policy on the tuner's held-out ensemble and in one coupled run, with the tuned and Table I rows of
``--compare`` beside (:mod:`usr_rs.learn.report`). Without the ``rl`` extra both exit 2 with the
install command.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _cmd_train(args: argparse.Namespace) -> int:
    from usr_rs.learn.train import TrainSettings, train

    given = [f"{k}={v}" for k in ("seed", "timesteps") if (v := getattr(args, k)) is not None]
    path = train(args.out, TrainSettings().with_overrides(given + args.set), progress=not args.quiet)
    info = json.loads((Path(args.out) / "train.json").read_text())
    print(f"{path}: {info['timesteps']} steps in {info['wall_time_s']:.0f} s")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from usr_rs.learn import report

    rep = report.make_report(
        args.policy,
        ensemble_size=args.ensemble,
        ensemble_seed=args.ensemble_seed,
        duration=args.duration,
        tail=args.tail,
        compare=args.compare,
        hifi=report.HifiSettings(duration=args.hifi_duration, nx=args.hifi_nx, ny=args.hifi_ny),
    )
    Path(args.report).parent.mkdir(parents=True, exist_ok=True)
    Path(args.report).write_text(json.dumps(rep, indent=2, ensure_ascii=False) + "\n")
    for row in rep["data"]["rows"] + rep["data"]["hifi"]:
        name = row.get("design", row.get("policy"))
        print(f"{name:>16}: " + ", ".join(f"{k} = {_fmt(row.get(k))}" for k in _SHOWN if k in row))
    return 0


_SHOWN = ("mean_power", "tail_ey_mean", "cases_failed", "rms_error", "status")


def _fmt(v: object) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    from usr_rs.learn.train import TrainSettings

    p = sub.add_parser("learn", help="train and evaluate a learned station-keeping policy (PPO)")
    s = p.add_subparsers(dest="learn_command", required=True)
    t = s.add_parser("train", help="PPO on PositionHold-v0 (batched, seeded); writes DIR/policy.zip")
    t.add_argument("--out", required=True, help="output directory")
    t.add_argument("--seed", type=int, default=None, help="seed (default 0)")
    t.add_argument("--timesteps", type=int, default=None, help="environment steps (default: TrainSettings)")
    t.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"a training setting ({', '.join(r['name'] for r in TrainSettings.describe())})",
    )
    t.add_argument("--quiet", action="store_true", help="no training log")
    t.set_defaults(func=_cmd_train)
    e = s.add_parser("evaluate", help="the policy on the tuner's ensemble and in one coupled run")
    e.add_argument("--policy", required=True, help="the SB3 zip written by 'usr-rs learn train'")
    e.add_argument("--report", required=True, help="JSON report to write")
    e.add_argument("--ensemble", type=int, default=64, help="cases of the ensemble")
    e.add_argument("--ensemble-seed", type=int, default=1, help="its seed (the tuner's held-out cases: 1)")
    e.add_argument("--duration", type=float, default=100.0, help="simulated time per case [s]")
    e.add_argument("--tail", type=float, default=30.0, help="tail window of |ey| [s]")
    e.add_argument("--compare", default=None, help="a tuning report source (docs/results/tuning.json)")
    e.add_argument("--hifi-duration", type=float, default=2.0, help="coupled run [s] (0: none)")
    e.add_argument("--hifi-nx", type=int, default=256, help="coupled run's grid (x)")
    e.add_argument("--hifi-ny", type=int, default=128, help="coupled run's grid (y)")
    e.set_defaults(func=_cmd_evaluate)
