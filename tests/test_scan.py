"""Pointing the tool at a whole network (issue 25): ``lavqa_sumo.sim.conflicts.list_conflicts`` lists the
conflicts of small networks built with netconvert here, by kind, against counts derived from how each
network is built; ``lavqa_sumo.scenario.generate`` writes a scenario file for each that loads; and
``python -m lavqa_sumo.scan`` writes the tables and answers bad input with one line and exit code 2.

The counts follow the traffic rules of right-hand traffic, not the code: at a priority junction a left turn
yields to oncoming straight traffic, a minor road yields to the priority road's traffic whose path it
crosses or merges into, a right turn from the minor road only to the stream coming from its left (the one
it merges into), an on-ramp to the main road's lane it feeds, both roads at a zipper node to each other."""

from __future__ import annotations

import csv
import gzip
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections import Counter
from pathlib import Path

import pytest

from lavqa_sumo import scan
from lavqa_sumo.core.config import Range
from lavqa_sumo.scenario.generate import write_scenarios
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.conflicts import KINDS, list_conflicts
from lavqa_sumo.sim.netbuild import NETCONVERT_OPTIONS, sumo_binary
from lavqa_sumo.study.scan import CONFLICT_COLUMNS

PROG = "python -m lavqa_sumo.scan"


def _node(nid, x, y, kind):
    return f'  <node id="{nid}" x="{x}" y="{y}" type="{kind}"/>'


def _edge(eid, a, b, prio, lanes=1, speed=13.89, extra=""):
    return f'  <edge id="{eid}" from="{a}" to="{b}" priority="{prio}" numLanes="{lanes}" speed="{speed}" {extra}/>'


