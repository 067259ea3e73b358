"""Shared fixtures. Tests that claim SUMO behaviour run real SUMO (libsumo and the eclipse-sumo binaries)."""

from __future__ import annotations

import pytest

from lavqa_sumo.scenario import BUILTIN_SCENARIOS, load_scenario, repo_root


@pytest.fixture(scope="session")
def root():
    return repo_root()


@pytest.fixture(scope="session")
def simulator():
    from lavqa_sumo.sumo_backend import SumoSimulator

    return SumoSimulator()


@pytest.fixture(scope="session")
def scenarios():
    return {name: load_scenario(name) for name in BUILTIN_SCENARIOS}
