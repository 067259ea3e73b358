"""SUMO's SSM device on the ego (issue 16): its columns in the trial row, read from the device's own output
through sumolib; the parser's NA handling; the sweep's columns; and the footprint TTC of the cross-check
(docs/ssm.md)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from conftest import sweep_argv
from fakes import FakeSimulator, fake_scenario

from lavqa_sumo.sim.boundary import SSMConflict, SSMResult, SSMSettings
from lavqa_sumo.sim.sumo import parse_ssm
from lavqa_sumo.study.ssm_check import agreement, cross_check, footprint_ttc, min_ttc
from lavqa_sumo.study.sweep import SweepConfig, config_fingerprint, load_scenarios
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed
from lavqa_sumo.sweep import main as sweep_main

SSM_COLUMNS = [
    "ssm_min_ttc_s",
    "ssm_min_ttc_time_s",
    "ssm_max_drac_mps2",
    "ssm_max_drac_time_s",
    "ssm_min_pet_s",
    "ssm_min_pet_time_s",
    "ssm_conflicts",
    "ssm_foe",
]

SSM_NAN = {k: v for k, v in SSMResult().row().items()}


def _proceed(simulator, scenarios, name, trial=0, **kw):
    return run_trial(
        simulator, scenarios[name], TrialConfig("proceed", 0.0, trial, trial_seed(2026, name, trial), ssm=True, **kw)
    )


# --- real SUMO ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, lag_s",
    # SUMO's TTC reaches 0 when both are in the junction's conflict area on its lane model: at a right turn
    # 0.55-0.57 s after our footprints first touch (the obstacle's corner meets the ego's side before SUMO's
    # lane positions say so), at a left turn within 0.1 s of it (measured on 50 trials each, docs/ssm.md)
    [("right_turn", 0.7), ("left_turn", 0.1)],
)
def test_a_colliding_turn_has_sumos_ttc_zero_near_our_contact(simulator, scenarios, name, lag_s):
    row = _proceed(simulator, scenarios, name).row
    assert row["collided"] and row["collision_with"] == "obstacle"
    assert row["ssm_conflicts"] >= 1 and row["ssm_foe"] == "obstacle"
    assert row["ssm_min_ttc_s"] == 0.0
    assert row["collision_time_s"] - 0.05 <= row["ssm_min_ttc_time_s"] <= row["collision_time_s"] + lag_s
    # DRAC: hard at the left turn's crossing; at the reconstructed right turn (the ego at 5 m/s, the obstacle
    # closing from behind its merge) about 2 m/s^2 (1.8-2.1 in 5 of trials 0-7, measured 2026-12-18)
    assert row["ssm_max_drac_mps2"] > (3.0 if name == "left_turn" else 0.0)
    assert math.isfinite(row["ssm_max_drac_time_s"])
    # PET: defined at the left turn's crossing (0: they meet in the conflict area), NA at the right turn's
    # merge into the obstacle's lane (PET is a crossing measure)
    assert math.isfinite(row["ssm_min_pet_s"]) == (name == "left_turn")
    assert list(row)[list(row).index("sumo_collision_type") + 1 :][:8] == SSM_COLUMNS


def test_without_the_obstacle_there_is_no_conflict(simulator, scenarios):
    row = _proceed(simulator, scenarios, "right_turn", with_obstacle=False).row
    assert not row["collided"]
    assert (
        math.isnan(row["ssm_min_ttc_s"]) and math.isnan(row["ssm_max_drac_mps2"]) and math.isnan(row["ssm_min_pet_s"])
    )
    assert row["ssm_conflicts"] == 0 and row["ssm_foe"] == ""


def test_the_device_only_observes(simulator, scenarios):
    sc = scenarios["left_turn"]
    # trial 5: the first of trials 0-7 that is a near miss with SUMO's TTC finite (listed once, 2026-12-18)
    cfg = TrialConfig("proceed", 0.0, 5, trial_seed(2026, "left_turn", 5))
    bare = run_trial(simulator, sc, cfg)
    ssm = run_trial(simulator, sc, dataclasses.replace(cfg, ssm=True))
    assert not any(k.startswith("ssm_") for k in bare.row)
    assert {k: v for k, v in ssm.row.items() if not k.startswith("ssm_")}.keys() == bare.row.keys()
    np.testing.assert_array_equal(ssm.ego_pose, bare.ego_pose)
    np.testing.assert_array_equal(ssm.obstacle_pose, bare.obstacle_pose)
    # a near miss (no contact): SUMO's crossing conflict with a finite TTC and PET
    assert not ssm.row["collided"] and 0 < ssm.row["ssm_min_ttc_s"] < 3.0 and 0 < ssm.row["ssm_min_pet_s"] < 2.0


def test_cross_check_runs_on_real_trials(simulator):
    rows, wall = cross_check(("left_turn",), trials=2, timing_trials=1, simulator=simulator)
    assert len(rows) == 2 and wall["trials"] == 1 and wall["with_ssm_s"] > 0
    hit = rows[0]
    assert hit.collided and hit.ours_min_ttc_s == 0.0 and hit.ours_min_ttc_time_s == pytest.approx(hit.collision_time_s)
    a = agreement(rows)
    assert a["trials"] == 2 and a["both"] == 2 and a["collided"] == a["collided_ssm_ttc0"] == 2


@pytest.mark.sumo
def test_the_sweeps_trials_csv_has_the_ssm_columns(tmp_path):
    out = tmp_path / "on"
    assert sweep_main(sweep_argv("left_turn", out, "--no-figures", trials="2")) == 0
    t = pd.read_csv(out / "trials.csv", keep_default_na=False, na_values=[""])
    assert set(SSM_COLUMNS) <= set(t.columns) and len(t) == 2
    assert (t["ssm_conflicts"] >= 1).all() and t["ssm_min_ttc_s"].notna().all() and (t["ssm_foe"] == "obstacle").all()
    off = tmp_path / "off"
    assert sweep_main(sweep_argv("left_turn", off, "--no-figures", "--no-ssm", trials="2")) == 0
    t_off = pd.read_csv(off / "trials.csv", keep_default_na=False, na_values=[""])
    assert not any(c.startswith("ssm_") for c in t_off.columns)
    pd.testing.assert_frame_equal(t[list(t_off.columns)], t_off, check_exact=True)


# --- without SUMO -------------------------------------------------------------------------------------------


def test_the_kinematic_stand_in_gives_an_empty_result():
    sim = FakeSimulator()
    row = run_trial(sim, fake_scenario(), TrialConfig("proceed", 0.0, 0, 1, ssm=True)).row
    assert {k: row[k] for k in SSM_COLUMNS} == pytest.approx(SSM_NAN, nan_ok=True)
    assert sim.started[-1].ssm


def test_the_fingerprint_leaves_out_ssm_at_its_default():
    cfg = SweepConfig(scenarios=("merge",))
    scenarios = load_scenarios(cfg)
    assert "sweep.ssm" not in config_fingerprint(cfg, scenarios)
    assert config_fingerprint(dataclasses.replace(cfg, ssm=False), scenarios)["sweep.ssm"] is False


SSM_XML = """<?xml version="1.0" encoding="UTF-8"?>
<SSMLog>
    <conflict begin="3.00" end="9.00" ego="ego" foe="obstacle">
        <minTTC time="7.47" position="1,2" type="10" value="0.00" speed="8.0"/>
        <maxDRAC time="7.46" position="1,2" type="10" value="14.50" speed="8.0"/>
        <PET time="NA" position="NA" type="NA" value="NA" speed="NA"/>
    </conflict>
    <conflict begin="1.00" end="4.00" ego="ego" foe="bg.0">
        <minTTC time="NA" position="NA" type="NA" value="NA" speed="NA"/>
        <maxDRAC time="2.00" position="1,2" type="2" value="20.00" speed="3.0"/>
        <PET time="3.50" position="1,2" type="7" value="1.25" speed="3.0"/>
    </conflict>
    <conflict begin="1.00" end="2.00" ego="someone" foe="ego">
        <minTTC time="1.50" position="1,2" type="2" value="0.10" speed="3.0"/>
    </conflict>
