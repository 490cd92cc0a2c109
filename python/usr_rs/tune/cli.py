"""``usr-rs tune`` (plugged into :mod:`usr_rs.cli`).

usr-rs tune --out DIR [--tight] [--vars k,K2,...] [--set k=v ...] [--margin 'Q(β)=1e-3' ...]
            [--backend serial|local|dask] [--workers N] [--scheduler tcp://HOST:PORT] [--no-resume]
            [--report FILE [--verify-size 64]] [--<setting> V ...]
usr-rs tune-hifi REPORT [--scenario paper-hifi] [--set k=v ...] [--margin '(115)=0.5' ...] [--sets | --json]

Every field of :class:`~usr_rs.tune.cost.CostSettings` and :class:`~usr_rs.tune.optimise.SearchSettings`
is an option ``--field-name`` (``--ensemble`` for ``ensemble_size``), parsed and range-checked by its
class; ``usr-rs tune --help`` lists them with units and defaults.

Writes into DIR: ``tune.json`` (configuration), ``generations.jsonl`` (journal: resumed), ``front.json``
(the Pareto fronts and the base parameters' point) and ``front.png``; with ``--report`` the comparison
of :func:`usr_rs.tune.report.compare` (verified at TableI.dt) as JSON.

``usr-rs tune-hifi`` carries the chosen design of such a report onto the App. D controller of a
coupled scenario (:func:`usr_rs.tune.hifi.map_gains`) and prints the gains, the App. D rows of the
scenario's gains and of the mapped ones, and the ``--set`` arguments for ``usr-rs run`` (``--sets``:
only those, for a shell substitution).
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
    cost = CostSettings().with_overrides(_given(args, CostSettings))
    search = optimise.SearchSettings().with_overrides(_given(args, optimise.SearchSettings))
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


def _cmd_tune_hifi(args: argparse.Namespace) -> int:
    from usr_rs.stability.cli import _params
    from usr_rs.tune import hifi

    try:
        rep = json.loads(Path(args.report).read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"report {args.report} is not JSON ({e})") from None
    ideal_ref = hifi.tuning_base(rep)
    ref = _params(args.scenario, args.set)
    margins = {k: v for k, v in _pairs(args.margin, "--margin").items() if v is not None}
    gains = hifi.map_gains(hifi.tuned_values(rep), ideal_ref=ideal_ref, hifi_ref=ref, margins=margins)
    sets = " ".join(f"--set {k}={v!r}" for k, v in gains.items())
    if args.sets:
        print(sets)
        return 0
    rows = {
        "reference": hifi.hifi_conditions(ref, margins)["margins"],
        "tuned": hifi.hifi_conditions(ref.replace(**gains), margins)["margins"],
    }
    if args.json:
        out = {"gains": gains, "reference": {k: getattr(ref, k) for k in gains}, "conditions": rows}
        print(json.dumps(out, indent=2, ensure_ascii=False))
        return 0
    print(f"{'gain':<10} {args.scenario:>12} {'tuned':>12}   App. D row   margin: reference / tuned")
    labels = list(rows["reference"])
    for i in range(max(len(gains), len(labels))):
        g = list(gains)[i] if i < len(gains) else None
        left = f"{g:<10} {getattr(ref, g):>12.5g} {gains[g]:>12.5g}" if g else " " * 36
        lab = labels[i] if i < len(labels) else None
        right = f"{lab:<12} {_m(rows['reference'][lab])} / {_m(rows['tuned'][lab])}" if lab else ""
        print(f"{left}   {right}")
    print(sets)
    return 0


def _m(v: float | None) -> str:
    return "n/a" if v is None else f"{v:+.4g}"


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


#: Option names that differ from the settings' field names.
_FLAGS = {"ensemble_size": "ensemble"}


def _settings_classes():
    from usr_rs.tune.cost import CostSettings
    from usr_rs.tune.optimise import SearchSettings

    return (CostSettings, SearchSettings)


def _flag(name: str) -> str:
    return _FLAGS.get(name, name).replace("_", "-")


def _given(args: argparse.Namespace, cls) -> list[str]:
    """``key=value`` strings of the settings options given on the command line (parsed and checked
    by the settings class itself, so each default and range is written once)."""
    return [
        f"{row['name']}={v}" for row in cls.describe() if (v := getattr(args, "s_" + row["name"])) is not None
    ]


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "tune", help="tune the ideal-case gains: min joint power + tail |ey| under the UPAS conditions"
    )
    p.add_argument(
        "--out", required=True, help="output directory (a search of the same configuration resumes)"
    )
    for cls in _settings_classes():
        for row in cls.describe():
            unit = f" [{row['unit']}]" if row["unit"] else ""
            p.add_argument(
                f"--{_flag(row['name'])}",
                dest="s_" + row["name"],
                default=None,
                metavar="V",
                help=f"{row['doc']}{unit} (default {row['default']})",
            )
    p.add_argument(
        "--vars", default=None, help="comma-separated design variables (default: all of usr_rs.tune.space)"
    )
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="base TableI override")
    p.add_argument(
        "--tight", action="store_true", help="enforce Q(β) in place of its sufficient form (36a), (36b)"
    )
    p.add_argument(
        "--margin", action="append", default=[], metavar="ROW=V", help="row margin (V=off: not enforced)"
    )
    p.add_argument("--backend", choices=("serial", "local", "dask"), default=None, help="default: serial")
    p.add_argument("--workers", type=int, default=None, help="pool / LocalCluster size")
    p.add_argument("--scheduler", default=None, help="Dask scheduler tcp://HOST:PORT (implies dask)")
    p.add_argument("--no-resume", action="store_true", help="start the journal anew")
    p.add_argument("--verify-size", type=int, default=64, help="held-out cases of the --report comparison")
    p.add_argument("--report", default=None, help="write the comparison with the base parameters (JSON)")
    p.set_defaults(func=_cmd_tune)
    h = sub.add_parser(
        "tune-hifi", help="carry a tuned ideal design onto the App. D controller of a coupled scenario"
    )
    h.add_argument("report", help="a usr-rs tune --report JSON (its chosen design)")
    h.add_argument("--scenario", default="paper-hifi", help="coupled scenario whose gains are mapped")
    h.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter")
    h.add_argument(
        "--margin", action="append", default=[], metavar="ROW=V", help="App. D row margin, e.g. '(115)=0.5'"
    )
    out = h.add_mutually_exclusive_group()
    out.add_argument("--sets", action="store_true", help="print only the --set arguments for usr-rs run")
    out.add_argument("--json", action="store_true", help="print gains and App. D rows as JSON")
    h.set_defaults(func=_cmd_tune_hifi)
