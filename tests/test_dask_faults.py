"""Faults on Dask: a trial that kills every worker that runs it fails alone, after Dask's retries, and
the sweep goes on; a hung trial is stopped at its time limit and its worker restarted. Real
``LocalCluster`` workers, real SUMO, the fault hook of :mod:`lavqa_sumo.study.tasks`."""

import pandas as pd
import pytest
from conftest import FAULT_SWEEP, HANG_LIMIT_S

from lavqa_sumo.study.executor import (
    LOST_WORKER_KEY,
    RESTART_TIMEOUT_S,
    STARTED_TOPIC,
    run_dask,
    start_local_cluster,
)
from lavqa_sumo.study.sweep import SweepConfig, load_scenarios
from lavqa_sumo.study.tasks import FAULT_ENV, build_tasks, run_task, task_key_of
from lavqa_sumo.sweep import main

pytestmark = pytest.mark.sumo

SMALL = [*FAULT_SWEEP, "--trials", "3", "--workers", "2"]
"""6 trial runs; trial 1 of ``baseline`` is the one the faults hit (as in test_robust_sweeps.py)."""

FAULTY = ("baseline", "1")


def _read(out):
    return pd.read_csv(out / "trials.csv", dtype=str, keep_default_na=False)


def test_a_trial_that_keeps_killing_its_dask_worker_fails_alone_and_the_sweep_goes_on(
    fault_reference, tmp_path, capsys, monkeypatch
):
    import dask

    clean = fault_reference  # SMALL on worker processes, no fault: the reference (run once per test run)
    monkeypatch.setenv(FAULT_ENV, "right_turn:baseline:1")  # the LocalCluster's workers inherit it
    out = tmp_path / "dask"
    capsys.readouterr()
    assert main([*SMALL, "--executor", "dask", "--out", str(out)]) == 1  # documented: 1 if some trials failed
    tries = dask.config.get("distributed.scheduler.allowed-failures") + 1  # Dask's retries, then it gives up
    reason = f"worker died: KilledWorker: {tries} workers died while running it"
    assert f"1 of 6 trials failed; first: {reason}" in capsys.readouterr().err
    a, b = _read(clean), _read(out)
    bad = (b.method == FAULTY[0]) & (b.trial == FAULTY[1])
    assert b.loc[bad, "error"].tolist() == [reason]  # no worker address: the record is deterministic
    assert (b.loc[~bad, "error"] == "").all() and len(b) == 6  # every other trial completed...
    assert a[~bad].drop(columns="error").equals(b[~bad].drop(columns="error"))  # ...with the usual numbers
    summary = pd.read_csv(out / "summary.csv")
    assert summary.set_index("method").loc[["proceed", "baseline"], "failed"].tolist() == [0, 1]
    assert summary.set_index("method").loc[["proceed", "baseline"], "trials"].tolist() == [3, 2]
    for name in ("summary.md", "collision_rate_vs_latency.png", "config.json"):
        assert (out / name).is_file(), name


def test_a_hung_trial_on_dask_is_stopped_at_its_time_limit_and_its_worker_restarted(warm_kernels, monkeypatch):
    import dask
    from dask.utils import parse_timedelta
    from distributed import Client

    monkeypatch.setenv(FAULT_ENV, "hang:right_turn:baseline:1")
    config = SweepConfig(
        scenarios=("right_turn",), latency_ms=(300.0,), methods=("proceed", "baseline"), trials=3, seed=21
    )
    tasks = build_tasks(config, load_scenarios(config))
    hung = next(i for i, t in enumerate(tasks) if (t.method, str(t.trial)) == FAULTY)
    got: dict[int, tuple] = {}
    cluster = start_local_cluster(2, timeout_s=HANG_LIMIT_S)  # the sweep's own: its workers preload the trial's modules
    with cluster, Client(cluster) as client:
        before = set(client.scheduler_info()["workers"])
        run_dask(
            tasks,
            run_task,
            lambda i, rows, error: got.__setitem__(i, (rows, error, dask.config.get(LOST_WORKER_KEY))),
            scheduler=cluster.scheduler_address,
            keys=[f"lavqa-trial-{task_key_of(t)}" for t in tasks],
            timeout_s=HANG_LIMIT_S,
        )
        client.wait_for_workers(2, timeout=30)
        after = set(client.scheduler_info()["workers"])
        starts = [msg["key"] for _, msg in client.get_events(STARTED_TOPIC)]
    assert sorted(got) == list(range(len(tasks)))  # each item reported exactly once
    # while it ran, a worker that left had RESTART_TIMEOUT_S to come back before its nanny was closed
    assert {parse_timedelta(lost) for *_, lost in got.values()} == {RESTART_TIMEOUT_S}
    assert parse_timedelta(dask.config.get(LOST_WORKER_KEY)) < RESTART_TIMEOUT_S  # Dask's default again
    got = {i: (rows, error) for i, (rows, error, _) in got.items()}
    assert got[hung] == (None, f"timed out after {HANG_LIMIT_S:g} s (worker killed)")
    for i, (rows, error) in got.items():
        if i != hung:
            assert error is None and [r["error"] for r in rows] == [""], (i, rows, error)
    assert len(before - after) == 1 and len(after) == 2  # the hung worker was replaced by a fresh one
    # every trial started once: the hung one was not run again on another worker (nor its neighbours)
    assert sorted(starts) == sorted(f"lavqa-trial-{task_key_of(t)}" for t in tasks)


@pytest.mark.sumo
def test_a_hung_trial_on_dask_is_killed_at_the_sweeps_time_limit(warm_kernels, tmp_path, capsys, monkeypatch):
    """Through the sweep's command line: ``--trial-timeout-s`` on Dask records the hung trial as timed
    out and the rest complete."""
    monkeypatch.setenv(FAULT_ENV, "hang:right_turn:baseline:1")
    out = tmp_path / "hang"
    assert main([*SMALL, "--executor", "dask", "--out", str(out), "--trial-timeout-s", f"{HANG_LIMIT_S:g}"]) == 1
    assert f"1 of 6 trials failed; first: timed out after {HANG_LIMIT_S:g} s (worker killed)" in capsys.readouterr().err
    b = _read(out)
    bad = (b.method == "baseline") & (b.trial == "1")
    assert b.loc[bad, "error"].tolist() == [f"timed out after {HANG_LIMIT_S:g} s (worker killed)"]
    assert (b.loc[~bad, "error"] == "").all() and len(b) == 6
