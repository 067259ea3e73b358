"""The trigger comparison's statistics (lavqa_sumo.study.roc) on synthetic signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lavqa_sumo.study.roc import TrialSignals, at_false_alarm_rate, auc, roc_curve, trial_score


def _trial(i, licp, ttc, collision_s=math.nan, dt=0.1):
    t = np.arange(len(licp)) * dt
    vals = {"licp_now": np.asarray(licp, float), "licp_tau": np.asarray(licp, float)}
    vals |= {"ttc_now": np.asarray(ttc, float), "ttc_tau": np.asarray(ttc, float)}
    return TrialSignals("s", i, 300.0, t, vals, collision_s)


def test_auc_is_the_mann_whitney_probability_with_ties_half():
    assert auc([3, 4], [1, 2]) == 1.0
    assert auc([1, 2], [3, 4]) == 0.0
    assert auc([1, 3], [2]) == 0.5
    assert auc([2], [2]) == 0.5
    rng = np.random.default_rng(3)
    p, n = rng.normal(1, 1, 300), rng.normal(0, 1, 400)
    # against the normal theory: AUC = Phi(1 / sqrt(2)) = 0.760
    assert auc(p, n) == pytest.approx(0.760, abs=0.04)
    assert math.isnan(auc([], [1.0]))


def test_the_roc_curve_runs_from_0_0_to_1_1_and_its_area_is_the_auc():
    rng = np.random.default_rng(4)
    p, n = rng.normal(1, 1, 50), rng.normal(0, 1, 60)
    fpr, tpr = roc_curve(p, n)
    assert (fpr[0], tpr[0], fpr[-1], tpr[-1]) == (0.0, 0.0, 1.0, 1.0)
    assert np.all(np.diff(fpr) >= 0) and np.all(np.diff(tpr) >= 0)
    assert np.trapezoid(tpr, fpr) == pytest.approx(auc(p, n), abs=1e-12)


def test_scores_are_the_most_alarming_value_ttc_negated():
    t = _trial(0, [0.0, 0.4, 0.1], [5.0, 1.5, math.inf])
    assert trial_score(t, "licp_now") == 0.4
    assert trial_score(t, "ttc_now") == -1.5
    never = _trial(1, [0.0, 0.0], [math.inf, math.inf])
    assert trial_score(never, "ttc_now") == -math.inf


def test_at_a_false_alarm_rate_the_threshold_fires_on_at_most_that_share_and_leads_are_measured():
    # 10 non-colliding trials with peak LICP 0.0, 0.1, ..., 0.9; 2 colliding ones crossing 0.95 at known times
    neg = [_trial(i, [0.0, i / 10.0, 0.0], [9.0, 9.0 - i / 2, 9.0]) for i in range(10)]
    pos = [
        _trial(10, [0.0, 0.2, 0.96, 1.0, 1.0], [9.0, 4.0, 0.5, 0.0, 0.0], collision_s=0.4),
        _trial(11, [0.97, 0.99, 1.0], [0.4, 0.2, 0.0], collision_s=0.25),
    ]
    at = at_false_alarm_rate(neg + pos, "licp_now", 0.1, latency_s=0.3)
    assert at["false_alarm_rate"] <= 0.1
    assert at["detection_rate"] == 1.0
    # first crossing at 0.2 s (collision 0.4 s) and at 0.0 s (collision 0.25 s): leads 0.2 and 0.25
    assert at["lead_s"] == pytest.approx(0.225)
    assert at["lead_after_tau_s"] == pytest.approx(0.225 - 0.3)
    ttc = at_false_alarm_rate(neg + pos, "ttc_now", 0.1, latency_s=0.3)
    assert ttc["false_alarm_rate"] <= 0.1 and ttc["threshold"] > 0  # reported as a TTC, not negated


def test_in_time_counts_a_colliding_trial_only_up_to_tau_before_its_collision():
    from lavqa_sumo.study.roc import in_time_scores

    late = _trial(0, [0.0, 0.0, 0.0, 0.9, 1.0], [9.0, 9.0, 9.0, 0.2, 0.0], collision_s=0.4)
    neg = _trial(1, [0.0, 0.3, 0.0], [9.0, 3.0, 9.0])
    pos, negs = in_time_scores([late, neg], "licp_now", latency_s=0.2)
    assert pos == [0.0] and negs == [0.3]  # the alarm at 0.3 s came less than 0.2 s before the contact
    at = at_false_alarm_rate([late, neg], "licp_now", 0.5, latency_s=0.2)
    assert at["detection_rate"] == 1.0 and at["in_time_rate"] == 0.0


@pytest.mark.sumo
def test_the_roc_command_writes_its_table_and_figure(tmp_path):
    from lavqa_sumo.roc import main

    out = tmp_path / "roc"
    assert (
        main(["--scenario", "left_turn", "--trials", "3", "--latency-ms", "300", "--workers", "1", "--out", str(out)])
        == 0
    )
    import pandas as pd

    table = pd.read_csv(out / "roc.csv")
    assert list(table.signal) == ["licp_now", "licp_tau", "ttc_now", "ttc_tau"]
    assert (table.colliding + table.not_colliding == 3).all()
    assert (out / "roc.png").stat().st_size > 10_000 and (out / "roc.md").exists()


@pytest.mark.parametrize("args, message", [(["--far", "1.5"], "--far"), (["--trials", "0"], "--trials")])
def test_bad_roc_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    from lavqa_sumo.roc import main

    assert main([*args, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
