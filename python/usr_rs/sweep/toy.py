"""A toy UPAS system for sweeps and their tests: ė = −k e + A sin(ω t) per axis.

Registered as scenario ``toy-upas``. Its ultimate bound is known exactly, lim sup |ey| = A/√(k² + ω²),
so it checks the sweep machinery (and shows the UPAS signature: the bound shrinks as k grows) in
milliseconds. ``sleep`` adds wall time per run, for the fault-tolerance tests.

Fault injection for the local-pool tests: with ``USR_RS_TOY_KILL="K"`` a run with gain k == K
SIGKILLs its own (worker) process; with ``USR_RS_TOY_KILL="K:MARKER"`` only while the file MARKER
does not exist (it is created first, so the retry succeeds). Never in the main process.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usr_rs.params.base import Params, param
from usr_rs.results import Result
from usr_rs.scenarios import register

#: Largest number of samples of one toy run (``duration / record_dt``).
MAX_SAMPLES = 10**7


@dataclass(frozen=True)
class ToyParams(Params):
    k: float = param(0.05, "1/s", "feedback gain", gt=0.0)
    amp: float = param(0.02, "m/s", "disturbance amplitude A on ey", ge=0.0)
    omega: float = param(0.2, "rad/s", "disturbance frequency ω", gt=0.0)
    ex0: float = param(-2.0, "m", "initial ex")
    ey0: float = param(1.0, "m", "initial ey")
    duration: float = param(300.0, "s", "simulated time", gt=0.0)
    record_dt: float = param(
        0.1, "s", f"recording interval (<= duration; at most {MAX_SAMPLES:.0e} samples)", gt=0.0
    )
    sleep: float = param(0.0, "s", "wall time added per run (tests; at most 1 h)", ge=0.0, le=3600.0)

    def validate(self) -> None:
        if self.record_dt > self.duration:
            raise ValueError(f"record_dt must be <= duration = {self.duration:g} s, got {self.record_dt!r}")
        if self.duration / self.record_dt > MAX_SAMPLES:
            raise ValueError(
                f"record_dt must be >= duration/{MAX_SAMPLES:.0e} = {self.duration / MAX_SAMPLES:g} s "
                f"(duration = {self.duration:g} s), got {self.record_dt!r}"
            )


def _maybe_kill_self(k: float) -> None:
    spec = os.environ.get("USR_RS_TOY_KILL")
    if not spec or multiprocessing.parent_process() is None:
        return
    value, _, marker = spec.partition(":")
    if float(value) != k:
        return
    if marker:
        try:
            Path(marker).touch(exist_ok=False)
        except FileExistsError:
            return
    os.kill(os.getpid(), signal.SIGKILL)


@register("toy-upas", ToyParams, "toy UPAS system ė = −k e + A sin ωt (sweep tests, exact bound A/√(k²+ω²))")
def toy_upas(params: ToyParams, *, progress: bool = False) -> Result:
    _maybe_kill_self(params.k)
    if params.sleep:
        time.sleep(params.sleep)
    k, A, w = params.k, params.amp, params.omega
    t = np.arange(0.0, params.duration + 0.5 * params.record_dt, params.record_dt)
    decay = np.exp(-k * t)
    ex = params.ex0 * decay
    ey = params.ey0 * decay + A / (k * k + w * w) * (k * np.sin(w * t) - w * np.cos(w * t) + w * decay)
    return Result(
        scenario="toy-upas",
        params=params.to_dict(),
        arrays={"t": t, "ex": ex, "ey": ey},
        metrics={"exact_bound_ey": A / math.hypot(k, w)},
    )
