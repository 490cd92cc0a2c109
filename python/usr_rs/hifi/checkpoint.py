"""The checkpoint of a high-fidelity run (``checkpoint.npz``): its layout, its integrity, and how a run
is restored from it.

A checkpoint holds the vorticity, the MBS state, the solver state the next step depends on
(projection-momentum history and forces of every body, the MBS's added-mass accelerations, work
counters), the controller state (:meth:`AdjustedController.state`), the records and the vorticity
snapshots so far, metadata (format version, scenario, parameters, usr_rs version, grid, obstacles,
fluid steps and wall time so far) and ``checksum``: the SHA-256 of every other member (name, dtype,
shape, bytes). It is written atomically (:func:`usr_rs.results.atomic_savez`).

It is refused, with a one-line ``ValueError`` naming the file, when it cannot be read, when its
checksum does not match, when it belongs to another scenario, grid, obstacle set or parameter set
(the resume rule :func:`usr_rs.results.changed_parameters`), or when its records break their
invariants: every ``rec_*`` one row per control period since t = 0 (equal lengths), finite, ``t``
increasing by ``control_dt`` and the last period ending at the checkpoint's ``t``.
"""

from __future__ import annotations

import hashlib
import json
import math
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from usr_rs.coupled import CoupledSim
from usr_rs.hifi.controller import AdjustedController
from usr_rs.hifi.loop import RECORDS
from usr_rs.params.hifi import TableII
from usr_rs.results import RESUMABLE_CHANGES, atomic_savez, changed_parameters

#: Version of the checkpoint layout; a checkpoint of another version is refused.
CHECKPOINT_FORMAT = 4  # 4: a checksum of the arrays; 3: physical signals under the plain names

_STATE_KEYS = ("omega", "t", "p_cm", "theta", "p_cm_dot", "theta_dot", "controller", "solver_state",
               "snap_t", "snap_omega", "snap_poses", "meta", "checksum")  # fmt: skip

Obstacles = tuple[tuple[float, float, float], ...]


def record_shapes(p: TableII, n_obst: int) -> dict[str, tuple[int, ...]]:
    """Row shape of every record (after the leading time axis)."""
    n = p.n_links
    shapes: dict[str, tuple[int, ...]] = {k: () for k in RECORDS}
    shapes.update(phi=(n - 1,), u=(n - 1,), dphi=(n - 1,), loads=(n, 3), obstacle_forces=(n_obst, 3))
    return shapes


def stack_records(rec: dict[str, list[Any]], p: TableII, n_obst: int) -> dict[str, np.ndarray]:
    """The records as arrays (T, *row), also for T = 0 or rows of size 0."""
    n_rows = len(rec["t"])
    return {
        k: np.asarray(rec[k], dtype=float).reshape(n_rows, *row)
        for k, row in record_shapes(p, n_obst).items()
    }


