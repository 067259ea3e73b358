"""Reading SUMO networks (the package's one reader of ``.net.xml``: sumolib), and the road network as the
prediction sees it: lane polylines and the paths a vehicle can take.

Each file is read once per process and modification time (:func:`read_net`); out come plain data: the
topology a scenario is checked against (:func:`network_topology`), the lanes the maps are drawn on
(:func:`lane_shapes`) and the :class:`RoadGraph` of the prediction. From each
lane, one :class:`Path` per outgoing connection, through the junction's internal lanes to the next
lane, then onwards (straight on where there is a choice) until the path is ``MIN_PATH_LENGTH_M``
long; from an internal lane, the one path it is already on. :meth:`RoadGraph.match` map-matches an
estimated pose to a lane (nearest lane whose direction agrees within 60 degrees), so the prediction
uses the tracker's estimate, never SUMO's truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path as FsPath

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.jit import JIT, njit

__all__ = [
    "Path",
    "RoadGraph",
    "NetworkTopology",
    "read_net",
    "network_topology",
    "route_gap_m",
    "junction_lanes",
    "load_road_graph",
    "lane_shapes",
    "route_corridor",
    "route_path",
    "MIN_PATH_LENGTH_M",
]

MIN_PATH_LENGTH_M = 200.0
"""Paths are extended along the network to at least this length [m] (then straight on)."""
_MAX_HEADING_MISMATCH_RAD = np.radians(60.0)
_GRID_CELL_M = 20.0
""":meth:`RoadGraph.match`'s cells, and how near a segment must be to be found among its cell's."""


@njit
def _nearest_kernel(seg_a, seg_d, seg_l2, seg_heading, idx, x, y, heading, max_mismatch, within2):  # pragma: no cover
    """:meth:`RoadGraph._nearest` compiled: over the segments ``idx`` (ascending), the first of the least
    squared distance among those whose heading is within ``max_mismatch``, if that is below ``within2``
    (else -1); the arithmetic of :func:`_closest_on_segments` and the numpy path, element by element."""
    best, best_i = math.inf, -1
    two_pi = 2 * np.pi
    for q in range(idx.shape[0]):
        i = idx[q]
        mismatch = abs((heading - seg_heading[i] + np.pi) % two_pi - np.pi)
        if not mismatch <= max_mismatch:
            continue
        ax, ay, dx, dy = seg_a[i, 0], seg_a[i, 1], seg_d[i, 0], seg_d[i, 1]
        t = ((x - ax) * dx + (y - ay) * dy) / seg_l2[i]
        t = min(max(t, 0.0), 1.0)
        ex, ey = x - ax - t * dx, y - ay - t * dy
        d2 = ex * ex + ey * ey
        if d2 < best:
            best, best_i = d2, i
    if best_i < 0 or not best < within2:
        return -1
    return best_i


def _closest_on_segments(a, d, x, y):
    """For segments ``a -> a + d`` (S, 2): the parameter t in [0, 1] of the closest point to (x, y) and
    the squared distance to it."""
    l2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-24)
    t = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / l2, 0.0, 1.0)
    return t, (x - a[:, 0] - t * d[:, 0]) ** 2 + (y - a[:, 1] - t * d[:, 1]) ** 2


@dataclass(frozen=True, eq=False)
class Path:
    """A polyline a vehicle can follow: lane ids, points (N, 2), arc length (N,), segment headings (N-1,)."""

    lanes: tuple[str, ...]
    points: np.ndarray
    s_m: np.ndarray
    heading_rad: np.ndarray
    curvature_1pm: np.ndarray
    """|curvature| at each vertex [1/m] (0 at the ends)."""

    @staticmethod
    def from_points(lanes, pts) -> "Path":
        pts = np.asarray(pts, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-6])
        pts = pts[keep]
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        s = np.concatenate([[0.0], np.cumsum(length)])
        heading = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
        curv = np.zeros(len(pts))
        if len(pts) > 2:
            curv[1:-1] = np.abs(np.diff(heading)) / (0.5 * (length[:-1] + length[1:]))
        return Path(tuple(lanes), pts, s, heading, curv)

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Each segment's start point and direction vector (N-1, 2), computed once per path."""
        return self.points[:-1], np.diff(self.points, axis=0)

    def project(self, x: float, y: float) -> tuple[float, float, float]:
        """Arc length, signed lateral offset (left positive) and path heading at the closest point."""
        a, d = self._segments
        t, dist2 = _closest_on_segments(a, d, x, y)
        i = int(np.argmin(dist2))
        px, py = a[i, 0] + t[i] * d[i, 0], a[i, 1] + t[i] * d[i, 1]
        h = self.heading_rad[i]
        lateral = -(x - px) * np.sin(h) + (y - py) * np.cos(h)
        return float(self.s_m[i] + t[i] * (self.s_m[i + 1] - self.s_m[i])), float(lateral), float(h)

    def at(self, s_m):
        """Points (..., 2) and headings (...) at arc lengths ``s_m``; straight on beyond either end."""
        s_m = np.asarray(s_m, dtype=float)
        i = np.clip(np.searchsorted(self.s_m, s_m, side="right") - 1, 0, len(self.heading_rad) - 1)
        h = self.heading_rad[i]
        ds = s_m - self.s_m[i]
        base = self.points[i]
        return np.stack([base[..., 0] + ds * np.cos(h), base[..., 1] + ds * np.sin(h)], axis=-1), h

    def max_curvature_ahead(self, s0_m: float, distance_m: float) -> float:
        """Largest |curvature| of the vertices between ``s0_m`` and ``s0_m + distance_m`` [1/m]."""
        m = (self.s_m >= s0_m) & (self.s_m <= s0_m + distance_m)
        return float(self.curvature_1pm[m].max()) if m.any() else 0.0


