"""``python -m lavqa_sumo.regime``: the regime map, where latency-awareness pays (issue 24 item 7).

One sweep per cell (a speed profile of a paper scenario x an LICP horizon; methods baseline, lavqa and
zero_latency at tau 200/300/400 ms, the evaluation seed), each in ``OUT/<profile>_h<horizon>/`` and
resumable as a sweep is; then ``OUT/regime.csv``, ``OUT/regime.md`` and ``OUT/regime.png`` (reduction
ratio against horizon, a line per turn speed). The profiles: each paper scenario as built in, and each
turn-speed variant in ``experiments/turn_speed/`` (their arrival gaps calibrated on the calibration seed).
Exit codes as the sweep's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.core.seeds import EVALUATION_SEED

__all__ = ["main"]

PROG = "python -m lavqa_sumo.regime"


def main(argv: list[str] | None = None) -> int:
    from lavqa_sumo.study.regime import HORIZONS_S, TRIALS

    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--horizons-s", nargs="+", type=float, default=list(HORIZONS_S), help="LICP horizons [s]")
    p.add_argument("--trials", type=int, default=TRIALS, help=f"trials per cell (default: {TRIALS})")
    p.add_argument("--seed", type=int, default=EVALUATION_SEED, help="the sweeps' seed (default: the evaluation seed)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scenario", nargs="+", default=None, help="only these paper scenarios (default: all three)")
    p.add_argument("--out", default="results/regime")
    args = p.parse_args(argv)
    if args.trials < 1 or args.workers < 1:
        print(f"{PROG}: error: --trials and --workers must be >= 1", file=sys.stderr)
        return 2
    bad = [h for h in args.horizons_s if not 0 < h <= 5]
    if bad:
        print(f"{PROG}: error: --horizons-s: must be in (0, 5] s, got {bad[0]:g}", file=sys.stderr)
        return 2
    from lavqa_sumo.study.figures import plot_regime
    from lavqa_sumo.study.regime import profiles, regime_markdown, run_regime
    from lavqa_sumo.study.sweep import FigureOptions, run_sweep

    try:
        chosen = [q for q in profiles() if args.scenario is None or q.name in args.scenario]
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if not chosen:
        print(f"{PROG}: error: --scenario: none of {', '.join(args.scenario)} is a paper scenario", file=sys.stderr)
        return 2
    out = Path(args.out)
    cells = [(q, h) for q in chosen for h in args.horizons_s]
    argv_used = [PROG, *(sys.argv[1:] if argv is None else argv)]

    def run(cfg):
        return run_sweep(
            cfg,
            cfg.out,
            figures=FigureOptions(study=False),
            on_notice=lambda text: print(text, file=sys.stderr),
            provenance={"argv": argv_used, "config_file": None},
        )

    try:
        table, results = run_regime(cells, args.trials, args.seed, args.workers, out, run)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if table is None:
        print(f"{PROG}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    command = " ".join(argv_used)
    atomic_write_text(out / "regime.csv", table.to_csv(index=False))
    atomic_write_text(out / "regime.md", regime_markdown(table, command) + "\n")
    plot_regime(table, out / "regime.png")
    print(f"wrote {out / 'regime.csv'}, {out / 'regime.md'} and {out / 'regime.png'}")
    return 1 if any(r.failed for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
