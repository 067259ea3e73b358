"""A kinematic stand-in behind the simulator boundary, for unit tests of the loop (never of SUMO).

A straight road along +x: edge ``A`` up to x = 100 m (front bumper), a "junction" ``:J`` from 100 to
110 m, then edge ``B``. The autopilot ego drives at its start speed; obstacles drive at their start
speed along their route: edge ``A`` means +x from ``depart_pos_m``, ``R`` means -x from
``depart_pos_m`` (head-on), ``S`` means standing still at x = ``depart_pos_m``. It has no car-following
model: an obstacle that SUMO is to drive (``VehicleSpawn.sumo_driven``) is refused.
"""

from __future__ import annotations

import math

from lavqa_sumo.sim.boundary import EGO_ID, PlaceEgo, SimulationError, SSMResult, TrialSetup, VehicleState, World

__all__ = ["KinematicSimulator", "KinematicSimulation", "LENGTH", "WIDTH"]

LENGTH = {"ego": 4.0, "obstacle": 4.0}
WIDTH = 2.0


def _edge(x_front: float) -> str:
    return "A" if x_front < 100.0 else (":J" if x_front < 110.0 else "B")


class KinematicSimulation:
    def __init__(self, setup: TrialSetup):
        self.setup = setup
        self.dt = setup.step_s
        self.k = 0
        self.ego_front = setup.ego.depart_pos_m
        self.ego_speed = setup.ego.depart_speed_mps
        self.ego_pose_cmd: tuple[float, float, float] | None = None
        self.commands: list = []
        self._world = self._make_world()

    def _obstacle_states(self):
        out = []
        for o in self.setup.obstacles:
            t = self.k * self.dt - o.depart_time_s
            if t < 0:
                continue
            direction = {"A": 1.0, "R": -1.0, "S": 0.0}[o.edges[0]]
            heading = math.pi if direction < 0 else 0.0
            x_front = o.depart_pos_m + direction * o.depart_speed_mps * t
            cx = x_front - 0.5 * LENGTH["obstacle"] * math.cos(heading)
            out.append(
                VehicleState(
                    o.vehicle_id,
                    cx,
                    0.0,
                    heading,
                    abs(direction) * o.depart_speed_mps,
                    LENGTH["obstacle"],
                    WIDTH,
                    o.edges[0],
                    0.0,
                    0.0,
                )
            )
        return tuple(out)

    def _make_world(self):
        if self.ego_pose_cmd is not None:
            x, y, h = self.ego_pose_cmd
        else:
            x, y, h = self.ego_front - 0.5 * LENGTH["ego"], 0.0, 0.0
        front = x + 0.5 * LENGTH["ego"] * math.cos(h)
        ego = VehicleState(EGO_ID, x, y, h, self.ego_speed, LENGTH["ego"], WIDTH, _edge(front), front, front)
        return World(self.k, ego, self._obstacle_states(), ())

    def world(self):
        return self._world

    def command_ego(self, command):
        self.commands.append(command)
        if isinstance(command, PlaceEgo):
            self.ego_pose_cmd = (command.x_m, command.y_m, command.heading_rad)
            self.ego_speed = command.speed_mps

    def step(self):
        self.k += 1
        if self.setup.ego_autopilot:
            self.ego_front += self.ego_speed * self.dt
        self._world = self._make_world()
        return self._world

    def close(self):
        pass

    def ssm(self) -> SSMResult:
        """No SSM device here: always the empty result."""
        return SSMResult()


class KinematicSimulator:
    def __init__(self):
        self.started = []

    def start(self, setup):
        if setup.lane_speeds_mps:
            raise SimulationError("the kinematic stand-in has no lanes whose speed limit could be set")
        if any(o.sumo_driven for o in setup.obstacles):
            raise SimulationError("the kinematic stand-in has no car-following model: a SUMO-driven obstacle needs it")
        self.started.append(setup)
        return KinematicSimulation(setup)
