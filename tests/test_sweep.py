"""The sweep command end to end on real SUMO, and its handling of bad input."""

import dataclasses
import json
import re
import subprocess
import sys

import pandas as pd
import pytest
from conftest import run_main_once, sweep_argv

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.study.tables import csv_text
from lavqa_sumo.sweep import main

TRIAL_COLUMNS = [
    "scenario",
    "method",
    "latency_ms",
    "trial",
    "seed",
    "collided",
    "collision_time_s",
    "min_distance_m",
    "completed",
    "sumo_collision",
]
SUMMARY_COLUMNS = ["scenario", "latency_ms", "method", "trials", "collisions", "collision_rate", "ci_low", "ci_high"]


SWEEP = [
    *("--scenario", "right_turn", "left_turn", "--latency-ms", "200", "400", "--trials", "3", "--seed", "11"),
    *("--methods", "proceed", "--quiet", "--no-figures"),
]


def sweep(tmp_path, *extra, name="out"):
    out = tmp_path / name
    rc = main([*SWEEP, "--out", str(out), *extra])
    return rc, out


@pytest.fixture(scope="session")
def one_worker(tmp_path_factory):
    """``SWEEP`` on one worker process, run once per test run (two tests read it)."""
    return run_main_once(tmp_path_factory, "test_sweep_one_worker", [*SWEEP, "--workers", "1"])


def test_sweep_writes_trials_summary_and_config(one_worker):
    rc, out = one_worker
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
    # the paper's study (experiments/paper.toml): both cars from rest, the obstacle scripted at 2.5 m/s^2
    obstacle = config["scenarios"][0]["obstacle"]
    assert obstacle["speed_mps"]["high"] == 0.0 and obstacle["accel_mps2"] == 2.5


def test_results_do_not_depend_on_the_number_of_workers(one_worker, tmp_path):
    _, one = one_worker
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
    assert (
        main(
            [
                "--scenario",
                str(path),
                "--latency-ms",
                "300",
                "--trials",
                "2",
                "--workers",
                "1",
                "--methods",
                "proceed",
                "lavqa",
                "--out",
                str(out),
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    assert set(pd.read_csv(out / "trials.csv").scenario) == {"my_road"}


def test_config_file_sets_the_sweep_and_flags_override(tmp_path, root):
    cfg = tmp_path / "study.toml"
    cfg.write_text(
        '[sweep]\nscenarios = ["left_turn"]\nlatency_ms = [250]\ntrials = 5\nseed = 3\nmethods = ["baseline"]\n'
    )
    out = tmp_path / "out"
    assert (
        main(["--config", str(cfg), "--trials", "2", "--workers", "1", "--out", str(out), "--quiet", "--no-figures"])
        == 0
    )
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 2 and set(trials.latency_ms) == {250.0} and set(trials.scenario) == {"left_turn"}


def run_cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.sweep", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--scenario", "roundabout"], "roundabout: unknown scenario"),
        (["--scenario", "missing.toml"], "missing.toml: scenario file not found"),
        (["--latency-ms", "-100"], "--latency-ms: must be in [0, 60000] ms, got -100"),
        (["--trials", "0"], "--trials: must be in [1, 1000000], got 0"),
        (["--methods", "teleport"], "--methods: unknown method 'teleport'"),
        (["--trials", "many"], "argument --trials: invalid int value: 'many'"),
        (["--config", "study.toml"], "study.toml: sweep.trails: unknown key"),
        (["--config", "nothere.toml"], "nothere.toml: file not found"),
    ],
)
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
    from lavqa_sumo.core.config import from_mapping, load_toml
    from lavqa_sumo.study.sweep import SweepConfig

    raw = load_toml(root / "experiments" / "paper.toml")
    study = from_mapping(SweepConfig, raw["sweep"], source="paper.toml", prefix="sweep")
    # The file is the code's defaults but for the kinematics the perception criterion chose (issue 36),
    # which stay out of the code's defaults so user networks keep the cruising obstacle.
    assert study.kinematics.kind == "from_rest" and SweepConfig().kinematics.kind == "cruise"
    assert dataclasses.replace(study, kinematics=SweepConfig().kinematics) == SweepConfig()


