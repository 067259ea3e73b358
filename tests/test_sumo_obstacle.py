"""The SUMO-driven obstacle (the sweep's ``obstacle_speed = "sumo"``, ``[obstacle] sumo_driven``), in real
SUMO: it drives at its start speed while its way is free and brakes for a car standing in its path; the
default obstacle (SUMO's checks off, the speed it is given) drives into the same car."""

from __future__ import annotations

import dataclasses

import pytest

from lavqa_sumo.core.config import FieldError, Range
from lavqa_sumo.risk.geometry import rectangles_distance
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.scenario.schema import ObstacleSpec
from lavqa_sumo.sim.boundary import EGO_ID, PlaceEgo, SimulationError, TrialSetup, VehicleSpawn
from lavqa_sumo.study.sweep import SweepConfig, load_scenarios

OBSTACLE_ID = "obstacle"
SPEED_MPS = 12.0
STEPS = 1000  # 10 s at 0.01 s: the obstacle reaches the standing car after about 5 s


def _drive_at_a_standing_car(simulator, sumo_driven: bool) -> tuple[float, list[float]]:
    """The right turn's network: a car held standing 70 m along the obstacle's first edge (W2C), the
    obstacle inserted 65 m behind it at 12 m/s. The closest the two footprints came [m] (<= 0: contact)
    and the obstacle's speed on every step."""
    scenario = load_scenario("right_turn")
    route = ("W2C", "C2E")
    setup = TrialSetup(
        network=scenario.network,
        routes=scenario.routes,
        seed=1,
        step_s=0.01,
        ego=VehicleSpawn(EGO_ID, scenario.ego_type.id, route, 0.0, 70.0, 0.0),
        obstacles=(
            VehicleSpawn(OBSTACLE_ID, scenario.obstacle_type.id, route, 0.0, 5.0, SPEED_MPS, sumo_driven=sumo_driven),
        ),
    )
    sim = simulator.start(setup)
    try:
        world = sim.world()
        standing = world.ego
        assert standing is not None
        closest, speeds = float("inf"), []
        for _ in range(STEPS):
            sim.command_ego(PlaceEgo(standing.x_m, standing.y_m, standing.heading_rad, 0.0))
            world = sim.step()
            (ob,) = [o for o in world.obstacles if o.vehicle_id == OBSTACLE_ID]
            assert world.ego is not None
            d = float(rectangles_distance(world.ego.pose, world.ego.size, ob.pose, ob.size))
            closest = min(closest, d)
            speeds.append(ob.speed_mps)
    finally:
        sim.close()
    return closest, speeds


def test_the_sumo_driven_obstacle_brakes_for_a_car_in_its_path_and_the_default_one_does_not(simulator):
    closest, speeds = _drive_at_a_standing_car(simulator, sumo_driven=True)
    assert speeds[100] == pytest.approx(SPEED_MPS, abs=1e-6)  # free: its start speed
    assert max(speeds) <= SPEED_MPS + 1e-6  # never faster than it
    # slowed to a crawl behind the car, keeping about its type's minGap (2 m), never touching it
    assert closest > 1.0 and speeds[-1] < 0.5
    closest, speeds = _drive_at_a_standing_car(simulator, sumo_driven=False)
    assert closest <= 0.0  # drove into it
    assert min(speeds[: STEPS // 2]) == pytest.approx(SPEED_MPS, abs=1e-6)  # holding its speed till then


def test_the_sweeps_sumo_obstacle_is_sumo_driven_without_a_driver_model():
    (sumo,) = load_scenarios(SweepConfig(scenarios=("right_turn",), obstacle_speed="sumo"))
    (variable,) = load_scenarios(SweepConfig(scenarios=("right_turn",)))
    assert sumo.spec.obstacle.sumo_driven and sumo.spec.obstacle.accel_sd_mps2 == 0.0
    assert not variable.spec.obstacle.sumo_driven and variable.spec.obstacle.accel_sd_mps2 > 0.0
    assert dataclasses.replace(sumo.spec.obstacle, sumo_driven=False, accel_sd_mps2=0.3) == variable.spec.obstacle


def test_a_sumo_driven_obstacle_with_a_driver_model_is_refused():
    with pytest.raises(FieldError, match="accel_sd_mps2 = 0"):
        ObstacleSpec(sumo_driven=True, speed_mps=Range(10.0, 10.0))
    with pytest.raises(FieldError, match='"sumo", got .scripted.'):
        SweepConfig(obstacle_speed="scripted")


def test_the_kinematic_stand_in_refuses_an_obstacle_sumo_is_to_drive():
    from lavqa_sumo.sim.kinematic import KinematicSimulator

    spawn = VehicleSpawn(OBSTACLE_ID, "obstacle", ("A",), 0.0, 50.0, 10.0, sumo_driven=True)
    setup = TrialSetup("n.net.xml", "r.rou.xml", 1, 0.01, VehicleSpawn(EGO_ID, "ego", ("A",), 0.0, 0.0, 10.0), (spawn,))
    with pytest.raises(SimulationError, match="no car-following model"):
        KinematicSimulator().start(setup)


def test_the_sumo_driven_obstacle_stops_for_a_car_standing_inside_the_junction_in_its_path(simulator):
    """The left turn: the ego held where its reference stands 0.6 s after its footprint enters the obstacle's
    lane (inside the junction, across the obstacle's path); the obstacle from 5 m along its route at 12 m/s."""
    from lavqa_sumo.study.reference import reference_for

    scenario = load_scenario("left_turn")
    ref = reference_for(simulator, scenario, 7.0, 17.0)
    x, y, h = ref.pose[ref.conflict_step + 60]
    result = {}
    for sumo_driven in (True, False):
        setup = TrialSetup(
            network=scenario.network,
            routes=scenario.routes,
            seed=1,
            step_s=0.01,
            ego=VehicleSpawn(EGO_ID, scenario.ego_type.id, scenario.ego_edges, 0.0, 7.0, 0.0),
            obstacles=(
                VehicleSpawn(
                    OBSTACLE_ID,
                    scenario.obstacle_type.id,
                    scenario.obstacle_edges,
                    0.0,
                    5.0,
                    SPEED_MPS,
                    sumo_driven=sumo_driven,
                ),
            ),
        )
        sim = simulator.start(setup)
        closest, slowest, edges = float("inf"), SPEED_MPS, set()
        try:
            for _ in range(1200):
                sim.command_ego(PlaceEgo(x, y, h, 0.0))
                world = sim.step()
                assert world.ego is not None
                edges.add(world.ego.edge_id)
                for ob in world.obstacles:
                    closest = min(closest, float(rectangles_distance(world.ego.pose, world.ego.size, ob.pose, ob.size)))
                    slowest = min(slowest, ob.speed_mps)
        finally:
            sim.close()
        assert all(e.startswith(":") for e in edges)  # the ego stands inside the junction
        result[sumo_driven] = closest, slowest
    assert result[True][0] > 1.0 and result[True][1] < 0.01  # stopped short of it
    assert result[False][0] <= 0.0 and result[False][1] == pytest.approx(SPEED_MPS, abs=1e-6)
