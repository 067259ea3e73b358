"""A network and its demand cut to one conflict's surroundings with SUMO's own tools (issue 25, item 5), so
a trial with a district's demand steps the few hundred road users near the conflict, not thousands.

:func:`cut_conflict` writes ``<out>/{net.net.xml, demand.rou.xml[, additional.add.xml], cut.json}``:

1. **The area** (:func:`area_edges`): every normal edge with an end within ``radius_m`` of the conflict
   junction along the road graph (either direction of travel: Dijkstra over edge lengths), each kept
   whole, plus the ego's and the obstacle's routes whole, plus every edge at a junction those routes pass
   (so its right of way is computed from the same roads), plus every edge at a junction of a traffic light
   that controls a kept junction (so its program keeps its link indices).
2. **The network** (:func:`netconvert_cut`): ``netconvert -s NET --keep-edges.input-file ...
   --offset.disable-normalization true``: ids, coordinates and geometry as in the original. None of
   :data:`lavqa_sumo.sim.netbuild.NETCONVERT_OPTIONS`' other options is passed: they are for building
   from plain XML; re-reading a ``.net.xml`` takes its connections as they are and the net's own
   processing attributes (``junctionCornerDetail``, ``limitTurnSpeed``, ...). Junctions at the cut's edge
   lose roads and get new right of way; those inside must not: :func:`junction_logic` (the junction, its
   request/foes rows, the connections into and through it, its internal lanes, its signal program) of the
   conflict junction and of every junction on the two routes, and the lanes of the routes' edges
   (:func:`route_lanes`: length, shape), are compared with the original's. Where netconvert changed any
   (it re-computes a network of an older SUMO version: the A10KW district's, 0.27, gets new junction
   shapes and link states), the cut is made by :func:`extract_cut` instead, which copies the original's
   XML; a difference left is an :class:`InputError` (a cut that would change the conflict is never used).
3. **The demand** (:func:`cut_demand`): the route files through SUMO's ``tools/route/cutRoutes.py`` with
   ``--orig-net`` (the routes carry no exit times, so each vehicle's entry into the area is extrapolated
   from the original edges' lengths and speed limits: free flow; a congested district's vehicles enter
   somewhat earlier than they would have) and ``--disconnected-action keep`` (a route that leaves the area
   and comes back becomes one vehicle per part, ``<id>_part<i>``). Trips and flows given by ``from``/``to``
   (cutRoutes needs routes) are routed first with ``duarouter`` on the original network.
4. **The additional files** (:func:`filter_additional`): elements kept where everything they name is in
   the cut network (``poly``/``poi``, ``vType``, stops on kept lanes, ``tlLogic`` of kept signals);
   elements that write outputs (``edgeData``, ``timedEvent``, detectors, ...) and those that name
   cut-away edges are dropped, and :attr:`NetCut.dropped` says which and why.

Everything written is deterministic (the tools' generated header comments are removed), and a cut whose
inputs (files' contents, area, radius, tool versions) have not changed is not redone: ``cut.json`` holds
their fingerprint and is written last. A conflict whose area and inputs are those of a cut already beside
its folder (another conflict of the same junction, mostly) gets that cut's files, checked for its own routes.
"""

from __future__ import annotations

import gzip
import hashlib
import heapq
import io
import json
import os
import re
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.sim.netbuild import sumo_binary

__all__ = [
    "CUT_FORMAT",
    "NET_FILE",
    "DEMAND_FILE",
    "ADDITIONAL_FILE",
    "NetCut",
    "check_radius",
    "area_edges",
    "junction_logic",
    "route_lanes",
    "netconvert_cut",
    "extract_cut",
    "cut_demand",
    "filter_additional",
    "cut_conflict",
    "sumocfg_files",
]

CUT_FORMAT = 1
"""Bumped when the cut's rules change, so cached cuts are redone."""
NET_FILE = "net.net.xml"
DEMAND_FILE = "demand.rou.xml"
ADDITIONAL_FILE = "additional.add.xml"
_META = "cut.json"

