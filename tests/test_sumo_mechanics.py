"""The paper's mechanics on real SUMO: a stop answer brakes the ego at once, the obstacle drives its
driver model's speeds, and the predictor's 95% region covers where it goes."""

import json

import numpy as np
import pytest
from conftest import former_perception

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.study.calibration import calibration_trial, coverage_rows
from lavqa_sumo.study.trial import TrialConfig, obstacle_speed_profile, run_trial, trial_seed

pytestmark = pytest.mark.sumo

BRAKE_ALONG_PATH = OperatorSpec(trigger="cadence", yield_mode="brake", yield_decel="decel")
"""Questions at a cadence and a stop that brakes along the path at the type's decel (the variants)."""


@pytest.mark.parametrize("name", ["merge", "right_turn", "left_turn"])
def test_a_brake_along_the_path_brakes_at_once_wherever_the_ego_is_and_is_never_rejected(simulator, scenarios, name):
    sc = scenarios[name]
    seed = trial_seed(2026, sc.name, 0)
    r = run_trial(
        simulator,
        sc,
        TrialConfig(
            method="baseline",
            latency_ms=300.0,
            trial=0,
            seed=seed,
            operator=BRAKE_ALONG_PATH,
            respond=lambda q, p: q.answers[1].capitalize(),  # always the stop word
            with_obstacle=True,
        ),
    )
    row = r.row
    assert row["braked"] and row["rejected"] == 0 and row["questions"] > 0
    dt = r.reference.step_s
    k = int(round(row["brake_time_s"] / dt))
    assert k == int(round(row["first_question_s"] / dt)) + 30  # the first answer, 0.3 s after it was asked
    # SUMO's ego decelerates at the type's decel from that step to a standstill, and holds
    speed = np.hypot(*np.diff(r.ego_pose[:, :2], axis=0).T) / dt
    decel = sc.ego_type.decel_mps2
    v0 = speed[k - 1]
    stop = k + int(np.ceil(v0 / decel / dt))
    # (speeds from chords of SUMO's poses: where its lane shapes bend a chord is off by up to ~2 mm)
    d = np.diff(speed[k : stop - 1])
    assert d.mean() == pytest.approx(-decel * dt, abs=1e-5) and np.quantile(np.abs(d + decel * dt), 0.95) < 1e-3
    assert np.all(speed[stop + 1 :] < 1e-6)
    assert not row["completed"]  # never released: an operator who always says stop deadlocks it


def test_the_obstacle_drives_its_driver_models_speeds_in_sumo(simulator, scenarios):
    sc = scenarios["left_turn"]
    seed = trial_seed(2026, sc.name, 1)
    r = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=1, seed=seed))
    present = np.flatnonzero(~np.isnan(r.obstacle_pose[:, 0]))
    v_sumo = np.hypot(*np.diff(r.obstacle_pose[present, :2], axis=0).T) / r.reference.step_s
    n = len(r.ego_pose) + 1000
    profile = np.asarray(obstacle_speed_profile(sc, r.start, seed, n, r.reference.step_s))
    assert profile.std() > 0.05  # it does vary
    # SUMO's displacement per step is the profile's speed of that step (away from the junction's lane
    # joints, where SUMO's positions on consecutive lanes can differ by a few cm)
    got = v_sumo[:200]
    want = profile[1 : 1 + len(got)]
    assert np.median(np.abs(got - want)) < 1e-3


def test_the_predicted_95_percent_region_covers_the_obstacle_on_a_seeded_run(simulator, scenarios):
    """The lane mixture with the former default's tracker (the calibrated predictor: 90-99% in
    docs/calibration.md); the default's EKF extrapolation is overconfident by choice of the perception
    criterion (10-49% at the default, results/calibration/coverage.csv), reported, not guarded here."""
    base = scenarios["left_turn"]
    sc = former_perception(base)
    rng = np.random.default_rng(np.random.SeedSequence([2026, 7]))
    rows = []
    for i in range(3):
        rows += coverage_rows(sc, calibration_trial(simulator, sc, i, 2026), i, (0.4, 1.0, 2.0), 0.5, rng)
    for h in (0.4, 1.0, 2.0):
        inside = [r["inside_95"] for r in rows if r["horizon_s"] == h]
        assert len(inside) >= 20
        assert 0.8 <= np.mean(inside) <= 1.0, (h, np.mean(inside))


def test_a_withheld_turn_goes_straight_on_in_sumo_and_cannot_be_taken_up_again(simulator, scenarios):
    sc = scenarios["right_turn"]
    seed = trial_seed(2026, sc.name, 0)
    ref = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=0, seed=seed)).reference
    k_stop = ref.maneuver_start_step + 40  # 0.4 s into the turn

    def respond(q, p):  # the one question taking effect in the 0.1 s up to k_stop says stop, every other go
        return q.answers[1 if k_stop - 10 < q.asked_step + 30 <= k_stop else 0].capitalize()

    spec = OperatorSpec(trigger="cadence", yield_mode="withhold")  # the withhold at emergencyDecel, every 0.1 s
    r = run_trial(
        simulator,
        sc,
        TrialConfig(method="baseline", latency_ms=300.0, trial=0, seed=seed, operator=spec, respond=respond),
    )
    row = r.row
    k = int(round(row["brake_time_s"] / ref.step_s))
    assert row["braked"] and k_stop - 10 < k <= k_stop
    # the go answers still in flight are infeasible, and the ego off its path asks nothing more
    assert row["rejected"] > 0 and "withheld past its start" in row["rejections"]
    assert max(e["asked_s"] for e in json.loads(row["question_log"])) <= row["brake_time_s"]
    assert row["released"] == 0 and not row["completed"]
    # from the brake on, SUMO has the ego straight on along the heading it had then, to a standstill
    pivot_heading = r.ego_pose[k, 2]
    after = r.ego_pose[k:]
    assert np.allclose(after[:, 2], pivot_heading, atol=1e-6)
    step = np.diff(after[:, :2], axis=0)
    moving = np.hypot(*step.T) > 1e-6
    assert moving.sum() > 10
    direction = np.arctan2(step[moving, 1], step[moving, 0])
    assert np.allclose(direction, pivot_heading, atol=1e-3)
    assert np.all(np.hypot(*step[-50:].T) < 1e-9)  # at rest, and held there
    # while on the turn the reference's heading goes on changing: the ego did not follow it
    assert abs(ref.pose[ref.maneuver_end_step, 2] - pivot_heading) > 0.5
