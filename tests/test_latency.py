"""Latency as a distribution: the model's draws, ``[sweep.latency]`` and its flags, bad input, the
sweep on real SUMO (lognormal and empirical delays recorded per question, fixed unchanged), the resume
fingerprint, the expected LICOM and the jitter study's command."""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.risk.collision import collision_probability_batch
from lavqa_sumo.risk.licom import (
    EgoPoses,
    GridSpec,
    expected_collision_map,
    lane_poses,
    latency_induced_collision_map,
)
from lavqa_sumo.risk.licp import TrackedObstacle
from lavqa_sumo.risk.prediction import predict_mixture
from lavqa_sumo.study import latency as latency_module
from lavqa_sumo.study.latency import LatencySpec, read_delay_file
from lavqa_sumo.study.records import fingerprint
from lavqa_sumo.study.sweep import SweepConfig, config_fingerprint, load_scenarios, sweep_config_from_file
from lavqa_sumo.study.tasks import iter_tasks
from lavqa_sumo.sweep import main as sweep_main
from lavqa_sumo.sweep import options_from_args, parser

REPO = Path(__file__).resolve().parents[1]
CONSOLE_HEADER = "trial,method,question,network_ms,response_ms,delay_ms"


def write_delays(path: Path, delays_ms, header: str = CONSOLE_HEADER) -> Path:
    """A delay file as the console writes it (``delays.csv``)."""
    lines = [header]
    for i, d in enumerate(delays_ms):
        lines.append(f"{i // 3},human_lavqa,{i % 3 + 1},{0.2 * d:g},{0.8 * d:g},{d:g}")
    path.write_text("\n".join(lines) + "\n")
    return path


# --- the model's draws ---------------------------------------------------------------------------------


@pytest.mark.parametrize("median_s, sigma", [(0.3, 0.25), (0.2, 0.5), (0.4, 1.0)])
def test_lognormal_draws_have_the_stated_median_and_spread_of_log_delay(median_s, sigma):
    model = LatencyModel("lognormal", median_s=median_s, sigma=sigma)
    n = 40_000
    draws = np.array([model.draw(np.random.default_rng(7)) for _ in range(3)])
    assert draws[0] == draws[1] == draws[2]  # seeded: the same generator state, the same delay
    rng = np.random.default_rng(2026)
    d = np.array([model.draw(rng) for _ in range(n)])
    assert (d > 0).all()
    log = np.log(d / median_s)
    # mean of log tau is log(median) within 4 standard errors; its sd is sigma within 4 standard errors
    assert abs(log.mean()) < 4 * sigma / math.sqrt(n)
    assert abs(log.std(ddof=1) - sigma) < 4 * sigma / math.sqrt(2 * n)
    # quantiles against scipy's lognormal (an independent formula) and against the draws
    oracle = stats.lognorm(s=sigma, scale=median_s)
    for q in (0.1, 0.5, 0.9):
        assert model.quantile(q) == pytest.approx(oracle.ppf(q), rel=1e-12)
        assert abs(np.mean(d <= model.quantile(q)) - q) < 4 * math.sqrt(q * (1 - q) / n)
    assert model.lavqa_tau_s == pytest.approx(median_s, rel=1e-12)
    assert LatencyModel("lognormal", median_s=median_s, sigma=sigma, lavqa_quantile=0.9).lavqa_tau_s == pytest.approx(
        oracle.ppf(0.9), rel=1e-12
    )


def test_empirical_draws_resample_the_values_and_fixed_draws_nothing():
    values = (0.12, 0.2, 0.2, 0.35, 0.9)
    model = LatencyModel("empirical", values_s=values)
    rng = np.random.default_rng(3)
    d = np.array([model.draw(rng) for _ in range(20_000)])
    assert set(d) <= set(values)
    for v in set(values):  # each row of the file equally likely (0.2 appears twice)
        share = values.count(v) / len(values)
        assert abs(np.mean(d == v) - share) < 4 * math.sqrt(share * (1 - share) / len(d))
    assert model.median_s == 0.2 and model.quantile(0.5) == 0.2 and model.quantile(0.9) == 0.9
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    assert LatencyModel.fixed(0.3).draw(rng) == 0.3 and rng.bit_generator.state == before
    taus, w = LatencyModel("lognormal", median_s=0.3, sigma=0.5).nodes(9)
    assert taus.shape == w.shape == (9,) and w.sum() == pytest.approx(1.0) and np.all(np.diff(taus) > 0)
    assert taus[4] == pytest.approx(0.3)  # the middle node is the median


