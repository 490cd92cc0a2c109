"""The product's text speaks of the product: no development work periods or tracker numbers in the
README, ARCHITECTURE.md, docs, code comments, tests and benches (history is in CHANGELOG.md), and one
version everywhere it is stated.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ["README.md", "ARCHITECTURE.md", "docs", "python", "crates", "benches", "tests"]
# The words are split so that this file does not match its own pattern.
WORK_PERIOD = "sess" + "ion"
DEVELOPMENT = re.compile(WORK_PERIOD + r"|issue ?[0-9]+|issue-[0-9]+", re.IGNORECASE)
# Exact phrases in which a matched word means the product (e.g. a user's login), not its
# development. Each must occur somewhere, so an entry cannot outlive its text.
ALLOWED: tuple[str, ...] = ()


def _text_files():
    for entry in SCANNED:
        path = ROOT / entry
        for f in [path] if path.is_file() else sorted(path.rglob("*")):
            if not f.is_file() or "__pycache__" in f.parts:
                continue
            try:
                yield f, f.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue  # images, archives


def development_mentions(text: str, allowed: tuple[str, ...] = ALLOWED) -> list[str]:
    """The lines of ``text`` that mention the development process, allowed phrases removed."""
    hits = []
    for line in text.splitlines():
        stripped = line
        for phrase in allowed:
            stripped = stripped.replace(phrase, "")
        if DEVELOPMENT.search(stripped):
            hits.append(line.strip())
    return hits


def test_the_matcher_finds_development_words_and_spares_allowed_phrases() -> None:
    issue = "iss" + "ue"
    text = f"measured in {WORK_PERIOD} 12\nas {issue} 13 asks\nthe {issue}-11 targets\nan {issue} of the grid"
    expected = [f"measured in {WORK_PERIOD} 12", f"as {issue} 13 asks", f"the {issue}-11 targets"]
    assert development_mentions(text) == expected
    phrase = f"checkpointed {WORK_PERIOD}"
    assert development_mentions(f"resume the user's {phrase}", (phrase,)) == []


def test_no_product_text_mentions_the_development_process() -> None:
    found = []
    for f, text in _text_files():
        found += [f"{f.relative_to(ROOT)}: {line[:120]}" for line in development_mentions(text)]
    assert found == [], "history belongs in CHANGELOG.md:\n" + "\n".join(found)


@pytest.mark.parametrize("phrase", ALLOWED)
def test_every_allowed_phrase_is_in_use(phrase: str) -> None:
    assert any(phrase in text for _, text in _text_files()), f"{phrase!r} is allowed but used nowhere"


def test_one_version_in_the_workspace_the_changelog_and_the_package() -> None:
    cargo = (ROOT / "Cargo.toml").read_text()
    workspace = re.search(r'\[workspace\.package\][^\[]*?^version = "([^"]+)"', cargo, re.S | re.M)[1]
    latest = re.search(r"^## (\d+\.\d+\.\d+)", (ROOT / "CHANGELOG.md").read_text(), re.M)[1]
    assert latest == workspace
    core = pytest.importorskip("usr_rs._core")
    assert core.__version__ == workspace, "rebuild the extension (maturin develop)"