def _build(folder: Path, name: str, nodes: list[str], edges: list[str], connections: str = "") -> Path:
    """netconvert of plain XML in ``folder``, with the options of the built-in networks."""
    (folder / f"{name}.nod.xml").write_text("<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
    (folder / f"{name}.edg.xml").write_text("<edges>\n" + "\n".join(edges) + "\n</edges>\n")
    args = [sumo_binary("netconvert"), "-n", f"{name}.nod.xml", "-e", f"{name}.edg.xml"]
    if connections:
        (folder / f"{name}.con.xml").write_text(f"<connections>\n{connections}\n</connections>\n")
        args += ["-x", f"{name}.con.xml"]
    done = subprocess.run(
        args + list(NETCONVERT_OPTIONS) + ["-o", f"{name}.net.xml"], cwd=folder, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return folder / f"{name}.net.xml"


def _two_way(a, b, prio, **kw):
    return [_edge(f"{a}{b}", a, b, prio, **kw), _edge(f"{b}{a}", b, a, prio, **kw)]


@pytest.fixture(scope="module")
def nets(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scan_nets")
    out = {}
    # grid: W - P - T - E along a priority road (priority 3), 200 m apart; P a priority junction with
    # minor arms N and S (priority 1, 200 m), T a traffic light with a 200 m south arm and a 40 m north arm
    out["grid"] = _build(
        folder,
        "grid",
        [
            _node("W", -200, 0, "dead_end"),
            _node("P", 0, 0, "priority"),
            _node("T", 200, 0, "traffic_light"),
            _node("E", 400, 0, "dead_end"),
            _node("N", 0, 200, "dead_end"),
            _node("S", 0, -200, "dead_end"),
            _node("TN", 200, 40, "dead_end"),
            _node("TS", 200, -200, "dead_end"),
        ],
        [
            *_two_way("W", "P", 3),
            *_two_way("P", "T", 3),
            *_two_way("T", "E", 3),
            *_two_way("N", "P", 1),
            *_two_way("S", "P", 1),
            *_two_way("TN", "T", 1),
            *_two_way("TS", "T", 1),
        ],
    )
    # bus: a priority junction B like P, its south arm bus-only
    out["bus"] = _build(
        folder,
        "bus",
        [
            _node("W", -200, 0, "dead_end"),
            _node("B", 0, 0, "priority"),
            _node("E", 200, 0, "dead_end"),
            _node("N", 0, 200, "dead_end"),
            _node("S", 0, -200, "dead_end"),
        ],
        [
            *_two_way("W", "B", 3),
            *_two_way("E", "B", 3),
            *_two_way("N", "B", 1),
            *_two_way("S", "B", 1, extra='allow="bus"'),
        ],
    )
    # merges: an on-ramp R (1 lane) onto the 2-lane main road A -> B at J (2 lanes on); a zipper node Z
    # where two 1-lane roads become one; a lane drop at D, 2 lanes to 1, both lanes connected to it
    out["merge"] = _build(
        folder,
        "merge",
        [
            _node("A", -300, 0, "dead_end"),
            _node("J", 0, 0, "priority"),
            _node("B", 300, 0, "dead_end"),
            _node("R", -300, -60, "dead_end"),
            _node("Z1", -300, 200, "dead_end"),
            _node("Z2", -300, 260, "dead_end"),
            _node("Z", 0, 200, "zipper"),
            _node("ZB", 300, 200, "dead_end"),
            _node("L0", -300, 400, "dead_end"),
            _node("D", 0, 400, "priority"),
            _node("L1", 300, 400, "dead_end"),
        ],
        [
            _edge("AJ", "A", "J", 3, lanes=2, speed=27.78),
            _edge("RJ", "R", "J", 1, speed=22.22),
            _edge("JB", "J", "B", 3, lanes=2, speed=27.78),
            _edge("Z1Z", "Z1", "Z", 2),
            _edge("Z2Z", "Z2", "Z", 2),
            _edge("ZZB", "Z", "ZB", 2),
            _edge("L0D", "L0", "D", 2, lanes=2),
            _edge("DL1", "D", "L1", 2),
        ],
        '  <connection from="L0D" to="DL1" fromLane="0" toLane="0"/>\n'
        '  <connection from="L0D" to="DL1" fromLane="1" toLane="0"/>',
    )
    # crossing: a T junction C (priority road W - E, minor arm S), 2 m sidewalks, a zebra over the S arm
    out["crossing"] = _build(
        folder,
        "crossing",
        [
            _node("W", -200, 0, "dead_end"),
            _node("C", 0, 0, "priority"),
            _node("E", 200, 0, "dead_end"),
            _node("S", 0, -200, "dead_end"),
        ],
        [
            *_two_way("W", "C", 3, extra='sidewalkWidth="2"'),
            *_two_way("E", "C", 3, extra='sidewalkWidth="2"'),
            *_two_way("S", "C", 1, extra='sidewalkWidth="2"'),
        ],
        '  <crossing node="C" edges="CS SC" priority="true"/>',
    )
    return out


def _ids(found, kind=None):
    return sorted(c.conflict_id for c in found.conflicts if kind is None or c.kind == kind)


def test_the_grid_priority_junction_and_signal(nets):
    """P (priority, one lane each way): left turns from all four arms, each yielding to the oncoming straight
    (4); from each minor arm (N, S) a right turn yielding to the priority stream it merges into (the one from
    its left: 2), a straight and a left crossing both priority streams (one row per priority approach: 2 + 2
    per arm, 8). T (signal, netconvert's program: each axis green in turn, its left turns a permissive 'g'
    beside the oncoming 'G'): four permissive left turns, but the north arm is 40 m (33 m of edge), short of
    5 s at 13.89 m/s (69.5 m): its own left turn is skipped for the ego's approach, the south arm's left turn
    (against the north arm's straight) for the obstacle's; 2 listed."""
    net = nets["grid"]
    tl = ET.parse(net).getroot().find("tlLogic")
    left_links = {
        int(c.get("linkIndex"))
        for c in ET.parse(net).getroot().iter("connection")
        if c.get("tl") == "T" and c.get("dir") == "l"
    }
    assert len(left_links) == 4
    straight_links = {
        int(c.get("linkIndex"))
        for c in ET.parse(net).getroot().iter("connection")
        if c.get("tl") == "T" and c.get("dir") == "s"
    }
    for i in left_links:  # a phase with this left turn permissive while the straight links of its axis are green
        assert any(p.get("state")[i] == "g" and sum(p.get("state")[j] == "G" for j in straight_links) == 2 for p in tl)

    found = list_conflicts(net)
    counts = Counter((c.junction_id, c.kind) for c in found.conflicts)
    assert counts == {
        ("P", "left_turn"): 4,
        ("P", "minor_entry_right"): 2,
        ("P", "minor_entry_straight"): 4,
        ("P", "minor_entry_left"): 4,
        ("T", "left_turn"): 2,
    }
    assert _ids(found, "left_turn") == [
        "left_turn:P:NP_0>PT_0:SP_0",
        "left_turn:P:SP_0>PW_0:NP_0",
        "left_turn:P:TP_0>PS_0:WP_0",
        "left_turn:P:WP_0>PN_0:TP_0",
        "left_turn:T:ET_0>TTS_0:PT_0",
        "left_turn:T:PT_0>TTN_0:ET_0",
    ]
    # the minor right turns meet the stream from their left, the one they merge into
    rights = {
        c.ego_from_edge: (c.obstacle_from_edge, c.obstacle_to_edge)
        for c in found.conflicts
        if c.kind == "minor_entry_right"
    }
    assert rights == {"NP": ("TP", "PW"), "SP": ("WP", "PT")}
    # the minor approaches cross both priority streams, the through traffic the obstacle
    for c in found.conflicts:
        if c.kind in ("minor_entry_straight", "minor_entry_left"):
            assert c.ego_from_edge in ("NP", "SP") and c.obstacle_from_edge in ("WP", "TP") and c.obstacle_dir == "s"
    assert all(c.signalized == (c.junction_id == "T") and not c.protected for c in found.conflicts)
    # the approach to T from the west runs back over P's straight priority pass (200 m + 200 m, capped at 300)
    through = next(c for c in found.conflicts if c.conflict_id == "left_turn:T:PT_0>TTN_0:ET_0")
    assert through.ego_approach_edges == ("WP", "PT") and through.ego_approach_m > 300

    reasons = {s.conflict_id: s.reason for s in found.skipped}
    assert set(reasons) == {"left_turn:T:TNT_0>TE_0:TST_0", "left_turn:T:TST_0>TP_0:TNT_0"}
    assert reasons["left_turn:T:TNT_0>TE_0:TST_0"].startswith("ego approach 3")
    assert reasons["left_turn:T:TNT_0>TE_0:TST_0"].endswith("m < 5 s at 13.9 m/s = 69.5 m")
    assert reasons["left_turn:T:TST_0>TP_0:TNT_0"].startswith("obstacle approach 3")
    # a shorter requirement lists them; a longer one skips the 200 m approaches too
    assert len(list_conflicts(net, min_approach_m=30.0).conflicts) == 18
    assert not list_conflicts(net, min_approach_s=20.0).conflicts


def test_a_bus_only_approach_is_never_listed(nets):
    """B as P with its south arm bus-only: of P's rows only those without the south arm remain: the west
    arm's left turn (against the east's straight; the east arm's left turn goes into the bus-only arm), the
    north arm's right turn (1) and left turn (against both priority streams: 2); its straight goes into the
    bus-only arm, its left turn's oncoming straight would come from it."""
    found = list_conflicts(nets["bus"])
    assert found.by_kind() == {
        "left_turn": 1,
        "minor_entry_right": 1,
        "minor_entry_straight": 0,
        "minor_entry_left": 2,
        "merge": 0,
        "crossing": 0,
    }
    for c in found.conflicts:
        assert not {"SB", "BS"} & {*c.ego_edges, *c.obstacle_edges}
    assert not found.skipped
    # a bus sees the south arm (and, the other roads allowing all, more)
    assert any(
        c.ego_from_edge == "SB" for c in list_conflicts(nets["bus"], vclass="bus", obstacle_vclass="bus").conflicts
    )


def test_merges_at_an_on_ramp_a_zipper_and_a_lane_drop(nets):
    """J: the ramp's lane feeds the main road's lane 0 and yields to it (1). Z: a zipper, each road the
    other's foe (2, each as the ego). D: netconvert makes the lane drop's right lane yield to the left (1)."""
    found = list_conflicts(nets["merge"])
    assert _ids(found) == [
        "merge:D:L0D_0>DL1_0:L0D_1",
        "merge:J:RJ_0>JB_0:AJ_0",
        "merge:Z:Z1Z_0>ZZB_0:Z2Z_0",
        "merge:Z:Z2Z_0>ZZB_0:Z1Z_0",
    ]
    assert not found.skipped
    assert list_conflicts(nets["merge"], kinds=["left_turn"]).conflicts == ()


def test_turns_across_a_pedestrian_crossing(nets):
    """C (a T: priority road W - E, minor arm S with a zebra over it): the four turns all cross the zebra
    (into the S arm from W and E, out of it to W and E; 4 crossing rows); the east arm's left turn yields to
    the west's straight (1 left turn); from S the right turn meets the stream from its left (1), the left
    turn both priority streams (2)."""
    found = list_conflicts(nets["crossing"])
    assert found.by_kind() == {
        "left_turn": 1,
        "minor_entry_right": 1,
        "minor_entry_straight": 0,
        "minor_entry_left": 2,
        "merge": 0,
        "crossing": 4,
    }
    crossings = [c for c in found.conflicts if c.kind == "crossing"]
    assert {(c.ego_from_edge, c.ego_to_edge) for c in crossings} == {
        ("EC", "CS"),
        ("WC", "CS"),
        ("SC", "CE"),
        ("SC", "CW"),
    }
    assert {c.obstacle_from_edge for c in crossings} == {":C_c0"} and all(c.obstacle_to_edge == "" for c in crossings)
    # the sidewalks are never egos
    assert all(c.ego_from_lane.endswith("_1") for c in found.conflicts)


@pytest.mark.parametrize("name", ["grid", "merge", "crossing"])
def test_every_written_scenario_loads(nets, name, tmp_path):
    found = list_conflicts(nets[name])
    written, skipped = write_scenarios(found.conflicts, tmp_path / "scenarios", nets[name])
    assert len(written) + len(skipped) == len(found.conflicts)
    assert [s.kind for s in skipped] == ["crossing"] * sum(c.kind == "crossing" for c in found.conflicts)
    for w in written:
        sc = load_scenario(w.path)
        assert sc.ego_edges == w.conflict.ego_edges[-len(sc.ego_edges) :]
        assert sc.obstacle_edges == w.conflict.obstacle_edges[-len(sc.obstacle_edges) :]
        assert sc.turn_junction == w.conflict.junction_id
        assert "arrival_gap_s = [-0.5, 0.5]" in w.path.read_text() and "placeholder" in w.path.read_text()


def test_the_obstacle_approach_is_trimmed_so_every_calibrated_start_lies_on_its_first_edge(nets):
    """An approach of short edges (an OSM street split at every driveway) keeps its first edge only while
    the rest is longer than the obstacle's earliest start needs: lead 5 s less 2.5 s at 0.9 of its slowest
    limit (the most negative gap a calibration tries, -1.5 s, with margins)."""
    from dataclasses import replace

    from lavqa_sumo.scenario.generate import _obstacle_edges

    c = next(c for c in list_conflicts(nets["grid"]).conflicts if c.obstacle_to_edge)
    c = replace(c, obstacle_approach_edges=("a", "b", "c", "d"))
    lengths = {"a": 200.0, "b": 10.0, "c": 10.0, "d": 30.0}
    speeds = dict.fromkeys(lengths, 20.0)  # 0.9 * 20 m/s * 2.5 s = 45 m
    assert _obstacle_edges(c, lengths, speeds, 5.0) == ("b", "c", "d", c.obstacle_to_edge)  # 40 m after b
    assert _obstacle_edges(c, lengths, dict(speeds, d=10.0), 5.0) == ("d", c.obstacle_to_edge)  # 22.5 m < 30 m
    assert _obstacle_edges(c, dict(lengths, a=10.0), speeds, 7.0)[0] == "a"  # 81 m: none trimmed


@pytest.mark.sumo
def test_describe_takes_a_written_scenario(nets, tmp_path, capsys):
    from lavqa_sumo import describe

    found = list_conflicts(nets["grid"], junctions=["P"], kinds=["minor_entry_right"])
    written, _ = write_scenarios(found.conflicts[:1], tmp_path, nets["grid"])
    assert describe.main([str(written[0].path)]) == 0
    assert written[0].path.stem in capsys.readouterr().out


def test_the_command_writes_the_tables_the_scenarios_and_its_configuration(nets, tmp_path, capsys):
    demand = tmp_path / "demand.rou.xml"
    demand.write_text('<routes>\n  <flow id="f" begin="0" end="60" vehsPerHour="300" from="WC" to="CE"/>\n</routes>\n')
    cfg = tmp_path / "district.sumocfg"
    cfg.write_text(
        f'<configuration><input><net-file value="{nets["crossing"]}"/>'
        '<route-files value="demand.rou.xml"/></input></configuration>\n'
    )
    out = tmp_path / "out"
    assert scan.main([str(nets["crossing"]), "--sumocfg", str(cfg), "--out", str(out)]) == 0
    assert "8 conflicts at 1 junctions" in capsys.readouterr().out
    rows = list(csv.DictReader((out / "conflicts.csv").open()))
    assert len(rows) == 8 and list(rows[0]) == CONFLICT_COLUMNS
    assert {r["scenario"] == "" for r in rows if r["kind"] == "crossing"} == {True}
    skipped = list(csv.DictReader((out / "skipped.csv").open()))
    assert len(skipped) == 4 and all("pedestrians" in s["reason"] for s in skipped)
    for r in rows:
        if r["scenario"]:
            sc = load_scenario(out / r["scenario"])  # the demand cut to the conflict (tests/test_netcut.py)
            cut = out / "cut" / Path(r["scenario"]).stem
            assert sc.traffic_routes == ((cut / "demand.rou.xml").resolve(),) and sc.spec.traffic.warmup_s == 120
            assert sc.network == (cut / "net.net.xml").resolve()
            assert (out / r["scenario"]).with_suffix(".sumocfg").is_file()  # sumo-gui -c opens it
    config = json.loads((out / "config.json").read_text())
    assert config["conflicts"] == 8 and config["sumocfg"] == str(cfg)
    assert len(list((out / "scenarios").glob("*.toml"))) == 4

    # filters and a gzipped network give the same rows; a cap selects that many for scenario files
    gz = tmp_path / "grid.net.xml.gz"
    with open(nets["grid"], "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    out2 = tmp_path / "out2"
    assert (
        scan.main([str(gz), "--out", str(out2), "--kinds", "left_turn", "--junctions", "P", "--max-conflicts", "3"])
        == 0
    )
    rows = list(csv.DictReader((out2 / "conflicts.csv").open()))
    ids = _ids(list_conflicts(nets["grid"], junctions=["P"]), "left_turn")
    assert [r["conflict_id"] for r in rows] == ids and len(ids) > 3
    assert [r["conflict_id"] for r in rows if r["selected"] == "True"] == ids[:3]  # one junction: in id order
    assert len(list((out2 / "scenarios").glob("*.toml"))) == 3


@pytest.mark.parametrize(
    "argv, message",
    [
        (["{missing}"], "{missing}: network file not found"),
        (["{garbage}"], "{garbage}: line 1, column 0: malformed XML (network file)"),
        (["{empty}"], "{empty}: not a SUMO network (no edges)"),
        (["{net}", "--kinds", "u_turn"], "--kinds: unknown kind 'u_turn' (known: " + ", ".join(KINDS) + ")"),
        (["{net}", "--junctions", "nosuch"], "--junctions: 'nosuch': no such junction in {net}"),
        (["{net}", "--sumocfg", "{missing}"], "{missing}: sumocfg file not found"),
        (["{net}", "--vclass", "hovercraft"], "--vclass: unknown vehicle class 'hovercraft'"),
        (
            ["{net}", "--study", "--trigger", "sometimes"],
            "--trigger: must be one of cadence, rising_risk, instance, got 'sometimes'",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_2(nets, tmp_path, capsys, argv, message):
    paths = {
        "missing": str(tmp_path / "nosuch.net.xml"),
        "garbage": str(tmp_path / "garbage.net.xml"),
        "empty": str(tmp_path / "empty.net.xml"),
        "net": str(nets["merge"]),
    }
    Path(paths["garbage"]).write_text("this is not xml\n")
    Path(paths["empty"]).write_text("<routes/>\n")
    out = tmp_path / "out"
    assert scan.main([a.format(**paths) for a in argv] + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{PROG}: error: {message.format(**paths)}"), err
    assert not out.exists()


def test_python_m_scan_in_its_own_process(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.scan", str(tmp_path / "nosuch.net.xml"), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and done.stdout == "" and "Traceback" not in done.stderr
    assert done.stderr == f"{PROG}: error: {tmp_path / 'nosuch.net.xml'}: network file not found\n"


# --- the study over the conflicts (--study) -----------------------------------------------------------------

STUDY = [
    "--study",
    "--junctions",
    "P",
    "--max-conflicts",
    "2",
    "--trials",
    "4",
    "--latency-ms",
    "200",
    "--methods",
    "proceed",
    "baseline",
    "lavqa",
    "--calibration-trials",
    "6",
    "--gap-centres-s",
    "0",
    "--gap-half-widths-s",
    "0.5",
    "--workers",
    "2",
    "--quiet",
]
"""A study small enough for CI: two left turns of the grid's priority junction, one gap candidate."""


def _study_cmd(net, out) -> list[str]:
    return [sys.executable, "-m", "lavqa_sumo.scan", str(net), "--out", str(out), *STUDY]


@pytest.fixture(scope="module")
def studied(nets, tmp_path_factory):
    """The study run once, uninterrupted."""
    out = tmp_path_factory.mktemp("scan_study") / "out"
    done = subprocess.run(_study_cmd(nets["grid"], out), capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    return out


def _rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.sumo
def test_the_study_calibrates_each_conflict_sweeps_and_ranks_them(studied, nets):
    from lavqa_sumo.study.gap_calibration import chosen_gap

    selected = [r for r in _rows(studied / "conflicts.csv") if r["selected"] == "True"]
    # --junctions P: the junction's conflicts in the selection's kind order, the two left turns first (by id)
    assert [r["conflict_id"] for r in selected] == _ids(list_conflicts(nets["grid"], junctions=["P"]), "left_turn")[:2]
    chosen = {}
    for r in selected:
        name = Path(r["scenario"]).stem
        gap = chosen_gap(studied / "calibration" / f"arrival_gaps_{name}.csv")
        sc = load_scenario(studied / r["scenario"])
        if gap is None:  # not calibrated: the placeholder stays, and it is not studied
            assert sc.spec.obstacle.arrival_gap_s == Range(-0.5, 0.5)
        else:
            assert sc.spec.obstacle.arrival_gap_s == gap  # the calibrated range is in the scenario file
            chosen[name] = r["conflict_id"]
    assert chosen, "no conflict calibrated: nothing to rank"
    rank = _rows(studied / "ranking.csv")
    assert sorted(r["scenario"] for r in rank) == sorted(chosen)
    assert [int(r["rank"]) for r in rank] == list(range(1, len(rank) + 1))
    summary = {
        (r["scenario"], r["method"]): float(r["collision_rate"]) for r in _rows(studied / "study" / "summary.csv")
    }
    losses = [float(r["loss_points"]) for r in rank]
    for r in rank:  # the measure recomputed from the sweep's own summary
        expect = 100 * (summary[(r["scenario"], "baseline")] - summary[(r["scenario"], "lavqa")])
        assert float(r["loss_points_200ms"]) == pytest.approx(expect) == float(r["loss_points"])
    assert losses == sorted(losses, reverse=True)
    report = (studied / "report.md").read_text()
    assert all(f"`{cid}`" in report for cid in chosen.values())
    assert (studied / "conflict_map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # sumo loads the marks: the network and a POI per ranked conflict, named by its scenario
    pois = ET.parse(studied / "sumo_gui" / "conflicts.add.xml").getroot().findall("poi")
    assert sorted(p.get("id") for p in pois) == sorted(chosen)
    first = Path(selected[0]["scenario"])
    for cwd, cfg in ((studied / "sumo_gui", "conflicts.sumocfg"), (studied / first.parent, f"{first.stem}.sumocfg")):
        done = subprocess.run(
            [sumo_binary("sumo"), "-c", cfg, "--end", "1", "--no-step-log"],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert done.returncode == 0 and "Error" not in done.stderr and "Invalid" not in done.stderr, done.stderr


def _wait_until(ready, proc, timeout_s=600) -> None:
    t0 = time.monotonic()
    while not ready():
        assert proc.poll() is None, "the study ended before it could be interrupted"
        assert time.monotonic() - t0 < timeout_s, "no progress"
        time.sleep(0.02)


@pytest.mark.sumo
def test_the_study_killed_twice_resumes_to_identical_tables(studied, nets, tmp_path):
    out = tmp_path / "out"
    records = out / "study" / "trials.jsonl"
    stops = (
        lambda: any((out / "calibration").glob("*.json")),  # a conflict calibrated, the others maybe not
        lambda: records.is_file() and records.read_bytes().count(b"\n") >= 1,  # inside the sweep
    )
    for ready in stops:
        proc = subprocess.Popen(
            _study_cmd(nets["grid"], out), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        _wait_until(ready, proc)
        os.killpg(proc.pid, signal.SIGKILL)  # the study and its workers, at once
        proc.wait()
    done = subprocess.run(_study_cmd(nets["grid"], out), capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    tables = ["conflicts.csv", "ranking.csv", "study/summary.csv", "study/trials.csv"]
    tables += sorted(p.relative_to(studied).as_posix() for p in (studied / "calibration").glob("*.csv"))
    for name in tables:
        assert (out / name).read_bytes() == (studied / name).read_bytes(), name


def test_without_demand_each_scenario_gets_its_network_cut_and_walking_areas_survive_the_extract(nets, tmp_path):
    """Without ``--sumocfg`` the network alone is cut to ``--cut-radius-m`` (a trial loads the streets near
    its conflict, not the district's; by default only with ``--study``, where trials run); the verbatim
    extract keeps the sidewalks' connections into the walking areas, so a junction with a crossing keeps
    its right of way; ``off``, and a listing by default, name the whole network."""
    from lavqa_sumo.sim.netcut import area_edges, extract_cut, junction_logic

    net = nets["crossing"]
    keep = area_edges(net, "C", 100.0)
    extract_cut(net, keep, tmp_path / "x.net.xml")
    before, after = junction_logic(net, ["C"]), junction_logic(tmp_path / "x.net.xml", ["C"])
    assert any(c["to"].startswith(":C_w") for c in before["C"]["connections"])  # sidewalks into walking areas
    assert after == before
    out = tmp_path / "out"
    assert scan.main([str(net), "--out", str(out), "--cut-radius-m", "100"]) == 0
    rows = [r for r in csv.DictReader((out / "conflicts.csv").open()) if r["scenario"]]
    assert len(rows) == 4
    for r in rows:
        sc = load_scenario(out / r["scenario"])
        assert sc.network == (out / "cut" / Path(r["scenario"]).stem / "net.net.xml").resolve()
        assert sc.traffic_routes == () and sc.spec.traffic.sumocfg is None
        text = (out / r["scenario"]).read_text()
        assert "# The network cut to 100 m around junction C" in text and "[traffic]" not in text
        assert junction_logic(sc.network, ["C"]) == before
    for flags in (["--cut-radius-m", "off"], []):  # a listing alone, by default: the whole network
        whole = tmp_path / f"whole{len(flags)}"
        assert scan.main([str(net), "--out", str(whole), *flags]) == 0
        files = sorted((whole / "scenarios").glob("*.toml"))
        assert files and all(load_scenario(f).network == Path(net).resolve() for f in files)
        assert not (whole / "cut").exists()


@pytest.mark.sumo
def test_every_file_the_scan_writes_runs_through_the_sweep(nets, tmp_path):
    """Issue 25: each scenario file the command writes, for every built network, runs a ``proceed`` trial
    in ``python -m lavqa_sumo.sweep --scenario FILE ...`` (its own process) without a failed trial."""
    files = []
    for name in ("grid", "merge", "crossing"):
        out = tmp_path / name
        assert scan.main([str(nets[name]), "--out", str(out)]) == 0
        files += sorted((out / "scenarios").glob("*.toml"))
    assert len(files) >= 10
    sweep = tmp_path / "sweep"
    argv = ["--scenario", *map(str, files), "--methods", "proceed", "--trials", "1", "--latency-ms", "200"]
    argv += ["--workers", "2", "--out", str(sweep), "--quiet", "--no-figures"]
    done = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.sweep", *argv], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr
    rows = _rows(sweep / "trials.csv")
    assert {r["scenario"] for r in rows} == {load_scenario(f).name for f in files}
    assert [r["scenario"] for r in rows if r["error"]] == []


def test_the_studys_trigger_reaches_the_sweeps_operator(tmp_path):
    """``--trigger``: the sweep's operators ask as the study says (the default the study's, a question
    every 0.1 s); everything else of their mechanics stays the default; a district's cars cruise."""
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.study.scan import ScanStudySpec, sweep_config

    default = sweep_config(ScanStudySpec(), ["a.toml"], tmp_path)
    assert default.operator == OperatorSpec() and default.operator.trigger == "cadence"
    assert default.kinematics.kind == "cruise"
    instance = sweep_config(ScanStudySpec(trigger="instance", trials=7), ["a.toml"], tmp_path)
    assert instance.operator == OperatorSpec(trigger="instance") and instance.trials == 7
    assert instance.scenarios == ("a.toml",) and instance.out == str(tmp_path)
