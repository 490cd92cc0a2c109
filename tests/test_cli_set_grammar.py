"""The ``--set`` grammar as a whole, property-based: every scenario, lists of assignments mixing valid
ones (a field's default written out) with garbage (an empty list element, a key given twice, an
unknown key, a malformed assignment, a value no parser of the field accepts). The command
``usr-rs params NAME --set ... --json`` accepts a list exactly when it holds no garbage, then with
the values given; it refuses every other list with exit 2 and one line naming the key, never a
traceback. The number of cases by kind is printed at the end of the module.

Also the exit codes of the command line: 3 and one line for an unexpected exception (the traceback
only with ``--debug``), and a write failure that names the file.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import io
import json
import subprocess
import sys
import typing

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from usr_rs import scenarios
from usr_rs.cli import main

COUNTS: collections.Counter[str] = collections.Counter()
NAMES = scenarios.available()


def _fields(name: str) -> list[tuple[dataclasses.Field, typing.Any]]:
    cls = scenarios.get(name).params_cls
    hints = cls.field_types()
    return [(f, hints[f.name]) for f in cls.flat_fields()]


def _default(f: dataclasses.Field) -> typing.Any:
    return f.default if f.default is not dataclasses.MISSING else f.default_factory()


def _text(v: typing.Any) -> str:
    """A value as ``--set`` takes it."""
    if v is None:
        return "none"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, tuple):
        return ",".join(_text(x) for x in v)
    return repr(v) if isinstance(v, float) else str(v)


def _kinds(tp: typing.Any) -> set[type]:
    args = typing.get_args(tp)
    if typing.get_origin(tp) is tuple:
        return {tuple}
    return {a for a in args if a is not type(None)} if args else {tp}


def _parses(text: str, f: dataclasses.Field, tp: typing.Any) -> bool:
    """Whether some parser of the field could take ``text`` (then it is not certain garbage)."""
    kinds = _kinds(tp)
    low = text.strip().lower()
    if low in ("none", "null") and type(None) in typing.get_args(tp):
        return True
    if bool in kinds and low in ("1", "0", "true", "false", "yes", "no", "on", "off"):
        return True
    if str in kinds:
        return not f.metadata.get("choices") or text.strip() in f.metadata["choices"]
    try:
        float(text)
        return True
    except ValueError:
        return False


#: The scenarios with a list parameter (``k_cases``, ``u_reds``).
WITH_LISTS = [n for n in NAMES if any(tuple in _kinds(tp) for _, tp in _fields(n))]
WORDS = st.text(
    alphabet=st.sampled_from("abcxyz_-+.,;:=()[]{}' \"\\/√∞é0123456789eE"), min_size=1, max_size=10
)


@st.composite
def assignment_lists(draw):
    """(scenario, assignments, the key a refusal must name or '' for any, whether garbage is in it)."""
    kind = draw(st.sampled_from(["none", "empty-element", "twice", "unknown", "malformed", "value"]))
    name = draw(st.sampled_from(WITH_LISTS if kind == "empty-element" else NAMES))
    fields = _fields(name)
    n_valid = draw(st.integers(0, 3))
    chosen = draw(st.lists(st.sampled_from(fields), min_size=n_valid, max_size=n_valid,
                           unique_by=lambda x: x[0].name))  # fmt: skip
    sets = [f"{f.name}={_text(_default(f))}" for f, _ in chosen]
    key = ""
    if kind == "empty-element":
        f, _ = draw(st.sampled_from([(f, tp) for f, tp in fields if tuple in _kinds(tp)]))
        items = [_text(x) for x in _default(f)]
        items.insert(draw(st.integers(0, len(items))), draw(st.sampled_from(["", " "])))
        sets.append(f"{f.name}={','.join(items)}")
        key = f.name
    elif kind == "twice":
        f, _ = draw(st.sampled_from(fields))
        value = _text(_default(f))
        sets += [f"{f.name}={value}", f"{f.name}={draw(st.sampled_from([value, 'abc']))}"]
        key = f.name
    elif kind == "unknown":
        key = f"no_such_{draw(st.integers(0, 999))}"
        sets.append(f"{key}={draw(WORDS)}")
    elif kind == "malformed":
        sets.append(draw(st.sampled_from(["k", "", " ", "nx"])))
    elif kind == "value":
        f, tp = draw(st.sampled_from(fields))
        text = draw(WORDS)
        if _parses(text, f, tp) or tuple in _kinds(tp):  # lists: garbage in one element
            text = "abc" if tuple not in _kinds(tp) else "1,abc"
        sets.append(f"{f.name}={text}")
        key = f.name
    order = draw(st.permutations(range(len(sets))))
    return name, [sets[i] for i in order], key, kind


def _counts_line() -> str:
    return f"test_cli_set_grammar: {sum(COUNTS.values())} --set lists tried {dict(sorted(COUNTS.items()))}"


@pytest.fixture(scope="module", autouse=True)
def _print_counts(request):
    """The case counts on the terminal when the module is done (with the output capture off)."""
    capture = request.config.pluginmanager.getplugin("capturemanager")

    def report() -> None:
        with capture.global_and_fixture_disabled() if capture else contextlib.nullcontext():
            print("\n" + _counts_line())

    request.addfinalizer(report)


def _main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


@settings(max_examples=400, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=assignment_lists())
def test_set_lists_are_accepted_exactly_without_garbage(case):
    name, sets, key, kind = case
    argv = ["params", name, "--json"] + [x for s in sets for x in ("--set", s)]
    rc, out, err = _main(argv)
    COUNTS[kind] += 1
    assert "Traceback" not in err, (argv, err)
    if kind == "none":
        assert rc == 0, (argv, err)
        got = json.loads(out)
        for s in sets:
            k, text = s.split("=", 1)
            f = {f.name: f for f, _ in _fields(name)}[k]
            want = _default(f)
            assert got[k] == (list(want) if isinstance(want, tuple) else want), (argv, k)
        return
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, ("accepted garbage", argv, out)
    assert len(lines) == 1 and lines[0].startswith("usr-rs: error:"), (argv, err)
    assert key in lines[0], (argv, err)


def test_the_refusals_name_what_the_user_gave(tmp_path):
    cases = [
        (["params", "paper-ideal", "--set", "k_cases=0.1,,0.2"], "k_cases must be a list"),
        (["params", "paper-ideal", "--set", "m=1", "--set", "m=2"], "--set m is given twice"),
        (
            ["run", "paper-hifi", "--set", "duration=5", "--duration", "2", "--out", str(tmp_path / "a")],
            "--set duration=5 and --duration 2",
        ),  # fmt: skip
        (["params", "paper-hifi", "--set", "patch_x1=-1"], "patch_x1=-1"),
        (["params", "paper-hifi", "--set", "K_theta=3", "--set", "K1=4"], "K1 is given twice"),
    ]
    for argv, words in cases:
        rc, _, err = _main(argv)
        assert rc == 2 and words in err and len(err.strip().splitlines()) == 1, (argv, err)
    assert not (tmp_path / "a").exists()
    rc, out, err = _main(["params", "paper-hifi", "--json", "--set", "duration=2"])
    assert rc == 0 and json.loads(out)["duration"] == 2.0, err


def test_an_unexpected_exception_is_one_line_with_status_3_and_a_traceback_under_debug(monkeypatch):
    import usr_rs.cli as cli

    def broken(args):
        raise RuntimeError("an invariant the code relies on\ndoes not hold")

    monkeypatch.setattr(cli, "_cmd_list", broken)
    rc, _, err = _main(["list"])
    assert rc == 3 and len(err.strip().splitlines()) == 1, err
    assert err.startswith("usr-rs: internal error (RuntimeError: an invariant") and "--debug" in err
    rc, _, err = _main(["--debug", "list"])
    assert rc == 3 and "Traceback (most recent call last)" in err and "in broken" in err


WRITE = """
import resource, signal, sys
from pathlib import Path
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
from usr_rs.cli import _error_text
from usr_rs.results import atomic_write_bytes
try:
    atomic_write_bytes(Path(sys.argv[1]), b"x" * 100_000)
except OSError as e:
    print(_error_text(e))
"""


def test_a_write_failure_names_the_file(tmp_path):
    target = tmp_path / "result.npz"
    r = subprocess.run([sys.executable, "-c", WRITE, str(target)], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == f"File too large: {target}", r.stdout + r.stderr
    assert not target.exists() and not list(tmp_path.iterdir())  # no half file, no temporary
