"""The trials' start ranges (``calibrate_starts``, issue 24 item 4): the criterion as stated, on its own
arithmetic; the evaluation seed refused."""

import types
from pathlib import Path

import pandas as pd
import pytest

from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.study.start_calibration import (
    CRITERION,
    OBSTACLE_SPEED_FACTORS,
    POSITION_SPREAD_M,
    SPEED_SPREAD_MPS,
    StartRanges,
    chosen_ranges,
    derive,
    first_version,
    start_calibration_file,
)


def scenario(ego_limit, obstacle_limit):
    return types.SimpleNamespace(
        ego_edges=("in", "out"),
        edge_speeds_mps={"in": ego_limit, "out": 99.0},
        obstacle_speed_limit_mps=lambda: obstacle_limit,
    )


def test_the_ego_starts_90_m_before_its_maneuver_at_18_mps_within_the_stated_spreads():
    # from 5 m the reference reaches the maneuver 95.5 m ahead: 90 m ahead is 10.5 m
    r = derive(scenario(19.44, 13.89), start_distance_m=95.5, probe_pos_m=5.0)
    assert r == StartRanges(
        (10.5 - POSITION_SPREAD_M, 10.5 + POSITION_SPREAD_M),
        (18.0 - SPEED_SPREAD_MPS, 18.0 + SPEED_SPREAD_MPS),
        (round(OBSTACLE_SPEED_FACTORS[0] * 13.89, 2), 13.89),
    )


def test_the_speeds_are_capped_at_the_roads_limit_and_the_position_at_the_edges_start():
    r = derive(scenario(16.67, 16.67), start_distance_m=91.0, probe_pos_m=0.5)
    assert r.ego_depart_speed_mps == (16.67, 16.67)  # 17-19 m/s, capped: the merge road's 60 km/h
    assert r.ego_depart_pos_m == (0.0, 3.5)
    assert r.obstacle_speed_mps == (15.0, 16.67)


def test_the_criterion_states_its_numbers_and_its_seed():
    for text in ("90 m", "18 - 1", "0.9, 1", "777", "2026", "no trial runs"):
        assert text in CRITERION


def test_calibrate_starts_refuses_the_evaluation_seed_in_one_line(capsys):
    from lavqa_sumo.calibrate_starts import main

    assert main(["--seed", "2026"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m lavqa_sumo.calibrate_starts: error: ")


@pytest.mark.parametrize("argv", [["--draws", "0"], ["--scenario", "no_such_scenario"]])
def test_calibrate_starts_refuses_bad_input_in_one_line(capsys, argv):
    from lavqa_sumo.calibrate_starts import main

    assert main(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


CALIBRATIONS = Path(__file__).resolve().parents[1] / "results" / "calibration"


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_each_paper_scenarios_start_ranges_are_the_committed_calibrations_choice(name):
    """The frozen ego and obstacle ranges of each paper scenario's TOML are what ``calibrate_starts``
    chose (``results/calibration/start_ranges.csv``); the turn-speed files are tied to their built-in."""
    chosen = chosen_ranges(CALIBRATIONS)[name]
    assert first_version(load_scenario(name)) == chosen
    rows = pd.read_csv(start_calibration_file(CALIBRATIONS))
    rows = rows[rows["scenario"] == name]
    assert list(rows["candidate"]) == ["first version (chosen on seed 2026)", "derived"]
    assert list(rows["chosen"]) == [False, True] and bool(rows["check_passes"].iloc[1])
    assert abs(rows["median_start_distance_m"].iloc[1] - 90.0) <= 1.0
