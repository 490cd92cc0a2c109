"""Docs as tests: every ``python`` and ``bash`` block of README.md and docs/**/*.md runs, in order, per page.

Blocks are found by Sybil's Markdown lexer; each page runs in a fresh temporary working directory
(so ``out/...`` paths land there), python blocks of a page share one namespace, bash blocks run
with ``bash -e -o pipefail`` using the installed ``usr-rs`` console script. Other fences (``text``,
output listings) are not code.

Reduced size is a per-block option written in the Markdown source just above the fence, visible
to anyone editing the page (README.md, "Docs are tests")::

    <!-- doctest: --duration 300 => --duration 3 ; n=200 => n=8 -->

runs the next block with those textual substitutions (each replaces the first occurrence of OLD,
which must be in the block, so an
option cannot silently go stale), and::

    <!-- doctest: skip REASON -->

does not run it; REASON says where the block is exercised instead (e.g. ``.ci/run`` runs the
README's install command in a fresh venv). ``pytest -q tests/test_docs.py -rA`` lists them. A block
that needs an optional extra names its modules first::

    <!-- doctest: requires stable_baselines3 torch ; timesteps=3_000_000 => timesteps=512 -->

and is skipped, with the modules named, where they are not installed.
"""

from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
from pathlib import Path

import pytest

sybil = pytest.importorskip("sybil")
from sybil import Sybil  # noqa: E402
from sybil.parsers.markdown import CodeBlockParser  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]  # guides, reports, API pages
_DIRECTIVE = re.compile(r"<!--\s*doctest:(?P<body>.*?)-->$", re.S)
BASH_TIMEOUT_S = 900


def block_option(example) -> tuple[str | None, list[tuple[str, str]]]:
    """``(skip_reason, substitutions)`` from a ``<!-- doctest: ... -->`` comment just above the fence."""
    before = example.document.text[: example.start].rstrip()
    m = _DIRECTIVE.match(before, before.rfind("<!--"))  # only the comment right above the fence
    if m is None:
        return None, []
    body = " ".join(m["body"].split())
    if body.startswith("skip"):
        return body[4:].strip() or "no reason given", []
    parts = body.split(" ; ")
    if parts[0].startswith("requires "):
        absent = [m for m in parts.pop(0).split()[1:] if importlib.util.find_spec(m) is None]
        if absent:
            return f"needs {', '.join(absent)} (an optional extra, not installed)", []
    subs = []
    for part in parts:
        old, sep, new = part.partition(" => ")
        if not sep:
            raise ValueError(f"{example.path}:{example.line}: doctest option {part!r} is not 'OLD => NEW'")
        subs.append((old.strip(), new.strip()))
    return None, subs


def reduced_source(example) -> str:
    _, subs = block_option(example)
    src = str(example.parsed)
    for old, new in subs:
        if old not in src:
            raise AssertionError(f"{example.path}:{example.line}: doctest option {old!r} not in the block")
        src = src.replace(old, new, 1)
    return src


def run_python(example) -> None:
    src = reduced_source(example)
    code = compile("\n" * (example.line) + src, example.path, "exec")
    exec(code, example.namespace)


def run_bash(example) -> str | None:
    src = reduced_source(example)
    r = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", src],
        cwd=example.namespace["__cwd__"],
        capture_output=True,
        text=True,
        timeout=BASH_TIMEOUT_S,
    )
    if r.returncode != 0:
        return (
            f"bash block at {example.path}:{example.line} exited {r.returncode}\n--- script\n{src}"
            f"\n--- stdout (tail)\n{r.stdout[-2000:]}\n--- stderr (tail)\n{r.stderr[-4000:]}"
        )
    return None


SYBIL = Sybil(parsers=[CodeBlockParser("python", run_python), CodeBlockParser("bash", run_bash)])


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_page_examples(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert shutil.which("usr-rs"), "the usr-rs console script is not installed (pip install .)"
    monkeypatch.chdir(tmp_path)
    # commands written relative to the repository root (python benches/...) resolve from the page's dir
    (tmp_path / "benches").symlink_to(ROOT / "benches")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # the python blocks' own imports resolve to the installed package, never the source tree
    monkeypatch.setattr("sys.path", [p for p in __import__("sys").path if Path(p or ".").resolve() != ROOT])
    doc = SYBIL.parse(page)
    doc.namespace.update(__name__="__main__", __cwd__=str(tmp_path))
    ran, skipped = 0, []
    for example in doc:
        reason, _ = block_option(example)
        if reason is not None:
            skipped.append(f"line {example.line}: {reason}")
            continue
        failure = example.evaluate()
        if failure:
            pytest.fail(failure, pytrace=False)
        ran += 1
    print(f"{page.name}: {ran} blocks run, {len(skipped)} skipped {skipped}")
    if ran == 0 and not skipped:
        pytest.skip("no code blocks")
