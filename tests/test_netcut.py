"""A network and its demand cut to one conflict's surroundings (issue 25, item 5): the conflict junction's
right of way and the approaches survive the cut, vehicles of the demand that cross the conflict area are
in the cut demand, entering it when they would have, and pass the junction in SUMO; far edges and their
vehicles are gone; a rerun reuses the cut; bad input is one line and exit 2. Real netconvert, cutRoutes.py,
duarouter and SUMO on a network built here.

The network: a main road A - B - W - C - E (A-B 400 m, B-W 600 m, W-C and C-E 200 m, 13.89 m/s), minor
arms at B (150 m), W (150 m) and C (200 m, north and south). Cut to 300 m around C: W (200 m away) keeps
all its roads, B-W is kept whole (its end W is within the radius), B's arms and A-B are cut away."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import pytest

from lavqa_sumo import scan
from lavqa_sumo.core.config import InputError
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.netbuild import NETCONVERT_OPTIONS, sumo_binary
from lavqa_sumo.sim.netcut import area_edges, cut_conflict, extract_cut, junction_logic

pytestmark = pytest.mark.sumo

PROG = "python -m lavqa_sumo.scan"
SPEED = 13.89
NODES = {
    "A": (-1200, 0),
    "B": (-800, 0),
    "BN": (-800, 150),
    "BS": (-800, -150),
    "W": (-200, 0),
    "WN": (-200, 150),
    "C": (0, 0),
    "E": (200, 0),
    "N": (0, 200),
    "S": (0, -200),
}
ROADS = [("A", "B", 3), ("B", "W", 3), ("W", "C", 3), ("C", "E", 3), ("B", "BN", 1), ("B", "BS", 1)]
ROADS += [("W", "WN", 1), ("C", "N", 1), ("C", "S", 1)]
EGO = ("WC", "CN")
OBSTACLE = ("EC", "CW")
THROUGH = ("AB", "BW", "WC", "CN")
"""The through vehicles' route: from the far end across the conflict junction."""


def _demand() -> str:
    rows = ['  <vType id="car" vClass="passenger" sigma="0" speedFactor="1" speedDev="0"/>']
    for i in range(6):
        rows.append(
            f'  <vehicle id="through_{i}" type="car" depart="{10 * i}" departSpeed="max">'
            f'<route edges="{" ".join(THROUGH)}"/></vehicle>'
        )
        rows.append(
            f'  <vehicle id="far_{i}" type="car" depart="{10 * i + 5}" departSpeed="max">'
            '<route edges="BNB BBS"/></vehicle>'
        )
    flow = '  <flow id="bgflow" type="car" begin="0" end="60" period="15" from="EC" to="CW" departSpeed="max"/>'
    return "<routes>\n" + "\n".join(rows) + "\n</routes>\n", "<routes>\n" + flow + "\n</routes>\n"


ADDITIONAL = """<additional>
  <edgeData id="dump" file="netstate.xml"/>
  <poly id="park" type="park" color="green" fill="1" shape="-50,50 -20,50 -20,80"/>
  <busStop id="far_stop" lane="BNB_0" startPos="10" endPos="30"/>
  <busStop id="near_stop" lane="WC_0" startPos="10" endPos="30"/>
</additional>
"""


