"""The result contract shared by every scenario.

A run produces ``result.npz`` (named arrays; a leading case axis when a scenario has several cases),
``summary.json`` (scenario, full parameters, swept case values, metrics) and figures as PNG.
All files are written atomically (temporary file + ``os.replace``), so an interrupted run never
leaves a half-written file behind; a process killed mid-write (SIGKILL) can leave its hidden
temporary ``.NAME.XXXXXXXX.tmp``, which :func:`remove_stale_temporaries` deletes at the next start.

An output directory holds one run: :func:`prepare_out_dir` refuses a directory holding anything
else, and with ``overwrite=True`` clears a previous run's files (only those: :data:`RUN_OUTPUTS`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs import machine

#: Temporary files of :func:`atomic_write_bytes`: ``.<name>.<8 random characters of mkstemp>.tmp``.
_TEMP_RE = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")

#: Files whose presence makes a directory a usr_rs run directory.
RUN_MARKERS = ("params.json", "summary.json", "checkpoint.npz")

#: What a run writes into its directory (files and sub-directories); ``--overwrite`` deletes only these.
RUN_OUTPUTS = (
    "params.json",
    "summary.json",
    "result.npz",
    "checkpoint.npz",
    "animation.gif",
    "fields",
    "points",
    "frames",
    "runs",  # wake-station-keeping: the spin-up's result and each coupled run's checkpoints
)
_RUN_OUTPUT_SUFFIXES = (".png",)

#: The parameters a resumed run may change: a run continues with the parameters it started with.
RESUMABLE_CHANGES = ("duration",)


def changed_parameters(saved: dict[str, Any], requested: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """The resume rule: ``(name, saved value, requested value)`` of every parameter that differs
    between a stored run and the one resuming it, but :data:`RESUMABLE_CHANGES` (a name missing on
    one side counts as ``"<missing>"``). Empty: the run may resume."""
    out = []
    for k in sorted(set(saved) | set(requested)):
        a, b = saved.get(k, "<missing>"), requested.get(k, "<missing>")
        if k not in RESUMABLE_CHANGES and a != b:
            out.append((k, a, b))
    return out


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see either the old or the new file, never a mix.
    A failed write (full disk, file size limit, permissions) is an ``OSError`` naming ``path``."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as e:
        raise _naming(e, path) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise _naming(e, path) from None
        raise


def _naming(e: OSError, path: Path) -> OSError:
    """``e`` with ``path`` as its file name when it names none (or only the hidden temporary)."""
    if e.filename is not None and not is_stale_temporary(Path(str(e.filename)).name):
        return e
    return type(e)(e.errno, e.strerror or str(e), str(path))


def is_stale_temporary(name: str) -> bool:
    """Whether a file name is one of :func:`atomic_write_bytes`'s temporaries."""
    return bool(_TEMP_RE.match(name))


