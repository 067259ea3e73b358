"""The scenario file's schema: frozen dataclasses with their defaults and checks (the TOML overrides them),
and the loaded :class:`Scenario` the loop runs. The format is described in ``docs/scenarios.md``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import Range, check
from lavqa_sumo.decision.vqa import TEMPLATES
from lavqa_sumo.risk.prediction import PredictionSpec
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec

__all__ = [
    "MANEUVER_KINDS",
    "EgoSpec",
    "ObstacleSpec",
    "ManeuverSpec",
    "TrialTiming",
    "ScenarioSpec",
    "VehicleType",
    "Scenario",
    "StartConditions",
    "draw_start_conditions",
]

MANEUVER_KINDS = ("lane_change", "turn")


@dataclass(frozen=True)
class _VehicleSpec:
    """What ``[ego]`` and ``[obstacle]`` share: the vehicle type and the route."""

    type: str = ""
    """vType id in the route file."""
    route: str | None = None
    """Route id in the route file; give ``route`` or ``edges`` (neither: the route named like the table)."""
    edges: tuple[str, ...] | None = None
    """The route as a list of edge ids."""
    depart_pos_m: Range = Range(0.0, 0.0)
    """Start position of the front bumper along the first edge [m]."""
    depart_lane: str = "best"
    """SUMO's ``departLane``: ``"best"`` (the lane that leads furthest along its route, the default),
    ``"first"`` (the rightmost), or a lane index (``"2"``)."""

    def __post_init__(self):
        check(
            self.depart_lane in ("best", "first") or self.depart_lane.isdigit(),
            "depart_lane",
            f'must be "best", "first" or a lane index, got {self.depart_lane!r}',
        )
        check(self.route is None or self.edges is None, "route", "give route or edges, not both")
        check(self.edges is None or len(self.edges) > 0, "edges", "must not be empty")
        check(self.depart_pos_m.low >= 0, "depart_pos_m", "must be >= 0")


@dataclass(frozen=True)
class EgoSpec(_VehicleSpec):
    """``[ego]``: the automated vehicle that asks the questions."""

    type: str = "ego"
    depart_speed_mps: Range = Range(10.0, 10.0)
    """Start speed [m/s]."""

    def __post_init__(self):
        super().__post_init__()
        check(self.depart_speed_mps.low >= 0, "depart_speed_mps", "must be >= 0")


@dataclass(frozen=True)
class ObstacleSpec(_VehicleSpec):
    """``[obstacle]``: the vehicle in conflict with the ego. It does not yield; its speed varies as a
    driver's (an Ornstein-Uhlenbeck acceleration, :mod:`lavqa_sumo.study.obstacle`) or stays constant."""

    type: str = "obstacle"
    depart_time_s: Range = Range(0.0, 0.0)
    """Time after the ego's start at which the obstacle enters the network [s]."""
    speed_mps: Range = Range(10.0, 10.0)
    """Speed at insertion [m/s]; the driver model varies it from there."""
    accel_sd_mps2: float = 0.3
    """The driver model: sd of the obstacle's acceleration, an Ornstein-Uhlenbeck process [m/s^2]
    (0: constant speed). The prediction's covariance is derived from the same model."""
    accel_time_constant_s: float = 2.0
    """Its correlation time [s]."""
    sumo_driven: bool = False
    """True (a variant): SUMO's own car-following and junction model drives the obstacle, at most at its
    start speed, with SUMO's safety checks on: it brakes for a vehicle in its path (ahead on its lane, or
    inside the junction before it), and has no driver model (``accel_sd_mps2 = 0``). False: it holds its
    driver model's speeds with SUMO's checks off and never yields (as the scripted obstacle of the paper's
    co-author's CARLA harness, KeplerC/fogsim, does; the paper's text does not say)."""
    arrival_gap_s: Range | None = None
    """Instead of ``depart_pos_m`` and ``depart_time_s``: the obstacle's front reaches the conflict zone
    this many seconds after the ego's front would on its reference (negative: before). Each trial draws
    the gap and derives the start position and time from it (:mod:`lavqa_sumo.study.arrival`)."""
    accel_mps2: float = 0.0
    """A scripted constant acceleration from insertion up to its route's speed limit [m/s^2], as under
    the co-author's harness's constant throttle (the ``from_rest`` kinematics, issue 36): it never
    reacts to the ego, and there is no driver model then (``accel_sd_mps2 = 0``). 0: none."""

    def __post_init__(self):
        super().__post_init__()
        check(self.depart_time_s.low >= 0, "depart_time_s", "must be >= 0")
        check(0 <= self.accel_mps2 <= 10, "accel_mps2", "must be in [0, 10] m/s^2")
        check(
            self.speed_mps.low > 0 or (self.accel_mps2 > 0 and self.speed_mps.low >= 0),
            "speed_mps",
            "must be > 0 (>= 0 with a scripted accel_mps2)",
        )
        check(
            self.accel_mps2 == 0 or (self.accel_sd_mps2 == 0 and not self.sumo_driven),
            "accel_mps2",
            "a scripted acceleration replaces the driver model and SUMO's: set accel_sd_mps2 = 0, sumo_driven = false",
        )
        check(0 <= self.accel_sd_mps2 <= 5, "accel_sd_mps2", "must be in [0, 5] m/s^2")
        check(0 < self.accel_time_constant_s <= 60, "accel_time_constant_s", "must be in (0, 60] s")
        check(
            not self.sumo_driven or self.accel_sd_mps2 == 0,
            "sumo_driven",
            "SUMO drives the obstacle, it has no driver model: set accel_sd_mps2 = 0",
        )
        if self.arrival_gap_s is not None:
            check(
                self.depart_pos_m == Range(0.0, 0.0) and self.depart_time_s == Range(0.0, 0.0),
                "arrival_gap_s",
                "replaces depart_pos_m and depart_time_s: give one or the other",
            )
            check(
                -60 <= self.arrival_gap_s.low and self.arrival_gap_s.high <= 60,
                "arrival_gap_s",
                "must be within [-60, 60] s",
            )


