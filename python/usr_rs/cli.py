"""The ``usr-rs`` command line.

    usr-rs list                                   # scenarios and what they do
    usr-rs params paper-ideal                     # parameters, defaults, units, ranges
    usr-rs run paper-ideal --out out/ [--set k=0.1 ...] [--duration 60] [--overwrite]
    usr-rs run paper-hifi --resume out/ [--duration 120]   # continue (or extend) a checkpointed run

Further subcommands (``check-gains``, ``sweep``, ``roa``, ...) are contributed by the modules in
``_PLUGINS``: each exposes ``add_subcommands(subparsers)``.

Exit status: 0 done; 1 the run stopped early (results saved, reason on stderr); 2 bad input, a
plan that cannot finish (decided before the run) or a file problem (one line ``usr-rs: error:
...``); 3 an internal error (a panic of the Rust core or an unexpected exception: one line, the
traceback with ``--debug``); 130 interrupted (a hi-fi run keeps a checkpoint to ``--resume``).

``--set`` assignments are checked as a whole before any parameter is built: each key once, no
empty element in a list (``k_cases=0.1,,0.2``), and a ``--set duration`` equal to ``--duration``
when both are given.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import sys
import time
import traceback
import typing
import zipfile
import zlib
from pathlib import Path
from typing import Any

from usr_rs.extras import MissingExtra

_PLUGINS = ("usr_rs.stability.cli", "usr_rs.sweep.cli", "usr_rs.tune.cli", "usr_rs.learn.cli")

#: Errors shown as one line with exit status 2: bad input, unreadable or corrupt files, paths.
USER_ERRORS: tuple[type[BaseException], ...] = (
    MissingExtra,
    ValueError,
    TypeError,
    OSError,
    zipfile.BadZipFile,
    zlib.error,
    EOFError,
)


def _cmd_list(args: argparse.Namespace) -> int:
    from usr_rs import scenarios

    for name in scenarios.available():
        try:
            sc = scenarios.get(name)
        except ValueError:  # listed, but its module does not register it (yet)
            continue
        print(f"{name:24s} {sc.description}")
    for alias, target in scenarios.ALIASES.items():
        if target in scenarios.available():
            print(f"{alias:24s} alias of {target}")
    return 0


def check_sets(params_cls: type, sets: list[str], duration: float | None = None) -> None:
    """Refuse what ``--set`` would otherwise guess (``ValueError`` naming the key): a key given twice
    (also under a former name), an empty element in a list value, a ``duration`` other than
    ``duration`` (the ``--duration`` option). Malformed assignments and bad values are left to
    the parameter class, which names them."""
    byname = {f.name: f for f in params_cls.flat_fields()}
    renamed = params_cls.renamed_fields()
    hints = params_cls.field_types()
    seen: dict[str, str] = {}
    for a in sets:
        if not isinstance(a, str) or "=" not in a:
            continue
        key, text = (x.strip() for x in a.split("=", 1))
        key = renamed.get(key, key)
        if key in seen:
            raise ValueError(
                f"--set {key} is given twice ({seen[key]!r} and {a!r}): give each parameter once"
            )
        seen[key] = a
        if key in byname and _is_tuple(hints.get(key)) and "," in text:
            items = text.strip().strip("()[]").split(",")
            empty = [i + 1 for i, x in enumerate(items) if not x.strip()]
            if empty:
                raise ValueError(
                    f"{key} must be a list of values separated by single commas, got {text!r} "
                    f"(element {empty[0]} of {len(items)} is empty)"
                )
    if duration is not None and "duration" in seen:
        text = seen["duration"].split("=", 1)[1].strip()
        try:
            same = float(text) == duration
        except ValueError:
            return  # not a number: the parameter class says so
        if not same:
            raise ValueError(
                f"duration is given twice with different values (--set {seen['duration'].strip()} and "
                f"--duration {duration:g}): give one"
            )


def _is_tuple(tp: Any) -> bool:
    if typing.get_origin(tp) is tuple or tp is tuple:
        return True
    return any(_is_tuple(a) for a in typing.get_args(tp)) if typing.get_origin(tp) is not None else False


def _params(sc, sets: list[str], overrides: dict[str, Any] | None = None):
    """The scenario's parameters with ``sets`` applied; an error that names none of the keys the
    user gave says which assignments it comes from (a cross-field check may name the other field)."""
    from usr_rs import scenarios

    given = {a.split("=", 1)[0].strip() for a in sets if isinstance(a, str) and "=" in a}
    # options such as --duration join the assignments, so that every check sees the final values
    every = [*sets, *(f"{k}={v!r}" for k, v in (overrides or {}).items() if k not in given)]
    try:
        return scenarios.make_params(sc.name, sets=every)
    except (ValueError, TypeError) as e:
        raise _naming_sets(e, sets, tuple(overrides or ())) from None


def _naming_sets(e: Exception, sets: list[str], options: tuple[str, ...] = ()) -> Exception:
    """``e``, or ``e`` with the ``--set`` assignments appended when it names none of their keys
    (nor one of the ``options`` given beside them, such as ``duration``)."""
    given = [a for a in sets if isinstance(a, str) and "=" in a]
    keys = [a.split("=", 1)[0].strip() for a in given] + list(options)
    if not given or any(k and k in str(e) for k in keys):
        return e
    kind = TypeError if isinstance(e, TypeError) else ValueError
    return kind(f"{e} (with --set {' --set '.join(a.strip() for a in given)})")


def _cmd_params(args: argparse.Namespace) -> int:
    from usr_rs import scenarios

    sc = scenarios.get(args.scenario)
    check_sets(sc.params_cls, args.set)
    p = _params(sc, args.set)
    if args.json:
        print(p.to_json())
        return 0
    for row in type(p).describe():
        val = getattr(p, row["name"])
        print(f"{row['name']:14s} = {val!s:>10s} {row['unit']:8s} {row['range']:32s} {row['doc']}")
    return 0


def resume_params(sc, out: Path, sets: list[str], duration: float | None):
    """The parameters to resume the run in ``out`` with: its ``params.json``, checked against the
    command line. A ``--set`` that changes a stored value is refused (naming the fields); a longer
    ``--duration`` extends the run; a shorter one is refused."""
    if not out.is_dir():
        raise ValueError(f"--resume {out}: no such directory")
    pj = out / "params.json"
    if not pj.is_file():
        raise ValueError(f"--resume {out}: no params.json (not a usr_rs run directory)")
    summary = out / "summary.json"
    if summary.is_file():
        try:
            stored_name = json.loads(summary.read_text()).get("scenario")
        except (json.JSONDecodeError, AttributeError):
            stored_name = None
        if stored_name not in (None, sc.name):
            raise ValueError(f"--resume {out}: the run there is scenario {stored_name!r}, not {sc.name!r}")
    from usr_rs.results import changed_parameters

    try:
        stored = sc.params_cls.from_json(pj.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"--resume {out}: params.json is not valid JSON ({e})") from None
    check_sets(sc.params_cls, list(sets), duration)
    try:
        requested = stored.with_overrides(list(sets)) if sets else stored
    except (ValueError, TypeError) as e:
        raise _naming_sets(e, list(sets)) from None
    new = requested.to_dict()
    differ = changed_parameters(stored.to_dict(), new)
    if differ:
        listing = "; ".join(f"{k}: {a!r} in params.json, {b!r} requested" for k, a, b in differ)
        raise ValueError(
            f"--resume {out}: --set changes parameters of the stored run ({listing}); "
            "a resumed run keeps its parameters: start a new run with --out instead"
        )
    want = duration if duration is not None else new["duration"]
    if want < stored.duration:
        raise ValueError(
            f"--resume {out}: duration {want:g} s is shorter than the stored run's {stored.duration:g} s; "
            "a resumed run can only be extended"
        )
    if not (out / "checkpoint.npz").is_file():
        raise ValueError(
            f"--resume {out}: no checkpoint.npz (the run stopped before its first checkpoint); "
            f"start it again with --out {out} --overwrite"
        )
    return stored.replace(duration=want) if want != stored.duration else stored


def run_status(res) -> str:
    """``"ok"`` or why the run stopped early: ``metrics["status"]`` and, for multi-case results,
    every case whose ``status`` is not ok (with its swept value and fail time)."""
    bad = []
    st = res.metrics.get("status", "ok")
    if st != "ok":
        bad.append(str(st))
    cases = res.metrics.get("cases")
    if isinstance(cases, list):
        keys = list(res.cases)
        for i, c in enumerate(cases):
            if not isinstance(c, dict) or c.get("status", "ok") == "ok":
                continue
            label = (
                ", ".join(f"{k} = {res.cases[k][i]:g}" for k in keys if i < len(res.cases[k])) or f"case {i}"
            )
            msg = f"{label}: {c['status']}"
            ft = c.get("fail_time")
            if isinstance(ft, (int, float)) and math.isfinite(ft):
                msg += f" at t = {ft:.3f} s"
            bad.append(msg)
    return "; ".join(bad) if bad else "ok"


def _cmd_run(args: argparse.Namespace) -> int:
    from usr_rs import scenarios
    from usr_rs.results import atomic_write_bytes, prepare_out_dir, remove_stale_temporaries

    sc = scenarios.get(args.scenario)
    kwargs: dict[str, Any] = {}
    resume = args.resume is not None
    if resume:
        if not sc.resumable:
            raise ValueError(
                f"scenario {args.scenario!r} does not support --resume (it keeps no checkpoint); "
                "run it again with --out"
            )
        if args.overwrite:
            raise ValueError("--overwrite is for --out; --resume continues the run in place")
        out = Path(args.resume)
        p = resume_params(sc, out, args.set, args.duration)
        kwargs["resume"] = True
    else:
        check_sets(sc.params_cls, args.set, args.duration)
        overrides = {"duration": args.duration} if args.duration is not None else {}
        p = _params(sc, args.set, overrides)
        out = Path(args.out)
        prepare_out_dir(out, overwrite=args.overwrite)
        remove_stale_temporaries(out)
        atomic_write_bytes(out / "params.json", p.to_json().encode("utf-8"))
    if sc.writes_out_dir:
        kwargs["out_dir"] = out
    t0 = time.perf_counter()
    try:
        res = sc.fn(p, progress=not args.no_progress, **kwargs)
    except KeyboardInterrupt as e:
        from usr_rs.hifi.interrupt import Interrupted

        if not isinstance(e, Interrupted):
            raise
        if resume:  # stopped at a period's end, after the checkpoint was accepted
            atomic_write_bytes(out / "params.json", p.to_json().encode("utf-8"))
        raise Interrupted(f"{e}; continue with: usr-rs run {sc.name} --resume {out}") from None
    if resume:  # only now: a resume the run refused (its checkpoint, its parameters) changes no file
        remove_stale_temporaries(out)
        atomic_write_bytes(out / "params.json", p.to_json().encode("utf-8"))
    res.metrics.setdefault("wall_time_s", time.perf_counter() - t0)
    res.save(out)
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(json.dumps({"out": str(out), "metrics": _short(res.metrics)}, indent=2))
    status = run_status(res)
    if status != "ok":
        print(f"usr-rs: run stopped early: {_one_line(status)} (results saved in {out})", file=sys.stderr)
        return 1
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
    ap.add_argument("--debug", action="store_true", help="print the traceback of an internal error")
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("list", help="list scenarios")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("params", help="show a scenario's parameters")
    p.add_argument("scenario")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--json", action="store_true", help="print as JSON")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    p.set_defaults(func=_cmd_params)

    p = sub.add_parser("run", help="run a scenario and write result.npz, summary.json, figures")
    p.add_argument("scenario")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", help="output directory (new or empty; see --overwrite)")
    g.add_argument("--resume", metavar="DIR", help="continue an interrupted run from its checkpoint")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the previous run in --out (its run files only)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter (repeatable; with --resume only values equal to the stored ones)",
    )
    p.add_argument(
        "--duration", type=float, default=None, help="simulated time [s] (with --resume: extend the run)"
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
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


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _error_text(e: BaseException) -> str:
    """One line for the user: OSErrors as 'reason: path', others as their message."""
    if isinstance(e, OSError) and e.strerror and e.filename is not None:
        what = f"{e.strerror}: {e.filename}"
        if e.filename2 is not None:
            what += f" -> {e.filename2}"
        return _one_line(what)
    text = _one_line(str(e))
    if isinstance(e, KeyError) or not text:
        return f"{type(e).__name__}: {text}" if text else type(e).__name__
    if isinstance(e, (zipfile.BadZipFile, zlib.error, EOFError)):
        return f"corrupt or truncated file ({type(e).__name__}: {text})"
    return text


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    debug = bool(getattr(args, "debug", False))
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # e.g. `usr-rs check-gains | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except USER_ERRORS as e:
        if debug:
            traceback.print_exc()
        print(f"usr-rs: error: {_error_text(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:
        print(f"usr-rs: {_one_line(str(e)) or 'interrupted'}", file=sys.stderr)
        return 130
    except SystemExit:
        raise
    except BaseException as e:
        # a Rust panic surfaces as pyo3_runtime.PanicException (a BaseException)
        if debug:
            traceback.print_exc()
        if type(e).__name__ == "PanicException":
            what = f"panic in the Rust core: {_one_line(str(e))}"
        else:
            what = f"{type(e).__name__}: {_one_line(str(e))}"
        more = "" if debug else "; rerun with --debug for the traceback"
        print(f"usr-rs: internal error ({what}){more}; please report it", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
