"""Closed-loop trials on real SUMO (libsumo): references, replay, genuine conflicts, determinism (the
paper's three scenarios; the signalized crossing has its own, tests/test_sumo_signalized.py)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import MERGE_SCENARIO

from lavqa_sumo.calibrate_gaps import TRIALS as CALIBRATION_TRIALS
from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.core.seeds import CALIBRATION_SEED
from lavqa_sumo.scenario.load import draw_start_conditions
from lavqa_sumo.study import reference as reference_mod
from lavqa_sumo.study.gap_calibration import (
    chosen_gap,
    gap_calibration_file,
    gap_trial_results,
    judge_gap_trials,
    meets_criterion,
)
from lavqa_sumo.study.speed_calibration import MAX_LATERAL_MPS2
from lavqa_sumo.study.trial import TrialConfig, obstacle_speed_profile, run_trial, trial_seed

SEED = 7
CALIBRATIONS = Path(__file__).resolve().parents[1] / "results" / "calibration"


@pytest.fixture(scope="module")
def proceed_runs(simulator, scenarios):
    """Per paper scenario, the proceed trials its arrival-gap calibration judged for the chosen gap: the
    calibration seed, the command's trials (``results/calibration/arrival_gaps_<scenario>.csv``)."""
    out = {}
    for name in PAPER_SCENARIOS:
        gap = chosen_gap(gap_calibration_file(CALIBRATIONS, name))
        out[name] = gap_trial_results(simulator, scenarios[name], gap, CALIBRATION_TRIALS, CALIBRATION_SEED)
    return out


