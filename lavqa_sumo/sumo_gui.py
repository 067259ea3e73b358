"""A LICOM on the network in sumo-gui: an additional file of coloured polygons and a ``.sumocfg`` loading it.

    python -m lavqa_sumo.sumo_gui --scenario right_turn --trial 0 --time-s 4.0 --latency-s 1.0 --out gui/
    sumo-gui -c gui/right_turn_proceed_t4.00s_tau1s.sumocfg

The map's on-road cells become SUMO ``<poly>`` elements (type ``licom``, filled, above the road),
coloured like the figures (green 0 to red 1, :data:`lavqa_sumo.sim.gui_export.CMAP`) in ``levels`` steps;
neighbouring cells of a row with the same colour are merged into one rectangle, so a 200 x 200 map
needs hundreds of polygons, not thousands. The trial is rerun (deterministic in its seed) with the
EKF, and the map is of its state at ``--time-s``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.decision.methods import method_names

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def main(argv: list[str] | None = None) -> int:
    p = _Parser(prog="python -m lavqa_sumo.sumo_gui", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="right_turn", help="built-in scenario name or scenario file")
    p.add_argument("--trial", type=int, default=0, help="trial index (default 0)")
    p.add_argument("--seed", type=int, default=2026, help="the sweep's base seed (default 2026)")
    p.add_argument(
        "--method",
        default="proceed",
        help="the method whose trial it is (default proceed); an operator method runs at --latency-s",
    )
    p.add_argument("--time-s", type=float, required=True, help="the moment of the trial [s]")
    p.add_argument("--latency-s", type=float, default=1.0, help="tau of the map [s] (default 1.0)")
    p.add_argument("--out", default="sumo_gui", help="output folder (default sumo_gui)")
    args = p.parse_args(argv)
    from lavqa_sumo.core.config import InputError
    from lavqa_sumo.scenario.load import load_scenario

    try:
        scenario = load_scenario(args.scenario)
        if args.trial < 0:
            raise InputError(f"--trial: must be >= 0, got {args.trial}")
        if not 0 <= args.latency_s <= 60:
            raise InputError(f"--latency-s: must be in [0, 60], got {args.latency_s:g}")
        if args.method not in method_names():
            raise InputError(f"--method: unknown method {args.method!r} (known: {', '.join(method_names())})")
    except InputError as exc:
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo import __version__
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.sumo_gui import trial_gui_export

    note = (
        f"lavqa_sumo {__version__}, python -m lavqa_sumo.sumo_gui: scenario {args.scenario}, trial {args.trial}, "
        f"method {args.method}, "
        f"seed {args.seed}, time_s {args.time_s:g}, latency_s {args.latency_s:g}"
    )
    try:
        add, cfg = trial_gui_export(
            process_simulator(),
            scenario,
            args.trial,
            args.seed,
            args.method,
            args.latency_s,
            args.time_s,
            Path(args.out),
            note,
        )
    except InputError as exc:
        print(f"{p.prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {add} and {cfg}: sumo-gui -c {cfg}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