_OUTPUT_ELEMENTS = frozenset(
    {
        "edgeData",
        "laneData",
        "meanData",
        "timedEvent",
        "e1Detector",
        "inductionLoop",
        "e2Detector",
        "laneAreaDetector",
        "e3Detector",
        "entryExitDetector",
        "instantInductionLoop",
        "edgeRelation",
        "tazRelation",
        "routeProbe",
        "vTypeProbe",
    }
)
"""Additional elements that only write output files: dropped (a trial writes none of them)."""
_ON_LANE = frozenset({"busStop", "trainStop", "containerStop", "parkingArea", "chargingStation", "overheadWire"})


@dataclass(frozen=True)
class NetCut:
    """A cut written by :func:`cut_conflict` (paths absolute)."""

    net: Path
    demand: Path | None
    """The cut demand (None: no route files were given)."""
    additional: Path | None
    """The kept additional elements (None: none)."""
    edges_kept: int
    edges_total: int
    vehicles_kept: int
    """Vehicles and flows in the cut demand."""
    vehicles_total: int
    """Vehicles and flows in the original route files."""
    dropped: tuple[str, ...] = ()
    """Additional elements left out, as ``file: element (reason) xN``."""
    cached: bool = False
    """Whether the cut was found already written (not redone)."""
    junctions_checked: tuple[str, ...] = field(default=())
    """Junctions whose logic was compared with the original's (all identical)."""
    method: str = "netconvert"
    """``netconvert``, or ``extract`` where netconvert changed a checked junction (:func:`extract_cut`)."""
    netconvert_changed: tuple[str, ...] = ()
    """The checked junctions netconvert's cut changed (``method == "extract"``)."""


def check_radius(radius_m: float) -> None:
    if not radius_m > 0:
        raise InputError(f"--cut-radius-m: must be > 0 (or off), got {radius_m:g}")


def sumocfg_files(sumocfg: Path) -> tuple[tuple[Path, ...], tuple[Path, ...]]:
    """A ``.sumocfg``'s ``route-files`` and ``additional-files``, resolved against its folder."""
    sumocfg = Path(sumocfg).resolve()
    try:
        root = ET.parse(sumocfg).getroot()
    except (OSError, ET.ParseError) as exc:
        raise InputError(f"{sumocfg}: not a readable sumocfg: {exc}") from None
    out: dict[str, list[Path]] = {"route-files": [], "additional-files": []}
    for tag, into in out.items():
        for elem in root.iter(tag):
            into += [(sumocfg.parent / f.strip()).resolve() for f in elem.get("value", "").split(",") if f.strip()]
    return tuple(out["route-files"]), tuple(out["additional-files"])


# --- 1. the area ------------------------------------------------------------------------------------------


def area_edges(net_path, junction_id: str, radius_m: float, routes=()) -> tuple[str, ...]:
    """The normal edges the cut keeps (module docstring, 1), sorted; ``routes``: edge lists kept whole."""
    from lavqa_sumo.sim.network import read_net

    check_radius(radius_m)
    net = read_net(net_path)
    if not net.hasNode(junction_id):
        raise InputError(f"{net_path}: junction {junction_id!r} not in the network")
    edges = net.getEdges(withInternal=False)
    adjacent: dict[str, list[tuple[float, str]]] = {}
    for e in edges:
        a, b = e.getFromNode().getID(), e.getToNode().getID()
        adjacent.setdefault(a, []).append((e.getLength(), b))
        adjacent.setdefault(b, []).append((e.getLength(), a))
    dist = {junction_id: 0.0}
    queue = [(0.0, junction_id)]
    while queue:
        d, n = heapq.heappop(queue)
        if d > dist[n] or d >= radius_m:
            continue
        for length, m in adjacent.get(n, ()):
            if d + length < dist.get(m, float("inf")):
                dist[m] = d + length
                heapq.heappush(queue, (d + length, m))
    keep = {
        e.getID()
        for e in edges
        if min(dist.get(e.getFromNode().getID(), radius_m), dist.get(e.getToNode().getID(), radius_m)) < radius_m
    }
    for route in routes:
        for eid in route:
            if not net.hasEdge(eid):
                raise InputError(f"{net_path}: edge {eid!r} not in the network")
        keep.update(route)

    # whole junctions: the conflict's, the routes', and every junction of a signal that has one whole
    def incident(n: str) -> set[str]:
        node = net.getNode(n)
        return {e.getID() for e in node.getIncoming() + node.getOutgoing() if e.getFunction() == ""}

    for n in {junction_id, *_route_nodes(net, routes)}:
        keep |= incident(n)
    tls_nodes = [
        {conn[0].getEdge().getToNode().getID() for conn in tls.getConnections()} for tls in net.getTrafficLights()
    ]
    while True:
        ends = {n for e in keep for n in (net.getEdge(e).getFromNode().getID(), net.getEdge(e).getToNode().getID())}
        whole = {n for n in ends if incident(n) <= keep}
        grow = [nodes for nodes in tls_nodes if nodes & whole and not nodes <= whole]
        if not grow:
            break
        for nodes in grow:
            for n in nodes:
                keep |= incident(n)
    return tuple(sorted(keep))


