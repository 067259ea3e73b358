"""``python -m lavqa_sumo.calibrate_gaps``: choose a scenario's obstacle arrival gap on a calibration seed.

The criterion, fixed before any run (docs/calibration.md): among candidate ranges
``[centre - half_width, centre + half_width]`` of ``[obstacle] arrival_gap_s``, the widest half width
first (0.5 s, then 0.25 s) and within it in order of ``|centre|`` (the conflict closest to simultaneous
arrival first), the first for which the ``proceed``
trials of the calibration seed (a) collide with the designated obstacle in 80-100% of trials and (b) make
that first contact at most 1 s (median) after the ego's front enters the obstacle's corridor (the
conflict zone). A trial whose first contact is another road user (a scenario with background demand)
counts as not colliding with the obstacle: the gap times the obstacle, not the traffic around it. Only ``proceed`` runs:
no operator result is seen, and the evaluation seed is never used. The chosen range is then written into
the scenario's TOML by hand, with the seed in a comment, and frozen.

Writes, per scenario, ``<out>/arrival_gaps_<scenario>.csv`` (every candidate tried, the chosen one
marked) and ``.md`` (the criterion, the command and the table); ``--seed 2026`` (the evaluation seed) is
refused.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.seeds import CALIBRATION_SEED, refuse_evaluation_seed
from lavqa_sumo.study import gap_calibration

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_gaps"
OUT_DEFAULT = "results/calibration"
CENTRES_S = list(gap_calibration.CENTRES_S)
HALF_WIDTHS_S = list(gap_calibration.HALF_WIDTHS_S)
TRIALS = gap_calibration.TRIALS


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="+", help="built-in names or scenario files")
    p.add_argument(
        "--seed", type=int, default=CALIBRATION_SEED, help="the calibration seed (never the evaluation seed)"
    )
    p.add_argument("--trials", type=int, default=TRIALS)
    p.add_argument("--centres-s", nargs="+", type=float, default=CENTRES_S)
    p.add_argument("--half-widths-s", nargs="+", type=float, default=HALF_WIDTHS_S)
    p.add_argument("--out", default=OUT_DEFAULT, help="folder of arrival_gaps_<scenario>.csv and .md")
    args = p.parse_args(argv)
    if args.trials < 1 or not all(0 < w <= 5 for w in args.half_widths_s):
        print(f"{PROG}: error: --trials must be >= 1 and each --half-widths-s in (0, 5]", file=sys.stderr)
        return 2
    if refuse_evaluation_seed(PROG, args.seed):
        return 2
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.gap_calibration import calibrate_gap, candidate_row, write_gap_calibration

    try:
        scenarios = [load_scenario(s) for s in args.scenario]
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    sim = process_simulator()
    print(f"calibration seed {args.seed}, {args.trials} proceed trials per candidate")
    print("| scenario | arrival_gap_s | collision rate | median contact after conflict zone [s] | meets |")
    print("|---|---|---:|---:|---|")

    def show(r) -> None:
        if r.error:
            print(f"{PROG}: {r.scenario} {r.arrival_gap_low_s:g}..{r.arrival_gap_high_s:g}: {r.error}", file=sys.stderr)
            return
        print(f"| {r.scenario} {candidate_row(r)}", flush=True)

    for given, sc in zip(args.scenario, scenarios):
        rows, chosen = calibrate_gap(sim, sc, args.centres_s, args.half_widths_s, args.trials, args.seed, show)
        # the scenario as given (a built-in name, or its file), so that the command reruns this very one
        command = f"{PROG} {given} --seed {args.seed} --trials {args.trials}"
        if args.out != OUT_DEFAULT:
            command += f" --out {args.out}"
        if args.centres_s != CENTRES_S or args.half_widths_s != HALF_WIDTHS_S:
            command += " --centres-s " + " ".join(f"{c:g}" for c in args.centres_s)
            command += " --half-widths-s " + " ".join(f"{w:g}" for w in args.half_widths_s)
        write_gap_calibration(Path(args.out), rows, chosen, command)
        print(f"{sc.name}: chosen arrival_gap_s = " + (f"[{chosen.low:g}, {chosen.high:g}]" if chosen else "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
