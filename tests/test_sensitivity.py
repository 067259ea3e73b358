"""The sensitivity over the mechanics' variants, with a stand-in for the sweep (no SUMO)."""

import pandas as pd

from lavqa_sumo.sensitivity import main
from lavqa_sumo.study.sensitivity import VARIANTS, run_sensitivity, sensitivity_markdown
from lavqa_sumo.study.sweep import SweepConfig, SweepResult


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

    base = SweepConfig(trials=3, seed=5)
    names = list(VARIANTS)
    table, results = run_sensitivity(base, names, ("baseline", "lavqa"), tmp_path, run)
    by = dict(zip(names, seen))
    assert by["default"].operator == base.operator and by["default"].obstacle_speed == "variable"
    assert by["yield_stop_line"].operator.yield_mode == "stop_line"
    assert by["decel_emergency"].operator.yield_decel == "emergency"
    assert by["trigger_rising_risk"].operator.trigger == "rising_risk"
    assert by["obstacle_constant"].obstacle_speed == "constant"
    assert by["horizon_1s"].operator.horizon_s == 1.0 and by["horizon_2s"].operator.horizon_s == 2.0
    # one change at a time: every other operator setting is the default's
    for name, cfg in by.items():
        changed = {k for k in vars(base.operator) if getattr(cfg.operator, k) != getattr(base.operator, k)}
        assert len(changed) <= 1, (name, changed)
    assert all(c.trials == 3 and c.seed == 5 and c.methods == ("baseline", "lavqa") for c in seen)
    assert by["horizon_2s"].out == str(tmp_path / "horizon_2s")
    assert len(results) == len(names) and list(table["variant"])[:3] == ["default"] * 3
    md = sensitivity_markdown(table)
    # the fourth variant's lavqa rate is 0.6
    assert "trigger_rising_risk" in md and "80% -> 60% (1.33x, p 0.03) [10%]" in md


def test_an_interrupted_variant_stops_the_study(tmp_path):
    seen = []

    def run(cfg):
        seen.append(cfg)
        return SweepResult(pd.DataFrame(), _summary(0.4), 1, 0, 1, interrupted="trials" if len(seen) == 2 else "")

    table, results = run_sensitivity(SweepConfig(), ["default", "horizon_1s", "horizon_2s"], ("lavqa",), tmp_path, run)
    assert table is None and len(seen) == 2 and results[-1].interrupted == "trials"


def test_bad_input_is_one_line_and_exit_2_before_any_variant_runs(tmp_path, capsys):
    assert main(["--variants", "nonsense", "--out", str(tmp_path)]) == 2
    assert main(["--out", str(tmp_path), "--", "--trials", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("python -m lavqa_sumo.sensitivity: error:") for line in err)
    assert "--variants: unknown variant 'nonsense'" in err[0] and "--trials" in err[1]
    assert list(tmp_path.iterdir()) == []
