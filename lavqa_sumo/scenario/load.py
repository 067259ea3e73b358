"""Loading a scenario file: resolving its paths and checking it against its network and route file.

Everything that can be checked without starting SUMO is: unknown keys, types and ranges; that the files
exist and parse; that the vehicle types and routes exist in the route file; that the edges exist in the
network and follow each other; that start positions lie on their edges; that the two routes meet.
The network is read by :mod:`lavqa_sumo.sim.network` (sumolib), the route file here.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from lavqa_sumo.core.config import InputError, from_mapping, load_toml
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, builtin_scenario_file
from lavqa_sumo.scenario.schema import (
    EgoSpec,
    ManeuverSpec,
    ObstacleSpec,
    Scenario,
    ScenarioSpec,
    StartConditions,
    TrialTiming,
    VehicleType,
    draw_start_conditions,
)
from lavqa_sumo.sim.network import network_topology, route_gap_m, route_junctions

__all__ = [
    "BUILTIN_SCENARIOS",
    "MAX_ROUTE_GAP_M",
    "resolve_scenario",
    "load_scenario",
    "display_path",
    "scenario_summary",
    "EgoSpec",
    "ManeuverSpec",
    "ObstacleSpec",
    "Scenario",
    "ScenarioSpec",
    "StartConditions",
    "TrialTiming",
    "VehicleType",
    "draw_start_conditions",
]


def resolve_scenario(name_or_path: str) -> Path:
    """A built-in name (``merge``, ``right_turn``, ``left_turn``) or a path -> the scenario file's path."""
    if name_or_path in BUILTIN_SCENARIOS:
        path = builtin_scenario_file(name_or_path)
        if not path.is_file():
            raise InputError(f"{path}: built-in scenario file missing (the package data was not installed)")
        return path
    path = Path(name_or_path)
    if path.suffix != ".toml" and not path.exists():
        raise InputError(
            f"{name_or_path}: unknown scenario (built-in: {', '.join(BUILTIN_SCENARIOS)}; "
            "or give the path of a scenario .toml file)"
        )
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
        raise InputError(
            f"{path}: line {line}, column {col}: malformed XML ({what}): {exc.msg if hasattr(exc, 'msg') else exc}"
        ) from None


MAX_ROUTE_GAP_M = 30.0
"""The ego's and the obstacle's routes must pass within this distance of each other (closest points of
their edges' lane shapes; a junction between them is at most this wide), or the scenario has no
conflict and is refused."""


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
        id=str(elem.get("id")),
        length_m=num("length", 5.0),
        width_m=num("width", 1.8),
        accel_mps2=num("accel", 2.6),
        decel_mps2=decel,
        emergency_decel_mps2=max(num("emergencyDecel", 9.0), decel),
        color=elem.get("color", "yellow"),
        vclass=elem.get("vClass", "passenger"),
        max_speed_mps=num("maxSpeed", 55.56),
    )


