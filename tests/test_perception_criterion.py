"""The perception criterion (issue 36 item 4): its terms, its search and its candidates' scenarios (pure;
the run itself is ``python -m lavqa_sumo.calibrate_perception``, its output in results/calibration/)."""

import dataclasses
import math

import pandas as pd
import pytest

from lavqa_sumo.study import perception_criterion as pc


def _rows(scenario, gt_high_rel_start, lead, delays):
    """A synthetic trial's rows: GT_h's high time relative to a maneuver start at 5 s, the collision
    ``lead`` after it, and per latency (onset, high) delays."""
    base = {
        "scenario": scenario, "trial": 0, "maneuver_start_s": 5.0, "gt_rise_s": 5.0 + gt_high_rel_start - 0.1,
        "gt_high_s": 5.0 + gt_high_rel_start, "collision_time_s": 5.0 + gt_high_rel_start + lead,
        "true_gt_high_s": math.nan,
    }  # fmt: skip
    out = [{**base, "latency_ms": 0, "onset_delay_s": 0.0, "high_delay_s": 0.0}]
    for ms, (onset, high) in delays.items():
        out.append({**base, "latency_ms": ms, "onset_delay_s": onset, "high_delay_s": high})
    return out


def test_a_candidate_with_the_paper_s_observations_deviates_by_nothing_and_each_term_counts():
    paper = {t[0]: t[4] for t in pc.TERMS}
    rows = []
    rows += _rows("merge", 0.4, 0.7, {100: (0.12, 0.20), 400: (0.48, 0.40)})
    rows += _rows(
        "right_turn", -0.5, 2.2, {100: (0.18, 0.29), 200: (0.41, 0.75), 300: (0.3, math.nan), 400: (0.4, math.nan)}
    )
    rows += _rows(
        "left_turn", -0.5, 2.3, {100: (0.22, 0.71), 150: (0.36, 1.58), 300: (0.3, math.nan), 400: (0.4, math.nan)}
    )
    terms = pc.deviation_terms(pd.DataFrame(rows))
    assert [t["term"] for t in terms] == list(paper) and pc.total_deviation(terms) == pytest.approx(0.0, abs=1e-9)
    # a view that sees everything at once where the paper's misses: 2 s per missed term; a late one: capped
    rows = [
        r if r["scenario"] == "merge" or r["latency_ms"] not in (300, 400) else {**r, "high_delay_s": 0.3} for r in rows
    ]
    rows = [r if (r["scenario"], r["latency_ms"]) != ("merge", 100) else {**r, "onset_delay_s": 9.0} for r in rows]
    terms = {t["term"]: t["deviation_s"] for t in pc.deviation_terms(pd.DataFrame(rows))}
    assert sum(terms.values()) == pytest.approx(4 * pc.CAP_S + pc.CAP_S)
    assert terms["merge 100 ms onset"] == pc.CAP_S and terms["right_turn 300 ms high missed"] == pc.CAP_S
    # a scenario without colliding trials counts every one of its terms in full
    empty = pc.deviation_terms(pd.DataFrame([r for r in rows if r["scenario"] != "merge"]))
    assert sum(t["deviation_s"] for t in empty if t["term"].startswith("merge")) == pytest.approx(6 * pc.CAP_S)


def test_the_search_descends_one_factor_at_a_time_and_judges_each_reading_once():
    target = pc.Candidate("cruise", "ours", "noisy", "high", "decision", "lanes_exact", 1.0)
    calls = []

    def evaluate(c):
        calls.append(c.key)
        return sum(getattr(c, f) != getattr(target, f) for f in pc.FACTORS)

    best, order = pc.search(evaluate)
    assert best == target and len(calls) == len(set(calls)) == len(order)
    assert order[0][0] == pc.START and min(total for _, total in order) == 0
    # the harness's tracker has no process noise to vary: its candidates differ in it only by name
    assert pc.Candidate(process="low").key == pc.Candidate(process="high").key


def test_a_candidate_s_scenario_has_its_tracker_noise_prediction_and_kinematics(scenarios):
    sc = pc.candidate_scenario(scenarios["left_turn"], pc.START)
    assert sc.spec.tracking.model == "harness" and sc.spec.perception.position_sd_m == 0.1
    assert (sc.spec.prediction.model, sc.spec.prediction.score) == ("ekf", "phi")
    assert sc.spec.obstacle.accel_mps2 == 2.5 and sc.spec.ego.depart_speed_mps.high == 0.0
    cur = pc.candidate_scenario(scenarios["left_turn"], dataclasses.replace(pc.CURRENT, process="high"))
    assert (cur.spec.tracking.model, cur.spec.tracking.accel_sd_mps2) == ("ctrv", 3.0)
    assert cur.spec.ego == scenarios["left_turn"].spec.ego and cur.spec.prediction.model == "lanes"
    assert "972 settings" in pc.CRITERION and "{trials}" in pc.CRITERION


def test_the_study_s_defaults_are_the_committed_criterion_s_choice(scenarios):
    """results/calibration/perception_criterion/ (``python -m lavqa_sumo.calibrate_perception``, seed 777):
    its candidate of the smallest total deviation is the code's default, and the paper's scenarios use it."""
    from pathlib import Path

    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.risk.prediction import PredictionSpec
    from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec

    folder = Path(__file__).resolve().parents[1] / "results" / "calibration" / "perception_criterion"
    table = pd.read_csv(folder / "candidates.csv")
    best = table.sort_values(["total_deviation_s", "order"]).iloc[0]
    assert (folder / "criterion.md").read_text().count(best["kinematics"]) >= 1
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.sweep import sweep_config_from_file

    op, sweep = OperatorSpec(), sweep_config_from_file(paper_study_file())  # the paper's study's
    assert (op.latency_placement, op.horizon_s) == (best["placement"], best["horizon_s"])
    assert sweep.kinematics == pc.KINEMATICS[best["kinematics"]]
    noise = pc.PERCEPTION_NOISE[best["perception"]]
    for name in ("merge", "right_turn", "left_turn"):  # the paper's scenarios' TOMLs carry the reading
        sp = scenarios[name].spec
        p, t, pred = sp.perception, sp.tracking, sp.prediction
        assert (p.position_sd_m, p.heading_sd_rad, p.speed_sd_mps) == (
            noise.position_sd_m,
            noise.heading_sd_rad,
            noise.speed_sd_mps,
        )
        assert t.model == ("harness" if best["tracker"] == "harness" else "ctrv")
        if best["tracker"] == "ours":
            assert (t.accel_sd_mps2, t.yaw_accel_sd_radps2) == pc.PROCESS_NOISE[best["process"]]
        assert {"model": pred.model, "score": pred.score} == pc.PREDICTIONS[best["prediction"]]
    assert (PerceptionSpec(), TrackingSpec().model, PredictionSpec().model) == (
        pc.PERCEPTION_NOISE["ours"],
        "ctrv",
        "lanes",
    )
