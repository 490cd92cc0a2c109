"""``usr-rs check-gains`` and ``usr-rs roa`` (plugged into :mod:`usr_rs.cli`).

```text
usr-rs check-gains [--scenario paper-ideal|paper-hifi] [--set k=v ...] [--vm VM] [--json]
                   [--result DIR | --simulate [--duration S]] [--case I] [--tail S]
usr-rs roa --n 200 --duration 300 --out DIR [--seed 0] [--set k=v ...] [--chunks 2]
```
"""

from __future__ import annotations

import argparse
import json


def _params(scenario: str, sets: list[str]):
    """Parameters of a paper scenario (TableI / TableII, or a scenario exposing its controller's
    TableII via ``hifi()``, e.g. wake-station-keeping); ``ValueError`` for any other scenario."""
    from usr_rs import scenarios
    from usr_rs.params import TableI, TableII

    p = scenarios.make_params(scenario, sets=sets)
    # scenarios with derived targets (wake-station-keeping) expose the controller's TableII
    q = p.hifi() if hasattr(p, "hifi") else p
    if not isinstance(q, (TableI, TableII)):
        raise ValueError(
            f"check-gains needs a scenario with the paper's controller (TableI or TableII parameters); "
            f"{scenario!r} has {type(p).__name__}"
        )
    return q


def _cmd_check_gains(args: argparse.Namespace) -> int:
    from usr_rs import scenarios
    from usr_rs.params import TableI
    from usr_rs.stability.conditions import check_gains

    p = _params(args.scenario, args.set)
    traj = None
    if args.result and args.simulate:
        raise ValueError("--result and --simulate are exclusive")
    if args.result:
        from usr_rs.results import Result

        traj = Result.load(args.result)
    elif args.simulate:
        over = {"duration": args.duration} if args.duration is not None else {}
        if isinstance(p, TableI):  # one case: the gain the conditions were checked with
            over["k_cases"] = (p.k,)
        traj = scenarios.run_scenario(args.scenario, params=p.replace(**over))
    rep = check_gains(p, vm=args.vm, trajectory=traj, case=args.case, tail=args.tail)
    if args.json:
        print(rep.to_json())
    else:
        print(rep.table())
    return 0


def _cmd_roa(args: argparse.Namespace) -> int:
    from usr_rs.stability import roa

    p = _params("paper-ideal", args.set)
    study = roa.sample(
        p,
        n=args.n,
        duration=args.duration,
        seed=args.seed,
        chunks=args.chunks,
        backend=args.backend,
        scheduler=args.scheduler,
        radius=args.radius,
        tail=args.tail if args.tail is not None else min(50.0, 0.5 * args.duration),
        joint=args.joint,
    )
    out = study.save(args.out)
    print(json.dumps({"out": str(out), **study.summary()}, indent=2))
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check-gains", help="check the paper's UPAS gain conditions (Sec. V, App. D)")
    p.add_argument(
        "--scenario",
        default="paper-ideal",
        help="a scenario with the paper's controller: paper-ideal, paper-hifi*, wake-station-keeping",
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter")
    p.add_argument("--vm", type=float, default=None, help="bound Vm on Vd [m/s] (default: see docs)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--result", metavar="DIR", help="evaluate the trajectory rows on a saved result")
    p.add_argument("--simulate", action="store_true", help="run the scenario and use its trajectory")
    p.add_argument("--duration", type=float, default=None, help="simulated time for --simulate [s]")
    p.add_argument("--case", type=int, default=None, help="case index of a multi-case result")
    p.add_argument("--tail", type=float, default=100.0, help="tail window for lim sup estimates [s]")
    p.set_defaults(func=_cmd_check_gains)

    p = sub.add_parser("roa", help="Monte-Carlo region of attraction of paper-ideal")
    p.add_argument("--n", type=int, default=200, help="number of initial states")
    p.add_argument("--duration", type=float, default=300.0, help="simulated time per state [s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--radius", type=float, default=0.5, help="ball radius for 'converged' [m]")
    p.add_argument("--tail", type=float, default=None, help="lim sup window [s] (default min(50, T/2))")
    p.add_argument("--joint", type=float, default=0.05, help="initial joint displacements ±joint [m]")
    p.add_argument("--chunks", type=int, default=None, help="batches run in parallel (default: CPUs)")
    p.add_argument("--backend", default="local", choices=("local", "dask", "serial"))
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_roa)
