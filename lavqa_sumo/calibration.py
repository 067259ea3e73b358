"""``python -m lavqa_sumo.calibration``: the predictor's coverage and the perceived risk's lead time.

Runs ``--trials`` ``proceed`` trials per scenario (the sweep's seeds) with the EKF and LICP recorded and
writes ``OUT/coverage.csv``, ``OUT/lead_times.csv``, ``OUT/perception_check.csv`` and ``OUT/calibration.md``
(:mod:`lavqa_sumo.study.calibration`): the share of the obstacle's true future positions inside the
predicted 95% region at each horizon (target 90-98%), the lead time of the perceived risk's crossing of
lambda before the collision, and the perception check (:mod:`lavqa_sumo.study.perception_check`): when
the ground truth's risk crosses lambda relative to the maneuver's start and how late the
latency-agnostic view sees it, at 0.4 s and 2 s horizons, beside the paper's l.543-556. On the
calibration seed by default; the evaluation seed is refused. Exit code 2 on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibration"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=None, help="built-in names or scenario files (default: all three)")
    p.add_argument("--trials", type=int, default=30)
    p.add_argument(
        "--seed",
        type=int,
        default=CALIBRATION_SEED,
        help=f"the trials' seed (default: the calibration seed {CALIBRATION_SEED})",
    )
    p.add_argument("--horizons-s", nargs="+", type=float, default=[0.4, 1.0, 2.0])
    p.add_argument(
        "--kinematics",
        choices=("cruise", "from_rest"),
        default=None,
        help="both cars cruising or from rest (default: the paper's study's, experiments/paper.toml)",
    )
    p.add_argument("--out", default="results/calibration")
    args = p.parse_args(argv)
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.calibration import calibration_markdown, calibration_tables, write_calibration

    if refuse_evaluation_seed(PROG, args.seed):
        return 2
    if args.trials < 1:
        print(f"{PROG}: error: --trials: must be >= 1, got {args.trials}", file=sys.stderr)
        return 2
    if any(not (0 < h <= 10) for h in args.horizons_s):
        print(f"{PROG}: error: --horizons-s: each must be in (0, 10] s", file=sys.stderr)
        return 2
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.kinematics import with_kinematics
    from lavqa_sumo.study.sweep import sweep_config_from_file

    kinematics = sweep_config_from_file(paper_study_file()).kinematics  # the paper's study's
    if args.kinematics is not None:
        kinematics = dataclasses.replace(kinematics, kind=args.kinematics)
    try:
        scenarios = [with_kinematics(load_scenario(s), kinematics) for s in (args.scenario or PAPER_SCENARIOS)]
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    operator = OperatorSpec()
    sim = process_simulator()
    coverage, leads, seen = calibration_tables(sim, scenarios, args.trials, args.seed, args.horizons_s, operator)
    md = calibration_markdown(
        coverage, leads, operator.risk_threshold, operator.horizon_s, seen, operator.rise_threshold
    )
    settings = {
        "argv": sys.argv[1:] if argv is None else argv,
        **vars(args),
        "kinematics": dataclasses.asdict(kinematics),
    }
    write_calibration(Path(args.out), coverage, leads, md, settings, seen)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