@dataclass(frozen=True, eq=False)
class RoadGraph:
    """Lanes and paths of one network."""

    lane_ids: tuple[str, ...]
    seg_a: np.ndarray
    seg_d: np.ndarray
    seg_lane: np.ndarray
    seg_heading: np.ndarray
    paths_from: dict

    def match(self, x: float, y: float, heading_rad: float) -> str | None:
        """The lane an estimated pose is on: nearest lane with a direction within 60 degrees.

        First among the segments near the pose (:attr:`_grid`): when the nearest of them that fits is within
        ``_GRID_CELL_M`` it is the nearest of all (every other segment is farther), and the same one (the
        same arithmetic elementwise, the first of equals); else, and off the grid, all segments."""
        finite = math.isfinite(x) and math.isfinite(y)
        cell = self._grid.get((math.floor(x / _GRID_CELL_M), math.floor(y / _GRID_CELL_M))) if finite else None
        if cell is not None:
            i = self._nearest(cell, x, y, heading_rad)
            if i >= 0:
                return self.lane_ids[self.seg_lane[i]]
        i = self._nearest(None, x, y, heading_rad)
        return None if i < 0 else self.lane_ids[self.seg_lane[i]]

    def _nearest(self, idx, x: float, y: float, heading_rad: float) -> int:
        """The nearest fitting segment among ``idx`` (ascending; None: all), or -1: none fits, or (among
        ``idx``) the nearest is not provably within the grid's reach."""
        if JIT and math.isfinite(heading_rad) and math.isfinite(x) and math.isfinite(y):
            every = idx is None
            k = _nearest_kernel(
                self.seg_a, self.seg_d, self._seg_l2, self.seg_heading, self._all if every else idx,
                float(x), float(y), float(heading_rad), float(_MAX_HEADING_MISMATCH_RAD),
                math.inf if every else _GRID_CELL_M * _GRID_CELL_M * (1 - 1e-9),
            )  # fmt: skip
            return int(k)
        a, d, h = (
            (self.seg_a, self.seg_d, self.seg_heading)
            if idx is None
            else (self.seg_a[idx], self.seg_d[idx], self.seg_heading[idx])
        )
        _, dist2 = _closest_on_segments(a, d, x, y)
        mismatch = np.abs((heading_rad - h + np.pi) % (2 * np.pi) - np.pi)
        dist2 = np.where(mismatch <= _MAX_HEADING_MISMATCH_RAD, dist2, np.inf)
        k = int(np.argmin(dist2))
        if not np.isfinite(dist2[k]):
            return -1
        if idx is None:
            return k
        return int(idx[k]) if dist2[k] < _GRID_CELL_M * _GRID_CELL_M * (1 - 1e-9) else -1

    @cached_property
    def _all(self) -> np.ndarray:
        return np.arange(len(self.seg_a), dtype=np.int64)

    @cached_property
    def _seg_l2(self) -> np.ndarray:
        """Each segment's squared length (floored), as :func:`_closest_on_segments` computes it."""
        return np.maximum(np.einsum("ij,ij->i", self.seg_d, self.seg_d), 1e-24)

    @cached_property
    def _grid(self) -> dict:
        """Square cells of ``_GRID_CELL_M`` -> the ascending indices of the segments whose bounding box
        meets the cell grown by ``_GRID_CELL_M``: every segment within that of a point in the cell."""
        lo = np.minimum(self.seg_a, self.seg_a + self.seg_d) - _GRID_CELL_M
        hi = np.maximum(self.seg_a, self.seg_a + self.seg_d) + _GRID_CELL_M
        c0, c1 = np.floor(lo / _GRID_CELL_M).astype(np.int64), np.floor(hi / _GRID_CELL_M).astype(np.int64)
        cells: dict[tuple[int, int], list[int]] = {}
        for i, (x0, y0, x1, y1) in enumerate(np.column_stack([c0, c1]).tolist()):
            for cx in range(x0, x1 + 1):
                for cy in range(y0, y1 + 1):
                    cells.setdefault((cx, cy), []).append(i)
        return {k: np.asarray(v, dtype=np.int64) for k, v in cells.items()}

    def paths(self, lane_id: str) -> tuple[Path, ...]:
        return self.paths_from.get(lane_id, ())


