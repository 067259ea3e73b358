"""Obstacle timing set in time: the start position and time that make the obstacle's front reach the
conflict zone ``arrival_gap_s`` after the ego's front would, on the ego's reference.

The conflict zone is where the ego's swept footprint meets the obstacle's lanes. The ego reaches it at
:func:`~lavqa_sumo.study.reference.footprint_conflict` (its footprint first overlaps the obstacle's
lanes); the obstacle reaches it when its footprint, driving along its route path, first overlaps a
footprint of the ego's reference (:func:`obstacle_conflict_s_m`). At the obstacle's constant speed
``v`` its front must then start ``v (t_ego + gap)`` before that point; where that lies before the
start of its route, it starts at the route's start, later (:func:`arrival_start`).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.geometry import rectangles_overlap
from lavqa_sumo.scenario.schema import Scenario, StartConditions
from lavqa_sumo.sim.network import route_path
from lavqa_sumo.study.reference import footprint_conflict

__all__ = ["ARRIVAL_STEP_M", "obstacle_conflict_s_m", "arrival_start"]

ARRIVAL_STEP_M = 0.05
"""Resolution of the obstacle's conflict point along its route [m] (0.004 s at 12 m/s)."""


def _first_front_overlap(path, obstacle_size, ego_poses, ego_size) -> float | None:
    """The smallest front arc length on ``path`` at which the obstacle's footprint (centred half its
    length behind the front, heading along the path) overlaps one of the ego's footprints."""
    length, width = obstacle_size
    reach = 0.5 * (np.hypot(*ego_size) + np.hypot(length, width))
    fronts = np.arange(0.0, path.length_m + ARRIVAL_STEP_M, ARRIVAL_STEP_M)
    for lo in range(0, fronts.size, 400):
        s = fronts[lo : lo + 400]
        xy, heading = path.at(s - 0.5 * length)
        near = np.hypot(xy[:, None, 0] - ego_poses[None, :, 0], xy[:, None, 1] - ego_poses[None, :, 1]) <= reach
        rows, cols = np.nonzero(near)
        if rows.size == 0:
            continue
        obs = np.column_stack([xy[rows], heading[rows]])
        hit = rectangles_overlap(obs, (length, width), ego_poses[cols], ego_size)
        if hit.any():
            return float(s[rows[hit].min()])
    return None


@lru_cache(maxsize=64)
def _conflict_s_m(network: str, edges: tuple, obstacle_size: tuple, ego_size: tuple, poses_key: bytes) -> float | None:
    poses = np.frombuffer(poses_key, dtype=float).reshape(-1, 3)
    return _first_front_overlap(route_path(network, edges), obstacle_size, poses, ego_size)


def obstacle_conflict_s_m(scenario: Scenario, reference: ReferenceTrajectory) -> float | None:
    """Where the obstacle's front is, along its route from the start of its first lane, when its
    footprint first overlaps the ego's swept footprint (None if their paths never meet) [m]."""
    ot, et = scenario.obstacle_type, scenario.ego_type
    poses = np.ascontiguousarray(reference.pose, dtype=float)
    return _conflict_s_m(
        str(scenario.network),
        tuple(scenario.obstacle_edges),
        (ot.length_m, ot.width_m),
        (et.length_m, et.width_m),
        poses.tobytes(),
    )


def arrival_start(scenario: Scenario, reference: ReferenceTrajectory, start: StartConditions) -> StartConditions:
    """``start`` with the obstacle's depart position and time derived from its arrival gap (unchanged
    without one). An :class:`InputError` where the gap cannot be met on the obstacle's route."""
    gap = start.obstacle_arrival_gap_s
    if gap is None:
        return start
    where = f"{scenario.source}: obstacle.arrival_gap_s"
    zone = footprint_conflict(reference, scenario)
    s_conflict = obstacle_conflict_s_m(scenario, reference)
    if zone is None or s_conflict is None:
        raise InputError(
            f"{where}: the ego's reference never meets the obstacle's route, so there is no conflict zone to arrive at"
        )
    v = start.obstacle_speed_mps
    arrive_s = zone.time_s + gap  # when the obstacle's front is to reach the zone
    if arrive_s < 0:
        raise InputError(
            f"{where}: {gap:g} s would have the obstacle reach the conflict zone {-arrive_s:.2f} s "
            "before the trial starts"
        )
    pos = s_conflict - v * arrive_s
    depart = 0.0
    if pos < 0:  # it would start before its route does: it starts at the route's start, later
        depart, pos = -pos / v, 0.0
    first = scenario.edge_lengths_m[scenario.obstacle_edges[0]]
    if pos > first:
        raise InputError(
            f"{where}: {gap:g} s would start the obstacle {pos:.1f} m along its route, beyond its "
            f"first edge {scenario.obstacle_edges[0]!r} ({first:.1f} m)"
        )
    return dataclasses.replace(start, obstacle_depart_pos_m=float(pos), obstacle_depart_time_s=float(depart))
