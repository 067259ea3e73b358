"""The regime map (``python -m lavqa_sumo.regime``, issue 24 item 7): a cell's rows from its trials, the
table, the profiles found, and the command's bad input (no SUMO but the last test's small real run)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from lavqa_sumo.study.regime import LATENCIES_MS, METHODS, Profile, cell_rows, profiles, regime_markdown


def _trials(outcomes: dict[str, list[int]]) -> pd.DataFrame:
    """A sweep's trials table: ``outcomes[method]`` per trial, the same at every latency."""
    rows = []
    for m, hits in outcomes.items():
        for lat in LATENCIES_MS:
            for i, h in enumerate(hits):
                rows.append({"scenario": "right_turn", "method": m, "latency_ms": lat, "trial": i, "collided": bool(h)})
    return pd.DataFrame(rows).sample(frac=1.0, random_state=3)  # the rows in any order


def test_a_cells_rows_are_the_paired_rates_ratio_and_distance_per_latency():
    n = 40
    base = [1] * 30 + [0] * 10
    lavqa = [1] * 10 + [0] * 30  # 20 baseline-only collisions, none LAVQA-only
    zero = [1] * 8 + [0] * 32
    rows = cell_rows(Profile("right_turn", "right_turn"), 2.0, _trials(dict(zip(METHODS, (base, lavqa, zero)))), 7.8)
    assert [r["latency_ms"] for r in rows] == list(LATENCIES_MS)
    r = rows[0]
    assert r["trials"] == n and r["baseline_rate"] == 0.75 and r["lavqa_rate"] == 0.25 and r["zero_latency_rate"] == 0.2
    assert r["reduction_ratio"] == pytest.approx(3.0)
    assert r["ratio_ci_low"] < 3.0 < r["ratio_ci_high"]
    assert r["lavqa_minus_zero"] == pytest.approx(0.05) and r["difference_ci_low"] >= 0.0  # LAVQA never below zero
    assert r["mcnemar_p"] == pytest.approx(2 * 0.5**20)
    assert r["profile"] == "network" and math.isnan(r["turn_speed_mps"]) and r["conflict_speed_mps"] == 7.8


def test_a_lavqa_that_never_collides_gives_an_infinite_ratio_and_the_table_says_so():
    rows = cell_rows(
        Profile("right_turn", "x.toml", 5.0), 0.4, _trials(dict(zip(METHODS, ([1, 1, 0], [0, 0, 0], [0, 0, 0])))), 5.0
    )
    assert math.isinf(rows[0]["reduction_ratio"]) and rows[0]["profile"] == "5 m/s"
    md = regime_markdown(pd.DataFrame(rows), "cmd")
    assert "`cmd`" in md and "| 5 m/s | 5.0 | 0.4 | 67 / 0 / 0% | inf" in md


def test_the_profiles_are_the_built_in_scenarios_and_their_turn_speed_variants(tmp_path):
    found = profiles()
    names = [p.name for p in found]
    assert names[0] == "merge" and [p for p in found if p.scenario in ("merge", "right_turn", "left_turn")]
    turns = [p.turn_speed_mps for p in found if p.name == "right_turn"]
    assert turns[0] is None and turns[1:] == sorted(turns[1:], reverse=True) and len(turns) >= 2
    assert len({p.slug for p in found}) == len(found)
    assert [p.scenario for p in profiles(tmp_path)] == ["merge", "right_turn", "left_turn"]  # no variants there


def test_a_cell_is_the_papers_study_at_its_profile_and_horizon(tmp_path):
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.regime import cell_config
    from lavqa_sumo.study.sweep import sweep_config_from_file

    study = sweep_config_from_file(paper_study_file())
    p = [q for q in profiles() if q.turn_speed_mps is not None][0]
    cfg = cell_config(p, 1.0, 40, 2026, 2, tmp_path)
    assert cfg.kinematics == study.kinematics and cfg.kinematics.kind == "from_rest"
    assert cfg.operator == dataclasses.replace(study.operator, horizon_s=1.0) and study.operator.horizon_s == 2.0
    assert cfg.scenarios == (p.scenario,) and cfg.methods == METHODS and cfg.trials == 40


def test_every_turn_speed_profile_perceives_as_its_built_in_scenario():
    from lavqa_sumo.scenario.load import load_scenario

    for p in profiles():
        spec, built_in = load_scenario(p.scenario).spec, load_scenario(p.name).spec
        assert (spec.perception, spec.tracking, spec.prediction) == (
            built_in.perception,
            built_in.tracking,
            built_in.prediction,
        ), p.scenario
        assert spec.prediction.model == "ekf"  # the perception criterion's reading (issue 36)


@pytest.mark.parametrize(
    "args, message",
    [(["--trials", "0"], "--trials"), (["--horizons-s", "6"], "--horizons-s"), (["--scenario", "x"], "--scenario")],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, message):
    from lavqa_sumo.regime import main

    assert main([*args, "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m lavqa_sumo.regime: error: ") and message in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.sumo
def test_a_small_regime_map_in_sumo_writes_its_table_and_figure(tmp_path):
    from lavqa_sumo.regime import main

    out = tmp_path / "regime"
    assert main(["--scenario", "merge", "--horizons-s", "0.4", "--trials", "2", "--out", str(out)]) == 0
    table = pd.read_csv(out / "regime.csv")
    assert len(table) == len(LATENCIES_MS) and set(table["horizon_s"]) == {0.4} and set(table["profile"]) == {"network"}
    assert np.all(table["trials"] == 2) and (out / "regime.png").stat().st_size > 0
    assert "## merge" in (out / "regime.md").read_text()
    assert (out / "merge_network_h0_4" / "summary.csv").is_file()  # each cell a sweep of its own


@pytest.mark.sumo
def test_the_slower_the_turn_limit_the_slower_the_ego_meets_the_conflict():
    from lavqa_sumo.study.regime import conflict_speed

    for name in ("right_turn", "left_turn"):
        found = [p for p in profiles() if p.name == name]
        speeds = [conflict_speed(p) for p in found]
        assert speeds == sorted(speeds, reverse=True) and len(set(speeds)) == len(speeds)
        for p, v in zip(found[1:], speeds[1:]):
            assert v == pytest.approx(p.turn_speed_mps, abs=0.05)  # it meets the conflict at its turn's limit
