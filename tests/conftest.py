"""Shared fixtures. Tests that claim SUMO behaviour run real SUMO (libsumo and the eclipse-sumo binaries)."""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import pytest
from filelock import FileLock

from lavqa_sumo.core.resources import data_root
from lavqa_sumo.scenario.load import BUILTIN_SCENARIOS, load_scenario


@pytest.fixture(scope="session")
def root():
    return data_root()


@pytest.fixture(scope="session")
def simulator():
    from lavqa_sumo.sim.sumo import process_simulator

    return process_simulator()


@pytest.fixture(scope="session")
def scenarios():
    return {name: load_scenario(name) for name in BUILTIN_SCENARIOS}


def former_perception(scenario):
    """``scenario`` with the perception before issue 36's criterion: the code's defaults (observations
    0.3 m / 0.05 rad / 0.3 m/s, process noise 1.0 / 0.5, the lane mixture), where the paper scenarios'
    TOMLs set the criterion's reading."""
    import dataclasses

    from lavqa_sumo.risk.prediction import PredictionSpec
    from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec

    spec = dataclasses.replace(
        scenario.spec, perception=PerceptionSpec(), tracking=TrackingSpec(), prediction=PredictionSpec()
    )
    return dataclasses.replace(scenario, spec=spec)


MERGE_SCENARIO = """
name = "my_merge"
network = "merge.net.xml"
routes = "merge.rou.xml"
[ego]
depart_pos_m = [8.0, 12.0]
depart_speed_mps = [16.0, 16.67]
[obstacle]
depart_pos_m = [95.0, 155.0]
speed_mps = [11.0, 15.0]
[maneuver]
kind = "lane_change"
edge = "WE"
pos_m = 100.0
"""
"""A user's own scenario file: the merge scenario's network and routes, next to it in a folder."""


@pytest.fixture
def scenario_dir(tmp_path, root):
    """A folder with copies of the merge network and routes (for scenario files of one's own)."""
    shutil.copy(root / "networks" / "merge.net.xml", tmp_path)
    shutil.copy(root / "routes" / "merge.rou.xml", tmp_path)
    return tmp_path


def sweep_argv(scenario, out, *extra, latency_ms="200", trials="1", methods=("proceed",)) -> list[str]:
    """The command line of a small sweep: one worker, quiet, the given scenario and output folder."""
    return [
        *("--scenario", str(scenario), "--latency-ms", latency_ms, "--trials", trials, "--methods", *methods),
        *("--workers", "1", "--out", str(out), "--quiet", *extra),
    ]


FAULT_SWEEP = [
    *("--scenario", "right_turn", "--latency-ms", "300", "--methods", "proceed", "baseline"),
    *("--seed", "21", "--no-figures", "--quiet"),
]
"""The small sweep the fault tests run (crashes, hangs, resumes, on worker processes and Dask): its trial 1
of ``baseline`` is the one their faults hit."""

HANG_LIMIT_S = 30.0
"""The time limit the hang tests give each trial of :data:`FAULT_SWEEP` (``--trial-timeout-s``), which the
hung one runs into and every other must finish within. It was 8 s, and a trial that was not hung once
took longer: a fresh worker's first trial (the process's imports, SUMO's start, the kernels loaded from
numba's cache) on 2 cores beside about seven other busy processes (``.ci/run`` of 2026-12-25, beside a
regime run and two sweeps). 30 s leaves a margin of about 4x over that load; the hung trial then costs
each test 30 s, not 8."""


def shared_once(tmp_path_factory, name: str, make) -> Path:
    """The folder ``name``, made by ``make(folder)`` once per test run and shared by every test that asks
    for it, in this process and in pytest-xdist's other workers (the first one to ask makes it under a file
    lock, the others wait and reuse it). Made beside the workers' own temporary folders, in this run's
    folder; a failed ``make`` leaves no folder behind, so the next test to ask tries again (and fails the
    same way). The tests only read it."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the run's folder, above popen-gw0, popen-gw1, ...
    folder = base / "shared" / name
    folder.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(f"{folder}.lock"):
        if not (folder.parent / f"{name}.done").is_file():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir()
            try:
                make(folder)
            except BaseException:
                shutil.rmtree(folder, ignore_errors=True)
                raise
            (folder.parent / f"{name}.done").touch()
    return folder


def run_main_once(tmp_path_factory, name: str, argv: list[str]) -> tuple[int, Path]:
    """``lavqa_sumo.sweep.main(argv + ["--out", out])`` once per test run (:func:`shared_once`): its exit
    code and ``out``."""

    def make(folder: Path) -> None:
        from lavqa_sumo.sweep import main

        rc = main([*argv, "--out", str(folder / "out")])
        (folder / "rc.json").write_text(json.dumps(rc))

    folder = shared_once(tmp_path_factory, name, make)
    return json.loads((folder / "rc.json").read_text()), folder / "out"


@pytest.fixture(scope="session")
def fault_reference(tmp_path_factory) -> Path:
    """:data:`FAULT_SWEEP` with 3 trials on 2 worker processes and no fault: the numbers the fault tests
    compare theirs with (test_robust_sweeps.py, test_dask_faults.py), run once per test run."""
    rc, out = run_main_once(tmp_path_factory, "fault_reference", [*FAULT_SWEEP, "--trials", "3", "--workers", "2"])
    assert rc == 0
    return out


SUMO_FILES = {
    "test_sumo_trials.py",
    "test_sumo_risk.py",
    "test_sumo_operator.py",
    "test_sweep.py",
    "test_robust_sweeps.py",
    "test_networks.py",
    "test_sumo_obstacle.py",
}
"""Test files that run SUMO throughout (sweeps, netconvert, libsumo trials)."""

SUMO_FIXTURES = {"simulator", "fault_reference", "uninterrupted", "real_sweep"}
"""Fixtures that run SUMO: the real simulator, and real sweeps shared by several tests."""


DURATIONS = Path(__file__).with_name("durations.txt")
"""How long the slower tests take (seconds, as ``pytest --durations`` prints them: setup and call), for
running the slowest first. Regenerate it (one process, an idle machine) with ``python -m pytest
--durations=0 -q | grep -E '^[0-9.]+s (setup|call)' | awk '$1+0 >= 0.5' > tests/durations.txt``; a
test missing from it counts as quick."""


def _durations() -> dict[str, float]:
    cost: dict[str, float] = {}
    if DURATIONS.is_file():
        for line in DURATIONS.read_text().splitlines():
            m = re.match(r"\s*([\d.]+)s\s+(?:setup|call|teardown)\s+(\S.*?)\s*$", line)
            if m:
                cost[m[2]] = cost.get(m[2], 0.0) + float(m[1])
    return cost


def _module_fixture(item) -> bool:
    """Whether ``item`` uses a module- or class-scoped fixture (made once per module, if its tests are
    run by one process)."""
    info = getattr(item, "_fixtureinfo", None)
    defs = info.name2fixturedefs.values() if info is not None else ()
    return any(d.scope in ("module", "class") for ds in defs for d in ds)


KERNELS_READY_ENV = "LAVQA_TESTS_KERNELS_READY"
"""Set by ``.ci/run``: a file that appears once ``tests/compile_kernels.py``, run beside the test
processes' start-up (their imports and collection), has finished."""
KERNELS_WAIT_S = 900.0


