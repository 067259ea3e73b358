"""``python -m lavqa_sumo.lookahead``: how far ahead an operator must see to stop the ego in time.

For every trial of ``--trials`` (a ``trials.csv``) in which the ego, always proceeding, collided: the
latest moment ``t_last`` at which a stop before the conflict zone is still feasible (the last step of
the ego's reference at which :func:`lavqa_sumo.ego.control.required_deceleration` to the conflict is within
the yield's deceleration, ``--yield-decel``: the ego type's ``decel`` as the default yield brakes, or its
``emergencyDecel``), and the look-ahead the yield
needed, ``t_collision - t_last``. An answer takes effect at ``t + tau`` and LICP at ``t`` sees collisions
up to ``t + tau + horizon``; so a yield that takes effect by ``t_last`` can only have been prompted by
the risk if ``horizon >= t_collision - t_last``. The table shows, per scenario, how many collisions each
horizon can see coming: an upper bound on what any operator method can prevent with it. A second
table splits it by method: LAVQA's perceived risk at ``t`` covers ``[t + tau, t + tau + horizon]``, so
it can see what needs at most the horizon; the baseline's covers ``[t, t + horizon]`` while its answer
too takes effect at ``t + tau``, so it sees only what needs at most ``horizon - tau``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.decision.methods import YIELD_DECELS, OperatorSpec
from lavqa_sumo.study.lookahead import brake_table, lookahead_table, needed_lookahead, prompted_table, yield_decel_of

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lavqa_sumo.lookahead", description=__doc__.splitlines()[0])
    p.add_argument("--trials", default="results/trials.csv", help="a sweep's trials.csv (default: results/)")
    p.add_argument("--horizons-s", nargs="+", type=float, default=[0.4, 1.0, 2.0, 4.0])
    p.add_argument(
        "--latency-ms",
        nargs="+",
        type=float,
        default=[200.0, 300.0, 400.0],
        help="for the second table: the latencies of the baseline's extra tau",
    )
    p.add_argument(
        "--yield-decel",
        choices=YIELD_DECELS,
        default=OperatorSpec().yield_decel,
        help="the yield's deceleration: the ego type's decel or emergencyDecel (default: the operator's, %(default)s)",
    )
    p.add_argument("--out", default=None, help="also write the tables to this Markdown file")
    args = p.parse_args(argv)
    prog = "python -m lavqa_sumo.lookahead"
    import pandas as pd

    from lavqa_sumo.scenario.load import load_scenario

    try:
        path = Path(args.trials)
        if not path.is_file():
            raise InputError(f"{path}: file not found")
        trials = pd.read_csv(path)
        need = {"scenario", "method", "collided", "collision_time_s", "ego_depart_pos_m", "ego_depart_speed_mps"}
        missing = sorted(need - set(trials.columns))
        if missing:
            raise InputError(f"{path}: {missing[0]}: column missing (not a sweep's trials.csv)")
        hit = trials[(trials["method"] == "proceed") & trials["collided"].astype(bool)]
        hit = hit.drop_duplicates(["scenario", "trial"])
        if hit.empty:
            raise InputError(f"{path}: no proceed trial with a collision")
        scenarios = {n: load_scenario(n) for n in hit["scenario"].unique()}
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    from lavqa_sumo.sim.sumo import process_simulator

    df = needed_lookahead(hit, scenarios, process_simulator(), args.yield_decel)
    decel = "the ego type's " + ("emergencyDecel" if args.yield_decel == "emergency" else "decel")
    decel += (
        " (" + ", ".join(f"{n} {yield_decel_of(sc, args.yield_decel):g} m/s^2" for n, sc in scenarios.items()) + ")"
    )
    tables = [lookahead_table(df, path, args.horizons_s, decel), prompted_table(df, args.horizons_s, args.latency_ms)]
    if {"braked", "brake_time_s", "maneuver_start_s"} <= set(trials.columns):
        tables.append(brake_table(trials))
    text = "\n\n".join(tables)
    print(text)
    if args.out:
        from lavqa_sumo.core.files import atomic_write_text

        argv_text = " ".join(sys.argv[1:] if argv is None else argv)
        atomic_write_text(Path(args.out), f"`{prog} {argv_text}`\n\n{text}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
