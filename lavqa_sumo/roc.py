"""``python -m lavqa_sumo.roc``: is LICP a better yield trigger than TTC under latency? (issue 16)

Runs ``proceed`` trials of the paper's three scenarios (the evaluation seed's trials, the same as the
sweep's), evaluates LICP(t, 0), LICP(t, tau), TTC(t) and TTC(t + tau) every 0.1 s of each trial's
approach window from the tracked obstacle, and writes into ``--out`` (default ``results/roc``):

* ``roc.csv`` / ``roc.md``: per scenario, latency and signal the AUC against "collides under proceed",
  and at a false-alarm rate of ``--far`` the detection rate and the median lead time before the
  collision (and after the latency);
* ``roc.png``: the ROC curves, a panel per scenario and latency;
* ``config.json``: the effective settings.

The trials and the analysis are :mod:`lavqa_sumo.study.roc`. Exit codes: 0 done, 1 some trials failed,
2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.decision.operator import OperatorSpec

__all__ = ["main"]

PROG = "python -m lavqa_sumo.roc"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=list(PAPER_SCENARIOS))
    p.add_argument("--latency-ms", nargs="+", type=float, default=[200.0, 300.0, 400.0])
    p.add_argument("--trials", type=int, default=100)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument(
        "--horizon-s",
        type=float,
        default=OperatorSpec().horizon_s,
        help=f"LICP's horizon (default: the operators' default, {OperatorSpec().horizon_s:g} s)",
    )
    p.add_argument("--far", type=float, default=0.1, help="the false-alarm rate of the lead times (default 0.1)")
    p.add_argument("--approach-s", type=float, default=3.0, help="the approach window's opening before the maneuver")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="results/roc")
    args = p.parse_args(argv)
    try:
        if not 1 <= args.trials <= 100_000:
            raise InputError(f"--trials: must be in [1, 100000], got {args.trials}")
        if not 0 < args.far < 1:
            raise InputError(f"--far: must be in (0, 1), got {args.far:g}")
        if not 0.01 <= args.horizon_s <= 10:
            raise InputError(f"--horizon-s: must be in [0.01, 10] s, got {args.horizon_s:g}")
        if any(not 0 < v <= 60_000 for v in args.latency_ms):
            raise InputError("--latency-ms: every latency must be in (0, 60000] ms")
        from lavqa_sumo.scenario.load import load_scenario

        for s in args.scenario:
            load_scenario(s)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo.study.roc import analyse, run_roc, write_roc

    results, errors = run_roc(
        args.scenario, args.trials, args.seed, args.latency_ms, args.horizon_s, args.approach_s, args.workers
    )
    if errors:
        print(f"{PROG}: {len(errors)} trials failed; first: {errors[0]}", file=sys.stderr)
        return 1
    rows, curves = analyse(results, args.latency_ms, args.far)
    settings = {"argv": argv, **vars(args)}
    md = write_roc(Path(args.out), rows, curves, args.far, f"{PROG} {' '.join(argv)}", settings)
    print(md.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
