"""Rebuild the built-in networks from their plain XML and write each scenario's ``.sumocfg``.

``python -m lavqa_sumo.build`` regenerates ``networks/*.net.xml`` with the ``netconvert`` of the
``eclipse-sumo`` wheel and ``experiments/<scenario>.sumocfg`` (with ``routes/<scenario>.demo.rou.xml``,
one ego and one obstacle at the middle of the scenario's start ranges) so ``sumo-gui -c`` opens each
scenario. ``--check`` only compares and exits 1 if anything is out of date (the tests do the same).
"""

from __future__ import annotations

import argparse
import sys

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.core.resources import data_root
from lavqa_sumo.scenario.builtins import network_outputs, scenario_outputs
from lavqa_sumo.sim.netbuild import is_current

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lavqa_sumo.build", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report files that are out of date")
    args = parser.parse_args(argv)
    root = data_root()
    try:
        if args.check:
            outputs = network_outputs(root) + scenario_outputs(root)
            stale = [path for path, text in outputs if not is_current(path, text)]
            for path in stale:
                print(f"out of date: {path.relative_to(root)} (run python -m lavqa_sumo.build)", file=sys.stderr)
            return 1 if stale else 0
        for make in (network_outputs, scenario_outputs):  # networks first: scenarios are checked against them
            for path, text in make(root):
                atomic_write_text(path, text)
                print(f"wrote {path.relative_to(root)}")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
