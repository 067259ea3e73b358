"""How far ahead an operator must see to stop the ego in time: the latest feasible stop on a reference and
the look-ahead each collision of a sweep needed (``python -m lavqa_sumo.lookahead`` prints the tables)."""

from __future__ import annotations

from lavqa_sumo.ego.control import required_deceleration
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.sim.boundary import Simulator
from lavqa_sumo.study.reference import reference_for

__all__ = ["latest_feasible_stop_s", "needed_lookahead"]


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


def needed_lookahead(collisions, scenarios: dict, simulator: Simulator):
    """Per collided trial (rows of a ``trials.csv``, pandas): ``needed_s``, the collision time less the
    latest feasible stop, and ``after_entry_s``, the collision time less the maneuver's start
    (pandas DataFrame; ``scenarios``: name -> loaded scenario)."""
    import pandas as pd

    rows = []
    for _, t in collisions.iterrows():
        sc = scenarios[t["scenario"]]
        ref = reference_for(simulator, sc, float(t["ego_depart_pos_m"]), float(t["ego_depart_speed_mps"]))
        t_last = latest_feasible_stop_s(ref, sc.ego_type.emergency_decel_mps2)
        rows.append(
            {
                "scenario": sc.name,
                "needed_s": float(t["collision_time_s"]) - t_last,
                "after_entry_s": float(t["collision_time_s"]) - ref.maneuver_start_s,
            }
        )
    return pd.DataFrame(rows)