# final heading of the ego and where it ends up, per scenario (networks: ../networks/*.nod.xml)
END_HEADING = {"merge": 0.0, "right_turn": 0.0, "left_turn": np.pi}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_reference_matches_the_papers_setup(simulator, scenarios, name):
    sc = scenarios[name]
    ref = reference_mod.reference_for(simulator, sc, sc.spec.ego.depart_pos_m.mid, sc.spec.ego.depart_speed_mps.mid)
    # starts about 90 m before the merge point / intersection
    assert 85.0 <= ref.s_m[ref.maneuver_start_step] <= 95.0
    # the conflict zone (its footprint in the obstacle's lanes) begins within the maneuver
    assert ref.maneuver_start_step < ref.conflict_step < ref.maneuver_end_step
    assert ref.conflict_s_m == ref.s_m[ref.conflict_step]
    # the approach does not slow for right of way: at most to the junction's curve speed
    assert ref.speed_mps[: ref.maneuver_start_step].min() >= ref.speed_mps[ref.maneuver_start_step] - 0.5
    # about 5 s straight; the merge about 2.5 s of maneuver, a turn as long as its speed limit makes it
    # (the speed-profile calibration's measured median for the chosen profile, its lateral acceleration
    # within the criterion's bound); 2 s after it
    assert 4.5 <= ref.maneuver_start_s <= 6.5
    duration = ref.maneuver_end_s - ref.maneuver_start_s
    if sc.spec.maneuver.turn_speed_mps is None:
        assert 1.8 <= duration <= 2.8
    else:
        profiles = pd.read_csv(Path(__file__).resolve().parents[1] / "results" / "calibration" / "speed_profiles.csv")
        chosen = profiles[(profiles["scenario"] == name) & profiles["chosen"]].iloc[0]
        assert chosen["turn_speed_mps"] == sc.spec.maneuver.turn_speed_mps
        assert duration == pytest.approx(chosen["median_maneuver_s"], abs=0.1)
        assert ref.lateral_acceleration_mps2().max() <= MAX_LATERAL_MPS2
    assert ref.duration_s - ref.maneuver_end_s == pytest.approx(2.0, abs=0.011)
    start_heading, end_heading = ref.pose[0, 2], ref.pose[-1, 2]
    assert np.isclose(np.cos(end_heading), np.cos(END_HEADING[name]), atol=0.02)
    assert np.isclose(np.sin(end_heading), np.sin(END_HEADING[name]), atol=0.02)
    if name == "merge":
        # from the centre of its own lane (y = -1.6) to the centre of the oncoming lane (y = +1.6)
        assert ref.pose[0, 1] == pytest.approx(-1.6, abs=0.01)
        assert ref.pose[-1, 1] == pytest.approx(1.6, abs=0.05)
    else:
        assert np.isclose(start_heading % (2 * np.pi), np.pi / 2, atol=0.01)  # northbound on S2C
    assert np.all(np.diff(ref.s_m) >= 0)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_commanded_ego_replays_its_reference_without_the_obstacle(simulator, scenarios, name):
    r = run_trial(
        simulator,
        scenarios[name],
        TrialConfig(method="proceed", latency_ms=0, trial=0, seed=trial_seed(SEED, name, 0), with_obstacle=False),
    )
    ref = r.reference
    assert r.row["completed"] and not r.row["collided"] and not r.row["sumo_collision"]
    assert len(r.ego_pose) == ref.n_steps
    # SUMO's reported pose each step is the reference pose we commanded (moveToXY, exact placement)
    assert np.abs(r.ego_pose[:, :2] - ref.pose[:, :2]).max() < 0.01
    dh = np.angle(np.exp(1j * (r.ego_pose[:, 2] - ref.pose[:, 2])))
    assert np.abs(dh).max() < 1e-3
    assert r.row["time_to_complete_s"] == pytest.approx(ref.duration_s)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_without_the_obstacle_nothing_collides(simulator, scenarios, name):
    rows = [
        run_trial(
            simulator,
            scenarios[name],
            TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(SEED, name, i), with_obstacle=False),
        ).row
        for i in range(10)
    ]
    assert not any(r["collided"] for r in rows)
    assert not any(r["sumo_collision"] for r in rows)
    assert all(r["completed"] for r in rows)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_an_ego_that_always_proceeds_collides_in_most_trials(proceed_runs, name):
    """The arrival-gap criterion on the calibration seed, as stated: the chosen gap's proceed trials
    collide with the obstacle in 80-100% and make contact at most 1 s (median) after the conflict zone,
    the very figures the committed calibration recorded."""
    rate, after_s = judge_gap_trials(proceed_runs[name])
    assert meets_criterion(rate, after_s), (name, rate, after_s)
    committed = pd.read_csv(gap_calibration_file(CALIBRATIONS, name)).query("chosen").iloc[0]
    assert (committed["seed"], committed["trials"]) == (CALIBRATION_SEED, CALIBRATION_TRIALS)
    assert rate == pytest.approx(committed["collision_rate"], abs=1e-12)
    assert after_s == pytest.approx(committed["median_contact_after_zone_s"], abs=1e-9)
    rows = [r.row for r in proceed_runs[name]]
    # collided trials do not complete; the others do
    assert all(r["completed"] != r["collided"] for r in rows)
    assert all((r["min_distance_m"] == 0.0) == r["collided"] for r in rows)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_sumos_own_collision_reports_agree_with_the_footprints(proceed_runs, name):
    rows = [r.row for r in proceed_runs[name]]
    both = [r for r in rows if r["sumo_collision"] and r["collided"]]
    assert both
    lag_steps = np.rint([(r["sumo_collision_time_s"] - r["collision_time_s"]) / 0.01 for r in both])
    if name != "merge":
        agree = np.mean([r["sumo_collision"] == r["collided"] for r in rows])
        assert agree >= 0.9, f"{name}: SUMO and footprints agree in {agree:.0%}"
        # at the junction SUMO reports the same contact, never earlier and at most 10 steps later
        assert lag_steps.min() >= 0 and lag_steps.max() <= 10
    else:
        # in the oncoming lane SUMO checks the ego against the lane it assigns it to: a contact in the
        # lane change's first half, while SUMO still has the ego on its own lane, goes unreported
        # (docs/study.md, "How a trial works", 5)
        half = [r["maneuver_start_s"] + 0.5 * (r["maneuver_end_s"] - r["maneuver_start_s"]) for r in rows]
        missed = [r for r, h in zip(rows, half) if r["collided"] and not r["sumo_collision"]]
        assert all(r["collision_time_s"] < h for r, h in zip(rows, half) if r in missed)
        assert {r["sumo_collision_type"] for r in both} <= {"junction", "collision"}


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_the_obstacle_does_not_yield(proceed_runs, scenarios, name):
    r = next(r for r in proceed_runs[name] if r.row["collided"])
    present = ~np.isnan(r.obstacle_pose[:, 0])
    xy = r.obstacle_pose[present, :2]
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=1) / 0.01
    # it drives its driver model's speeds (drawn before the trial), whatever the ego does
    profile = np.asarray(obstacle_speed_profile(scenarios[name], r.start, r.row["seed"], len(speed) + 2, 0.01))
    err = np.abs(speed - profile[1 : len(speed) + 1])
    assert np.median(err) < 1e-3 and np.quantile(err, 0.99) < 0.05, "the obstacle braked"
    k = int(round(r.row["collision_time_s"] / 0.01))
    assert r.overlap[k]


