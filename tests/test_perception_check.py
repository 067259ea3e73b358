"""The perception check on real SUMO: the ground truth's and the two latency-agnostic views' risk curves of
a ``proceed`` trial, their detection times, the table beside the paper's, and the command that writes it."""

import json

import numpy as np
import pandas as pd
import pytest

from lavqa_sumo.core.seeds import CALIBRATION_SEED
from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.study.analysis import study_trial
from lavqa_sumo.study.perception_check import (
    HORIZONS_S,
    LATENCIES_MS,
    PAPER_DELAYS,
    perception_markdown,
    perception_rows,
    view_curves,
)
from lavqa_sumo.study.trial import trial_seed

pytestmark = pytest.mark.sumo

OPERATOR = OperatorSpec()


@pytest.fixture(scope="module")
def trial(simulator, scenarios):
    """Trial 0 of the right turn on the calibration seed, ``proceed``, tracked, at the study's kinematics
    (as ``python -m lavqa_sumo.calibration`` runs it): it collides."""
    sc = scenarios["right_turn"]
    st = study_trial(simulator, sc, 0, trial_seed(CALIBRATION_SEED, sc.name, 0), OPERATOR)
    assert st.collision_step is not None  # seeded: this trial collides (88% of them do on this seed)
    return st


def test_the_fresh_view_is_the_timely_one_shifted_and_the_stale_view_at_tau_0_is_the_timely_one(trial):
    k_hit = trial.collision_step
    fresh, stale = view_curves(trial, 200, (0, 20), k_hit - 120, k_hit)
    window = np.arange(k_hit - 100, k_hit + 1)
    assert np.isfinite(fresh[0][window]).all() and fresh[0][window].max() > OPERATOR.risk_threshold
    np.testing.assert_array_equal(fresh[20][window], fresh[0][window - 20])  # LICP(t - tau, 0)
    np.testing.assert_array_equal(stale[0][window], fresh[0][window])
    assert not np.array_equal(stale[20][window], fresh[20][window])  # the ego is taken from now on
    assert np.isnan(fresh[0][: k_hit - 120]).all()  # evaluated in the window only


def test_the_ground_truth_crosses_lambda_a_horizon_before_the_collision(trial):
    rows = pd.DataFrame(perception_rows(trial, OPERATOR.rise_threshold, OPERATOR.risk_threshold, latencies_ms=(200,)))
    gt = rows[rows["view"] == "ground_truth"].set_index("horizon_s")
    assert sorted(gt.index) == sorted(HORIZONS_S)
    for h in HORIZONS_S:  # the contact's probability rises within a few steps: the window's maximum crosses
        lead = gt.loc[h, "collision_time_s"] - gt.loc[h, "gt_cross_s"]  # lambda about h before it
        assert abs(lead - h) <= 0.1, (h, lead)
    fresh = rows[(rows["view"] == "fresh") & (rows["horizon_s"] == 2.0)].iloc[0]
    assert fresh["rise_s"] >= fresh["gt_rise_s"]  # a view 0.2 s old sees the onset no earlier than the truth
    assert len(rows) == len(HORIZONS_S) * 3  # per horizon: the ground truth, the fresh and the stale view


def test_the_table_shows_every_latency_and_horizon_beside_the_papers_statements(trial):
    rows = perception_rows(trial, OPERATOR.rise_threshold, OPERATOR.risk_threshold)
    md = perception_markdown(pd.DataFrame(rows), OPERATOR.rise_threshold, OPERATOR.risk_threshold)
    assert '"surges at 4.5 s when the right turn begins" (l.553; rise -0.5 s)' in md
    for ms in LATENCIES_MS:
        for h in HORIZONS_S:
            assert f"| right_turn | {ms:g} | {h:g} |" in md
    onset, high, line = PAPER_DELAYS[("right_turn", 200)]
    assert f"{onset} / {high} (l.{line})" in md
    assert "(no `proceed` trial collided)" in perception_markdown(pd.DataFrame(), 0.01, 0.3)


def test_the_calibration_command_writes_the_perception_check_on_the_calibration_seed(tmp_path, capsys):
    from lavqa_sumo.calibration import main

    out = tmp_path / "cal"
    assert main(["--scenario", "right_turn", "--trials", "1", "--horizons-s", "1", "--out", str(out)]) == 0
    assert "## The perception check" in capsys.readouterr().out
    table = pd.read_csv(out / "perception_check.csv")
    assert set(table["view"]) == {"ground_truth", "fresh", "stale"}
    assert sorted(set(table.loc[table["view"] == "stale", "latency_ms"])) == list(map(float, LATENCIES_MS))
    assert json.loads((out / "config.json").read_text())["seed"] == CALIBRATION_SEED
    assert "## The perception check" in (out / "calibration.md").read_text()


def test_the_committed_perception_check_is_what_its_command_computes_for_a_trial(simulator, scenarios):
    """The committed results/calibration/perception_check.csv (``python -m lavqa_sumo.calibration``, at the
    paper's study's kinematics) holds, for the right turn's trial 0 of the calibration seed, the rows this
    code computes for it now."""
    from pathlib import Path

    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.kinematics import with_kinematics
    from lavqa_sumo.study.sweep import sweep_config_from_file

    sc = with_kinematics(scenarios["right_turn"], sweep_config_from_file(paper_study_file()).kinematics)
    trial = study_trial(simulator, sc, 0, trial_seed(CALIBRATION_SEED, sc.name, 0), OPERATOR)

    committed = pd.read_csv(Path(__file__).parent.parent / "results" / "calibration" / "perception_check.csv")
    ours = committed[(committed["scenario"] == "right_turn") & (committed["trial"] == 0)].reset_index(drop=True)
    rows = pd.DataFrame(perception_rows(trial, OPERATOR.rise_threshold, OPERATOR.risk_threshold))
    assert len(ours) == len(rows) > 0
    pd.testing.assert_frame_equal(rows[list(ours.columns)], ours, check_dtype=False)
