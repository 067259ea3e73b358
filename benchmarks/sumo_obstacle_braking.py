"""Whether the SUMO-driven obstacle (the sweep's ``--obstacle-speed sumo``) braked for the ego: per
scenario, the `proceed` trials of the study's seed rerun with the obstacle's true speed recorded on every
step, split by whether they collided.

    python benchmarks/sumo_obstacle_braking.py [--trials 100] [--seed 2026] [--out FILE]

A trial counts as braked when the obstacle's speed fell more than 0.5 m/s below its start speed before
the contact (or before the trial's end, where none came). Prints a Markdown table (and writes it to
``--out``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

BRAKED_MPS = 0.5
"""A drop below the start speed larger than this counts as braking [m/s]."""


def rows(trials: int, seed: int) -> list[dict]:
    import numpy as np

    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.sweep import SweepConfig, load_scenarios
    from lavqa_sumo.study.trial import STEP_S, TrialConfig, run_trial, trial_seed

    out = []
    for sc in load_scenarios(SweepConfig(obstacle_speed="sumo")):
        drops: dict[bool, list[float]] = {True: [], False: []}
        for i in range(trials):
            r = run_trial(process_simulator(), sc, TrialConfig("proceed", 0.0, i, trial_seed(seed, sc.name, i)))
            collided = bool(r.row["collided"])
            pose = r.obstacle_pose
            end = int(round(r.row["collision_time_s"] / STEP_S)) if collided else len(pose)
            # its true speed from its centre's step-to-step displacement (SUMO's Euler update)
            v = np.hypot(*np.diff(pose[:end, :2], axis=0).T) / STEP_S
            v = v[np.isfinite(v)]
            drops[collided].append(float(r.start.obstacle_speed_mps - v.min()) if len(v) else 0.0)
        for collided in (True, False):
            d = sorted(drops[collided])
            out.append(
                {
                    "scenario": sc.name,
                    "trials": "collided" if collided else "no collision",
                    "n": len(d),
                    "braked": sum(x > BRAKED_MPS for x in d),
                    "median drop [m/s]": f"{d[len(d) // 2]:.2f}" if d else "-",
                    "max drop [m/s]": f"{d[-1]:.2f}" if d else "-",
                }
            )
    return out


def markdown(table: list[dict], trials: int, seed: int) -> str:
    head = list(table[0])
    lines = [
        f"`proceed` with the SUMO-driven obstacle, seed {seed}, {trials} trials per scenario "
        f"(`python benchmarks/sumo_obstacle_braking.py --trials {trials} --seed {seed}`): the obstacle's "
        f"speed drop below its start speed before the contact (or the trial's end); braked: a drop over "
        f"{BRAKED_MPS} m/s.",
        "",
        "| " + " | ".join(head) + " |",
        "|---|---|" + "---:|" * (len(head) - 2),
    ]
    lines += ["| " + " | ".join(str(r[k]) for k in head) + " |" for r in table]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=100)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    text = markdown(rows(args.trials, args.seed), args.trials, args.seed)
    print(text)
    if args.out:
        args.out.write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