def _route_nodes(net, routes) -> list[str]:
    """The junctions a route passes (between two of its edges)."""
    return [net.getEdge(a).getToNode().getID() for r in routes for a in list(r)[:-1]]


# --- 2. the network ---------------------------------------------------------------------------------------


def junction_logic(net_path, junction_ids) -> dict[str, dict]:
    """Per junction: its ``<junction>`` attributes and ``<request>`` rows, the connections into and through
    it, its internal edges and lanes (ids, shapes, lengths, speeds), and the ``tlLogic`` of its signal: what
    must be identical in a cut for its right of way to be the original's. Read from the file's XML."""
    wanted = set(junction_ids)
    logic: dict[str, dict] = {j: {"junction": None, "connections": [], "internal": [], "tl": None} for j in wanted}
    edge_to: dict[str, str] = {}
    tls: dict[str, dict] = {}
    conns: list[dict] = []
    for _, elem in ET.iterparse(_xml(net_path)):
        tag = elem.tag
        if tag == "edge":
            fn = elem.get("function")
            if fn == "internal":
                j = elem.get("id", "")[1:].rsplit("_", 1)[0]
                if j in wanted:
                    logic[j]["internal"].append((dict(elem.attrib), [dict(lane.attrib) for lane in elem.iter("lane")]))
            elif elem.get("to") is not None:
                edge_to[elem.get("id", "")] = elem.get("to", "")
            elem.clear()
        elif tag == "junction":
            j = elem.get("id", "")
            if j in wanted:
                logic[j]["junction"] = (dict(elem.attrib), [dict(r.attrib) for r in elem.iter("request")])
            elem.clear()
        elif tag == "connection":
            conns.append(dict(elem.attrib))
        elif tag == "tlLogic":
            tls[elem.get("id", "")] = {
                "attrib": dict(elem.attrib),
                "phases": [dict(p.attrib) for p in elem.iter("phase")],
            }
            elem.clear()
    for c in conns:
        src = c.get("from", "")
        j = _junction_of(src) if src.startswith(":") else edge_to.get(src, "")
        if j in wanted:
            logic[j]["connections"].append(c)
            if c.get("tl") is not None:
                logic[j]["tl"] = tls.get(c["tl"])
    for j, d in logic.items():
        d["connections"].sort(key=lambda c: sorted(c.items()))
        d["internal"].sort(key=lambda e: e[0].get("id", ""))
    return logic


def route_lanes(net_path, edges) -> dict[str, dict]:
    """The lanes of ``edges`` (id -> their attributes: length, shape, speed, ...), from the file's XML."""
    wanted = set(edges)
    out = {}
    for _, elem in ET.iterparse(_xml(net_path)):
        if elem.tag == "edge":
            if elem.get("id") in wanted:
                out.update({lane.get("id", ""): dict(lane.attrib) for lane in elem.iter("lane")})
            elem.clear()
    return out


def _xml(path):
    """A network file to parse: ``.net.xml.gz`` unpacked as it is read."""
    return io.BytesIO(gzip.decompress(Path(path).read_bytes())) if str(path).endswith(".gz") else str(path)


def _strip_header(text: str) -> str:
    """A SUMO tool's output without its generated comment (date, options, paths), for determinism."""
    return re.sub(r"<!-- generated on.*?-->\s*", "", text, count=1, flags=re.S)


