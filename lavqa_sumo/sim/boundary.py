"""The narrow boundary between the closed loop and a traffic simulator.

The loop (:mod:`lavqa_sumo.study.trial`) sees only what is defined here: a :class:`Simulator` starts a trial from
a :class:`TrialSetup` and returns a :class:`Simulation`, which can step, report the :class:`World` and
take an :class:`EgoCommand`. Poses cross the boundary already in the package's conventions (rectangle
centre, heading counter-clockwise from +x, see :mod:`lavqa_sumo.geometry`), so nothing outside the
backend knows SUMO's front-bumper positions or compass angles.

:class:`lavqa_sumo.sim.sumo.SumoSimulator` implements this with libsumo; unit tests of the loop use
:mod:`lavqa_sumo.sim.kinematic` behind the same protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple, Protocol, Union

__all__ = [
    "VehicleSpawn",
    "TrialSetup",
    "VehicleState",
    "SumoCollision",
    "World",
    "PlaceEgo",
    "ChangeLane",
    "EgoCommand",
    "Simulation",
    "Simulator",
    "SimulationError",
    "EGO_ID",
    "STEP_S",
]

EGO_ID = "ego"
STEP_S = 0.01
"""The simulation step of every trial [s]: 100 Hz, as in the paper."""


class SimulationError(RuntimeError):
    """The simulator failed (SUMO's message is kept); plain, so it pickles across processes."""


@dataclass(frozen=True)
class VehicleSpawn:
    """A vehicle to insert: type and route from the route file, start time, position and speed."""

    vehicle_id: str
    type_id: str
    edges: tuple[str, ...]
    depart_time_s: float
    depart_pos_m: float
    depart_speed_mps: float
    speed_profile_mps: tuple[float, ...] = ()
    """Obstacles: its speed on each step from insertion on (a driver model; the last one is held after
    its end); empty: it keeps its depart speed."""
    depart_lane: str = "best"
    """SUMO's ``departLane`` (``best``, ``first`` or a lane index)."""


@dataclass(frozen=True)
class TrialSetup:
    """Everything a simulator needs to start one trial.

    ``ego_autopilot`` lets the simulator drive the ego itself (used to record the reference trajectory,
    with :class:`ChangeLane` commands); otherwise the ego is placed by :class:`PlaceEgo` every step.
    Obstacles ignore the ego and keep their start speed, or follow their ``speed_profile_mps``.
    """

    network: Path
    routes: Path
    seed: int
    step_s: float
    ego: VehicleSpawn
    obstacles: tuple[VehicleSpawn, ...] = ()
    ego_autopilot: bool = False
    lane_change_duration_s: float = 2.5
    extra_routes: tuple[Path, ...] = ()
    """Further route files: background demand (vehicles, flows, persons) driven by SUMO itself."""
    additional: tuple[Path, ...] = ()
    """SUMO additional files (signal programs, ...)."""
    warmup_s: float = 0.0
    """Simulated time before the ego and the obstacles are inserted; step 0 is their insertion."""
    ego_strategic_lane_changes: bool = False
    """Autopilot only: the ego makes SUMO's strategic lane changes (to reach the lane its route needs,
    e.g. a dedicated turn lane); otherwise only commanded ones."""


class VehicleState(NamedTuple):
    """A vehicle's true state at one step, in the package's conventions (immutable; a named tuple
    rather than a frozen dataclass because one is made for every road user every step, at a fifth of the
    cost)."""

    vehicle_id: str
    x_m: float
    y_m: float
    heading_rad: float
    speed_mps: float
    length_m: float
    width_m: float
    edge_id: str
    lane_pos_m: float
    distance_m: float
    """Distance driven since insertion (odometer) [m]."""
    vclass: str = "passenger"
    """SUMO's vehicle class (``pedestrian`` for a person)."""

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.x_m, self.y_m, self.heading_rad)

    @property
    def size(self) -> tuple[float, float]:
        return (self.length_m, self.width_m)


@dataclass(frozen=True)
class SumoCollision:
    """A collision as reported by the simulator itself (SUMO's ``simulation.getCollisions``)."""

    step: int
    collider: str
    victim: str
    kind: str
    lane: str


class World(NamedTuple):
    """The simulation at integer step ``step`` (time ``step * step_s``); immutable, made every step."""

    step: int
    ego: VehicleState | None
    obstacles: tuple[VehicleState, ...]
    """Every other road user: the designated obstacles, background vehicles and persons."""
    collisions: tuple[SumoCollision, ...]
    """Collisions the simulator reported during the step that led here."""


class PlaceEgo(NamedTuple):
    """Put the ego's centre at a pose with a speed, taking effect at the next step (immutable; made
    every step)."""

    x_m: float
    y_m: float
    heading_rad: float
    speed_mps: float


@dataclass(frozen=True)
class ChangeLane:
    """Autopilot only: change ``lane_offset`` lanes (+1 = left) over the setup's lane-change duration."""

    lane_offset: int


EgoCommand = Union[PlaceEgo, ChangeLane]


class Simulation(Protocol):
    """One running trial."""

    def world(self) -> World:
        """The current state (after insertion, step 0)."""

    def command_ego(self, command: EgoCommand) -> None:
        """Command the ego; the effect shows in the world after the next :meth:`step`."""

    def step(self) -> World:
        """Advance one step and return the new world."""

    def close(self) -> None:
        """End the trial and free the simulator."""


class Simulator(Protocol):
    """Starts trials."""

    def start(self, setup: TrialSetup) -> Simulation: ...