def _chain_to_normal(net, conn):
    """Lanes from a connection's via lane(s) to its destination lane."""
    lanes = []
    via = conn.getViaLaneID()
    while via:
        lanes.append(net.getLane(via))
        nxt = lanes[-1].getOutgoing()
        via = nxt[0].getViaLaneID() if nxt else ""
    lanes.append(conn.getToLane())
    return lanes


def _extend(net, lanes):
    total = sum(ln.getLength() for ln in lanes)
    while total < MIN_PATH_LENGTH_M:
        out = lanes[-1].getOutgoing()
        if not out:
            break
        conn = next((c for c in out if c.getDirection() == "s"), out[0])
        nxt = _chain_to_normal(net, conn)
        if any(ln in lanes for ln in nxt):
            break
        lanes += nxt
        total += sum(ln.getLength() for ln in nxt)
    return lanes


def _path(lanes) -> Path:
    pts = [p for lane in lanes for p in lane.getShape()]
    return Path.from_points([ln.getID() for ln in lanes], pts)


@lru_cache(maxsize=16)
def _read_net(path: str, mtime_ns: int):
    import xml.sax

    import sumolib  # at the edge: reading the file

    try:
        return sumolib.net.readNet(path, withInternal=True)
    except xml.sax.SAXParseException as exc:
        raise InputError(
            f"{path}: line {exc.getLineNumber()}, column {exc.getColumnNumber()}: malformed XML "
            f"(network file): {exc.getMessage()}"
        ) from None
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: not a readable SUMO network: {type(exc).__name__}: {exc}") from None


def read_net(net_path):
    """The ``sumolib.net.Net`` of a ``.net.xml`` with its internal lanes (cached per file and modification
    time); a missing or malformed file is an :class:`InputError` naming it (and the line)."""
    p = FsPath(net_path).resolve()
    if not p.is_file():
        raise InputError(f"{p}: network file not found")
    return _read_net(str(p), p.stat().st_mtime_ns)


@dataclass(frozen=True, eq=False)
class NetworkTopology:
    """What a scenario is checked against: the normal (non-internal) edges of a network."""

    edge_lengths_m: dict
    """Edge id -> its shortest lane's length [m]."""
    edge_speeds_mps: dict
    """Edge id -> its fastest lane's speed limit [m/s]."""
    connections: frozenset
    """``(from_edge, to_edge)`` pairs that a vehicle can drive."""
    edge_lanes: dict
    """Edge id -> its lane shapes, tuple of (N, 2) arrays."""


@lru_cache(maxsize=32)
def _topology(path: str, mtime_ns: int) -> NetworkTopology:
    net = _read_net(path, mtime_ns)
    edges = [e for e in net.getEdges(withInternal=False)]
    if not edges:
        raise InputError(f"{path}: not a SUMO network (no edges)")
    lengths: dict[str, float] = {}
    speeds: dict[str, float] = {}
    lanes: dict[str, tuple] = {}
    conns: set[tuple[str, str]] = set()
    for e in edges:
        if not e.getLanes():
            raise InputError(f"{path}: edge {e.getID()!r} has no lanes")
        lengths[e.getID()] = min(lane.getLength() for lane in e.getLanes())
        speeds[e.getID()] = max(lane.getSpeed() for lane in e.getLanes())
        lanes[e.getID()] = tuple(np.asarray(lane.getShape(), dtype=float) for lane in e.getLanes())
        conns.update((e.getID(), to.getID()) for to in e.getOutgoing())
    return NetworkTopology(lengths, speeds, frozenset(conns), lanes)