def test_a_trial_is_deterministic_for_its_seed(simulator, scenarios, monkeypatch):
    sc = scenarios["left_turn"]
    seed = trial_seed(SEED, sc.name, 3)
    a = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=300, trial=3, seed=seed))
    monkeypatch.setattr(reference_mod, "_REFERENCE_CACHE", type(reference_mod._REFERENCE_CACHE)())
    b = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=300, trial=3, seed=seed))
    assert a.reference is not b.reference  # recorded afresh
    assert a.row == b.row or all(
        (a.row[k] == b.row[k]) or (a.row[k] != a.row[k] and b.row[k] != b.row[k]) for k in a.row
    )
    assert np.array_equal(a.ego_pose, b.ego_pose)
    assert np.array_equal(a.obstacle_pose, b.obstacle_pose, equal_nan=True)


def test_trial_seeds_pair_methods_and_differ_between_trials():
    s = [trial_seed(1, "merge", i) for i in range(100)]
    assert len(set(s)) == 100 and all(0 <= v < 2**31 for v in s)
    assert trial_seed(1, "merge", 5) == trial_seed(1, "merge", 5)
    assert trial_seed(1, "merge", 5) != trial_seed(1, "left_turn", 5)
    assert trial_seed(1, "merge", 5) != trial_seed(2, "merge", 5)


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_start_conditions_are_drawn_inside_their_ranges(scenarios, name):
    sc = scenarios[name]
    rng = np.random.default_rng(0)
    draws = [draw_start_conditions(sc, rng) for _ in range(200)]
    e, o = sc.spec.ego, sc.spec.obstacle
    for d in draws:
        assert e.depart_pos_m.low <= d.ego_depart_pos_m <= e.depart_pos_m.high
        assert e.depart_speed_mps.low <= d.ego_depart_speed_mps <= e.depart_speed_mps.high
        assert o.depart_time_s.low <= d.obstacle_depart_time_s <= o.depart_time_s.high
        assert o.speed_mps.low <= d.obstacle_speed_mps <= o.speed_mps.high


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_the_footprint_conflict_is_the_first_overlap_with_the_obstacles_lanes(simulator, scenarios, name):
    from shapely.geometry import LineString, Polygon
    from shapely.ops import unary_union

    from lavqa_sumo.risk.geometry import corridor_rectangles, rectangle_corners
    from lavqa_sumo.sim.network import route_corridor
    from lavqa_sumo.study.reference import footprint_conflict

    sc = scenarios[name]
    ref = reference_mod.reference_for(simulator, sc, sc.spec.ego.depart_pos_m.mid, sc.spec.ego.depart_speed_mps.mid)
    zone = footprint_conflict(ref, sc)
    assert zone is not None and ref.maneuver_start_step <= zone.step <= ref.maneuver_end_step
    assert zone.s_m == ref.s_m[zone.step] and zone.time_s == pytest.approx(zone.step * ref.step_s)
    size = (sc.ego_type.length_m, sc.ego_type.width_m)
    lanes = route_corridor(sc.network, sc.obstacle_edges)
    # shapely on the same segment rectangles: the first overlap is the same step
    seg_pose, seg_size = corridor_rectangles(lanes)
    segments = unary_union([Polygon(rectangle_corners(p, s)) for p, s in zip(seg_pose, seg_size)])

    def first(area):
        return next(k for k in range(ref.n_steps) if Polygon(rectangle_corners(ref.pose[k], size)).intersects(area))

    assert first(segments) == zone.step
    # the lanes buffered with round joins also cover the outside of their bends: at most 5 steps earlier
    buffered = unary_union([LineString(s).buffer(0.5 * w, cap_style="flat") for s, w in lanes])
    assert zone.step - 5 <= first(buffered) <= zone.step


