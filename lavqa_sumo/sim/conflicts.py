"""Every conflict situation of a SUMO network, for scenarios of one's own (issue 25: "point it at a whole
network"): :func:`list_conflicts` reads a ``.net.xml`` (or ``.net.xml.gz``) with sumolib and lists, junction by
junction, where an ego of a vehicle class meets a foe stream it must yield to or is only kept apart from by a
signal, as :class:`Conflict` rows, and what it had to leave out as :class:`Skipped` rows with the reason.

What it reads
-------------
Each junction's right-of-way table as netconvert writes it (``<request index response foes>``: sumolib keeps
the rows in ``Node._foes`` and ``Node._prohibits``; bit ``j`` counted from the right of row ``i`` is link
``j``), the junction's link indices (its ``incLanes`` in order, each lane's connections in order, pedestrian
links to a crossing after the vehicles', as SUMO numbers them), each connection's ``dir`` and ``state``, and
the signal programs (every program's phases, at the connection's ``linkIndex``). Work is per junction (its own
connections against each other), so a district of hundreds of junctions takes seconds.

Which connections
-----------------
An *ego connection* goes from a normal edge (never an internal one, id ``:...``) to a normal edge, is not a
turnaround (``dir`` ``t``/``T``), and the ego's vehicle class ``vclass`` may use its from-lane, its to-lane and
the connection itself (so bus-only, bicycle-only and tram lanes never yield an ego). A *foe connection* is the
same for ``obstacle_vclass`` (default ``passenger``: the obstacle is a car). Connections left out this way
are not listed as skipped (a city has thousands of bicycle and bus links).

A pair (ego link ``i``, foe link ``j``) is a *candidate* when the foes bit is set and the foe does not yield
to the ego (``response`` of ``j`` has no bit ``i``), and, unless the ego's link is signalized, the ego yields
to the foe (``response`` of ``i`` has bit ``j``). Two links at a zipper node (state ``Z``) yield to each other:
each is the other's candidate. Candidates are grouped by (ego from-edge, ego to-edge, foe from-edge, the *foe
approach*): one row per group, the kind decided in this order:

``merge``
    some candidate foe of the group feeds the ego's to-lane, and neither the ego's link nor that foe's is a
    full turn (``dir`` ``s``, or the partial ``L``/``R``): on-ramps, lane drops, zipper nodes. The ego is the
    link that yields (at a zipper both links are, in two rows). Obstacle: that foe.
``left_turn``
    the ego's link turns left (``dir`` ``l``), the foe approach is the opposite one (the foe's from-lane ends
    heading within 45 degrees of the reverse of the ego's), and some candidate foe from it goes straight
    (``dir`` ``s``). Obstacle: that straight link, on its innermost lane (highest lane index, the one next to
    the turn). At a signal only where a phase gives the left turn a permissive green (see *protected*).
``minor_entry_right``, ``minor_entry_straight``, ``minor_entry_left`` (three kinds, so ``--kinds`` picks one;
the ``turn`` column says the same)
    the ego's from-edge is a *minor approach*: none of its links at the junction is signalized and every one
    has a yielding state (``m`` minor, ``=`` equal, ``s`` stop, ``w`` all-way stop). Obstacle, among the
    group's candidate foes: the straight one (the priority road's through traffic), else one into the ego's
    to-lane, else into its to-edge, else the lowest link index. ``R``/``r`` is right, ``L``/``l`` left.
``crossing``
    the ego turns (``dir`` not ``s``) across a pedestrian crossing (an edge with ``function="crossing"``
    whose link is a foe of the ego's). One row per (ego edge pair, crossing). The obstacle columns name the
    crossing's edge and lane (its to-edge is empty): the pedestrians.

A group fitting none of these (e.g. a straight link kept from a crossing straight one only by the signal) is
not listed.

Signals: ``signalized`` and ``protected``
-----------------------------------------
``signalized``: the ego's link is controlled by a traffic light. ``protected``: a signal keeps the ego's
movement apart from the foe: no phase of any of its programs shows the ego's link a *permissive* green
(lowercase ``g``) while the foe's link shows green (``G`` or ``g``); so a movement only ever green together
with its foe as protected ``G``, or never green together with it at all, is protected. Unsignalized links
are never protected. Protected rows are skipped ("protected by signal ...") unless ``include_protected``, when
they are listed with ``protected = True`` (a red-light-runner situation).

The approach, and what is too short
-----------------------------------
The ego's approach is the road it drives straight up to the junction on: its from-edge, extended backwards
over each upstream junction where exactly one normal edge leads into it with an allowed straight-ish link
(``dir`` ``s``, ``L`` or ``R``) of priority state ``M`` (so it never yields there), and the upstream junction
has no traffic light; it stops at a loop and once the approach is ``max_approach_m`` long (default 300 m). Its
length ``ego_approach_m`` is the sum of those edges' lengths; ``ego_approach_edges`` lists them in driving
order (the from-edge last). The obstacle's approach is found the same way (a crossing has none: 0).

A conflict whose ego approach is shorter than the required length is skipped, with the numbers: the required
length is ``min_approach_m`` when given, else ``min_approach_s`` (default 5 s, the paper's time before the
maneuver) times the speed limit of the ego's from-lane, e.g. "ego approach 42.0 m < 5 s at 13.9 m/s = 69.4
m". The obstacle's approach must be as long by the same rule at its own from-lane's speed limit, so an
arrival gap can be timed along it.

Limits
------
The opposite approach is geometric (headings of the from-lanes' last segments), ``dir`` is netconvert's
classification, and the link numbering and the request rows are sumolib's private ``Node._incLanes``,
``Node._foes`` and ``Node._prohibits`` (a junction whose numbering does not match its table is skipped with
that reason). Straight passes over a crossing, a turn's yield to a foe's turn from a side approach at a
signal, and conflicts inside a junction's internal junctions are not listed. One row per edge pair and
approach: the lanes named are the representative ones (a left turn's leftmost lane, else the rightmost).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from lavqa_sumo.core.config import InputError

__all__ = [
    "KINDS",
    "Conflict",
    "Skipped",
    "ConflictList",
    "read_scan_net",
    "list_conflicts",
    "required_approach_m",
    "conflict_slug",
]

KINDS = ("left_turn", "minor_entry_right", "minor_entry_straight", "minor_entry_left", "merge", "crossing")
"""The kinds of conflict :func:`list_conflicts` lists (the module docstring gives each one's rule)."""

_MINOR_STATES = frozenset("m=sw")
_STRAIGHTISH = frozenset("sLR")
_TLS_NODE_TYPES = frozenset({"traffic_light", "traffic_light_unregulated", "traffic_light_right_on_red"})
_TURN = {"s": "straight", "l": "left", "L": "left", "r": "right", "R": "right"}


@dataclass(frozen=True)
class Conflict:
    """One conflict situation: an ego connection and the foe connection it meets at a junction."""

    conflict_id: str
    """Stable and readable: ``kind:junction:ego_from_lane>ego_to_lane:obstacle_from_lane``."""
    kind: str
    junction_id: str
    turn: str
    """The ego's turn: ``left``, ``right`` or ``straight`` (from its connection's ``dir``)."""
    ego_dir: str
    """netconvert's ``dir`` of the ego's connection."""
    ego_from_edge: str
    ego_to_edge: str
    ego_from_lane: str
    ego_to_lane: str
    obstacle_from_edge: str
    obstacle_to_edge: str
    """Empty for a crossing (the obstacle is its pedestrians)."""
    obstacle_from_lane: str
    obstacle_to_lane: str
    obstacle_dir: str
    ego_approach_m: float
    obstacle_approach_m: float
    ego_speed_limit_mps: float
    """The speed limit of the ego's from-lane."""
    obstacle_speed_limit_mps: float
    signalized: bool
    protected: bool
    ego_state: str
    """The ego's link state in the network (``m`` minor, ``M`` major, ``o``/``O`` signalized, ``Z`` zipper ...)."""
    ego_approach_edges: tuple[str, ...]
    """The ego's approach in driving order, its from-edge last."""
    obstacle_approach_edges: tuple[str, ...]
    junction_x_m: float = math.nan
    """The junction's position in the network's coordinates [m] (where maps and sumo-gui mark it)."""
    junction_y_m: float = math.nan
    ego_stop_x_m: float = math.nan
    """Where the ego's from-lane ends (its stop line) [m]: where a map marks this conflict, so that the
    conflicts of one junction are marks of their own."""
    ego_stop_y_m: float = math.nan

    @property
    def ego_edges(self) -> tuple[str, ...]:
        """The ego's route through the conflict: its approach, then its to-edge."""
        return self.ego_approach_edges + (self.ego_to_edge,)

    @property
    def obstacle_edges(self) -> tuple[str, ...]:
        """The obstacle's route (empty for a crossing's pedestrians)."""
        return self.obstacle_approach_edges + (self.obstacle_to_edge,) if self.obstacle_to_edge else ()


@dataclass(frozen=True)
class Skipped:
    """A conflict (or a junction) left out, and why."""

    conflict_id: str
    kind: str
    junction_id: str
    ego_from_lane: str
    ego_to_lane: str
    obstacle_from_lane: str
    reason: str


@dataclass(frozen=True)
class ConflictList:
    """What :func:`list_conflicts` found in one network."""

    net_path: str
    conflicts: tuple[Conflict, ...]
    skipped: tuple[Skipped, ...]
    junctions_scanned: int

    def by_kind(self) -> dict[str, int]:
        """Number of conflicts per kind (every kind, zero included)."""
        return {k: sum(c.kind == k for c in self.conflicts) for k in KINDS}


def read_scan_net(net_path):
    """The ``sumolib.net.Net`` of a ``.net.xml`` or ``.net.xml.gz`` with its internal edges, signal programs
    and pedestrian connections (the crossings' links); a missing, unreadable or empty file is an
    :class:`InputError` naming it."""
    import gzip
    import xml.sax
    import zlib

    import sumolib  # at the edge: reading the file

    p = Path(net_path)
    if not p.is_file():
        raise InputError(f"{net_path}: network file not found")
    try:
        net = sumolib.net.readNet(str(p), withInternal=True, withPrograms=True, withPedestrianConnections=True)
    except xml.sax.SAXParseException as exc:
        raise InputError(
            f"{net_path}: line {exc.getLineNumber()}, column {exc.getColumnNumber()}: malformed XML "
            f"(network file): {exc.getMessage()}"
        ) from None
    except (
        xml.sax.SAXException,
        OSError,
        EOFError,
        zlib.error,
        gzip.BadGzipFile,
        ValueError,
        KeyError,
        TypeError,
        AttributeError,
        IndexError,
    ) as exc:
        raise InputError(f"{net_path}: not a readable SUMO network: {type(exc).__name__}: {exc}") from None
    if not net.getEdges(withInternal=False):
        raise InputError(f"{net_path}: not a SUMO network (no edges)")
    return net


def required_approach_m(speed_mps: float, min_approach_s: float, min_approach_m: float | None) -> float:
    """The approach a conflict needs [m]: ``min_approach_m`` when given, else ``min_approach_s`` at ``speed_mps``."""
    return float(min_approach_m) if min_approach_m is not None else min_approach_s * speed_mps


def conflict_slug(conflict_id: str) -> str:
    """A file name for a conflict id: letters, digits, ``_``, ``-`` and ``.`` (``:`` and ``>`` become ``-``)."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", conflict_id).strip("-.") or "conflict"


def _bit(row: str, j: int) -> bool:
    return 0 <= j < len(row) and row[len(row) - 1 - j] == "1"


def _function(edge) -> str:
    return edge.getFunction() or ""


def _link_indices(net, node) -> dict | None:
    """Connection -> its link index at ``node`` (SUMO's numbering: ``incLanes`` in order, each lane's
    connections in order; links onto walking areas do not count), or None when it does not match the
    junction's request table."""
    out: dict = {}
    for lane_id in node._incLanes:
        try:
            lane = net.getLane(lane_id)
        except KeyError:
            return None
        for c in lane.getOutgoing():
            to_fn, from_fn = _function(c.getTo()), _function(c.getFrom())
            if to_fn == "walkingarea" or (from_fn == "walkingarea" and to_fn != "crossing"):
                continue
            out[c] = len(out)
    return out if len(out) == len(node._foes) and len(out) == len(node._prohibits) else None


def _usable(conn, vclass: str) -> bool:
    return (
        conn.getDirection() not in ("t", "T")
        and not conn.getFrom().getID().startswith(":")
        and not conn.getTo().getID().startswith(":")
        and conn.getFromLane().allows(vclass)
        and conn.getToLane().allows(vclass)
        and conn.allows(vclass)
    )


def _heading(lane) -> float:
    shape = lane.getShape()
    (x0, y0), (x1, y1) = shape[-2][:2], shape[-1][:2]
    return math.atan2(y1 - y0, x1 - x0)


def _opposite(lane_a, lane_b) -> bool:
    d = abs((_heading(lane_a) - _heading(lane_b) + math.pi) % (2 * math.pi) - math.pi)
    return d >= math.radians(135.0)


def _approach(edge, vclass: str, max_m: float) -> tuple[tuple[str, ...], float]:
    """The approach to ``edge``'s end: edges in driving order and their total length [m] (module docstring)."""
    edges = [edge]
    total = edge.getLength()
    seen = {edge.getID()}
    while total < max_m:
        first = edges[0]
        if first.getFromNode().getType() in _TLS_NODE_TYPES:
            break
        preds = set()
        for pred, conns in first.getIncoming().items():
            if pred.getID().startswith(":"):
                continue
            if any(
                c.getDirection() in _STRAIGHTISH and c.getState() == "M" and _usable(c, vclass) and c.getTLSID() == ""
                for c in conns
            ):
                preds.add(pred)
        if len(preds) != 1:
            break
        pred = preds.pop()
        if pred.getID() in seen:
            break
        seen.add(pred.getID())
        edges.insert(0, pred)
        total += pred.getLength()
    return tuple(e.getID() for e in edges), float(total)


def _phases(net, conn) -> list[str]:
    tls = conn.getTLSID()
    if not tls:
        return []
    try:
        programs = net.getTLSSecure(tls).getPrograms()
    except (KeyError, AttributeError):
        return []
    return [ph.state for prog in programs.values() for ph in prog.getPhases()]


def _protected(net, ego, foe) -> bool:
    """Whether a signal keeps ``ego`` from meeting ``foe``: no phase shows the ego a permissive ``g`` while the
    foe has green (``G``/``g``). Unsignalized: False."""
    if not ego.getTLSID():
        return False
    i, j = ego.getTLLinkIndex(), foe.getTLLinkIndex()
    foe_phases = _phases(net, foe) if foe.getTLSID() else []
    if foe.getTLSID() != ego.getTLSID():  # a foe under another (or no) signal: green at any time
        ego_phases = _phases(net, ego)
        return not any(0 <= i < len(s) and s[i] == "g" for s in ego_phases) or (
            bool(foe_phases) and not any(0 <= j < len(s) and s[j] in "Gg" for s in foe_phases)
        )
    for s in _phases(net, ego):
        if 0 <= i < len(s) and 0 <= j < len(s) and s[i] == "g" and s[j] in "Gg":
            return False
    return True


def _signal_reason(ego, foe) -> str:
    return (
        f"protected by signal {ego.getTLSID()}: no phase gives link {ego.getTLLinkIndex()} a permissive green "
        f"while link {foe.getTLLinkIndex()} is green"
    )


def _pick_ego(conns, kind: str):
    """The representative ego connection of an edge pair: a left turn's leftmost lane, else the rightmost."""
    key = lambda c: (c.getFromLane().getIndex(), c.getToLane().getIndex())  # noqa: E731
    return max(conns, key=key) if kind == "left_turn" else min(conns, key=key)


def list_conflicts(
    net_path,
    *,
    vclass: str = "passenger",
    obstacle_vclass: str = "passenger",
    min_approach_s: float = 5.0,
    min_approach_m: float | None = None,
    max_approach_m: float = 300.0,
    kinds=KINDS,
    junctions=None,
    include_protected: bool = False,
) -> ConflictList:
    """Every conflict of the network ``net_path`` for an ego of ``vclass`` (the rules are the module's
    docstring): the conflicts and the skipped ones sorted by id. ``kinds`` and ``junctions`` (ids) restrict
    the scan; an unknown kind or junction is an :class:`InputError`."""
    kinds = tuple(kinds)
    for k in kinds:
        if k not in KINDS:
            raise InputError(f"kinds: unknown kind {k!r} (known: {', '.join(KINDS)})")
    if not min_approach_s >= 0 or (min_approach_m is not None and not min_approach_m >= 0):
        raise InputError("min_approach: must be >= 0")
    net = read_scan_net(net_path)
    nodes = [n for n in net.getNodes() if n.getType() not in ("internal", "dead_end") and n._foes]
    if junctions is not None:
        ids = {n.getID() for n in net.getNodes()}
        for j in junctions:
            if j not in ids:
                raise InputError(f"junctions: {j!r}: no such junction in {net_path}")
        wanted = set(junctions)
        nodes = [n for n in nodes if n.getID() in wanted]
    conflicts: dict[str, Conflict] = {}
    skipped: dict[str, Skipped] = {}
    approach_cache: dict = {}

    def approach(edge, cls):
        key = (edge.getID(), cls)
        if key not in approach_cache:
            approach_cache[key] = _approach(edge, cls, max_approach_m)
        return approach_cache[key]

    for node in sorted(nodes, key=lambda n: n.getID()):
        _scan_junction(
            net,
            node,
            vclass,
            obstacle_vclass,
            set(kinds),
            include_protected,
            lambda v: required_approach_m(v, min_approach_s, min_approach_m),
            min_approach_s,
            min_approach_m,
            approach,
            conflicts,
            skipped,
        )
    return ConflictList(
        net_path=str(net_path),
        conflicts=tuple(conflicts[k] for k in sorted(conflicts)),
        skipped=tuple(skipped[k] for k in sorted(skipped)),
        junctions_scanned=len(nodes),
    )


def _scan_junction(
    net,
    node,
    vclass,
    obstacle_vclass,
    kinds,
    include_protected,
    required,
    min_approach_s,
    min_approach_m,
    approach,
    conflicts,
    skipped,
) -> None:
    jid = node.getID()
    index = _link_indices(net, node)
    if index is None:
        skipped[f"junction:{jid}"] = Skipped(
            f"junction:{jid}", "", jid, "", "", "", "its link numbering does not match its request table"
        )
        return
    response, foes_rows = node._prohibits, node._foes
    vehicle = {
        c: i for c, i in index.items() if _function(c.getFrom()) != "walkingarea" and _function(c.getTo()) != "crossing"
    }
    crossing_links = {c: i for c, i in index.items() if _function(c.getTo()) == "crossing"}
    egos = {c: i for c, i in vehicle.items() if _usable(c, vclass)}
    foes = {c: i for c, i in vehicle.items() if _usable(c, obstacle_vclass)}
    # a minor approach: none of its links signalized, every one yielding
    edge_states: dict = {}
    for c in vehicle:
        edge_states.setdefault(c.getFrom(), []).append(c)
    minor = {e for e, cs in edge_states.items() if all(not c.getTLSID() and c.getState() in _MINOR_STATES for c in cs)}

    # candidate foes per (ego from-edge, ego to-edge, foe from-edge)
    groups: dict = {}
    for ego, i in egos.items():
        for foe, j in foes.items():
            if foe is ego or not _bit(foes_rows[i], j):
                continue
            zipper = ego.getState() == "Z" and foe.getState() == "Z"
            if not zipper:
                if _bit(response[j], i):
                    continue  # the foe yields to the ego
                if not ego.getTLSID() and not _bit(response[i], j):
                    continue
            groups.setdefault((ego.getFrom(), ego.getTo(), foe.getFrom()), []).append((ego, foe))

    def add(kind, ego, foe, *, crossing=False):
        if kind not in kinds:
            return
        foe_from_lane = foe.getToLane() if crossing else foe.getFromLane()
        cid = f"{kind}:{jid}:{ego.getFromLane().getID()}>{ego.getToLane().getID()}:{foe_from_lane.getID()}"
        e_edges, e_len = approach(ego.getFrom(), vclass)
        if crossing:
            o_edges, o_len = (foe.getTo().getID(),), float(foe.getToLane().getLength())
        else:
            o_edges, o_len = approach(foe.getFrom(), obstacle_vclass)
        e_v = float(ego.getFromLane().getSpeed())
        o_v = float((foe.getToLane() if crossing else foe.getFromLane()).getSpeed())
        protected = _protected(net, ego, foe)
        c = Conflict(
            conflict_id=cid,
            kind=kind,
            junction_id=jid,
            turn=_TURN.get(ego.getDirection(), ego.getDirection()),
            ego_dir=ego.getDirection(),
            ego_from_edge=ego.getFrom().getID(),
            ego_to_edge=ego.getTo().getID(),
            ego_from_lane=ego.getFromLane().getID(),
            ego_to_lane=ego.getToLane().getID(),
            obstacle_from_edge=foe.getTo().getID() if crossing else foe.getFrom().getID(),
            obstacle_to_edge="" if crossing else foe.getTo().getID(),
            obstacle_from_lane=foe_from_lane.getID(),
            obstacle_to_lane="" if crossing else foe.getToLane().getID(),
            obstacle_dir="" if crossing else foe.getDirection(),
            ego_approach_m=round(e_len, 2),
            obstacle_approach_m=round(o_len, 2),
            ego_speed_limit_mps=round(e_v, 2),
            obstacle_speed_limit_mps=round(o_v, 2),
            signalized=bool(ego.getTLSID()),
            protected=protected,
            ego_state=ego.getState(),
            ego_approach_edges=e_edges,
            obstacle_approach_edges=o_edges,
            junction_x_m=round(float(node.getCoord()[0]), 2),
            junction_y_m=round(float(node.getCoord()[1]), 2),
            ego_stop_x_m=round(float(ego.getFromLane().getShape()[-1][0]), 2),
            ego_stop_y_m=round(float(ego.getFromLane().getShape()[-1][1]), 2),
        )

        def skip(reason):
            skipped[cid] = Skipped(cid, kind, jid, c.ego_from_lane, c.ego_to_lane, c.obstacle_from_lane, reason)

        if protected and not include_protected:
            return skip(_signal_reason(ego, foe))
        need = required(e_v)
        if e_len < need:
            return skip(f"ego approach {e_len:.1f} m < {_rule(min_approach_s, min_approach_m, e_v, need)}")
        if not crossing:
            need = required(o_v)
            if o_len < need:
                return skip(f"obstacle approach {o_len:.1f} m < {_rule(min_approach_s, min_approach_m, o_v, need)}")
        conflicts[cid] = c

    for (from_edge, to_edge, foe_edge), pairs in groups.items():
        ego_conns = sorted({e for e, _ in pairs}, key=lambda c: egos[c])
        dirs = {e.getDirection() for e in ego_conns}
        # merge: a foe into the ego's to-lane, neither a full turn
        merging = [
            (e, f)
            for e, f in pairs
            if f.getToLane() is e.getToLane() and e.getDirection() in _STRAIGHTISH and f.getDirection() in _STRAIGHTISH
        ]
        if merging:
            ego = _pick_ego({e for e, _ in merging}, "merge")
            foe = min((f for e, f in merging if e is ego), key=lambda f: foes[f])
            add("merge", ego, foe)
            continue
        if "l" in dirs:
            lefts = [(e, f) for e, f in pairs if e.getDirection() == "l" and f.getDirection() == "s"]
            lefts = [(e, f) for e, f in lefts if _opposite(e.getFromLane(), f.getFromLane())]
            if lefts:
                ego = _pick_ego({e for e, _ in lefts}, "left_turn")
                cands = [f for e, f in lefts if e is ego]
                foe = max(cands, key=lambda f: (f.getFromLane().getIndex(), -foes[f]))
                add("left_turn", ego, foe)
                continue
        if from_edge in minor:
            ego = _pick_ego(set(ego_conns), "minor")
            turn = _TURN.get(ego.getDirection())
            if turn is None:
                continue
            cands = [f for e, f in pairs if e is ego]
            foe = min(
                cands,
                key=lambda f: (
                    f.getDirection() != "s",
                    f.getToLane() is not ego.getToLane(),
                    f.getTo() is not ego.getTo(),
                    foes[f],
                ),
            )
            add(f"minor_entry_{turn}", ego, foe)

    # crossings: the ego's turns whose link is a foe of a crossing's link
    if "crossing" in kinds and crossing_links:
        pairs_by: dict = {}
        for ego, i in egos.items():
            if ego.getDirection() == "s":
                continue
            for cross, k in crossing_links.items():
                if _bit(foes_rows[i], k):
                    pairs_by.setdefault((ego.getFrom(), ego.getTo(), cross.getTo()), []).append((ego, cross))
        for (_, _, _), pairs in pairs_by.items():
            ego = _pick_ego({e for e, _ in pairs}, "crossing")
            cross = next(x for e, x in pairs if e is ego)
            add("crossing", ego, cross, crossing=True)


def _rule(min_approach_s: float, min_approach_m: float | None, v: float, need: float) -> str:
    if min_approach_m is not None:
        return f"min_approach_m {need:.1f} m"
    return f"{min_approach_s:g} s at {v:.1f} m/s = {need:.1f} m"
