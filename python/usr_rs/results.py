"""The result contract shared by every scenario.

A run produces ``result.npz`` (named arrays; a leading case axis when a scenario has several cases),
``summary.json`` (scenario, full parameters, swept case values, metrics) and figures as PNG.
All files are written atomically (temporary file + ``os.replace``), so an interrupted run never
leaves a half-written file behind.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs import machine


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see either the old or the new file, never a mix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
        out = Path(out_dir)
        summary = json.loads((out / "summary.json").read_text())
        with np.load(out / "result.npz") as z:
            arrays = {k: z[k] for k in z.files if not k.startswith("case_")}
        return cls(
            scenario=summary["scenario"],
            params=summary["params"],
            arrays=arrays,
            metrics=summary.get("metrics", {}),
            cases=summary.get("cases", {}),
            warnings=summary.get("warnings", []),
        )
