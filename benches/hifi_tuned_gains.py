"""The tuned gains against the paper-hifi gains in the coupled flow: a report source from two runs.

Reads two finished ``paper-hifi`` result directories (the scenario's gains, then the gains of
``usr-rs tune-hifi``), computes the metrics of :mod:`usr_rs.tune.coupled` from the physical signals
and the App. D rows with each run's trajectory, prints them, and with ``--json`` writes the report
source (docs/reports.md). The runs of docs/tuning.md were made side by side, one thread each::

    export RAYON_NUM_THREADS=1
    nice usr-rs run paper-hifi --out out/hifi-paper --duration 60 --set patch_follow=true &
    nice usr-rs run paper-hifi --out out/hifi-tuned --duration 60 --set patch_follow=true \\
        $(usr-rs tune-hifi docs/tuning/report.json --sets) &
    wait
    python benches/hifi_tuned_gains.py out/hifi-paper out/hifi-tuned --tail 20 \\
        --json docs/results/hifi-tuned-gains.json
"""

from __future__ import annotations

import argparse
import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from reports import source_commit
from usr_rs.machine import describe
from usr_rs.stability.inputs import params_from_dict
from usr_rs.tune import coupled

#: (key, quantity, unit, format, scale) of the metric rows.
METRICS = (
    ("joint_energy_J_per_m", "joint energy ∫P dt", "J/m", "{:.2f}", 1.0),
    ("mean_joint_power_W_per_m", "mean joint power", "W/m", "{:.4f}", 1.0),
    ("positive_joint_work_J_per_m", "positive joint work ∫P⁺ dt", "J/m", "{:.2f}", 1.0),
    ("tail_mean_joint_power_W_per_m", "mean joint power, tail", "W/m", "{:.4f}", 1.0),
    ("tail_rms_e", "RMS position error √(ex² + ey²), tail", "m", "{:.3f}", 1.0),
    ("tail_rms_e_hat", "RMS position error, tail, estimate", "m", "{:.3f}", 1.0),
    ("tail_max_abs_ey", "max \\|ey\\|, tail", "m", "{:.3f}", 1.0),
    ("tail_max_abs_ey_hat", "max \\|ey\\|, tail, estimate", "m", "{:.3f}", 1.0),
    ("max_abs_ey", "max \\|ey\\|, whole run", "m", "{:.3f}", 1.0),
    ("tail_mean_ex", "mean ex, tail", "m", "{:+.3f}", 1.0),
    ("tail_mean_lambda_dot", "mean gait frequency λ̇, tail", "rad/s", "{:.2f}", 1.0),
)

#: (key, label) of the savings of the tuned gains (1 - tuned/paper, in per cent; < 0: spends more).
SAVINGS = (
    ("joint_energy", "saving of the tuned gains: joint energy ∫P dt"),
    ("positive_joint_work", "saving of the tuned gains: ∫P⁺ dt"),
    ("tail_mean_joint_power", "saving of the tuned gains: mean joint power, tail"),
)

#: Gains shown in the table (hi-fi field, label, format).
GAINS = (
    ("kx", "kx = ky", "{:.4g}"),
    ("k_R", "KR", "{:.4g}"),
    ("K1", "Kθ", "{:.4g}"),
    ("k_lambda1", "Kλ,1", "{:.4g}"),
    ("k_lambda2", "Kλ,2", "{:.4g}"),
    ("k_phi1", "Kφ,1", "{:.4g}"),
    ("k_phi2", "Kφ,2", "{:.4g}"),
    ("alpha_deg", "gait amplitude α (deg)", "{:.3g}"),
    ("vd_max", "Vd bound (m/s)", "{:.4g}"),
)


def load(d: Path) -> tuple[dict[str, np.ndarray], Any, str]:
    """Arrays, parameters (TableII) and status of a result directory. A run still going is read from
    its last checkpoint (the records up to it and the work counter; status "checkpoint at T s")."""
    params = params_from_dict(json.loads((d / "params.json").read_text()))
    if (d / "result.npz").exists():
        with np.load(d / "result.npz") as z:
            arrays = {k: z[k] for k in z.files}
        return arrays, params, json.loads((d / "summary.json").read_text())["metrics"]["status"]
    with np.load(d / "checkpoint.npz") as z:
        arrays = {k.removeprefix("rec_"): z[k] for k in z.files if k.startswith("rec_")}
        arrays["joint_work"] = z["work"][0]  # total_work(): (joint work, ...)
        t = float(z["t"])
    return arrays, params, f"checkpoint at {t:g} s"


