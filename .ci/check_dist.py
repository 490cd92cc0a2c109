"""Inspect the built wheel and sdist: tags, size, and that each holds what it must and nothing else.

    python .ci/check_dist.py DIST_DIR

The wheel: one ``cp310-abi3-manylinux_*`` file holding the package, the extension, its stub and
``py.typed``; no tests, benches, Rust sources or build artefacts. The sdist: everything a source
build needs (workspace manifests, lock file, crate sources, the Python package) and no build output.
Exits 1 naming what is wrong.
"""

from __future__ import annotations

import re
import sys
import tarfile
import zipfile
from pathlib import Path


def check_wheel(path: Path) -> list[str]:
    errors = []
    if not re.search(r"-cp310-abi3-manylinux_\d+_\d+_x86_64(\.manylinux\w+)?\.whl$", path.name):
        errors.append(f"wheel name {path.name} lacks the cp310-abi3-manylinux tags")
    names = zipfile.ZipFile(path).namelist()
    for must in ("usr_rs/__init__.py", "usr_rs/__main__.py", "usr_rs/_core.pyi", "usr_rs/py.typed"):
        if must not in names:
            errors.append(f"wheel lacks {must}")
    if not any(re.fullmatch(r"usr_rs/_core\.abi3\.so", n) for n in names):
        errors.append("wheel lacks the abi3 extension usr_rs/_core.abi3.so")
    bad = [
        n for n in names if re.match(r"(tests|benches|crates|target|docs)/", n) or n.endswith((".rs", ".pyc"))
    ]
    errors += [f"wheel holds {n}" for n in bad]
    return errors


def check_sdist(path: Path) -> list[str]:
    errors = []
    with tarfile.open(path) as tf:
        names = [n.split("/", 1)[1] for n in tf.getnames() if "/" in n]
    for must in (
        "pyproject.toml",
        "Cargo.toml",
        "Cargo.lock",
        "README.md",
        "crates/usr_py/Cargo.toml",
        "crates/usr_py/src/lib.rs",
        "crates/vpm_core/src/lib.rs",
        "crates/snake_mbs/src/lib.rs",
        "crates/fsi/src/lib.rs",
        "python/usr_rs/__init__.py",
    ):
        if must not in names:
            errors.append(f"sdist lacks {must}")
    bad = [n for n in names if n.startswith("target/") or n.endswith((".so", ".pyc", ".whl"))]
    errors += [f"sdist holds {n}" for n in bad]
    return errors


def main(dist: str) -> int:
    d = Path(dist)
    wheels, sdists = sorted(d.glob("*.whl")), sorted(d.glob("*.tar.gz"))
    errors = []
    if len(wheels) != 1 or len(sdists) != 1:
        errors.append(f"expected one wheel and one sdist in {d}, found {[p.name for p in d.iterdir()]}")
    for w in wheels:
        print(f"wheel {w.name}: {w.stat().st_size / 1e6:.2f} MB")
        errors += check_wheel(w)
    for s in sdists:
        print(f"sdist {s.name}: {s.stat().st_size / 1e6:.2f} MB")
        errors += check_sdist(s)
    for e in errors:
        print(f"check_dist: {e}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
