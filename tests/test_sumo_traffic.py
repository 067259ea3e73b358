"""The engineer's own demand (issue 13, items 2 and 4): background route files or a .sumocfg with a
warm-up, driven by SUMO itself; the collision judge on every road user, pedestrians included, naming
whom the ego hit and counting near misses by class. A network with crossings built with netconvert in
a temporary folder."""

import json
import subprocess

import pytest

from lavqa_sumo.core.config import InputError
from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.netbuild import NETCONVERT_OPTIONS, sumo_binary
from lavqa_sumo.sim.sumo import SumoSimulation
from lavqa_sumo.study.sweep import SweepConfig, run_sweep
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_setup

pytestmark = pytest.mark.sumo

NODES = """<nodes>
  <node id="C" x="0" y="0" type="priority"/>
  <node id="W" x="-110" y="0" type="priority"/>
  <node id="E" x="100" y="0" type="priority"/>
  <node id="N" x="0" y="100" type="priority"/>
  <node id="S" x="0" y="-100" type="priority"/>
</nodes>"""
EDGES = """<edges>
  <edge id="W2C" from="W" to="C" numLanes="1" speed="13.89" priority="2"/>
  <edge id="C2E" from="C" to="E" numLanes="1" speed="13.89" priority="2"/>
  <edge id="E2C" from="E" to="C" numLanes="1" speed="13.89" priority="2"/>
  <edge id="C2W" from="C" to="W" numLanes="1" speed="13.89" priority="2"/>
  <edge id="N2C" from="N" to="C" numLanes="1" speed="13.89" priority="1"/>
  <edge id="C2N" from="C" to="N" numLanes="1" speed="13.89" priority="1"/>
  <edge id="S2C" from="S" to="C" numLanes="1" speed="13.89" priority="1"/>
  <edge id="C2S" from="C" to="S" numLanes="1" speed="13.89" priority="1"/>
</edges>"""
ROUTES = """<routes>
  <vType id="ego" vClass="passenger" length="4.6" width="1.9" accel="3.0" decel="4.5" emergencyDecel="9.0"
         maxSpeed="30.0" color="0,110,255" sigma="0"/>
  <vType id="obstacle" vClass="passenger" length="4.5" width="1.8" accel="2.6" decel="4.5" emergencyDecel="9.0"
         maxSpeed="30.0" color="220,30,30" sigma="0"/>
  <route id="ego" edges="W2C C2E"/>
  <route id="obstacle" edges="N2C C2S"/>
</routes>"""
# a pedestrian who does not wait for vehicles, from the north sidewalk across the ego's road (crossing
# :C_c3 on the west arm, the ego's approach) to the south
PERSONS = """<routes>
  <vType id="careless" vClass="pedestrian" jmIgnoreFoeProb="1" jmIgnoreFoeSpeed="50" speed="1.4"/>
  <person id="walker" type="careless" depart="0.00" departPos="90">
    <walk edges="N2C C2S"/>
  </person>
</routes>"""
FLOWS = """<routes>
  <flow id="bg" begin="0" end="100" vehsPerHour="900" from="E2C" to="C2W" departLane="best" departSpeed="max"/>
</routes>"""
SCENARIO = """name = "crossing"
network = "pd.net.xml"
routes = "pd.rou.xml"
[ego]
depart_pos_m = [10.0, 10.0]
depart_speed_mps = [13.0, 13.0]
[obstacle]
depart_time_s = 30.0     # the designated obstacle comes long after; the pedestrian is the danger here
depart_pos_m = [0.0, 0.0]
speed_mps = [10.0, 10.0]
accel_sd_mps2 = 0.0
[traffic]
routes = ["persons.rou.xml"]
warmup_s = WARMUP
[maneuver]
kind = "turn"
question = "Should I proceed?"
"""


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    d = tmp_path_factory.mktemp("crossing")
    for name, text in (("pd.nod.xml", NODES), ("pd.edg.xml", EDGES), ("pd.rou.xml", ROUTES)):
        (d / name).write_text(text)
    (d / "persons.rou.xml").write_text(PERSONS)
    (d / "flows.rou.xml").write_text(FLOWS)
    args = ["-n", "pd.nod.xml", "-e", "pd.edg.xml", "-o", "pd.net.xml", *NETCONVERT_OPTIONS]
    args += ["--sidewalks.guess", "true", "--crossings.guess", "true"]
    subprocess.run([sumo_binary("netconvert"), *args], cwd=d, check=True, capture_output=True)
    return d


