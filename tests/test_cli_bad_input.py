"""Property-based bad input through the command line: every scenario, every field, garbage values.

In-process (``usr_rs.cli.main``, fast, many cases) and through the installed console script (real
processes, fewer cases): a bad ``--set`` value, an unknown key or a malformed assignment is refused
before anything runs, with exit status 2 and exactly one stderr line that names the field — never a
traceback. The number of cases tried is printed at the end of the module.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import io
import math
import shutil
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from usr_rs import scenarios
from usr_rs.cli import main

COUNTS: collections.Counter[str] = collections.Counter()
NAMES = scenarios.available()
GARBAGE = st.sampled_from(["abc", "", "nan", "inf", "-inf", "1e999", "[1, 2]", "{}", "0x1g", "None?", "√2"])


def _fields(name: str) -> list[dataclasses.Field]:
    return list(scenarios.get(name).params_cls.flat_fields())


def _bad_value(f: dataclasses.Field, draw) -> str:
    """A text that is certainly invalid for field ``f``: garbage, or a number outside its range."""
    m = f.metadata
    out = []
    if m.get("gt") is not None:
        out.append(repr(m["gt"] - abs(m["gt"]) * 0.5 - 1.0))
    if m.get("ge") is not None:
        out.append(repr(m["ge"] - 1.0))
    if m.get("lt") is not None:
        out.append(repr(m["lt"] + abs(m["lt"]) + 1.0))
    if m.get("le") is not None:
        out.append(repr(m["le"] + abs(m["le"]) + 1.0))
    garbage = draw(GARBAGE)
    if f.default is None and garbage in ("None?",):
        garbage = "none-ish"
    return draw(st.sampled_from([*out, garbage])) if out else garbage


@st.composite
def bad_assignment(draw):
    name = draw(st.sampled_from(NAMES))
    fields = _fields(name)
    kind = draw(st.sampled_from(["value", "value", "value", "key", "malformed"]))
    if kind == "key":
        return name, f"no_such_{draw(st.integers(0, 99))}=1", "no_such_"
    if kind == "malformed":
        return name, draw(st.sampled_from(["k", "=1", "==", " "])), ""
    f = draw(st.sampled_from(fields))
    value = _bad_value(f, draw)
    if value.lower() in ("none", "null") and f.default is None:
        value = "abc"
    if f.type in (str, "str") and not f.metadata.get("choices"):
        value = "\x00"  # free strings: only control characters are certainly refused
    return name, f"{f.name}={value}", f.name


def _acceptable(value_text: str) -> bool:
    """Exclude the rare garbage that parses into a valid value for a field with no range."""
    try:
        return not math.isfinite(float(value_text))
    except ValueError:
        return True


@pytest.fixture(scope="module", autouse=True)
def _report_counts(request):
    yield
    capman = request.config.pluginmanager.getplugin("capturemanager")
    if capman is not None:
        with capman.global_and_fixture_disabled():
            print(f"\ntest_cli_bad_input: {sum(COUNTS.values())} CLI cases tried {dict(COUNTS)}")


def _check(rc: int, err: str, field: str, argv: list[str]) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (argv, rc, err)
    assert len(lines) == 1 and lines[0].startswith("usr-rs: error:"), (argv, err)
    assert "Traceback" not in err
    assert field in lines[0], (argv, err)


@settings(max_examples=300, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=bad_assignment(), sub=st.sampled_from(["run", "params"]))
def test_bad_set_in_process(case, sub, tmp_path_factory):
    name, assignment, field = case
    value = assignment.split("=", 1)[1] if "=" in assignment else ""
    if field and not field.startswith("no_such_"):
        f = {x.name: x for x in _fields(name)}[field]
        has_range = any(f.metadata.get(k) is not None for k in ("gt", "ge", "lt", "le", "choices"))
        if not has_range and f.type not in (bool, "bool") and not _acceptable(value):
            return  # e.g. "1e999" is inf (refused) but a range-free float may accept a finite text
    out = tmp_path_factory.mktemp("o")
    argv = [sub, name, "--set", assignment]
    if sub == "run":
        argv += ["--out", str(out / "x"), "--no-progress"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    COUNTS[f"in-process {sub}"] += 1
    _check(rc, err.getvalue(), field, argv)


@settings(max_examples=12, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=bad_assignment())
def test_bad_set_through_the_console_script(case, tmp_path_factory):
    name, assignment, field = case
    if field and not field.startswith("no_such_"):
        f = {x.name: x for x in _fields(name)}[field]
        has_range = any(f.metadata.get(k) is not None for k in ("gt", "ge", "lt", "le", "choices"))
        if not has_range and f.type not in (bool, "bool"):
            return
    exe = shutil.which("usr-rs")
    assert exe
    out = tmp_path_factory.mktemp("o")
    argv = [exe, "run", name, "--out", str(out / "x"), "--no-progress", "--set", assignment]
    r = subprocess.run(argv, cwd=out, capture_output=True, text=True, timeout=120)
    COUNTS["console script"] += 1
    _check(r.returncode, r.stderr, field, argv)