def network_topology(net_path) -> NetworkTopology:
    """The :class:`NetworkTopology` of a ``.net.xml`` (cached per file and modification time)."""
    p = FsPath(net_path).resolve()
    read_net(p)  # the file's own errors first
    return _topology(str(p), p.stat().st_mtime_ns)


def route_junctions(net_path, edges) -> tuple[tuple[str, str], ...]:
    """``(junction id, direction)`` of each junction a route passes, in order: the direction of the
    connection it takes there, as netconvert classifies it (``s`` straight, ``l``/``r`` left/right,
    ``L``/``R`` partly, ``t`` turnaround; the most common over the connections' lanes)."""
    net = read_net(net_path)
    out = []
    for a, b in zip(edges, edges[1:]):
        ea, eb = net.getEdge(a), net.getEdge(b)
        dirs = [c.getDirection() for c in ea.getConnections(eb)] or ["s"]
        out.append((ea.getToNode().getID(), max(set(dirs), key=dirs.count)))
    return tuple(out)


def junction_lanes(net_path, edges, junction: str) -> tuple[str, ...]:
    """The internal lanes a route takes through ``junction``: every via lane of the connections from its
    edge into the junction to its next edge (each lane's, in order, with their internal-junction
    continuations); empty where the route does not pass it."""
    net = read_net(net_path)
    out: list[str] = []
    for a, b in zip(edges, edges[1:]):
        ea, eb = net.getEdge(a), net.getEdge(b)
        if ea.getToNode().getID() != junction:
            continue
        for conn in ea.getConnections(eb):
            out += [ln.getID() for ln in _chain_to_normal(net, conn)[:-1] if ln.getID() not in out]
    return tuple(out)


def route_gap_m(topology: NetworkTopology, edges_a, edges_b) -> float | None:
    """Smallest distance [m] between the lanes of two routes (shapely's exact distance of their lane
    shapes); None where a route has no lane shapes."""
    from shapely.geometry import MultiLineString

    def lines(edges):
        shapes = [s for e in edges for s in topology.edge_lanes.get(e, ()) if len(s) >= 2]
        return MultiLineString([s.tolist() for s in shapes]) if shapes else None

    a, b = lines(edges_a), lines(edges_b)
    if a is None or b is None:
        return None
    return float(a.distance(b))


@lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int) -> RoadGraph:
    net = _read_net(path, mtime_ns)
    lanes = [ln for e in net.getEdges(withInternal=True) for ln in e.getLanes()]
    paths_from = {}
    for lane in lanes:
        if lane.getID().startswith(":"):
            out = lane.getOutgoing()
            chains = [[lane] + _chain_to_normal(net, out[0])] if out else [[lane]]
        else:
            out = lane.getOutgoing()
            chains = [[lane] + _chain_to_normal(net, c) for c in out] or [[lane]]
        paths_from[lane.getID()] = tuple(_path(_extend(net, c)) for c in chains)
    ids = tuple(ln.getID() for ln in lanes)
    a, d, owner = [], [], []
    for i, lane in enumerate(lanes):
        pts = np.asarray(lane.getShape(), dtype=float)
        a.append(pts[:-1])
        d.append(np.diff(pts, axis=0))
        owner.append(np.full(len(pts) - 1, i))
    a, d, owner = np.concatenate(a), np.concatenate(d), np.concatenate(owner)
    keep = np.einsum("ij,ij->i", d, d) > 1e-12
    return RoadGraph(ids, a[keep], d[keep], owner[keep], np.arctan2(d[keep, 1], d[keep, 0]), paths_from)


def load_road_graph(net_path) -> RoadGraph:
    """The :class:`RoadGraph` of a ``.net.xml`` (cached per file and modification time)."""
    p = FsPath(net_path).resolve()
    return _load(str(p), p.stat().st_mtime_ns)


