"""TTC against its definition (analytic cases), and the ``ttc``/``ttc_lavqa`` operators on real SUMO."""

import dataclasses
import json
import math
import pathlib

import numpy as np
import pytest

from lavqa_sumo.decision.methods import OperatorSpec, method_names, operator_methods
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.licp import TrackedObstacle
from lavqa_sumo.risk.ttc import TTCSpec, time_to_collision
from lavqa_sumo.sim.network import Path

DT = 0.01
CADENCE = OperatorSpec(trigger="cadence")
"""Questions every 0.1 s (the variant): the same questions for every method, many of them."""
EGO = (4.6, 1.9)
OBS = (4.5, 1.8)
LIMITS = Limits(3.0, 4.5, 9.0)
COV = np.diag([0.3, 0.1, 0.003, 0.2, 0.01])


def reference(speed=10.0, steps=3000, y=-1.6):
    s = np.arange(steps) * speed * DT
    pose = np.column_stack([s, np.full(steps, y), np.zeros(steps)])
    return ReferenceTrajectory(DT, pose, np.full(steps, speed), s, 500, 750)


def along(points, x, y, heading, speed=10.0):
    return TrackedObstacle(np.array([x, y, heading, speed, 0.0]), COV, OBS, (Path.from_points(["L"], points),))


def ttc(obstacles, tau=0.0, state=EgoState(0.0, 10.0), plan=EgoPlan.CONTINUE, ref=None, spec=TTCSpec()):
    return time_to_collision(tau, ref or reference(), state, plan, LIMITS, EGO, obstacles, spec)


def test_head_on_is_the_gap_over_the_closing_speed_within_a_step():
    # centres 40 m apart, closing at 20 m/s: the bumpers touch after (40 - (4.6 + 4.5) / 2) / 20 s
    for x0, v in ((40.0, 10.0), (60.0, 5.0), (25.0, 20.0)):
        exact = (x0 - 0.5 * (EGO[0] + OBS[0])) / (10.0 + v)
        got = ttc([along([(500.0, -1.6), (-500.0, -1.6)], x0, -1.6, math.pi, v)])
        assert exact <= got <= exact + DT + 1e-9
        # TTC(t, tau): the same situation tau later, while the ego carries on
        assert ttc([along([(500.0, -1.6), (-500.0, -1.6)], x0, -1.6, math.pi, v)], tau=0.5) == pytest.approx(
            got - 0.5, abs=DT + 1e-9
        )


def test_crossing_paths_touch_when_both_footprints_reach_the_crossing():
    # the ego along y = 0 at 10 m/s; the obstacle down x = 20 at 10 m/s from y = 20: the ego's front reaches
    # the obstacle's side (x = 19.1) after 1.68 s, when the obstacle's front reaches y = 0.95, also 1.68 s
    ref = reference(y=0.0)
    on_path = along([(20.0, 100.0), (20.0, -500.0)], 20.0, 20.0, -math.pi / 2)
    no_path = TrackedObstacle(np.array([20.0, 20.0, -math.pi / 2, 10.0, 0.0]), COV, OBS, ())
    for o in (on_path, no_path):  # along the network, and at constant velocity without a path
        assert 1.68 - 1e-9 <= ttc([o], ref=ref) <= 1.69 + 1e-9
    # 5 m later the obstacle crosses behind the ego: no contact
    assert ttc([along([(20.0, 100.0), (20.0, -500.0)], 20.0, 30.0, -math.pi / 2)], ref=ref) == math.inf


def test_parallel_lanes_never_touch_and_no_obstacle_is_inf():
    oncoming_next_lane = along([(500.0, 1.6), (-500.0, 1.6)], 40.0, 1.6, math.pi)
    ahead_same_speed = along([(-500.0, -1.6), (500.0, -1.6)], 20.0, -1.6, 0.0)
    assert ttc([oncoming_next_lane]) == math.inf and ttc([ahead_same_speed]) == math.inf
    assert ttc([]) == math.inf
    # beyond the horizon: inf; within a longer one: found
    far = along([(500.0, -1.6), (-500.0, -1.6)], 300.0, -1.6, math.pi)
    assert ttc([far]) == math.inf and ttc([far], spec=TTCSpec(horizon_s=20.0)) == pytest.approx(14.77, abs=0.011)