def netconvert_cut(net_path, keep_edges, out_path) -> None:
    """``netconvert -s NET`` keeping exactly ``keep_edges`` (ids and coordinates as they are) into
    ``out_path``; a netconvert error is an :class:`InputError` with its message."""
    out_path = Path(out_path)
    with tempfile.TemporaryDirectory() as tmp:
        keep_file = Path(tmp) / "keep.txt"
        keep_file.write_text("\n".join(keep_edges) + "\n")
        args = [
            sumo_binary("netconvert"),
            "-s",
            str(Path(net_path).resolve()),
            "--keep-edges.input-file",
            str(keep_file),
            "--offset.disable-normalization",
            "true",
            "--no-warnings",
            "true",
            "-o",
            str(Path(tmp) / NET_FILE),
        ]
        proc = subprocess.run(args, capture_output=True, text=True)
        if proc.returncode != 0:
            msg = (proc.stderr.strip().splitlines() or ["netconvert failed"])[-1]
            raise InputError(f"{net_path}: netconvert (cut): {msg}")
        atomic_write_text(out_path, _strip_header((Path(tmp) / NET_FILE).read_text()))


def _junction_of(special_id: str, parts: int = 1) -> str:
    """The junction of an internal edge (``:J_3``, crossing ``:J_c0``, walking area ``:J_w0``; ``parts=1``)
    or an internal junction (``:J_3_0``; ``parts=2``)."""
    return special_id[1:].rsplit("_", parts)[0]


def extract_cut(net_path, keep_edges, out_path) -> None:
    """The cut without re-computing anything: the original's XML with only ``keep_edges``, every junction
    whose roads are all kept (its internal lanes, request rows, connections and signal program) verbatim,
    and a junction at the cut's edge as a ``dead_end`` with its kept incoming lanes. Used where netconvert's
    re-computation would change a junction (:func:`cut_conflict`)."""
    keep = set(keep_edges)
    root = ET.parse(_xml(net_path)).getroot()
    incident: dict[str, set[str]] = {}
    for e in root.iter("edge"):
        if e.get("function") in (None, "normal", "connector"):
            for end in ("from", "to"):
                incident.setdefault(e.get(end, ""), set()).add(e.get("id", ""))
    ends = {n for n, es in incident.items() if es & keep}
    interior = {n for n in ends if incident[n] <= keep}
    edge_to = {e.get("id", ""): e.get("to", "") for e in root.iter("edge") if e.get("to") is not None}
    lanes: set[str] = set()
    out = ET.Element(root.tag, root.attrib)
    out.text, out.tail = root.text, root.tail
    signals: set[str] = set()
    for elem in list(root):
        tag = elem.tag
        if tag == "edge":
            eid = elem.get("id", "")
            special = elem.get("function") in ("internal", "crossing", "walkingarea")
            if (special and _junction_of(eid) in interior) or (not special and eid in keep):
                out.append(elem)
                lanes.update(lane.get("id", "") for lane in elem.iter("lane"))
        elif tag == "junction":
            jid = elem.get("id", "")
            if elem.get("type") == "internal":
                if _junction_of(jid, 2) in interior:
                    out.append(elem)
            elif jid in interior:
                out.append(elem)
            elif jid in ends:
                inc = [ln for ln in elem.get("incLanes", "").split() if ln.rsplit("_", 1)[0] in keep]
                attrib = {**elem.attrib, "type": "dead_end", "incLanes": " ".join(inc), "intLanes": ""}
                dead = ET.Element("junction", attrib)
                dead.tail = elem.tail
                out.append(dead)
        elif tag == "connection":
            src = elem.get("from", "")
            j = _junction_of(src) if src.startswith(":") else edge_to.get(src, "")
            to = elem.get("to", "")
            to_kept = to in keep or (to.startswith(":") and _junction_of(to) in interior)  # a walking area
            if j in interior and (src.startswith(":") or (src in keep and to_kept)):
                out.append(elem)
                if elem.get("tl") is not None:
                    signals.add(elem.get("tl", ""))
        elif tag == "roundabout":
            if set(elem.get("edges", "").split()) <= keep:
                out.append(elem)
        elif tag != "tlLogic":
            out.append(elem)
    for elem in root.iter("tlLogic"):
        if elem.get("id") in signals:
            out.append(elem)
    for lane_parent in out.iter("lane"):
        for neigh in list(lane_parent.iter("neigh")):
            if neigh.get("lane") not in lanes:
                lane_parent.remove(neigh)
    # tlLogic elements go where they were: before the junctions (SUMO reads them in any order, but a
    # network reads best as netconvert writes it)
    children = list(out)
    tl = [c for c in children if c.tag == "tlLogic"]
    rest = [c for c in children if c.tag != "tlLogic"]
    first_junction = next((i for i, c in enumerate(rest) if c.tag == "junction"), len(rest))
    out[:] = rest[:first_junction] + tl + rest[first_junction:]
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(out, encoding="unicode") + "\n"
    atomic_write_text(Path(out_path), text)


