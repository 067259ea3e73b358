"""The trials' kinematics (``[sweep.kinematics]``, issue 36): both cars cruising near their limits (ours,
``"cruise"``), or both starting at rest and accelerating as under the co-author's harness's constant
throttle (``"from_rest"``).

The harness (``../shared/notes/paper-mechanics.md``): both cars spawn at rest; the ego is driven
open-loop, 500 ticks straight, 250 turning, 200 after, at throttle 0.4 (0.5 on the left turn's straight
in its latest config); the obstacle is scripted at throttle 0.4-0.53 and never reacts to the ego. What
acceleration a CARLA throttle gives is not stated; the accelerations here are our inference (a small
set, :data:`FROM_REST_OBSTACLE_ACCELS_MPS2`).

``from_rest`` turns a scenario (:func:`with_kinematics`):

* the ego departs at 0 m/s and SUMO accelerates it at its type's ``accel`` (3.0 m/s^2 in the built-in
  scenarios) up to its lanes' limits, as its reference is recorded: it starts where that brings it to
  its maneuver's start after :attr:`KinematicsSpec.straight_s` (the harness's 500 ticks, the paper's
  5 s straight, l.395-401), i.e. ``90 m - d(straight_s)`` beyond the cruise start (whose maneuver
  starts 90 m ahead, :mod:`lavqa_sumo.study.start_calibration`);
* the obstacle is inserted at :attr:`KinematicsSpec.obstacle_start_speed_mps` and scripted at
  :attr:`KinematicsSpec.obstacle_accel_mps2` up to its route's speed limit
  (``ObstacleSpec.accel_mps2``), its start still placed by the scenario's arrival gap
  (:mod:`lavqa_sumo.study.arrival`, the ramp's distance);
* the predictor keeps its constant-speed modes: that such a prediction lags an accelerating car is the
  mechanism measured, not fixed.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from lavqa_sumo.core.config import InputError, Range, check
from lavqa_sumo.scenario.schema import Scenario
from lavqa_sumo.study.obstacle import ramp_distance_m
from lavqa_sumo.study.speed_calibration import PAPER_START_DISTANCE_M, PAPER_STRAIGHT_S

__all__ = ["KINEMATICS", "FROM_REST_OBSTACLE_ACCELS_MPS2", "KinematicsSpec", "with_kinematics"]

KINEMATICS = ("cruise", "from_rest")
"""The values of :attr:`KinematicsSpec.kind`."""
FROM_REST_OBSTACLE_ACCELS_MPS2 = (1.5, 2.5)
"""The obstacle's accelerations the harness's throttles 0.4-0.53 plausibly give a CARLA car from rest
[m/s^2] (our inference: a mid-size car's full-throttle 0-100 km/h in about 8 s is 3.5 m/s^2; half throttle
gives less)."""


@dataclass(frozen=True)
class KinematicsSpec:
    """``[sweep.kinematics]``: how the two cars move (module docstring)."""

    kind: str = "cruise"
    """``"cruise"`` (the code's default: the scenarios' start ranges, both cars near their limits) or
    ``"from_rest"`` (both from rest, accelerating: the paper's study since issue 36, the perception
    criterion's choice, set in ``experiments/paper.toml``)."""
    obstacle_accel_mps2: float = 2.5
    """``from_rest``: the obstacle's scripted acceleration [m/s^2] (the criterion's choice of
    :data:`FROM_REST_OBSTACLE_ACCELS_MPS2`)."""
    obstacle_start_speed_mps: float = 0.0
    """``from_rest``: its speed at insertion [m/s]."""
    straight_s: float = PAPER_STRAIGHT_S
    """``from_rest``: how long the ego drives from rest before its maneuver starts [s]."""

    def __post_init__(self):
        check(self.kind in KINEMATICS, "kind", f"must be one of {', '.join(KINEMATICS)}, got {self.kind!r}")
        check(0 < self.obstacle_accel_mps2 <= 10, "obstacle_accel_mps2", "must be in (0, 10] m/s^2")
        check(0 <= self.obstacle_start_speed_mps <= 60, "obstacle_start_speed_mps", "must be in [0, 60] m/s")
        check(0 < self.straight_s <= 60, "straight_s", "must be in (0, 60] s")


def with_kinematics(scenario: Scenario, spec: KinematicsSpec) -> Scenario:
    """``scenario`` as ``spec`` moves its cars (unchanged for ``cruise``). An :class:`InputError` where
    the ego's start from rest would lie beyond its first edge."""
    if spec.kind == "cruise":
        return scenario
    ego, obstacle = scenario.spec.ego, scenario.spec.obstacle
    first = scenario.ego_edges[0]
    limit = min(scenario.ego_type.max_speed_mps, scenario.edge_speeds_mps.get(first, scenario.ego_type.max_speed_mps))
    covered = ramp_distance_m(0.0, scenario.ego_type.accel_mps2, limit, spec.straight_s)
    shift = PAPER_START_DISTANCE_M - covered
    pos = Range(ego.depart_pos_m.low + shift, ego.depart_pos_m.high + shift)
    length = scenario.edge_lengths_m[first]
    if pos.low < 0 or pos.high > length:
        raise InputError(
            f"{scenario.source}: kinematics from_rest: the ego would start {pos.low:.1f}-{pos.high:.1f} m along "
            f"{first!r} ({length:.1f} m long) to reach its maneuver after {spec.straight_s:g} s from rest"
        )
    v0 = float(spec.obstacle_start_speed_mps)
    new = dataclasses.replace(
        scenario.spec,
        ego=dataclasses.replace(ego, depart_pos_m=pos, depart_speed_mps=Range(0.0, 0.0)),
        obstacle=dataclasses.replace(
            obstacle,
            speed_mps=Range(v0, v0),
            accel_sd_mps2=0.0,
            sumo_driven=False,
            accel_mps2=float(spec.obstacle_accel_mps2),
        ),
    )
    return dataclasses.replace(scenario, spec=new)
