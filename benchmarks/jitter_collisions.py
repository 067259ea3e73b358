"""What LAVQA's collisions under jitter were doing: per jitter cell and scenario, LAVQA's colliding trials
split by the last answer in effect at the contact (still yielding; proceeding after a yield, i.e. a
release; proceeding without ever yielding; no answer yet).

    python benchmarks/jitter_collisions.py [--jitter results/jitter] [--out FILE]

Reads each cell's ``trials.csv`` (``python -m lavqa_sumo.jitter`` writes them; they are not committed)
and its ``question_log`` (every question's ``effect_s`` and answer); answers that take effect after the
contact are left out.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

KINDS = ("yielding", "proceeding after a yield (a release)", "proceeding, never yielded", "no answer in effect")


def cause(log: list[dict], contact_s: float) -> str:
    """The kind of a collision from a trial's question log (:data:`KINDS`)."""
    answers = [e["answer"] for e in log if e["effect_s"] <= contact_s]
    if not answers:
        return KINDS[3]
    if answers[-1] != "Proceed":
        return KINDS[0]
    return KINDS[1] if "Yield" in answers[:-1] else KINDS[2]


def table(root: Path) -> str:
    import pandas as pd

    lines = [
        "| cell | scenario | LAVQA collisions | " + " | ".join(KINDS) + " |",
        "|---|---|---:|" + "---:|" * len(KINDS),
    ]
    for cell in sorted(p for p in root.iterdir() if (p / "trials.csv").is_file()):
        t = pd.read_csv(cell / "trials.csv")
        t = t[t["method"] == "lavqa"]
        for scenario, g in t.groupby("scenario", sort=False):
            hit = g[g["collided"]]
            n = Counter(cause(json.loads(r.question_log), r.collision_time_s) for r in hit.itertuples())
            lines.append(
                f"| {cell.name} | {scenario} | {len(hit)} (of {len(g)}) | "
                + " | ".join(str(n[k]) for k in KINDS)
                + " |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--jitter", default="results/jitter", help="the jitter study's folder")
    p.add_argument("--out", type=Path, help="also write the table to this Markdown file")
    args = p.parse_args(argv)
    root = Path(args.jitter)
    if not any((c / "trials.csv").is_file() for c in root.iterdir() if c.is_dir()):
        print(f"{root}: no cell's trials.csv: run python -m lavqa_sumo.jitter first", file=sys.stderr)
        return 2
    text = (
        f"`python benchmarks/jitter_collisions.py --jitter {args.jitter}`: LAVQA's collisions by the last answer "
        "in effect at the contact\n\n" + table(root) + "\n"
    )
    sys.stdout.write(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