# --- 3. the demand ----------------------------------------------------------------------------------------


def _needs_routing(route_file: Path) -> bool:
    """Whether a route file has trips, or vehicles/flows given by ``from``/``to`` without a route."""
    for _, elem in ET.iterparse(str(route_file)):
        if elem.tag == "trip":
            return True
        if elem.tag in ("vehicle", "flow"):
            if elem.get("route") is None and elem.find("route") is None and elem.find("routeDistribution") is None:
                return True
            elem.clear()
    return False


def _count_moving(route_file: Path) -> int:
    return sum(1 for _, e in ET.iterparse(str(route_file)) if e.tag in ("vehicle", "flow", "trip", "person"))


def _tool_env() -> dict:
    import sumo

    return {**os.environ, "SUMO_HOME": str(sumo.SUMO_HOME)}


def _cut_routes_script() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME) / "tools" / "route" / "cutRoutes.py"


def _route(orig_net: Path, route_file: Path, out: Path) -> None:
    """``duarouter`` on the original network: a trips or from/to file as routes (cutRoutes needs them)."""
    args = [
        sumo_binary("duarouter"),
        "-n",
        str(orig_net),
        "--route-files",
        str(route_file),
        "-o",
        str(out),
        "--ignore-errors",
        "true",
        "--no-step-log",
        "true",
        "--no-warnings",
        "true",
        "--seed",
        "42",
        "--write-license",
        "false",
        "--alternatives-output",
        "NUL" if os.name == "nt" else "/dev/null",
    ]
    proc = subprocess.run(args, capture_output=True, text=True)
    if proc.returncode != 0:
        msg = (proc.stderr.strip().splitlines() or ["duarouter failed"])[-1]
        raise InputError(f"{route_file}: duarouter: {msg}")


def cut_demand(cut_net, orig_net, route_files, out_path, additional=()) -> int:
    """The vehicles of ``route_files`` (on ``orig_net``) inside ``cut_net`` with cutRoutes (module
    docstring, 3) into ``out_path``; the number of vehicles, flows and persons written."""
    orig_net = Path(orig_net).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        inputs = []
        for i, f in enumerate(route_files):
            f = Path(f).resolve()
            if _needs_routing(f):
                routed = Path(tmp) / f"routed_{i}.rou.xml"
                _route(orig_net, f, routed)
                f = routed
            inputs.append(str(f))
        out_tmp = Path(tmp) / DEMAND_FILE
        args = [
            sys.executable,
            str(_cut_routes_script()),
            str(Path(cut_net).resolve()),
            *inputs,
            "--orig-net",
            str(orig_net),
            "--disconnected-action",
            "keep",
            "-o",
            str(out_tmp),
        ]
        add = [str(Path(a).resolve()) for a in additional]
        if add:
            args += ["--additional-input", ",".join(add)]
        proc = subprocess.run(args, capture_output=True, text=True, env=_tool_env(), cwd=tmp)
        if proc.returncode != 0 or not out_tmp.is_file():
            msg = (proc.stderr.strip().splitlines() or proc.stdout.strip().splitlines() or ["failed"])[-1]
            raise InputError(f"cutRoutes.py: {msg}")
        text = _strip_header(out_tmp.read_text())
    atomic_write_text(Path(out_path), text)
    return _count_moving(Path(out_path))


# --- 4. the additional files ------------------------------------------------------------------------------


