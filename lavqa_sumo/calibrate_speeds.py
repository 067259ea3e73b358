"""``python -m lavqa_sumo.calibrate_speeds``: choose the ego's speed profile on a calibration seed.

The criterion, fixed before any run (:data:`lavqa_sumo.study.speed_calibration.CRITERION`): among the
candidate profiles (the approach, cruising as today or from rest as in the co-author's harness, and a
turn's speed limit through its junction) whose references never exceed a lateral acceleration of 4 m/s^2,
the one closest to the paper's phases (90 m, 5 s straight, 2.5 s maneuver). Only references are recorded
(no trial runs); the calibration seed is 777, the evaluation seed 2026 is refused.

Writes ``<out>/speed_profiles.csv`` (one row per scenario and candidate) and ``<out>/speed_profiles.md``
(the criterion, the command and the table).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_speeds"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument(
        "--scenario", nargs="+", default=None, help="built-in names or .toml files (default: the paper's three)"
    )
    p.add_argument(
        "--seed", type=int, default=CALIBRATION_SEED, help="the calibration seed (never the evaluation seed)"
    )
    p.add_argument("--draws", type=int, default=20, help="ego start draws per cruising candidate (default: 20)")
    p.add_argument("--out", default="results/calibration", help="folder of speed_profiles.csv and .md")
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
    from lavqa_sumo.study.speed_calibration import calibrate_speeds, speed_markdown, write_speeds

    table = calibrate_speeds(names, args.seed, args.draws)
    command = PROG + ("" if args.scenario is None else " --scenario " + " ".join(names))
    command += "" if args.draws == 20 else f" --draws {args.draws}"
    md = speed_markdown(table, args.seed, command)
    write_speeds(Path(args.out), table, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
