"""``python -m lavqa_sumo.jitter``: what jitter in the decision latency does to the baseline and to LAVQA.

The paper's study (its three scenarios, latencies 200, 300 and 400 ms now as medians, methods proceed,
baseline and lavqa, 100 trials, seed 2026) once per lognormal spread ``--sigma`` (0: the paper's fixed
tau), each a sweep into ``OUT/sigma<S>/``, and for every sigma > 0 the LAVQA operator who shifts by a
higher quantile of the delay (``--lavqa-quantiles``, default 0.9) beside the median (0.5, the paper's
nominal tau) into ``OUT/sigma<S>_q<Q>/`` (method lavqa, compared with the median cell's baseline on
the same trials, which drew the same delays). Then ``OUT/jitter.csv``, ``OUT/jitter.md``,
``OUT/collision_rate_vs_median_latency.png``, ``OUT/expected_licom.png`` (the expected LICOM per sigma)
and ``OUT/config.json``. Arguments after ``--`` are the sweep's own flags for every cell (e.g.
``-- --workers 2 --trials 30``); every cell resumes like a sweep. Exit codes as the sweep's.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lavqa_sumo.core.config import FieldError, InputError
from lavqa_sumo.core.progress import Progress
from lavqa_sumo.study.jitter import (
    DEFAULT_METHODS,
    DEFAULT_QUANTILES,
    DEFAULT_SIGMAS,
    LICOM_FIGURE,
    jitter_cells,
    jitter_settings,
    jitter_table,
    run_jitter,
    write_jitter,
    write_licom_figure,
)
from lavqa_sumo.study.latency import LatencySpec
from lavqa_sumo.study.sweep import FigureOptions, run_sweep
from lavqa_sumo.sweep import options_from_args, split_sweep_args
from lavqa_sumo.sweep import parser as sweep_parser

__all__ = ["main"]

PROG = "python -m lavqa_sumo.jitter"


def _parser() -> argparse.ArgumentParser:
    class P(argparse.ArgumentParser):
        def error(self, message):  # one line, exit 2
            self.exit(2, f"{self.prog}: error: {message}\n")

    p = P(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument(
        "--sigma",
        nargs="+",
        type=float,
        default=list(DEFAULT_SIGMAS),
        metavar="S",
        help=f"lognormal spreads of log tau, 0 = the fixed tau (default: {' '.join(f'{s:g}' for s in DEFAULT_SIGMAS)})",
    )
    p.add_argument(
        "--lavqa-quantiles",
        nargs="*",
        type=float,
        default=list(DEFAULT_QUANTILES),
        metavar="Q",
        help="the quantiles LAVQA shifts by beside the median, 0.5 (always run), for every sigma > 0 "
        f"(default: {' '.join(f'{q:g}' for q in DEFAULT_QUANTILES)})",
    )
    p.add_argument(
        "--methods",
        nargs="+",
        default=list(DEFAULT_METHODS),
        help=f"methods of the median cells (default: {' '.join(DEFAULT_METHODS)}; baseline and lavqa required)",
    )
    p.add_argument("--out", default="results/jitter", help="output folder (default: results/jitter)")
    p.add_argument(
        "--no-licom",
        action="store_true",
        help=f"skip {LICOM_FIGURE} (per scenario the LICOM at the largest median and the expected LICOM per sigma)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    argv, extra = split_sweep_args(list(sys.argv[1:] if argv is None else argv))
    args = _parser().parse_args(argv)
    out = Path(args.out)
    try:
        sweep_args = sweep_parser().parse_args(extra)
        if sweep_args.out is not None:
            raise InputError("--out: the study's folder comes before the -- (its cells are folders in it)")
        opts = options_from_args(sweep_args)
        if opts.config.latency != LatencySpec():
            raise InputError(
                "--latency-kind, --latency-sigma, --latency-file, --lavqa-quantile: set by the study "
                "(--sigma, --lavqa-quantiles); not among the sweep's flags after --"
            )
        if opts.figures.save_questions or opts.figures.gif:
            raise InputError("--save-questions, --gif: the study draws no per-sweep figures")
        cells = jitter_cells(opts.config, tuple(args.sigma), tuple(args.lavqa_quantiles), tuple(args.methods), out)
    except FieldError as exc:
        print(f"{PROG}: error: --{exc.key}: {exc.problem}", file=sys.stderr)
        return 2
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # the sweep's parser on the flags after --
        return int(exc.code or 0)

    settings = jitter_settings(
        PROG,
        argv + (["--", *extra] if extra else []),
        args.sigma,
        args.lavqa_quantiles,
        args.methods,
        cells,
        opts.config,
        out,
    )

    def run(c):
        progress: list[Progress] = []
        print(f"{PROG}: {c.folder}: {c.config.latency.describe()}", file=sys.stderr)
        try:
            return run_sweep(
                c.config,
                c.config.out,
                opts.executor,
                dask_scheduler=opts.dask_scheduler,
                fresh=opts.fresh,
                figures=FigureOptions(study=False),
                on_start=lambda n: progress.append(Progress(n, label=c.folder, enabled=not opts.quiet)),
                on_trial=lambda: progress[0].update(),
                on_notice=lambda text: print(text, file=sys.stderr),
                provenance={"argv": [PROG, *argv, "--", *extra], "config_file": opts.config_file},
            )
        finally:
            for pr in progress:
                pr.close()

    try:
        trials, results = run_jitter(cells, run)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if trials is None:
        print(f"{PROG}: interrupted in {list(results)[-1]}; run the same command again to resume", file=sys.stderr)
        return 130
    table = jitter_table(cells, trials)
    png = write_jitter(out, table, settings, " ".join([PROG, *settings["argv"]]))
    licom_error = None
    if not args.no_licom and opts.config.obstacle:
        try:
            licom_error = write_licom_figure(cells, trials, out / LICOM_FIGURE)
        except KeyboardInterrupt:
            print(f"{PROG}: interrupted while drawing {LICOM_FIGURE}; the tables are written", file=sys.stderr)
            return 130
    if not opts.quiet:
        print(f"wrote {out / 'jitter.csv'}, {out / 'jitter.md'}, {png} and {out / 'config.json'}")
    if licom_error:
        print(f"{PROG}: {LICOM_FIGURE} failed: {licom_error}", file=sys.stderr)
    failed = sum(r.failed for r in results.values())
    if failed:
        print(f"{PROG}: {failed} trials failed (their rows carry the error)", file=sys.stderr)
    return 1 if failed or licom_error else 0


if __name__ == "__main__":
    sys.exit(main())