def filter_additional(files, cut_net, out_path) -> tuple[Path | None, tuple[str, ...]]:
    """The elements of the additional ``files`` that can stay in ``cut_net`` (module docstring, 4), written
    to ``out_path`` (None when there are none) and what was dropped (``file: element (reason) xN``)."""
    from lavqa_sumo.sim.network import read_net

    net = read_net(cut_net)
    edges = {e.getID() for e in net.getEdges(withInternal=False)}
    tls = {t.getID() for t in net.getTrafficLights()}
    kept: list[ET.Element] = []
    dropped: dict[tuple[str, str, str], int] = {}
    for f in files:
        f = Path(f)
        try:
            root = ET.parse(f).getroot()
        except (OSError, ET.ParseError) as exc:
            raise InputError(f"{f}: not a readable additional file: {exc}") from None
        for elem in root:
            if not isinstance(elem.tag, str):
                continue
            reason = _drop_reason(elem, edges, tls)
            if reason:
                key = (f.name, elem.tag, reason)
                dropped[key] = dropped.get(key, 0) + 1
            else:
                kept.append(elem)
    notes = tuple(f"{name}: {tag} ({why}) x{n}" for (name, tag, why), n in sorted(dropped.items()))
    if not kept:
        return None, notes
    root = ET.Element("additional")
    root.extend(kept)
    ET.indent(root, space="    ")
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    atomic_write_text(Path(out_path), text)
    return Path(out_path), notes


def _drop_reason(elem: ET.Element, edges: set, tls: set) -> str:
    tag = elem.tag
    if tag in _OUTPUT_ELEMENTS:
        return "writes an output file"
    if tag in ("poly", "poi"):
        lane = elem.get("lane")
        return "" if lane is None or lane.rsplit("_", 1)[0] in edges else "on a cut-away lane"
    if tag in ("vType", "vTypeDistribution", "location"):
        return ""
    if tag in _ON_LANE:
        return "" if elem.get("lane", "").rsplit("_", 1)[0] in edges else "on a cut-away lane"
    if tag == "tlLogic":
        return "" if elem.get("id") in tls else "a cut-away signal"
    return "not known to the cut"


# --- all of it, cached ------------------------------------------------------------------------------------


