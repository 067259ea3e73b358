"""Rebuild the built-in networks from their plain XML and write each scenario's ``.sumocfg``.

``python -m lavqa_sumo.build`` regenerates ``networks/*.net.xml`` with the ``netconvert`` of the
``eclipse-sumo`` wheel and ``experiments/<scenario>.sumocfg`` (with ``routes/<scenario>.demo.rou.xml``,
one ego and one obstacle at the middle of the scenario's start ranges) so ``sumo-gui -c`` opens each
scenario. ``--check`` only compares and exits 1 if anything is out of date (the tests do the same).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, data_root
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.scenario.sumo_files import demo_routes_text, sumocfg_text
from lavqa_sumo.sim.netbuild import build_network, is_current

__all__ = ["main"]


def _network_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every built network."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in BUILTIN_SCENARIOS:
            built = Path(tmp) / f"{name}.net.xml"
            build_network(root / "networks", name, built)
            out.append((root / "networks" / f"{name}.net.xml", built.read_text()))
    return out


def _scenario_outputs(root: Path) -> list[tuple[Path, str]]:
    """(path, text) of every demo route file and ``.sumocfg`` (the scenarios are checked against the networks)."""
    out = []
    for name in BUILTIN_SCENARIOS:
        scenario = load_scenario(root / "experiments" / f"{name}.toml")
        demo = root / "routes" / f"{name}.demo.rou.xml"
        out.append((demo, demo_routes_text(scenario)))
        out.append((root / "experiments" / f"{name}.sumocfg", sumocfg_text(scenario, root / "experiments", demo)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lavqa_sumo.build", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report files that are out of date")
    args = parser.parse_args(argv)
    root = data_root()
    try:
        if args.check:
            outputs = _network_outputs(root) + _scenario_outputs(root)
            stale = [path for path, text in outputs if not is_current(path, text)]
            for path in stale:
                print(f"out of date: {path.relative_to(root)} (run python -m lavqa_sumo.build)", file=sys.stderr)
            return 1 if stale else 0
        for make in (_network_outputs, _scenario_outputs):  # networks first: scenarios are checked against them
            for path, text in make(root):
                atomic_write_text(path, text)
                print(f"wrote {path.relative_to(root)}")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
