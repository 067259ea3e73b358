"""``python -m lavqa_sumo.sweep``: scenarios x latencies x methods x trials on real SUMO.

A thin command over :func:`lavqa_sumo.study.sweep.run_sweep`: flags and the sweep file become a
:class:`~lavqa_sumo.study.sweep.SweepConfig`, the sweep runs, the summary is printed. Writes into
``--out`` (default ``results/``) ``trials.csv``, ``summary.csv``, ``summary.md``, the plot,
``config.json``, the figures, and ``trials.jsonl``/``run.json`` for resuming (``docs/sweeps.md``).
Exit codes: 0 done, 1 some trials (or the figures) failed (counted on stderr), 2 bad input (one line on
stderr), 130 interrupted (the finished trials kept, tables written for them).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from lavqa_sumo.core.config import FieldError, InputError
from lavqa_sumo.core.progress import Progress
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, PAPER_SCENARIOS, paper_study_file
from lavqa_sumo.decision import methods as M
from lavqa_sumo.decision.latency import LATENCY_KINDS
from lavqa_sumo.study.kinematics import KINEMATICS
from lavqa_sumo.study.latency import MAX_SIGMA
from lavqa_sumo.study.report import summary_text
from lavqa_sumo.study.sweep import (
    OBSTACLE_SPEEDS,
    FigureOptions,
    SweepConfig,
    override_config,
    override_latency,
    run_sweep,
    sweep_config_from_file,
)

__all__ = ["main", "parser", "options_from_args", "SweepOptions", "split_sweep_args"]

PROG = "python -m lavqa_sumo.sweep"


_OPERATOR_FLAGS = (
    "risk_threshold horizon_s question_interval_s trigger yield_mode yield_decel baseline_view latency_placement "
    "ttc_threshold_s"
).split()
"""The ``[sweep.operator]`` keys with a flag of their own."""


def split_sweep_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """A study command's own arguments and, after ``--``, the sweep's (``sensitivity``, ``jitter``)."""
    if "--" in argv:
        i = argv.index("--")
        return argv[:i], argv[i + 1 :]
    return argv, []


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's default also prints the usage)
        self.exit(2, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    d = SweepConfig()
    methods = M.method_names()
    p = _Parser(
        prog="python -m lavqa_sumo.sweep",
        description="Run scenarios x latencies x methods x trials on SUMO and write trials.csv, "
        "summary.csv and config.json.",
    )
    g = p.add_argument_group("what to run")
    g.add_argument(
        "--config",
        metavar="TOML",
        help="sweep settings file (table [sweep], keys as below; default: experiments/paper.toml, the paper's study)",
    )
    g.add_argument(
        "--scenario",
        nargs="+",
        metavar="NAME_OR_FILE",
        help=f"built-in scenario ({', '.join(BUILTIN_SCENARIOS)}) or scenario .toml file "
        f"(default: the paper's three, {', '.join(PAPER_SCENARIOS)})",
    )
    g.add_argument(
        "--latency-ms",
        nargs="+",
        type=float,
        metavar="MS",
        help=f"decision latencies tau in ms (default: {' '.join(f'{v:g}' for v in d.latency_ms)})",
    )
    g.add_argument(
        "--methods",
        nargs="+",
        metavar="METHOD",
        help=f"methods, of: {', '.join(methods)} (default: {' '.join(d.methods)})",
    )
    g.add_argument("--trials", type=int, help=f"trials per scenario, latency and method (default: {d.trials})")
    g.add_argument("--seed", type=int, help=f"base seed (default: {d.seed})")
    g.add_argument(
        "--lambda",
        dest="risk_threshold",
        type=float,
        metavar="P",
        help=f"the operator's risk threshold lambda (default: {d.operator.risk_threshold:g})",
    )
    g.add_argument(
        "--horizon-s",
        type=float,
        metavar="S",
        help=f"LICP planning horizon after the answer takes effect (default: {d.operator.horizon_s:g} s)",
    )
    g.add_argument(
        "--ttc-threshold-s",
        type=float,
        metavar="S",
        help=f"the ttc operators' time-to-collision threshold theta (default: {d.operator.ttc_threshold_s:g} s)",
    )
    g.add_argument(
        "--trigger",
        choices=M.TRIGGERS,
        help=f"when the ego asks (default: {d.operator.trigger}; rising_risk and instance are variants)",
    )
    g.add_argument(
        "--yield-mode",
        choices=M.YIELD_MODES,
        help=f"what a stop answer does (default: {d.operator.yield_mode}; the others are variants)",
    )
    g.add_argument(
        "--yield-decel",
        choices=M.YIELD_DECELS,
        help=f"the brake yield's deceleration: the type's decel or emergencyDecel (default: {d.operator.yield_decel})",
    )
    g.add_argument(
        "--baseline-view",
        choices=M.BASELINE_VIEWS,
        help=f"the baseline operator judges as current the scene now or tau old (default: {d.operator.baseline_view})",
    )
    g.add_argument(
        "--latency-placement",
        choices=M.LATENCY_PLACEMENTS,
        help="where the one latency lies: the answer takes effect tau late, or the operator's observations "
        f"are tau old and the answer acts at once (default: {d.operator.latency_placement})",
    )
    g.add_argument(
        "--kinematics",
        choices=KINEMATICS,
        help="both cars cruising near their limits, or both from rest, accelerating as under the co-author's "
        f"harness's throttle ([sweep.kinematics] sets its accelerations; default: {d.kinematics.kind})",
    )
    g.add_argument(
        "--question-interval-s",
        type=float,
        metavar="S",
        help="the questions' cadence with --trigger cadence, 0.01 = a decision every step "
        f"(default: {d.operator.question_interval_s:g} s)",
    )
    g.add_argument(
        "--obstacle-speed",
        choices=OBSTACLE_SPEEDS,
        help="the obstacle's driver model, its start speed throughout, or SUMO's own car-following and junction "
        f"model (it brakes for a vehicle in its path) (default: {d.obstacle_speed})",
    )
    g.add_argument(
        "--no-obstacle", action="store_true", help="control run: every trial without its obstacle (nothing may collide)"
    )
    g.add_argument(
        "--no-ssm",
        action="store_true",
        help="without SUMO's SSM device on the ego (no ssm_* columns in trials.csv; docs/ssm.md)",
    )
    g = p.add_argument_group("latency as a distribution ([sweep.latency]; default: every question waits tau)")
    g.add_argument(
        "--latency-kind",
        choices=LATENCY_KINDS,
        help="fixed: every question waits --latency-ms; lognormal: each --latency-ms is a median, --latency-sigma "
        "the spread of log tau; empirical: delays resampled from --latency-file, the grid its median "
        f"(default: {d.latency.kind}; another kind than the file's drops the file's [sweep.latency])",
    )
    g.add_argument(
        "--latency-sigma", type=float, metavar="SIGMA", help=f"lognormal: sd of log tau, in (0, {MAX_SIGMA:g}]"
    )
    g.add_argument(
        "--latency-file",
        metavar="CSV",
        help="empirical: a CSV file with a delay_ms column (e.g. the console's delays.csv)",
    )
    g.add_argument(
        "--lavqa-quantile",
        type=float,
        metavar="Q",
        help=f"the quantile of a drawn delay the LAVQA operator shifts by (default: {d.latency.lavqa_quantile:g}, the "
        "median, the paper's nominal tau)",
    )
    g = p.add_argument_group("how to run it")
    g.add_argument("--workers", type=int, help="worker processes, one libsumo each (default: one per CPU)")
    g.add_argument(
        "--trial-timeout-s",
        type=float,
        metavar="S",
        help=f"wall-clock limit of one trial: a hung one is killed, recorded as failed, the sweep goes on "
        f"(default: {d.trial_timeout_s:g} s)",
    )
    g.add_argument("--out", metavar="DIR", help=f"output folder (default: {d.out})")
    g.add_argument("--quiet", action="store_true", help="no progress bar and no summary on stdout")
    g.add_argument(
        "--fresh",
        action="store_true",
        help="discard the finished trials already in --out (default: resume them; a different "
        "configuration is refused)",
    )
    g.add_argument(
        "--executor",
        choices=("processes", "dask"),
        default=None,
        help="where trials run: worker processes on this machine (default), or Dask (a LocalCluster "
        "of --workers processes unless --dask-scheduler is given)",
    )
    g.add_argument(
        "--dask-scheduler",
        metavar="ADDRESS",
        help="run the trials on this Dask scheduler (tcp://HOST:PORT); implies --executor dask",
    )
    g = p.add_argument_group("figures (written after the tables)")
    g.add_argument(
        "--no-figures",
        action="store_true",
        help="skip the LICOM and perceived-risk figures, detection_delays.csv and the sumo-gui export",
    )
    g.add_argument(
        "--save-questions",
        action="store_true",
        help="also an image of every question of each scenario's representative trial, per operator "
        "method and latency (questions/)",
    )
    g.add_argument("--gif", action="store_true", help="also an animation of each representative trial's LICOM")
    return p


@dataclass(frozen=True)
class SweepOptions:
    """How the command line asks for a sweep to be run (beside its :class:`SweepConfig`)."""

    config: SweepConfig
    config_file: str | None
    executor: str
    dask_scheduler: str | None
    fresh: bool
    quiet: bool
    figures: FigureOptions


_LATENCY_FLAGS = {
    "kind": "--latency-kind",
    "sigma": "--latency-sigma",
    "file": "--latency-file",
    "lavqa_quantile": "--lavqa-quantile",
}
"""The flag of each key of the latency (an error's key named as the flag that set it)."""
_CONFIG_FLAGS = {
    "latency_ms": "--latency-ms",
    "scenarios": "--scenario",
    "risk_threshold": "--lambda",
    "horizon_s": "--horizon-s",
    "ttc_threshold_s": "--ttc-threshold-s",
    "trial_timeout_s": "--trial-timeout-s",
}
"""The flag of each key of the sweep and its operator whose flag is not ``--key``."""
_TUPLES = {"scenario": "scenarios", "latency_ms": "latency_ms", "methods": "methods"}
"""The flags of the sweep's lists, and their keys."""


def options_from_args(args: argparse.Namespace) -> SweepOptions:
    """The sweep file (default: the paper's study) overridden by the flags; bad input is an InputError."""
    config_file = args.config
    if config_file is None and paper_study_file().is_file():
        config_file = str(paper_study_file())  # no --config: the paper's study
    cfg = sweep_config_from_file(Path(config_file) if config_file else None)
    overrides: dict = {key: tuple(getattr(args, a)) for a, key in _TUPLES.items() if getattr(args, a) is not None}
    for key in ("trials", "seed", "workers", "out", "trial_timeout_s", "obstacle_speed", "kinematics"):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    overrides |= {key: False for key, off in (("obstacle", args.no_obstacle), ("ssm", args.no_ssm)) if off}
    op = {k: getattr(args, k) for k in _OPERATOR_FLAGS if getattr(args, k) is not None}
    flags = {k: getattr(args, f.removeprefix("--").replace("-", "_")) for k, f in _LATENCY_FLAGS.items()}
    grid_given = args.latency_ms is not None
    try:
        latency = override_latency(cfg.latency, {k: v for k, v in flags.items() if v is not None}, grid_given)
    except FieldError as exc:
        flag = {**_LATENCY_FLAGS, "latency_ms": "--latency-ms"}.get(exc.key, "--" + exc.key)
        raise InputError(f"{flag}: {exc.problem}") from None
    try:
        cfg = override_config(cfg, overrides, op, latency, grid_given)
    except FieldError as exc:
        raise InputError(f"{_CONFIG_FLAGS.get(exc.key, '--' + exc.key)}: {exc.problem}") from None
    # a scheduler implies Dask; run_sweep refuses it together with an explicit --executor processes
    executor = args.executor or ("dask" if args.dask_scheduler else "processes")
    return SweepOptions(
        cfg,
        config_file,
        executor,
        args.dask_scheduler,
        args.fresh,
        args.quiet,
        FigureOptions(study=not args.no_figures, save_questions=args.save_questions, gif=args.gif),
    )


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    progress: list[Progress] = []
    try:
        opts = options_from_args(args)
        result = run_sweep(
            opts.config,
            opts.config.out,
            opts.executor,
            dask_scheduler=opts.dask_scheduler,
            fresh=opts.fresh,
            figures=opts.figures,
            on_start=lambda n: progress.append(Progress(n, enabled=not opts.quiet)),
            on_trial=lambda: progress[0].update(),
            on_notice=lambda text: print(text, file=sys.stderr),  # even with --quiet: a run that does less says so
            provenance={"argv": list(sys.argv[1:] if argv is None else argv), "config_file": opts.config_file},
        )
    except InputError as exc:
        print(f"{PROG}: error: {exc}".replace("\n", " "), file=sys.stderr)
        return 2
    finally:
        for p in progress:
            p.close()
    out = Path(opts.config.out)
    if result.summary is None:
        print(f"{PROG}: interrupted before any trial finished; run the same command again to start", file=sys.stderr)
        return 130
    if result.interrupted == "trials":
        print(
            f"{PROG}: interrupted: {result.runs_done} of {result.tasks} trial runs done and kept in "
            f"{out / 'trials.jsonl'}; tables written for them; run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    if result.interrupted == "figures":
        print(
            f"{PROG}: interrupted while drawing the figures; all {result.tasks} trial runs are done and the "
            f"tables written; run the same command again for the figures",
            file=sys.stderr,
        )
        return 130
    if not opts.quiet:
        sys.stdout.write(summary_text(result.summary) + "\n")
        print(
            f"wrote {out / 'trials.csv'}, {out / 'summary.csv'}, {out / 'summary.md'}, collision_rate_vs_latency.png, "
            f"{out / 'config.json'}" + (f" and {len(result.figures)} figure files" if result.figures else "")
        )
    rc = 0
    if result.figures_error:
        print(f"{PROG}: the figures failed: {result.figures_error}", file=sys.stderr)
        rc = 1
    if result.failed:
        rows, first = result.failures()
        print(f"{PROG}: {result.failed} of {rows} trials failed; first: {first}", file=sys.stderr)
        rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
