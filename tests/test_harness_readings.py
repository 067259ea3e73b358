"""The co-author's harness's readings as named variants (issue 36 item 3): its tracker, the EKF's own
extrapolation, the Phi(-d / 0.2 m) score of the signed box distance, and both cars from rest."""

import dataclasses
import math

import numpy as np
import pytest

from lavqa_sumo.core.config import FieldError, InputError
from lavqa_sumo.risk import geometry
from lavqa_sumo.risk.ekf import CTRVTracker, HarnessTracker, make_tracker
from lavqa_sumo.risk.licp import licp_from_poses, phi_scores
from lavqa_sumo.risk.prediction import PredictionSpec, ekf_extrapolation, predict_mixture
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec, euler_transition
from lavqa_sumo.study.kinematics import KinematicsSpec, with_kinematics
from lavqa_sumo.study.obstacle import ramp_distance_m, ramp_speed_profile, ramp_time_s
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed


def test_the_harness_tracker_infers_the_speed_it_never_measures():
    """A car at 12 m/s turning at 0.2 rad/s, observed in position and yaw only (exact poses, as CARLA's):
    the harness's EKF (R = Q = 0.1 I, P0 = 1000 I) starts at speed 0 and infers it from the positions."""
    truth = np.array([0.0, 0.0, 0.3, 12.0, 0.2])
    tr = make_tracker(np.array([*truth[:3], 99.0]), PerceptionSpec(), TrackingSpec(model="harness"))
    assert isinstance(tr, HarnessTracker) and tr.x[3] == 0.0 and not tr.compiled
    speeds = []
    for _ in range(300):
        truth = euler_transition(truth, 0.01)
        tr.step(np.array([*truth[:3], 99.0]), 0.01)  # the speed observed (99) is never used
        speeds.append(tr.x[3])
    assert abs(speeds[-1] - 12.0) < 0.1 and abs(speeds[1] - 12.0) > 1.0  # converges, and not at once
    assert np.allclose(tr.P, tr.P.T) and np.all(np.linalg.eigvalsh(tr.P) > 0)
    assert isinstance(make_tracker(np.zeros(4), PerceptionSpec(), TrackingSpec()), CTRVTracker)
    with pytest.raises(FieldError, match="must be one of ctrv, harness"):
        TrackingSpec(model="kalman")


def test_the_ekf_extrapolation_is_the_euler_rollout_of_the_tracked_state_with_a_growing_covariance():
    x = np.array([1.0, 2.0, 0.4, 9.0, -0.3])
    P = np.diag([0.2, 0.2, 0.01, 0.3, 0.02])
    t = 0.3 + 0.01 * np.arange(200)
    means, covs = ekf_extrapolation(x, P, t, PredictionSpec(model="ekf"))
    ref = x.copy()
    for _ in range(30):
        ref = euler_transition(ref, 0.01)
    for k in range(200):
        assert np.allclose(means[k], ref[:3], atol=1e-9)
        ref = euler_transition(ref, 0.01)
    sd = np.sqrt(covs[:, 0, 0] + covs[:, 1, 1])
    assert np.all(np.diff(sd) > 0) and np.allclose(covs, covs.transpose(0, 2, 1))
    mix = predict_mixture(x, P, ("a path that is not used",), t, PredictionSpec(model="ekf"))
    assert mix.means.shape == (1, 200, 3) and np.array_equal(mix.means[0], means)
    with pytest.raises(ValueError, match="ascending"):
        ekf_extrapolation(x, P, t[::-1], PredictionSpec(model="ekf"))


def test_the_signed_box_distance_is_the_gap_apart_and_minus_the_depth_inside():
    d = geometry.signed_rectangles_distance(
        [0, 0, 0], (4, 2), np.array([[3.0, 0, 0], [5.0, 0, 0], [0, 0, math.pi / 2], [7, 0, 0]]), (4, 2)
    )
    assert np.allclose(d, [-1.0, 1.0, -2.0, 3.0])
    rng = np.random.default_rng(5)
    a = np.column_stack([rng.normal(0, 3, (400, 2)), rng.uniform(-4, 4, 400)])
    b = np.column_stack([rng.normal(0, 3, (400, 2)), rng.uniform(-4, 4, 400)])
    fast = geometry.signed_rectangles_distance(a, (4.6, 1.9), b, (4.5, 1.8))
    ref = geometry._signed_distance_numpy(a, (4.6, 1.9), b, (4.5, 1.8))
    assert np.allclose(fast, ref, atol=1e-12) and 0.1 < (fast < 0).mean() < 0.9
    apart = fast > 0
    assert np.allclose(fast[apart], geometry.rectangles_distance(a, (4.6, 1.9), b, (4.5, 1.8))[apart])


