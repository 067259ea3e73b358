"""The ``withhold`` yield (issue 24 item 1): full braking with the maneuver withheld, straight on past
its pivot; pure, on a synthetic turning reference."""

import math

import numpy as np
import pytest

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.decision.operator import AnswerExecutor
from lavqa_sumo.decision.vqa import make_question
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.licp import ego_poses_after
from lavqa_sumo.risk.ttc import ego_poses_at_constant_speed, ego_state_after

DT = 0.01
LIMITS = Limits(3.0, 4.5, 9.0)


def turning_reference(speed=8.0, steps=900, start=500, radius_m=10.0):
    """Straight along +x until step ``start``, then a left quarter circle of ``radius_m``, then straight."""
    s = np.arange(steps) * speed * DT
    s0 = s[start]
    arc = 0.5 * math.pi * radius_m
    pose = np.empty((steps, 3))
    for k, q in enumerate(s):
        if q <= s0:
            pose[k] = (q, 0.0, 0.0)
        elif q <= s0 + arc:
            a = (q - s0) / radius_m
            pose[k] = (s0 + radius_m * math.sin(a), radius_m * (1 - math.cos(a)), a)
        else:
            pose[k] = (s0 + radius_m, radius_m + (q - s0 - arc), 0.5 * math.pi)
    end = start + int(arc / (speed * DT))
    return ReferenceTrajectory(DT, pose, np.full(steps, speed), s, start, end)


def test_the_withheld_path_is_the_reference_up_to_the_pivot_and_straight_on_along_its_heading_past_it():
    ref = turning_reference()
    pivot = float(ref.s_m[550])  # inside the turn
    x0, y0, h0 = ref.pose_at(pivot)
    assert h0 > 0.1  # the pivot's heading is not the approach's
    for s in (10.0, pivot - 1.0, pivot):
        assert ref.pose_on(s, pivot) == ref.pose_at(s)
    for d in (0.5, 3.0, 12.0):
        x, y, h = ref.pose_on(pivot + d, pivot)
        assert (x, y, h) == pytest.approx((x0 + d * math.cos(h0), y0 + d * math.sin(h0), h0))
        assert ref.pose_on(pivot + d, None) == ref.pose_at(pivot + d)
    s = np.linspace(0.0, pivot + 20.0, 57)
    assert np.allclose(ref.poses_on(s, pivot), [ref.pose_on(q, pivot) for q in s], atol=1e-12)
    assert np.array_equal(ref.poses_on(s, None), ref.poses_at(s))


def executor():
    ref = turning_reference()
    return ref, AnswerExecutor(ref, LIMITS.emergency_decel_mps2, "withhold", LIMITS.emergency_decel_mps2)


def test_a_stop_before_the_maneuver_pivots_at_its_start_and_one_inside_it_where_the_ego_is():
    ref, ex = executor()
    q = make_question("right_turn", "red car", 1, 0, "obstacle")
    start_s = float(ref.s_m[ref.maneuver_start_step])
    assert ex.execute("Stop", q, 100, EgoState(float(ref.s_m[400]), 8.0)) == "executed"
    assert ex.current == EgoPlan.withhold(9.0, start_s) and ex.current.brake_mps2 == 9.0
    ref, ex = executor()
    inside = float(ref.s_m[540])
    assert ex.execute("Stop", q, 100, EgoState(inside, 8.0)) == "executed"
    assert ex.current.straight_from_s_m == inside


def test_a_go_releases_a_withheld_stop_before_the_pivot_and_is_infeasible_past_it():
    ref, ex = executor()
    q1, q2 = (make_question("right_turn", "red car", i, 0, "obstacle") for i in (1, 2))
    ex.execute("Stop", q1, 100, EgoState(float(ref.s_m[400]), 8.0))
    pivot = ex.current.straight_from_s_m
    assert ex.execute("Go", q2, 150, EgoState(pivot - 0.5, 0.0)) == "executed"
    assert ex.current == EgoPlan.CONTINUE and ex.releases == 1
    ref, ex = executor()
    ex.execute("Stop", q1, 100, EgoState(float(ref.s_m[495]), 8.0))
    pivot = ex.current.straight_from_s_m
    status = ex.execute("Go", q2, 150, EgoState(pivot + 0.5, 2.0))
    assert status.startswith("rejected: infeasible") and ex.current.straight_from_s_m == pivot


