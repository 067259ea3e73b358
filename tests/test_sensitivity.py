"""The sensitivity over the mechanics' variants, with a stand-in for the sweep (no SUMO)."""

import dataclasses
from pathlib import Path

import pandas as pd

from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sensitivity import main
from lavqa_sumo.study.claims import cost_markdown
from lavqa_sumo.study.sensitivity import TEXT_LITERAL, VARIANTS, run_sensitivity, sensitivity_markdown
from lavqa_sumo.study.sweep import SweepConfig, SweepResult, sweep_config_from_file

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _summary(rate):
    return pd.DataFrame(
        {
            "scenario": ["merge", "merge", "merge"],
            "latency_ms": [300.0] * 3,
            "method": ["baseline", "lavqa", "zero_latency"],
            "collision_rate": [0.8, rate, 0.1],
            "reduction_ratio": [1.0, 0.8 / rate, 8.0],
            "mcnemar_p": [float("nan"), 0.03, 0.001],
        }
    )


def test_each_variant_is_the_base_sweep_with_one_change_its_methods_and_folder(tmp_path):
    seen = []

    def run(cfg):
        seen.append(cfg)
        return SweepResult(pd.DataFrame(), _summary(0.2 + 0.1 * len(seen)), 1, 0, 1)

    # the base as the command has it: the paper's study file (both cars from rest)
    base = dataclasses.replace(sweep_config_from_file(EXPERIMENTS / "paper.toml"), trials=3, seed=5)
    names = list(VARIANTS)
    table, results = run_sensitivity(base, names, ("baseline", "lavqa"), tmp_path, run)
    by = dict(zip(names, seen))
    assert by["default"].operator == base.operator and by["default"].obstacle_speed == "variable"
    assert by["horizon_0_4"].operator.horizon_s == 0.4 and by["risk_instant"].operator.horizon_s == 0.01
    assert (by["yield_brake_path"].operator.yield_mode, by["yield_brake_path"].operator.yield_decel) == (
        "brake",
        "decel",
    )
    assert by["horizon_1"].operator.horizon_s == 1.0 and by["yield_withhold"].operator.yield_mode == "withhold"
    assert by["trigger_instance"].operator.trigger == "instance" and base.operator.trigger == "cadence"
    assert by["per_step"].operator.question_interval_s == 0.01 and base.operator.question_interval_s == 0.1
    assert by["view_stale"].operator.baseline_view == "stale" and base.operator.baseline_view == "fresh"
    assert by["placement_perception"].operator.latency_placement == "perception"
    assert base.kinematics.kind == "from_rest" and by["default"].kinematics == base.kinematics
    assert by["kinematics_cruise"].kinematics.kind == "cruise" and by["kinematics_cruise"].operator == base.operator
    assert by["obstacle_sumo"].obstacle_speed == "sumo" and by["obstacle_sumo"].kinematics.kind == "cruise"
    # the network's turn speeds: the built-in turns replaced by their files, the merge kept
    net = by["speed_network"].scenarios
    assert net[0] == "merge" and [Path(s).name for s in net[1:]] == [
        "right_turn_network.toml",
        "left_turn_network.toml",
    ]
    assert all(load_scenario(s).spec.maneuver.turn_speed_mps is None for s in net)
    assert load_scenario("right_turn").spec.maneuver.turn_speed_mps == 5.0
    # the text-literal reading: every change at once, and the same as experiments/text_literal.toml
    lit = by["text_literal"]
    assert lit.scenarios == net and lit.operator == dataclasses.replace(base.operator, **TEXT_LITERAL)
    from_file = sweep_config_from_file(EXPERIMENTS / "text_literal.toml")
    assert from_file.operator == lit.operator
    assert [load_scenario(s).spec for s in from_file.scenarios] == [load_scenario(s).spec for s in net]
    # one change at a time (but the text-literal reading): every other operator setting is the default's
    for name, cfg in by.items():
        if name == "text_literal":
            continue
        changed = {k for k in vars(base.operator) if getattr(cfg.operator, k) != getattr(base.operator, k)}
        assert len(changed) <= 1 or changed == {"yield_mode", "yield_decel"}, (name, changed)  # one: the yield
    assert all(c.trials == 3 and c.seed == 5 and c.methods == ("baseline", "lavqa") for c in seen)
    assert by["horizon_0_4"].out == str(tmp_path / "horizon_0_4")
    assert len(results) == len(names) and list(table["variant"])[:3] == ["default"] * 3
    md = sensitivity_markdown(table)
    # the fifth variant's lavqa rate is 0.7
    assert names[4] == "risk_instant" and "80% -> 70% (1.14x, p 0.03) [10%]" in md


