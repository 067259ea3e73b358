"""``python -m lavqa_sumo.calibrate_gaps``: choose a scenario's obstacle arrival gap on a calibration seed.

The criterion, fixed before any run (README, "Calibration"): among candidate ranges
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
import dataclasses
import sys

import numpy as np

from lavqa_sumo.core.config import InputError, Range

__all__ = ["main", "candidates", "meets_criterion"]

PROG = "python -m lavqa_sumo.calibrate_gaps"
COLLISION_RATE = (0.8, 1.0)
CONTACT_AFTER_ZONE_S = 1.0


def candidates(centres, half_width_s: float) -> list[Range]:
    """The candidate ranges in the order the criterion takes them (by ``|centre|``, then centre)."""
    return [Range(c - half_width_s, c + half_width_s) for c in sorted(centres, key=lambda c: (abs(c), c))]


def meets_criterion(collision_rate: float, median_contact_after_zone_s: float) -> bool:
    lo, hi = COLLISION_RATE
    return lo <= collision_rate <= hi and median_contact_after_zone_s <= CONTACT_AFTER_ZONE_S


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
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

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
        order = [c for w in sorted(args.half_widths_s, reverse=True) for c in candidates(args.centres_s, w)]
        for cand in order:
            ob = dataclasses.replace(
                sc.spec.obstacle, arrival_gap_s=cand, depart_pos_m=Range(0.0, 0.0), depart_time_s=Range(0.0, 0.0)
            )
            trial_sc = dataclasses.replace(sc, spec=dataclasses.replace(sc.spec, obstacle=ob))
            hits, after = 0, []
            for i in range(args.trials):
                try:
                    r = run_trial(
                        sim,
                        trial_sc,
                        TrialConfig(method="proceed", latency_ms=0.0, trial=i, seed=trial_seed(args.seed, sc.name, i)),
                    )
                except InputError as exc:
                    print(f"{PROG}: {sc.name} {cand.low:g}..{cand.high:g}: {exc}", file=sys.stderr)
                    break
                if r.row["collided"] and r.row["collision_with"] == "obstacle":
                    hits += 1
                    after.append(r.row["collision_time_s"] - r.reference.conflict_time_s)
            else:
                rate = hits / args.trials
                med = float(np.median(after)) if after else float("inf")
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
