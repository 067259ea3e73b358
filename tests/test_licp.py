"""LICP against its definition: zero when apart, rising with tau when closing, Monte Carlo of the same model."""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from montecarlo import boxes_overlap, split_by_distance

from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.collision import collision_probability
from lavqa_sumo.risk.licp import LICPSpec, TrackedObstacle, latency_induced_collision_probability
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture
from lavqa_sumo.sim.network import Path

DT = 0.01
EGO = (4.6, 1.9)
OBS = (4.5, 1.8)
LIMITS = Limits(3.0, 4.5, 9.0)


def reference(speed=10.0, steps=2000, y=-1.6):
    s = np.arange(steps) * speed * DT
    pose = np.column_stack([s, np.full(steps, y), np.zeros(steps)])
    return ReferenceTrajectory(DT, pose, np.full(steps, speed), s, 500, 750)


def oncoming(x=60.0, speed=10.0, y=-1.6):
    """An obstacle in the ego's lane driving towards it (-x)."""
    path = Path.from_points(["L"], [(500.0, y), (-500.0, y)])
    return TrackedObstacle(np.array([x, y, np.pi, speed, 0.0]), np.diag([0.3, 0.1, 0.003, 0.2, 0.01]), OBS, (path,))


def licp(tau, obstacles, ref=None, state=EgoState(0.0, 10.0), spec=LICPSpec()):
    ref = ref or reference()
    return latency_induced_collision_probability(tau, ref, state, EgoPlan.CONTINUE, LIMITS, EGO, obstacles, spec)


def test_zero_for_an_obstacle_far_away_or_moving_apart():
    far = oncoming(x=400.0)
    assert licp(0.4, [far]).value < 1e-9
    ahead_fleeing = TrackedObstacle(
        np.array([30.0, -1.6, 0.0, 25.0, 0.0]),
        np.diag([0.3, 0.1, 0.003, 0.2, 0.01]),
        OBS,
        (Path.from_points(["L"], [(-500.0, -1.6), (500.0, -1.6)]),),
    )
    assert all(licp(tau, [ahead_fleeing]).value < 1e-9 for tau in (0.0, 0.5, 1.0, 2.0))


def test_rises_with_tau_for_an_obstacle_closing_on_the_ego_path():
    # centres 40 m apart closing at 20 m/s: the footprints touch after (40 - 4.55) / 20 = 1.77 s, and the
    # horizon looks 0.39 s beyond t_d
    values = [licp(tau, [oncoming(x=40.0)]).value for tau in (0.0, 0.5, 1.0, 1.25, 1.5, 2.0)]
    assert values[0] < 1e-6 and values[-1] > 0.9
    assert all(b >= a for a, b in zip(values, values[1:]))
    assert values[3] < values[4] < values[5]


def test_one_step_horizon_is_the_collision_probability_of_the_predicted_state():
    ob = oncoming(x=35.0)
    tau = 1.5
    r = licp(tau, [ob], spec=LICPSpec(horizon_steps=1))
    mix = predict_mixture(ob.mean5, ob.cov5, ob.paths, [tau])
    ego_at_td = (10.0 * tau, -1.6, 0.0)
    expected = collision_probability(ego_at_td, EGO, mix.means[0, 0], mix.covs[0, 0], OBS)
    assert 0.01 < expected < 0.99  # an informative case
    assert r.value == pytest.approx(expected, abs=1e-12)


def test_tau_zero_is_the_current_scene_risk():
    ob = oncoming(x=12.0)
    r0 = licp(0.0, [ob], spec=LICPSpec(horizon_steps=1))
    expected = collision_probability((0.0, -1.6, 0.0), EGO, ob.mean5[:3], np.diag([0.3, 0.1, 0.003]), OBS)
    assert r0.value == pytest.approx(expected, abs=1e-9)


def test_matches_a_brute_force_monte_carlo_of_the_same_definition():
    """Sample the tracker's state at t and the prediction model's randomness, roll each sample forward,
    and count footprint overlaps at each horizon step after t_d; LICP is the max over steps."""
    spec = PredictionSpec(accel_sd_mps2=1.0, lateral_sd_rate_mps=0.2, heading_sd_rate_radps=0.05)
    y_lane = 1.6
    path = Path.from_points(["L"], [(-500.0, y_lane), (500.0, y_lane)])  # the obstacle drives +x in y = 1.6
    cov5 = np.array(
        [
            [0.5, 0.05, 0.0, 0.1, 0.0],
            [0.05, 0.15, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.004, 0.0, 0.0],
            [0.1, 0.0, 0.0, 0.3, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.01],
        ]
    )
    mean5 = np.array([-14.0, 1.2, 0.0, 14.0, 0.0])  # overtaking the ego while drifting right
    ob = TrackedObstacle(mean5, cov5, OBS, (path,))
    tau, H = 1.5, 40
    ref = reference(speed=8.0, y=-0.2)
    r = latency_induced_collision_probability(
        tau, ref, EgoState(0.0, 8.0), EgoPlan.CONTINUE, LIMITS, EGO, [ob], LICPSpec(horizon_steps=H), spec
    )
    rng = np.random.default_rng(99)
    n = 200_000
    x0 = rng.multivariate_normal(mean5, cov5, n, method="cholesky")
    a = rng.standard_normal(n) * spec.accel_sd_mps2
    lat_rate = rng.standard_normal(n) * spec.lateral_sd_rate_mps
    head0 = rng.standard_normal(n) * np.sqrt(cov5[2, 2])
    head_rate = rng.standard_normal(n) * spec.heading_sd_rate_radps

    # only the draws the centres' distance leaves undecided go through the separating-axis test (the tests'
    # own, montecarlo.boxes_overlap, not the package's geometry)
    def step(h):
        t = tau + h * DT
        x = x0[:, 0] + x0[:, 3] * t + 0.5 * a * t * t
        y = x0[:, 1] + lat_rate * t
        th = head0 + head_rate * t
        ego = r.ego_poses[h]
        sure, undecided = split_by_distance((x - ego[0]) ** 2 + (y - ego[1]) ** 2, EGO, OBS)
        poses = np.column_stack([x[undecided], y[undecided], th[undecided]])
        hits = int(sure.sum()) + int(boxes_overlap(ego, EGO, poses, OBS).sum())
        return hits / n

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:  # the steps are independent
        p_mc = np.array(list(pool.map(step, range(H))))
    assert 0.05 < p_mc.max() < 0.95  # informative
    assert np.abs(r.per_step - p_mc).max() < 0.006  # 200k samples: sd <= 0.0011 per step
    assert r.value == pytest.approx(p_mc.max(), abs=0.006)


