"""``usr-rs tune`` (plugged into :mod:`usr_rs.cli`).

usr-rs tune --out DIR [--generations 20] [--popsize 10] [--seed 1] [--ensemble 64] [--vars k,K2,...]
            [--set k=v ...] [--margin 'Q(β)=1e-3' ...] [--weight-ey 10] [--duration 150] [--tail 50]
            [--dt 0.02] [--u-limit 100] [--ey-limit M] [--backend serial|local|dask] [--workers N]
            [--scheduler tcp://HOST:PORT] [--chunks 2] [--no-resume] [--report FILE]

Writes into DIR: ``tune.json`` (configuration), ``generations.jsonl`` (journal: resumed), ``front.json``
(the Pareto fronts and the base parameters' point) and ``front.png``; with ``--report`` the comparison
of :func:`usr_rs.tune.report.compare` (verified at TableI.dt) as JSON.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def _pairs(items: list[str], what: str) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for it in items:
        k, sep, v = it.partition("=")
        if not sep:
            raise ValueError(f"{what} must be LABEL=VALUE or LABEL=off, got {it!r}")
        if v.strip() == "off":
            out[k.strip()] = None
            continue
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ValueError(f"{what} {k.strip()} must be a number, got {v!r}") from None
    return out


def _cmd_tune(args: argparse.Namespace) -> int:
    from usr_rs.params import TableI
    from usr_rs.tune import constraints, optimise, pareto, report
    from usr_rs.tune.cost import CostSettings
    from usr_rs.tune.space import DesignSpace

    base = TableI().with_overrides(args.set)
    space = DesignSpace(base=base)
    if args.vars:
        space = space.restrict([v.strip() for v in args.vars.split(",") if v.strip()])
    cost = CostSettings(
        duration=args.duration,
        tail=args.tail,
        dt=args.dt,
        weight_ey=args.weight_ey,
        u_limit=args.u_limit,
        ey_limit=args.ey_limit,
        check_cases=args.check_cases,
    )
    search = optimise.SearchSettings(
        seed=args.seed,
        generations=args.generations,
        popsize=args.popsize,
        sigma0=args.sigma0,
        ensemble_size=args.ensemble,
        ensemble_seed=args.ensemble_seed,
        chunks=args.chunks,
    )
    margins = {**(constraints.TIGHT if args.tight else {}), **_pairs(args.margin, "--margin")}
    backend = "dask" if args.scheduler else (args.backend or "serial")
    res = optimise.tune(
        args.out,
        space=space,
        cost=cost,
        search=search,
        margins=margins,
        backend=backend,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=not args.no_resume,
    )
    out = Path(args.out)
    ens_ref = optimise.evaluate([base], *_ensemble(res), cost, res.config["margins"])[0]
    fr = pareto.fronts(res.records)
    front = {
        "reference": {"label": "base parameters (Table I unless --set)", **ens_ref},
        "fronts": {k: [report._point(r) for r in v] for k, v in fr.items()},
        "best": res.best,
    }
    (out / "front.json").write_text(
        json.dumps(optimise.finite_json(front), indent=2, ensure_ascii=False) + "\n"
    )
    pareto.plot_fronts(res.records, ens_ref, out / "front.png")
    best = res.best
    if best is None:
        print(f"no feasible design in {len(res.records)}; base: binding {ens_ref['binding']}")
    else:
        vals = ", ".join(f"{k} = {v:.4g}" for k, v in best["values"].items())
        print(
            f"best feasible: J = {best['cost']:.4g} W, P = {best['mean_power']:.4g} W, tail |ey| = "
            f"{best['tail_ey_mean']:.3g} m (base: P = {ens_ref['mean_power']:.4g} W, tail |ey| = "
            f"{ens_ref['tail_ey_mean']:.3g} m)\n  {vals}"
        )
    if args.report:
        rep = report.compare(
            res, base=base, verify_size=args.verify_size, backend=backend, workers=args.workers
        )
        Path(args.report).parent.mkdir(parents=True, exist_ok=True)
        Path(args.report).write_text(json.dumps(rep, indent=2, ensure_ascii=False) + "\n")
        print(rep["verdict"])
    return 0


def _ensemble(res):
    from usr_rs.params import TableI
    from usr_rs.tune.ensemble import EnsembleRanges, sample_ensemble

    cfg = res.config
    base = TableI.from_dict(cfg["base"])
    s = cfg["search"]
    return (
        sample_ensemble(
            s["ensemble_size"],
            seed=s["ensemble_seed"],
            ranges=EnsembleRanges.from_dict(cfg["ensemble"]),
            target=(base.xd, base.yd),
        ),
    )


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune", help="tune the ideal-case gains: min joint power + tail |ey| under the UPAS conditions"
    )
    p.add_argument(
        "--out", required=True, help="output directory (a search of the same configuration resumes)"
    )
    p.add_argument("--generations", type=int, default=20)
    p.add_argument("--popsize", type=int, default=10, help="designs per generation")
    p.add_argument("--seed", type=int, default=1, help="CMA-ES seed (>= 1)")
    p.add_argument("--sigma0", type=float, default=0.2, help="initial step in the unit box")
    p.add_argument("--ensemble", type=int, default=64, help="currents and starts in the ensemble")
    p.add_argument("--ensemble-seed", type=int, default=0)
    p.add_argument(
        "--vars", default=None, help="comma-separated design variables (default: all of usr_rs.tune.space)"
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="base TableI override")
    p.add_argument(
        "--tight", action="store_true", help="enforce Q(β) in place of its sufficient form (36a), (36b)"
    )
    p.add_argument(
        "--margin",
        action="append",
        default=[],
        metavar="LABEL=VALUE",
        help="required condition margin ('off': reported, not enforced)",
    )
    p.add_argument("--weight-ey", type=float, default=10.0, help="weight of the tail |ey| in J [W/m]")
    p.add_argument("--duration", type=float, default=150.0, help="simulated time per case [s]")
    p.add_argument("--tail", type=float, default=50.0, help="tail window [s]")
    p.add_argument("--dt", type=float, default=0.02, help="RK4 step of the search [s]")
    p.add_argument("--u-limit", type=float, default=100.0, help="largest joint force |u_i| [N]")
    p.add_argument("--ey-limit", type=float, default=None, help="bound on the worst case's tail |ey| [m]")
    p.add_argument(
        "--check-cases", type=int, default=8, help="cases whose condition rows the search checks (0: all)"
    )
    p.add_argument("--backend", choices=("serial", "local", "dask"), default=None, help="default: serial")
    p.add_argument("--workers", type=int, default=None, help="pool / LocalCluster size")
    p.add_argument("--scheduler", default=None, help="Dask scheduler tcp://HOST:PORT (implies dask)")
    p.add_argument("--chunks", type=int, default=2, help="tasks per generation")
    p.add_argument("--no-resume", action="store_true", help="start the journal anew")
    p.add_argument("--verify-size", type=int, default=64, help="held-out cases of the --report comparison")
    p.add_argument("--report", default=None, help="write the comparison with the base parameters (JSON)")
    p.set_defaults(func=_cmd_tune)