def test_the_phi_score_is_the_harness_s_and_licp_takes_it():
    ego = np.array([[0.0, 0.0, 0.0]] * 3)
    means = np.array([[[4.6, 0, 0], [4.0, 0, 0], [10.0, 0, 0]]])  # touching, 0.6 m deep, 5.4 m apart
    p = phi_scores(ego, (4.6, 1.9), means, (4.6, 1.9), 0.2)
    assert p.shape == (1, 3) and p[0, 0] == pytest.approx(0.5) and p[0, 1] > 0.99 and p[0, 2] < 1e-12

    class Obstacle:
        mean5 = np.array([10.0, 0.0, math.pi, 8.0, 0.0])
        cov5 = np.diag([0.1, 0.1, 0.01, 0.1, 0.01])
        size = (4.5, 1.8)
        paths = ()

    poses = np.column_stack([np.zeros(100), np.zeros(100), np.zeros(100)])
    phi = licp_from_poses(poses, (4.6, 1.9), [Obstacle()], 0.0, prediction=PredictionSpec(model="ekf", score="phi"))
    exact = licp_from_poses(poses, (4.6, 1.9), [Obstacle()], 0.0, prediction=PredictionSpec(model="ekf"))
    assert phi.value > 0.99 and 0.5 < exact.value <= 1.0  # it drives into the ego within 1 s
    assert not np.array_equal(phi.per_step, exact.per_step)


def test_a_ramp_drives_what_its_distance_says_and_its_time_inverts_it():
    v = ramp_speed_profile(0.0, 1000, 0.01, 2.5, 13.89)
    assert v[0] == 0.0 and v[100] == pytest.approx(2.5) and v.max() == pytest.approx(13.89)
    for t in (0.5, 3.0, 5.55, 9.0):
        d = ramp_distance_m(1.0, 2.5, 13.89, t)
        assert ramp_time_s(1.0, 2.5, 13.89, d) == pytest.approx(t)
        assert d == pytest.approx(
            float(np.sum(ramp_speed_profile(1.0, int(t * 1000), 0.001, 2.5, 13.89))) * 0.001, abs=0.02
        )


def test_from_rest_moves_the_ego_s_start_and_scripts_the_obstacle(scenarios):
    sc = scenarios["right_turn"]
    rest = with_kinematics(sc, KinematicsSpec(kind="from_rest", obstacle_accel_mps2=1.5))
    assert with_kinematics(sc, KinematicsSpec(kind="cruise")) is sc
    # 3.0 m/s^2 for 5 s from rest covers 37.5 m: the start moves 90 - 37.5 m on
    assert rest.spec.ego.depart_pos_m.low == pytest.approx(sc.spec.ego.depart_pos_m.low + 52.5)
    assert rest.spec.ego.depart_speed_mps.high == 0.0
    o = rest.spec.obstacle
    assert (o.accel_mps2, o.accel_sd_mps2, o.speed_mps.high) == (1.5, 0.0, 0.0)
    with pytest.raises(InputError, match="from_rest: the ego would start"):
        with_kinematics(sc, KinematicsSpec(kind="from_rest", straight_s=1.0))
    with pytest.raises(FieldError, match="replaces the driver model"):
        dataclasses.replace(sc.spec.obstacle, accel_mps2=2.0)


@pytest.mark.sumo
def test_from_rest_on_sumo_both_cars_start_at_rest_and_the_obstacle_keeps_its_ramp(simulator, scenarios):
    """On real SUMO: the ego's reference starts at 0 m/s and accelerates at its type's 3 m/s^2; its
    maneuver starts about 5 s in; the obstacle's recorded speed (from its poses) follows its ramp."""
    sc = with_kinematics(scenarios["right_turn"], KinematicsSpec(kind="from_rest", obstacle_accel_mps2=2.5))
    r = run_trial(
        simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=trial_seed(777, sc.name, 0))
    )
    ref = r.reference
    assert ref.speed_mps[0] == 0.0 and ref.speed_mps[100] == pytest.approx(3.0, abs=0.05)
    assert 4.5 <= ref.maneuver_start_step * ref.step_s <= 6.5
    xy = r.obstacle_pose[:, :2]
    present = np.flatnonzero(~np.isnan(xy[:, 0]))
    speed = np.hypot(*np.diff(xy[present], axis=0).T) / 0.01
    assert speed[5] < 1.0 and speed[150] == pytest.approx(2.5 * 1.51, abs=0.3)  # from rest, 2.5 m/s^2
