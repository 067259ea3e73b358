"""Obstacle timing set in time: the start position and time that make the obstacle's front reach the
conflict zone ``arrival_gap_s`` after the ego's front would, on the ego's reference.

The conflict zone is where the ego's swept footprint meets the obstacle's lanes; the ego enters it at
:func:`~lavqa_sumo.study.reference.footprint_conflict`. Where in the zone the two meet is the *contact
point* (:func:`contact_point`): the first pose of the ego's reference, from its entry into the zone on,
that the obstacle's footprint, driving along its route path (from the lane it is inserted on), can
overlap, and the obstacle's front position (arc length on its route) at which it first does. This
holds for a crossing (the obstacle meets the ego where the ego enters its lane) and for a head-on
merge (the obstacle, coming from ahead, meets the ego where it first reaches into its lane, not at the
far end of the ego's path). At the obstacle's start speed ``v`` its front must then start
``v (t_contact + gap)`` before that point; where that lies before the start of its route, it starts at
the route's start, later (:func:`arrival_start`). With the driver model (a varying speed) the gap is
the one the obstacle would have at its start speed; with a scripted acceleration
(``ObstacleSpec.accel_mps2``) the distance is the one its ramp drives in that time.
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
from lavqa_sumo.study.obstacle import ramp_distance_m, ramp_time_s
from lavqa_sumo.study.reference import footprint_conflict

__all__ = ["ARRIVAL_STEP_M", "contact_point", "obstacle_conflict_s_m", "arrival_start"]

ARRIVAL_STEP_M = 0.05
"""Resolution of the obstacle's conflict point along its route [m] (0.004 s at 12 m/s)."""


def _first_contact(path, obstacle_size, ego_poses, ego_size, first_step: int) -> tuple[int, float] | None:
    """``(k, s)``: the first ego pose ``k >= first_step`` that the obstacle's footprint (centred half its
    length behind the front, heading along the path) overlaps at some front arc length on ``path``, and
    the smallest such arc length ``s``."""
    length, width = obstacle_size
    reach = 0.5 * (np.hypot(*ego_size) + np.hypot(length, width))
    fronts = np.arange(0.0, path.length_m + ARRIVAL_STEP_M, ARRIVAL_STEP_M)
    xy, heading = path.at(fronts - 0.5 * length)
    for lo in range(first_step, len(ego_poses), 25):
        chunk = ego_poses[lo : lo + 25]
        near = np.hypot(chunk[:, None, 0] - xy[None, :, 0], chunk[:, None, 1] - xy[None, :, 1]) <= reach
        rows, cols = np.nonzero(near)  # rows: ego poses of the chunk, cols: obstacle fronts
        if rows.size == 0:
            continue
        obs = np.column_stack([xy[cols], heading[cols]])
        hit = rectangles_overlap(obs, (length, width), chunk[rows], ego_size)
        if hit.any():
            k = int(rows[hit].min())
            return lo + k, float(fronts[cols[hit & (rows == k)].min()])
    return None


@lru_cache(maxsize=64)
def _contact(
    network: str,
    edges: tuple,
    lane: tuple[str, str],
    obstacle_size: tuple,
    ego_size: tuple,
    poses_key: bytes,
    first_step: int,
) -> tuple[int, float] | None:
    poses = np.frombuffer(poses_key, dtype=float).reshape(-1, 3)
    return _first_contact(route_path(network, edges, *lane), obstacle_size, poses, ego_size, first_step)


def contact_point(scenario: Scenario, reference: ReferenceTrajectory) -> tuple[int, float] | None:
    """``(step, s_m)``: the reference step of the ego's contact point in the conflict zone, and the
    obstacle's front arc length along its route (from the start of its first lane) when its footprint
    first overlaps the ego's footprint there (None if their paths never meet)."""
    # the zone's entry, found once when the reference was recorded (else: a reference of one's own)
    entry = reference.conflict_step
    if entry is None:
        zone = footprint_conflict(reference, scenario)
        if zone is None:
            return None
        entry = zone.step
    ot, et = scenario.obstacle_type, scenario.ego_type
    poses = np.ascontiguousarray(reference.pose, dtype=float)
    return _contact(
        str(scenario.network),
        tuple(scenario.obstacle_edges),
        (scenario.spec.obstacle.depart_lane, ot.vclass),  # the lane it is inserted on, and its class
        (ot.length_m, ot.width_m),
        (et.length_m, et.width_m),
        poses.tobytes(),
        entry,
    )


def obstacle_conflict_s_m(scenario: Scenario, reference: ReferenceTrajectory) -> float | None:
    """The obstacle's front arc length at the contact point (:func:`contact_point`) [m]."""
    c = contact_point(scenario, reference)
    return None if c is None else c[1]


def arrival_start(scenario: Scenario, reference: ReferenceTrajectory, start: StartConditions) -> StartConditions:
    """``start`` with the obstacle's depart position and time derived from its arrival gap (unchanged
    without one). An :class:`InputError` where the gap cannot be met on the obstacle's route."""
    gap = start.obstacle_arrival_gap_s
    if gap is None:
        return start
    where = f"{scenario.source}: obstacle.arrival_gap_s"
    contact = contact_point(scenario, reference)
    if contact is None:
        raise InputError(
            f"{where}: the ego's reference never meets the obstacle's route, so there is no conflict zone to arrive at"
        )
    k_contact, s_conflict = contact
    v = start.obstacle_speed_mps
    arrive_s = k_contact * reference.step_s + gap  # when the obstacle's front is to reach the contact point
    if arrive_s < 0:
        raise InputError(
            f"{where}: {gap:g} s would have the obstacle reach the conflict zone {-arrive_s:.2f} s "
            "before the trial starts"
        )
    a = scenario.spec.obstacle.accel_mps2
    if a > 0:  # scripted from insertion on: a constant acceleration up to its speed limit
        top = scenario.obstacle_speed_limit_mps()
        pos = s_conflict - ramp_distance_m(v, a, top, arrive_s)
        depart = 0.0
        if pos < 0:  # from the route's start, later: it drives s_conflict in the time that leaves
            depart, pos = arrive_s - ramp_time_s(v, a, top, s_conflict), 0.0
    else:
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
