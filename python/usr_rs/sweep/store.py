"""The sweep's results table on disk, resumable without recomputing finished points.

    out_dir/sweep.json     manifest: scenario, grid, base parameters, metrics settings (atomic write)
    out_dir/points.jsonl   journal: one JSON line per finished point, appended + fsync'ed
    out_dir/sweep.csv      the table (grid columns, metrics, status), rewritten atomically

A crash can at worst leave a partial last journal line, which is ignored (and the point recomputed).
A point given up because its worker process kept dying (reason starting with :data:`WORKER_DIED`) is
journaled as failed but computed again when the sweep is resumed.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from usr_rs.results import atomic_write_bytes, remove_stale_temporaries

#: Start of the ``reason`` of a point whose worker process died on every attempt.
WORKER_DIED = "the worker process died"


def point_id(point: dict[str, Any]) -> str:
    """Canonical identity of a grid point (key order independent)."""
    return json.dumps(point, sort_keys=True, separators=(",", ":"))


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _unclean(x: Any) -> Any:
    if x == "inf":
        return math.inf
    if x == "-inf":
        return -math.inf
    if x is None:
        return math.nan
    return x


class Store:
    """Journal + table of one sweep directory."""

    def __init__(self, out_dir: str | os.PathLike[str], manifest: dict[str, Any], *, resume: bool = True):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(self.dir)
        self.manifest_path = self.dir / "sweep.json"
        self.journal = self.dir / "points.jsonl"
        self.csv_path = self.dir / "sweep.csv"
        if self.manifest_path.exists() and resume:
            old = json.loads(self.manifest_path.read_text())
            for key in ("scenario", "base", "metrics"):
                if old.get(key) != _clean(manifest.get(key)):
                    raise ValueError(
                        f"out_dir {str(self.dir)!r} holds a different sweep ({key} differs); "
                        "use another out_dir or resume=False"
                    )
        if not resume:
            for f in (self.journal, self.csv_path):
                if f.exists():
                    f.unlink()
        self.manifest = _clean(manifest)
        atomic_write_bytes(self.manifest_path, json.dumps(self.manifest, indent=2).encode())
        self.rows: dict[str, dict[str, Any]] = self._read()

    def _read(self) -> dict[str, dict[str, Any]]:
        rows: dict[str, dict[str, Any]] = {}
        if not self.journal.exists():
            return rows
        data = self.journal.read_bytes()
        for line in data.split(b"\n"):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a partial last line from a crash
            rows[row["point_id"]] = {k: _unclean(v) for k, v in row.items()}
        if data and not data.endswith(b"\n"):
            with open(self.journal, "ab") as fh:
                fh.write(b"\n")
        return rows

    def done(self, pid: str) -> bool:
        row = self.rows.get(pid)
        if row is None:
            return False
        reason = row.get("reason")
        return not (
            row.get("status") == "failed" and isinstance(reason, str) and reason.startswith(WORKER_DIED)
        )

    def add(self, row: dict[str, Any]) -> None:
        """Append one finished point durably, then refresh the CSV table."""
        line = json.dumps(_clean(row), separators=(",", ":")).encode() + b"\n"
        with open(self.journal, "ab") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self.rows[row["point_id"]] = row
        self.write_csv()

    def ordered(self, order: list[str]) -> list[dict[str, Any]]:
        rank = {p: i for i, p in enumerate(order)}
        return sorted(self.rows.values(), key=lambda r: rank.get(r["point_id"], len(rank)))

    def write_csv(self, order: list[str] | None = None) -> Path:
        rows = self.ordered(order or self.manifest.get("order", []))
        grid_keys = list(self.manifest.get("grid", {}))
        extra = sorted({k for r in rows for k in r} - set(grid_keys) - {"point_id"})
        first = [k for k in ("status",) if k in extra]
        cols = grid_keys + first + [k for k in extra if k not in first] + ["point_id"]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in cols})
        atomic_write_bytes(self.csv_path, buf.getvalue().encode())
        return self.csv_path


def _fmt(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return v


def read_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a sweep.csv back (numbers parsed as floats where possible)."""
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                try:
                    row[k] = float(v)
                except (TypeError, ValueError):
                    row[k] = v
            out.append(row)
    return out