@pytest.fixture(scope="module")
def district(tmp_path_factory):
    d = tmp_path_factory.mktemp("district")
    nodes = "\n".join(
        f'  <node id="{n}" x="{x}" y="{y}" type="{"priority" if n in ("B", "W", "C") else "dead_end"}"/>'
        for n, (x, y) in NODES.items()
    )
    edges = "\n".join(
        f'  <edge id="{a}{b}" from="{a}" to="{b}" priority="{p}" numLanes="1" speed="{SPEED}"/>\n'
        f'  <edge id="{b}{a}" from="{b}" to="{a}" priority="{p}" numLanes="1" speed="{SPEED}"/>'
        for a, b, p in ROADS
    )
    (d / "d.nod.xml").write_text(f"<nodes>\n{nodes}\n</nodes>\n")
    (d / "d.edg.xml").write_text(f"<edges>\n{edges}\n</edges>\n")
    done = subprocess.run(
        [sumo_binary("netconvert"), "-n", "d.nod.xml", "-e", "d.edg.xml", *NETCONVERT_OPTIONS, "-o", "d.net.xml"],
        cwd=d,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    vehicles, flows = _demand()
    (d / "vehicles.rou.xml").write_text(vehicles)
    (d / "flows.rou.xml").write_text(flows)
    (d / "extra.add.xml").write_text(ADDITIONAL)
    (d / "d.sumocfg").write_text(
        '<configuration><input><net-file value="d.net.xml"/>'
        '<route-files value="vehicles.rou.xml,flows.rou.xml"/>'
        '<additional-files value="extra.add.xml"/></input></configuration>\n'
    )
    return d


def _cut(district: Path, out: Path, radius_m: float = 300.0):
    return cut_conflict(
        district / "d.net.xml",
        "C",
        out,
        radius_m,
        routes=(EGO, OBSTACLE),
        route_files=(district / "vehicles.rou.xml", district / "flows.rou.xml"),
        additional_files=(district / "extra.add.xml",),
    )


def _edges(net: Path) -> set[str]:
    return {e.get("id", "") for e in ET.parse(net).getroot().iter("edge") if e.get("function") is None}


def _sumo(net: Path, routes: Path, folder: Path, extra=()) -> dict[str, dict]:
    """Run SUMO (1 s steps) on ``net`` and ``routes``; each vehicle's route and exit times, from
    ``--vehroute-output``."""
    out = folder / "vehroutes.xml"
    done = subprocess.run(
        [sumo_binary("sumo"), "-n", str(net), "-r", str(routes), *extra, "--vehroute-output", str(out)]
        + ["--vehroute-output.exit-times", "true", "--no-step-log", "true", "--end", "600"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    vehicles = {}
    for v in ET.parse(out).getroot().iter("vehicle"):
        r = v.find("route")
        assert r is not None
        edges = r.get("edges", "").split()
        vehicles[v.get("id", "")] = {
            "depart": float(v.get("depart", "nan")),
            "edges": edges,
            "exits": dict(zip(edges, map(float, r.get("exitTimes", "").split()))),
        }
    return vehicles


def test_the_cut_keeps_the_junctions_right_of_way_and_the_approaches(district, tmp_path):
    net = district / "d.net.xml"
    cut = _cut(district, tmp_path / "cut")
    assert cut.method == "netconvert" and cut.junctions_checked == ("C",)
    before, after = junction_logic(net, ["C", "W", "B"]), junction_logic(cut.net, ["C", "W", "B"])
    requests = before["C"]["junction"][1]
    assert len(requests) == 12 and any("1" in r["foes"] for r in requests)  # four arms, a real junction
    assert after["C"] == before["C"] and after["W"] == before["W"]  # inside: identical
    assert after["B"] != before["B"] and after["B"]["connections"] == []  # the cut's edge: not the same
    kept = _edges(cut.net)
    assert set(EGO + OBSTACLE + ("BW", "WB", "WWN", "WNW", "CS", "SC", "CE")) <= kept
    assert not kept & {"AB", "BA", "BBN", "BNB", "BBS", "BSB"}  # far edges gone
    assert cut.edges_kept == len(kept) == 12 and cut.edges_total == 18
    # the approaches whole, with the same lanes; B-W, at the cut's edge, keeps its end at W
    lanes = [
        {ln.get("id"): ln.attrib for ln in ET.parse(n).getroot().iter("lane") if not ln.get("id", "").startswith(":")}
        for n in (net, cut.net)
    ]
    for e in EGO + OBSTACLE:
        assert lanes[1][f"{e}_0"] == lanes[0][f"{e}_0"]
    assert lanes[1]["BW_0"]["shape"].split()[-1] == lanes[0]["BW_0"]["shape"].split()[-1]


def test_the_verbatim_extract_keeps_the_right_of_way_and_sumo_runs_it(district, tmp_path):
    net = district / "d.net.xml"
    keep = area_edges(net, "C", 300.0, (EGO, OBSTACLE))
    extract_cut(net, keep, tmp_path / "x.net.xml")
    before, after = junction_logic(net, ["C", "W"]), junction_logic(tmp_path / "x.net.xml", ["C", "W"])
    assert after == before and _edges(tmp_path / "x.net.xml") == set(keep)
    cut = _cut(district, tmp_path / "cut")
    assert cut.demand is not None
    runs = _sumo(tmp_path / "x.net.xml", cut.demand, tmp_path)
    assert {f"through_{i}" for i in range(6)} <= set(runs)
    assert all(runs[f"through_{i}"]["edges"] == list(THROUGH[1:]) for i in range(6))


def test_vehicles_crossing_the_conflict_are_kept_enter_when_they_would_and_pass_it(district, tmp_path):
    cut = _cut(district, tmp_path / "cut")
    assert cut.demand is not None and cut.vehicles_total == 13
    root = ET.parse(cut.demand).getroot()
    ids = {v.get("id") for v in root if v.tag in ("vehicle", "flow")}
    # the far vehicles are gone; the flow (from/to) was routed by duarouter, one vehicle each 15 s
    assert ids == {f"through_{i}" for i in range(6)} | {f"bgflow.{i}" for i in range(4)}
    assert cut.vehicles_kept == 10
    # cutRoutes extrapolated each through vehicle's entry: its depart plus A-B at the speed limit
    departs = {v.get("id"): float(v.get("depart", "nan")) for v in root.iter("vehicle")}
    lengths = {ln.get("id"): float(ln.get("length", "nan")) for ln in ET.parse(district / "d.net.xml").iter("lane")}
    ab_m = lengths["AB_0"]
    for i in range(6):
        assert departs[f"through_{i}"] == pytest.approx(10 * i + ab_m / SPEED, abs=0.01)
    # ... which is when SUMO drives them onto B-W in the whole network (free flow: within 2 s)
    whole = _sumo(district / "d.net.xml", district / "vehicles.rou.xml", tmp_path)
    for i in range(6):
        assert departs[f"through_{i}"] == pytest.approx(whole[f"through_{i}"]["exits"]["AB"], abs=2.0)
    # in the cut network every one of them crosses the conflict junction onto C-N, and the flow's too
    (tmp_path / "cutrun").mkdir()
    runs = _sumo(cut.net, cut.demand, tmp_path / "cutrun")
    for i in range(6):
        r = runs[f"through_{i}"]
        assert r["edges"] == ["BW", "WC", "CN"] and "CN" in r["exits"]
    assert [v for v in runs if v.startswith("bgflow")] and all(
        runs[v]["edges"] == ["EC", "CW"] for v in runs if v.startswith("bgflow")
    )


def test_the_additional_files_keep_what_the_cut_has_and_say_what_they_drop(district, tmp_path):
    cut = _cut(district, tmp_path / "cut")
    assert cut.additional is not None
    kept = [(e.tag, e.get("id")) for e in ET.parse(cut.additional).getroot()]
    assert kept == [("poly", "park"), ("busStop", "near_stop")]
    assert cut.dropped == (
        "extra.add.xml: busStop (on a cut-away lane) x1",
        "extra.add.xml: edgeData (writes an output file) x1",
    )


def test_a_rerun_reuses_the_cut_and_the_cut_is_deterministic(district, tmp_path):
    first = _cut(district, tmp_path / "a")
    files = {p.name: p.read_bytes() for p in (tmp_path / "a").iterdir()}
    again = _cut(district, tmp_path / "a")
    assert not first.cached and again.cached and again == replace(first, cached=True)
    assert {p.name: p.read_bytes() for p in (tmp_path / "a").iterdir()} == files
    _cut(district, tmp_path / "b")  # elsewhere: the same bytes
    assert {p.name: p.read_bytes() for p in (tmp_path / "b").iterdir()} == files
    assert b"generated on" not in files["net.net.xml"] + files["demand.rou.xml"]
    # a larger radius is another cut: redone, with more of the network
    wider = _cut(district, tmp_path / "a", radius_m=900.0)  # B is 800 m away
    assert not wider.cached and wider.edges_kept == 18


def test_the_scan_points_each_scenario_at_its_cut_and_a_trial_runs(district, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [str(district / "d.net.xml"), "--sumocfg", str(district / "d.sumocfg"), "--out", str(out)]
    assert scan.main(argv + ["--junctions", "C", "--warmup-s", "20"]) == 0
    said = capsys.readouterr().out
    files = sorted((out / "scenarios").glob("*.toml"))
    assert files and f"{len(files)} cut in {out / 'cut'}" in said
    for f in files:
        sc = load_scenario(f)
        assert sc.network == (out / "cut" / f.stem / "net.net.xml").resolve()
        assert sc.traffic_routes == ((out / "cut" / f.stem / "demand.rou.xml").resolve(),)
        assert sc.traffic_additional == ((out / "cut" / f.stem / "additional.add.xml").resolve(),)
        assert sc.spec.traffic.warmup_s == 20.0 and sc.spec.traffic.sumocfg is None
    # --cut-radius-m off: the whole network and the sumocfg, with the default warm-up
    assert scan.main(argv[:-1] + [str(tmp_path / "whole"), "--junctions", "C", "--cut-radius-m", "off"]) == 0
    whole = load_scenario(tmp_path / "whole" / "scenarios" / files[0].name)
    assert whole.network == (district / "d.net.xml").resolve() and whole.spec.traffic.warmup_s == 120.0
    assert not (tmp_path / "whole" / "cut").exists()
    # a trial runs on the cut scenario
    from lavqa_sumo.study.sweep import SweepConfig, run_sweep

    left = out / "scenarios" / "left_turn-C-WC_0-CN_0-EC_0.toml"  # the obstacle starts on E-C
    cfg = SweepConfig(
        scenarios=(str(left),), latency_ms=(0.0,), methods=("proceed",), trials=1, seed=3, workers=1, out=str(tmp_path)
    )
    assert run_sweep(cfg, None).failed == 0


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--cut-radius-m", "0"], "--cut-radius-m: must be > 0 (or off), got 0"),
        (["--cut-radius-m", "-50"], "--cut-radius-m: must be > 0 (or off), got -50"),
        (["--cut-radius-m", "far"], "--cut-radius-m: a number of metres or off, got 'far'"),
        (["--warmup-s", "-1"], "--warmup-s: must be in [0, 3600] s, got -1"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(district, tmp_path, capsys, flags, message):
    out = tmp_path / "out"
    argv = [str(district / "d.net.xml"), "--sumocfg", str(district / "d.sumocfg"), "--out", str(out), *flags]
    assert scan.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{PROG}: error: {message}"]
    assert not out.exists()


def test_a_cut_of_a_radius_of_zero_or_an_unknown_junction_is_an_input_error(district, tmp_path):
    with pytest.raises(InputError, match=r"--cut-radius-m: must be > 0"):
        _cut(district, tmp_path / "c", radius_m=0.0)
    with pytest.raises(InputError, match="junction 'nosuch' not in the network"):
        cut_conflict(district / "d.net.xml", "nosuch", tmp_path / "c", 300.0)


def test_another_conflict_of_the_same_area_gets_the_cut_checked_for_its_routes(district, tmp_path, monkeypatch):
    from lavqa_sumo.sim import netcut

    first = _cut(district, tmp_path / "cuts" / "one")

    def no_netconvert(*args):
        raise AssertionError("the area was cut again")

    monkeypatch.setattr(netcut, "netconvert_cut", no_netconvert)
    # the north arm's left turn against the south arm: the same area, other routes
    other = cut_conflict(
        district / "d.net.xml",
        "C",
        tmp_path / "cuts" / "two",
        300.0,
        routes=(("NC", "CE"), ("SC", "CN")),
        route_files=(district / "vehicles.rou.xml", district / "flows.rou.xml"),
        additional_files=(district / "extra.add.xml",),
    )
    assert other.net.read_bytes() == first.net.read_bytes() and other.junctions_checked == ("C",)
    assert other.vehicles_kept == first.vehicles_kept and not other.cached
    again = cut_conflict(
        district / "d.net.xml",
        "C",
        tmp_path / "cuts" / "two",
        300.0,
        routes=(("NC", "CE"), ("SC", "CN")),
        route_files=(district / "vehicles.rou.xml", district / "flows.rou.xml"),
        additional_files=(district / "extra.add.xml",),
    )
    assert again.cached
