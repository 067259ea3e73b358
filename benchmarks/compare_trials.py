"""Compare two ``trials.csv`` (e.g. the committed one and a fresh run of the quick start): which columns
differ, in how many rows, and by how much at most (numbers; the question log's perceived risks), and how
many lines are byte for byte the same.

    python benchmarks/compare_trials.py OLD.csv NEW.csv
    python benchmarks/compare_trials.py --subset OLD.csv NEW.csv

``--subset``: NEW is a part of OLD's sweep (e.g. the same study with ``--trials 5``: a trial's rows do not
depend on how many trials run), so only OLD's rows with NEW's keys (scenario, method, latency, trial) are
compared, in OLD's order.

Exit 0 when every outcome column (all but the perceived risks and the distances) is identical, 1 otherwise.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import pandas as pd

FLOAT_NOISE_COLUMNS = {"peak_perceived_risk", "min_distance_m", "question_log"}
"""Columns where the last bits of the compiled kernels may show (lavqa_sumo.core.machine)."""


def _lines(path: str) -> list[str]:
    """The data lines of a CSV file as written (one per row: the sweep's JSON cells hold no newline)."""
    with open(path, newline="") as f:
        return f.read().splitlines()[1:]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    subset = argv[:1] == ["--subset"]
    argv = argv[1:] if subset else argv
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    a, b = (pd.read_csv(p, keep_default_na=False, dtype=str) for p in argv)
    lines_a, lines_b = (_lines(p) for p in argv)
    if subset:
        keys = ["scenario", "method", "latency_ms", "trial"]
        line_of = dict(zip(map(tuple, b[keys].to_numpy()), lines_b))
        keep = [tuple(k) in line_of for k in a[keys].to_numpy()]
        a = a[keep].reset_index(drop=True)
        lines_a = [line for line, k in zip(lines_a, keep) if k]
        order = list(map(tuple, a[keys].to_numpy()))
        b = b.set_index(keys).loc[order].reset_index()[a.columns]  # in OLD's order
        lines_b = [line_of[k] for k in order]
    print(f"{argv[0]}: {a.shape[0]} rows x {a.shape[1]} columns; {argv[1]}: {b.shape[0]} x {b.shape[1]}")
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        print("the columns or the row count differ")
        return 1
    same = sum(u == v for u, v in zip(lines_a, lines_b))
    print(f"{same} of {len(lines_a)} rows byte for byte the same")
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
