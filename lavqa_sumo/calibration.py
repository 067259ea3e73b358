"""``python -m lavqa_sumo.calibration``: the predictor's coverage and the perceived risk's lead time.

Runs ``--trials`` ``proceed`` trials per scenario (the sweep's seeds) with the EKF and LICP recorded and
writes ``OUT/coverage.csv``, ``OUT/lead_times.csv`` and ``OUT/calibration.md``
(:mod:`lavqa_sumo.study.calibration`): the share of the obstacle's true future positions inside the
predicted 95% region at each horizon (target 90-98%), and the lead time of the perceived risk's
crossing of lambda before the collision, beside the paper's. Exit code 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.files import atomic_write_text

__all__ = ["main", "calibration_markdown"]

PROG = "python -m lavqa_sumo.calibration"
PAPER_LEAD_S = "0.75-1.1"


def calibration_markdown(coverage, leads, lam: float, horizon_s: float) -> str:
    """The two tables: coverage per scenario and horizon, lead times per scenario and perceived tau."""
    lines = [
        "# Calibration of the prediction, and the perceived risk's lead time",
        "",
        "Share of the obstacle's true future centre inside the predicted 95% region (target 90-98%), "
        "over every 0.5 s of the `proceed` trials; median error of the nearest mode and median predicted "
        "position sd.",
        "",
        "| scenario | horizon [s] | predictions | inside 95% region | median error [m] | median sd [m] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for (sc, h), g in coverage.groupby(["scenario", "horizon_s"], sort=False):
        lines.append(
            f"| {sc} | {h:g} | {len(g)} | {100 * g['inside_95'].mean():.1f}% | "
            f"{g['nearest_mode_error_m'].median():.2f} | {g['position_sd_m'].median():.2f} |"
        )
    lines += [
        "",
        f"Lead time of the perceived risk (LICP at the operator's horizon {horizon_s:g} s) crossing "
        f"lambda = {lam:g} before the collision, over the `proceed` trials that collide (the paper's "
        f"curves: about {PAPER_LEAD_S} s before the impact). tau 0 is what the baseline perceives.",
        "",
        "| scenario | perceived tau [s] | collisions | crossed | lead time median [s] | min-max [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for (sc, tau), g in leads.groupby(["scenario", "perceived_tau_s"], sort=False):
        x = g["lead_time_s"].dropna()
        rng = f"{x.min():.2f}-{x.max():.2f}" if len(x) else "-"
        med = f"{x.median():.2f}" if len(x) else "-"
        lines.append(f"| {sc} | {tau:g} | {len(g)} | {len(x)} | {med} | {rng} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=None, help="built-in names or scenario files (default: all three)")
    p.add_argument("--trials", type=int, default=30)
    p.add_argument("--seed", type=int, default=2026, help="the sweep's seed (trials are the study's own)")
    p.add_argument("--horizons-s", nargs="+", type=float, default=[0.4, 1.0, 2.0])
    p.add_argument("--out", default="results/calibration")
    args = p.parse_args(argv)
    import pandas as pd

    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.calibration import calibration_trial, coverage_rows, lead_time_rows

    if args.trials < 1:
        print(f"{PROG}: error: --trials: must be >= 1, got {args.trials}", file=sys.stderr)
        return 2
    if any(not (0 < h <= 10) for h in args.horizons_s):
        print(f"{PROG}: error: --horizons-s: each must be in (0, 10] s", file=sys.stderr)
        return 2
    try:
        scenarios = [load_scenario(s) for s in (args.scenario or PAPER_SCENARIOS)]
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    operator = OperatorSpec()
    sim = process_simulator()
    cov_rows, lead_rows = [], []
    for sc in scenarios:
        rng = np.random.default_rng(np.random.SeedSequence([args.seed, 7]))
        for i in range(args.trials):
            r = calibration_trial(sim, sc, i, args.seed, operator)
            cov_rows += coverage_rows(sc, r, i, args.horizons_s, 0.5, rng)
            lead_rows += lead_time_rows(sc, r, i, operator)
    coverage, leads = pd.DataFrame(cov_rows), pd.DataFrame(lead_rows)
    if leads.empty:
        leads = pd.DataFrame(columns=["scenario", "trial", "perceived_tau_s", "collision_time_s", "lead_time_s"])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "coverage.csv", coverage.to_csv(index=False))
    atomic_write_text(out / "lead_times.csv", leads.to_csv(index=False))
    md = calibration_markdown(coverage, leads, operator.risk_threshold, operator.horizon_s)
    atomic_write_text(out / "calibration.md", md + "\n")
    atomic_write_text(
        out / "config.json", json.dumps({"argv": sys.argv[1:] if argv is None else argv, **vars(args)}, indent=2) + "\n"
    )
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
