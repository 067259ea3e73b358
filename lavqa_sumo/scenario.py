"""Scenario files: the TOML format in which a conflict situation on a SUMO network is declared.

A scenario names a network and a route file (paths relative to the scenario file), the ego's and the
obstacle's vehicle types and routes (a route id from the route file, or a list of edges), the maneuver
the ego performs, and the ranges from which each trial draws the start conditions. The format is
documented in the README ("Scenario files"); the three built-in scenarios are ``experiments/merge.toml``,
``experiments/right_turn.toml`` and ``experiments/left_turn.toml``.

Loading checks everything that can be checked without starting SUMO: unknown keys, types and ranges;
that the files exist and parse; that the vehicle types and routes exist in the route file; that the
edges exist in the network and follow each other; and that start positions lie on their edges.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .config import InputError, Range, check, from_mapping, load_toml
from .prediction import PredictionSpec
from .tracking import PerceptionSpec, TrackingSpec

__all__ = [
    "BUILTIN_SCENARIOS",
    "VehicleType",
    "EgoSpec",
    "ObstacleSpec",
    "ManeuverSpec",
    "TrialTiming",
    "ScenarioSpec",
    "Scenario",
    "StartConditions",
    "repo_root",
    "resolve_scenario",
    "load_scenario",
    "draw_start_conditions",
]

BUILTIN_SCENARIOS = ("merge", "right_turn", "left_turn")
MANEUVER_KINDS = ("lane_change", "turn")


def repo_root() -> Path:
    """The source tree that holds ``networks/``, ``routes/`` and ``experiments/``."""
    return Path(__file__).resolve().parent.parent


# --------------------------------------------------------------------------------------------------
# The TOML schema (defaults in code; the file overrides)
# --------------------------------------------------------------------------------------------------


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

    def __post_init__(self):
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
    """``[obstacle]``: the vehicle in conflict with the ego. It keeps its speed and does not yield."""

    type: str = "obstacle"
    depart_time_s: Range = Range(0.0, 0.0)
    """Time after the ego's start at which the obstacle enters the network [s]."""
    speed_mps: Range = Range(10.0, 10.0)
    """Speed at insertion, held for the whole trial [m/s]."""

    def __post_init__(self):
        super().__post_init__()
        check(self.depart_time_s.low >= 0, "depart_time_s", "must be >= 0")
        check(self.speed_mps.low > 0, "speed_mps", "must be > 0")


@dataclass(frozen=True)
class ManeuverSpec:
    """``[maneuver]``: what the ego does at the conflict.

    ``kind = "turn"``: the turn is the ego's route through a junction; the maneuver spans the ego's time
    on the junction's internal lanes.
    ``kind = "lane_change"``: on ``edge`` at lane position ``pos_m`` the ego changes ``lane_offset``
    lanes (+1 = one lane to the left, which on a one-lane edge whose lane has an opposite ``<neigh>`` is
    the lane of oncoming traffic) over ``duration_s``.
    """

    kind: str = "turn"
    question: str = "Should I proceed?"
    """The paper's name for the situation ("Should I merge?")."""
    situation: str = ""
    """Which visual-question template the ego asks with (``merge``, ``right_turn``, ``left_turn``,
    ``generic``; :data:`lavqa_sumo.vqa.TEMPLATES`); empty: ``merge`` for a lane change, else ``generic``."""
    edge: str | None = None
    pos_m: float | None = None
    lane_offset: int = 1
    duration_s: float = 2.5
    """Lane-change duration [s] (``lane_change`` only)."""
    post_maneuver_s: float = 2.0
    """How long the reference goes on after the maneuver ends [s]."""

    @property
    def question_situation(self) -> str:
        """The template the ego asks with: ``situation``, or its default for the maneuver's kind."""
        return self.situation or ("merge" if self.kind == "lane_change" else "generic")

    def __post_init__(self):
        check(self.kind in MANEUVER_KINDS, "kind", f"must be one of {', '.join(MANEUVER_KINDS)}, got {self.kind!r}")
        if self.kind == "lane_change":
            check(self.edge is not None, "edge", "required for kind = \"lane_change\"")
            check(self.pos_m is not None, "pos_m", "required for kind = \"lane_change\"")
            check(self.pos_m is None or self.pos_m >= 0, "pos_m", "must be >= 0")
            check(self.lane_offset != 0, "lane_offset", "must not be 0")
        else:
            check(self.edge is None and self.pos_m is None, "edge", "only for kind = \"lane_change\"")
        check(0 < self.duration_s <= 30, "duration_s", "must be in (0, 30]")
        from .vqa import TEMPLATES

        check(self.situation == "" or self.situation in TEMPLATES, "situation",
              f"must be one of {', '.join(TEMPLATES)} (or empty), got {self.situation!r}")
        check(0 <= self.post_maneuver_s <= 60, "post_maneuver_s", "must be in [0, 60]")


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
    perception: PerceptionSpec = PerceptionSpec()
    tracking: TrackingSpec = TrackingSpec()
    prediction: PredictionSpec = PredictionSpec()

    def __post_init__(self):
        check(bool(self.name) and all(c.isalnum() or c in "_-." for c in self.name), "name",
              f"must be a non-empty word of letters, digits, '_', '-' or '.', got {self.name!r}")


