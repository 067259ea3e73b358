"""A traffic engineer's kind of junction (issue 13, item 1): a left turn from a dedicated left-turn lane of
a three-lane approach at a signalized junction, the lane count changing at an intermediate node on the
approach. Built with netconvert in a temporary folder; the maneuver must be the real turn."""

import subprocess

import numpy as np
import pytest

from lavqa_sumo.core.config import InputError
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.netbuild import NETCONVERT_OPTIONS, sumo_binary
from lavqa_sumo.study import reference as reference_mod
from lavqa_sumo.study.tasks import Task, run_task
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

pytestmark = pytest.mark.sumo

NODES = """<nodes>
  <node id="S" x="0" y="-250" type="priority"/>
  <node id="M" x="0" y="-100" type="priority"/>
  <node id="C" x="0" y="0" type="traffic_light"/>
  <node id="N" x="0" y="200" type="priority"/>
  <node id="W" x="-200" y="0" type="priority"/>
  <node id="E" x="200" y="0" type="priority"/>
</nodes>"""
# two lanes from S widen to three at M: lanes 0-1 go straight (lane 0 also right), lane 2 only left
EDGES = """<edges>
  <edge id="S2M" from="S" to="M" numLanes="2" speed="16.67"/>
  <edge id="M2C" from="M" to="C" numLanes="3" speed="16.67"/>
  <edge id="C2S" from="C" to="S" numLanes="2" speed="16.67"/>
  <edge id="N2C" from="N" to="C" numLanes="3" speed="16.67"/>
  <edge id="C2N" from="C" to="N" numLanes="2" speed="16.67"/>
  <edge id="W2C" from="W" to="C" numLanes="2" speed="13.89"/>
  <edge id="C2W" from="C" to="W" numLanes="2" speed="13.89"/>
  <edge id="E2C" from="E" to="C" numLanes="2" speed="13.89"/>
  <edge id="C2E" from="C" to="E" numLanes="2" speed="13.89"/>
</edges>"""
CONNECTIONS = """<connections>
  <connection from="M2C" to="C2E" fromLane="0" toLane="0"/>
  <connection from="M2C" to="C2N" fromLane="0" toLane="0"/>
  <connection from="M2C" to="C2N" fromLane="1" toLane="1"/>
  <connection from="M2C" to="C2W" fromLane="2" toLane="1"/>
</connections>"""
ROUTES = """<routes>
  <vType id="ego" vClass="passenger" length="4.6" width="1.9" accel="3.0" decel="4.5" emergencyDecel="9.0"
         maxSpeed="30.0" color="0,110,255" sigma="0"/>
  <vType id="obstacle" vClass="passenger" length="4.5" width="1.8" accel="2.6" decel="4.5" emergencyDecel="9.0"
         maxSpeed="30.0" color="220,30,30" sigma="0"/>
  <route id="ego" edges="S2M M2C C2W"/>
  <route id="obstacle" edges="N2C C2S"/>
</routes>"""
SCENARIO = """name = "multilane_left"
network = "ml.net.xml"
routes = "ml.rou.xml"
[ego]
depart_lane = "first"   # the rightmost lane: it must change lanes to reach the left-turn lane
depart_pos_m = [60.0, 70.0]
depart_speed_mps = [15.0, 16.0]
[obstacle]
arrival_gap_s = [0.0, 0.3]
speed_mps = [12.0, 13.0]
[maneuver]
kind = "turn"
question = "Should I turn left?"
situation = "left_turn"
"""


@pytest.fixture(scope="module")
def multilane(tmp_path_factory):
    d = tmp_path_factory.mktemp("multilane")
    (d / "ml.nod.xml").write_text(NODES)
    (d / "ml.edg.xml").write_text(EDGES)
    (d / "ml.con.xml").write_text(CONNECTIONS)
    (d / "ml.rou.xml").write_text(ROUTES)
    args = ["-n", "ml.nod.xml", "-e", "ml.edg.xml", "-x", "ml.con.xml", "-o", "ml.net.xml", *NETCONVERT_OPTIONS]
    subprocess.run([sumo_binary("netconvert"), *args], cwd=d, check=True, capture_output=True)
    (d / "ml.toml").write_text(SCENARIO)
    return d


def test_the_maneuver_is_the_turn_at_the_signal_not_the_widening_node(multilane, simulator):
    sc = load_scenario(multilane / "ml.toml")
    assert sc.turn_junction == "C"  # M (where two lanes become three) is passed through
    e = sc.spec.ego
    ref = reference_mod.record_reference(simulator, sc, e.depart_pos_m.mid, e.depart_speed_mps.mid, 0.01)
    k0, k1 = ref.maneuver_start_step, ref.maneuver_end_step
    # the maneuver starts at the stop line of C, about 100 m after the widening at M (y = -100 .. 0)
    assert -20.0 < ref.pose[k0, 1] < 0.0
    # and it is the left turn: heading from north (pi/2) to west (pi)
    assert np.degrees(ref.pose[k1, 2] - ref.pose[k0, 2]) == pytest.approx(90.0, abs=10.0)
    # the ego reached the dedicated left-turn lane on its own: lane 2, the leftmost, next to the centre
    # line (x = 1.6; lanes 1 and 0 are at 4.8 and 8.0), from the rightmost lane of S2M (x = 4.8)
    assert ref.pose[k0, 0] == pytest.approx(1.6, abs=0.6)
    assert ref.pose[0, 0] == pytest.approx(4.8, abs=0.1)
    # its footprint meets the obstacle's lanes during the turn
    assert k0 < ref.conflict_step < k1
    # a closed-loop trial runs on it, its reference turning at C as well
    r = run_trial(simulator, sc, TrialConfig(method="lavqa", latency_ms=300.0, trial=0, seed=trial_seed(1, sc.name, 0)))
    assert r.row["error"] == "" and -20.0 < r.reference.pose[r.reference.maneuver_start_step, 1] < 0.0
    assert r.row["questions"] > 0


def test_a_named_junction_the_route_does_not_pass_is_refused(multilane):
    text = SCENARIO.replace('situation = "left_turn"', 'situation = "left_turn"\njunction = "E"')
    (multilane / "bad.toml").write_text(text)
    with pytest.raises(InputError, match="maneuver.junction: the ego's route does not pass junction 'E'"):
        load_scenario(multilane / "bad.toml")


def test_a_reference_that_never_meets_the_obstacle_is_an_error_not_a_completed_trial(multilane, simulator):
    # the scenario names the widening node M as the junction: the reference would end 2 s after it,
    # long before the ego meets the obstacle at C; that is an error, never a completed trial
    text = SCENARIO.replace('situation = "left_turn"', 'situation = "left_turn"\njunction = "M"').replace(
        "arrival_gap_s = [0.0, 0.3]", "depart_pos_m = [10.0, 10.0]"
    )
    (multilane / "at_m.toml").write_text(text)
    sc = load_scenario(multilane / "at_m.toml")
    (row,) = run_task(Task(sc, "proceed", 0.0, 0, 3))
    assert "the ego's reference never enters the obstacle's lanes" in row["error"], row["error"]
    assert not row.get("completed")  # a failed row, not a completed trial
