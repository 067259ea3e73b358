"""How far ahead an operator must see to stop the ego in time: the latest feasible stop on a reference and
the look-ahead each collision of a sweep needed and the tables of both
(``python -m lavqa_sumo.lookahead`` prints them)."""

from __future__ import annotations

import numpy as np

from lavqa_sumo.decision.methods import yield_deceleration
from lavqa_sumo.ego.control import required_deceleration
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.sim.boundary import Simulator
from lavqa_sumo.study.reference import reference_for

__all__ = ["latest_feasible_stop_s", "needed_lookahead", "lookahead_table", "prompted_table", "brake_table"]


def latest_feasible_stop_s(reference: ReferenceTrajectory, emergency_decel_mps2: float) -> float:
    """The last time on ``reference`` at which a stop before its conflict area is still feasible [s]: the
    last step whose required deceleration to the conflict is within ``emergency_decel_mps2`` (the
    planner's own check)."""
    conflict = reference.conflict_s_m
    last = 0
    for k in range(int(round(reference.conflict_time_s / reference.step_s)) + 1):
        if (
            required_deceleration(float(reference.s_m[k]), float(reference.speed_mps[k]), conflict)
            <= emergency_decel_mps2
        ):
            last = k
    return last * reference.step_s


def yield_decel_of(scenario, yield_decel: str) -> float:
    """The deceleration [m/s^2] of a yield braking as ``yield_decel`` says (the operator's setting):
    ``"decel"``, the ego type's ``decel``; ``"emergency"``, its ``emergencyDecel``."""
    t = scenario.ego_type
    return yield_deceleration(yield_decel, t.decel_mps2, t.emergency_decel_mps2)


def needed_lookahead(collisions, scenarios: dict, simulator: Simulator, yield_decel: str = "decel"):
    """Per collided trial (rows of a ``trials.csv``, pandas): ``needed_s``, the collision time less the
    latest stop before the conflict zone that is feasible at the yield's deceleration
    (:func:`yield_decel_of`), ``after_start_s``, the collision time less the maneuver's start, and
    ``after_entry_s``, the collision time less the ego's entry into the conflict zone (the reference's
    ``conflict_time_s``) (pandas DataFrame; ``scenarios``: name -> loaded scenario)."""
    import pandas as pd

    rows = []
    for _, t in collisions.iterrows():
        sc = scenarios[t["scenario"]]
        ref = reference_for(simulator, sc, float(t["ego_depart_pos_m"]), float(t["ego_depart_speed_mps"]))
        t_last = latest_feasible_stop_s(ref, yield_decel_of(sc, yield_decel))
        rows.append(
            {
                "scenario": sc.name,
                "needed_s": float(t["collision_time_s"]) - t_last,
                "after_start_s": float(t["collision_time_s"]) - ref.maneuver_start_s,
                "after_entry_s": float(t["collision_time_s"]) - ref.conflict_time_s,
            }
        )
    return pd.DataFrame(rows)


def lookahead_table(df, source, horizons_s, decel: str = "the yield's deceleration") -> str:
    """Per scenario of :func:`needed_lookahead`'s ``df`` (from the trials file ``source``): the collisions,
    the median times from the maneuver's start and from the ego's entry into the conflict zone to the
    collision, the look-ahead needed (a stop before the zone at ``decel``), and how many of the
    collisions a horizon of each of ``horizons_s`` sees coming."""
    lines = [
        f"look-ahead a yield needed, per collision of `proceed` in {source} (t_collision - the latest stop "
        f"before the conflict zone feasible at {decel}; seconds)"
    ]
    head = (
        "| scenario | collisions | collision after the maneuver's start (median) | after conflict-zone entry "
        "(median) | look-ahead needed: min / median / max |"
    )
    head += "".join(f" seen with horizon {h:g} s |" for h in horizons_s)
    lines += [head, "|---|---:|---:|---:|---:|" + "---:|" * len(horizons_s)]
    for sc, g in df.groupby("scenario", sort=False):
        n = len(g)
        seen = "".join(
            f" {int((g['needed_s'] <= h).sum())} ({100 * (g['needed_s'] <= h).mean():.0f}%) |" for h in horizons_s
        )
        lines.append(
            f"| {sc} | {n} | {np.median(g['after_start_s']):.2f} s | {np.median(g['after_entry_s']):.2f} s | "
            f"{g['needed_s'].min():.2f} / "
            f"{np.median(g['needed_s']):.2f} / {g['needed_s'].max():.2f} s |{seen}"
        )
    return "\n".join(lines)


def prompted_table(df, horizons_s, latencies_ms) -> str:
    """Per scenario and horizon the collisions whose yield could be prompted in time: LAVQA's risk at t
    covers [t + tau, t + tau + H], so it sees what needs <= H; the baseline's covers [t, t + H] while its
    answer also takes effect at t + tau, so it sees what needs <= H - tau."""
    lines = [
        "collisions whose yield could be prompted in time: LAVQA (look-ahead needed <= horizon) / "
        "baseline (<= horizon - tau)",
        "| scenario | horizon [s] | " + " | ".join(f"tau {t:g} ms" for t in latencies_ms) + " |",
        "|---|---:|" + "---:|" * len(latencies_ms),
    ]
    for sc, g in df.groupby("scenario", sort=False):
        for h in horizons_s:
            cells = [
                f"{int((g['needed_s'] <= h).sum())} / {int((g['needed_s'] <= h - t / 1000).sum())}"
                for t in latencies_ms
            ]
            lines.append(f"| {sc} | {h:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def brake_table(trials) -> str:
    """How the operators' yields came: per scenario, operator method and latency (all latencies together
    where the table has no ``latency_ms``), the share of trials that braked, of those the share that
    braked before the maneuver started (withheld it), and in the braked trials that still collided the
    median time from the brake to the collision."""
    ops = trials[trials["method"] != "proceed"]
    by = ["scenario", "method", "latency_ms"] if "latency_ms" in ops.columns else ["scenario", "method"]
    lines = [
        "the operators' yields: braked, braked before the maneuver started, and in braked trials that still "
        "collided the time from the brake to the collision",
        "| scenario | method |" + (" tau [ms] |" if len(by) == 3 else "") + " trials | braked | before the maneuver "
        "| braked and collided | brake to collision (median, min-max) |",
        "|---|---|" + ("---:|" if len(by) == 3 else "") + "---:|---:|---:|---:|---:|",
    ]
    for key, g in ops.groupby(by, sort=False):
        sc, m = key[0], key[1]
        tau = f" {key[2]:g} |" if len(by) == 3 else ""
        b = g[g["braked"].astype(bool)]
        early = f"{100 * (b['brake_time_s'] < b['maneuver_start_s']).mean():.0f}%" if len(b) else "-"
        bc = b[b["collided"].astype(bool)]
        lead = bc["collision_time_s"] - bc["brake_time_s"]
        lead_s = f"{lead.median():.2f} s ({lead.min():.2f}-{lead.max():.2f})" if len(lead) else "-"
        lines.append(f"| {sc} | {m} |{tau} {len(g)} | {100 * len(b) / len(g):.0f}% | {early} | {len(bc)} | {lead_s} |")
    return "\n".join(lines)