@pytest.fixture(scope="session", autouse=True)
def _kernels_compiled():
    """Before a process's first test: wait for the numba kernels ``.ci/run`` compiles beside the test
    processes' start (:data:`KERNELS_READY_ENV`), so that no test compiles them again. The kernels are
    compiled lazily, at their first call, so importing and collecting the tests never does; every test
    (and every process it starts) runs after this wait. Without the variable there is nothing to wait
    for."""
    ready = os.environ.get(KERNELS_READY_ENV)
    if not ready:
        return
    deadline = time.monotonic() + KERNELS_WAIT_S
    while not os.path.exists(ready):
        if time.monotonic() > deadline:
            pytest.fail(f"{KERNELS_READY_ENV}: {ready} did not appear in {KERNELS_WAIT_S:.0f} s", pytrace=False)
        time.sleep(0.1)


def pytest_collection_modifyitems(config, items):
    """The ``sumo`` marker: every test of :data:`SUMO_FILES` and every test that uses a fixture of
    :data:`SUMO_FIXTURES` (directly or through another fixture). ``pytest -m "not sumo"`` runs the
    SUMO-free unit tests alone.

    For running in parallel processes (pytest-xdist, ``--dist loadgroup``): the tests of a module that
    use a module-scoped fixture are one group (one process runs them, one after the other: the fixture is
    made once); then the groups and the other tests, slowest first (:data:`DURATIONS`), so that the
    processes finish together. The order is the same in every process, and a group's tests keep theirs."""
    for item in items:
        if item.path.name in SUMO_FILES or SUMO_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.sumo)
    units: dict[str, list] = {}
    for item in items:
        if _module_fixture(item):
            name = item.path.stem
            item.add_marker(pytest.mark.xdist_group(name))
            units.setdefault(f"group {name}", []).append(item)
        else:
            units[item.nodeid] = [item]
    cost = _durations()
    ordered = sorted(units.values(), key=lambda unit: -sum(cost.get(i.nodeid, 0.0) for i in unit))

    # the browser tests first: their console runs in real time and mostly waits, so its process (one more
    # than the CPUs, .ci/run) overlaps them with the SUMO tests' sweeps; then the SUMO tests, then the
    # SUMO-free unit tests. Beside the sweeps the console used to fall behind real time and catch up in a
    # burst, which brought the simulation to an answer's effect time before the answer (two fresh-clone
    # runs, docs/performance.md); its pacer now never catches up in a burst (console.runner.Pacer)
    def phase(unit) -> int:
        if unit[0].path.name == "test_console_browser.py":
            return 0
        return 1 if any(item.get_closest_marker("sumo") for item in unit) else 2

    ordered.sort(key=phase)
    items[:] = [item for unit in ordered for item in unit]


@pytest.fixture(scope="session")
def warm_kernels(simulator):
    """One operator trial of the fault sweep's scenario in this process, so the compiled kernels (numba,
    ``cache=True``) are on disk before a test times trials in fresh worker processes: in a fresh clone a
    worker's first trial would otherwise compile them, seconds of CPU inside the trial's time limit, the
    more on a loaded machine (the time-limit tests' limits are for trials, not for compiling)."""
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    scenario = load_scenario("right_turn")
    run_trial(simulator, scenario, TrialConfig("baseline", 300.0, 0, trial_seed(21, scenario.name, 0)))


@pytest.fixture(scope="session")
def warm_console(warm_kernels):
    """The console's own warm-up (a LAVQA trial with a LICOM) in this process, after :func:`warm_kernels`:
    in a fresh clone the console's simulation process would otherwise compile the LICOM's and LAVQA's
    kernels before its first question, beside the other tests' compiling, beyond the page's 40 s wait."""
    from lavqa_sumo.console.runner import _warm_up

    _warm_up(load_scenario("right_turn"))
