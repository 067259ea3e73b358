"""The sweep command end to end on real SUMO, and its handling of bad input."""

import json
import subprocess
import sys

import pandas as pd
import pytest

from lavqa_sumo.sweep import main

TRIAL_COLUMNS = ["scenario", "method", "latency_ms", "trial", "seed", "collided", "collision_time_s",
                 "min_distance_m", "completed", "sumo_collision"]
SUMMARY_COLUMNS = ["scenario", "latency_ms", "method", "trials", "collisions", "collision_rate", "ci_low", "ci_high"]


def sweep(tmp_path, *extra, name="out"):
    out = tmp_path / name
    rc = main(["--scenario", "right_turn", "left_turn", "--latency-ms", "200", "400", "--trials", "3",
               "--seed", "11", "--out", str(out), "--quiet", *extra])
    return rc, out


def test_sweep_writes_trials_summary_and_config(tmp_path):
    rc, out = sweep(tmp_path, "--workers", "1")
    assert rc == 0
    trials = pd.read_csv(out / "trials.csv", keep_default_na=False, na_values=[""])
    summary = pd.read_csv(out / "summary.csv")
    config = json.loads((out / "config.json").read_text())
    assert set(TRIAL_COLUMNS) <= set(trials.columns) and list(trials.columns[:5]) == TRIAL_COLUMNS[:5]
    assert len(trials) == 2 * 2 * 3 and trials["error"].isna().all()
    assert set(SUMMARY_COLUMNS) <= set(summary.columns) and len(summary) == 4
    for _, s in summary.iterrows():
        g = trials[(trials.scenario == s.scenario) & (trials.latency_ms == s.latency_ms) & (trials.method == s.method)]
        assert s.trials == len(g) == 3
        assert s.collisions == g.collided.sum()
        assert s.ci_low <= s.collision_rate <= s.ci_high
    # trial i has the same seed and start for every latency (paired)
    for _, g in trials.groupby(["scenario", "trial"]):
        assert g.seed.nunique() == 1 and g.obstacle_depart_time_s.nunique() == 1
    assert config["version"] and config["sweep"]["trials"] == 3
    assert config["sweep"]["scenarios"] == ["right_turn", "left_turn"]
    assert config["scenarios"][0]["obstacle"]["speed_mps"]["low"] > 0


def test_results_do_not_depend_on_the_number_of_workers(tmp_path):
    _, one = sweep(tmp_path, "--workers", "1", name="one")
    _, two = sweep(tmp_path, "--workers", "2", name="two")
    assert (one / "trials.csv").read_text() == (two / "trials.csv").read_text()
    assert (one / "summary.csv").read_text() == (two / "summary.csv").read_text()


def test_without_the_obstacle_the_sweep_finds_no_collision(tmp_path):
    rc, out = sweep(tmp_path, "--workers", "1", "--no-obstacle")
    assert rc == 0
    summary = pd.read_csv(out / "summary.csv")
    assert (summary.collisions == 0).all() and (summary.completion_rate == 1.0).all()


def test_a_scenario_file_of_ones_own(tmp_path, root):
    text = (root / "experiments" / "merge.toml").read_text()
    text = text.replace('name = "merge"', 'name = "my_road"')
    text = text.replace("../networks/", str(root / "networks") + "/").replace("../routes/", str(root / "routes") + "/")
    path = tmp_path / "my_road.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["--scenario", str(path), "--latency-ms", "300", "--trials", "2", "--workers", "1",
                 "--out", str(out), "--quiet"]) == 0
    assert set(pd.read_csv(out / "trials.csv").scenario) == {"my_road"}


def test_config_file_sets_the_sweep_and_flags_override(tmp_path, root):
    cfg = tmp_path / "study.toml"
    cfg.write_text('[sweep]\nscenarios = ["left_turn"]\nlatency_ms = [250]\ntrials = 5\nseed = 3\n')
    out = tmp_path / "out"
    assert main(["--config", str(cfg), "--trials", "2", "--workers", "1", "--out", str(out), "--quiet"]) == 0
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 2 and set(trials.latency_ms) == {250.0} and set(trials.scenario) == {"left_turn"}


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "lavqa_sumo.sweep", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=120)


@pytest.mark.parametrize("args, expected", [
    (["--scenario", "roundabout"], "roundabout: unknown scenario"),
    (["--scenario", "missing.toml"], "missing.toml: scenario file not found"),
    (["--latency-ms", "-100"], "--latency-ms: must be in [0, 60000] ms, got -100"),
    (["--trials", "0"], "--trials: must be in [1, 1000000], got 0"),
    (["--methods", "teleport"], "--methods: unknown method 'teleport'"),
    (["--trials", "many"], "argument --trials: invalid int value: 'many'"),
    (["--config", "study.toml"], "study.toml: sweep.trails: unknown key"),
    (["--config", "nothere.toml"], "nothere.toml: file not found"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_is_lost(tmp_path, args, expected):
    (tmp_path / "study.toml").write_text("[sweep]\ntrails = 5\n")
    out = tmp_path / "results"
    out.mkdir()
    (out / "trials.csv").write_text("earlier results\n")
    proc = run_cli(*args, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert expected in lines[0] and "Traceback" not in proc.stderr
    assert (out / "trials.csv").read_text() == "earlier results\n"
    assert sorted(p.name for p in out.iterdir()) == ["trials.csv"]


def test_the_paper_study_file_is_the_default_sweep(root):
    from lavqa_sumo.config import from_mapping, load_toml
    from lavqa_sumo.sweep import SweepConfig

    raw = load_toml(root / "experiments" / "paper.toml")
    assert from_mapping(SweepConfig, raw["sweep"], source="paper.toml", prefix="sweep") == SweepConfig()