# --- the delay file -------------------------------------------------------------------------------------


def test_a_delay_file_is_read_by_its_delay_ms_column(tmp_path):
    path = write_delays(tmp_path / "delays.csv", [250, 340, 210.5, 400])
    f = read_delay_file(path)
    assert f.values_ms == (250.0, 340.0, 210.5, 400.0) and f.median_ms == 295.0 and len(f.sha256) == 64
    spec = LatencySpec("empirical", file=str(path), lavqa_quantile=0.9)
    assert (spec.file_delays, spec.file_median_ms, spec.file_sha256) == (4, 295.0, f.sha256)
    model = spec.model(295.0)
    assert model is not None and model.kind == "empirical" and model.values_s == (0.25, 0.34, 0.2105, 0.4)
    assert model.lavqa_tau_s == 0.4 and spec.model(295.0) is model  # read once per process
    assert LatencySpec().model(300.0) is None  # fixed: the trial's own tau, as without a latency table


def test_a_changed_delay_file_fails_the_worker_not_silently(tmp_path, monkeypatch):
    path = write_delays(tmp_path / "delays.csv", [250, 340])
    spec = LatencySpec("empirical", file=str(path))
    write_delays(path, [250, 341])
    monkeypatch.setattr(latency_module, "_MODELS", {})  # a fresh worker process
    with pytest.raises(RuntimeError, match="changed since the sweep began"):
        spec.model(295.0)


# --- [sweep.latency] and the flags ----------------------------------------------------------------------


def test_toml_lognormal_medians_set_the_grid(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        '[sweep]\nscenarios = ["merge"]\n[sweep.latency]\nkind = "lognormal"\nsigma = 0.5\nmedian_ms = 250\n'
    )
    c = sweep_config_from_file(cfg)
    assert c.latency_ms == (250.0,) and c.latency.kind == "lognormal" and c.latency.sigma == 0.5
    assert c.latency.median_ms == ()  # resolved into the grid
    cfg.write_text('[sweep]\nlatency_ms = [100, 300]\n[sweep.latency]\nkind = "lognormal"\nsigma = 0.25\n')
    c = sweep_config_from_file(cfg)
    assert c.latency_ms == (100.0, 300.0) and c.latency.lavqa_quantile == 0.5
    cfg.write_text(
        '[sweep]\nlatency_ms = [100, 300]\n[sweep.latency]\nkind = "lognormal"\nsigma = 1\nmedian_ms = [100, 300]\n'
    )
    assert sweep_config_from_file(cfg).latency_ms == (100.0, 300.0)  # both, the same: fine
    # from Python the medians replace the default grid too
    c = SweepConfig(latency=LatencySpec("lognormal", median_ms=(150.0,), sigma=0.5))
    assert c.latency_ms == (150.0,) and c.latency == LatencySpec("lognormal", sigma=0.5)


def test_toml_empirical_reads_its_file_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "conf").mkdir()
    write_delays(tmp_path / "conf" / "delays.csv", [100, 200, 300, 500, 800])
    cfg = tmp_path / "conf" / "s.toml"
    cfg.write_text('[sweep]\n[sweep.latency]\nkind = "empirical"\nfile = "delays.csv"\nlavqa_quantile = 0.9\n')
    c = sweep_config_from_file(cfg)
    assert c.latency_ms == (300.0,) and c.latency.file_delays == 5 and c.latency.lavqa_quantile == 0.9
    assert Path(c.latency.file) == tmp_path / "conf" / "delays.csv"


def _options(*argv):
    return options_from_args(parser().parse_args(list(argv))).config


