"""What machine a number was measured on: CPU model, CPU count, rayon threads, OS, Python.

Used by the benchmark scripts (their "machine:" line) and by :mod:`usr_rs.results`
(``summary.json``'s ``machine``), so that every figure carries the same description.
"""

from __future__ import annotations

import os
import platform
import subprocess


def cpu_model() -> str:
    """The CPU model name from ``lscpu`` (best effort: ``platform.processor()`` otherwise)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True, timeout=10).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return platform.processor() or platform.machine() or "?"


def info() -> dict[str, str | int | None]:
    """The machine as a JSON-ready dict."""
    return {
        "cpu": cpu_model(),
        "cpus": os.cpu_count(),
        "rayon_num_threads": os.environ.get("RAYON_NUM_THREADS"),
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def describe() -> str:
    """One line: ``CPU model, N CPUs, RAYON_NUM_THREADS = …, platform, Python x.y.z``."""
    m = info()
    threads = m["rayon_num_threads"] or "unset (all CPUs)"
    return (
        f"{m['cpu']}, {m['cpus']} CPUs, RAYON_NUM_THREADS = {threads}, {m['platform']}, Python {m['python']}"
    )