def _measured_gap_s(result, scenario):
    """From a trial's recorded poses: when the obstacle's footprint first overlaps the ego's footprint at
    its contact point on the reference, less when the ego is there [s]."""
    from lavqa_sumo.risk.geometry import rectangles_overlap
    from lavqa_sumo.study.arrival import contact_point

    es = (scenario.ego_type.length_m, scenario.ego_type.width_m)
    os_ = (scenario.obstacle_type.length_m, scenario.obstacle_type.width_m)
    dt = result.reference.step_s
    k_ego, _ = contact_point(scenario, result.reference)
    assert np.allclose(result.ego_pose[k_ego], result.reference.pose[k_ego], atol=1e-6)  # on its reference
    there = result.reference.pose[k_ego][None]
    k_obs = next(
        k
        for k, p in enumerate(result.obstacle_pose)
        if not np.isnan(p[0]) and rectangles_overlap(p[None], os_, there, es).any()
    )
    return (k_obs - k_ego) * dt


@pytest.mark.parametrize("gap_s", [-0.5, 0.0, 1.5])
def test_an_arrival_gap_times_the_obstacle_on_a_users_network(scenario_dir, simulator, gap_s):
    from lavqa_sumo.scenario.load import load_scenario

    # a constant-speed obstacle, so the gap it is given is the gap it drives
    text = MERGE_SCENARIO.replace("depart_pos_m = [95.0, 155.0]\n", f"arrival_gap_s = {gap_s}\naccel_sd_mps2 = 0.0\n")
    (scenario_dir / "timed.toml").write_text(text)
    sc = load_scenario(scenario_dir / "timed.toml")
    r = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0, trial=0, seed=11))
    assert r.row["obstacle_arrival_gap_s"] == gap_s and r.start.obstacle_depart_pos_m >= 0
    assert abs(_measured_gap_s(r, sc) - gap_s) <= 0.03  # two steps: insertion and contact each on a step


@pytest.mark.parametrize("name", ["right_turn", "left_turn"])
def test_an_arrival_gap_on_a_built_in_network_is_drawn_per_trial(scenarios, simulator, name):
    import dataclasses

    sc = scenarios[name]
    o = sc.spec.obstacle
    assert o.arrival_gap_s is not None  # the built-in turns are timed by their arrival gap
    # with the obstacle at constant speed the drawn gap is the gap it drives
    sc = dataclasses.replace(sc, spec=dataclasses.replace(sc.spec, obstacle=dataclasses.replace(o, accel_sd_mps2=0.0)))
    gaps = []
    for i in range(3):
        r = run_trial(
            simulator, sc, TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(1, sc.name, i))
        )
        gap = r.row["obstacle_arrival_gap_s"]
        assert o.arrival_gap_s.low <= gap <= o.arrival_gap_s.high and abs(_measured_gap_s(r, sc) - gap) <= 0.03
        gaps.append(gap)
    assert len(set(gaps)) == 3


def test_an_arrival_gap_that_the_route_cannot_give_fails_the_trial_with_one_line(scenario_dir, simulator):
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.study.tasks import Task, run_task

    (scenario_dir / "late.toml").write_text(
        MERGE_SCENARIO.replace("depart_pos_m = [95.0, 155.0]\n", "arrival_gap_s = -20\n")
    )
    sc = load_scenario(scenario_dir / "late.toml")
    (row,) = run_task(Task(sc, "proceed", 0.0, 0, 3))
    assert "obstacle.arrival_gap_s: -20 s would have the obstacle reach the conflict zone" in row["error"]