def checksum(members: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of the members but ``checksum``: name, dtype, shape and bytes of each, by name."""
    h = hashlib.sha256()
    for k in sorted(members):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(members[k])
        h.update(f"{k}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_checkpoint(
    path: Path, sim: CoupledSim, ctl: AdjustedController, rec: dict[str, list[Any]],
    snapshots: list[dict[str, Any]], meta: dict[str, Any], p: TableII,
) -> None:  # fmt: skip
    """Write the checkpoint of ``sim``, ``ctl``, the records and snapshots so far, atomically."""
    p_cm, th, p_dot, th_dot = sim.state()
    data = {
        "omega": sim.vorticity(), "t": np.asarray(sim.t), "p_cm": p_cm, "theta": th,
        "p_cm_dot": p_dot, "theta_dot": th_dot, "work": np.asarray(sim.total_work()),
        "controller": ctl.state(), "solver_state": sim.export_state(),
        "meta": np.asarray(json.dumps({**meta, "t": sim.t})),
        "snap_t": np.array([s["t"] for s in snapshots], dtype=float),
        "snap_omega": np.array([s["omega"] for s in snapshots], dtype=float).reshape(-1, p.ny, p.nx),
        "snap_poses": np.array([s["poses"] for s in snapshots], dtype=float).reshape(-1, p.n_links, 3),
    }  # fmt: skip
    for k, v in stack_records(rec, p, len(meta["obstacles"])).items():
        data[f"rec_{k}"] = v
    data = {k: np.asarray(v) for k, v in data.items()}
    data["checksum"] = np.asarray(checksum(data))
    atomic_savez(path, data)


def _load(path: Path) -> dict[str, Any]:
    """Every member of the archive at ``path``; ``ValueError`` naming the file if it cannot be read."""

    def bad(what: str) -> ValueError:
        return ValueError(f"checkpoint {path}: {what}")

    try:
        z = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise bad("does not exist") from None
    except (zipfile.BadZipFile, zlib.error) as e:
        raise bad(f"is truncated or corrupt ({e})") from None
    except EOFError:
        raise bad("is empty or truncated") from None
    except (ValueError, OSError) as e:
        raise bad(f"is not a checkpoint archive ({e})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise bad("is a single .npy array, not a checkpoint archive (.npz)")
    try:
        with z:
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, zlib.error, EOFError) as e:
        raise bad(f"is truncated or corrupt ({type(e).__name__}: {e})") from None
    except (KeyError, ValueError, OSError) as e:
        raise bad(f"has an unreadable member ({type(e).__name__}: {e})") from None


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """All members of a checkpoint, ``meta`` parsed, its checksum verified; a one-line ``ValueError``
    naming the file and the fault for a missing, truncated, corrupt, tampered or foreign file (never
    a zip/numpy traceback)."""
    path = Path(path)

    def bad(what: str) -> ValueError:
        return ValueError(f"checkpoint {path}: {what}")

    data = _load(path)
    if "meta" not in data:
        raise bad(
            "has no metadata: not a usr_rs hi-fi checkpoint, or one written before the checkpoint "
            f"format {CHECKPOINT_FORMAT}; start the run again without --resume"
        )
    try:
        meta = json.loads(str(data["meta"][()]))
        fmt = meta["format"]
    except (ValueError, KeyError, TypeError, IndexError) as e:
        raise bad(f"has unreadable metadata ({type(e).__name__}: {e})") from None
    if fmt != CHECKPOINT_FORMAT:
        raise bad(f"has format {fmt!r}; this usr_rs reads format {CHECKPOINT_FORMAT} (start the run again)")
    missing = [k for k in (*_STATE_KEYS, *(f"rec_{r}" for r in RECORDS)) if k not in data]
    if missing:
        raise bad(f"lacks {', '.join(missing)}")
    if str(data["checksum"][()]) != checksum(data):
        raise bad("its checksum does not match its arrays (the file was changed after it was written)")
    for key in ("params", "scenario", "grid", "obstacles", "fluid_steps", "wall_time_s"):
        if key not in meta:
            raise bad(f"metadata lacks {key!r}")
    data["meta"] = meta
    return data


def check_records(ck: dict[str, Any], p: TableII, n_obst: int) -> str | None:
    """What is wrong with the records of the checkpoint ``ck`` of a run of ``p`` (None: nothing):
    shapes, equal lengths, finite values, one row per control period from t = 0, the last ending at
    the checkpoint's ``t``."""
    t_len = ck["rec_t"].shape[:1]
    for k, row in record_shapes(p, n_obst).items():
        v = ck[f"rec_{k}"]
        if v.shape != (*t_len, *row):
            return f"rec_{k} has shape {v.shape}, expected {(*t_len, *row)} (all records one row per period)"
        if not (np.issubdtype(v.dtype, np.floating) and np.all(np.isfinite(v))):
            return f"rec_{k} must hold finite floats"
    t, dt, t_ck = ck["rec_t"], p.control_dt, float(ck["t"])
    n = round(t_ck / dt)
    tol = 1e-9 * dt
    if t.size != n:
        return f"holds {t.size} control periods of records, its t = {t_ck:g} s needs {n}"
    if n and not (np.all(np.abs(t - dt * np.arange(n)) <= tol * (1 + np.arange(n)))):
        return f"rec_t is not the control periods 0, {dt:g}, ... s"
    if n and not math.isclose(t[-1] + ck["rec_period_dt"][-1], t_ck, rel_tol=0.0, abs_tol=tol * (1 + n)):
        return f"its records end at t = {t[-1] + ck['rec_period_dt'][-1]:g} s, not at its t = {t_ck:g} s"
    return None


def restore(
    path: Path, p: TableII, scenario: str, obstacles: Obstacles, sim: CoupledSim, ctl: AdjustedController
) -> tuple[dict[str, list[Any]], list[dict[str, Any]], dict[str, Any]]:
    """Check the checkpoint at ``path`` against this run and load it into ``sim`` and ``ctl``; returns
    the records, the snapshots and the metadata."""
    ck = read_checkpoint(path)
    meta = ck["meta"]

    def bad(what: str) -> ValueError:
        return ValueError(f"checkpoint {path}: {what}")

    if meta["scenario"] != scenario:
        raise bad(f"was written by scenario {meta['scenario']!r}, this run is {scenario!r}")
    g = meta["grid"]
    if [g.get(k) for k in ("nx", "ny", "lx", "ly")] != [p.nx, p.ny, p.lx, p.ly]:
        raise bad(
            f"has the grid {g.get('nx')}×{g.get('ny')} on {g.get('lx')}×{g.get('ly')} m, this run "
            f"{p.nx}×{p.ny} on {p.lx:g}×{p.ly:g} m"
        )
    diff = changed_parameters(meta["params"], json.loads(p.to_json()))
    if diff:
        listing = "; ".join(f"{k} (checkpoint {a!r}, run {b!r})" for k, a, b in diff)
        raise bad(
            f"parameters differ from this run's in {listing} (only {', '.join(RESUMABLE_CHANGES)} may change "
            "on resume)"
        )
    if [list(map(float, o)) for o in meta["obstacles"]] != [list(map(float, o)) for o in obstacles]:
        raise bad(f"has the obstacles {meta['obstacles']}, this run {[list(o) for o in obstacles]}")
    n = p.n_links
    expect = {
        "omega": (p.ny, p.nx), "t": (), "p_cm": (2,), "theta": (n,), "p_cm_dot": (2,), "theta_dot": (n,),
        "controller": (ctl.state_size(),), "solver_state": sim.export_state().shape,
    }  # fmt: skip
    for k, shape in expect.items():
        v = ck[k]
        if v.shape != shape:
            raise bad(f"{k} has shape {v.shape}, this run needs {shape}")
        if not (np.issubdtype(v.dtype, np.floating) and np.all(np.isfinite(v))):
            raise bad(f"{k} must hold finite floats")
    fault = check_records(ck, p, len(obstacles))
    if fault is not None:
        raise bad(fault)
    n_snap = ck["snap_t"].shape
    if (
        len(n_snap) != 1
        or ck["snap_omega"].shape != (*n_snap, p.ny, p.nx)
        or ck["snap_poses"].shape != (*n_snap, n, 3)
    ):
        raise bad(
            f"snapshot arrays have inconsistent shapes {ck['snap_omega'].shape}, {ck['snap_poses'].shape}"
        )
    try:
        sim.set_vorticity(ck["omega"], float(ck["t"]))
        # One call: a patch that follows the bodies is put back before the links are posed in it.
        state = (ck["p_cm"], ck["theta"], ck["p_cm_dot"], ck["theta_dot"])
        sim.restore_state(state, ck["solver_state"])
        ctl.set_state(ck["controller"])
    except (ValueError, RuntimeError) as e:
        raise bad(f"cannot be restored ({e})") from None
    rec = {k: list(ck[f"rec_{k}"]) for k in RECORDS}
    snaps = [
        {"t": float(ts), "omega": w, "poses": po}
        for ts, w, po in zip(ck["snap_t"], ck["snap_omega"], ck["snap_poses"], strict=True)
    ]
    return rec, snaps, meta
