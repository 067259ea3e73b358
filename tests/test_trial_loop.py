"""The closed loop on a kinematic stand-in simulator: collision judging and completion, in closed form."""

import numpy as np
import pytest
from fakes import LENGTH, FakeSimulator, fake_scenario

from lavqa_sumo.decision import methods
from lavqa_sumo.ego.control import EgoPlan
from lavqa_sumo.study.trial import TrialConfig, run_trial


def test_reference_is_recorded_once_and_reused():
    sim = FakeSimulator()
    sc = fake_scenario(name="fake_cache")
    a = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=200, trial=0, seed=1, with_obstacle=False))
    b = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=300, trial=0, seed=1, with_obstacle=False))
    autopilot = [s for s in sim.started if s.ego_autopilot]
    assert len(autopilot) == 1 and a.reference is b.reference


def test_no_obstacle_completes_in_the_reference_time():
    sim = FakeSimulator()
    r = run_trial(
        sim,
        fake_scenario(name="fake_free"),
        TrialConfig(method="proceed", latency_ms=0, trial=0, seed=1, with_obstacle=False),
    )
    ref = r.reference
    # junction from front x = 100 to 110 at 10 m/s from 10 m: maneuver 9.0 s .. 10.0 s, then 2 s more
    assert ref.maneuver_start_s == pytest.approx(9.0, abs=0.011)
    assert ref.maneuver_end_s == pytest.approx(10.0, abs=0.011)
    assert ref.duration_s == pytest.approx(12.0, abs=0.011)
    assert r.row["completed"] and not r.row["collided"]
    assert r.row["time_to_complete_s"] == pytest.approx(ref.duration_s)
    assert np.isnan(r.row["min_distance_m"])
    # the ego was commanded every step, to the reference pose
    assert np.allclose(r.ego_pose, ref.pose, atol=1e-9)


def test_collision_with_a_standing_obstacle_at_the_closed_form_time():
    sim = FakeSimulator()
    x_obstacle_front = 80.0  # standing car: occupies x in [76, 80]
    sc = fake_scenario(obstacle_edge="S", obstacle_pos=(x_obstacle_front, x_obstacle_front), name="fake_hit")
    r = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=0, trial=0, seed=1))
    # ego front starts at 10 m, 10 m/s; contact when its front reaches the obstacle's rear
    t_contact = (x_obstacle_front - LENGTH["obstacle"] - 10.0) / 10.0
    assert r.row["collided"] and not r.row["completed"]
    assert r.row["collision_time_s"] == pytest.approx(t_contact, abs=0.0101)
    assert r.row["min_distance_m"] == 0.0
    # before contact the distance falls at the closing speed
    k = int(round((t_contact - 1.0) / 0.01))
    assert r.distance_m[k] == pytest.approx(10.0, abs=0.11)


def test_head_on_obstacle_passes_in_another_lane_never_collides_when_far():
    sim = FakeSimulator()
    sc = fake_scenario(obstacle_edge="R", obstacle_pos=(1000.0, 1000.0), obstacle_speed=(5.0, 5.0), name="fake_far")
    r = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=0, trial=0, seed=1))
    assert not r.row["collided"] and r.row["completed"]
    # the fronts start 990 m apart and close at 15 m/s until the ego completes
    assert r.row["min_distance_m"] == pytest.approx(990.0 - 15.0 * r.reference.duration_s, abs=1e-6)


class _StopAtConflict(methods.Proceed):
    name = "stop_at_conflict"

    def __init__(self, reference):
        self.reference = reference

    def plan(self, step, ego_state, scene=None):
        return EgoPlan.stop_before(self.reference.conflict_s_m - 1.0)


def test_a_stopping_method_avoids_the_collision_and_does_not_complete(monkeypatch):
    # a method of the test's own, added in one place: the registry
    monkeypatch.setitem(
        methods.REGISTRY,
        "stop_at_conflict",
        methods.MethodInfo(
            "stop_at_conflict", "stops 1 m before the conflict", lambda ctx: _StopAtConflict(ctx.reference)
        ),
    )
    sim = FakeSimulator()
    sc = fake_scenario(obstacle_edge="S", obstacle_pos=(108.0, 108.0), name="fake_stop")  # inside the junction
    hit = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=0, trial=0, seed=1))
    assert hit.row["collided"]
    safe = run_trial(sim, sc, TrialConfig(method="stop_at_conflict", latency_ms=0, trial=0, seed=1))
    assert not safe.row["collided"] and not safe.row["completed"]
    front = safe.ego_pose[-1, 0] + LENGTH["ego"] / 2
    assert 98.8 < front <= 99.0 + 1e-6  # stopped at the line, 1 m before the junction
