"""Compare two saved results array for array: ``python benches/same_results.py A/result.npz B/result.npz``.

Prints one line per array (equal bit for bit, or the largest relative difference) and exits 1 when
any array differs or is missing on one side."""

from __future__ import annotations

import sys

import numpy as np


def compare(a_path: str, b_path: str) -> bool:
    with np.load(a_path) as a, np.load(b_path) as b:
        same = True
        for k in sorted(set(a.files) | set(b.files)):
            if k not in a.files or k not in b.files:
                print(f"{k}: only in {a_path if k in a.files else b_path}")
                same = False
                continue
            x, y = a[k], b[k]
            if x.shape == y.shape and np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"):
                print(f"{k}: equal {x.shape}")
                continue
            same = False
            if x.shape != y.shape:
                print(f"{k}: shapes {x.shape} and {y.shape}")
            else:
                rel = np.max(np.abs(x - y) / np.maximum(np.abs(x), 1e-300))
                print(f"{k}: differ, max relative difference {rel:.3g}")
    return same


if __name__ == "__main__":
    ok = compare(sys.argv[1], sys.argv[2])
    print("same arrays" if ok else "DIFFERENT")
    sys.exit(0 if ok else 1)
