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
from lavqa_sumo.scenario.load import BUILTIN_SCENARIOS, load_scenario
from lavqa_sumo.sim.boundary import SimulationError

__all__ = ["describe_rows", "main"]


def describe_rows(names: list[str]) -> list[dict]:
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.reference import footprint_conflict, reference_for

    sim = process_simulator()
    rows = []
    for name in names:
        sc = load_scenario(name)
        e, o = sc.spec.ego, sc.spec.obstacle
        ref = reference_for(sim, sc, e.depart_pos_m.mid, e.depart_speed_mps.mid)
        zone = footprint_conflict(ref, sc)
        rows.append(
            {
                "scenario": sc.name,
                "question": sc.spec.maneuver.question,
                "maneuver": sc.spec.maneuver.kind,
                "ego route": " ".join(sc.ego_edges),
                "obstacle route": " ".join(sc.obstacle_edges),
                "ego start to conflict [m]": f"{ref.conflict_s_m:.1f}",
                "straight [s]": f"{ref.maneuver_start_s:.2f}",
                "maneuver [s]": f"{ref.maneuver_end_s - ref.maneuver_start_s:.2f}",
                "after [s]": f"{ref.duration_s - ref.maneuver_end_s:.2f}",
                "footprint in the obstacle's lanes after maneuver start [m / s]": "never"
                if zone is None
                else f"{zone.s_m - ref.conflict_s_m:.1f} / {zone.time_s - ref.maneuver_start_s:.2f}",
                "obstacle start [s]": f"{o.depart_time_s.low:g}-{o.depart_time_s.high:g}",
                "obstacle start pos [m]": f"{o.depart_pos_m.low:g}-{o.depart_pos_m.high:g} on {sc.obstacle_edges[0]} "
                f"({sc.edge_lengths_m[sc.obstacle_edges[0]]:.1f} m)",
                "obstacle speed [m/s]": f"{o.speed_mps.low:g}-{o.speed_mps.high:g}",
            }
        )
    return rows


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