@dataclass(frozen=True)
class ManeuverSpec:
    """``[maneuver]``: what the ego does at the conflict.

    ``kind = "turn"``: the turn is the ego's route through a junction; the maneuver spans the ego's time
    on the junction's internal lanes. The junction is ``junction``, or else the first on the route where
    the route turns (its connection is not straight: intermediate nodes, lane-count changes and straight
    crossings are passed through), or else the first junction on the route.
    ``kind = "lane_change"``: on ``edge`` at lane position ``pos_m`` the ego changes ``lane_offset``
    lanes (+1 = one lane to the left, which on a one-lane edge whose lane has an opposite ``<neigh>`` is
    the lane of oncoming traffic) over ``duration_s``.
    """

    kind: str = "turn"
    question: str = "Should I proceed?"
    """The paper's name for the situation ("Should I merge?")."""
    situation: str = ""
    """Which visual-question template the ego asks with (``merge``, ``right_turn``, ``left_turn``,
    ``generic``; :data:`lavqa_sumo.decision.vqa.TEMPLATES`); empty: ``merge`` for a lane change, else ``generic``."""
    junction: str | None = None
    """``turn`` only: the id of the junction where the ego turns (default: found from the route)."""
    edge: str | None = None
    pos_m: float | None = None
    lane_offset: int = 1
    duration_s: float = 2.5
    """Lane-change duration [s] (``lane_change`` only)."""
    post_maneuver_s: float = 2.0
    """How long the reference goes on after the maneuver ends [s]."""
    turn_speed_mps: float | None = None
    """``turn`` only: the speed limit of the ego's lanes through the turn's junction (SUMO's lane speed of
    the internal lanes its route takes there), so that the ego slows before the junction to meet it, as
    SUMO's drivers slow for any lane's limit: the speed it meets the conflict at [m/s]. None: the network's
    own (netconvert's, from the turn's radius)."""

    @property
    def question_situation(self) -> str:
        """The template the ego asks with: ``situation``, or its default for the maneuver's kind."""
        return self.situation or ("merge" if self.kind == "lane_change" else "generic")

    def __post_init__(self):
        check(self.kind in MANEUVER_KINDS, "kind", f"must be one of {', '.join(MANEUVER_KINDS)}, got {self.kind!r}")
        if self.kind == "lane_change":
            check(self.edge is not None, "edge", 'required for kind = "lane_change"')
            check(self.pos_m is not None, "pos_m", 'required for kind = "lane_change"')
            check(self.pos_m is None or self.pos_m >= 0, "pos_m", "must be >= 0")
            check(self.lane_offset != 0, "lane_offset", "must not be 0")
        else:
            check(self.edge is None and self.pos_m is None, "edge", 'only for kind = "lane_change"')
        check(self.turn_speed_mps is None or self.kind == "turn", "turn_speed_mps", 'only for kind = "turn"')
        check(
            self.turn_speed_mps is None or 1.0 <= self.turn_speed_mps <= 30.0,
            "turn_speed_mps",
            "must be in [1, 30] m/s",
        )
        if self.kind == "lane_change":
            check(self.junction is None, "junction", 'only for kind = "turn"')
        check(0 < self.duration_s <= 30, "duration_s", "must be in (0, 30]")
        check(
            self.situation == "" or self.situation in TEMPLATES,
            "situation",
            f"must be one of {', '.join(TEMPLATES)} (or empty), got {self.situation!r}",
        )
        check(0 <= self.post_maneuver_s <= 60, "post_maneuver_s", "must be in [0, 60]")