def remove_stale_temporaries(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporaries (``.NAME.XXXXXXXX.tmp``) that a killed writer left in ``out_dir`` and
    its sub-directories; returns the deleted paths. Call it when a run starts or resumes in
    ``out_dir`` (nothing else may be writing there then). A missing ``out_dir`` is fine."""
    out = Path(out_dir)
    removed: list[Path] = []
    if not out.is_dir():
        return removed
    for root, _dirs, files in os.walk(out):
        for f in files:
            if is_stale_temporary(f):
                p = Path(root) / f
                try:
                    p.unlink()
                except FileNotFoundError:
                    continue
                removed.append(p)
    return removed


def _is_run_output(p: Path) -> bool:
    return p.name in RUN_OUTPUTS or p.suffix in _RUN_OUTPUT_SUFFIXES or is_stale_temporary(p.name)


def prepare_out_dir(out_dir: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Make ``out_dir`` ready for a new run: created if missing, accepted if empty.

    A non-empty directory is refused (``FileExistsError``) unless ``overwrite`` is set and it is a
    usr_rs run directory (holds one of :data:`RUN_MARKERS`) holding nothing but run outputs
    (:data:`RUN_OUTPUTS`, ``*.png``, stale temporaries); then those are deleted. Anything else in it is
    never deleted: the error names the file.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    entries = sorted(out.iterdir())
    if not entries:
        return out
    markers = [m for m in RUN_MARKERS if (out / m).exists()]
    foreign = [p.name for p in entries if not _is_run_output(p)]
    if not markers:
        raise FileExistsError(
            f"--out {out} is not empty and is not a usr_rs run directory (found {entries[0].name}); "
            "choose a new or empty directory"
        )
    if not overwrite:
        resume = ", --resume to continue it" if "checkpoint.npz" in markers else ""
        raise FileExistsError(
            f"--out {out} already holds a run ({', '.join(markers)}); pass --overwrite to replace it"
            f"{resume}, or choose another directory"
        )
    if foreign:
        raise FileExistsError(
            f"--out {out} holds files that are not a usr_rs run's ({', '.join(foreign[:5])}"
            f"{', ...' if len(foreign) > 5 else ''}): not deleting them even with --overwrite; "
            "move them or choose another directory"
        )
    for p in entries:
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    return out


def atomic_savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed`` written atomically."""
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    atomic_write_bytes(Path(path), buf.getvalue())


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


@dataclass
class Result:
    """Outcome of a scenario run.

    Attributes:
        scenario: registered scenario name.
        params: full parameter dictionary (JSON-serialisable).
        arrays: named arrays; for multi-case scenarios the first axis is the case axis.
        metrics: scalar metrics; for multi-case scenarios ``metrics["cases"]`` is a list of dicts.
        cases: swept values, e.g. ``{"k": [0.025, 0.05, 0.1]}``.
        figures: matplotlib figures by file stem (saved as ``<stem>.png``).
        warnings: human-readable warnings raised during the run (saturation, singular points...).
    """

    scenario: str
    params: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    cases: dict[str, list[Any]] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]

    def summary(self) -> dict[str, Any]:
        """The content of ``summary.json``."""
        from usr_rs import __version__

        return _jsonable(
            {
                "scenario": self.scenario,
                "usr_rs_version": __version__,
                "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                "machine": machine.info(),
                "params": self.params,
                "cases": self.cases,
                "metrics": self.metrics,
                "warnings": self.warnings,
                "arrays": {k: list(np.shape(v)) for k, v in self.arrays.items()},
            }
        )

    def save(self, out_dir: str | os.PathLike[str], *, dpi: int = 130) -> Path:
        """Write ``result.npz``, ``summary.json`` and one PNG per figure into ``out_dir``."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        arrays = dict(self.arrays)
        for name, values in self.cases.items():
            arrays[f"case_{name}"] = np.asarray(values)
        atomic_savez(out / "result.npz", arrays)
        atomic_write_bytes(out / "summary.json", json.dumps(self.summary(), indent=2).encode("utf-8"))
        for stem, fig in self.figures.items():
            import io

            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
            atomic_write_bytes(out / f"{stem}.png", buf.getvalue())
        return out

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> Result:
        """Read back a saved result (arrays and summary; figures are not reloaded)."""
        import zipfile
        import zlib

        out = Path(out_dir)
        try:
            summary = json.loads((out / "summary.json").read_text())
            if not isinstance(summary, dict) or "scenario" not in summary or "params" not in summary:
                raise ValueError("no 'scenario' / 'params' entries")
        except (json.JSONDecodeError, UnicodeDecodeError, ValueError) as e:
            raise ValueError(f"{out / 'summary.json'} is not a usr_rs summary ({e})") from None
        try:
            with np.load(out / "result.npz") as z:
                arrays = {k: z[k] for k in z.files if not k.startswith("case_")}
        except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, KeyError) as e:
            raise ValueError(
                f"{out / 'result.npz'} is corrupt or truncated ({type(e).__name__}: {e})"
            ) from None
        return cls(
            scenario=summary["scenario"],
            params=summary["params"],
            arrays=arrays,
            metrics=summary.get("metrics", {}),
            cases=summary.get("cases", {}),
            warnings=summary.get("warnings", []),
        )