def test_flags_set_the_latency_and_override_the_file(tmp_path):
    c = _options("--latency-kind", "lognormal", "--latency-sigma", "0.5", "--lavqa-quantile", "0.9")
    assert c.latency == LatencySpec("lognormal", sigma=0.5, lavqa_quantile=0.9)
    assert c.latency_ms == (200.0, 300.0, 400.0)  # the paper study's grid: now medians
    path = write_delays(tmp_path / "delays.csv", [120, 180, 260])
    c = _options("--latency-kind", "empirical", "--latency-file", str(path))
    assert c.latency.kind == "empirical" and c.latency_ms == (180.0,)
    cfg = tmp_path / "s.toml"
    cfg.write_text('[sweep]\nlatency_ms = [300]\n[sweep.latency]\nkind = "lognormal"\nsigma = 0.5\n')
    c = _options("--config", str(cfg), "--latency-sigma", "0.25", "--latency-ms", "150", "250")
    assert c.latency.sigma == 0.25 and c.latency_ms == (150.0, 250.0)
    # another kind than the file's starts afresh (the file's sigma belongs to its lognormal)
    c = _options("--config", str(cfg), "--latency-kind", "empirical", "--latency-file", str(path))
    assert c.latency.kind == "empirical" and c.latency.sigma == 0 and c.latency_ms == (180.0,)
    c = _options("--config", str(cfg), "--latency-kind", "fixed")
    assert c.latency == LatencySpec() and c.latency_ms == (300.0,)


BAD = [
    (["--latency-kind", "gamma"], "argument --latency-kind: invalid choice: 'gamma'"),
    (["--latency-kind", "lognormal"], "--latency-sigma: must be in (0, 2] for kind lognormal, got 0"),
    (["--latency-kind", "lognormal", "--latency-sigma", "2.5"], "--latency-sigma: must be in (0, 2]"),
    (["--latency-sigma", "0.5"], "--latency-sigma: is for kind lognormal only (kind is fixed)"),
    (["--lavqa-quantile", "0.9"], "--lavqa-quantile: a fixed latency has no distribution"),
    (["--latency-kind", "lognormal", "--latency-sigma", "0.5", "--lavqa-quantile", "1"], "--lavqa-quantile: must be"),
    (["--latency-kind", "lognormal", "--latency-sigma", "0.5", "--latency-ms", "0"], "--latency-ms: a lognormal"),
    (["--latency-kind", "empirical"], "--latency-file: is required for kind empirical"),
    (["--latency-kind", "empirical", "--latency-file", "nope.csv"], "--latency-file: nope.csv: file not found"),
    (
        ["--latency-kind", "empirical", "--latency-file", "good.csv", "--latency-ms", "300"],
        "--latency-ms: an empirical",
    ),
    (["--latency-kind", "empirical", "--latency-file", "empty.csv"], "--latency-file: empty.csv: empty file"),
    (
        ["--latency-kind", "empirical", "--latency-file", "header.csv"],
        "header.csv: no delays (a header line and no rows)",
    ),
    (["--latency-kind", "empirical", "--latency-file", "nocol.csv"], "nocol.csv: line 1: no delay_ms column"),
    (["--latency-kind", "empirical", "--latency-file", "text.csv"], "text.csv: line 3: delay_ms: not a number: 'fast'"),
    (
        ["--latency-kind", "empirical", "--latency-file", "neg.csv"],
        "neg.csv: line 4: delay_ms: must be >= 0 ms, got -5",
    ),
    (["--latency-kind", "empirical", "--latency-file", "nan.csv"], "nan.csv: line 2: delay_ms: must be finite"),
    (["--latency-kind", "empirical", "--latency-file", "short.csv"], "short.csv: line 3: delay_ms: missing value"),
    (["--latency-kind", "empirical", "--latency-file", "latin1.csv"], "latin1.csv: not UTF-8 text"),
    (["--config", "both.toml"], "both.toml: sweep.latency.median_ms: [250] differs from sweep.latency_ms [300]"),
    (["--config", "emp.toml"], "emp.toml: sweep.latency_ms: cannot be combined with an empirical latency"),
    (["--config", "typo.toml"], "typo.toml: sweep.latency.sigmaa: unknown key"),
    (["--config", "kind.toml"], "kind.toml: sweep.latency.kind: must be one of fixed, lognormal, empirical"),
    (["--config", "badfile.toml"], "badfile.toml: sweep.latency.file: "),
    (["--config", "sigma.toml"], "sigma.toml: sweep.latency.sigma: expected a number, got 'wide'"),
    (
        ["--latency-kind", "lognormal", "--latency-sigma", "0.5", "--save-questions"],
        "--save-questions: the question images rerun each trial with a fixed tau",
    ),
]