@lru_cache(maxsize=16)
def _lane_shapes(path: str, mtime_ns: int, vclass: str) -> tuple:
    net = _read_net(path, mtime_ns)
    return tuple(
        (np.asarray(lane.getShape(), dtype=float), float(lane.getWidth()))
        for edge in net.getEdges(withInternal=True)
        for lane in edge.getLanes()
        if lane.allows(vclass) and len(lane.getShape()) >= 2
    )


def lane_shapes(net_path, vclass: str = "passenger") -> tuple:
    """``(shape (N, 2), width_m)`` of every lane (internal ones included) that ``vclass`` may use, in
    driving direction (cached per file and modification time); what :func:`lavqa_sumo.risk.licom.lane_poses`
    and the figures draw the road from."""
    p = FsPath(net_path).resolve()
    return _lane_shapes(str(p), p.stat().st_mtime_ns, vclass)


@lru_cache(maxsize=64)
def _route_corridor(path: str, mtime_ns: int, edges: tuple[str, ...], vclass: str) -> tuple:
    net = _read_net(path, mtime_ns)
    lanes: list = []
    for i, eid in enumerate(edges):
        edge = net.getEdge(eid)
        lanes.extend(lane for lane in edge.getLanes() if lane.allows(vclass))
        if i + 1 < len(edges):  # the junction's internal lanes from this edge to the next
            for conn in edge.getConnections(net.getEdge(edges[i + 1])):
                if conn.getFromLane().allows(vclass):
                    lanes.extend(_chain_to_normal(net, conn)[:-1])
    seen: dict = {}
    for lane in lanes:
        seen.setdefault(lane.getID(), lane)
    return tuple((np.asarray(lane.getShape(), dtype=float), float(lane.getWidth())) for lane in seen.values())


def route_corridor(net_path, edges, vclass: str = "passenger") -> tuple:
    """``(shape (N, 2), width_m)`` of every lane a vehicle of ``vclass`` on the route ``edges`` can be on:
    the lanes of its edges it may use (not their sidewalks) and the internal lanes of the connections
    between them (cached per file)."""
    p = FsPath(net_path).resolve()
    read_net(p)
    return _route_corridor(str(p), p.stat().st_mtime_ns, tuple(edges), vclass)


def _depart_lane(net, edges: tuple[str, ...], depart_lane: str, vclass: str):
    """The lane of ``edges[0]`` a vehicle inserted with SUMO's ``departLane`` starts on, in an empty
    network: a lane index as given; ``first`` the rightmost lane it may use; ``best`` the rightmost of
    those that lead on to the route's next edge without a lane change."""
    lanes = net.getEdge(edges[0]).getLanes()
    if depart_lane.isdigit():
        i = int(depart_lane)
        if i >= len(lanes):
            raise ValueError(f"edge {edges[0]!r} has no lane {i}")
        return lanes[i]
    usable = [lane for lane in lanes if lane.allows(vclass)] or list(lanes)
    if depart_lane == "best" and len(edges) > 1:
        leading = [
            lane for lane in usable if any(c.getToLane().getEdge().getID() == edges[1] for c in lane.getOutgoing())
        ]
        usable = leading or usable
    return usable[0]


@lru_cache(maxsize=64)
def _route_path(path: str, mtime_ns: int, edges: tuple[str, ...], depart_lane: str, vclass: str) -> Path:
    net = _read_net(path, mtime_ns)
    lanes = [_depart_lane(net, edges, depart_lane, vclass)]
    for nxt in edges[1:]:
        conns = [c for c in lanes[-1].getOutgoing() if c.getToLane().getEdge().getID() == nxt]
        if not conns:  # another lane of the edge leads on: take the first connection of the edge
            conns = [
                c
                for c in net.getEdge(lanes[-1].getEdge().getID()).getConnections(net.getEdge(nxt))
                if c.getFromLane().allows(vclass)
            ]
        lanes.extend(_chain_to_normal(net, conns[0]))
    return _path(lanes)


def route_path(net_path, edges, depart_lane: str = "first", vclass: str = "passenger") -> Path:
    """The :class:`Path` a vehicle of ``vclass`` inserted on ``edges[0]`` with SUMO's ``departLane``
    (:func:`_depart_lane`) follows along the route: its lane, then through each junction to the next
    edge, staying on the lanes its connections lead to (cached per file); arc length from the start of
    the first lane, SUMO's ``departPos``."""
    p = FsPath(net_path).resolve()
    read_net(p)
    return _route_path(str(p), p.stat().st_mtime_ns, tuple(edges), depart_lane, vclass)
