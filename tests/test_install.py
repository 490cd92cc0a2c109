"""The installed package as a user meets it: version metadata, ``python -m usr_rs``, the console script.

With ``USR_RS_EXPECT_INSTALLED=1`` (set by ``.ci/run`` for the wheel smoke test) the package must
also be imported from the installed wheel, not from the source tree.
"""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import usr_rs

ROOT = Path(__file__).resolve().parents[1]


def test_version_matches_package_metadata() -> None:
    assert usr_rs.__version__ == importlib.metadata.version("usr_rs")


def test_python_m_usr_rs_behaves_like_the_console_script(tmp_path: Path) -> None:
    exe = shutil.which("usr-rs")
    assert exe, "usr-rs console script not on PATH"
    for args, rc in ((["--version"], 0), (["list"], 0), (["params", "nope"], 2)):
        a = subprocess.run([exe, *args], cwd=tmp_path, capture_output=True, text=True)
        b = subprocess.run(
            [sys.executable, "-m", "usr_rs", *args], cwd=tmp_path, capture_output=True, text=True
        )
        assert (a.returncode, a.stdout, a.stderr) == (b.returncode, b.stdout, b.stderr)
        assert a.returncode == rc, a.stderr


@pytest.mark.skipif(os.environ.get("USR_RS_EXPECT_INSTALLED") != "1", reason="set by .ci/run's wheel stage")
def test_imported_from_the_installed_wheel_when_asked() -> None:
    where = Path(usr_rs.__file__).resolve()
    assert ROOT not in where.parents, f"usr_rs imported from the source tree: {where}"
    assert "site-packages" in where.parts