@pytest.fixture
def bad_inputs(tmp_path):
    write_delays(tmp_path / "good.csv", [100, 200])
    (tmp_path / "empty.csv").write_text("")
    (tmp_path / "header.csv").write_text(CONSOLE_HEADER + "\n\n")
    (tmp_path / "nocol.csv").write_text("trial,delay\n0,100\n")
    (tmp_path / "text.csv").write_text("delay_ms\n100\nfast\n")
    (tmp_path / "neg.csv").write_text("trial,delay_ms\n0,100\n1,200\n2,-5\n")
    (tmp_path / "nan.csv").write_text("delay_ms\nnan\n")
    (tmp_path / "short.csv").write_text("trial,delay_ms\n0,100\n1\n")
    (tmp_path / "latin1.csv").write_bytes("delay_ms,note\n100,caf\xe9\n".encode("latin-1"))
    (tmp_path / "both.toml").write_text(
        '[sweep]\nlatency_ms = [300]\n[sweep.latency]\nkind = "lognormal"\nsigma = 0.5\nmedian_ms = 250\n'
    )
    (tmp_path / "emp.toml").write_text(
        '[sweep]\nlatency_ms = [300]\n[sweep.latency]\nkind = "empirical"\nfile = "good.csv"\n'
    )
    (tmp_path / "typo.toml").write_text('[sweep.latency]\nkind = "lognormal"\nsigmaa = 0.5\n')
    (tmp_path / "kind.toml").write_text('[sweep.latency]\nkind = "weibull"\n')
    (tmp_path / "badfile.toml").write_text('[sweep.latency]\nkind = "empirical"\nfile = "text.csv"\n')
    (tmp_path / "sigma.toml").write_text('[sweep.latency]\nkind = "lognormal"\nsigma = "wide"\n')
    return tmp_path


def _exit_code(run, argv) -> int:
    try:
        return run(argv)
    except SystemExit as exc:  # argparse's own errors (an unknown choice) exit through it, one line too
        return int(exc.code)


