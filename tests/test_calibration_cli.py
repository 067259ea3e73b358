"""The calibration criterion of the arrival gaps, the committed calibrations and the built-in scenarios'
frozen values tied to them, the calibration tables and the yields' table (no SUMO)."""

import csv
import dataclasses
import math
from pathlib import Path

import pandas as pd
import pytest

from lavqa_sumo import calibrate_gaps, calibrate_perception, calibrate_ttc, calibration
from lavqa_sumo.calibrate_gaps import main
from lavqa_sumo.core.config import Range
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS
from lavqa_sumo.core.seeds import CALIBRATION_SEED, EVALUATION_SEED
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.study.calibration import calibration_markdown
from lavqa_sumo.study.gap_calibration import (
    GapCandidate,
    candidate_order,
    candidates,
    chosen_gap,
    gap_calibration_file,
    meets_criterion,
    write_gap_calibration,
)
from lavqa_sumo.study.lookahead import brake_table
from lavqa_sumo.study.sweep import SweepConfig

CALIBRATIONS = Path(__file__).resolve().parents[1] / "results" / "calibration"


def test_candidates_are_taken_closest_to_simultaneous_arrival_first():
    got = [(c.low, c.high) for c in candidates([0.5, -0.25, 0.0, 0.25, -0.5], 0.5)]
    assert got == [(-0.5, 0.5), (-0.75, 0.25), (-0.25, 0.75), (-1.0, 0.0), (0.0, 1.0)]


