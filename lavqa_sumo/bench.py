"""``python -m lavqa_sumo.bench``: what a trial costs, per method, against bare SUMO on the same trials.

Per method the mean wall time per trial, the mean bare-SUMO time of the same trial's ego commands
replayed with nothing else, and their ratio (the figure to compare across machines), the boundary's
stepping loop against libsumo's own calls, the batched collision probability's throughput and the
operator's cost per LICP evaluation in the loop at 0.4, 2 and 3 s. ``--profile`` instead prints where a
trial's time goes, by component; ``--study`` the default study's wall time beside its bare-SUMO floor;
``--targets`` all that issue 26's targets need and each target's verdict; ``--licom`` the
LICOM's time on a 200 x 200 grid, fast path against exact; ``--road-users`` the scaling with parked
road users. The benchmarks are :mod:`lavqa_sumo.study.bench`.

Single process (the LICOM's fast path uses a thread per CPU); run it on an idle machine. Exit 2 on bad
input.
"""

from __future__ import annotations

import argparse
import sys

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.decision.methods import OperatorSpec, method_names
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.study.bench import (
    licom_benchmark,
    licp_question_benchmark,
    method_benchmark,
    parked_users_routes,
    profile_trials,
    road_users_benchmark,
    study_benchmark,
    target_summary,
)

__all__ = ["main"]


def _parser():
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.bench", description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=list(PAPER_SCENARIOS), metavar="NAME_OR_FILE")
    p.add_argument("--trials", type=int, default=6, help="trials per scenario (default: 6)")
    p.add_argument("--latency-ms", type=float, default=300.0, help="tau (default: 300)")
    p.add_argument("--methods", nargs="+", default=list(method_names()), metavar="METHOD")
    p.add_argument("--horizon-s", type=float, default=OperatorSpec().horizon_s)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument(
        "--targets",
        action="store_true",
        help="everything issue 26's targets need, then each target with its figure and whether it is met: the "
        "per-method table, the LICP per evaluation, --road-users 1 50 on left_turn and --study (about 10 minutes)",
    )
    p.add_argument(
        "--study",
        action="store_true",
        help="only the study benchmark: the default study's wall time with --workers 2, beside its bare-SUMO floor",
    )
    p.add_argument(
        "--profile",
        metavar="METHOD",
        help="only the profile: where a trial of METHOD spends its time, by component (a sampling profiler)",
    )
    p.add_argument(
        "--licom",
        action="store_true",
        help="only the LICOM benchmark: a 200 x 200 grid at 0.5 m per scenario and latency 0.5-2.5 s",
    )
    p.add_argument(
        "--road-users",
        nargs="+",
        type=int,
        metavar="N",
        help="only the scaling benchmark: a trial with N parked road users beside the designated obstacle, "
        "all within sensor range, against bare SUMO on the same traffic (e.g. 1 10 50)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    prog = "python -m lavqa_sumo.bench"
    try:
        for m in args.methods:
            if m not in method_names():
                raise InputError(f"--methods: unknown method {m!r} (known: {', '.join(method_names())})")
        if not 1 <= args.trials <= 10_000:
            raise InputError(f"--trials: must be in [1, 10000], got {args.trials}")
        if not 0 <= args.latency_ms <= 60_000:
            raise InputError(f"--latency-ms: must be in [0, 60000] ms, got {args.latency_ms:g}")
        try:
            operator = OperatorSpec(horizon_s=args.horizon_s)
        except ValueError as exc:
            raise InputError(f"--horizon-s: {exc}") from None
        scenarios = [load_scenario(s) for s in args.scenario]
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    from lavqa_sumo.sim.sumo import process_simulator

    sim = process_simulator()
    if args.road_users:
        try:
            for n in args.road_users:
                if not 0 <= n <= 500:
                    raise InputError(f"--road-users: each must be in [0, 500], got {n}")
                parked_users_routes(scenarios[0], n)
        except InputError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return 2
        counts = [max(0, n - 1) for n in args.road_users]  # the designated obstacle is one of them
        road_users_benchmark(sim, scenarios[0], counts, args.trials, args.seed, args.latency_ms, operator)
        return 0
    if args.licom:
        licom_benchmark(sim, scenarios, args.seed)
        return 0
    if args.study:
        study_benchmark(workers=2, base_seed=args.seed)
        return 0
    if args.profile:
        if args.profile not in method_names():
            print(f"{prog}: error: --profile: unknown method {args.profile!r}", file=sys.stderr)
            return 2
        profile_trials(sim, scenarios, args.trials, args.seed, args.latency_ms, operator, args.profile)
        return 0
    methods = method_benchmark(sim, scenarios, args.methods, args.trials, args.seed, args.latency_ms, operator)
    licp = licp_question_benchmark(sim, scenarios, args.trials, args.seed, args.latency_ms, operator)
    users = study = None
    if args.targets:
        left_turn = load_scenario("left_turn")
        users = road_users_benchmark(sim, left_turn, [0, 49], args.trials, args.seed, args.latency_ms, operator)
        study = study_benchmark(workers=2, base_seed=args.seed)
        print("\n".join(target_summary(methods, licp, users, study)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
