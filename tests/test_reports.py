"""The generated results pages (benches/reports.py) against their JSON sources in docs/results/.

Each page on disk must be exactly what its sources give (a stored JSON changed without
regenerating the page fails here), every number printed in a table must equal its source's value
to the digits printed (read back from the page, not from the generator's formatting), and every
source must say which command, commit, date and machine produced it.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"^[+−-]?\d+(?:\.(\d+))?(?:e([+-]?\d+))?$")


def _reports():
    spec = importlib.util.spec_from_file_location("reports", ROOT / "benches" / "reports.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["reports"] = mod  # its dataclasses resolve their module through sys.modules
    spec.loader.exec_module(mod)
    return mod


reports = _reports()
TABLES = [(page, table) for page in reports.PAGES for table in page.tables]


def _page_tables(text: str) -> dict[str, list[list[str]]]:
    """The body rows of every table on a page, by the ``## title`` above it, split into cells."""
    out: dict[str, list[list[str]]] = {}
    title = None
    for line in text.splitlines():
        if line.startswith("## "):
            title = line[3:]
        elif line.startswith("| ") and title is not None:
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
            out.setdefault(title, []).append(cells)
    return {t: rows[1:] for t, rows in out.items()}  # drop the header row (the rule is not "| ")


def test_every_page_is_what_its_sources_give() -> None:
    assert reports.stale_pages() == [], "run: python benches/reports.py"


@pytest.mark.parametrize("page,table", TABLES, ids=[t.source for _, t in TABLES])
def test_every_number_in_a_table_equals_its_source(page, table) -> None:
    printed = _page_tables((ROOT / "docs" / page.path).read_text())[table.title]
    rows = table.row_dicts(table.load())
    assert len(printed) == len(rows), f"{table.source}: {len(printed)} rows on the page, {len(rows)} stored"
    checked = 0
    for cells, row in zip(printed, rows, strict=True):
        for cell, col in zip(cells, table.columns, strict=True):
            value = col.value(row)
            if isinstance(value, list):  # several numbers in one cell, "a / b / c"
                specs = col.spec(row)
                specs = specs if isinstance(specs, list) else [specs] * len(value)
                parts = cell.split(" / ")
                assert len(parts) == len(value), (table.source, col.header, cell)
                for part, v, spec in zip(parts, value, specs, strict=True):
                    checked += _check_number(_strip_literals(part, spec), v, f"{table.source}, {col.header}")
                continue
            if not isinstance(value, str) and value is not None:
                cell = _strip_literals(cell, col.spec(row))
            m = NUMBER.match(cell)
            if m is None or isinstance(value, str):
                assert cell == (value if value is not None else "–"), (table.source, col.header)
                continue
            checked += _check_number(cell, value, f"{table.source}, {col.header}")
    assert checked > 0, f"{table.source}: no number checked"


def _strip_literals(cell: str, spec: str) -> str:
    """The number of a printed cell without the text its format puts around it (``**{:.4f}**``,
    ``{:+.1f} %``, ``holds {:+.2f}``): that text must be on the page as the format gives it."""
    pre, _, rest = spec.partition("{")
    post = rest.partition("}")[2]
    assert cell.startswith(pre) and cell.endswith(post), (cell, spec)
    return cell[len(pre) : len(cell) - len(post)]


def _check_number(cell: str, value: float, where: str) -> int:
    m = NUMBER.match(cell)
    assert m is not None, f"{where}: {cell!r} is not a number"
    decimals = len(m[1] or "")
    exponent = int(m[2] or 0)
    tol = 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-9)
    got = float(cell.replace("−", "-"))
    assert abs(got - value) <= tol, f"{where}: page {cell}, source {value}"
    return 1


@pytest.mark.parametrize("name", sorted({t.source for _, t in TABLES}))
def test_every_source_names_its_command_commit_date_and_machine(name: str) -> None:
    doc = json.loads((ROOT / "docs" / "results" / f"{name}.json").read_text())
    for key in reports.PROVENANCE:
        assert isinstance(doc.get(key), str) and doc[key].strip(), f"{name}.json: {key} missing"
    assert re.match(r"^\d{4}-\d{2}-\d{2}", doc["date"]), doc["date"]
    assert doc["source"].startswith(("summary.json of ", "JSON output of ", "transcribed from")), doc[
        "source"
    ]
    commits = re.findall(r"\b[0-9a-f]{7,40}\b", doc["commit"] + " " + doc["source"])
    assert commits, f"{name}.json names no commit"
    if shutil.which("git") and (ROOT / ".git").exists():
        for c in commits:
            r = subprocess.run(
                ["git", "-C", str(ROOT), "cat-file", "-e", f"{c}^{{commit}}"],
                capture_output=True,
            )
            assert r.returncode == 0, f"{name}.json: commit {c} is not in the repository"


def test_every_stored_source_is_used_by_a_table() -> None:
    used = {t.source for _, t in TABLES}
    stored = {p.stem for p in (ROOT / "docs" / "results").glob("*.json")}
    assert stored == used, f"stored but unused: {stored - used}; used but missing: {used - stored}"


def test_a_changed_source_without_a_regenerated_page_is_caught(tmp_path: Path) -> None:
    src = tmp_path / "results"
    shutil.copytree(ROOT / "docs" / "results", src)
    doc = json.loads((src / "paper-hifi.json").read_text())
    row = next(r for r in doc["data"]["rows"] if r["quantity"] == "max |ey|")
    row["patch"] = 0.5
    (src / "paper-hifi.json").write_text(json.dumps(doc))
    assert reports.stale_pages(lambda name: reports.load_source(name, src)) == ["results.md"]


def test_readme_results_numbers_are_on_the_generated_pages() -> None:
    """The README's results summary quotes only numbers that a generated page prints."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Results", 1)[1].split("\n## ", 1)[0]
    pages = "\n".join((ROOT / "docs" / p.path).read_text() for p in reports.PAGES)
    on_pages = set(re.findall(r"[+−-]?\d+\.\d+", pages))
    table = [line for line in section.splitlines() if line.startswith("| ") and "](docs/" in line]
    assert table, "the README's results summary has no rows linking to a report"
    for line in table:
        for num in re.findall(r"[+−-]?\d+\.\d+", line.split("](docs/")[0]):
            assert num in on_pages, f"README number {num} is on no generated page: {line}"


def test_capture_stores_a_summary_with_its_provenance(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run's summary.json, captured, renders the same table as the stored source it came from."""
    stored = reports.load_source("paper-ideal")
    summary = tmp_path / "summary.json"
    summary.write_text(json.dumps(stored["data"]))
    monkeypatch.setattr(reports, "SOURCES", tmp_path / "results")
    (tmp_path / "results").mkdir()
    out = reports.capture("paper-ideal", [summary], stored["command"], commit=stored["commit"])
    doc = json.loads(out.read_text())
    assert doc["data"] == stored["data"] and doc["source"] == "summary.json of the run"
    assert doc["date"] == stored["data"]["created"] and "CPUs" in doc["machine"]
    table = next(t for _, t in TABLES if t.source == "paper-ideal")
    assert reports.render_table(table, doc) == reports.render_table(table, stored)
    two = reports.capture("study", [summary, summary], "cmd", commit="59d0412")
    assert len(json.loads(two.read_text())["data"]["runs"]) == 2
