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
"""

from __future__ import annotations

import argparse
import sys

from lavqa_sumo.core.config import InputError
from lavqa_sumo.study.gap_calibration import candidate_order, gap_trials, meets_criterion

__all__ = ["main"]

PROG = "python -m lavqa_sumo.calibrate_gaps"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="+", help="built-in names or scenario files")
    p.add_argument("--seed", type=int, default=777, help="the calibration seed (never the evaluation seed)")
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--centres-s", nargs="+", type=float, default=[0.0, -0.25, 0.25, -0.5, 0.5, -1.0, 1.0])
    p.add_argument("--half-widths-s", nargs="+", type=float, default=[0.5, 0.25])
    args = p.parse_args(argv)
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator

    if args.trials < 1 or not all(0 < w <= 5 for w in args.half_widths_s):
        print(f"{PROG}: error: --trials must be >= 1 and each --half-widths-s in (0, 5]", file=sys.stderr)
        return 2
    try:
        scenarios = [load_scenario(s) for s in args.scenario]
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    sim = process_simulator()
    print(f"calibration seed {args.seed}, {args.trials} proceed trials per candidate")
    print("| scenario | arrival_gap_s | collision rate | median contact after conflict zone [s] | meets |")
    print("|---|---|---:|---:|---|")
    for sc in scenarios:
        chosen = None
        for cand in candidate_order(args.centres_s, args.half_widths_s):
            try:
                rate, med = gap_trials(sim, sc, cand, args.trials, args.seed)
            except InputError as exc:
                print(f"{PROG}: {sc.name} {cand.low:g}..{cand.high:g}: {exc}", file=sys.stderr)
                continue
            ok = meets_criterion(rate, med)
            verdict = "yes" if ok else "no"
            print(f"| {sc.name} | [{cand.low:g}, {cand.high:g}] | {100 * rate:.0f}% | {med:.2f} | {verdict} |")
            if ok:
                chosen = cand
                break
        print(f"{sc.name}: chosen arrival_gap_s = " + (f"[{chosen.low:g}, {chosen.high:g}]" if chosen else "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
