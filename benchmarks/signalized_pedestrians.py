"""When the operators of the signalized study saw the pedestrians they hit: per method and latency, in
the trials whose first contact is a pedestrian, the first question after the ego's last release (its
last go answer) whose perceived risk reached lambda, and how long before the contact it was asked and
took effect; and, over every collision, whether the last answer before it was a go, how long after that
go took effect the contact came, whom the ego hit, and how many trials ended standing (deadlocked).

    python benchmarks/signalized_pedestrians.py [--trials results/signalized/trials.csv] [--out FILE]

Reads the sweep's ``trials.csv`` only (its ``question_log``: every question's ``asked_s``, ``effect_s``,
``perceived_risk`` and answer); questions asked after the contact are left out.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

LAMBDA = 0.3
"""The operators' threshold (``OperatorSpec.risk_threshold``)."""


def _median_range(x) -> str:
    import numpy as np

    return f"{np.median(x):.2f} ({np.min(x):.2f}..{np.max(x):.2f})" if x else "-"


def table(trials) -> str:
    """The Markdown table of the pedestrians' first contacts in ``trials`` (a pandas DataFrame)."""
    lines = [
        "| method | tau [ms] | first contact a pedestrian | risk >= lambda asked after the last go, before "
        "contact | asked before contact [s], median (range) | took effect before contact [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for (method, ms), g in trials.groupby(["method", "latency_ms"]):
        ped = g[g["collision_with"].astype(str).str.startswith("ped")]
        asked, took = [], []
        for _, r in ped.iterrows():
            log = [e for e in json.loads(r["question_log"]) if e["asked_s"] <= r["collision_time_s"]]
            go = [i for i, e in enumerate(log) if e["answer"] == "Go"]
            after = log[go[-1] + 1 :] if go else log
            high = [e for e in after if e["perceived_risk"] >= LAMBDA]
            if high:
                asked.append(r["collision_time_s"] - high[0]["asked_s"])
                took.append(r["collision_time_s"] - high[0]["effect_s"])
        lines.append(
            f"| {method} | {ms:g} | {len(ped)} | {len(asked)} | {_median_range(asked)} | {_median_range(took)} |"
        )
    return "\n".join(lines)


def after_go_table(trials) -> str:
    """The Markdown table of every collision's last answer in ``trials`` (a pandas DataFrame)."""
    lines = [
        "| method | tau [ms] | collisions | last answer before it a go | go took effect to contact [s], median "
        "(range) | first contact not the obstacle | deadlocked |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for (method, ms), g in trials.groupby(["method", "latency_ms"]):
        hit = g[g["collided"].astype(bool)]
        after: list[float] = []
        for _, r in hit.iterrows():
            log = [e for e in json.loads(r["question_log"]) if e["asked_s"] <= r["collision_time_s"]]
            if log and log[-1]["answer"] == "Go":
                after.append(r["collision_time_s"] - log[-1]["effect_s"])
        other = int((hit["collision_with"].astype(str) != "obstacle").sum())
        stood = int((~g["collided"].astype(bool) & ~g["completed"].astype(bool)).sum())
        lines.append(f"| {method} | {ms:g} | {len(hit)} | {len(after)} | {_median_range(after)} | {other} | {stood} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", default="results/signalized/trials.csv")
    parser.add_argument("--out", default=None, help="also write the table to this Markdown file")
    args = parser.parse_args(argv)
    import pandas as pd

    trials = pd.read_csv(args.trials)
    operators = trials[trials["method"] != "proceed"]
    text = table(operators) + "\n\n" + after_go_table(operators)
    print(text)
    if args.out:
        cmd = " ".join(["python benchmarks/signalized_pedestrians.py", *(sys.argv[1:] if argv is None else argv)])
        Path(args.out).write_text(f"`{cmd}`\n\n{text}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
