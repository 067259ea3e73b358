"""Scenario IV, the signalized crossing (issue 13, item 5), on real SUMO: the maneuver is the left turn at
the signal (not the widening node on the approach), made from the left-turn bay on the permissive green;
the background demand and pedestrians are in the trial, perceived, tracked and judged; the figures and
the sumo-gui export show every road user."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.sim.network import load_road_graph, route_path
from lavqa_sumo.study import reference as reference_mod
from lavqa_sumo.study.analysis import footprints_at, map_at, others_at, tracked_at, tracked_trial
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

pytestmark = pytest.mark.sumo

SEED = 11


@pytest.fixture(scope="module")
def sc(scenarios):
    return scenarios["signalized"]


@pytest.fixture(scope="module")
def ref(simulator, sc):
    return reference_mod.reference_for(simulator, sc, sc.spec.ego.depart_pos_m.mid, sc.spec.ego.depart_speed_mps.mid)


@pytest.fixture(scope="module")
def seen(simulator, sc):
    """A proceed trial rerun with every road user recorded (what the figures draw)."""
    return tracked_trial(simulator, sc, 0, trial_seed(SEED, sc.name, 0))


def test_the_maneuver_is_the_left_turn_at_the_signal_from_the_left_turn_bay(sc, ref):
    assert sc.turn_junction == "C"
    graph = load_road_graph(sc.network)
    # the ego starts 88 m along S2X, 22 m before the widening node X (y = -60 m), on the two-lane part;
    # the turn starts at the stop line of C (y = -13.6 m), about 68 m on: not at X
    assert graph.match(*ref.pose[0]).startswith("S2X_")
    assert 64.0 <= ref.s_m[ref.maneuver_start_step] <= 72.0
    front_y = ref.pose[ref.maneuver_start_step, 1] + 0.5 * sc.ego_type.length_m
    assert front_y == pytest.approx(-13.6, abs=0.5)
    assert ref.maneuver_start_step < ref.conflict_step < ref.maneuver_end_step
    # just before the turn the ego is in the left-turn bay (lane 3: lane 0 is the sidewalk)
    before = ref.pose[ref.maneuver_start_step - 5]
    assert graph.match(*before) == "X2C_3"
    # it ends westbound on C2W
    assert np.cos(ref.pose[-1, 2]) == pytest.approx(-1.0, abs=0.02)
    assert graph.match(*ref.pose[-1]).startswith("C2W_")
    # recorded after the warm-up, in the signal's north-south green: it never stops for a red light
    assert ref.speed_mps.min() > 5.0


def test_the_obstacle_path_is_its_inner_through_lane_not_the_sidewalk(sc):
    path = route_path(sc.network, sc.obstacle_edges, sc.spec.obstacle.depart_lane, sc.obstacle_type.vclass)
    xy, _ = path.at(np.array([10.0]))
    graph = load_road_graph(sc.network)
    assert graph.match(xy[0, 0], xy[0, 1], -np.pi / 2) == "N2C_2"
    # "first" would be the rightmost lane a car may use, never the sidewalk (lane 0)
    xy, _ = route_path(sc.network, sc.obstacle_edges, "first", "passenger").at(np.array([10.0]))
    assert graph.match(xy[0, 0], xy[0, 1], -np.pi / 2) == "N2C_1"


def test_background_traffic_and_pedestrians_are_in_the_trial_and_tracked_in_range(seen, sc):
    r = seen.result
    assert r.others is not None and len(r.others) == len(r.ego_pose)
    k = len(r.ego_pose) // 2
    users = others_at(seen, k)
    classes = {u.vclass for u in users}
    assert len(users) >= 15 and {"passenger", "pedestrian"} <= classes
    ego = r.ego_pose[k]
    for u in users:  # tracked exactly when within the sensor range
        near = np.hypot(u.pose[0] - ego[0], u.pose[1] - ego[1]) <= sc.spec.perception.range_m
        assert (u.estimate is not None) == near
    tracks = tracked_at(seen, k)
    assert len(tracks) == sum(u.estimate is not None for u in users) + (0 if np.isnan(r.estimate[k, 0]) else 1)
    # a pedestrian's track is predicted at constant velocity (no lane paths), a vehicle's along the network
    ped = next(u for u in users if u.vclass == "pedestrian" and u.estimate is not None)
    by_state = {tuple(t.mean5): t for t in tracks}
    assert by_state[tuple(ped.estimate)].paths == ()


def test_the_licom_is_high_on_the_background_vehicles_and_the_export_draws_everyone(seen, sc, tmp_path):
    from lavqa_sumo.sim.gui_export import write_sumo_gui

    k = len(seen.result.ego_pose) // 2
    m = map_at(seen, k, 0.5)
    g = m.grid

    def cell(x, y):
        return int((y - g.y_min_m) // g.cell_m), int((x - g.x_min_m) // g.cell_m)

    users = [u for u in others_at(seen, k) if u.estimate is not None and u.vclass == "passenger"]
    # a car standing at the red light is occupied space: LICOM ~1 at its centre, even though the
    # designated obstacle is elsewhere
    standing = [
        u
        for u in users
        if abs(u.estimate[3]) < 0.1 and all(0 <= i < n for i, n in zip(cell(*u.pose[:2]), (g.ny, g.nx)))
    ]
    assert standing
    for u in standing:
        assert m.values[cell(*u.pose[:2])] > 0.9
    feet = footprints_at(seen, k)
    assert [f[0] for f in feet[:1]] == ["ego"] and len(feet) == len(others_at(seen, k)) + 1 + (
        0 if np.isnan(seen.result.obstacle_pose[k, 0]) else 1
    )
    add, _ = write_sumo_gui(m, sc.network, tmp_path, "s", users=feet)
    polys = [p for p in ET.parse(add).getroot().iter("poly") if p.get("type") == "road_user"]
    assert {p.get("id") for p in polys} == {f"user_{f[0]}" for f in feet}


def test_an_operator_trial_runs_and_is_judged_on_everyone(simulator, sc):
    seed = trial_seed(SEED, sc.name, 1)
    spec = OperatorSpec()
    row = run_trial(simulator, sc, TrialConfig(method="lavqa", latency_ms=300.0, trial=1, seed=seed, operator=spec)).row
    assert row["error"] == "" and row["questions"] > 0
    assert not (row["completed"] and row["collided"])
    assert set(json.loads(row["near_misses"])) <= {"passenger", "bicycle", "pedestrian"}
    if row["collided"]:
        assert row["collision_with"] and row["collision_with_class"] in {"passenger", "bicycle", "pedestrian"}


def test_the_reference_meets_the_signal_in_the_trials_phase(simulator, sc, tmp_path, root):
    # the same scenario with half a cycle of warm-up: the trial starts as east-west gets its green, so
    # the ego's plan (recorded without the demand, with the signal) waits at the red light for the
    # north-south green 45 s later
    text = (root / "experiments" / "signalized.toml").read_text().replace("warmup_s = 90.0", "warmup_s = 45.0")
    text = text.replace('"../', f'"{root}/')
    (tmp_path / "red.toml").write_text(text)
    from lavqa_sumo.scenario.load import load_scenario

    red = load_scenario(tmp_path / "red.toml")
    assert red.spec.traffic.warmup_s == 45.0
    ref = reference_mod.record_reference(simulator, red, 88.0, 13.0, 0.01)
    before = ref.speed_mps[: ref.maneuver_start_step]
    assert before.min() < 0.01  # it stood at the stop line
    assert 45.0 <= ref.maneuver_start_s <= 50.0  # and turned once the north-south green began


def test_the_operators_view_draws_every_road_user(seen, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lavqa_sumo.study.figures import _draw_scene, question_image

    k = len(seen.result.ego_pose) // 2
    fig, ax = plt.subplots()
    _draw_scene(ax, seen, k, map_at(seen, k, 0.3), tau_s=0.3, lanes=())  # no road polygons: only road users
    obstacle = 0 if np.isnan(seen.result.obstacle_pose[k, 0]) else 1
    # the ego, the ego at t + tau, the obstacle, and one footprint per other road user
    assert len(ax.patches) == 2 + obstacle + len(others_at(seen, k))
    plt.close(fig)
    path = tmp_path / "q.png"
    question_image(seen, k, 0.3, "Should I turn left?", ("go", "wait"), "go", path)
    assert path.stat().st_size > 10_000