def test_the_plan_is_executed_during_tau_and_the_least_obstacle_and_mode_count():
    head_on = along([(500.0, -1.6), (-500.0, -1.6)], 40.0, -1.6, math.pi)
    # braking at 9 m/s^2 from 10 m/s during tau = 1.2 s: the ego stops after 5.6 m (Euler steps), then the
    # obstacle closes the rest at 10 m/s
    tau = 1.2
    got = ttc([head_on], tau=tau, plan=EgoPlan.brake_now(9.0))
    s_stop = sum(max(0.0, 10.0 - 9.0 * DT * (k + 1)) * DT for k in range(int(tau / DT)))
    exact = (40.0 - 10.0 * tau - s_stop - 0.5 * (EGO[0] + OBS[0])) / 10.0
    assert exact <= got <= exact + DT + 1e-9
    # the least over obstacles
    later = along([(500.0, -1.6), (-500.0, -1.6)], 80.0, -1.6, math.pi)
    assert ttc([later, head_on]) == ttc([head_on]) < ttc([later])
    # the least over the modes: a path that turns away from the ego's lane at x = 30 beside one that stays
    stays = Path.from_points(["A"], [(50.0, -1.6), (-500.0, -1.6)])
    turns = Path.from_points(["B"], [(50.0, -1.6), (30.0, -1.6), (30.0, 500.0)])
    both = TrackedObstacle(np.array([40.0, -1.6, math.pi, 10.0, 0.0]), COV, OBS, (turns, stays))
    only_turn = TrackedObstacle(np.array([40.0, -1.6, math.pi, 10.0, 0.0]), COV, OBS, (turns,))
    assert ttc([only_turn]) == math.inf and ttc([both]) == pytest.approx(ttc([head_on]), abs=1e-9)


def test_ttc_spec_and_operator_spec_refuse_bad_values():
    from lavqa_sumo.core.config import FieldError

    for bad in (0.0, -1.0, 11.0, math.nan):
        with pytest.raises(FieldError):
            OperatorSpec(ttc_threshold_s=bad)
    with pytest.raises(FieldError):
        TTCSpec(horizon_s=0.0)


def test_the_ttc_methods_are_registered_operators():
    assert {"ttc", "ttc_lavqa"} <= set(method_names()) and {"ttc", "ttc_lavqa"} <= set(operator_methods())


# --- on real SUMO ---------------------------------------------------------------------------------------


def _trial(simulator, sc, method, trial=0, latency_ms=300.0, **config):
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    seed = trial_seed(2026, sc.name, trial)
    return run_trial(simulator, sc, TrialConfig(method=method, latency_ms=latency_ms, trial=trial, seed=seed, **config))


@pytest.mark.sumo
def test_ttc_of_a_proceed_trial_falls_to_zero_at_the_collision(simulator, scenarios):
    from lavqa_sumo.study.trial import _ttc_function

    sc = scenarios["right_turn"]
    et = sc.ego_type
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    seen = {}

    def on_step(v):
        if v.users is not None and v.tracks:
            f = _ttc_function(v.reference, v.state, limits, v.ego.size, v.users, TTCSpec(), sc.spec.prediction)
            seen[v.k] = f(0.0, v.plan)

    r = _trial(simulator, sc, "proceed", latency_ms=0.0, record_others=True, on_step=on_step)
    assert r.row["collided"]
    k_hit = int(round(r.row["collision_time_s"] / DT))
    assert seen[k_hit - 1] <= 0.02 and seen[k_hit] <= 0.02
    # before it, TTC counts down with the clock (within the tracker's noise)
    for lead in (0.2, 0.5, 0.8):
        assert seen[k_hit - int(round(lead / DT))] == pytest.approx(lead, abs=0.06)


