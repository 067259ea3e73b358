"""The command line shared by the calibrations that record references only (``calibrate_speeds``,
``calibrate_starts``): the scenarios, the calibration seed (the evaluation seed refused), the number of
draws and the output folder, each checked before anything runs, and the command as the report states it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["DRAWS", "reference_calibration_main"]

DRAWS = 20
"""The commands' default number of draws."""

Run = Callable[[tuple[str, ...], int, int, str, Path], str]
"""``run(scenarios, seed, draws, command, out) -> markdown``: calibrate, write into ``out``, report."""


def reference_calibration_main(
    prog: str, description: str, argv: list[str] | None, draws_help: str, out_help: str, run: Run
) -> int:
    """Parse and check ``argv`` for ``prog``, then ``run`` and print its report; exit code 0, or 2 with
    one line for bad input."""
    p = argparse.ArgumentParser(prog=prog, description=description)
    p.add_argument(
        "--scenario", nargs="+", default=None, help="built-in names or .toml files (default: the paper's three)"
    )
    p.add_argument(
        "--seed", type=int, default=CALIBRATION_SEED, help="the calibration seed (never the evaluation seed)"
    )
    p.add_argument("--draws", type=int, default=DRAWS, help=f"{draws_help} (default: {DRAWS})")
    p.add_argument("--out", default="results/calibration", help=out_help)
    args = p.parse_args(argv)
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.scenario.load import load_scenario

    if args.draws < 1:
        print(f"{prog}: error: --draws must be >= 1", file=sys.stderr)
        return 2
    if refuse_evaluation_seed(prog, args.seed):
        return 2
    names = tuple(args.scenario or PAPER_SCENARIOS)
    try:
        for s in names:
            load_scenario(s)
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    command = prog + ("" if args.scenario is None else " --scenario " + " ".join(names))
    command += "" if args.draws == DRAWS else f" --draws {args.draws}"
    print(run(names, args.seed, args.draws, command, Path(args.out)))
    return 0
