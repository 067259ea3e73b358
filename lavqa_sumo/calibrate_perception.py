"""``python -m lavqa_sumo.calibrate_perception``: choose the reading of the closed loop's perception (the
kinematics, the tracker and its noise, where the latency lies, the prediction and its score, the horizon)
by the paper's perception observations, on ``proceed`` trials of the calibration seed
(:mod:`lavqa_sumo.study.perception_criterion`, whose ``CRITERION`` was committed before its run).

Writes ``OUT/candidates.csv`` (every candidate evaluated: its factors, total deviation, each term's
deviation, the colliding trials and the prediction's coverage), ``OUT/rows.csv`` (every measurement),
``OUT/criterion.md`` (the criterion, the candidates by total deviation, the chosen one's terms) and
``OUT/config.json``. The evaluation seed is refused. Exit code 2 on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_perception"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=20, help="proceed trials per scenario (default: 20)")
    p.add_argument("--seed", type=int, default=CALIBRATION_SEED, help=f"default: {CALIBRATION_SEED}")
    p.add_argument("--workers", type=int, default=2, help="processes, one scenario each at a time (default: 2)")
    p.add_argument("--max-passes", type=int, default=3, help="the coordinate descent's passes at most (default: 3)")
    p.add_argument("--out", default="results/calibration/perception_criterion")
    args = p.parse_args(argv)
    if refuse_evaluation_seed(PROG, args.seed):
        return 2
    if not 1 <= args.trials <= 1000 or not 1 <= args.workers <= 64 or not 1 <= args.max_passes <= 10:
        print(f"{PROG}: error: --trials in [1, 1000], --workers in [1, 64], --max-passes in [1, 10]", file=sys.stderr)
        return 2
    import pandas as pd

    from lavqa_sumo.core.files import atomic_write_text
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.study import perception_criterion as pc

    records: list[dict] = []
    all_rows: list = []
    terms_of: dict = {}
    t0 = time.perf_counter()

    def evaluate(candidate) -> float:
        terms, rows, coverage = pc.evaluate(candidate, PAPER_SCENARIOS, args.trials, args.seed, args.workers)
        rec = pc.candidate_record(len(records), candidate, terms, rows, coverage)
        records.append(rec)
        terms_of[candidate.key] = terms
        if len(rows):
            all_rows.append(rows.assign(order=rec["order"]))
        print(f"[{time.perf_counter() - t0:7.1f} s] {rec['total_deviation_s']:6.2f}  {candidate}", flush=True)
        return rec["total_deviation_s"]

    best, _ = pc.search(evaluate, max_passes=args.max_passes)
    if pc.CURRENT.key not in terms_of:
        evaluate(pc.CURRENT)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "candidates.csv", pd.DataFrame(records).to_csv(index=False))
    if all_rows:
        atomic_write_text(out / "rows.csv", pd.concat(all_rows).to_csv(index=False))
    md = pc.criterion_markdown(records, best, terms_of[best.key], args.trials, pc.CURRENT)
    atomic_write_text(out / "criterion.md", md + "\n")
    settings = {
        "command": " ".join(["python -m lavqa_sumo.calibrate_perception", *(sys.argv[1:] if argv is None else argv)]),
        **{k: v for k, v in vars(args).items() if k != "out"},
        "chosen": dataclasses.asdict(best),
        "wall_time_s": round(time.perf_counter() - t0, 1),
    }
    atomic_write_text(out / "config.json", json.dumps(settings, indent=2) + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
