"""The question loop on real SUMO: one trial per method where the baseline collides and LAVQA does not."""

import json

import pytest

from lavqa_sumo.methods import OperatorSpec
from lavqa_sumo.trial import run_trial, trial_seed

# Trials of the sensitivity study's cell horizon 2 s, lambda 0.3, tau 300 ms (seed 2026; its trials.csv
# is written by python -m lavqa_sumo.sensitivity into results/sensitivity/horizon_2s_lambda_0.3/): the
# ego collides on its own and with the baseline operator, and not with LAVQA's or the zero-latency operator. (With the paper's 0.4 s horizon
# no operator can stop the ego in time in any trial; see the README.)
CASES = [("right_turn", 4, 300.0), ("left_turn", 2, 300.0)]
SPEC = OperatorSpec(horizon_s=2.0, risk_threshold=0.3)


@pytest.mark.parametrize("name, trial, latency_ms", CASES)
def test_baseline_collides_where_lavqa_does_not(simulator, scenarios, name, trial, latency_ms):
    sc = scenarios[name]
    seed = trial_seed(2026, sc.name, trial)
    rows = {m: run_trial(simulator, sc, method=m, latency_ms=latency_ms, trial=trial, seed=seed, operator=SPEC).row
            for m in ("proceed", "baseline", "lavqa", "zero_latency")}
    assert rows["proceed"]["collided"] and rows["baseline"]["collided"]
    assert not rows["lavqa"]["collided"] and not rows["zero_latency"]["collided"]
    # the same traffic: the start conditions are the trial's, whatever the method
    assert len({(r["obstacle_depart_time_s"], r["obstacle_speed_mps"], r["ego_depart_speed_mps"])
                for r in rows.values()}) == 1
    lavqa, base = rows["lavqa"], rows["baseline"]
    assert lavqa["braked"] and lavqa["completed"]  # it yielded, let the obstacle pass, then turned
    assert not base["braked"] or base["brake_time_s"] > lavqa["brake_time_s"]
    for m in ("baseline", "lavqa"):
        log = json.loads(rows[m]["question_log"])
        assert log and all(abs(e["effect_s"] - e["asked_s"] - latency_ms / 1000) < 1e-9 for e in log)
        assert all(e["answer"] in {o.capitalize() for o in e["options"]} for e in log)
    # the baseline's yields came too late to stop before the conflict: the planner rejected them
    assert "infeasible" in base["rejections"]
    # what the operators perceived on the first question: LAVQA sees at least the baseline's risk
    first = {m: json.loads(rows[m]["question_log"])[0] for m in ("baseline", "lavqa")}
    assert first["baseline"]["asked_s"] == first["lavqa"]["asked_s"]
    assert first["lavqa"]["perceived_risk"] >= first["baseline"]["perceived_risk"]