def test_several_obstacles_combine_as_any_and_closest_only_keeps_one():
    near, other = oncoming(x=30.0), oncoming(x=34.0, y=-1.0)
    ref = reference()
    one = licp(1.2, [near], ref, spec=LICPSpec(horizon_steps=1)).value
    two = licp(1.2, [other], ref, spec=LICPSpec(horizon_steps=1)).value
    both = licp(1.2, [near, other], ref, spec=LICPSpec(horizon_steps=1)).value
    assert both == pytest.approx(1 - (1 - one) * (1 - two))
    closest = licp(1.2, [other, near], ref, spec=LICPSpec(horizon_steps=1, closest_only=True)).value
    assert closest == pytest.approx(one)


def test_over_a_horizon_the_users_combine_step_by_step_then_the_maximum_is_taken():
    users = [oncoming(x=30.0), oncoming(x=36.0, y=-1.0), oncoming(x=44.0, y=-2.2, speed=12.0)]
    ref = reference()
    singles = [licp(1.0, [u], ref).per_step for u in users]
    together = licp(1.0, users, ref)
    expected = 1 - np.prod([1 - s for s in singles], axis=0)
    assert np.allclose(together.per_step, expected) and together.value == pytest.approx(expected.max())
    assert together.value > max(s.max() for s in singles)  # any of them: more than the riskiest alone


def test_the_plan_during_the_latency_moves_the_ego():
    ob = oncoming(x=45.0)
    ref = reference()
    go = latency_induced_collision_probability(1.0, ref, EgoState(0.0, 10.0), EgoPlan.CONTINUE, LIMITS, EGO, [ob])
    braking = latency_induced_collision_probability(
        1.0, ref, EgoState(0.0, 10.0), EgoPlan.stop_before(12.0), LIMITS, EGO, [ob]
    )
    assert braking.ego_poses[0, 0] < go.ego_poses[0, 0]
    assert go.ego_poses[0, 0] == pytest.approx(10.0, abs=0.11)


def test_reading_the_reference_gives_the_poses_stepping_gives():
    """ego_poses_after's shortcut (read arc lengths off the reference) equals the step-by-step loop."""
    from lavqa_sumo.ego.control import longitudinal_step
    from lavqa_sumo.risk.licp import ego_poses_after

    n = 900  # standstill (repeated arc lengths), accelerate, brake, cruise, accelerate: within the limits
    acc = np.zeros(n)
    acc[5:485], acc[500:633], acc[700:] = 2.5, -3.0, 1.0
    v = np.maximum(np.cumsum(acc * 0.01), 0.0)
    s = np.concatenate([[0.0], np.cumsum(v[1:] * 0.01)])
    th = np.linspace(0.0, 1.2, n)
    pose = np.column_stack([np.cumsum(np.cos(th)) * 0.1, np.cumsum(np.sin(th)) * 0.1, th])
    ref = ReferenceTrajectory(0.01, pose, v, s, 300, 600)
    limits = Limits(3.0, 4.5, 9.0)

    def loop(state, plan, delay, horizon):
        for _ in range(delay):
            state = longitudinal_step(state, plan, ref, limits, 0.01)
        out = []
        for _ in range(horizon):
            out.append(ref.pose_at(state.s_m))
            state = longitudinal_step(state, EgoPlan.CONTINUE, ref, limits, 0.01)
        return np.array(out)

    state = EgoState(float(s[0]), float(v[0]))
    for k in range(n + 60):  # on the reference, and past its end
        for delay in (0, 30):
            got = ego_poses_after(ref, state, EgoPlan.CONTINUE, limits, 0.01, delay, 40)
            assert np.allclose(got, loop(state, EgoPlan.CONTINUE, delay, 40), rtol=0, atol=1e-9)
        state = longitudinal_step(state, EgoPlan.CONTINUE, ref, limits, 0.01)
    # off the reference (braking) the loop runs; the result is the same by construction
    # a recording that breaks the limits (a jump in speed) is stepped, not read off
    jump = ReferenceTrajectory(
        0.01,
        pose,
        np.where(np.arange(n) < 100, 0.0, 15.0),
        np.cumsum(np.where(np.arange(n) < 100, 0.0, 0.15)),
        300,
        600,
    )
    st = EgoState(float(jump.s_m[99]), 0.0)
    got = ego_poses_after(jump, st, EgoPlan.CONTINUE, limits, 0.01, 0, 40)
    ref_backup, ref = ref, jump
    assert np.allclose(got, loop(st, EgoPlan.CONTINUE, 0, 40))
    ref = ref_backup
    braking = EgoState(float(s[400]), 5.0)
    stop = EgoPlan.stop_before(float(s[500]))
    assert np.allclose(ego_poses_after(ref, braking, stop, limits, 0.01, 30, 40), loop(braking, stop, 30, 40))