# --------------------------------------------------------------------------------------------------
# Resolved scenario
# --------------------------------------------------------------------------------------------------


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


def draw_start_conditions(scenario: Scenario, rng) -> StartConditions:
    """Draw a trial's start conditions uniformly from the scenario's ranges, in a fixed order."""
    e, o = scenario.spec.ego, scenario.spec.obstacle
    return StartConditions(
        ego_depart_pos_m=e.depart_pos_m.draw(rng),
        ego_depart_speed_mps=e.depart_speed_mps.draw(rng),
        obstacle_depart_time_s=o.depart_time_s.draw(rng),
        obstacle_depart_pos_m=o.depart_pos_m.draw(rng),
        obstacle_speed_mps=o.speed_mps.draw(rng),
    )


def resolve_scenario(name_or_path: str) -> Path:
    """A built-in name (``merge``, ``right_turn``, ``left_turn``) or a path -> the scenario file's path."""
    if name_or_path in BUILTIN_SCENARIOS:
        path = repo_root() / "experiments" / f"{name_or_path}.toml"
        if not path.is_file():
            raise InputError(f"{path}: built-in scenario file missing (install from the source tree: pip install -e .)")
        return path
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        raise InputError(f"{name_or_path}: unknown scenario (built-in: {', '.join(BUILTIN_SCENARIOS)}; "
                         "or give the path of a scenario .toml file)")
    if not path.is_file():
        raise InputError(f"{path}: scenario file not found")
    return path


def _parse_xml(path: Path, what: str) -> ET.Element:
    if not path.is_file():
        raise InputError(f"{path}: {what} not found")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise InputError(f"{path}: line {line}, column {col}: malformed XML ({what}): {exc.msg if hasattr(exc, 'msg') else exc}") from None


@lru_cache(maxsize=32)
def _network_topology(path: Path, mtime_ns: int):
    root = _parse_xml(path, "network file")
    if root.tag != "net":
        raise InputError(f"{path}: not a SUMO network (root element <{root.tag}>, expected <net>)")
    lengths: dict[str, float] = {}
    speeds: dict[str, float] = {}
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        lanes = edge.findall("lane")
        if not lanes:
            raise InputError(f"{path}: edge {edge.get('id')!r} has no lanes")
        try:
            lengths[edge.get("id")] = min(float(l.get("length")) for l in lanes)
            speeds[edge.get("id")] = max(float(l.get("speed")) for l in lanes)
        except (TypeError, ValueError):
            raise InputError(f"{path}: edge {edge.get('id')!r}: lane without a numeric length or speed") from None
    if not lengths:
        raise InputError(f"{path}: network has no edges")
    connections = {(c.get("from"), c.get("to")) for c in root.iter("connection")}
    shapes: dict[str, np.ndarray] = {}
    for edge in root.iter("edge"):
        if edge.get("function") == "internal":
            continue
        pts = []
        for lane in edge.findall("lane"):
            try:
                pts.extend(tuple(float(v) for v in xy.split(",")[:2]) for xy in (lane.get("shape") or "").split())
            except ValueError:
                raise InputError(f"{path}: edge {edge.get('id')!r}: lane shape is not a list of x,y points") from None
        if pts:
            shapes[edge.get("id")] = np.asarray(pts, dtype=float)
    return lengths, speeds, connections, shapes


