"""Recording the ego's reference trajectory: the scenario run in the simulator without its obstacle.

The paper (Section "Experimental Setup"): "The reference trajectory of the ego-vehicle is collected by
running the full simulation without the obstacle vehicle." SUMO drives the ego on its route and every
step's pose and speed are recorded; :func:`reference_for` caches one recording per start condition.

With the engineer's demand (``[traffic]``) the reference is recorded without it too: the ego's plan is
its free-flow path, deterministic in its start condition. The signals do run as in the trial (the
scenario's additional files and the same warm-up), so the ego meets the same signal phase.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.geometry import first_corridor_overlap
from lavqa_sumo.scenario.load import Scenario
from lavqa_sumo.sim.boundary import EGO_ID, STEP_S, ChangeLane, SimulationError, Simulator, TrialSetup, VehicleSpawn
from lavqa_sumo.sim.network import junction_lanes, route_corridor

__all__ = [
    "record_reference",
    "reference_for",
    "turn_lane_speeds",
    "MAX_REFERENCE_S",
    "FootprintConflict",
    "footprint_conflict",
]

MAX_REFERENCE_S = 300.0
"""Longest reference recorded before giving up on reaching the maneuver [s]."""
_REFERENCE_CACHE: "OrderedDict[tuple, ReferenceTrajectory]" = OrderedDict()
_REFERENCE_CACHE_SIZE = 64


def turn_lane_speeds(scenario: Scenario) -> tuple[tuple[str, float], ...]:
    """``[maneuver] turn_speed_mps`` as the lanes whose limit it sets: the ego's internal lanes through
    the turn's junction (:func:`lavqa_sumo.sim.network.junction_lanes`); empty without it."""
    v = scenario.spec.maneuver.turn_speed_mps
    if v is None or scenario.turn_junction is None:
        return ()
    lanes = junction_lanes(scenario.network, scenario.ego_edges, scenario.turn_junction)
    return tuple((lane, float(v)) for lane in lanes)


def record_reference(
    simulator: Simulator,
    scenario: Scenario,
    ego_depart_pos_m: float,
    ego_depart_speed_mps: float,
    step_s: float,
    warmup_cache: Path | None = None,
) -> ReferenceTrajectory:
    """Run ``scenario`` without its obstacle and record the ego's trajectory.

    The recording ends ``maneuver.post_maneuver_s`` after the maneuver ends (or when the ego leaves the
    network, if that is earlier and the maneuver has ended). ``warmup_cache``: a folder of saved warm-up
    states (``TrialSetup.warmup_cache``; the reference's warm-up has signals only, seed 0).
    """
    m = scenario.spec.maneuver
    setup = TrialSetup(
        network=scenario.network,
        routes=scenario.routes,
        seed=0,
        step_s=step_s,
        ego=VehicleSpawn(
            EGO_ID,
            scenario.ego_type.id,
            scenario.ego_edges,
            0.0,
            ego_depart_pos_m,
            ego_depart_speed_mps,
            depart_lane=scenario.spec.ego.depart_lane,
        ),
        obstacles=(),
        # the signals run as in the trial (the engineer's programs, the same warm-up), the demand does not
        additional=tuple(scenario.traffic_additional),
        warmup_s=scenario.spec.traffic.warmup_s,
        warmup_cache=warmup_cache,
        ego_autopilot=True,
        lane_speeds_mps=turn_lane_speeds(scenario),
        lane_change_duration_s=m.duration_s,
        ego_strategic_lane_changes=m.kind == "turn",  # a lane change maneuver is commanded
    )
    turn_prefix = f":{scenario.turn_junction}_" if scenario.turn_junction is not None else ":"
    change_at_m = m.pos_m if m.pos_m is not None else 0.0  # lane_change: pos_m is required
    post_steps = int(round(m.post_maneuver_s / step_s))
    lc_steps = int(round(m.duration_s / step_s))
    max_steps = int(round(MAX_REFERENCE_S / step_s))
    rows = []
    start = end = None
    sim = simulator.start(setup)
    try:
        world = sim.world()
        for k in range(max_steps):
            ego = world.ego
            if ego is None:
                break
            rows.append((ego.x_m, ego.y_m, ego.heading_rad, ego.speed_mps))
            if m.kind == "lane_change":
                if start is None and ego.edge_id == m.edge and ego.lane_pos_m >= change_at_m:
                    start, end = k, k + lc_steps
                    sim.command_ego(ChangeLane(m.lane_offset))
            else:
                # the maneuver: the ego's time on the internal lanes of the junction where it turns
                on_turn = ego.edge_id.startswith(turn_prefix)
                if start is None and on_turn:
                    start = k
                elif start is not None and end is None and not on_turn:
                    end = k
            if end is not None and k >= end + post_steps:
                break
            world = sim.step()
    finally:
        sim.close()
    if start is None or end is None or len(rows) <= end:
        where = f"edge {m.edge!r} pos {m.pos_m}" if m.kind == "lane_change" else f"junction {scenario.turn_junction!r}"
        raise SimulationError(
            f"{scenario.source}: the ego never completed its maneuver at {where} "
            f"(recorded {len(rows) * step_s:.1f} s without the obstacle)"
        )
    a = np.asarray(rows, dtype=float)
    pose = a[:, :3].copy()
    pose[:, 2] = np.unwrap(pose[:, 2])
    # arc length from the speeds, as SUMO integrates (Euler: s[k+1] = s[k] + v[k+1] * dt); SUMO's own
    # odometer is not usable here, it jumps when the ego moves onto an opposite-direction lane
    s = np.concatenate([[0.0], np.cumsum(a[1:, 3] * step_s)])
    ref = ReferenceTrajectory(step_s, pose, a[:, 3].copy(), s, start, end)
    if not Path(scenario.network).is_file():  # a stand-in simulator's scenario without a network
        return ref
    zone = footprint_conflict(ref, scenario)
    if zone is None:
        raise SimulationError(
            f"{scenario.source}: the ego's reference never enters the obstacle's lanes: no conflict can "
            "arise (check the routes, or maneuver.junction)"
        )
    return dataclasses.replace(ref, conflict_step=zone.step)


