"""The question loop on real SUMO: a trial where the baseline collides and LAVQA does not, in detail."""

import json

import pytest

from lavqa_sumo.decision.methods import OperatorSpec, method_names
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

# With a 2 s horizon the operators can act in the turns (with the paper's 0.4 s no operator can stop the
# ego in time, see docs/study.md): the property relied on is that among a scenario's first trials there
# is one where the ego collides on its own and with the baseline operator, and not with LAVQA's or the
# zero-latency operator; that trial is then checked in detail.
SPEC = OperatorSpec(horizon_s=2.0, risk_threshold=0.3)
SEARCH_TRIALS = 12


@pytest.mark.parametrize("name, latency_ms", [("right_turn", 300.0), ("left_turn", 300.0)])
def test_baseline_collides_where_lavqa_does_not(simulator, scenarios, name, latency_ms):
    sc = scenarios[name]
    rows = None
    for trial in range(SEARCH_TRIALS):
        seed = trial_seed(2026, sc.name, trial)

        def row(m):
            return run_trial(
                simulator, sc, TrialConfig(method=m, latency_ms=latency_ms, trial=trial, seed=seed, operator=SPEC)
            ).row

        cand = {"proceed": row("proceed"), "baseline": row("baseline")}
        if not (cand["proceed"]["collided"] and cand["baseline"]["collided"]):
            continue
        cand["lavqa"] = row("lavqa")
        if cand["lavqa"]["collided"]:
            continue
        cand["zero_latency"] = row("zero_latency")
        if cand["zero_latency"]["collided"]:
            continue
        rows = cand
        break
    assert rows is not None, (
        f"no trial of the first {SEARCH_TRIALS} where the baseline collides and LAVQA and "
        "the zero-latency operator do not"
    )
    # the same traffic: the start conditions are the trial's, whatever the method
    assert (
        len({(r["obstacle_depart_time_s"], r["obstacle_speed_mps"], r["ego_depart_speed_mps"]) for r in rows.values()})
        == 1
    )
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


@pytest.mark.parametrize("method", method_names())
def test_every_registered_method_runs_a_sumo_trial_with_the_same_columns(simulator, scenarios, method):
    sc = scenarios["right_turn"]
    config = TrialConfig(method=method, latency_ms=300.0, trial=0, seed=trial_seed(2026, sc.name, 0))
    row = run_trial(simulator, sc, config).row
    reference = run_trial(simulator, sc, TrialConfig(method="proceed", latency_ms=300.0, trial=0, seed=config.seed)).row
    assert list(row) == list(reference) and row["method"] == method and row["error"] == ""
    assert row["ego_depart_pos_m"] == reference["ego_depart_pos_m"]  # paired: the same start conditions
