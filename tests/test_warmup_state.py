"""A warm-up stepped once per seed and saved as SUMO's state (issue 25, item 5): a run started from the
saved state gives the same trial as one that steps the warm-up, and a state SUMO would not restore
exactly (a person walking) is not saved. Real SUMO on a netconvert-built crossing with a background
flow, in a temporary folder."""

import math
import subprocess

import numpy as np
import pytest

from lavqa_sumo.scenario.load import draw_start_conditions, load_scenario
from lavqa_sumo.sim.netbuild import NETCONVERT_OPTIONS, sumo_binary
from lavqa_sumo.sim.sumo import SumoSimulation
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_setup
from tests.test_sumo_traffic import EDGES, FLOWS, NODES, PERSONS, ROUTES, SCENARIO

pytestmark = pytest.mark.sumo

# a pedestrian who sets off after the warm-up (loaded, not yet departed, when the state is saved)
LATE_PERSON = PERSONS.replace('depart="0.00"', 'depart="21.00"')


@pytest.fixture(scope="module")
def crossing(tmp_path_factory):
    d = tmp_path_factory.mktemp("warmup_state")
    for name, text in (("pd.nod.xml", NODES), ("pd.edg.xml", EDGES), ("pd.rou.xml", ROUTES)):
        (d / name).write_text(text)
    (d / "flows.rou.xml").write_text(FLOWS)
    (d / "persons.rou.xml").write_text(PERSONS)
    (d / "late.rou.xml").write_text(LATE_PERSON)
    args = ["-n", "pd.nod.xml", "-e", "pd.edg.xml", "-o", "pd.net.xml", *NETCONVERT_OPTIONS]
    args += ["--sidewalks.guess", "true", "--crossings.guess", "true"]
    subprocess.run([sumo_binary("netconvert"), *args], cwd=d, check=True, capture_output=True)
    return d


def _scenario(d, name, routes):
    text = SCENARIO.replace('routes = ["persons.rou.xml"]', f"routes = {routes!r}".replace("'", '"'))
    (d / f"{name}.toml").write_text(text.replace("WARMUP", "20"))
    return load_scenario(d / f"{name}.toml")


def _same(a: dict, b: dict) -> list[str]:
    """The columns where two trial rows differ (NaN equals NaN)."""
    assert a.keys() == b.keys()
    return [
        k
        for k in a
        if not (
            a[k] == b[k]
            or (isinstance(a[k], float) and isinstance(b[k], float) and math.isnan(a[k]) and math.isnan(b[k]))
        )
    ]


def test_a_trial_from_the_saved_warm_up_is_the_trial_that_steps_it(crossing, simulator, tmp_path):
    sc = _scenario(crossing, "flows", ["flows.rou.xml", "late.rou.xml"])
    cache = tmp_path / "warmup_states"
    start = draw_start_conditions(sc, np.random.default_rng(0))
    worlds = {}
    for label, folder in (("stepped", None), ("saved", cache), ("loaded", cache)):
        sim = SumoSimulation(trial_setup(sc, start, 7, n_steps=10, warmup_cache=folder))
        try:
            assert sim.warmup_state == ("" if folder is None else label)
            world = sim.world()
            for _ in range(300):  # 3 s: the walker sets off and the flow keeps coming
                world = sim.step()
            worlds[label] = (sim.world(), world)
        finally:
            sim.close()
    # the state was saved once, under its final name only (no temporary file left)
    assert [p.suffixes for p in cache.iterdir()] == [[".xml", ".gz"]]
    bg = [o for o in worlds["stepped"][0].obstacles if o.vehicle_id.startswith("bg")]
    assert len(bg) >= 3  # the flow filled the road during the warm-up
    assert worlds["loaded"] == worlds["stepped"] and worlds["saved"] == worlds["stepped"]
    assert any(o.vclass == "pedestrian" for o in worlds["loaded"][1].obstacles)  # the late walker walks

    # a whole trial, with its operator: column for column the same with the state as without it
    for method in ("proceed", "lavqa"):
        cfg = TrialConfig(method=method, latency_ms=300.0, trial=0, seed=7)
        rows = [
            run_trial(simulator, sc, cfg).row,
            run_trial(
                simulator, sc, TrialConfig(method=method, latency_ms=300.0, trial=0, seed=7, warmup_cache=cache)
            ).row,
        ]
        assert _same(*rows) == [], method
    # another seed is another state
    run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=1, seed=8, warmup_cache=cache))
    assert len(list(cache.glob("*.xml.gz"))) == 2


def test_a_warm_up_that_ends_with_a_person_walking_is_not_saved(crossing, simulator, tmp_path):
    # the walker departs at 0 s: at the warm-up's end it is on the network, and SUMO's state writes a
    # person's position to 6 significant digits only
    sc = _scenario(crossing, "walking", ["flows.rou.xml", "persons.rou.xml"])
    cache = tmp_path / "warmup_states"
    start = draw_start_conditions(sc, np.random.default_rng(0))
    for _ in range(2):
        sim = SumoSimulation(trial_setup(sc, start, 7, n_steps=10, warmup_cache=cache))
        sim.close()
        assert sim.warmup_state == "inexact: 1 persons walking"
    assert [p.suffix for p in cache.iterdir()] == [".inexact"]
    rows = [
        run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=7, warmup_cache=c)).row
        for c in (None, cache)
    ]
    assert _same(*rows) == []