def test_the_criterion_is_80_to_100_percent_collisions_and_contact_within_1_s():
    assert meets_criterion(0.8, 1.0) and meets_criterion(1.0, 0.2)
    assert not meets_criterion(0.79, 0.2) and not meets_criterion(0.9, 1.01) and not meets_criterion(0.9, math.inf)


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["no_such_scenario", "--trials", "3"]) == 2
    assert main(["merge", "--trials", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("python -m lavqa_sumo.calibrate_gaps: error:") for line in err)


@pytest.mark.parametrize("command", [calibrate_gaps, calibrate_ttc, calibration, calibrate_perception])
def test_a_calibration_refuses_the_evaluation_seed(command, capsys, tmp_path):
    argv = {calibrate_gaps: ["merge"], calibrate_perception: []}.get(command, ["--scenario", "merge"])
    assert command.main([*argv, "--seed", str(EVALUATION_SEED), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"--seed {EVALUATION_SEED} is the evaluation seed" in err[0]
    assert not (tmp_path / "out").exists()


def test_the_evaluation_seed_is_the_sweeps_default_and_not_the_calibration_seed():
    assert SweepConfig().seed == EVALUATION_SEED != CALIBRATION_SEED


def test_a_written_calibration_reads_back_its_choice(tmp_path):
    rows = [
        GapCandidate("x", -0.5, 0.5, 777, 40, 0.7, 0.3, False),
        GapCandidate("x", -0.75, 0.25, 777, 40, math.nan, math.nan, False, "cannot be timed"),
        GapCandidate("x", -0.25, 0.75, 777, 40, 0.85, 0.4, True),
    ]
    write_gap_calibration(tmp_path, rows, Range(-0.25, 0.75), "cmd")
    assert chosen_gap(gap_calibration_file(tmp_path, "x")) == Range(-0.25, 0.75)
    md = gap_calibration_file(tmp_path, "x", ".md").read_text()
    assert "`cmd`" in md and "| [-0.25, 0.75] | 85% | 0.40 | yes |" in md and "no (cannot be timed)" in md
    write_gap_calibration(tmp_path, rows[:1], None, "cmd")
    assert chosen_gap(gap_calibration_file(tmp_path, "x")) is None


EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
TURN_SPEED_FILES = sorted((EXPERIMENTS / "turn_speed").glob("*.toml"))
"""The paper's turns at another turn speed than the built-in's (``experiments/turn_speed/<name>_<v>mps.toml``,
``<name>_network.toml`` for the network's own), each with its arrival gap calibrated into
``results/calibration/turn_speed_<v>mps/`` (``turn_speed_network/``)."""


def _turn_speed_folder(path: Path) -> Path:
    return CALIBRATIONS / f"turn_speed_{path.stem.rsplit('_', 1)[1]}"


@pytest.mark.parametrize(
    "scenario, folder",
    [(name, CALIBRATIONS) for name in BUILTIN_SCENARIOS]
    + [(str(path), _turn_speed_folder(path)) for path in TURN_SPEED_FILES],
)
def test_each_scenarios_arrival_gap_is_its_committed_calibrations_choice(scenario, folder):
    """The frozen ``arrival_gap_s`` of each built-in TOML (and of each turn-speed variant's) is what its
    committed calibration chose: on the calibration seed, with the command's defaults, the candidates in
    the criterion's order up to the first that meets it, each judged as the criterion says."""
    sc = load_scenario(scenario)
    path = gap_calibration_file(folder, sc.name)
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows and chosen_gap(path) == sc.spec.obstacle.arrival_gap_s
    order = candidate_order(calibrate_gaps.CENTRES_S, calibrate_gaps.HALF_WIDTHS_S)
    assert [Range(float(r["arrival_gap_low_s"]), float(r["arrival_gap_high_s"])) for r in rows] == order[: len(rows)]
    for r in rows:
        assert int(r["seed"]) == CALIBRATION_SEED and int(r["trials"]) == calibrate_gaps.TRIALS
        rate, med = float(r["collision_rate"]), float(r["median_contact_after_zone_s"])
        assert (r["meets"] == "True") == (not r["error"] and meets_criterion(rate, med))
    assert [r["meets"] for r in rows] == ["False"] * (len(rows) - 1) + ["True"]
    assert [r["chosen"] for r in rows] == ["False"] * (len(rows) - 1) + ["True"]


def test_the_calibration_tables():
    cov = pd.DataFrame(
        {
            "scenario": ["a"] * 4,
            "horizon_s": [0.4, 0.4, 1.0, 1.0],
            "inside_95": [True, False, True, True],
            "nearest_mode_error_m": [0.1, 0.3, 0.2, 0.2],
            "position_sd_m": [0.1, 0.1, 0.2, 0.2],
        }
    )
    leads = pd.DataFrame(
        {"scenario": ["a", "a"], "trial": [0, 1], "perceived_tau_s": [0.0, 0.0], "lead_time_s": [0.4, math.nan]}
    )
    md = calibration_markdown(cov, leads, 0.3, 0.4)
    assert "| a | 0.4 | 2 | 50.0% |" in md and "| a | 1 | 2 | 100.0% |" in md
    assert "| a | 0 | 2 | 1 | 0.40 | 0.40-0.40 |" in md


def test_the_yields_table_counts_brakes_before_the_maneuver_and_their_lead():
    t = pd.DataFrame(
        {
            "scenario": ["a"] * 3,
            "method": ["lavqa"] * 3,
            "braked": [True, True, False],
            "brake_time_s": [4.0, 6.0, math.nan],
            "maneuver_start_s": [5.0, 5.0, 5.0],
            "collided": [False, True, True],
            "collision_time_s": [math.nan, 6.5, 7.0],
        }
    )
    row = brake_table(t).splitlines()[-1]
    assert row == "| a | lavqa | 3 | 67% | 50% | 1 | 0.50 s (0.50-0.50) |"
    two = pd.concat([t.assign(latency_ms=200.0), t.assign(latency_ms=300.0, brake_time_s=[4.0, 6.2, math.nan])])
    rows = brake_table(two).splitlines()[-2:]  # per latency: a pooled lead would hide how it moves with tau
    assert rows == [
        "| a | lavqa | 200 | 3 | 67% | 50% | 1 | 0.50 s (0.50-0.50) |",
        "| a | lavqa | 300 | 3 | 67% | 50% | 1 | 0.30 s (0.30-0.30) |",
    ]


def test_the_scaling_benchmark_parks_its_road_users_off_the_two_routes(tmp_path):
    import xml.etree.ElementTree as ET

    from lavqa_sumo.bench import main as bench_main
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.study.bench import parked_users_routes

    sc = load_scenario("left_turn")
    root = ET.fromstring(parked_users_routes(sc, 12))
    vehicles = root.findall("vehicle")
    assert len(vehicles) == 12
    edges = {v.find("route").get("edges") for v in vehicles}
    assert edges and not edges & (set(sc.ego_edges) | set(sc.obstacle_edges))
    stops = [(v.find("stop").get("lane"), float(v.find("stop").get("endPos"))) for v in vehicles]
    assert len(set(stops)) == 12  # one place each
    assert bench_main(["--scenario", "left_turn", "--road-users", "1000"]) == 2


def test_the_turn_speed_files_are_the_built_in_turns_with_their_speed_and_gap():
    """Each ``experiments/turn_speed`` file is its built-in scenario but for ``turn_speed_mps`` (its name's,
    another than the built-in's) and the arrival gap (tied to its calibration above)."""
    assert len(TURN_SPEED_FILES) >= 2
    for path in TURN_SPEED_FILES:
        variant = load_scenario(str(path))
        builtin = load_scenario(variant.name)
        v = variant.spec.maneuver.turn_speed_mps
        assert path.stem == f"{variant.name}_" + ("network" if v is None else f"{v:g}mps")
        assert v != builtin.spec.maneuver.turn_speed_mps
        assert variant.spec.ego == builtin.spec.ego
        assert variant.spec.maneuver == dataclasses.replace(
            builtin.spec.maneuver, turn_speed_mps=variant.spec.maneuver.turn_speed_mps
        )
        assert variant.spec.obstacle == dataclasses.replace(
            builtin.spec.obstacle, arrival_gap_s=variant.spec.obstacle.arrival_gap_s
        )


@pytest.mark.parametrize("name", ["right_turn", "left_turn"])
def test_the_speed_calibrations_choice_follows_its_criterion_and_is_the_built_ins(name):
    """The chosen row of ``results/calibration/speed_profiles.csv`` is the criterion's choice among the
    file's candidates, a cruising profile drawn from the built-in's start ranges as its TOML has them,
    and its turn speed is the built-in scenario's; every other admissible turn speed has a file."""
    from lavqa_sumo.study.speed_calibration import choose

    table = pd.read_csv(CALIBRATIONS / "speed_profiles.csv")
    rows = table[table["scenario"] == name].to_dict("records")
    for r in rows:
        r["turn_speed_mps"] = None if math.isnan(r["turn_speed_mps"]) else r["turn_speed_mps"]
    chosen = [r for r in rows if r["chosen"]]
    assert len(chosen) == 1 and rows.index(chosen[0]) == choose(rows) and chosen[0]["approach"] == "cruise"
    builtin = load_scenario(name)
    assert chosen[0]["turn_speed_mps"] == builtin.spec.maneuver.turn_speed_mps
    pos = builtin.spec.ego.depart_pos_m
    for r in rows:
        if r["approach"] == "cruise":
            lo, hi = (float(x) for x in r["ego_depart_pos_m"].split("-"))
            assert pos.low <= lo <= hi <= pos.high and r["references"] == 20
            if r["admissible"] and not r["chosen"]:
                assert (EXPERIMENTS / "turn_speed" / f"{name}_{r['turn_speed_mps']:g}mps.toml").is_file()
