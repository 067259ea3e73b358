"""Judge: collisions and near misses, on the true footprints.

Every step, :class:`Judge` compares the ego's footprint (an oriented rectangle from SUMO's pose and the
vehicle type's size) with every other road user's but the designated obstacle's (background vehicles,
cyclists, pedestrians; a distance prefilter first) and keeps SUMO's own collision reports. At the end of
the trial :meth:`Judge.verdict` judges the designated obstacle on the whole recorded series at once
(:func:`lavqa_sumo.risk.geometry.footprint_series`) and gives the collision columns of the trial's row.
"""

from __future__ import annotations

import json

import numpy as np

from lavqa_sumo.risk.geometry import footprint_series
from lavqa_sumo.study.stages.sense import OBSTACLE_ID, Sensed

__all__ = ["Judge", "NEAR_MISS_M", "OtherRoadUsers"]

NEAR_MISS_M = 1.0
"""A road user whose footprint came within this distance of the ego's without touching it is a near miss [m]."""


class OtherRoadUsers:
    """The collision judge for every road user other than the designated obstacle (background vehicles,
    cyclists, pedestrians): their footprints against the ego's each step, with a distance prefilter."""

    def __init__(self, ego_size) -> None:
        self.ego_size = tuple(ego_size)
        self._reach_m = 0.5 * float(np.hypot(*self.ego_size))
        self._half_diagonals: dict[tuple, float] = {}
        """A road user's size -> half its diagonal [m]."""
        self.first_contact_step: int | None = None
        self.first_contact_id = ""
        self.first_contact_class = ""
        self.closest: dict[str, tuple[float, str]] = {}
        """Road user id -> (its closest footprint distance to the ego [m], its class)."""

    def observe(self, step: int, ego, users) -> None:
        if ego is None:
            return
        reach, ex, ey, halves = self._reach_m, ego.x_m, ego.y_m, self._half_diagonals
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                continue
            size = u.size
            half = halves.get(size)
            if half is None:
                half = halves[size] = 0.5 * float(np.hypot(*size))
            dx, dy = u.x_m - ex, u.y_m - ey
            # the distance is at least either leg: a leg that far decides without it (the same users pass)
            if max(abs(dx), abs(dy)) - reach - half > NEAR_MISS_M:
                continue
            gap = float(np.hypot(dx, dy)) - reach - half
            if gap > NEAR_MISS_M:
                continue  # cannot touch, nor come near
            touch, dist = footprint_series(np.asarray([ego.pose]), ego.size, np.asarray([u.pose]), u.size)
            d = float(dist[0])
            if u.vehicle_id not in self.closest or d < self.closest[u.vehicle_id][0]:
                self.closest[u.vehicle_id] = (d, u.vclass)
            if self.first_contact_step is None and bool(touch[0]):
                self.first_contact_step, self.first_contact_id, self.first_contact_class = step, u.vehicle_id, u.vclass

    def near_misses(self, obstacle_distance_m, obstacle_class: str) -> dict[str, int]:
        """Road users (the obstacle included) whose footprint came within :data:`NEAR_MISS_M` of the ego's
        without touching it, by class."""
        out: dict[str, int] = {}
        d_obs = obstacle_distance_m[~np.isnan(obstacle_distance_m)]
        if d_obs.size and 0.0 < d_obs.min() <= NEAR_MISS_M:
            out[obstacle_class] = 1
        for d, cls in self.closest.values():
            if 0.0 < d <= NEAR_MISS_M:
                out[cls] = out.get(cls, 0) + 1
        return out


class Judge:
    """The collision judge of one trial; ``ego_size`` is the ego type's ``(length_m, width_m)``."""

    def __init__(self, ego_size, obstacle_class: str):
        self.others = OtherRoadUsers(ego_size)
        self.obstacle_class = obstacle_class
        self.sumo_hits: list = []
        """SUMO's collision reports that involve the ego, in order."""

    def step(self, sensed: Sensed) -> None:
        """Judges the other road users at this step and keeps SUMO's reports."""
        self.others.observe(sensed.k, sensed.ego, sensed.users)
        if sensed.collisions:
            self.sumo_hits.extend(sensed.collisions)

    def verdict(self, ego_pose, ego_size, obstacle_pose, obstacle_size, step_s: float):
        """``(overlap, distance_m, columns)``: the designated obstacle's footprint overlap and distance per
        step ((K,) each, NaN distance while it is absent) and the trial's collision columns (the first
        contact with anybody, near misses, SUMO's view)."""
        present = ~np.isnan(obstacle_pose[:, 0])
        overlap = np.zeros(len(ego_pose), dtype=bool)
        distance = np.full(len(ego_pose), np.nan)
        if present.any():
            overlap[present], distance[present] = footprint_series(
                ego_pose[present], ego_size, obstacle_pose[present], obstacle_size
            )
        hit_steps = np.flatnonzero(overlap)
        k_obstacle = int(hit_steps[0]) if hit_steps.size else None
        others = self.others
        k_other = others.first_contact_step
        if k_other is not None and (k_obstacle is None or k_other < k_obstacle):
            k_hit, hit_with, hit_class = k_other, others.first_contact_id, others.first_contact_class
        elif k_obstacle is not None:
            k_hit, hit_with, hit_class = k_obstacle, OBSTACLE_ID, self.obstacle_class
        else:
            k_hit, hit_with, hit_class = None, "", ""
        hits = self.sumo_hits
        columns = {
            "collided": k_hit is not None,
            "collision_time_s": float(k_hit * step_s) if k_hit is not None else np.nan,
            "collision_with": hit_with,
            "collision_with_class": hit_class,
            "near_misses": json.dumps(others.near_misses(distance, self.obstacle_class), sort_keys=True),
            "min_distance_m": float(np.nanmin(distance)) if present.any() else np.nan,
            "sumo_collision": bool(hits),
            "sumo_collision_time_s": float(hits[0].step * step_s) if hits else np.nan,
            "sumo_collision_type": hits[0].kind if hits else "",
        }
        return overlap, distance, columns
