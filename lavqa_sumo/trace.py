"""``python -m lavqa_sumo.trace``: one trial, step by step, with the tracker's estimate and LICP per latency.

Runs trial ``--trial`` of a scenario (the same start conditions as that trial of a sweep with the same
``--seed``) with the ego always proceeding, tracks the obstacle with the EKF and evaluates
LICP(t, tau) for every ``--latency-ms`` every ``--every`` steps. Writes ``--out`` (CSV: time, true and
estimated obstacle pose, estimate sds, LICP per latency, footprint overlap) and prints, per latency,
when LICP first reached ``--threshold`` (the paper's lambda, default 0.3) against the collision time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.boundary import SimulationError

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.trace", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="left_turn", help="built-in name or scenario .toml (default: left_turn)")
    p.add_argument("--trial", type=int, default=0, help="trial index (default: 0)")
    p.add_argument("--seed", type=int, default=2026, help="base seed, as in the sweep (default: 2026)")
    p.add_argument(
        "--latency-ms",
        type=float,
        nargs="+",
        default=[0, 100, 200, 300, 400],
        help="latencies tau in ms (default: 0 100 200 300 400)",
    )
    p.add_argument("--every", type=int, default=1, help="evaluate LICP every N steps (default: 1)")
    p.add_argument("--threshold", type=float, default=0.3, help="lambda for the summary (default: 0.3)")
    p.add_argument("--out", default="trace.csv", help="CSV to write (default: trace.csv)")
    args = p.parse_args(argv)
    prog = p.prog
    try:
        if args.trial < 0:
            raise InputError(f"--trial: must be >= 0, got {args.trial}")
        if any(v < 0 for v in args.latency_ms):
            raise InputError("--latency-ms: must be >= 0")
        if args.every < 1:
            raise InputError(f"--every: must be >= 1, got {args.every}")
        scenario = load_scenario(args.scenario)
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trace import licp_crossings, trace_table, trace_trial

    try:
        r = trace_trial(process_simulator(), scenario, args.trial, args.seed, args.latency_ms, args.every)
    except SimulationError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    table = trace_table(r, args.latency_ms)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(out, index=False)
    hit = r.row["collision_time_s"]
    print(
        f"{scenario.name} trial {args.trial}: collision at {hit:.2f} s"
        if r.row["collided"]
        else f"{scenario.name} trial {args.trial}: no collision"
    )
    print(
        f"{'latency [ms]':>12} {'LICP >= ' + format(args.threshold, 'g') + ' from [s]':>22} "
        f"{'before the collision [s]':>25}"
    )
    for ms, first, lead in licp_crossings(r, args.latency_ms, args.threshold):
        print(f"{ms:>12g} {first:>22.2f} {lead:>25.2f}")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