@pytest.mark.sumo
def test_the_ttc_operators_ask_the_baselines_questions_and_answer_on_ttc(simulator, scenarios):
    sc = scenarios["right_turn"]
    asked = {}

    def recorder(method):
        def respond(question, perceived):  # always go: every method keeps the proceed trajectory
            asked[method].append((question.asked_step, perceived))
            return question.answers[0].capitalize()

        return respond

    rows = {}
    for m in ("baseline", "ttc", "ttc_lavqa"):
        asked[m] = []
        rows[m] = _trial(simulator, sc, m, respond=recorder(m), operator=CADENCE).row
    steps = {m: [k for k, _ in asked[m]] for m in asked}
    assert steps["baseline"] == steps["ttc"] == steps["ttc_lavqa"] and len(steps["ttc"]) > 20  # the same cadence
    # perceived: LICP for the baseline, a TTC [s] for the others; ttc_lavqa's is never longer, and once the
    # ego is on its turn (constant speed), about tau shorter
    assert all(0.0 <= p <= 1.0 for _, p in asked["baseline"])
    # (before the contact: once the boxes overlap, TTC(t) is 0 while at t + tau they may have parted)
    k_hit = round(rows["ttc"]["collision_time_s"] / DT) if rows["ttc"]["collided"] else math.inf
    pairs = [(a, b) for (k, a), (_, b) in zip(asked["ttc"], asked["ttc_lavqa"]) if k < k_hit]
    assert len(pairs) > 20 and all(b <= a for a, b in pairs)
    close = [(a, b) for a, b in pairs if 0.5 < a < 2.0]
    assert len(close) >= 5 and all(abs(a - b - 0.3) <= 0.02 for a, b in close)
    for m in ("ttc", "ttc_lavqa"):
        assert math.isnan(rows[m]["peak_perceived_risk"])
        log = json.loads(rows[m]["question_log"])
        assert all(e["perceived_ttc_s"] == e["perceived_risk"] for e in log)
    assert list(rows["ttc"]) == list(rows["baseline"])  # the same columns


@pytest.mark.sumo
def test_the_threshold_decides_and_ttc_lavqa_brakes_no_later(simulator, scenarios):
    sc = scenarios["right_turn"]
    proceed = _trial(simulator, sc, "proceed").row
    always = _trial(simulator, sc, "ttc", operator=dataclasses.replace(CADENCE, ttc_threshold_s=10.0)).row
    never = _trial(simulator, sc, "ttc", operator=dataclasses.replace(CADENCE, ttc_threshold_s=0.001)).row
    assert proceed["collided"] and always["braked"]
    # theta at the horizon: the first answer once any contact is predicted, seconds before the collision
    assert always["brake_time_s"] < proceed["collision_time_s"] - 1.0
    # theta below any TTC before contact: the ego carries on as under proceed until the collision
    assert never["collided"] and never["collision_time_s"] == proceed["collision_time_s"]
    assert not never["braked"] or never["brake_time_s"] > never["collision_time_s"]
    ttc, lav = (_trial(simulator, sc, m, operator=CADENCE).row for m in ("ttc", "ttc_lavqa"))
    assert lav["braked"] and (not ttc["braked"] or lav["brake_time_s"] <= ttc["brake_time_s"])


@pytest.mark.sumo
@pytest.mark.parametrize(
    "args, expected",
    [
        (["--ttc-threshold-s", "0"], "--ttc-threshold-s: must be in (0, 10] s, got 0"),
        (["--ttc-threshold-s", "nan"], "--ttc-threshold-s: must be in (0, 10] s, got nan"),
        (["--config", "op.toml"], "op.toml: sweep.operator.ttc_threshold_s: must be in (0, 10] s, got 12"),
    ],
)
def test_bad_ttc_threshold_is_one_line_exit_2(tmp_path, capsys, args, expected):
    from lavqa_sumo.sweep import main

    (tmp_path / "op.toml").write_text("[sweep.operator]\nttc_threshold_s = 12\n")
    args = [str(tmp_path / a) if a.endswith(".toml") else a for a in args]
    assert main([*args, "--methods", "ttc", "--out", str(tmp_path / "r"), "--quiet"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and expected.replace("op.toml", str(tmp_path / "op.toml")) in lines[0], lines
    assert not (tmp_path / "r").exists()


def test_the_default_theta_is_the_committed_calibrations_choice():
    """``TTC_THRESHOLD_S`` is what ``calibrate_ttc`` chose from its committed per-trial table
    (``results/calibration/ttc.csv``), by the criterion's matching of false alarms."""
    import pandas as pd

    from lavqa_sumo.decision.methods import TTC_THRESHOLD_S
    from lavqa_sumo.study.ttc_calibration import matched_threshold

    table = pd.read_csv(pathlib.Path(__file__).resolve().parents[1] / "results" / "calibration" / "ttc.csv")
    safe = table[~table["collided"]]
    assert len(table) == 300 and set(table["scenario"]) == {"merge", "right_turn", "left_turn"}
    assert matched_threshold(safe["min_ttc_0_s"].to_numpy(), safe["fired_licp"].to_numpy()) == TTC_THRESHOLD_S