def _prediction_from_driver_model(spec: ScenarioSpec, prediction_table: dict) -> ScenarioSpec:
    """The prediction's acceleration model is the obstacle's driver model, unless ``[prediction]`` states
    its own (``accel_sd_mps2``, ``accel_time_constant_s``). A constant-speed obstacle (sd 0) leaves the
    prediction's defaults (a predictor cannot know that no driver varies their speed)."""
    o = spec.obstacle
    if o.accel_sd_mps2 == 0:
        return spec
    changes: dict[str, Any] = {}
    if "accel_sd_mps2" not in prediction_table:
        changes["accel_sd_mps2"] = o.accel_sd_mps2
    if "accel_time_constant_s" not in prediction_table:
        changes["accel_time_constant_s"] = o.accel_time_constant_s
    return dataclasses.replace(spec, prediction=dataclasses.replace(spec.prediction, **changes)) if changes else spec


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and check a scenario file (or a built-in scenario by name)."""
    path = resolve_scenario(str(name_or_path)).resolve()
    raw = load_toml(path)
    spec = from_mapping(ScenarioSpec, raw, source=str(path))
    spec = _prediction_from_driver_model(spec, raw.get("prediction") or {})
    base = path.parent
    network = (base / spec.network).resolve()
    routes = (base / spec.routes).resolve()
    if not network.is_file():
        raise InputError(f"{path}: network: file not found: {network}")
    if not routes.is_file():
        raise InputError(f"{path}: routes: file not found: {routes}")
    topology = network_topology(network)
    lengths, speeds, connections = topology.edge_lengths_m, topology.edge_speeds_mps, topology.connections

    root = _parse_xml(routes, "route file")
    # SUMO loads the whole route file: every route in it must exist in the network
    for r in root.iter("route"):
        for edge in r.get("edges", "").split():
            if edge not in lengths:
                raise InputError(
                    f"{routes}: route {r.get('id') or '(unnamed)'!r}: edge {edge!r} is not in network {network.name}"
                )
    vtypes = {e.get("id"): e for e in root.iter("vType")}
    route_edges = {r.get("id"): tuple(r.get("edges", "").split()) for r in root.iter("route") if r.get("id")}

    def resolve_vehicle(section: str, vspec) -> tuple[VehicleType, tuple[str, ...]]:
        if vspec.type not in vtypes:
            raise InputError(
                f"{path}: {section}.type: vType {vspec.type!r} not in {routes.name} "
                f"(has: {', '.join(sorted(str(v) for v in vtypes)) or 'none'})"
            )
        vtype = _vehicle_type(vtypes[vspec.type], routes)
        if vspec.edges is None:
            route_id = vspec.route if vspec.route is not None else section
            if route_id not in route_edges:
                raise InputError(
                    f"{path}: {section}.route: route {route_id!r} not in {routes.name} "
                    f"(has: {', '.join(sorted(str(r) for r in route_edges)) or 'none'})"
                )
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
            raise InputError(
                f"{path}: {section}.depart_pos_m: {vspec.depart_pos_m.high} is beyond the end of "
                f"edge {edges[0]!r} ({first:.1f} m)"
            )
        speed_key, speed = (
            ("depart_speed_mps", vspec.depart_speed_mps) if section == "ego" else ("speed_mps", vspec.speed_mps)
        )
        if speed.high > speeds[edges[0]] + 1e-9:
            raise InputError(
                f"{path}: {section}.{speed_key}: {speed.high} is above the speed limit of edge "
                f"{edges[0]!r} ({speeds[edges[0]]:.2f} m/s), where SUMO inserts the vehicle"
            )
        return vtype, tuple(edges)

    ego_type, ego_edges = resolve_vehicle("ego", spec.ego)
    obstacle_type, obstacle_edges = resolve_vehicle("obstacle", spec.obstacle)
    gap = route_gap_m(topology, ego_edges, obstacle_edges)
    if gap is not None and gap > MAX_ROUTE_GAP_M:
        raise InputError(
            f"{path}: obstacle: its route never comes within {MAX_ROUTE_GAP_M:g} m of the ego's "
            f"(closest lanes {gap:.0f} m apart): no conflict can arise"
        )
    m = spec.maneuver
    if m.kind == "lane_change":
        if m.edge not in ego_edges:
            raise InputError(f"{path}: maneuver.edge: {m.edge!r} is not on the ego's route")
        if m.pos_m > lengths[m.edge]:
            raise InputError(
                f"{path}: maneuver.pos_m: {m.pos_m} is beyond the end of edge {m.edge!r} ({lengths[m.edge]:.1f} m)"
            )
    elif len(ego_edges) < 2:
        raise InputError(f'{path}: maneuver.kind: "turn" needs an ego route through a junction (two edges or more)')
    turn_junction = None
    if m.kind == "turn":
        passed = route_junctions(network, ego_edges)
        if m.junction is not None:
            if m.junction not in {j for j, _ in passed}:
                raise InputError(
                    f"{path}: maneuver.junction: the ego's route does not pass junction {m.junction!r} "
                    f"(it passes: {', '.join(j for j, _ in passed)})"
                )
            turn_junction = m.junction
        else:
            turning = [j for j, d in passed if d != "s"]
            turn_junction = turning[0] if turning else passed[0][0]
    traffic_routes, traffic_additional = _traffic_files(path, spec.traffic)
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
        edge_speeds_mps=dict(speeds),
        turn_junction=turn_junction,
        traffic_routes=traffic_routes,
        traffic_additional=traffic_additional,
    )


def _traffic_files(path: Path, traffic) -> tuple[tuple[Path, ...], tuple[Path, ...]]:
    """``[traffic]``'s route and additional files, resolved and checked (a ``sumocfg``'s own lists
    added, relative to it)."""
    routes = [(path.parent / r).resolve() for r in traffic.routes]
    additional = [(path.parent / a).resolve() for a in traffic.additional]
    if traffic.sumocfg is not None:
        cfg = (path.parent / traffic.sumocfg).resolve()
        if not cfg.is_file():
            raise InputError(f"{path}: traffic.sumocfg: file not found: {cfg}")
        try:
            root = ET.parse(cfg).getroot()
        except ET.ParseError as exc:
            raise InputError(f"{cfg}: not XML: {exc}") from None
        for tag, into in (("route-files", routes), ("additional-files", additional)):
            for elem in root.iter(tag):
                into += [(cfg.parent / f.strip()).resolve() for f in elem.get("value", "").split(",") if f.strip()]
    for key, files in (("routes", routes), ("additional", additional)):
        for f in files:
            if not f.is_file():
                raise InputError(f"{path}: traffic.{key}: file not found: {f}")
    return tuple(routes), tuple(additional)


def display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(path)


def scenario_summary(scenario: Scenario) -> dict:
    """The effective scenario, as plain data for ``config.json``."""
    d = dataclasses.asdict(scenario.spec)
    d.update(
        source=display_path(scenario.source),
        network=display_path(scenario.network),
        routes=display_path(scenario.routes),
        ego_edges=list(scenario.ego_edges),
        obstacle_edges=list(scenario.obstacle_edges),
        ego_type=dataclasses.asdict(scenario.ego_type),
        obstacle_type=dataclasses.asdict(scenario.obstacle_type),
    )
    return d
