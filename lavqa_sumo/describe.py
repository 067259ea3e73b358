"""``python -m lavqa_sumo.describe``: check scenario files and print what their ego does.

For each scenario (built-in name or ``.toml`` path) it loads and checks the file, records the ego's
reference trajectory in SUMO at the middle of the start ranges, and prints a Markdown table: distance to
the conflict, time straight, maneuver time, time after, how far into the maneuver the ego's footprint
first enters the obstacle's lanes, and the ranges the obstacle starts from. Use it
on a network of your own before a sweep. Exit 2 on bad input (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys

from lavqa_sumo.core.config import InputError
from lavqa_sumo.scenario.load import BUILTIN_SCENARIOS
from lavqa_sumo.sim.boundary import SimulationError
from lavqa_sumo.study.describe import describe_rows

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.describe", description=__doc__.splitlines()[0])
    p.add_argument(
        "scenario",
        nargs="*",
        default=list(BUILTIN_SCENARIOS),
        help="built-in names or scenario .toml files (default: the built-ins)",
    )
    args = p.parse_args(argv)
    try:
        rows = describe_rows(args.scenario)
    except (InputError, SimulationError) as exc:
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2
    cols = list(rows[0])
    print("| " + " | ".join(cols) + " |")
    print("|" + "|".join("---" for _ in cols) + "|")
    for r in rows:
        print("| " + " | ".join(str(r[c]) for c in cols) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