def _scenario(d, name, warmup_s, text=SCENARIO):
    (d / f"{name}.toml").write_text(text.replace("WARMUP", f"{warmup_s:g}"))
    return load_scenario(d / f"{name}.toml")


def test_a_pedestrian_on_the_crossing_is_hit_and_named(crossing, simulator):
    # 3 s of warm-up put the walker on the crossing when the ego, always proceeding, arrives
    sc = _scenario(crossing, "hit", 3.0)
    row = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=1)).row
    assert row["collided"] and not row["completed"]
    assert row["collision_with"] == "walker" and row["collision_with_class"] == "pedestrian"
    # without the warm-up the walker is still on the sidewalk: no collision
    sc = _scenario(crossing, "early", 0.0)
    row = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=1)).row
    assert not row["collided"] and row["collision_with"] == "" and row["completed"]


def test_a_pedestrian_who_just_clears_the_ego_is_a_near_miss(crossing, simulator):
    sc = _scenario(crossing, "near", 2.0)
    row = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=1)).row
    assert not row["collided"] and json.loads(row["near_misses"]) == {"pedestrian": 1}


def test_background_demand_from_a_sumocfg_is_driven_by_sumo_after_its_warm_up(crossing, simulator):
    (crossing / "demand.sumocfg").write_text(
        '<configuration><input><route-files value="flows.rou.xml,persons.rou.xml"/></input></configuration>'
    )
    text = SCENARIO.replace('routes = ["persons.rou.xml"]', 'sumocfg = "demand.sumocfg"')
    sc = _scenario(crossing, "demand", 20.0, text)
    assert [p.name for p in sc.traffic_routes] == ["flows.rou.xml", "persons.rou.xml"]
    sim = SumoSimulation(trial_setup(sc, _start(sc), 1, n_steps=10))
    try:
        world = sim.world()
        bg = [o for o in world.obstacles if o.vehicle_id.startswith("bg")]
        assert world.step == 0 and world.ego is not None and len(bg) >= 3  # the flow filled the road
        # SUMO drives them with all its own checks (speed mode 31); only the obstacles ignore them (32)
        import libsumo

        assert all(libsumo.vehicle.getSpeedMode(o.vehicle_id) == 31 for o in bg)
        assert all(o.vclass == "passenger" for o in bg)
    finally:
        sim.close()
    # and a sweep runs on it: every trial judged, none failed
    cfg = SweepConfig(
        scenarios=(str(crossing / "demand.toml"),),
        latency_ms=(300.0,),
        methods=("proceed", "baseline"),
        trials=2,
        seed=3,
        workers=1,
        out=str(crossing / "out"),
    )
    result = run_sweep(cfg, None)
    assert result.failed == 0 and {"collision_with", "collision_with_class", "near_misses"} <= set(
        result.trials.columns
    )


def test_the_operator_perceives_the_pedestrian_the_sensor_sees(crossing, simulator):
    # the designated obstacle comes only at 30 s: what the operator sees is the walker, when in range
    sc = _scenario(crossing, "seen", 3.0)
    spec = OperatorSpec(horizon_s=1.0)
    row = run_trial(simulator, sc, TrialConfig(method="lavqa", latency_ms=200.0, trial=0, seed=1, operator=spec)).row
    assert row["questions"] > 0 and row["peak_perceived_risk"] > 0.3 and row["braked"]
    # with a 1 m sensor range the walker is tracked only at the contact: no question in time, it is hit
    text = SCENARIO.replace("[maneuver]", "[perception]\nrange_m = 1.0\n\n[maneuver]")
    sc = _scenario(crossing, "unseen", 3.0, text)
    row = run_trial(simulator, sc, TrialConfig(method="lavqa", latency_ms=200.0, trial=0, seed=1, operator=spec)).row
    assert row["collided"] and row["collision_with"] == "walker" and not row["completed"]
    assert row["questions"] == 0 or row["first_question_s"] >= row["collision_time_s"] - 0.05


def test_a_missing_demand_file_is_one_line(crossing):
    text = SCENARIO.replace('routes = ["persons.rou.xml"]', 'routes = ["nope.rou.xml"]')
    with pytest.raises(InputError, match="traffic.routes: file not found"):
        _scenario(crossing, "missing", 0.0, text)


def _start(sc):
    import numpy as np

    from lavqa_sumo.scenario.load import draw_start_conditions

    return draw_start_conditions(sc, np.random.default_rng(0))
