"""Sense: the world as the ego's sensors see it at one step.

:class:`Sense` reads the simulator's :class:`~lavqa_sumo.sim.boundary.World`, picks out the ego and the
designated obstacle, and draws the noisy observations (:func:`lavqa_sumo.risk.tracking.observe`,
``z = (x, y, heading, speed)``) of the road users the trackers follow: the designated obstacle on its
own noise stream of the trial's seed, every other road user within ``perception.range_m`` of the ego on
a stream of its own (seeded by the trial and its SUMO id), so the obstacle's observations are the same
with or without background traffic.
"""

from __future__ import annotations

import math
import zlib
from typing import NamedTuple

import numpy as np

from lavqa_sumo.risk.tracking import NormalStream, observe_with
from lavqa_sumo.sim.boundary import EGO_ID, SimulationError, VehicleState, World

__all__ = ["OBSTACLE_ID", "Sense", "Sensed"]

OBSTACLE_ID = "obstacle"
"""The SUMO id of the designated obstacle: the road user the ego's question is about."""

OBSTACLE_STREAM = 1
"""The designated obstacle's observation noise: stream ``[seed, 1]`` of the trial's seed."""
OTHERS_STREAM = 3
"""Every other road user's observation noise: stream ``[seed, 3, crc32(id)]``."""


class Sensed(NamedTuple):
    """What the ego senses at step ``k``."""

    k: int
    ego: VehicleState
    """The ego as SUMO has it (the truth)."""
    obstacle: VehicleState | None
    """The designated obstacle (the truth), None while it is not in the network."""
    users: tuple[VehicleState, ...]
    """Every road user but the ego, the designated obstacle included (the truth)."""
    collisions: tuple
    """SUMO's collision reports at this step that involve the ego."""
    z_obstacle: np.ndarray | None
    """The designated obstacle's noisy observation (None when not observed)."""
    z_others: tuple[tuple[VehicleState, np.ndarray], ...]
    """``(user, z)`` of every other road user within sensor range (empty when not observed)."""


class Sense:
    """Reads the world each step; observes the designated obstacle when ``observe_obstacle`` and the
    other road users in range when ``observe_others``."""

    def __init__(self, seed: int, perception, observe_obstacle: bool, observe_others: bool):
        self.seed = int(seed)
        self.perception = perception
        self.observe_obstacle = bool(observe_obstacle)
        self.observe_others = bool(observe_others)
        self._obstacle_rng = NormalStream(np.random.default_rng(np.random.SeedSequence([self.seed, OBSTACLE_STREAM])))
        self._rngs: dict[str, NormalStream] = {}

    def step(self, k: int, world: World) -> Sensed:
        """What the ego senses at integer step ``k``; a :class:`SimulationError` once the ego has left."""
        ego = world.ego
        if ego is None:
            raise SimulationError(f"step {k}: the ego is no longer in the simulation")
        users = world.obstacles
        obs = None
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                obs = u
                break
        z_obs = None
        if self.observe_obstacle and obs is not None:
            z_obs = observe_with(
                obs.x_m, obs.y_m, obs.heading_rad, obs.speed_mps, self.perception, *self._obstacle_rng.next4()
            )
        z_others: tuple = ()
        if self.observe_others:
            z_others = tuple(self._observe_others(ego, users))
        hits = tuple(c for c in world.collisions if EGO_ID in (c.collider, c.victim)) if world.collisions else ()
        return Sensed(k, ego, obs, users, hits, z_obs, z_others)

    def _observe_others(self, ego: VehicleState, users) -> list:
        """``(user, z)`` of every other road user in range: each one's 4 normals from its own stream, the
        observations computed for all of them at once (:func:`~lavqa_sumo.risk.tracking.observe_with`'s
        arithmetic, elementwise: the same bits), each ``z`` a row of one array."""
        range_m, perception = self.perception.range_m, self.perception
        bounded = math.isfinite(range_m)  # an unlimited range (the default) needs no distance
        ex, ey = ego.x_m, ego.y_m
        seen, rows = [], []
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                continue
            if bounded:
                dx, dy = u.x_m - ex, u.y_m - ey
                # hypot >= each leg, so a leg beyond the range decides without it
                if abs(dx) > range_m or abs(dy) > range_m or np.hypot(dx, dy) > range_m:
                    continue
            rng = self._rngs.get(u.vehicle_id)
            if rng is None:
                key = [self.seed, OTHERS_STREAM, zlib.crc32(u.vehicle_id.encode("utf-8"))]
                rng = self._rngs[u.vehicle_id] = NormalStream(np.random.default_rng(np.random.SeedSequence(key)))
            seen.append(u)
            rows.append((u.x_m, u.y_m, u.heading_rad, u.speed_mps, *rng.next4()))
        if len(seen) < 4:
            return [(u, observe_with(*r[:4], perception, *r[4:])) for u, r in zip(seen, rows)]
        t = np.array(rows)  # (N, 8): the truth, then the normals
        z = np.empty((len(seen), 4))
        z[:, 0] = t[:, 0] + perception.position_sd_m * t[:, 4]
        z[:, 1] = t[:, 1] + perception.position_sd_m * t[:, 5]
        z[:, 2] = (t[:, 2] + perception.heading_sd_rad * t[:, 6] + math.pi) % (2 * math.pi) - math.pi
        z[:, 3] = t[:, 3] + perception.speed_sd_mps * t[:, 7]
        return list(zip(seen, z))
