"""The sensitivity grid over the LICP horizon and lambda, with a stand-in for the sweep (no SUMO)."""

import pandas as pd

from lavqa_sumo.sensitivity import main
from lavqa_sumo.study.sensitivity import run_sensitivity, sensitivity_markdown
from lavqa_sumo.study.sweep import SweepConfig, SweepResult


def _summary(rate):
    return pd.DataFrame(
        {
            "scenario": ["merge", "merge", "merge"],
            "latency_ms": [300.0] * 3,
            "method": ["baseline", "lavqa", "zero_latency"],
            "collision_rate": [0.8, rate, 0.1],
            "reduction_ratio": [1.0, 0.8 / rate, 8.0],
        }
    )


def test_each_cell_is_the_base_sweep_with_its_horizon_lambda_methods_and_folder(tmp_path):
    seen = []

    def run(cfg):
        seen.append(cfg)
        return SweepResult(pd.DataFrame(), _summary(0.2 + 0.1 * len(seen)), 1, 0, 1)

    base = SweepConfig(trials=3, seed=5)
    table, results = run_sensitivity(base, [0.4, 2.0], [0.1, 0.3], ("baseline", "lavqa"), tmp_path, run)
    assert [(c.operator.horizon_s, c.operator.risk_threshold) for c in seen] == [
        (0.4, 0.1),
        (0.4, 0.3),
        (2.0, 0.1),
        (2.0, 0.3),
    ]
    assert all(c.trials == 3 and c.seed == 5 and c.methods == ("baseline", "lavqa") for c in seen)
    assert seen[2].out == str(tmp_path / "horizon_2s_lambda_0.1")
    assert len(results) == 4 and list(table["horizon_s"]) == [0.4] * 6 + [2.0] * 6
    md = sensitivity_markdown(table)
    assert "H 2 s, lambda 0.3" in md and "80% -> 60% (1.33x) [10%]" in md  # the fourth cell's lavqa rate: 0.6


def test_an_interrupted_cell_stops_the_grid(tmp_path):
    seen = []

    def run(cfg):
        seen.append(cfg)
        return SweepResult(pd.DataFrame(), _summary(0.4), 1, 0, 1, interrupted="trials" if len(seen) == 2 else "")

    table, results = run_sensitivity(SweepConfig(), [0.4, 1.0], [0.3], ("lavqa",), tmp_path, run)
    assert table is None and len(seen) == 2 and results[-1].interrupted == "trials"


def test_bad_input_is_one_line_and_exit_2_before_any_cell_runs(tmp_path, capsys):
    assert main(["--horizons-s", "99", "--out", str(tmp_path)]) == 2
    assert main(["--out", str(tmp_path), "--", "--trials", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("python -m lavqa_sumo.sensitivity: error:") for line in err)
    assert err[0].endswith("--horizons-s: must be in [0.01, 10] s, got 99") and "--trials" in err[1]
    assert list(tmp_path.iterdir()) == []
