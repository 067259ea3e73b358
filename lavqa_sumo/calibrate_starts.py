"""``python -m lavqa_sumo.calibrate_starts``: derive the trials' start ranges and check them on a calibration seed.

The criterion, fixed before any run (:data:`lavqa_sumo.study.start_calibration.CRITERION`): the ego starts
90 m before its maneuver (within 2 m) at 18 m/s (within 1 m/s, capped at its road's speed limit), the
paper's 90 m and 5 s straight; the obstacle at 0.9-1.0 of its route's speed limit. The ranges are checked
on references of the calibration seed 777 (no trial runs); the evaluation seed 2026 is refused.

Writes ``<out>/start_ranges.csv`` and ``<out>/start_ranges.md`` (the criterion, the command, every
candidate: the first version's ranges beside the derived ones).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_starts"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument(
        "--scenario", nargs="+", default=None, help="built-in names or .toml files (default: the paper's three)"
    )
    p.add_argument(
        "--seed", type=int, default=CALIBRATION_SEED, help="the calibration seed (never the evaluation seed)"
    )
    p.add_argument("--draws", type=int, default=20, help="references checked per candidate (default: 20)")
    p.add_argument("--out", default="results/calibration", help="folder of start_ranges.csv and .md")
    args = p.parse_args(argv)
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.scenario.load import load_scenario

    if args.draws < 1:
        print(f"{PROG}: error: --draws must be >= 1", file=sys.stderr)
        return 2
    if refuse_evaluation_seed(PROG, args.seed):
        return 2
    names = tuple(args.scenario or PAPER_SCENARIOS)
    try:
        for s in names:
            load_scenario(s)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo.study.start_calibration import calibrate_starts, start_markdown, write_starts

    table = calibrate_starts(names, args.seed, args.draws)
    command = PROG + ("" if args.scenario is None else " --scenario " + " ".join(names))
    command += "" if args.draws == 20 else f" --draws {args.draws}"
    md = start_markdown(table, args.seed, command)
    write_starts(Path(args.out), table, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
