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
    "SSMSettings",
    "SSMConflict",
    "SSMResult",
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
    sumo_driven: bool = False
    """Obstacles: SUMO's own car-following and junction model drives it, at most at its depart speed (its
    maximum speed set to it), with SUMO's safety checks on, so it brakes for a vehicle in its path; no
    speed profile. False: it holds the speeds it is given with SUMO's checks off."""


@dataclass(frozen=True)
class SSMSettings:
    """SUMO's SSM device (surrogate safety measures) on the ego: which measures, and the thresholds an
    encounter must pass to be logged as a conflict. The defaults are SUMO's own (1.28:
    ``MSDevice_SSM.cpp``'s ``DEFAULT_THRESHOLD_TTC``/``_DRAC``/``_PET`` and ``sumo --save-template``'s
    ``device.ssm.range``/``device.ssm.extratime``); docs/ssm.md states what each means."""

    ttc_threshold_s: float = 3.0
    """An encounter is logged once its time-to-collision falls below this [s]."""
    drac_threshold_mps2: float = 3.0
    """... or its deceleration rate to avoid a crash rises above this [m/s^2]."""
    pet_threshold_s: float = 2.0
    """... or its post-encroachment time at a crossing is below this [s]."""
    range_m: float = 50.0
    """Other vehicles within this distance of the ego are traced [m]."""
    extratime_s: float = 5.0
    """An encounter is traced this long after it is over (needed for PET at crossings) [s]."""

    def options(self, ego_id: str, file: str) -> list[str]:
        """SUMO's command-line options for the device on ``ego_id`` alone, writing into ``file``."""
        return [
            "--device.ssm.explicit",
            ego_id,
            "--device.ssm.measures",
            "TTC DRAC PET",
            "--device.ssm.thresholds",
            f"{self.ttc_threshold_s:g} {self.drac_threshold_mps2:g} {self.pet_threshold_s:g}",
            "--device.ssm.range",
            f"{self.range_m:g}",
            "--device.ssm.extratime",
            f"{self.extratime_s:g}",
            "--device.ssm.trajectories",
            "false",
            "--device.ssm.file",
            file,
        ]


NAN = float("nan")


@dataclass(frozen=True)
class SSMConflict:
    """One conflict SUMO's SSM device logged for the ego: the extreme of each measure and its time (trial
    time, step 0 = the ego's insertion); NaN where SUMO wrote ``NA`` (not defined for this encounter)."""

    foe: str
    begin_s: float
    end_s: float
    min_ttc_s: float = NAN
    min_ttc_time_s: float = NAN
    max_drac_mps2: float = NAN
    max_drac_time_s: float = NAN
    pet_s: float = NAN
    pet_time_s: float = NAN


@dataclass(frozen=True)
class SSMResult:
    """Every conflict of the ego in one trial, as SUMO's SSM device logged it (empty: none, or no device)."""

    conflicts: tuple[SSMConflict, ...] = ()

    def _extreme(self, value: str, time: str, largest: bool) -> tuple[float, float, str]:
        best: tuple[float, float, str] = (NAN, NAN, "")
        for c in self.conflicts:
            v = getattr(c, value)
            if v != v:
                continue
            if best[0] != best[0] or (v > best[0] if largest else v < best[0]):
                best = (v, getattr(c, time), c.foe)
        return best

    @property
    def min_ttc(self) -> tuple[float, float, str]:
        """``(value_s, time_s, foe)`` of the smallest TTC over all conflicts (NaN, NaN, "" without one)."""
        return self._extreme("min_ttc_s", "min_ttc_time_s", largest=False)

    @property
    def max_drac(self) -> tuple[float, float, str]:
        return self._extreme("max_drac_mps2", "max_drac_time_s", largest=True)

    @property
    def min_pet(self) -> tuple[float, float, str]:
        return self._extreme("pet_s", "pet_time_s", largest=False)

    def row(self) -> dict:
        """The trial's columns of ``trials.csv``: NaN, "" and 0 without an encounter. ``ssm_foe`` is the
        foe of the smallest TTC, else of the largest DRAC, else of the smallest PET."""
        ttc, drac, pet = self.min_ttc, self.max_drac, self.min_pet
        return {
            "ssm_min_ttc_s": ttc[0],
            "ssm_min_ttc_time_s": ttc[1],
            "ssm_max_drac_mps2": drac[0],
            "ssm_max_drac_time_s": drac[1],
            "ssm_min_pet_s": pet[0],
            "ssm_min_pet_time_s": pet[1],
            "ssm_conflicts": len(self.conflicts),
            "ssm_foe": ttc[2] or drac[2] or pet[2],
        }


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
    lane_speeds_mps: tuple[tuple[str, float], ...] = ()
    """``(lane id, speed)``: lanes whose speed limit is set to ``speed`` [m/s] before the first step
    (SUMO's ``lane.setMaxSpeed``; the scenario's ``[maneuver] turn_speed_mps``)."""
    ssm: bool = False
    """Equip the ego with SUMO's SSM device (:class:`SSMSettings`); its conflicts are
    :meth:`Simulation.ssm` after :meth:`Simulation.close`."""
    ssm_settings: SSMSettings = SSMSettings()
    warmup_cache: Path | None = None
    """A folder of saved warm-up states (SUMO's ``--load-state``), one per warm-up (its files, seed,
    step, options and SUMO's version): with ``warmup_s > 0`` the first run of a warm-up steps it and saves
    the state if the state is exact, later runs start from it. None: every run steps its warm-up."""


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

    def ssm(self) -> SSMResult:
        """After :meth:`close`: the ego's conflicts as the simulator's SSM device logged them (empty
        without ``TrialSetup.ssm`` or without a device, as in the kinematic stand-in)."""


class Simulator(Protocol):
    """Starts trials."""

    def start(self, setup: TrialSetup) -> Simulation: ...