def reference_for(
    simulator: Simulator,
    scenario: Scenario,
    ego_depart_pos_m: float,
    ego_depart_speed_mps: float,
    step_s: float = STEP_S,
    warmup_cache: Path | None = None,
) -> ReferenceTrajectory:
    """The reference for a scenario and ego start condition, recorded once per process and cached
    (``warmup_cache`` is not part of the key: a saved warm-up gives the same recording)."""
    key = (str(scenario.source), scenario.spec, ego_depart_pos_m, ego_depart_speed_mps, step_s)
    ref = _REFERENCE_CACHE.get(key)
    if ref is None:
        ref = record_reference(simulator, scenario, ego_depart_pos_m, ego_depart_speed_mps, step_s, warmup_cache)
        _REFERENCE_CACHE[key] = ref
        while len(_REFERENCE_CACHE) > _REFERENCE_CACHE_SIZE:
            _REFERENCE_CACHE.popitem(last=False)
    else:
        _REFERENCE_CACHE.move_to_end(key)
    return ref


@dataclass(frozen=True)
class FootprintConflict:
    """Where the ego's footprint, swept along its reference, first overlaps the obstacle's lane corridor
    (the lanes of the obstacle's route and the internal lanes between them, each as wide as its lane)."""

    step: int
    """The reference step of the first overlap."""
    s_m: float
    """Its arc length on the reference [m]."""
    time_s: float
    """Its time on the reference [s]."""


def footprint_conflict(reference: ReferenceTrajectory, scenario: Scenario) -> FootprintConflict | None:
    """The :class:`FootprintConflict` of a reference (None if the ego never enters the obstacle's
    corridor): the conflict zone. :func:`record_reference` stores it on the reference
    (``ReferenceTrajectory.conflict_step``), where the ``stop_line`` yield, the look-ahead analysis,
    the figures and ``describe`` read it."""
    size = (scenario.ego_type.length_m, scenario.ego_type.width_m)
    k = first_corridor_overlap(
        reference.pose, size, route_corridor(scenario.network, scenario.obstacle_edges, scenario.obstacle_type.vclass)
    )
    if k is None:
        return None
    return FootprintConflict(k, float(reference.s_m[k]), k * reference.step_s)