@dataclass(frozen=True)
class TrafficSpec:
    """``[traffic]``: the network's own demand beside the ego and its obstacle (paths relative to the
    scenario file). Those road users drive by SUMO's own models and traffic lights; the ego's reference is
    recorded without them (its plan is the free-flow path, as the paper records it without the
    obstacle), and the designated obstacle stays the one the question is about."""

    routes: tuple[str, ...] = ()
    """Route files with vehicles, flows and persons."""
    additional: tuple[str, ...] = ()
    """Additional files (``tlLogic`` programs, detectors, ...)."""
    sumocfg: str | None = None
    """A ``.sumocfg`` whose ``route-files`` and ``additional-files`` are added to the above."""
    warmup_s: float = 0.0
    """Simulated time before the ego and its obstacle enter, so the demand has filled the network [s]."""

    def __post_init__(self):
        check(0 <= self.warmup_s <= 3600, "warmup_s", "must be in [0, 3600] s")


@dataclass(frozen=True)
class TrialTiming:
    """``[trial]``: time limits of one trial."""

    extra_time_s: float = 10.0
    """Time allowed beyond the reference's duration for the ego to complete (after braking) [s]."""

    def __post_init__(self):
        check(0 <= self.extra_time_s <= 600, "extra_time_s", "must be in [0, 600]")


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario file as written (paths not yet resolved)."""

    name: str
    network: str
    routes: str
    description: str = ""
    ego: EgoSpec = EgoSpec()
    obstacle: ObstacleSpec = ObstacleSpec()
    maneuver: ManeuverSpec = ManeuverSpec()
    trial: TrialTiming = TrialTiming()
    traffic: TrafficSpec = TrafficSpec()
    perception: PerceptionSpec = PerceptionSpec()
    tracking: TrackingSpec = TrackingSpec()
    prediction: PredictionSpec = PredictionSpec()

    def __post_init__(self):
        check(
            bool(self.name) and all(c.isalnum() or c in "_-." for c in self.name),
            "name",
            f"must be a non-empty word of letters, digits, '_', '-' or '.', got {self.name!r}",
        )


@dataclass(frozen=True)
class VehicleType:
    """A ``<vType>`` of the route file, with the values the loop needs."""

    id: str
    length_m: float
    width_m: float
    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float
    color: str
    vclass: str = "passenger"
    """SUMO's ``vClass`` (names the vehicle in a visual question: "red car")."""
    max_speed_mps: float = 55.56
    """SUMO's ``maxSpeed`` [m/s]."""


@dataclass(frozen=True)
class Scenario:
    """A loaded, checked scenario with absolute paths and resolved routes."""

    spec: ScenarioSpec
    source: Path
    network: Path
    routes: Path
    ego_edges: tuple[str, ...]
    obstacle_edges: tuple[str, ...]
    ego_type: VehicleType
    obstacle_type: VehicleType
    edge_lengths_m: dict = field(repr=False, compare=False, hash=False)
    edge_speeds_mps: dict = field(default_factory=dict, repr=False, compare=False, hash=False)
    """Edge id -> its fastest lane's speed limit [m/s]."""
    traffic_routes: tuple = ()
    """``[traffic]``'s route files, resolved (absolute paths)."""
    traffic_additional: tuple = ()
    """``[traffic]``'s additional files, resolved."""
    turn_junction: str | None = None
    """``turn``: the junction whose internal lanes are the maneuver (``ManeuverSpec.junction`` or the
    first where the ego's route turns)."""

    def obstacle_speed_limit_mps(self) -> float:
        """The fastest the obstacle may drive: its type's ``maxSpeed`` and its route's speed limits."""
        lanes = [self.edge_speeds_mps[e] for e in self.obstacle_edges if e in self.edge_speeds_mps]
        return min(self.obstacle_type.max_speed_mps, max(lanes)) if lanes else self.obstacle_type.max_speed_mps

    @property
    def name(self) -> str:
        return self.spec.name


@dataclass(frozen=True)
class StartConditions:
    """What one trial draws from the scenario's ranges."""

    ego_depart_pos_m: float
    ego_depart_speed_mps: float
    obstacle_depart_time_s: float
    obstacle_depart_pos_m: float
    obstacle_speed_mps: float
    obstacle_arrival_gap_s: float | None = None
    """The drawn arrival gap [s] (``obstacle.arrival_gap_s``); the depart position and time are then
    derived from it once the ego's reference is known."""


def draw_start_conditions(scenario: Scenario, rng: np.random.Generator) -> StartConditions:
    """Draw a trial's start conditions uniformly from the scenario's ranges, in a fixed order (the arrival
    gap, where the scenario has one, last: the other draws are the same with or without it)."""
    e, o = scenario.spec.ego, scenario.spec.obstacle
    return StartConditions(
        ego_depart_pos_m=e.depart_pos_m.draw(rng),
        ego_depart_speed_mps=e.depart_speed_mps.draw(rng),
        obstacle_depart_time_s=o.depart_time_s.draw(rng),
        obstacle_depart_pos_m=o.depart_pos_m.draw(rng),
        obstacle_speed_mps=o.speed_mps.draw(rng),
        obstacle_arrival_gap_s=None if o.arrival_gap_s is None else o.arrival_gap_s.draw(rng),
    )
