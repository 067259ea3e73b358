"""A scenario file for each listed conflict (:mod:`lavqa_sumo.sim.conflicts`), in the format of
``docs/scenarios.md``, so a network's conflicts can be described, swept and studied like the built-in ones.

Each file (``<slug>.toml``, the slug of the conflict's id) says, with every path relative to it:

* ``network``: the scanned network; ``routes``: ``scan.rou.xml`` beside the files, written once, with the
  ``ego`` and ``obstacle`` vTypes of the built-in scenarios (the ego's ``vClass`` the scan's) and no routes;
* ``[ego]``: ``edges``: the ego's approach (:attr:`Conflict.ego_approach_edges`, trimmed at the front to the
  edges it needs) and its to-edge, ``depart_lane`` the conflict's lane when it starts on its from-edge
  (else SUMO's ``best``); it starts ``lead_s`` (default 5 s, the paper's time before the maneuver)
  at its from-lane's speed limit before the junction, give or take 2 m, at 0.9-1.0 of its first edge's
  speed limit;
* ``[obstacle]``: ``edges``: its approach (trimmed at the front so that its start, which must lie on its
  first edge, does for every gap a calibration tries: :func:`_obstacle_edges`) and to-edge;
  ``arrival_gap_s = [-0.5, 0.5]``, a placeholder (the file says so) that a calibration
  (``python -m lavqa_sumo.calibrate_gaps`` or the later ``--study``) replaces; a start speed of 0.9-1.0 of
  its first edge's limit; ``depart_lane`` as the ego's. The obstacle's approach must be long enough for the
  gap: one the route cannot give fails the trial, and ``describe`` shows it;
* ``[maneuver]``: ``kind = "turn"`` with ``junction`` the conflict's junction, for every kind: a merge at an
  on-ramp, a lane drop or a zipper node is the ego's time on that junction's internal lanes, which the
  format's ``turn`` takes (a ``lane_change`` is a change between the lanes of one edge, as Scenario I's
  overtaking, which a junction's merge is not); ``question`` and ``situation`` by kind (``left_turn``,
  ``right_turn``, ``merge``, else ``generic``);
* ``[traffic]``, when the engineer's ``.sumocfg`` is given (its route and additional files are the background
  demand), with ``warmup_s`` (default :data:`WARMUP_S`) simulated before the ego enters: with ``cut_radius_m``
  (the scan's default :data:`CUT_RADIUS_M`) ``network`` is the network cut to that radius around the
  conflict and ``[traffic] routes``/``additional`` its cut demand (:func:`lavqa_sumo.sim.netcut.cut_conflict`,
  written to ``cut_dir/<slug>/``, redone only when its inputs change), so a trial steps the road users near
  the conflict, not the district's; without it, ``[traffic] sumocfg`` names the ``.sumocfg`` and the whole
  network. Without a ``.sumocfg``, ``cut_radius_m`` still cuts the network (no demand), so a trial loads the
  streets near the conflict instead of the district's (the comment above ``network`` says so). A cut that
  fails (netconvert's error, or a right of way that changed) falls back to the whole network, and the
  file says why.

A ``crossing`` conflict gets no file: the format's obstacle is a vehicle on edges, and pedestrians enter
only as background demand (``[traffic]``); :func:`write_scenarios` returns it as skipped with that reason.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.sim.conflicts import Conflict, Skipped, conflict_slug
from lavqa_sumo.sim.netcut import NetCut
from lavqa_sumo.sim.network import network_topology

__all__ = [
    "ROUTES_FILE",
    "QUESTIONS",
    "WARMUP_S",
    "CUT_RADIUS_M",
    "routes_text",
    "scenario_text",
    "write_scenarios",
    "WrittenScenario",
]

ROUTES_FILE = "scan.rou.xml"
"""The route file every generated scenario names (the two vTypes)."""

QUESTIONS = {
    "left_turn": ("Should I turn left?", "left_turn"),
    "minor_entry_right": ("Should I turn right?", "right_turn"),
    "minor_entry_straight": ("Should I cross?", "generic"),
    "minor_entry_left": ("Should I turn left?", "generic"),
    "merge": ("Should I merge?", "merge"),
}
"""Kind -> the scenario's ``[maneuver] question`` and ``situation`` (the visual question's template)."""

_DEPART_POS_SPREAD_M = 2.0
WARMUP_S = 120.0
"""The default ``[traffic] warmup_s`` of a scenario with the district's demand [s]: the demand starts empty at
time 0, and its vehicles need their travel time from the district's edge to reach the conflict (a cut's
vehicles enter the area when they would have reached it); 120 s is the A10KW district's figure
(benchmarks/scan_demand_cost.py)."""
CUT_RADIUS_M = 450.0
"""The scan's default ``--cut-radius-m``: the network kept within this distance of the conflict junction along
the roads [m], besides the ego's and the obstacle's routes whole. Measured on the A10KW district
(benchmarks/scan_demand_cost.py, docs/networks.md): at 300 m a queue from a junction 300-450 m away was
missing (the vehicles near the conflict at the ego's insertion: 6 against the district's 16); at 450 m 36-37
of its 44-45 in the cut area, at 600 m 41 of 45; a trial cost about 3x one without background traffic at
450 m, 5x at 600 m, 1.7x at 300 m."""


def routes_text(vclass: str = "passenger") -> str:
    """The route file of the generated scenarios: the built-in scenarios' two vTypes, no routes."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by python -m lavqa_sumo.scan: the vehicle types of its scenarios (their routes are in the
     scenario files, [ego] edges and [obstacle] edges). -->
