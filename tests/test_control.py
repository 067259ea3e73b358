"""The longitudinal controller against closed-form kinematics."""

import numpy as np
import pytest

from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step, required_deceleration
from lavqa_sumo.ego.reference import ReferenceTrajectory

DT = 0.01
LIMITS = Limits(accel_mps2=3.0, decel_mps2=4.5, emergency_decel_mps2=9.0)


def make_reference(speeds):
    speeds = np.asarray(speeds, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(speeds[1:] * DT)])
    pose = np.column_stack([s, np.zeros_like(s), np.zeros_like(s)])
    return ReferenceTrajectory(DT, pose, speeds, s, 10, 20)


def run(state, plan, ref, steps):
    out = [state]
    for _ in range(steps):
        state = longitudinal_step(state, plan, ref, LIMITS, DT)
        out.append(state)
    return out


def test_required_deceleration_closed_form():
    assert required_deceleration(0.0, 10.0, 25.0) == pytest.approx(2.0)
    assert required_deceleration(0.0, 0.0, -5.0) == 0.0
    assert required_deceleration(30.0, 1.0, 25.0) == float("inf")


def test_continue_replays_the_reference_exactly():
    rng = np.random.default_rng(4)
    accel = rng.uniform(-4.0, 2.5, 600)
    speeds = np.clip(12.0 + np.cumsum(accel * DT), 0.5, None)
    ref = make_reference(speeds)
    states = run(EgoState(0.0, speeds[0]), EgoPlan.CONTINUE, ref, len(speeds) - 1)
    assert np.allclose([st.s_m for st in states], ref.s_m, atol=1e-9)
    assert np.allclose([st.v_mps for st in states], ref.speed_mps, atol=1e-9)


def test_continue_respects_the_acceleration_limit():
    ref = make_reference(np.full(400, 15.0))
    states = run(EgoState(0.0, 0.0), EgoPlan.CONTINUE, ref, 300)
    acc = np.array([st.a_mps2 for st in states[1:]])
    assert acc.max() <= LIMITS.accel_mps2 + 1e-6
    assert states[-1].v_mps == pytest.approx(min(15.0, 3.0 * 3.0), abs=1e-6)


@pytest.mark.parametrize("v0, gap", [(15.0, 40.0), (10.0, 12.0), (16.67, 16.0)])
def test_feasible_stop_ends_just_before_the_line(v0, gap):
    ref = make_reference(np.full(2000, v0))
    states = run(EgoState(0.0, v0), EgoPlan.stop_before(gap), ref, 2000)
    final = states[-1]
    assert final.v_mps == 0.0
    assert gap - 0.2 <= final.s_m <= gap + 1e-9
    decel = -np.array([st.a_mps2 for st in states[1:]])
    assert decel.max() <= LIMITS.emergency_decel_mps2 + 1e-9
    # the deceleration is the constant one of the closed form
    assert decel[0] == pytest.approx(v0 * v0 / (2 * gap), rel=1e-6)


def test_infeasible_stop_overshoots_at_emergency_deceleration():
    v0, gap = 15.0, 5.0
    ref = make_reference(np.full(1000, v0))
    states = run(EgoState(0.0, v0), EgoPlan.stop_before(gap), ref, 1000)
    closed_form = v0 * v0 / (2 * LIMITS.emergency_decel_mps2)
    assert states[-1].v_mps == 0.0
    assert states[-1].s_m == pytest.approx(closed_form, abs=v0 * DT)
    assert states[-1].s_m > gap


def test_stopped_ego_holds_then_resumes():
    ref = make_reference(np.full(3000, 10.0))
    states = run(EgoState(0.0, 10.0), EgoPlan.stop_before(20.0), ref, 800)
    held = states[-1]
    assert held.v_mps == 0.0 and states[-200].v_mps == 0.0
    resumed = run(held, EgoPlan.CONTINUE, ref, 600)
    assert resumed[-1].v_mps == pytest.approx(10.0) and resumed[-1].s_m > held.s_m + 30
