"""The built-in scenarios' generated files: their networks, built from the plain XML by ``netconvert``, and
each one's demo route file and ``.sumocfg`` (``python -m lavqa_sumo.build`` writes or checks them)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from lavqa_sumo.core.resources import BUILTIN_SCENARIOS
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.scenario.sumo_files import demo_routes_text, sumocfg_text
from lavqa_sumo.sim.netbuild import build_network

__all__ = ["network_outputs", "scenario_outputs"]


def network_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every built network."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in BUILTIN_SCENARIOS:
            built = Path(tmp) / f"{name}.net.xml"
            build_network(root / "networks", name, built)
            out.append((root / "networks" / f"{name}.net.xml", built.read_text()))
    return out


def scenario_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every demo route file and ``.sumocfg`` (the scenarios are checked against the networks)."""
    out = []
    for name in BUILTIN_SCENARIOS:
        scenario = load_scenario(root / "experiments" / f"{name}.toml")
        demo = root / "routes" / f"{name}.demo.rou.xml"
        out.append((demo, demo_routes_text(scenario)))
        out.append((root / "experiments" / f"{name}.sumocfg", sumocfg_text(scenario, root / "experiments", demo)))
    return out