def _sha(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _tools_version() -> str:
    import sumo

    return str(getattr(sumo, "__version__", "")) + " " + _sha(_cut_routes_script())[:16]


def _differences(before: dict, after: dict) -> list[str]:
    return [j for j in sorted(before) if json.dumps(before[j], sort_keys=True) != json.dumps(after[j], sort_keys=True)]


def _area_key(fingerprint: dict) -> dict:
    """What makes two cuts' files the same: everything but the routes (checked for each)."""
    return {k: v for k, v in fingerprint.items() if k not in ("routes", "junction")}


def _same_area(out: Path, fingerprint: dict) -> Path | None:
    """A finished cut beside ``out`` (``out``'s parent) of the same area and inputs, if any."""
    key = _area_key(fingerprint)
    for meta in sorted(out.parent.glob(f"*/{_META}")):
        if meta.parent == out:
            continue
        try:
            other = json.loads(meta.read_text())
        except ValueError:
            continue
        if _area_key(other.get("fingerprint", {})) == key and all((meta.parent / n).is_file() for n in other["files"]):
            return meta.parent
    return None


def _reuse(sibling: Path, out: Path, meta_path: Path, fingerprint: dict, checked: tuple[str, ...]) -> NetCut:
    """``sibling``'s cut copied into ``out`` with this conflict's fingerprint and checked junctions."""
    meta = json.loads((sibling / _META).read_text())
    for name in meta["files"]:
        atomic_write_text(out / name, (sibling / name).read_text())
    meta["fingerprint"], meta["result"]["junctions_checked"] = fingerprint, list(checked)
    atomic_write_text(meta_path, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return _from_meta(out, meta["result"], cached=False)


def _from_meta(out: Path, r: dict, cached: bool) -> NetCut:
    return NetCut(
        net=out / NET_FILE,
        demand=out / DEMAND_FILE if r["demand"] else None,
        additional=out / ADDITIONAL_FILE if r["additional"] else None,
        edges_kept=r["edges_kept"],
        edges_total=r["edges_total"],
        vehicles_kept=r["vehicles_kept"],
        vehicles_total=r["vehicles_total"],
        dropped=tuple(r["dropped"]),
        cached=cached,
        junctions_checked=tuple(r["junctions_checked"]),
        method=r["method"],
        netconvert_changed=tuple(r["netconvert_changed"]),
    )


def cut_conflict(
    net_path,
    junction_id: str,
    out_dir,
    radius_m: float,
    *,
    routes=(),
    route_files=(),
    additional_files=(),
) -> NetCut:
    """Cut ``net_path`` and its demand (``route_files``, ``additional_files``) to ``radius_m`` around
    ``junction_id``, keeping ``routes`` (the ego's and the obstacle's edges) whole, into ``out_dir``
    (module docstring); reuses a cut already there with the same inputs."""
    check_radius(radius_m)
    net_path = Path(net_path).resolve()
    out = Path(out_dir)
    routes = tuple(tuple(r) for r in routes)
    keep = area_edges(net_path, junction_id, radius_m, routes)
    fingerprint = {
        "format": CUT_FORMAT,
        "tools": _tools_version(),
        "net_sha256": _sha(net_path),
        "junction": junction_id,
        "radius_m": radius_m,
        "routes": [list(r) for r in routes],
        "keep_sha256": hashlib.sha256("\n".join(keep).encode()).hexdigest(),
        "route_files": [[Path(f).name, _sha(Path(f))] for f in route_files],
        "additional_files": [[Path(f).name, _sha(Path(f))] for f in additional_files],
    }
    meta_path = out / _META
    if meta_path.is_file():
        try:
            meta: dict = json.loads(meta_path.read_text())
        except ValueError:
            meta = {}
        if meta.get("fingerprint") == fingerprint and all((out / n).is_file() for n in meta.get("files", [])):
            return _from_meta(out, meta["result"], cached=True)
    out.mkdir(parents=True, exist_ok=True)
    meta_path.unlink(missing_ok=True)
    from lavqa_sumo.sim.network import read_net

    checked = sorted({junction_id, *_route_nodes(read_net(net_path), routes)})
    route_edges = sorted({e for r in routes for e in r})

    def check(path: Path) -> list[str]:
        """What differs from the original: junctions by id, and ``lanes of the routes``."""
        changed = _differences(before, junction_logic(path, checked))
        return changed + (["lanes of the routes"] if route_lanes(path, route_edges) != lanes else [])

    before, lanes = junction_logic(net_path, checked), route_lanes(net_path, route_edges)
    sibling = _same_area(out, fingerprint)
    if sibling is not None and not check(sibling / NET_FILE):
        # another conflict's cut of the same area (a junction's conflicts): its files, checked for these routes
        return _reuse(sibling, out, meta_path, fingerprint, tuple(checked))
    method, netconvert_changed = "netconvert", ()
    netconvert_cut(net_path, keep, out / NET_FILE)
    changed = check(out / NET_FILE)
    if changed:  # netconvert re-computes what it reads (an older version's network): copy verbatim instead
        method, netconvert_changed = "extract", tuple(changed)
        extract_cut(net_path, keep, out / NET_FILE)
        changed = check(out / NET_FILE)
    if changed:
        raise InputError(
            f"{net_path}: the cut around junction {junction_id} changes the right of way at junction(s) "
            f"{', '.join(changed)}"
        )
    files = [NET_FILE]
    add_path, dropped = (None, ())
    if additional_files:
        add_path, dropped = filter_additional(additional_files, out / NET_FILE, out / ADDITIONAL_FILE)
        if add_path is not None:
            files.append(ADDITIONAL_FILE)
    kept_n = total_n = 0
    if route_files:
        kept_n = cut_demand(out / NET_FILE, net_path, route_files, out / DEMAND_FILE, additional_files)
        total_n = sum(_count_moving(Path(f)) for f in route_files)
        files.append(DEMAND_FILE)
    result = NetCut(
        net=out / NET_FILE,
        demand=out / DEMAND_FILE if route_files else None,
        additional=add_path,
        edges_kept=len(keep),
        edges_total=len(read_net(net_path).getEdges(withInternal=False)),
        vehicles_kept=kept_n,
        vehicles_total=total_n,
        dropped=dropped,
        junctions_checked=tuple(checked),
        method=method,
        netconvert_changed=netconvert_changed,
    )
    summary = {k: v for k, v in asdict(result).items() if k not in ("net", "cached")}
    summary["demand"] = result.demand is not None
    summary["additional"] = result.additional is not None
    meta = {"fingerprint": fingerprint, "files": files, "result": summary}
    atomic_write_text(meta_path, json.dumps(meta, indent=1, sort_keys=True) + "\n")
    return result
