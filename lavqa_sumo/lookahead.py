"""``python -m lavqa_sumo.lookahead``: how far ahead an operator must see to stop the ego in time.

For every trial of ``--trials`` (a ``trials.csv``) in which the ego, always proceeding, collided: the
latest moment ``t_last`` at which a stop before the conflict area is still feasible (the last step of
the ego's reference at which :func:`lavqa_sumo.ego.control.required_deceleration` to the conflict is within
its vehicle type's emergency deceleration, the planner's own check), and the look-ahead the yield
needed, ``t_collision - t_last``. An answer takes effect at ``t + tau`` and LICP at ``t`` sees collisions
up to ``t + tau + horizon``; so a yield that takes effect by ``t_last`` can only have been prompted by
the risk if ``horizon >= t_collision - t_last``. The table shows, per scenario, how many collisions each
horizon can see coming: an upper bound on what any operator method can prevent with it. A second
table splits it by method: LAVQA's perceived risk at ``t`` covers ``[t + tau, t + tau + horizon]``, so
it can see what needs at most the horizon; the baseline's covers ``[t, t + horizon]`` while its answer
too takes effect at ``t + tau``, so it sees only what needs at most ``horizon - tau``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.study.lookahead import needed_lookahead

__all__ = ["main", "brake_table"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.lookahead", description=__doc__.splitlines()[0])
    p.add_argument("--trials", default="results/trials.csv", help="a sweep's trials.csv (default: results/)")
    p.add_argument("--horizons-s", nargs="+", type=float, default=[0.4, 1.0, 2.0, 4.0])
    p.add_argument(
        "--latency-ms",
        nargs="+",
        type=float,
        default=[200.0, 300.0, 400.0],
        help="for the second table: the latencies of the baseline's extra tau",
    )
    args = p.parse_args(argv)
    prog = "python -m lavqa_sumo.lookahead"
    import pandas as pd

    from lavqa_sumo.scenario.load import load_scenario

    try:
        path = Path(args.trials)
        if not path.is_file():
            raise InputError(f"{path}: file not found")
        trials = pd.read_csv(path)
        need = {"scenario", "method", "collided", "collision_time_s", "ego_depart_pos_m", "ego_depart_speed_mps"}
        missing = sorted(need - set(trials.columns))
        if missing:
            raise InputError(f"{path}: {missing[0]}: column missing (not a sweep's trials.csv)")
        hit = trials[(trials["method"] == "proceed") & trials["collided"].astype(bool)]
        hit = hit.drop_duplicates(["scenario", "trial"])
        if hit.empty:
            raise InputError(f"{path}: no proceed trial with a collision")
        scenarios = {n: load_scenario(n) for n in hit["scenario"].unique()}
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    from lavqa_sumo.sim.sumo import process_simulator

    df = needed_lookahead(hit, scenarios, process_simulator())
    print(
        f"look-ahead a yield needed, per collision of `proceed` in {path} (t_collision - latest feasible stop; seconds)"
    )
    head = "| scenario | collisions | collision after conflict entry (median) | look-ahead needed: min / median / max |"
    head += "".join(f" seen with horizon {h:g} s |" for h in args.horizons_s)
    print(head)
    print("|---|---:|---:|---:|" + "---:|" * len(args.horizons_s))
    for sc, g in df.groupby("scenario", sort=False):
        n = len(g)
        seen = "".join(
            f" {int((g['needed_s'] <= h).sum())} ({100 * (g['needed_s'] <= h).mean():.0f}%) |" for h in args.horizons_s
        )
        print(
            f"| {sc} | {n} | {np.median(g['after_entry_s']):.2f} s | {g['needed_s'].min():.2f} / "
            f"{np.median(g['needed_s']):.2f} / {g['needed_s'].max():.2f} s |{seen}"
        )
    # LAVQA's risk at t covers [t + tau, t + tau + H]: it sees what needs <= H. The baseline's covers
    # [t, t + H] while its answer also takes effect at t + tau: it sees what needs <= H - tau.
    print()
    print(
        "collisions whose yield could be prompted in time: LAVQA (look-ahead needed <= horizon) / "
        "baseline (<= horizon - tau)"
    )
    print("| scenario | horizon [s] | " + " | ".join(f"tau {t:g} ms" for t in args.latency_ms) + " |")
    print("|---|---:|" + "---:|" * len(args.latency_ms))
    for sc, g in df.groupby("scenario", sort=False):
        for h in args.horizons_s:
            cells = [
                f"{int((g['needed_s'] <= h).sum())} / {int((g['needed_s'] <= h - t / 1000).sum())}"
                for t in args.latency_ms
            ]
            print(f"| {sc} | {h:g} | " + " | ".join(cells) + " |")
    if {"braked", "brake_time_s", "maneuver_start_s"} <= set(trials.columns):
        print()
        print(brake_table(trials))
    return 0


def brake_table(trials) -> str:
    """How the operators' yields came: per scenario and operator method (all latencies), the share of
    trials that braked, of those the share that braked before the maneuver started (withheld it), and in
    the braked trials that still collided the median time from the brake to the collision."""
    ops = trials[trials["method"] != "proceed"]
    lines = [
        "the operators' yields (all latencies): braked, braked before the maneuver started, and in braked "
        "trials that still collided the time from the brake to the collision",
        "| scenario | method | trials | braked | before the maneuver | braked and collided | brake to collision "
        "(median, min-max) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for (sc, m), g in ops.groupby(["scenario", "method"], sort=False):
        b = g[g["braked"].astype(bool)]
        early = (b["brake_time_s"] < b["maneuver_start_s"]).mean() if len(b) else float("nan")
        bc = b[b["collided"].astype(bool)]
        lead = bc["collision_time_s"] - bc["brake_time_s"]
        lead_s = f"{lead.median():.2f} s ({lead.min():.2f}-{lead.max():.2f})" if len(lead) else "-"
        lines.append(
            f"| {sc} | {m} | {len(g)} | {100 * len(b) / len(g):.0f}% | {100 * early:.0f}% | {len(bc)} | {lead_s} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