def stepped_poses(ref, state, plan, delay, horizon):
    """An independent rollout: the plan for ``delay`` steps, then the go answer if the ego can still take
    up its maneuver (else the plan on), each pose on the path the ego is on."""
    for _ in range(delay):
        state = longitudinal_step(state, plan, ref, LIMITS, DT)
    off = state.s_m > plan.straight_from_s_m
    after = plan if off else EgoPlan.CONTINUE
    poses = []
    for _ in range(horizon):
        poses.append(ref.pose_on(state.s_m, plan.straight_from_s_m) if off else ref.pose_at(state.s_m))
        state = longitudinal_step(state, after, ref, LIMITS, DT)
    return np.array(poses)


@pytest.mark.parametrize("start_step, delay", [(480, 30), (495, 20), (530, 0), (530, 40), (300, 40)])
def test_licp_sees_the_ego_where_the_loop_puts_it_under_a_withheld_maneuver(start_step, delay):
    ref = turning_reference()
    state = EgoState(float(ref.s_m[start_step]), float(ref.speed_mps[start_step]))
    pivot = max(state.s_m, float(ref.s_m[ref.maneuver_start_step]))
    plan = EgoPlan.withhold(LIMITS.emergency_decel_mps2, pivot)
    got = ego_poses_after(ref, state, plan, LIMITS, DT, delay, 200)
    assert np.allclose(got, stepped_poses(ref, state, plan, delay, 200), atol=1e-12)
    # and a brake that carries the ego past the pivot before the answer leaves it on the straight line,
    # never on the turn (with no delay the ego is still at the pivot, and the go answer takes the turn)
    if start_step >= 495 and delay > 0:
        assert np.allclose(got[-1, 2], ref.pose_at(pivot)[2]) and got[-1, 2] < ref.pose[-1, 2]


def test_the_ttc_rollout_of_an_ego_past_its_pivot_goes_straight_on():
    ref = turning_reference()
    state = EgoState(float(ref.s_m[520]), 8.0)
    plan = EgoPlan.withhold(LIMITS.emergency_decel_mps2, state.s_m)
    at = ego_state_after(ref, state, plan, LIMITS, 20)
    assert plan.off_path(at.s_m)
    u = np.arange(0, 101) * DT
    poses = ego_poses_at_constant_speed(ref, at, u, plan.straight_from_s_m)
    h = ref.pose_at(plan.straight_from_s_m)[2]
    assert np.allclose(poses[:, 2], h)
    assert np.allclose(np.diff(poses[:, :2], axis=0), at.v_mps * DT * np.array([math.cos(h), math.sin(h)]))


def test_withhold_is_a_yield_mode_of_the_operator_spec():
    assert OperatorSpec(yield_mode="withhold").yield_mode == "withhold"


def test_an_ego_past_its_pivot_asks_nothing_more():
    from lavqa_sumo.decision.methods import Scene
    from lavqa_sumo.decision.operator import QuestionTrigger

    ref = turning_reference()
    scene = Scene(("obstacle",), (0.3,), lambda tau, plan: 0.9)
    for trigger in ("cadence", "rising_risk", "instance"):
        t = QuestionTrigger(OperatorSpec(trigger=trigger), ref, DT)
        pivot = float(ref.s_m[ref.maneuver_start_step])
        plan = EgoPlan.withhold(9.0, pivot)
        assert t.reason(510, EgoState(pivot - 0.5, 3.0), scene, None, plan) != ""  # still before it
        assert t.reason(520, EgoState(pivot + 0.5, 3.0), scene, None, plan) == ""
