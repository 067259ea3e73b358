"""Sweeps that survive crashed workers, kills and Ctrl-C, refuse mixed configurations, run on Dask, and
check every input before any simulation starts."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from conftest import FAULT_SWEEP, HANG_LIMIT_S, MERGE_SCENARIO, shared_once, sweep_argv
from fakes import work_or_die

from lavqa_sumo.study.executor import run_isolated
from lavqa_sumo.study.records import TrialRecords
from lavqa_sumo.sweep import main

SMALL = FAULT_SWEEP


def test_a_dying_worker_costs_only_its_item_and_is_replaced():
    items = [1, "segv", 2, "raise", 3, "exit", 4, 5, "unpicklable"]
    got = {}
    run_isolated(items, work_or_die, lambda i, r, e: got.__setitem__(i, (r, e)), workers=2)
    assert sorted(got) == list(range(len(items)))
    assert got[1] == (None, "worker died: SIGSEGV")
    assert got[5] == (None, "worker died: exit code 3")
    assert got[3] == (None, "ValueError: boom second line")  # one line, as text
    assert got[8][0] is None and got[8][1].startswith("the result could not be sent back")
    values = {i: r[0] for i, (r, e) in got.items() if e is None}
    assert values == {0: 2, 2: 4, 4: 6, 6: 8, 7: 10}
    assert all(r[1] != os.getpid() for r, e in got.values() if e is None)  # never in this process
    # one thread each, replacement workers too
    got = {}
    run_isolated(["threads", "segv", "threads"], work_or_die, lambda i, r, e: got.__setitem__(i, (r, e)), workers=1)
    assert got[0][0][0] == got[2][0][0] == "1" and got[0][0][1] != got[2][0][1]


def test_a_crashed_trial_is_recorded_and_the_sweep_goes_on(fault_reference, tmp_path, capsys, monkeypatch):
    clean = fault_reference  # the same sweep without the fault (3 trials, 2 workers), run once per test run
    monkeypatch.setenv("LAVQA_SUMO_FAULT", "right_turn:baseline:1")
    out = tmp_path / "crash"
    capsys.readouterr()
    assert main([*SMALL, "--trials", "3", "--workers", "2", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "1 of 6 trials failed; first: worker died: SIGSEGV" in err
    a = pd.read_csv(clean / "trials.csv", dtype=str, keep_default_na=False)
    b = pd.read_csv(out / "trials.csv", dtype=str, keep_default_na=False)
    bad = (b.method == "baseline") & (b.trial == "1")
    assert b.loc[bad, "error"].tolist() == ["worker died: SIGSEGV"]
    assert a[~bad].drop(columns="error").equals(b[~bad].drop(columns="error"))  # the others are untouched
    summary = pd.read_csv(out / "summary.csv")
    assert summary.loc[summary.method == "baseline", "failed"].tolist() == [1]


def _sweep_cmd(out, trials, workers=2):
    return [
        sys.executable,
        "-m",
        "lavqa_sumo.sweep",
        *SMALL,
        "--trials",
        str(trials),
        "--workers",
        str(workers),
        "--out",
        str(out),
    ]


def _wait_for_records(out, n, proc, timeout_s=120):
    path = out / "trials.jsonl"
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if path.is_file() and path.read_bytes().count(b"\n") >= n:
            return
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        time.sleep(0.05)
    raise AssertionError("no progress")


@pytest.fixture(scope="session")
def uninterrupted(tmp_path_factory):
    """The 12-trial sweep the interrupted ones must end identical to, run once per test run (shared by
    pytest-xdist's workers, :func:`conftest.shared_once`)."""

    def make(folder):
        subprocess.run(_sweep_cmd(folder / "out", 12), check=True, capture_output=True)

    return shared_once(tmp_path_factory, "uninterrupted", make) / "out"


def _same_results(a, b):
    for name in ("trials.csv", "summary.csv", "summary.md"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_kill_9_twice_and_resume_ends_identical(uninterrupted, tmp_path):
    out = tmp_path / "out"
    for stop_at in (5, 14):
        proc = subprocess.Popen(
            _sweep_cmd(out, 12), start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        _wait_for_records(out, stop_at, proc)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, at once
        proc.wait()
    with open(out / "trials.jsonl", "ab") as f:
        f.write(b'{"key": "right_turn|baseline|11|300", "rows": [{"scen')  # a line torn by the kill
    kept = len(TrialRecords(out).load())
    assert 14 <= kept < 24
    done = subprocess.run(_sweep_cmd(out, 12), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"resuming: {kept} of 24" in done.stderr
    _same_results(uninterrupted, out)
    keys = [json.loads(line)["key"] for line in (out / "trials.jsonl").read_text().splitlines()]
    assert len(keys) == len(set(keys)) == 24  # nothing lost, nothing run twice


def _start_as_a_foreground_job(cmd):
    """Start ``cmd`` with Ctrl-C (SIGINT) at its default, as a terminal's shell starts the job it runs in the
    foreground, whatever this test process inherited: a process started as a background job of a
    non-interactive shell (``pytest ... &``, a CI step or a load test sent to the background) has SIGINT
    ignored, its children inherit that, and Python keeps an inherited SIG_IGN (it installs the handler that
    raises KeyboardInterrupt only over SIG_DFL), so the sweep would rightly ignore the Ctrl-C and run to
    its end. A handler caught here is reset to SIG_DFL in the child by exec."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return subprocess.Popen(
            cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
    finally:
        signal.signal(signal.SIGINT, old)


def test_ctrl_c_keeps_what_is_done_and_says_how_to_resume(uninterrupted, tmp_path):
    out = tmp_path / "out"
    proc = _start_as_a_foreground_job(_sweep_cmd(out, 12))
    _wait_for_records(out, 6, proc)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in err.strip().splitlines()[-1]
    partial = pd.read_csv(out / "trials.csv")
    assert 6 <= len(partial) < 24 and (out / "summary.csv").is_file()
    assert len(partial) == len(TrialRecords(out).load())
    done = subprocess.run(_sweep_cmd(out, 12), capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    _same_results(uninterrupted, out)


def test_another_configuration_into_the_same_out_is_refused(uninterrupted, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([*SMALL, "--trials", "2", "--workers", "1", "--out", str(out)]) == 0
    before = (out / "trials.jsonl").read_bytes()
    capsys.readouterr()
    assert main([*SMALL, "--trials", "2", "--workers", "1", "--lambda", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sweep.operator.risk_threshold: 0.3 -> 0.5" in err[0] and "--fresh" in err[0]
    assert (out / "trials.jsonl").read_bytes() == before  # nothing lost
    assert main([*SMALL, "--trials", "2", "--workers", "1", "--lambda", "0.5", "--out", str(out), "--fresh"]) == 0
    assert len(TrialRecords(out).load()) == 4
    # how it runs is not part of the configuration: more workers resume the same sweep
    assert main([*SMALL, "--trials", "2", "--workers", "2", "--lambda", "0.5", "--out", str(out)]) == 0


def test_dask_local_cluster_gives_the_process_pool_numbers(uninterrupted, tmp_path):
    out = tmp_path / "dask"
    assert main([*SMALL, "--trials", "12", "--workers", "2", "--executor", "dask", "--out", str(out)]) == 0
    _same_results(uninterrupted, out)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["sweep"]["executor"] == "dask"


def test_dask_scheduler_flag_rejects_a_contradiction(tmp_path, capsys):
    assert (
        main(
            [
                *SMALL,
                "--trials",
                "1",
                "--dask-scheduler",
                "tcp://127.0.0.1:1",
                "--executor",
                "processes",
                "--out",
                str(tmp_path / "o"),
            ]
        )
        == 2
    )
    assert "--dask-scheduler" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# --- every input is checked before any simulation starts: one line, exit 2, nothing written -------------


@pytest.fixture
def own(scenario_dir):
    (scenario_dir / "s.toml").write_text(MERGE_SCENARIO)
    return scenario_dir


def _bad_run(own, capsys, *extra):
    out = own / "out"
    rc = main(sweep_argv(own / "s.toml", out, *extra, latency_ms="300"))
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert not out.exists()  # nothing started, nothing written
    return err[0]


def test_a_truncated_network_that_sumo_refuses_is_caught_up_front(own, capsys):
    from lavqa_sumo.sim.netbuild import sumo_binary

    net = own / "merge.net.xml"
    text = net.read_text()
    net.write_text(text[: len(text) // 2])
    sumo = subprocess.run([sumo_binary("sumo"), "-n", str(net), "--end", "1"], capture_output=True, text=True)
    assert sumo.returncode != 0  # SUMO cannot run it (libsumo may take its process down with it)
    msg = _bad_run(own, capsys)
    assert "merge.net.xml: line" in msg and "malformed XML (network file)" in msg


def test_a_route_file_with_an_edge_not_in_the_network(own, capsys):
    rou = own / "merge.rou.xml"
    rou.write_text(
        rou.read_text().replace(
            '<route id="obstacle" edges="EW"/>', '<route id="obstacle" edges="EW"/>\n    <route id="spare" edges="XY"/>'
        )
    )
    msg = _bad_run(own, capsys)
    assert "merge.rou.xml: route 'spare': edge 'XY' is not in network merge.net.xml" in msg


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("[maneuver]", "[maneuver]\nspeed = 3", "maneuver.speed: unknown key"),
        ('name = "my_merge"\n', "", "name: required key is missing"),
        ("speed_mps = [11.0, 15.0]", "speed_mps = [11.0, -15.0]", "obstacle.speed_mps"),
    ],
)
def test_a_scenario_file_with_a_bad_key_or_value(own, capsys, old, new, expected):
    (own / "s.toml").write_text(MERGE_SCENARIO.replace(old, new))
    msg = _bad_run(own, capsys)
    assert "s.toml" in msg and expected in msg


def test_ego_and_obstacle_routes_that_never_meet(own, capsys):
    net = own / "merge.net.xml"
    net.write_text(net.read_text().replace('shape="400.00,1.60 0.00,1.60"', 'shape="400.00,501.60 0.00,501.60"'))
    msg = _bad_run(own, capsys)
    assert "never comes within 30 m of the ego's" in msg and "503 m apart" in msg


def test_an_empty_latency_grid(own, capsys):
    cfg = own / "study.toml"
    cfg.write_text("[sweep]\nlatency_ms = []\n")
    msg = _bad_run(own, capsys, "--config", str(cfg))
    assert "study.toml" in msg and "latency_ms: must not be empty" in msg


def test_an_existing_dask_scheduler_one_thread_per_worker(uninterrupted, tmp_path, capsys):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        out = tmp_path / "cluster"
        assert main([*SMALL, "--trials", "12", "--dask-scheduler", cluster.scheduler_address, "--out", str(out)]) == 0
        _same_results(uninterrupted, out)
    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None, silence_logs=40
    ) as cluster:
        capsys.readouterr()
        assert (
            main(
                [
                    *SMALL,
                    "--trials",
                    "1",
                    "--dask-scheduler",
                    cluster.scheduler_address,
                    "--out",
                    str(tmp_path / "threaded"),
                ]
            )
            == 2
        )
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--nthreads 1" in err[0]


def test_a_sumo_exception_comes_back_as_an_error_record_with_sumos_message(scenario_dir):
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.study.tasks import Task, run_task

    (scenario_dir / "s.toml").write_text(MERGE_SCENARIO)
    sc = load_scenario(scenario_dir / "s.toml")
    rou = scenario_dir / "merge.rou.xml"  # broken after the checks, as if edited during a sweep
    rou.write_text(rou.read_text().replace('edges="EW"', 'edges="EW QQ"'))
    got = []
    run_isolated([Task(sc, "proceed", 300.0, 0, 7, True, 0.01)], run_task, lambda i, r, e: got.append((r, e)))
    ((rows, error),) = got
    assert error is None and len(rows) == 1  # a plain record crossed the process boundary, not libsumo's exception
    assert rows[0]["error"].startswith("SimulationError: SUMO: The edge 'QQ' within the route 'obstacle' is not known")


def test_an_edited_input_file_counts_as_another_configuration(own, capsys):
    args = sweep_argv(own / "s.toml", own / "out", "--no-figures", latency_ms="300")
    assert main(args) == 0
    with open(own / "merge.rou.xml", "a") as f:
        f.write("<!-- edited -->\n")
    capsys.readouterr()
    assert main(args) == 2
    assert "scenario.my_merge.routes changed (file contents)" in capsys.readouterr().err


def test_a_hung_trial_is_killed_at_its_time_limit_and_the_sweep_goes_on(warm_kernels, tmp_path, capsys, monkeypatch):
    # the fault hook makes one trial's worker hang (as a SUMO stuck in a step would)
    monkeypatch.setenv("LAVQA_SUMO_FAULT", "hang:right_turn:baseline:1")
    out = tmp_path / "hang"
    capsys.readouterr()
    argv = [*SMALL, "--trials", "3", "--workers", "2", "--out", str(out), "--trial-timeout-s", f"{HANG_LIMIT_S:g}"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"1 of 6 trials failed; first: timed out after {HANG_LIMIT_S:g} s (worker killed)" in err
    b = pd.read_csv(out / "trials.csv", dtype=str, keep_default_na=False)
    bad = (b.method == "baseline") & (b.trial == "1")
    assert b.loc[bad, "error"].tolist() == [f"timed out after {HANG_LIMIT_S:g} s (worker killed)"]
    assert (b.loc[~bad, "error"] == "").all() and len(b) == 6  # the others ran, on a fresh worker too
    # the limit is how the sweep runs, not what it computes: a rerun without the fault resumes in place
    monkeypatch.delenv("LAVQA_SUMO_FAULT")
    assert main([*SMALL, "--trials", "3", "--workers", "2", "--out", str(out)]) == 1  # the failure is kept
    assert "another configuration" not in capsys.readouterr().err


def test_the_trial_time_limit_is_checked(tmp_path, capsys):
    assert main([*SMALL, "--trials", "1", "--out", str(tmp_path / "o"), "--trial-timeout-s", "0"]) == 2
    assert "--trial-timeout-s: must be in (0, 86400] s, got 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_refused_cluster_leaves_the_output_folder_as_it_was(tmp_path, capsys, monkeypatch):
    from lavqa_sumo.study import executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", "1s")
    out = tmp_path / "kept"
    assert main([*SMALL, "--trials", "1", "--workers", "1", "--out", str(out), "--no-figures"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    nobody = "tcp://127.0.0.1:9"  # nothing listens there
    # a resume and a fresh run alike: nothing already written is lost, nothing new is written
    for extra in ([], ["--fresh"]):
        assert main([*SMALL, "--trials", "2", "--out", str(out), "--dask-scheduler", nobody, *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "127.0.0.1:9" in err
        assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main([*SMALL, "--trials", "1", "--out", str(tmp_path / "new"), "--dask-scheduler", nobody]) == 2
    assert not (tmp_path / "new").exists()
