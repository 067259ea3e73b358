"""Shared fixtures. Tests that claim SUMO behaviour run real SUMO (libsumo and the eclipse-sumo binaries)."""

from __future__ import annotations

import shutil

import pytest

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


SUMO_FILES = {
    "test_sumo_trials.py",
    "test_sumo_risk.py",
    "test_sumo_operator.py",
    "test_sweep.py",
    "test_robust_sweeps.py",
    "test_networks.py",
}
"""Test files that run SUMO throughout (sweeps, netconvert, libsumo trials)."""


def pytest_collection_modifyitems(config, items):
    """The ``sumo`` marker: every test of :data:`SUMO_FILES` and every test that uses the real simulator
    (the ``simulator`` fixture, directly or through another fixture). ``pytest -m "not sumo"`` runs the
    SUMO-free unit tests alone."""
    for item in items:
        if item.path.name in SUMO_FILES or "simulator" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.sumo)
