"""``python -m lavqa_sumo.calibrate_ttc``: choose the TTC operators' threshold theta on a calibration seed.

The criterion, fixed before any run (:data:`lavqa_sumo.study.ttc_calibration.CRITERION`): theta is
matched to lambda on false alarms, on ``proceed`` trials of the calibration seed (777, never the
evaluation seed 2026) of the three paper scenarios. The chosen theta is then written into
``OperatorSpec.ttc_threshold_s``'s default (:data:`lavqa_sumo.decision.methods.TTC_THRESHOLD_S`) by
hand, with the command in a comment, and frozen.

Writes ``<out>/ttc.csv`` (one row per trial: its scenario, whether it collided, its peak ``LICP(t, 0)``
and least ``TTC(t, 0)`` over the probe times) and ``<out>/ttc.md`` (the criterion and the result).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_ttc"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=None, help="built-in names (default: the paper's three)")
    p.add_argument(
        "--seed", type=int, default=CALIBRATION_SEED, help="the calibration seed (never the evaluation seed)"
    )
    p.add_argument("--trials", type=int, default=100, help="proceed trials per scenario (default: 100)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="results/calibration", help="folder of ttc.csv and ttc.md")
    args = p.parse_args(argv)
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.scenario.load import load_scenario

    if args.trials < 1 or args.workers < 1:
        print(f"{PROG}: error: --trials and --workers must be >= 1", file=sys.stderr)
        return 2
    if refuse_evaluation_seed(PROG, args.seed):
        return 2
    names = tuple(args.scenario or PAPER_SCENARIOS)
    try:
        names = tuple(load_scenario(s).name for s in names)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo.study.ttc_calibration import calibrate_ttc, ttc_markdown, write_ttc

    table, theta, lam = calibrate_ttc(names, args.trials, args.seed, args.workers)
    md = ttc_markdown(table, theta, lam, args.seed, f"{PROG} --trials {args.trials}")
    write_ttc(Path(args.out), table, md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
