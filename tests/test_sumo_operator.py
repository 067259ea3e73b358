"""The question loop on real SUMO: a trial where the ego on its own collides and the operators prevent it,
in detail."""

import json

import numpy as np
import pytest
from conftest import former_perception

from lavqa_sumo.decision.methods import OperatorSpec, method_names
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

# With a 2 s horizon the operators can act in time (with the paper's 0.4 s they see the danger only
# when braking can no longer avoid it, see docs/study.md). The properties below hold on every trial of a
# set of the calibration seed, not on one trial found by searching: the paired start conditions, the
# answers' timing and words, LAVQA's stops no later than the baseline's, the yields' cost; and that the
# effect exists on the set (a trial where the ego collides on its own and no operator does).
# The mechanics: questions at a cadence, stop answers that brake at once along the path (the variants).
SPEC = OperatorSpec(horizon_s=2.0, trigger="cadence", yield_mode="brake", yield_decel="decel", baseline_view="fresh")
TRIALS = range(6)
"""The set: the first trials of the calibration seed 777."""


@pytest.mark.parametrize("name, latency_ms", [("right_turn", 300.0), ("merge", 300.0)])
def test_the_operators_hold_their_protocol_on_every_trial_and_prevent_collisions_of_the_ego_on_its_own(
    simulator, scenarios, name, latency_ms
):
    sc = scenarios[name]
    prevented = 0
    for trial in TRIALS:
        seed = trial_seed(777, sc.name, trial)
        rows = {
            m: run_trial(
                simulator, sc, TrialConfig(method=m, latency_ms=latency_ms, trial=trial, seed=seed, operator=SPEC)
            ).row
            for m in ("proceed", "baseline", "lavqa", "zero_latency")
        }
        # the same traffic: the start conditions are the trial's, whatever the method
        starts = {
            (r["obstacle_depart_pos_m"], r["obstacle_speed_mps"], r["ego_depart_speed_mps"]) for r in rows.values()
        }
        assert len(starts) == 1, trial
        logs = {m: json.loads(rows[m]["question_log"]) for m in ("baseline", "lavqa")}
        for m in ("baseline", "lavqa"):
            r = rows[m]
            assert r["rejected"] == 0, (trial, m)  # a brake-now yield is never infeasible
            assert all(abs(e["effect_s"] - e["asked_s"] - latency_ms / 1000) < 1e-9 for e in logs[m]), (trial, m)
            assert all(e["answer"] in {o.capitalize() for o in e["options"]} for e in logs[m]), (trial, m)
            if r["braked"] and r["completed"]:
                assert r["time_to_complete_s"] > r["reference_duration_s"], (trial, m)  # the yield cost time
        # asked at the same cadence from the same moment; LAVQA, looking tau further, says stop no later
        assert logs["baseline"][0]["asked_s"] == logs["lavqa"][0]["asked_s"], trial
        if rows["baseline"]["braked"]:
            assert rows["lavqa"]["braked"] and rows["lavqa"]["brake_time_s"] <= rows["baseline"]["brake_time_s"], trial
        if rows["proceed"]["collided"] and not any(rows[m]["collided"] for m in ("baseline", "lavqa", "zero_latency")):
            prevented += 1
            assert all(rows[m]["braked"] and rows[m]["released"] >= 1 for m in ("baseline", "lavqa")), trial
    assert prevented >= 1  # the effect exists on the set


@pytest.mark.parametrize("method", method_names())
def test_every_registered_method_runs_a_sumo_trial_with_the_same_columns(simulator, scenarios, method):
    sc = scenarios["right_turn"]
    config = TrialConfig(method=method, latency_ms=300.0, trial=0, seed=trial_seed(2026, sc.name, 0))
    row = run_trial(simulator, sc, config).row
    reference = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=300.0, trial=0, seed=config.seed)).row
    assert list(row) == list(reference) and row["method"] == method and row["error"] == ""
    assert row["ego_depart_pos_m"] == reference["ego_depart_pos_m"]  # paired: the same start conditions


def test_the_stale_view_in_a_sumo_trial_is_the_tracks_of_tau_ago(simulator, scenarios):
    """``baseline_stale`` at 300 ms: at every step the scene's stale risk 0 steps back is the fresh risk
    LICP(t, 0), and 30 steps back it sees nobody until the obstacle has been tracked for 30 steps, then
    the risk of the ego from now against the tracks of 30 steps ago, which is not the fresh risk."""
    sc = scenarios["right_turn"]
    seen = []

    def on_step(view):
        plan = view.plan
        tracked = bool(view.tracks)
        seen.append((view.k, tracked, view.scene.risk(0.0, plan), view.scene.stale_risk(0, plan),
                     view.scene.stale_risk(30, plan)))  # fmt: skip

    config = TrialConfig(
        method="baseline_stale", latency_ms=300.0, trial=0, seed=trial_seed(2026, sc.name, 0), on_step=on_step,
        operator=SPEC,
    )  # fmt: skip
    row = run_trial(simulator, sc, config).row
    assert row["error"] == "" and row["questions"] > 0
    ks, tracked, fresh, stale0, stale30 = (np.array(c) for c in zip(*seen))
    assert np.array_equal(stale0, fresh)  # the newest remembered tracks are this step's
    first = int(np.flatnonzero(tracked)[0])
    assert (stale30[: first + 30] == 0.0).all()  # nobody was tracked 30 steps before
    assert fresh.max() > SPEC.risk_threshold and stale30.max() > SPEC.risk_threshold
    assert not np.array_equal(stale30[first + 30 :], fresh[first + 30 :])


def test_with_the_reconstructed_default_the_stale_baseline_goes_like_proceed_and_lavqa_withholds(simulator, scenarios):
    """The default mechanics (issue 24 item 1) on a fixed trial (right turn, trial 0, 300 ms; trials 0-5
    all show it, listed once 2026-12-18): the baseline's one question comes at the risk's onset, it says go
    and the maneuver is committed, so it collides as the ego on its own does; LAVQA's look tau further
    says stop, the ego brakes at emergencyDecel with the turn withheld and stays off its path, asking
    nothing more. Since issue 36 that is the named variant: its operator and the former perception here."""

    base = scenarios["right_turn"]
    sc = former_perception(base)
    former = OperatorSpec(trigger="instance", yield_mode="withhold", baseline_view="stale")
    seed = trial_seed(2026, sc.name, 0)
    rows = {
        m: run_trial(simulator, sc, TrialConfig(method=m, latency_ms=300.0, trial=0, seed=seed, operator=former)).row
        for m in ("proceed", "baseline", "lavqa")
    }
    assert rows["proceed"]["collided"] and rows["baseline"]["collided"]
    assert rows["baseline"]["collision_time_s"] == rows["proceed"]["collision_time_s"]
    base = json.loads(rows["baseline"]["question_log"])
    assert rows["baseline"]["questions"] == 1 and base[0]["answer"] == "Turn" and not rows["baseline"]["braked"]
    lav = rows["lavqa"]
    log = json.loads(lav["question_log"])
    assert not lav["collided"] and lav["braked"] and not lav["completed"] and lav["released"] == 0
    assert log[0]["asked_s"] == base[0]["asked_s"] and log[0]["answer"] == "Yield"  # the same first question
    assert log[0]["perceived_risk"] > 0.3 >= base[0]["perceived_risk"]