def test_an_interrupted_variant_stops_the_study(tmp_path):
    seen = []

    def run(cfg):
        seen.append(cfg)
        return SweepResult(pd.DataFrame(), _summary(0.4), 1, 0, 1, interrupted="trials" if len(seen) == 2 else "")

    table, results = run_sensitivity(
        SweepConfig(), ["default", "horizon_0_4", "risk_instant"], ("lavqa",), tmp_path, run
    )
    assert table is None and len(seen) == 2 and results[-1].interrupted == "trials"


def test_bad_input_is_one_line_and_exit_2_before_any_variant_runs(tmp_path, capsys):
    assert main(["--variants", "nonsense", "--out", str(tmp_path)]) == 2
    assert main(["--out", str(tmp_path), "--", "--trials", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("python -m lavqa_sumo.sensitivity: error:") for line in err)
    assert "--variants: unknown variant 'nonsense'" in err[0] and "--trials" in err[1]
    assert list(tmp_path.iterdir()) == []


def test_the_cost_table_gives_each_operators_rates_completion_deadlocks_and_time_lost():
    rows = []
    for variant, lost in (("default", 1.0), ("per_step", 2.0)):
        for lat, rate in ((200.0, 0.0), (400.0, 0.25)):
            for m in ("baseline", "lavqa"):
                rows.append(
                    {
                        "variant": variant,
                        "scenario": "merge",
                        "latency_ms": lat,
                        "method": m,
                        "collision_rate": rate if m == "baseline" else 0.0,
                        "completion_rate": 1.0 if m == "baseline" else 0.5,
                        "deadlock_rate": 0.0 if m == "baseline" else 0.5,
                        "mean_time_lost_s": lost + (lat / 1000.0 if m == "baseline" else 0.0),
                    }
                )
    md = cost_markdown(pd.DataFrame(rows))
    assert "| reading | baseline | lavqa |" in md
    assert "| default | 0-25% / 100% / 0% / 1.30 s | 0% / 50% / 50% / 1.00 s |" in md
    assert "| per_step | 0-25% / 100% / 0% / 2.30 s | 0% / 50% / 50% / 2.00 s |" in md


def test_tables_only_writes_the_tables_from_the_variants_summaries_and_runs_nothing(tmp_path, capsys):
    for i, v in enumerate(("default", "horizon_1")):
        (tmp_path / v).mkdir()
        summary = _summary(0.2 + 0.2 * i).assign(
            trials=40, completion_rate=1.0, deadlock_rate=0.0, mean_time_lost_s=1.0, ci_low=0.0, ci_high=1.0
        )
        summary = summary.assign(
            ratio_ci_low=summary["reduction_ratio"] / 2, ratio_ci_high=summary["reduction_ratio"] * 2
        )
        summary.to_csv(tmp_path / v / "summary.csv", index=False)
    args = ["--variants", "default", "horizon_1", "--out", str(tmp_path), "--tables-only"]
    assert main([*args, "--", "--seed", "777"]) == 0
    table = pd.read_csv(tmp_path / "sensitivity.csv")
    assert list(table["variant"]) == ["default"] * 3 + ["horizon_1"] * 3
    claims = (tmp_path / "claims.md").read_text()
    assert "40 trials each, seed 777" in claims and "| horizon_1 |" in claims
    md = (tmp_path / "sensitivity.md").read_text()
    assert "80% -> 40% (2.00x, p 0.03) [10%]" in md and "## The cost of each operator's safety" in md
    assert sorted(p.name for p in (tmp_path / "default").iterdir()) == ["summary.csv"]  # nothing ran
    # a variant without its summary: one line, exit 2, the tables already written kept
    before = (tmp_path / "claims.md").read_text()
    capsys.readouterr()
    assert main(["--variants", "default", "per_step", "--out", str(tmp_path), "--tables-only"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "per_step" in err[0] and "summary.csv: not found" in err[0]
    assert (tmp_path / "claims.md").read_text() == before
