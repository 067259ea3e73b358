"""``python -m lavqa_sumo.sensitivity``: the study over the variants of its mechanics.

For each variant in ``--variants`` (default all of :data:`lavqa_sumo.study.sensitivity.VARIANTS`: the
text-literal reading, then the horizon, the risk's instant, the yield, the trigger, the baseline's view,
the latency's placement, the kinematics, the turn speeds, the obstacle and the cadence, each one change
from the default of ``experiments/paper.toml``) it runs the sweep
(same scenarios, latencies, trials and seed; methods baseline, lavqa and zero_latency) into
``OUT/<variant>/``, then writes ``OUT/sensitivity.csv``, ``OUT/sensitivity.md`` and ``OUT/claims.md``
(which reading reproduces which of the paper's claims, :mod:`lavqa_sumo.study.claims`); ``--tables-only``
writes those three anew from the variants' ``summary.csv`` without running anything. Arguments after
``--`` are the sweep's own flags for every variant (e.g. ``-- --workers 2``). Exit codes as the sweep's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import FieldError, InputError
from lavqa_sumo.core.files import atomic_write_text
from lavqa_sumo.study.claims import claims_markdown, cost_markdown
from lavqa_sumo.study.sensitivity import (
    VARIANTS,
    run_sensitivity,
    sensitivity_markdown,
    variant_config,
    variant_table,
)
from lavqa_sumo.study.sweep import FigureOptions, run_sweep
from lavqa_sumo.sweep import options_from_args, split_sweep_args
from lavqa_sumo.sweep import parser as sweep_parser

__all__ = ["main"]

PROG = "python -m lavqa_sumo.sensitivity"


def main(argv: list[str] | None = None) -> int:
    argv, extra = split_sweep_args(list(sys.argv[1:] if argv is None else argv))
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), help=f"of: {', '.join(VARIANTS)}")
    p.add_argument("--methods", nargs="+", default=["baseline", "lavqa", "zero_latency"])
    p.add_argument("--out", default="results/sensitivity")
    p.add_argument(
        "--tables-only",
        action="store_true",
        help="run nothing: write the three tables anew from the variants' summary.csv in OUT",
    )
    args = p.parse_args(argv)
    out = Path(args.out)
    try:
        opts = options_from_args(sweep_parser().parse_args(extra))
        for v in args.variants:  # every variant checked before the first runs
            if v not in VARIANTS:
                print(
                    f"{PROG}: error: --variants: unknown variant {v!r} (known: {', '.join(VARIANTS)})", file=sys.stderr
                )
                return 2
            variant_config(opts.config, v, tuple(args.methods), out)
    except FieldError as exc:
        print(f"{PROG}: error: --{exc.key}: {exc.problem}", file=sys.stderr)
        return 2
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2

    if args.tables_only:
        return _write_tables(_read_summaries(out, args.variants), out, opts.config.seed)

    def run(cfg):
        cell_argv = [PROG, "--variants", Path(cfg.out).name, "--methods", *args.methods, "--", *extra]
        return run_sweep(
            cfg,
            cfg.out,
            opts.executor,
            dask_scheduler=opts.dask_scheduler,
            fresh=opts.fresh,
            figures=FigureOptions(study=False),
            on_notice=lambda text: print(text, file=sys.stderr),
            provenance={"argv": cell_argv, "config_file": opts.config_file},
        )

    try:
        table, results = run_sensitivity(opts.config, args.variants, tuple(args.methods), out, run)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if table is None:
        print(f"{PROG}: interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    _write_tables(table, out, opts.config.seed)
    return 1 if any(r.failed or r.figures_error for r in results) else 0


def _read_summaries(out: Path, variants):
    """The variants' summary rows from ``OUT/<variant>/summary.csv``, a ``variant`` column first (None,
    with one line on stderr, when one is missing)."""
    import pandas as pd

    summaries = {}
    for v in variants:
        path = out / v / "summary.csv"
        if not path.is_file():
            print(f"{PROG}: error: {path}: not found (run the variant first)", file=sys.stderr)
            return None
        summaries[v] = pd.read_csv(path)
    return variant_table(summaries)


def _write_tables(table, out: Path, seed: int) -> int:
    if table is None:
        return 2
    atomic_write_text(out / "sensitivity.csv", table.to_csv(index=False))
    atomic_write_text(out / "sensitivity.md", sensitivity_markdown(table) + "\n\n" + cost_markdown(table) + "\n")
    atomic_write_text(out / "claims.md", claims_markdown(table, seed) + "\n")
    print(f"wrote {out / 'sensitivity.csv'}, {out / 'sensitivity.md'} and {out / 'claims.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