<routes>
    <!-- The automated ego vehicle: a mid-size car. Deterministic driver (sigma 0, speedFactor 1). -->
    <vType id="ego" vClass="{vclass}" guiShape="passenger/sedan" length="4.6" width="1.9" minGap="2.0"
           accel="3.0" decel="4.5" emergencyDecel="9.0" maxSpeed="30.0" color="0,110,255"
           sigma="0" speedFactor="1" speedDev="0"/>
    <!-- The obstacle: a red car that drives its route and does not yield (speed mode set by lavqa_sumo). -->
    <vType id="obstacle" vClass="passenger" guiShape="passenger" length="4.5" width="1.8" minGap="2.0"
           accel="2.6" decel="4.5" emergencyDecel="9.0" maxSpeed="30.0" color="220,30,30"
           sigma="0" speedFactor="1" speedDev="0"/>
</routes>
"""


def _q(s: str) -> str:
    """A TOML basic string."""
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _floor2(v: float) -> float:
    return math.floor(v * 100 + 1e-9) / 100


def _speed_range(v: float) -> str:
    hi = _floor2(v)
    return f"[{_floor2(0.9 * hi)}, {hi}]"


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path).resolve(), base.resolve())).as_posix()


def _depart_lane(first_edge: str, from_edge: str, from_lane: str) -> list[str]:
    """``depart_lane`` = the conflict's lane where the route starts on the conflict's from-edge (a lane drop's
    two lanes, a left-turn lane); else none (SUMO's ``best``)."""
    if first_edge != from_edge:
        return []
    return [f'depart_lane = "{from_lane.rsplit("_", 1)[1]}"   # the conflict\'s lane, {from_lane}']


def _gap_lines(gap) -> list[str]:
    """``arrival_gap_s``: the placeholder, or ``(range, note)`` as calibrated."""
    head = "# The obstacle's front reaches the conflict zone this long after the ego's front would [s]"
    if gap is None:
        return [
            head + ": a placeholder.",
            "# Calibrate it before a study: python -m lavqa_sumo.calibrate_gaps, or python -m lavqa_sumo.scan",
            "# with --study.",
            "arrival_gap_s = [-0.5, 0.5]",
        ]
    rng, note = gap
    return [head + ",", f"# {note}", f"arrival_gap_s = [{rng.low:g}, {rng.high:g}]"]


@dataclass(frozen=True)
class WrittenScenario:
    conflict: Conflict
    path: Path
    cut: NetCut | None = None
    """The cut network and demand the file names (None: the whole network)."""
    cut_error: str = ""
    """Why a cut was asked for and not made (the file names the whole network)."""


def _ego_start(conflict: Conflict, lengths: dict, lead_s: float) -> tuple[tuple[str, ...], float, float]:
    """The ego's edges (the approach trimmed at the front) and its start range on the first one [m]."""
    edges = list(conflict.ego_approach_edges)
    dist = lead_s * conflict.ego_speed_limit_mps
    total = sum(lengths[e] for e in edges)
    while len(edges) > 1 and total - lengths[edges[0]] >= dist + _DEPART_POS_SPREAD_M:
        total -= lengths[edges.pop(0)]
    first = lengths[edges[0]]
    mid = min(max(total - dist, 0.0), first)
    lo = max(0.0, mid - _DEPART_POS_SPREAD_M)
    hi = min(first - 0.1, mid + _DEPART_POS_SPREAD_M)
    lo = min(lo, hi)
    return (*edges, conflict.ego_to_edge), round(lo, 2), round(max(hi, 0.0), 2)


_OBSTACLE_MARGIN_S = 2.5
"""How much less than ``lead_s`` the obstacle's kept approach (without its first edge) may last [s]: the most
negative arrival gap a calibration tries (-1.5 s, :data:`lavqa_sumo.study.gap_calibration.CENTRES_S` and
``HALF_WIDTHS_S``), the ego's start spread and a second for the obstacle's internal lanes to the contact."""


def _obstacle_edges(conflict: Conflict, lengths: dict, speeds: dict, lead_s: float) -> tuple[str, ...]:
    """The obstacle's edges: its approach trimmed at the front to what its earliest start needs.
    Its depart position must lie on its first edge (:func:`lavqa_sumo.study.arrival.arrival_start`); a
    start before the route's start only delays its departure. So the approach after its first edge must
    be at most what the obstacle covers, at 0.9 of its slowest limit, in ``lead_s`` less
    :data:`_OBSTACLE_MARGIN_S`: then every gap a calibration tries starts it on its first edge or, for a
    late gap on a short route, at the route's start later."""
    edges = list(conflict.obstacle_approach_edges)
    if not conflict.obstacle_to_edge:
        return ()
    dist = 0.9 * min(speeds[e] for e in edges) * max(lead_s - _OBSTACLE_MARGIN_S, 0.0)
    total = sum(lengths[e] for e in edges)
    while len(edges) > 1 and total - lengths[edges[0]] > dist:
        total -= lengths[edges.pop(0)]
    return (*edges, conflict.obstacle_to_edge)


def scenario_text(
    conflict: Conflict,
    *,
    name: str,
    network: str,
    routes: str,
    sumocfg: str | None,
    lengths: dict,
    speeds: dict,
    lead_s: float = 5.0,
    gap=None,
    warmup_s: float = WARMUP_S,
    traffic_routes: tuple[str, ...] = (),
    traffic_additional: tuple[str, ...] = (),
    traffic_note: tuple[str, ...] = (),
    network_note: tuple[str, ...] = (),
) -> str:
    """The scenario file of one (non-crossing) conflict; ``network``, ``routes`` and ``sumocfg`` relative to
    it, ``lengths`` and ``speeds`` the network's (:func:`lavqa_sumo.sim.network.network_topology`); ``gap``:
    ``(range, note)``, a calibrated ``arrival_gap_s`` and where it comes from, in place of the placeholder.
    ``traffic_routes``/``traffic_additional`` (a cut's demand, relative to the file) replace ``sumocfg``;
    ``traffic_note``: comment lines above them; ``network_note``: comment lines above ``network``."""
    question, situation = QUESTIONS[conflict.kind]
    ego_edges, lo, hi = _ego_start(conflict, lengths, lead_s)
    ob_edges = _obstacle_edges(conflict, lengths, speeds, lead_s)
    c = conflict
    lines = [
        f"# Written by python -m lavqa_sumo.scan: conflict {c.conflict_id}",
        f"# {c.kind} at junction {c.junction_id}: the ego drives {c.ego_from_lane} > {c.ego_to_lane} "
        f"({c.turn}, dir {c.ego_dir}, state {c.ego_state}); the obstacle {c.obstacle_from_lane} > "
        f"{c.obstacle_to_lane} (dir {c.obstacle_dir})"
        + ("; signalized" if c.signalized else "")
        + ("; protected by the signal" if c.protected else ""),
        f"name = {_q(name)}",
        f"description = {_q(f'{c.kind} at junction {c.junction_id}: {c.ego_from_edge} > {c.ego_to_edge} against {c.obstacle_from_edge} > {c.obstacle_to_edge}')}",  # noqa: E501
        *(f"# {n}" for n in network_note),
        f"network = {_q(network)}",
        f"routes = {_q(routes)}",
        "",
        "[ego]",
        'type = "ego"',
        "edges = [" + ", ".join(_q(e) for e in ego_edges) + "]",
        f"# about {lead_s:g} s at {c.ego_speed_limit_mps:g} m/s before the junction "
        f"({c.ego_approach_m:g} m of approach)",
        *_depart_lane(ego_edges[0], c.ego_from_edge, c.ego_from_lane),
        f"depart_pos_m = [{lo}, {hi}]",
        f"depart_speed_mps = {_speed_range(speeds[ego_edges[0]])}",
        "",
        "[obstacle]",
        'type = "obstacle"',
        "edges = [" + ", ".join(_q(e) for e in ob_edges) + "]",
        *_gap_lines(gap),
        *_depart_lane(ob_edges[0], c.obstacle_from_edge, c.obstacle_from_lane),
        f"speed_mps = {_speed_range(speeds[ob_edges[0]])}",
        "",
        "[maneuver]",
        'kind = "turn"',
        f"junction = {_q(c.junction_id)}",
        f"question = {_q(question)}",
        f"situation = {_q(situation)}",
        "post_maneuver_s = 2.0",
    ]
    if sumocfg is not None or traffic_routes:
        lines += ["", "[traffic]", *(f"# {n}" for n in traffic_note)]
        if traffic_routes:
            lines.append("routes = [" + ", ".join(_q(r) for r in traffic_routes) + "]")
            if traffic_additional:
                lines.append("additional = [" + ", ".join(_q(a) for a in traffic_additional) + "]")
        else:
            lines.append(f"sumocfg = {_q(str(sumocfg))}")
        lines.append(f"warmup_s = {warmup_s:g}   # simulated for the demand to fill the network before the ego enters")
    return "\n".join(lines) + "\n"


def write_scenarios(
    conflicts,
    out_dir,
    net_path,
    *,
    sumocfg=None,
    vclass: str = "passenger",
    lead_s: float = 5.0,
    gaps=None,
    cut_radius_m: float | None = None,
    cut_dir=None,
    warmup_s: float = WARMUP_S,
) -> tuple[list[WrittenScenario], list[Skipped]]:
    """Write ``out_dir/<slug>.toml`` for each conflict and ``out_dir/scan.rou.xml``; the files written and
    the conflicts that got none (crossings), with the reason. Slugs that collide get ``-2``, ``-3``, ...
    ``gaps``: conflict id -> ``(range, note)``, the calibrated arrival gaps (:func:`scenario_text`).
    With ``sumocfg`` and ``cut_radius_m``, each file's network and demand are cut to the conflict's
    surroundings into ``cut_dir`` (default ``out_dir/../cut``; module docstring)."""
    from lavqa_sumo.sim.netcut import check_radius

    gaps = gaps or {}
    if cut_radius_m is not None:
        check_radius(cut_radius_m)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    topo = network_topology(net_path)
    atomic_write_text(out / ROUTES_FILE, routes_text(vclass))
    network = _rel(Path(net_path), out)
    cfg = None if sumocfg is None else _rel(Path(sumocfg), out)
    written: list[WrittenScenario] = []
    skipped: list[Skipped] = []
    used: set[str] = set()
    for c in conflicts:
        if c.kind not in QUESTIONS:
            skipped.append(
                Skipped(
                    c.conflict_id,
                    c.kind,
                    c.junction_id,
                    c.ego_from_lane,
                    c.ego_to_lane,
                    c.obstacle_from_lane,
                    "no scenario file: the format's obstacle is a vehicle on edges; pedestrians come only "
                    "as [traffic] demand",
                )
            )
            continue
        slug = base = conflict_slug(c.conflict_id)
        n = 2
        while slug.lower() in used:
            slug, n = f"{base}-{n}", n + 1
        used.add(slug.lower())
        path = out / f"{slug}.toml"
        kw: dict = dict(
            name=slug,
            routes=ROUTES_FILE,
            sumocfg=cfg,
            lengths=topo.edge_lengths_m,
            speeds=topo.edge_speeds_mps,
            lead_s=lead_s,
            gap=gaps.get(c.conflict_id),
            warmup_s=warmup_s,
        )
        ego_edges = _ego_start(c, topo.edge_lengths_m, lead_s)[0]
        cut, error, note = None, "", ()
        if cut_radius_m is not None:
            cut_root = Path(cut_dir) if cut_dir is not None else out.parent / "cut"
            ob_edges = _obstacle_edges(c, topo.edge_lengths_m, topo.edge_speeds_mps, lead_s)
            cut, error = _cut(c, net_path, sumocfg, cut_root / slug, cut_radius_m, (ego_edges, ob_edges))
            note = _cut_note(cut, error, cut_radius_m, cfg, c.junction_id)
        traffic_note, network_note = (note, ()) if sumocfg is not None else ((), note)
        if cut is not None:
            text = scenario_text(
                c,
                network=_rel(cut.net, out),
                traffic_routes=(_rel(cut.demand, out),) if cut.demand is not None else (),
                traffic_additional=(_rel(cut.additional, out),) if cut.additional is not None else (),
                traffic_note=traffic_note,
                network_note=network_note,
                **kw,
            )
        else:
            text = scenario_text(c, network=network, traffic_note=traffic_note, network_note=network_note, **kw)
        atomic_write_text(path, text)
        written.append(WrittenScenario(c, path, cut, error))
    return written, skipped


def _cut(conflict: Conflict, net_path, sumocfg, folder: Path, radius_m: float, routes):
    """The conflict's cut (:func:`lavqa_sumo.sim.netcut.cut_conflict`), or None and why not."""
    from lavqa_sumo.core.config import InputError
    from lavqa_sumo.sim.netcut import cut_conflict, sumocfg_files

    route_files, additional = sumocfg_files(Path(sumocfg)) if sumocfg is not None else ((), ())
    try:
        cut = cut_conflict(
            net_path,
            conflict.junction_id,
            folder,
            radius_m,
            routes=routes,
            route_files=route_files,
            additional_files=additional,
        )
    except InputError as exc:
        return None, str(exc)
    return cut, ""


def _cut_note(cut: NetCut | None, error: str, radius_m: float, cfg: str | None, junction: str) -> tuple[str, ...]:
    if cut is None:
        return (f"Not cut ({error}): the whole network" + (" and demand." if cfg is not None else "."),)
    how = "netconvert" if cut.method == "netconvert" else "copied from the original's XML (netconvert changed it)"
    what = f"The demand of {cfg}" if cfg is not None else "The network"
    demand = f", {cut.vehicles_kept} of {cut.vehicles_total} vehicles and flows" if cfg is not None else ""
    lines = [
        f"{what} cut to {radius_m:g} m around junction {junction} (python -m lavqa_sumo.scan",
        f"--cut-radius-m; {how}): {cut.edges_kept} of {cut.edges_total} edges{demand};",
        f"right of way checked identical at {', '.join(cut.junctions_checked)}.",
    ]
    lines += [f"Left out: {d}" for d in cut.dropped]
    return tuple(lines)