MAX_ROUTE_GAP_M = 30.0
"""The ego's and the obstacle's routes must pass within this distance of each other (closest points of
their edges' lane shapes; a junction between them is at most this wide), or the scenario has no
conflict and is refused."""


def _dense_points(shapes, edges, step_m: float = 2.0):
    """The lane-shape points of ``edges``, densified to ``step_m`` (long straight lanes have two points)."""
    out = []
    for e in edges:
        pts = shapes.get(e)
        if pts is None:
            continue
        out.append(pts[:1])
        for p, q in zip(pts[:-1], pts[1:]):
            n = max(1, int(np.ceil(np.hypot(*(q - p)) / step_m)))
            out.append(p + (q - p) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out) if out else None


def _route_gap_m(shapes, edges_a, edges_b) -> float | None:
    """Smallest distance [m] between the lanes of two routes (None where the network has no shapes)."""
    pa, pb = _dense_points(shapes, edges_a), _dense_points(shapes, edges_b)
    if pa is None or pb is None:
        return None
    best = np.inf
    for i in range(0, len(pa), 512):
        d = np.hypot(pa[i:i + 512, None, 0] - pb[None, :, 0], pa[i:i + 512, None, 1] - pb[None, :, 1])
        best = min(best, float(d.min()))
    return best