</SSMLog>
"""


def test_parsing_handles_na_times_and_other_egos(tmp_path):
    path = tmp_path / "ssm.xml"
    path.write_text(SSM_XML)
    res = parse_ssm(path, "ego", time_offset_s=1.0)
    assert [c.foe for c in res.conflicts] == ["obstacle", "bg.0"]  # another vehicle's conflicts are not ours
    first, second = res.conflicts
    assert first.min_ttc_s == 0.0 and first.min_ttc_time_s == pytest.approx(6.47) and first.begin_s == 2.0
    assert math.isnan(first.pet_s) and math.isnan(first.pet_time_s) and math.isnan(second.min_ttc_s)
    row = res.row()
    assert row["ssm_min_ttc_s"] == 0.0 and row["ssm_min_ttc_time_s"] == pytest.approx(6.47)
    assert row["ssm_max_drac_mps2"] == 20.0 and row["ssm_max_drac_time_s"] == pytest.approx(1.0)  # the larger
    assert row["ssm_min_pet_s"] == 1.25 and row["ssm_min_pet_time_s"] == pytest.approx(2.5)
    assert row["ssm_conflicts"] == 2 and row["ssm_foe"] == "obstacle"  # the foe of the smallest TTC
    assert parse_ssm(tmp_path / "missing.xml") == SSMResult()
    (tmp_path / "empty.xml").write_text("")
    assert parse_ssm(tmp_path / "empty.xml") == SSMResult()


def test_the_foe_falls_back_to_drac_then_pet():
    only_pet = SSMResult((SSMConflict("bike", 0.0, 1.0, pet_s=0.5, pet_time_s=0.7),))
    assert only_pet.row()["ssm_foe"] == "bike" and math.isnan(only_pet.row()["ssm_min_ttc_s"])
    assert SSMResult().row() == pytest.approx(
        {**dict.fromkeys(SSM_COLUMNS[:6], math.nan), "ssm_conflicts": 0, "ssm_foe": ""}, nan_ok=True
    )


def test_the_device_options_state_sumos_defaults():
    opts = SSMSettings().options("ego", "out/x.xml")
    assert opts[opts.index("--device.ssm.thresholds") + 1] == "3 3 2"
    assert opts[opts.index("--device.ssm.range") + 1] == "50"
    assert opts[opts.index("--device.ssm.extratime") + 1] == "5"
    assert opts[opts.index("--device.ssm.explicit") + 1] == "ego"


def _straight(x0, v, heading, n, step_s=0.01):
    t = np.arange(n) * step_s
    return np.column_stack([x0 + v * t * math.cos(heading), np.zeros(n), np.full(n, heading)])


def test_footprint_ttc_of_a_head_on_approach_is_the_gap_over_the_closing_speed():
    n = 600
    ego = _straight(0.0, 10.0, 0.0, n)
    obs = _straight(50.0, 10.0, math.pi, n)
    obs[:100] = np.nan  # not yet in the network
    ttc = footprint_ttc(ego, (4.0, 2.0), obs, (4.0, 2.0), 0.01, horizon_s=10.0)
    assert np.isnan(ttc[:100]).all()
    # at step 100 (t = 1 s) the centres are 30 m apart: contact when they are 4 m apart, after 26/20 s
    assert ttc[100] == pytest.approx(1.3, abs=0.011)
    assert ttc[250] == 0.0  # overlapping
    assert min_ttc(ttc, 0.01) == (0.0, pytest.approx(2.3, abs=0.011))
    # the recorded paths end: past their ends straight on, so a contact beyond the record is still seen
    short = footprint_ttc(ego[:150], (4.0, 2.0), obs[:150], (4.0, 2.0), 0.01)
    assert short[149] == pytest.approx(0.81, abs=0.011)
    # side by side in parallel: never
    beside = footprint_ttc(ego, (4.0, 2.0), ego + [0.0, 3.0, 0.0], (4.0, 2.0), 0.01, horizon_s=2.0)
    assert np.isinf(beside).all() and min_ttc(beside, 0.01)[0] != min_ttc(beside, 0.01)[0]