OPERATOR_COLUMNS = [
    "questions",
    "first_question_s",
    "first_question",
    "answers",
    "executed",
    "rejected",
    "rejections",
    "peak_perceived_risk",
    "braked",
    "brake_time_s",
    "question_log",
    "completed",
    "time_to_complete_s",
]


def test_the_study_writes_the_papers_tables_and_plot(tmp_path):
    out = tmp_path / "study"
    rc = main(
        [
            "--scenario",
            "right_turn",
            "--latency-ms",
            "200",
            "400",
            "--trials",
            "2",
            "--seed",
            "5",
            "--horizon-s",
            "2",
            "--workers",
            "1",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert rc == 0
    trials = pd.read_csv(out / "trials.csv", keep_default_na=False, na_values=[""])
    summary = pd.read_csv(out / "summary.csv")
    assert set(OPERATOR_COLUMNS) <= set(trials.columns)
    assert set(trials.method) == {"proceed", "baseline", "lavqa", "zero_latency", "ttc", "ttc_lavqa"}
    ops = trials[trials.method != "proceed"]
    assert (ops.questions > 0).all() and (trials[trials.method == "proceed"].questions == 0).all()
    for _, t in ops.iterrows():
        log = json.loads(t.question_log)  # the decisions: the first, every change of answer, the last
        assert 1 <= len(log) <= t.questions and log[0]["id"] == 1 and log[-1]["id"] == t.questions
        assert all(a["id"] < b["id"] for a, b in zip(log, log[1:]))
        assert all(
            a["answer"] != b["answer"] or b["status"] != "executed" or b is log[-1] for a, b in zip(log, log[1:])
        )
        assert log[0]["text"] == "Can I turn right before the cross-traffic red car?" == t.first_question
        tau = 0.0 if t.method == "zero_latency" else t.latency_ms / 1000
        assert all(abs(e["effect_s"] - e["asked_s"] - tau) < 1e-9 for e in log)
    # the reduction ratio is baseline / method, 1 for the baseline, per scenario and latency
    for _, s in summary.iterrows():
        base = summary[(summary.latency_ms == s.latency_ms) & (summary.method == "baseline")].iloc[0]
        if s.method == "baseline":
            assert s.reduction_ratio == 1.0 or (base.collision_rate == 0 and pd.isna(s.reduction_ratio))
        elif s.collision_rate > 0:
            assert s.reduction_ratio == pytest.approx(base.collision_rate / s.collision_rate)
    md = (out / "summary.md").read_text()
    assert "## right_turn (paper: Table III (right turn))" in md and "| 200 | LAVQA |" in md
    assert "9.0%" in md  # the paper's LAVQA rate at 200 ms beside ours
    png = (out / "collision_rate_vs_latency.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    config = json.loads((out / "config.json").read_text())
    assert config["sweep"]["operator"]["horizon_s"] == 2.0 and config["sweep"]["operator"]["risk_threshold"] == 0.3


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--lambda", "1.5"], "--lambda: lambda must be in (0, 1), got 1.5"),
        (["--lambda", "0"], "--lambda: lambda must be in (0, 1), got 0"),
        (["--horizon-s", "0"], "--horizon-s: must be in [0.01, 10] s, got 0"),
        (["--horizon-s", "nan"], "--horizon-s: must be in [0.01, 10] s, got nan"),
        (["--latency-ms"], "argument --latency-ms: expected at least one argument"),
        (["--methods", "baseline", "oracle"], "--methods: unknown method 'oracle'"),
        (["--config", "op.toml"], "op.toml: sweep.operator.risk_treshold: unknown key"),
        (["--config", "op2.toml"], "op2.toml: sweep.operator.horizon_s: must be in [0.01, 10] s, got 20"),
    ],
)
def test_bad_operator_input_is_one_line_exit_2(tmp_path, args, expected):
    (tmp_path / "op.toml").write_text("[sweep.operator]\nrisk_treshold = 0.3\n")
    (tmp_path / "op2.toml").write_text("[sweep.operator]\nhorizon_s = 20\n")
    proc = run_cli(*args, "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], proc.stderr
    assert not (tmp_path / "r").exists()


def test_bench_prints_its_figures(capsys):
    from lavqa_sumo.bench import main as bench

    assert bench(["--scenario", "left_turn", "--trials", "1", "--methods", "proceed", "lavqa"]) == 0
    out = capsys.readouterr().out
    assert "bare SUMO / trial" in out and "evaluations/s" in out
    line = next(x for x in out.splitlines() if x.startswith("the boundary's stepping loop"))
    per_step, ratio, api = re.search(
        r": ([0-9.]+) us per step, ([0-9.]+)x libsumo.*, ([0-9.]+)x its public", line
    ).groups()
    assert float(per_step) > 0 and float(ratio) > 0 and float(api) > 0
    floor = next(x for x in out.splitlines() if x.startswith("bare SUMO's floor"))
    compiled, public = re.search(
        r"([0-9.]+) us per step by its compiled functions, ([0-9.]+) us by its public", floor
    ).groups()
    # the boundary's per-step time over each floor is its printed ratio (to the printed rounding)
    assert (
        abs(float(per_step) / float(compiled) - float(ratio)) < 0.02
        and abs(float(per_step) / float(public) - float(api)) < 0.02
    )
    licp = [x.split() for x in out.splitlines() if x.startswith(("exhaustive", "branch and bound"))]
    assert [(x[0], x[-7]) for x in licp] == [("exhaustive", "0.4"), ("exhaustive", "2"), ("branch", "2")] + [
        ("exhaustive", "3"),
        ("branch", "3"),
    ]
    assert all(int(x[-5]) > 0 and float(x[-4]) > 0 for x in licp)  # evaluations, and their mean cost
    assert bench(["--methods", "teleport"]) == 2


def test_bench_profile_files_every_sample_and_breaks_down_the_licp_and_the_rest(capsys):
    from lavqa_sumo.bench import main as bench

    assert bench(["--scenario", "left_turn", "--trials", "2", "--profile", "lavqa"]) == 0
    lines = capsys.readouterr().out.splitlines()
    cpu = float(re.search(r"; ([0-9.]+) ms CPU per trial", lines[0]).group(1))
    i = lines.index("the LICP by the package's innermost function (ms / trial):")
    rows = {line[:62].strip(): float(line[62:73]) for line in lines[2:i]}
    assert "tracking: observation noise and EKF" in rows and rows["SUMO: step"] > 0
    assert abs(sum(rows.values()) - cpu) < 0.01 * cpu + 0.5  # the components share out the CPU time
    assert rows["tracking: observation noise and EKF"] > 0  # the EKF's kernel is the tracker's, not "the rest"
    assert "risk/" in lines[i + 1]
    assert lines[i + 2] == "the trial loop's rest by the package's innermost function (ms / trial):"


def test_the_target_summary_says_which_targets_are_met():
    from lavqa_sumo.study.bench import target_summary

    methods = {"ratios": {"proceed": 1.1, "lavqa": 1.25, "ttc": 1.4}, "boundary": 1.19, "boundary_api": 0.9}
    licp = {(0.4, False): 2e-4, (2.0, False): 3e-4, (2.0, True): 1.9e-4, (3.0, False): 4e-4, (3.0, True): 2e-4}
    lines = target_summary(methods, licp, {1: 1.2, 50: 1.6}, {"wall_s": 119.0})
    verdicts = {line.split()[0]: line.rsplit(": ", 1)[1] for line in lines[1:]}
    assert verdicts == {"operator": "not met", "boundary": "met", "default": "met", "50-road-user": "not met"} | {
        "LICP": "met"
    }
    assert "proceed" not in lines[1] and "ttc 1.40x" in lines[1] and "3 s 0.200 ms" in lines[-1]
    assert "1.19x compiled functions (0.90x its public API)" in lines[2]


def test_latency_free_methods_run_once_and_equal_a_run_at_each_latency(tmp_path, simulator, scenarios):
    from lavqa_sumo.decision.methods import latency_free_methods

    LATENCY_FREE_METHODS = latency_free_methods()
    from lavqa_sumo.study.trial import TrialConfig, run_trial

    out = tmp_path / "free"
    assert (
        main(
            [
                "--scenario",
                "right_turn",
                "--latency-ms",
                "200",
                "400",
                "--trials",
                "2",
                "--seed",
                "7",
                "--methods",
                *LATENCY_FREE_METHODS,
                "--horizon-s",
                "2",
                "--workers",
                "1",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    config = json.loads((out / "config.json").read_text())
    assert config["sweep"]["tasks"] == 2 * len(LATENCY_FREE_METHODS)  # one run per trial, not per latency
    trials = pd.read_csv(out / "trials.csv", keep_default_na=False, na_values=[""])
    assert len(trials) == 2 * 2 * len(LATENCY_FREE_METHODS)
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.study.kinematics import with_kinematics
    from lavqa_sumo.study.sweep import sweep_config_from_file

    sc = with_kinematics(scenarios["right_turn"], sweep_config_from_file(paper_study_file()).kinematics)
    for _, t in trials[trials.latency_ms == 400].iterrows():
        direct = run_trial(
            simulator,
            sc,
            TrialConfig(
                method=t.method,
                latency_ms=400,
                trial=int(t.trial),
                seed=int(t.seed),
                operator=OperatorSpec(horizon_s=2.0),
            ),
        ).row
        again = pd.read_csv(
            pd.io.common.StringIO(csv_text(pd.DataFrame([direct]))), keep_default_na=False, na_values=[""]
        ).iloc[0]
        assert again.equals(t[again.index]) or again.fillna(-1).equals(t[again.index].fillna(-1))
        assert (t.method != "zero_latency") or t.questions > 0


def test_lookahead_reads_a_sweep_and_prints_its_table(tmp_path, capsys):
    from lavqa_sumo.lookahead import main as lookahead

    out = tmp_path / "p"
    assert main(sweep_argv("left_turn", out, "--no-figures", trials="4")) == 0
    hits = int(pd.read_csv(out / "trials.csv").collided.sum())
    assert hits > 0
    capsys.readouterr()
    assert lookahead(["--trials", str(out / "trials.csv"), "--horizons-s", "0.4", "100"]) == 0
    row = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| left_turn")][0]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == str(hits) and cells[5] == "0 (0%)" and cells[6] == f"{hits} (100%)"
    start, entry = (float(c.removesuffix(" s")) for c in cells[2:4])
    assert start > entry > 0  # the ego enters the conflict zone after the maneuver starts, and collides after
    md = tmp_path / "lookahead.md"
    args = ["--trials", str(out / "trials.csv"), "--horizons-s", "0.4", "100", "--yield-decel", "emergency"]
    assert lookahead([*args, "--out", str(md)]) == 0
    text = md.read_text()
    assert text.startswith("`python -m lavqa_sumo.lookahead --trials") and "emergencyDecel (left_turn 9 m/s^2)" in text
    assert text.strip().endswith(capsys.readouterr().out.strip().splitlines()[-1])
    assert lookahead(["--trials", str(tmp_path / "none.csv")]) == 2


def test_without_config_the_sweep_reads_the_paper_study_file(tmp_path):
    out = tmp_path / "d"
    assert main(sweep_argv("left_turn", out, "--no-figures", trials="1")) == 0
    config = json.loads((out / "config.json").read_text())
    assert config["config_file"].endswith("experiments/paper.toml")
    assert config["sweep"]["operator"] == dataclasses.asdict(OperatorSpec())  # the file is the code's defaults
    assert config["sweep"]["operator"]["horizon_s"] == 2.0 and config["sweep"]["operator"]["risk_threshold"] == 0.3


def test_run_sweep_returns_the_tables_and_without_an_out_dir_writes_nothing(tmp_path, monkeypatch):
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, run_sweep

    monkeypatch.chdir(tmp_path)
    cfg = SweepConfig(
        scenarios=("right_turn",),
        methods=("proceed", "baseline"),
        trials=2,
        latency_ms=(300.0,),
        workers=1,
        operator=OperatorSpec(horizon_s=2.0),
    )
    mem = run_sweep(cfg)
    assert mem.out_dir is None and list(tmp_path.iterdir()) == []
    assert len(mem.trials) == 4 and list(mem.summary["method"]) == ["proceed", "baseline"] and mem.failed == 0
    disk = run_sweep(cfg, tmp_path / "out", figures=FigureOptions(study=False))
    assert (tmp_path / "out" / "trials.csv").read_text() == csv_text(disk.trials)
    pd.testing.assert_frame_equal(mem.trials, disk.trials)
    pd.testing.assert_frame_equal(mem.summary, disk.summary)
    again = run_sweep(cfg, tmp_path / "out", figures=FigureOptions(study=False))
    assert again.resumed == again.tasks == 4  # everything already in the folder: nothing ran
    pd.testing.assert_frame_equal(again.trials, disk.trials)
