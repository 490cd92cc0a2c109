"""The documentation site's API reference covers the public package: every module of the table of
contents in ``usr_rs/__init__.py`` and every name of ``usr_rs.__all__`` has a ``:::`` directive in
``docs/api/``, every API page is in the site's navigation, and so is every guide of ``docs/``.
(The build itself, ``mkdocs build --strict``, runs in ``.ci/run``.)
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"


def _init() -> ast.Module:
    return ast.parse((ROOT / "python" / "usr_rs" / "__init__.py").read_text())


def _directives() -> set[str]:
    return {m for f in API.glob("*.md") for m in re.findall(r"^::: (\S+)", f.read_text(), re.M)}


def test_every_module_of_the_table_of_contents_has_an_api_page() -> None:
    toc = set(re.findall(r":mod:`(usr_rs\.\w+)`", ast.get_docstring(_init()) or ""))
    assert len(toc) > 10, toc
    missing = toc - _directives()
    assert not missing, f"no ::: directive in docs/api/ for {sorted(missing)}"


def test_every_name_of_all_is_rendered_on_the_usr_rs_page() -> None:
    tree = _init()
    exported = next(
        ast.literal_eval(node.value)
        for node in tree.body
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets)
    )
    page = (API / "usr_rs.md").read_text()
    members = set(re.findall(r'"(\w+)"', page.split("members:", 1)[1]))
    assert set(exported) - {"__version__"} <= members, (exported, members)


def test_every_page_of_docs_is_in_the_site_navigation() -> None:
    nav = (ROOT / "mkdocs.yml").read_text().split("\nnav:", 1)[1]
    listed = set(re.findall(r":\s*(\S+\.md)\s*$", nav, re.M))
    pages = {str(p.relative_to(ROOT / "docs")) for p in (ROOT / "docs").glob("*.md")}
    pages |= {f"api/{p.name}" for p in API.glob("*.md")}
    assert pages <= listed, f"not in mkdocs.yml's nav: {sorted(pages - listed)}"
