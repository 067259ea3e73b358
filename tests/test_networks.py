"""The committed networks are what netconvert builds from the plain XML; each .sumocfg runs in sumo."""

import subprocess
import xml.etree.ElementTree as ET

import pytest

from lavqa_sumo.scenario.load import BUILTIN_SCENARIOS, load_scenario
from lavqa_sumo.scenario.sumo_files import demo_routes_text, sumocfg_text
from lavqa_sumo.sim.netbuild import build_network, is_current, normalise_net_xml, sumo_binary


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_committed_network_matches_a_rebuild(name, root, tmp_path):
    rebuilt = tmp_path / f"{name}.net.xml"
    build_network(root / "networks", name, rebuilt)
    committed = (root / "networks" / f"{name}.net.xml").read_text()
    assert normalise_net_xml(rebuilt.read_text()) == normalise_net_xml(committed)


def test_header_is_all_that_is_ignored(root, tmp_path):
    # a change to the network body is caught: the comparison is not vacuous
    committed = (root / "networks" / "merge.net.xml").read_text()
    edited = committed.replace('speed="16.67"', 'speed="16.68"', 1)
    assert edited != committed
    assert normalise_net_xml(edited) != normalise_net_xml(committed)


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_sumocfg_and_demo_routes_are_generated(name, root):
    sc = load_scenario(name)
    demo = root / "routes" / f"{name}.demo.rou.xml"
    cfg = root / "experiments" / f"{name}.sumocfg"
    assert is_current(demo, demo_routes_text(sc)), "run python -m lavqa_sumo.build"
    assert is_current(cfg, sumocfg_text(sc, root / "experiments", demo)), "run python -m lavqa_sumo.build"


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_sumocfg_runs_in_the_sumo_binary(name, root, tmp_path):
    tripinfo = tmp_path / "tripinfo.xml"
    proc = subprocess.run(
        [
            sumo_binary("sumo"),
            "-c",
            str(root / "experiments" / f"{name}.sumocfg"),
            "--tripinfo-output",
            str(tripinfo),
            "--no-warnings",
            "true",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    trips = {t.get("id") for t in ET.parse(tripinfo).getroot().iter("tripinfo")}
    assert {"ego", "obstacle"} <= trips  # both demo vehicles drove their routes to the end
    if not load_scenario(name).traffic_routes:
        assert trips == {"ego", "obstacle"}  # and nobody else is in a scenario without its own demand
