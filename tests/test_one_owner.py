"""Every fluid-numerics default and every solver range and cap has one owner, the Rust crates
(``vpm_core::params``, ``vpm_core::grid``, ``vpm_core::patch``, ``snake_mbs``): the bindings publish
them as ``_core.defaults()`` / ``_core.limits()`` and the Python layers read them. These tests fail
when a second copy appears: by introspection (every reader agrees with the owner) and by searching
the Python package and the bindings crate for restated numbers."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import usr_rs
from usr_rs import _core

ROOT = Path(__file__).resolve().parents[1]
PY = Path(usr_rs.__file__).parent
BINDINGS = ROOT / "crates" / "usr_py" / "src"

#: A numerics keyword given a literal number as its default or value in the source:
#: ``dt_max: float = 1e-3``, ``lcfl = 0.1`` (a scenario choosing another value passes a name).
_NUMERIC_DEFAULT = re.compile(
    r"\b(dt_max|lcfl|lambda_f|rho_f|threshold|taper_cells|eps_factor|surface_offset)\s*"
    r"(:\s*[A-Za-z_| \[\]]+)?=\s*(Real\()?([-+]?[0-9.][0-9.e+-]*)"
)
#: Literal copies of the defaults and limits that have no other meaning in this code.
_COPIES = {
    "ε/h default 2√2": re.compile(r"2\.828|2(\.0)?\s*\*\s*(math\.)?sqrt\(2|SQRT_2|2f64\.sqrt"),
    "grid cap 16384 per axis": re.compile(r"\b16384\b"),
    "grid cap 2^27 cells": re.compile(r"2\s*\*\*\s*27|1\s*<<\s*27"),
    "eps_factor range [0.5, 8]": re.compile(r"\[0\.5, 8\]"),
    "n_links cap 1000": re.compile(r"MAX_LINKS\s*=\s*1000"),
    "patch_ratio range [2, 16]": re.compile(r"\[2, 16\]|\b2…16\b|\ble=16\b"),
    "patch margin of 2 coarse cells": re.compile(r"\b2(\.0)?\s*[*/]\s*(domain\.h|flow\.d_over_h)"),
}


def _sources() -> list[Path]:
    files = [p for p in PY.rglob("*.py")] + [PY / "_core.pyi"] + sorted(BINDINGS.glob("*.rs"))
    return [p for p in files if p.is_file()]


def test_the_defaults_and_limits_are_published_by_the_extension():
    d, lim = _core.defaults(), _core.limits()
    assert set(d) == {"dt_max", "lcfl", "lambda_f", "rho_f", "threshold", "taper_cells", "eps_factor",
                      "surface_offset", "precision"}  # fmt: skip
    assert d["precision"] in lim["precision"]
    for name in ("lcfl", "threshold", "eps_factor", "surface_offset", "taper_cells"):
        lo, hi = lim[name]
        assert lo <= d[name] <= hi, name
    for name in ("nx", "ny", "patch_ratio", "n_links", "n_sub"):
        lo, hi = lim[name]
        assert isinstance(lo, int) and isinstance(hi, int) and 0 < lo < hi, name
    assert lim["grid_cells"] <= lim["nx"][1] * lim["ny"][1]


def test_the_readers_agree_with_the_owner():
    from usr_rs.fluid import solver_numerics
    from usr_rs.params import parts

    d, lim = _core.defaults(), _core.limits()
    assert solver_numerics(64, 64) == d
    assert parts.FluidNumerics().solver_numerics() == d
    assert (parts.MAX_LINKS, parts.MAX_CELLS_AXIS, parts.MAX_CELLS, parts.MAX_SUBSTEPS) == (
        lim["n_links"][1], lim["nx"][1], lim["grid_cells"], lim["n_sub"][1],
    )  # fmt: skip
    # the extension's own signatures are expressions of vpm_core's Params::DEFAULT ('...')
    for cls in (_core.FluidSolver, _core.PatchedSolver):
        text = cls.__text_signature__
        assert all(f"{k}=..." in text for k in d if k != "precision"), text


def test_the_limits_are_the_ones_the_solver_enforces():
    lim = _core.limits()
    lo, hi = lim["eps_factor"]
    for bad in (lo * 0.999, hi * 1.001):
        with pytest.raises(ValueError, match=rf"eps_factor.*\[{lo:g}, {hi:g}\]"):
            _core.FluidSolver(32, 32, 1.0, 1.0, 1e-3, eps_factor=bad)
    _core.FluidSolver(32, 32, 1.0, 1.0, 1e-3, eps_factor=hi)
    r_lo, r_hi = lim["patch_ratio"]
    for ratio in (r_lo - 1, r_hi + 1):
        with pytest.raises(ValueError, match=rf"ratio.*\[{r_lo}, {r_hi}\]"):
            _core.patch_body_inset(0.01, ratio, 0.01, 2.0)
    n_lo, n_hi = lim["nx"]
    with pytest.raises(ValueError, match=rf"\[{n_lo}, {n_hi}\]"):
        _core.FluidSolver(n_hi + 1, 32, 1.0, 1.0 / (n_hi + 1) * 32, 1e-3)


@pytest.mark.parametrize("what", sorted(_COPIES))
def test_no_second_copy_of_a_limit_in_python_or_the_bindings(what: str):
    pattern = _COPIES[what]
    hits = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in _sources()
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert not hits, f"{what} restated (read it from _core.defaults()/limits()):\n" + "\n".join(hits)


def _restates_default(line: str) -> bool:
    """A numerics keyword given the literal value of vpm_core's default: a copy. A scenario's own
    value (the hi-fi runs' water density 997 and particle threshold 1e-8) is a choice, not a copy."""
    defaults = _core.defaults()
    for m in _NUMERIC_DEFAULT.finditer(line):
        try:
            value = float(m.group(4))
        except ValueError:
            return True
        if value == defaults.get(m.group(1), value):
            return True
    return False


def test_no_numerics_default_restated_as_a_literal():
    hits = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in _sources()
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if _restates_default(line)
    ]
    assert not hits, "numerics default restated:\n" + "\n".join(hits)


def test_the_searches_find_a_copy():
    """The patterns above match the copies they are meant to catch."""
    assert _COPIES["ε/h default 2√2"].search("eps_factor: float = 2.0 * math.sqrt(2.0)")
    assert _COPIES["ε/h default 2√2"].search("eps_factor = 2.8284271247461903")
    assert _NUMERIC_DEFAULT.search("        dt_max: float = 1e-3,")
    assert _NUMERIC_DEFAULT.search("threshold = 1e-6, taper_cells = 8,")
    assert _NUMERIC_DEFAULT.search("dt_max = Real(0.001)")
    assert not _NUMERIC_DEFAULT.search('dt_max: float = DEFAULTS["dt_max"],')