def _same_length(runs: list[tuple[dict[str, np.ndarray], Any, str]]) -> None:
    """Refuse runs of different lengths: the work counter covers a whole run and cannot be cut."""
    n = min(a["t"].size for a, _, _ in runs)
    for a, _, _ in runs:
        if a["t"].size != n:
            raise ValueError(
                f"the runs have {a['t'].size} and {n} records: compare runs of one length "
                "(resume the longer one's checkpoint with --duration of the shorter)"
            )


def rows(dirs: tuple[Path, Path], tail: float) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """The table rows (quantity, unit, paper, tuned, fmt) and the savings of the tuned run."""
    runs = [load(d) for d in dirs]
    _same_length(runs)
    met = [coupled.run_metrics(a, p, tail) for a, p, _ in runs]
    cond = [coupled.conditions(a, p, tail) for a, p, _ in runs]
    out: list[dict[str, Any]] = [
        {"quantity": "status", "unit": "–", "paper": runs[0][2], "tuned": runs[1][2]},
        {"quantity": "simulated time", "unit": "s", "paper": met[0]["duration_s"],
         "tuned": met[1]["duration_s"], "fmt": "{:.1f}"},
    ]  # fmt: skip
    for key, label, fmt in GAINS:
        out.append({"quantity": label, "unit": "–", "paper": float(getattr(runs[0][1], key)),
                    "tuned": float(getattr(runs[1][1], key)), "fmt": fmt})  # fmt: skip
    for key, label, unit, fmt, scale in METRICS:
        out.append({"quantity": label, "unit": unit, "paper": met[0][key] * scale,
                    "tuned": met[1][key] * scale, "fmt": fmt})  # fmt: skip
    for label in cond[0]:
        a, b = cond[0][label], cond[1].get(label)
        if a is None and b is None:
            continue
        out.append({"quantity": f"App. D {label} margin", "unit": "row", "paper": a, "tuned": b,
                    "fmt": "{:+.3g}"})  # fmt: skip
    savings = {
        "joint_energy": coupled.saving(met[0], met[1], "joint_energy_J_per_m"),
        "positive_joint_work": coupled.saving(met[0], met[1], "positive_joint_work_J_per_m"),
        "tail_mean_joint_power": coupled.saving(met[0], met[1], "tail_mean_joint_power_W_per_m"),
    }
    for key, label in SAVINGS:
        out.append({"quantity": label, "unit": "%", "paper": None, "tuned": 100.0 * savings[key],
                    "fmt": "{:+.1f}"})  # fmt: skip
    return out, savings


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paper", type=Path, help="result directory of the run with the scenario's gains")
    ap.add_argument("tuned", type=Path, help="result directory of the run with the tuned gains")
    ap.add_argument("--tail", type=float, default=20.0, help="tail window [s]")
    ap.add_argument("--json", type=Path, default=None, help="write the report source here")
    ap.add_argument("--command", default=None, help="the command recorded in the source (default: this one)")
    ap.add_argument("--commit", default=None, help="the commit the runs were made on (default: HEAD)")
    ap.add_argument("--conditions", default=None, help="how the runs shared the machine (added to it)")
    args = ap.parse_args(argv)
    table, savings = rows((args.paper, args.tuned), args.tail)
    for r in table:
        fmt = r.get("fmt", "{}")
        cells = ["–" if r[k] is None else (r[k] if isinstance(r[k], str) else fmt.format(r[k]))
                 for k in ("paper", "tuned")]  # fmt: skip
        print(f"| {r['quantity']} | {r['unit']} | {cells[0]} | {cells[1]} |")
    print(", ".join(f"{k} saving {100 * v:+.1f} %" for k, v in savings.items()))
    if args.json:
        doc = {
            "command": args.command or "python benches/hifi_tuned_gains.py " + " ".join(argv or []),
            "commit": args.commit or source_commit(),
            "date": datetime.now(UTC).isoformat(timespec="seconds"),
            "machine": describe() + (f"; {args.conditions}" if args.conditions else ""),
            "source": f"JSON output of benches/hifi_tuned_gains.py from the two runs' result.npz "
            f"(or last checkpoint) and params.json, errors over the last {args.tail:g} s",
            "data": {"rows": table, "saving": savings, "tail_s": args.tail},
        }
        args.json.write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
