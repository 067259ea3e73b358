"""Compare two ``trials.csv`` (e.g. the committed one and a fresh run of the quick start): which columns
differ, in how many rows, and by how much at most (numbers; the question log's perceived risks).

    python benchmarks/compare_trials.py OLD.csv NEW.csv

Exit 0 when every outcome column (all but the perceived risks and the distances) is identical, 1 otherwise.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import pandas as pd

FLOAT_NOISE_COLUMNS = {"peak_perceived_risk", "min_distance_m", "question_log"}
"""Columns where the last bits of the compiled kernels may show (lavqa_sumo.core.machine)."""


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = (pd.read_csv(p, keep_default_na=False, dtype=str) for p in argv)
    print(f"{argv[0]}: {a.shape[0]} rows x {a.shape[1]} columns; {argv[1]}: {b.shape[0]} x {b.shape[1]}")
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        print("the columns or the row count differ")
        return 1
    ok = True
    for col in a.columns:
        differs = a[col] != b[col]
        if not differs.any():
            continue
        if col == "question_log":
            worst, other = 0.0, 0
            for qa, qb in zip(a[col][differs], b[col][differs]):
                for u, v in zip(json.loads(qa), json.loads(qb)):
                    for key in u:
                        if u[key] != v.get(key):
                            if key == "perceived_risk":
                                worst = max(worst, abs(u[key] - v[key]))
                            else:
                                other += 1
            n = int(differs.sum())
            print(f"{col}: {n} rows differ; perceived_risk by at most {worst:.3g}; other keys: {other}")
            ok &= other == 0
            continue
        x, y = pd.to_numeric(a[col], errors="coerce"), pd.to_numeric(b[col], errors="coerce")
        worst = float(np.nanmax(np.abs(x - y))) if x.notna().any() else float("nan")
        print(f"{col}: {int(differs.sum())} rows differ, by at most {worst:.3g}")
        ok &= col in FLOAT_NOISE_COLUMNS
    print("outcomes identical" if ok else "OUTCOMES DIFFER")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