@pytest.mark.parametrize("args, expected", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_latency_input_is_one_line_exit_2_and_nothing_written(bad_inputs, args, expected, capsys, monkeypatch):
    monkeypatch.chdir(bad_inputs)
    out = bad_inputs / "out"
    assert _exit_code(sweep_main, [*args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
    assert not out.exists()


def test_bad_input_in_a_real_process_has_no_traceback(bad_inputs):
    proc = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.sweep", "--latency-kind", "empirical", "--latency-file", "neg.csv"],
        capture_output=True,
        text=True,
        cwd=bad_inputs,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "--latency-file: neg.csv: line 4: delay_ms: must be >= 0 ms, got -5" in proc.stderr


# --- tasks and the fingerprint --------------------------------------------------------------------------


def test_a_default_configs_fingerprint_is_unchanged_by_the_latency_table():
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.sweep import sweep_config_from_file

    cfg = sweep_config_from_file(paper_study_file())  # the default study (its kinematics from rest)
    scenarios = load_scenarios(cfg)
    fp = config_fingerprint(cfg, scenarios)
    assert not any(k.startswith("sweep.latency.") for k in fp)
    # the fingerprint as it was before the field: the same dict without it
    d = json.loads(json.dumps(dataclasses.asdict(cfg), default=str))
    del d["latency"], d["ssm"]  # both left out at their defaults (the SSM device only observes)
    d["operator"].pop("latency_placement")  # left out at "decision", as before it existed
    if not {"ttc", "ttc_lavqa"} & set(cfg.methods):
        del d["operator"]["ttc_threshold_s"]  # left out without a ttc method: it changes no row
    assert fp == fingerprint(d, scenarios, fp["package_version"])
    # ... and its sweep keys are those of the committed default study's config.json
    committed = json.loads((REPO / "results" / "config.json").read_text())["sweep"]
    run_only = {"workers", "out", "trial_timeout_s", "workers_used", "tasks", "executor", "dask_scheduler"}
    run_only |= {"resumed_tasks", "latency", "ssm"}
    committed["operator"].pop("latency_placement", None)
    old = fingerprint({k: v for k, v in committed.items() if k not in run_only}, scenarios, fp["package_version"])
    assert old == fp
    # a drawn latency is in it, by its settings (an empirical file by its contents, not its path)
    drawn = config_fingerprint(dataclasses.replace(cfg, latency=LatencySpec("lognormal", sigma=0.5)), scenarios)
    assert drawn["sweep.latency.sigma"] == 0.5 and drawn["sweep.latency.kind"] == "lognormal"


def test_tasks_carry_the_latency_small_and_only_when_drawn(tmp_path):
    path = write_delays(tmp_path / "delays.csv", list(np.linspace(50.0, 950.0, 5000)))
    emp = SweepConfig(
        scenarios=("merge",), methods=("lavqa",), trials=1, latency=LatencySpec("empirical", file=str(path))
    )
    (task,) = iter_tasks(emp, load_scenarios(emp))
    (fixed,) = iter_tasks(dataclasses.replace(emp, latency=LatencySpec(), latency_ms=(500.0,)), load_scenarios(emp))
    assert fixed.latency is None and fixed.trial_config.latency is None
    assert task.latency is not None and task.latency_ms == pytest.approx(500.0, abs=0.01)
    assert len(pickle.dumps(task)) - len(pickle.dumps(fixed)) < 1000  # the file's name and digest, not 5000 delays
    model = task.trial_config.latency
    assert model is not None and len(model.values_s) == 5000 and model.median_s == pytest.approx(0.5)


# --- on real SUMO ---------------------------------------------------------------------------------------


def _sweep(out: Path, *extra: str, scenario="right_turn", methods=("baseline", "lavqa"), trials="2") -> pd.DataFrame:
    argv = ["--scenario", scenario, "--methods", *methods, "--trials", trials, "--workers", "2"]
    assert sweep_main([*argv, "--out", str(out), "--quiet", "--no-figures", *extra]) == 0
    return pd.read_csv(out / "trials.csv", keep_default_na=False, na_values=[""])


def _delays(cell) -> list[float]:
    return [float(x) for x in str(cell).split(";")] if isinstance(cell, str) and cell else []


@pytest.mark.sumo
def test_a_lognormal_sweep_records_each_questions_drawn_delay_paired_across_methods(tmp_path, capsys):
    out = tmp_path / "ln"
    # the cadence trigger: many questions a trial, each with its own delay
    t = _sweep(
        out, "--latency-ms", "300", "--latency-kind", "lognormal", "--latency-sigma", "0.5", "--trigger", "cadence"
    )
    assert len(t) == 4 and (t["error"].isna()).all()
    every = []
    for _, r in t.iterrows():
        d = _delays(r["question_delays_ms"])
        assert len(d) == r["questions"] > 10  # one delay per question
        assert len(set(d)) == len(d)  # drawn: they differ from question to question
        every += d
        # the delays take effect: each logged question's answer comes its own delay (in 10 ms steps) later
        for q in json.loads(r["question_log"]):
            assert q["delay_ms"] in d
            assert q["effect_s"] - q["asked_s"] == pytest.approx(round(q["delay_ms"] / 10.0) / 100.0, abs=1e-9)
    log = np.log(np.array(every) / 300.0)  # median 300 ms, sigma 0.5, within 4 standard errors
    assert abs(log.mean()) < 4 * 0.5 / math.sqrt(len(log)) and abs(log.std() - 0.5) < 4 * 0.5 / math.sqrt(len(log) / 2)
    for _, g in t.groupby("trial"):  # paired: the same questions draw the same delays for both methods
        b, lv = (_delays(g.loc[g["method"] == m, "question_delays_ms"].iloc[0]) for m in ("baseline", "lavqa"))
        n = min(len(b), len(lv))
        assert n > 10 and b[:n] == lv[:n]  # question i draws the i-th delay of the trial's latency stream
    config = json.loads((out / "config.json").read_text())["sweep"]
    assert config["latency"]["kind"] == "lognormal" and config["latency"]["sigma"] == 0.5
    # the same command resumes; another sigma into the same folder is refused, saying what differs
    capsys.readouterr()
    _sweep(out, "--latency-ms", "300", "--latency-kind", "lognormal", "--latency-sigma", "0.5", "--trigger", "cadence")
    assert "resuming: 4 of 4 trial runs" in capsys.readouterr().err
    argv = ["--scenario", "right_turn", "--methods", "baseline", "lavqa", "--trials", "2", "--latency-ms", "300"]
    argv += ["--trigger", "cadence"]
    rc = sweep_main([*argv, "--latency-kind", "lognormal", "--latency-sigma", "0.25", "--out", str(out), "--quiet"])
    assert rc == 2 and "sweep.latency.sigma: 0.5 -> 0.25" in capsys.readouterr().err


@pytest.mark.sumo
def test_an_empirical_sweep_resamples_the_files_delays(tmp_path):
    delays = [150.0, 220.0, 310.0, 480.0, 700.0]
    write_delays(tmp_path / "delays.csv", delays)
    cfg = tmp_path / "study.toml"
    cfg.write_text('[sweep]\n[sweep.latency]\nkind = "empirical"\nfile = "delays.csv"\n')
    t = _sweep(
        tmp_path / "emp", "--config", str(cfg), "--trigger", "cadence", scenario="merge", methods=("proceed", "lavqa")
    )
    assert set(t["latency_ms"]) == {310.0}  # the grid: the file's median
    drawn = [d for cell in t.loc[t["method"] == "lavqa", "question_delays_ms"] for d in _delays(cell)]
    assert len(drawn) > 20 and set(drawn) <= set(delays) and len(set(drawn)) == len(delays)
    assert t.loc[t["method"] == "proceed", "question_delays_ms"].isna().all()  # no questions, no delays
    latency = json.loads((tmp_path / "emp" / "config.json").read_text())["sweep"]["latency"]
    assert latency["file_delays"] == 5 and latency["file_median_ms"] == 310.0
    assert latency["file_sha256"] == read_delay_file(tmp_path / "delays.csv").sha256


@pytest.mark.sumo
def test_a_fixed_sweep_is_the_committed_study_row_for_row(tmp_path):
    t = _sweep(tmp_path / "fixed", "--latency-ms", "200", scenario="merge", methods=("proceed", "baseline", "lavqa"))
    assert "question_delays_ms" not in t.columns
    committed = pd.read_csv(REPO / "results" / "trials.csv", keep_default_na=False, na_values=[""])
    ref = committed[(committed["scenario"] == "merge") & (committed["latency_ms"] == 200.0) & (committed["trial"] < 2)]
    ref = ref[ref["method"].isin(["proceed", "baseline", "lavqa"])].reset_index(drop=True)
    # the committed study has SUMO's SSM device on (the default): its 8 columns too, every column exact
    assert len([c for c in t.columns if c.startswith("ssm_")]) == 8
    assert list(t.columns) == list(ref.columns)
    # (ssm_foe: all empty in two trials reads as float NaN, the committed table's as text)
    t, ref = (
        f.assign(ssm_foe=f["ssm_foe"].astype(object).where(f["ssm_foe"].notna(), "").astype(str)) for f in (t, ref)
    )
    pd.testing.assert_frame_equal(t, ref, check_exact=True)


# --- the expected LICOM ---------------------------------------------------------------------------------


def _crossing():
    lanes = []
    for deg in (0.0, 30.0, 90.0):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        lanes.append((np.array([[-40 * c, -40 * s], [40 * c, 40 * s]]), 3.2))
    return lanes


OBSTACLE = TrackedObstacle(
    np.array([-8.0, 0.5, 0.0, 10.0, 0.0]), np.diag([0.3**2, 0.2**2, 0.03**2, 1.0, 0.01]), (4.6, 1.9)
)
"""An obstacle at 10 m/s along x: where it is at t + tau depends on tau, so the delay's spread matters."""
EGO = (4.5, 1.8)
GRID = GridSpec.centred(0.0, 0.0, 0.5, 80, 80)


def test_the_expected_licom_of_a_fixed_delay_is_the_licom():
    poses = lane_poses(_crossing(), GRID)
    for exact in (False, True):
        plain = latency_induced_collision_map([OBSTACLE], 0.4, poses, EGO, exact=exact)
        expected = expected_collision_map([OBSTACLE], LatencyModel.fixed(0.4), poses, EGO, exact=exact)
        assert np.array_equal(plain.values, expected.values, equal_nan=True) and expected.tau_s == 0.4
        assert np.nanmax(plain.values) > 0.9  # a scene with danger in it


def test_the_expected_licom_lies_between_its_nodes_and_converges():
    lat = LatencyModel("lognormal", median_s=0.4, sigma=0.5)
    poses = lane_poses(_crossing(), GRID)
    # per pose (cells of one pose each): between the least and the largest of the nodes' maps
    one = EgoPoses(GRID, poses.cell[np.unique(poses.cell, return_index=True)[1]], np.zeros(np.unique(poses.cell).size))
    e = expected_collision_map([OBSTACLE], lat, one, EGO, n_nodes=9)
    nodes = np.stack([latency_induced_collision_map([OBSTACLE], t, one, EGO).values for t in lat.nodes(9)[0]])
    road = ~np.isnan(e.values)
    assert np.all(e.values[road] >= nodes.min(axis=0)[road] - 1e-12)
    assert np.all(e.values[road] <= nodes.max(axis=0)[road] + 1e-12)
    assert np.nanmax(nodes.max(axis=0) - nodes.min(axis=0)) > 0.5  # the nodes do differ
    # a cell of several poses: at most the largest node's LICOM (the max over poses of a mean)
    e_all = expected_collision_map([OBSTACLE], lat, poses, EGO, n_nodes=9)
    maps = np.stack([latency_induced_collision_map([OBSTACLE], t, poses, EGO).values for t in lat.nodes(9)[0]])
    road = ~np.isnan(maps[0])  # the same road cells at every tau
    assert np.all(e_all.values[road] <= maps.max(axis=0)[road] + 1e-12)
    # ... and not the LICOM at the median delay: the spread of the delay changes the map
    at_median = latency_induced_collision_map([OBSTACLE], 0.4, poses, EGO).values
    assert np.nanmax(np.abs(e_all.values - at_median)) > 0.2
    # convergence in the number of nodes (measured here: 9 vs 101 nodes 0.034 at most per cell, 33 vs
    # 101 0.006; the default of 33 nodes is within 0.01 of 101)
    e101 = expected_collision_map([OBSTACLE], lat, poses, EGO, n_nodes=101)
    e33 = expected_collision_map([OBSTACLE], lat, poses, EGO)
    assert np.nanmax(np.abs(e_all.values - e101.values)) < 0.04
    assert np.nanmax(np.abs(e33.values - e101.values)) < 0.01
    assert np.nanmax(np.abs(e_all.values - e101.values)) > np.nanmax(np.abs(e33.values - e101.values))


def test_the_expected_licom_agrees_with_a_monte_carlo_over_drawn_delays():
    median_s, sigma = 0.4, 0.5
    lat = LatencyModel("lognormal", median_s=median_s, sigma=sigma)
    # poses along the obstacle's lane and across it, where the probability changes with tau
    xy = np.array([[-4.0, 0.5], [-2.0, 0.5], [0.0, 0.5], [-3.0, 1.5], [0.25, -0.25]])
    heading = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2])
    ix = np.floor((xy[:, 0] - GRID.x_min_m) / GRID.cell_m).astype(int)
    iy = np.floor((xy[:, 1] - GRID.y_min_m) / GRID.cell_m).astype(int)
    poses = EgoPoses(GRID, iy * GRID.nx + ix, heading)
    e = expected_collision_map([OBSTACLE], lat, poses, EGO, n_nodes=101, exact=True).values.ravel()[poses.cell]
    # Monte Carlo: delays drawn by numpy's own lognormal, the obstacle predicted to each, exact probability
    n = 20_000
    taus = np.random.default_rng(11).lognormal(math.log(median_s), sigma, n)
    mix = predict_mixture(OBSTACLE.mean5, OBSTACLE.cov5, (), taus)
    ego = np.stack([poses.x_m, poses.y_m, heading], axis=-1)
    p = collision_probability_batch(ego[:, None], EGO, mix.means[0][None], mix.covs[0][None], OBSTACLE.size)
    mc, se = p.mean(axis=1), p.std(axis=1) / math.sqrt(n)
    # within 4 SE + the 101 nodes' own error (measured: at most 0.0034 apart, SE 0.001-0.003)
    assert np.all(np.abs(e - mc) <= 4 * se + 0.005), (e, mc, se)
    assert np.all(np.ptp(p, axis=1) > 0.3)  # poses where the delay matters


# --- the jitter study's command -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--sigma", "-0.1"], "--sigma: must be in [0, 2] (0: the fixed tau), got -0.1"),
        (["--lavqa-quantiles", "0.5"], "--lavqa-quantiles: must be in [0.01, 0.99] and not 0.5"),
        (["--methods", "baseline"], "--methods: the study compares baseline and lavqa"),
        (["--", "--latency-kind", "lognormal", "--latency-sigma", "0.5"], "set by the study"),
        (["--", "--trials", "0"], "--trials: must be in [1, 1000000], got 0"),
        (["--", "--out", "elsewhere"], "--out: the study's folder comes before the --"),
    ],
)
def test_the_jitter_command_refuses_bad_input_in_one_line(tmp_path, argv, expected, capsys):
    from lavqa_sumo.jitter import main

    out = tmp_path / "jitter"
    assert main(["--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
    assert not out.exists()


@pytest.mark.sumo
def test_the_jitter_study_writes_its_table_figure_and_configuration(tmp_path):
    from lavqa_sumo.jitter import main

    out = tmp_path / "jitter"
    argv = ["--sigma", "0.5", "--out", str(out), "--", "--scenario", "right_turn", "--latency-ms", "300"]
    # (the cadence trigger: many questions, so the delays' spread shows in two trials)
    assert main([*argv, "--trials", "2", "--workers", "2", "--quiet", "--trigger", "cadence"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "collision_rate_vs_median_latency.png",
        "config.json",
        "expected_licom.png",
        "jitter.csv",
        "jitter.md",
        "sigma0.5",
        "sigma0.5_q0.9",
    ]
    table = pd.read_csv(out / "jitter.csv")
    assert list(table["method"]) == ["proceed", "baseline", "lavqa", "lavqa"] and (table["sigma"] == 0.5).all()
    assert list(table["lavqa_quantile"].iloc[2:]) == [0.5, 0.9]
    assert (table["trials"] == 2).all() and (table["ci_low"] <= table["collision_rate"]).all()
    lavqa = table[table["method"] == "lavqa"].set_index("lavqa_quantile")
    assert lavqa.loc[0.5, "lavqa_tau_ms"] == pytest.approx(300.0)
    assert lavqa.loc[0.9, "lavqa_tau_ms"] == pytest.approx(300.0 * math.exp(0.5 * stats.norm.ppf(0.9)))
    assert 0 <= lavqa.loc[0.9, "mcnemar_p"] <= 1 and 0 <= lavqa.loc[0.9, "mcnemar_p_vs_median"] <= 1
    assert table["brake_shift_s"].isna().all()  # no fixed cell to compare the brakes with
    base = table[table["method"] == "baseline"].iloc[0]
    assert base.delays > 20 and base.delay_p10_ms < 300 < base.delay_p90_ms
    config = json.loads((out / "config.json").read_text())
    assert config["sigmas"] == [0.5] and [c["folder"] for c in config["cells"]] == ["sigma0.5", "sigma0.5_q0.9"]
    assert config["sweep"]["trials"] == 2
    q9 = pd.read_csv(out / "sigma0.5_q0.9" / "trials.csv")
    assert set(q9["method"]) == {"lavqa"}  # the quantile variant: LAVQA alone, beside the median cell's baseline
    # the two LAVQA cells drew the same delays for the same trials (paired), their answers shifted apart
    median = pd.read_csv(out / "sigma0.5" / "trials.csv")
    for t in (0, 1):
        a = _delays(median[(median["method"] == "lavqa") & (median["trial"] == t)]["question_delays_ms"].iloc[0])
        b = _delays(q9[q9["trial"] == t]["question_delays_ms"].iloc[0])
        n = min(len(a), len(b))
        assert n > 10 and a[:n] == b[:n]
