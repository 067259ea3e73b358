"""Test helpers: a scenario for the kinematic stand-in (:mod:`lavqa_sumo.sim.kinematic`) and work items
for the executor's tests."""

from __future__ import annotations

from pathlib import Path

from lavqa_sumo.core.config import Range
from lavqa_sumo.scenario.load import (
    EgoSpec,
    ManeuverSpec,
    ObstacleSpec,
    Scenario,
    ScenarioSpec,
    TrialTiming,
    VehicleType,
)
from lavqa_sumo.sim.kinematic import LENGTH, WIDTH, KinematicSimulator

FakeSimulator = KinematicSimulator

__all__ = ["LENGTH", "FakeSimulator", "fake_scenario", "work_or_die"]


def fake_scenario(
    obstacle_edge="S",
    obstacle_pos=(150.0, 150.0),
    obstacle_speed=(1.0, 1.0),
    ego_speed=(10.0, 10.0),
    extra_time_s=5.0,
    name="fake",
) -> Scenario:
    vt = VehicleType("ego", LENGTH["ego"], WIDTH, 3.0, 4.5, 9.0, "blue")
    ot = VehicleType("obstacle", LENGTH["obstacle"], WIDTH, 3.0, 4.5, 9.0, "red")
    spec = ScenarioSpec(
        name=name,
        network="fake.net.xml",
        routes="fake.rou.xml",
        ego=EgoSpec(edges=("A", "B"), depart_pos_m=Range(10.0, 10.0), depart_speed_mps=Range(*ego_speed)),
        obstacle=ObstacleSpec(
            edges=(obstacle_edge,), depart_pos_m=Range(*obstacle_pos), speed_mps=Range(*obstacle_speed)
        ),
        maneuver=ManeuverSpec(kind="turn", post_maneuver_s=2.0),
        trial=TrialTiming(extra_time_s=extra_time_s),
    )
    return Scenario(
        spec,
        Path("fake.toml"),
        Path("fake.net.xml"),
        Path("fake.rou.xml"),
        ("A", "B"),
        (obstacle_edge,),
        vt,
        ot,
        {"A": 100.0, "B": 100.0},
    )


def work_or_die(item):
    """For the executor's tests: ``"segv"`` kills the worker with SIGSEGV, ``"exit"`` exits it, ``"raise"``
    raises, anything else comes back doubled (with the worker's pid)."""
    import os
    import signal

    if item == "segv":
        os.kill(os.getpid(), signal.SIGSEGV)
    if item == "exit":
        os._exit(3)
    if item == "raise":
        raise ValueError("boom\nsecond line")
    if item == "unpicklable":
        return lambda: None
    if item == "threads":
        return os.environ.get("OMP_NUM_THREADS"), os.getpid()
    return item * 2, os.getpid()