def _vehicle_type(elem: ET.Element, path: Path) -> VehicleType:
    def num(attr: str, default: float) -> float:
        raw = elem.get(attr)
        if raw is None:
            return default
        try:
            value = float(raw)
        except ValueError:
            raise InputError(f"{path}: vType {elem.get('id')!r}: {attr}={raw!r} is not a number") from None
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"{path}: vType {elem.get('id')!r}: {attr}={raw!r} must be > 0")
        return value

    # SUMO's defaults for a passenger car
    decel = num("decel", 4.5)
    return VehicleType(
        id=elem.get("id"),
        length_m=num("length", 5.0),
        width_m=num("width", 1.8),
        accel_mps2=num("accel", 2.6),
        decel_mps2=decel,
        emergency_decel_mps2=max(num("emergencyDecel", 9.0), decel),
        color=elem.get("color", "yellow"),
        vclass=elem.get("vClass", "passenger"),
    )


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and check a scenario file (or a built-in scenario by name)."""
    path = resolve_scenario(str(name_or_path)).resolve()
    raw = load_toml(path)
    spec = from_mapping(ScenarioSpec, raw, source=str(path))
    base = path.parent
    network = (base / spec.network).resolve()
    routes = (base / spec.routes).resolve()
    if not network.is_file():
        raise InputError(f"{path}: network: file not found: {network}")
    if not routes.is_file():
        raise InputError(f"{path}: routes: file not found: {routes}")
    lengths, speeds, connections, shapes = _network_topology(network, network.stat().st_mtime_ns)

    root = _parse_xml(routes, "route file")
    # SUMO loads the whole route file: every route in it must exist in the network
    for r in root.iter("route"):
        for edge in r.get("edges", "").split():
            if edge not in lengths:
                raise InputError(f"{routes}: route {r.get('id') or '(unnamed)'!r}: edge {edge!r} is not in network "
                                 f"{network.name}")
    vtypes = {e.get("id"): e for e in root.iter("vType")}
    route_edges = {r.get("id"): tuple(r.get("edges", "").split()) for r in root.iter("route") if r.get("id")}

    def resolve_vehicle(section: str, vspec) -> tuple[VehicleType, tuple[str, ...]]:
        if vspec.type not in vtypes:
            raise InputError(f"{path}: {section}.type: vType {vspec.type!r} not in {routes.name} "
                             f"(has: {', '.join(sorted(vtypes)) or 'none'})")
        vtype = _vehicle_type(vtypes[vspec.type], routes)
        if vspec.edges is None:
            route_id = vspec.route if vspec.route is not None else section
            if route_id not in route_edges:
                raise InputError(f"{path}: {section}.route: route {route_id!r} not in {routes.name} "
                                 f"(has: {', '.join(sorted(route_edges)) or 'none'})")
            edges = route_edges[route_id]
        else:
            edges = vspec.edges
        for edge in edges:
            if edge not in lengths:
                raise InputError(f"{path}: {section}: edge {edge!r} is not in network {network.name}")
        for a, b in zip(edges, edges[1:]):
            if (a, b) not in connections:
                raise InputError(f"{path}: {section}: edge {b!r} does not follow {a!r} in network {network.name}")
        first = lengths[edges[0]]
        if vspec.depart_pos_m.high > first:
            raise InputError(f"{path}: {section}.depart_pos_m: {vspec.depart_pos_m.high} is beyond the end of "
                             f"edge {edges[0]!r} ({first:.1f} m)")
        speed_key, speed = (("depart_speed_mps", vspec.depart_speed_mps) if section == "ego"
                            else ("speed_mps", vspec.speed_mps))
        if speed.high > speeds[edges[0]] + 1e-9:
            raise InputError(f"{path}: {section}.{speed_key}: {speed.high} is above the speed limit of edge "
                             f"{edges[0]!r} ({speeds[edges[0]]:.2f} m/s), where SUMO inserts the vehicle")
        return vtype, tuple(edges)

    ego_type, ego_edges = resolve_vehicle("ego", spec.ego)
    obstacle_type, obstacle_edges = resolve_vehicle("obstacle", spec.obstacle)
    gap = _route_gap_m(shapes, ego_edges, obstacle_edges)
    if gap is not None and gap > MAX_ROUTE_GAP_M:
        raise InputError(f"{path}: obstacle: its route never comes within {MAX_ROUTE_GAP_M:g} m of the ego's "
                         f"(closest lanes {gap:.0f} m apart): no conflict can arise")
    m = spec.maneuver
    if m.kind == "lane_change":
        if m.edge not in ego_edges:
            raise InputError(f"{path}: maneuver.edge: {m.edge!r} is not on the ego's route")
        if m.pos_m > lengths[m.edge]:
            raise InputError(f"{path}: maneuver.pos_m: {m.pos_m} is beyond the end of edge {m.edge!r} "
                             f"({lengths[m.edge]:.1f} m)")
    elif len(ego_edges) < 2:
        raise InputError(f"{path}: maneuver.kind: \"turn\" needs an ego route through a junction (two edges or more)")
    return Scenario(
        spec=spec,
        source=path,
        network=network,
        routes=routes,
        ego_edges=ego_edges,
        obstacle_edges=obstacle_edges,
        ego_type=ego_type,
        obstacle_type=obstacle_type,
        edge_lengths_m=dict(lengths),
    )


def display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def scenario_summary(scenario: Scenario) -> dict:
    """The effective scenario, as plain data for ``config.json``."""
    d = dataclasses.asdict(scenario.spec)
    d.update(source=display_path(scenario.source), network=display_path(scenario.network),
             routes=display_path(scenario.routes),
             ego_edges=list(scenario.ego_edges), obstacle_edges=list(scenario.obstacle_edges),
             ego_type=dataclasses.asdict(scenario.ego_type), obstacle_type=dataclasses.asdict(scenario.obstacle_type))
    return d
