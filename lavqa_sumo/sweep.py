"""``python -m lavqa_sumo.sweep``: scenarios x latencies x methods x trials on real SUMO.

Writes into ``--out`` (default ``results/``):

* ``trials.csv``: one row per trial (see the README, "Outputs");
* ``summary.csv``: per scenario, latency and method the collision rate with its Wilson 95% interval;
* ``config.json``: the effective configuration, the scenarios as loaded, SUMO's options and the
  package versions.

Trial ``i`` of a scenario has the same seed, hence the same start conditions, for every method and
latency (paired comparison); results do not depend on ``--workers`` or the executor.

Trials run in worker processes (:mod:`lavqa_sumo.executor`: a dying worker costs only its trial, recorded
as failed) or on Dask; each finished trial is appended to ``trials.jsonl`` at once
(:mod:`lavqa_sumo.records`), so rerunning the same command after a kill or Ctrl-C runs only the missing
trials, and a different configuration into the same ``--out`` is refused unless ``--fresh``.
Exit codes: 0 done, 1 some trials (or the figures) failed (counted on stderr), 2 bad input (one line on
stderr), 130 interrupted (the finished trials kept, tables written for them).
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import json
import os
import platform
import signal
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from . import __version__
from .config import FieldError, InputError, check, from_mapping, load_toml
from .methods import METHODS, OPERATOR_METHODS, OperatorSpec
from .progress import Progress
from .scenario import BUILTIN_SCENARIOS, Scenario, display_path, load_scenario, scenario_summary
from .stats import wilson_interval
from .sumo_backend import sumo_options

__all__ = ["SweepConfig", "Task", "build_tasks", "run_task", "summarise", "main"]


@dataclass(frozen=True)
class SweepConfig:
    """The sweep's settings: defaults here, overridden by ``--config`` (table ``[sweep]``) and flags."""

    scenarios: tuple[str, ...] = BUILTIN_SCENARIOS
    """Built-in scenario names or paths of scenario files."""
    latency_ms: tuple[float, ...] = (200.0, 300.0, 400.0)
    """Decision latencies tau [ms]."""
    methods: tuple[str, ...] = ("proceed", "baseline", "lavqa", "zero_latency")
    trials: int = 100
    """Trials per scenario, latency and method."""
    seed: int = 2026
    workers: int = 0
    """Worker processes (one libsumo each); 0 = one per CPU."""
    out: str = "results"
    obstacle: bool = True
    """False runs every trial without the obstacle (a control: nothing may collide)."""
    step_s: float = 0.01
    operator: OperatorSpec = OperatorSpec()
    """Table ``[sweep.operator]``: lambda, the LICP horizon and the question trigger."""

    def __post_init__(self):
        check(len(self.scenarios) > 0, "scenarios", "must not be empty")
        check(len(self.latency_ms) > 0, "latency_ms", "must not be empty")
        for v in self.latency_ms:
            check(0 <= v <= 60_000, "latency_ms", f"must be in [0, 60000] ms, got {v:g}")
        check(len(self.methods) > 0, "methods", "must not be empty")
        for m in self.methods:
            check(m in METHODS, "methods", f"unknown method {m!r} (known: {', '.join(METHODS)})")
        check(len(set(self.methods)) == len(self.methods), "methods", "lists a method twice")
        check(len(set(self.latency_ms)) == len(self.latency_ms), "latency_ms", "lists a latency twice")
        check(1 <= self.trials <= 1_000_000, "trials", f"must be in [1, 1000000], got {self.trials}")
        check(0 <= self.seed < 2**63, "seed", f"must be in [0, 2^63), got {self.seed}")
        check(0 <= self.workers <= 512, "workers", f"must be in [0, 512], got {self.workers}")
        check(bool(self.out), "out", "must not be empty")
        check(self.step_s == 0.01, "step_s", "only 0.01 s (100 Hz, as in the paper) is supported")


PAPER_STUDY = Path(__file__).resolve().parent.parent / "experiments" / "paper.toml"
"""The sweep file read when no ``--config`` is given: the paper's study. Its values equal the
:class:`SweepConfig` defaults (a test checks it), so the defaults hold where it is absent."""

LATENCY_FREE_METHODS = ("proceed", "zero_latency")
"""Methods whose trials do not depend on the latency (no operator; an operator with tau = 0): run once
per trial, their row is repeated for every latency of the sweep (a test checks it equals running it at
each latency)."""


@dataclass(frozen=True)
class Task:
    """One trial to run; the key ``(scenario, method, latency_ms, trial)`` is unique in a sweep.

    ``latencies_ms``: the rows of ``trials.csv`` this run stands for (all the sweep's latencies for a
    method in :data:`LATENCY_FREE_METHODS`, else just ``latency_ms``).
    """

    scenario: Scenario
    method: str
    latency_ms: float
    trial: int
    seed: int
    obstacle: bool
    step_s: float
    operator: OperatorSpec = OperatorSpec()
    latencies_ms: tuple[float, ...] = ()


def build_tasks(config: SweepConfig, scenarios: list[Scenario]) -> list[Task]:
    """All trials, ordered so that one trial's methods and latencies are adjacent (they share a reference)."""
    from .trial import trial_seed

    tasks = []
    for sc in scenarios:
        for i in range(config.trials):
            seed = trial_seed(config.seed, sc.name, i)
            lats = tuple(float(v) for v in config.latency_ms)
            for m in config.methods:
                rows = [lats] if m in LATENCY_FREE_METHODS else [(lat,) for lat in lats]
                tasks.extend(Task(sc, m, r[0], i, seed, config.obstacle, config.step_s, config.operator, r)
                             for r in rows)
    return tasks


_SIMULATOR = None
FAULT_ENV = "LAVQA_SUMO_FAULT"
"""Fault injection: ``LAVQA_SUMO_FAULT=scenario:method:trial`` makes the worker running that trial die
of SIGSEGV (to check a sweep's, or a cluster's, crash recovery)."""


def run_task(task: Task) -> list[dict]:
    """Run one trial in this process: its rows (one per latency it stands for); a failure becomes rows
    with ``error`` set (never an exception)."""
    global _SIMULATOR
    from .trial import run_trial

    if os.environ.get(FAULT_ENV) == f"{task.scenario.name}:{task.method}:{task.trial}":
        os.kill(os.getpid(), signal.SIGSEGV)  # fault injection: this worker dies as a segfaulting SUMO would
    try:
        if _SIMULATOR is None:
            from .sumo_backend import SumoSimulator

            _SIMULATOR = SumoSimulator()
        row = run_trial(_SIMULATOR, task.scenario, method=task.method, latency_ms=task.latency_ms,
                        trial=task.trial, seed=task.seed, with_obstacle=task.obstacle, step_s=task.step_s,
                        operator=task.operator).row
    except Exception as exc:  # the row records it (SUMO's message as text: libsumo's exceptions do not pickle)
        return failure_rows(task, f"{type(exc).__name__}: {exc}")
    return [{**row, "latency_ms": float(lat)} for lat in (task.latencies_ms or (task.latency_ms,))]


def failure_rows(task: Task, reason: str) -> list[dict]:
    """The rows of a trial that failed (an exception, or its worker process died), ``error`` = the reason."""
    row = {"scenario": task.scenario.name, "method": task.method, "latency_ms": task.latency_ms,
           "trial": task.trial, "seed": task.seed, "error": reason.replace("\n", " ")}
    return [{**row, "latency_ms": float(lat)} for lat in (task.latencies_ms or (task.latency_ms,))]


def task_key_of(task: Task) -> str:
    from .records import task_key

    return task_key(task.scenario.name, task.method, task.trial, task.latencies_ms or (task.latency_ms,))


def _figures_job(job: dict) -> list[str]:
    """The figures, in a worker process (they rerun trials with libsumo)."""
    from .figures import save_question_images, write_study_figures

    paths = write_study_figures(job["out"], job["scenarios"], job["trials"], job["seed"], job["operator"],
                                gif=job["gif"])
    if job["save_questions"]:
        paths += save_question_images(job["out"], job["scenarios"], job["trials"], job["seed"], job["operator"],
                                      job["methods"], job["latency_ms"])
    return [str(p) for p in paths]


def summarise(trials):
    """``summary.csv``: per scenario, latency and method (pandas DataFrame in, DataFrame out)."""
    import pandas as pd

    rows = []
    ok = trials[trials["error"].fillna("") == ""]
    for (sc, lat, m), g in trials.groupby(["scenario", "latency_ms", "method"], sort=False):
        good = ok[(ok["scenario"] == sc) & (ok["latency_ms"] == lat) & (ok["method"] == m)]
        n = len(good)
        k = int(good["collided"].astype(bool).sum())
        lo, hi = wilson_interval(k, n)
        rows.append({
            "scenario": sc, "latency_ms": lat, "method": m, "trials": n, "failed": len(g) - n,
            "collisions": k, "collision_rate": k / n if n else float("nan"), "ci_low": lo, "ci_high": hi,
            "sumo_collisions": int(good["sumo_collision"].astype(bool).sum()),
            "sumo_agreement": float((good["sumo_collision"].astype(bool) == good["collided"].astype(bool)).mean())
            if n else float("nan"),
            "completion_rate": float(good["completed"].astype(bool).mean()) if n else float("nan"),
            "mean_time_to_complete_s": float(good["time_to_complete_s"].mean()) if n else float("nan"),
            "mean_min_distance_m": float(good["min_distance_m"].mean()) if n else float("nan"),
        })
    from .report import add_reduction_ratio

    return add_reduction_ratio(pd.DataFrame(rows))


def _versions() -> dict:
    out = {"lavqa_sumo": __version__, "python": platform.python_version()}
    for dist in ("eclipse-sumo", "libsumo", "sumolib", "numpy", "pandas", "scipy", "filterpy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's default also prints the usage)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    d = SweepConfig()
    p = _Parser(prog="python -m lavqa_sumo.sweep",
                description="Run scenarios x latencies x methods x trials on SUMO and write trials.csv, "
                            "summary.csv and config.json.")
    g = p.add_argument_group("what to run")
    g.add_argument("--config", metavar="TOML",
                   help="sweep settings file (table [sweep], keys as below; default: experiments/paper.toml, "
                        "the paper's study)")
    g.add_argument("--scenario", nargs="+", metavar="NAME_OR_FILE",
                   help=f"built-in scenario ({', '.join(BUILTIN_SCENARIOS)}) or scenario .toml file "
                        f"(default: the three built-ins)")
    g.add_argument("--latency-ms", nargs="+", type=float, metavar="MS",
                   help=f"decision latencies tau in ms (default: {' '.join(f'{v:g}' for v in d.latency_ms)})")
    g.add_argument("--methods", nargs="+", metavar="METHOD",
                   help=f"methods, of: {', '.join(METHODS)} (default: {' '.join(d.methods)})")
    g.add_argument("--trials", type=int, help=f"trials per scenario, latency and method (default: {d.trials})")
    g.add_argument("--seed", type=int, help=f"base seed (default: {d.seed})")
    g.add_argument("--lambda", dest="risk_threshold", type=float, metavar="P",
                   help=f"the operator's risk threshold lambda (default: {d.operator.risk_threshold:g})")
    g.add_argument("--horizon-s", type=float, metavar="S",
                   help=f"LICP planning horizon after the answer takes effect (default: {d.operator.horizon_s:g} s)")
    g.add_argument("--no-obstacle", action="store_true",
                   help="control run: every trial without its obstacle (nothing may collide)")
    g = p.add_argument_group("how to run it")
    g.add_argument("--workers", type=int, help="worker processes, one libsumo each (default: one per CPU)")
    g.add_argument("--out", metavar="DIR", help=f"output folder (default: {d.out})")
    g.add_argument("--quiet", action="store_true", help="no progress bar and no summary on stdout")
    g.add_argument("--fresh", action="store_true",
                   help="discard the finished trials already in --out (default: resume them; a different "
                        "configuration is refused)")
    g.add_argument("--executor", choices=("processes", "dask"), default=None,
                   help="where trials run: worker processes on this machine (default), or Dask (a LocalCluster "
                        "of --workers processes unless --dask-scheduler is given)")
    g.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="run the trials on this Dask scheduler (tcp://HOST:PORT); implies --executor dask")
    g = p.add_argument_group("figures (written after the tables)")
    g.add_argument("--no-figures", action="store_true",
                   help="skip the LICOM and perceived-risk figures, detection_delays.csv and the sumo-gui export")
    g.add_argument("--save-questions", action="store_true",
                   help="also an image of every question of each scenario's representative trial, per operator "
                        "method and latency (questions/)")
    g.add_argument("--gif", action="store_true", help="also an animation of each representative trial's LICOM")
    return p


def _config_from_args(args) -> SweepConfig:
    base = {}
    source = "command line"
    if args.config is None and PAPER_STUDY.is_file():
        args.config = str(PAPER_STUDY)  # no --config: the paper's study (equal to the code defaults)
    if args.config:
        raw = load_toml(Path(args.config))
        unknown = sorted(set(raw) - {"sweep"})
        if unknown:
            raise InputError(f"{args.config}: {unknown[0]}: unknown table (expected [sweep])")
        if not isinstance(raw.get("sweep", {}), dict):
            raise InputError(f"{args.config}: sweep: expected a table")
        base = dict(raw.get("sweep", {}))
        cfg_dir = Path(args.config).parent
        # scenario paths in a config file are relative to it, like the paths in a scenario file
        if isinstance(base.get("scenarios"), list):
            base["scenarios"] = [s if (not isinstance(s, str) or s in BUILTIN_SCENARIOS) else str(cfg_dir / s)
                                 for s in base["scenarios"]]
        source = args.config
    cfg = from_mapping(SweepConfig, base, source=source, prefix="sweep" if args.config else "")
    overrides = {}
    if args.scenario is not None:
        overrides["scenarios"] = tuple(args.scenario)
    if args.latency_ms is not None:
        overrides["latency_ms"] = tuple(args.latency_ms)
    if args.methods is not None:
        overrides["methods"] = tuple(args.methods)
    for key in ("trials", "seed", "workers", "out"):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    if args.no_obstacle:
        overrides["obstacle"] = False
    op = {k: getattr(args, k) for k in ("risk_threshold", "horizon_s") if getattr(args, k) is not None}
    try:
        if op:
            overrides["operator"] = dataclasses.replace(cfg.operator, **op)
        return dataclasses.replace(cfg, **overrides)
    except FieldError as exc:
        flag = {"latency_ms": "--latency-ms", "scenarios": "--scenario", "risk_threshold": "--lambda",
                "horizon_s": "--horizon-s"}.get(exc.key, f"--{exc.key}")
        raise InputError(f"{flag}: {exc.problem}") from None


def _print_summary(summary, stream) -> None:
    from .report import format_ratio

    cols = ["scenario", "latency_ms", "method", "trials", "collisions", "collision_rate", "ci_low", "ci_high",
            "reduction_ratio", "completion_rate"]
    table = summary[cols].copy()
    for c in ("collision_rate", "ci_low", "ci_high", "completion_rate"):
        table[c] = table[c].map(lambda v: f"{v:.1%}")
    table["reduction_ratio"] = table["reduction_ratio"].map(format_ratio)
    stream.write(table.to_string(index=False) + "\n")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    prog = "python -m lavqa_sumo.sweep"
    from .records import RECORDS_FILE, TrialRecords, differences, fingerprint, read_run, write_run

    try:
        config = _config_from_args(args)
        scenarios = [load_scenario(s) for s in config.scenarios]  # every input checked before any simulation
        names = [s.name for s in scenarios]
        if len(set(names)) != len(names):
            raise InputError(f"--scenario: two scenarios share the name {sorted(n for n in names if names.count(n) > 1)[0]!r}")
        out = Path(config.out)
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out exists and is not a folder")
        executor = "dask" if args.dask_scheduler else (args.executor or "processes")
        if args.dask_scheduler and args.executor == "processes":
            raise InputError("--dask-scheduler: runs on Dask; it cannot be combined with --executor processes")
        if executor == "dask":
            try:
                import distributed  # noqa: F401
            except ImportError:
                raise InputError("--executor dask: Dask is not installed (pip install \"lavqa_sumo[dask]\")") from None
        fp = fingerprint(json.loads(json.dumps(dataclasses.asdict(config), default=str)), scenarios, __version__)
        old = read_run(out)
        if old is not None and old != fp and not args.fresh:
            what = "; ".join(differences(old, fp))
            raise InputError(f"{out}: holds a sweep with another configuration ({what}); rerun with --fresh to "
                             f"discard its trials, or choose another --out")
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2

    import pandas as pd  # at the edge: only for the tables

    out.mkdir(parents=True, exist_ok=True)
    records = TrialRecords(out)
    if args.fresh:
        records.remove()
    write_run(out, fp)
    tasks = build_tasks(config, scenarios)
    done = records.load()
    keys = [task_key_of(t) for t in tasks]
    todo = [i for i, k in enumerate(keys) if k not in done]
    workers = config.workers or os.cpu_count() or 1
    workers = max(1, min(workers, max(1, len(todo))))
    effective = {
        "package": "lavqa_sumo", "version": __version__, "versions": _versions(),
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "argv": list(sys.argv[1:] if argv is None else argv),
        "config_file": display_path(Path(args.config)) if args.config else None,
        "sweep": {**dataclasses.asdict(config), "workers_used": workers, "tasks": len(tasks),
                  "executor": executor, "dask_scheduler": args.dask_scheduler,
                  "resumed_tasks": len(tasks) - len(todo)},
        "scenarios": [scenario_summary(s) for s in scenarios],
        "sumo_options": {s.name: sumo_options(config.step_s, 0, s.spec.maneuver.duration_s) for s in scenarios},
        "sumo_options_note": "--seed is each trial's seed (column seed of trials.csv), not the 0 shown",
    }
    _atomic_write(out / "config.json", json.dumps(effective, indent=2, default=str) + "\n")
    if done:  # even with --quiet: a run that does less than asked says so
        print(f"resuming: {len(tasks) - len(todo)} of {len(tasks)} trial runs already in {out / RECORDS_FILE}",
              file=sys.stderr)

    progress = Progress(len(todo), enabled=not args.quiet)

    def on_done(j: int, rows, error) -> None:
        task = tasks[todo[j]]
        if error is not None:
            rows = failure_rows(task, error)
        records.append(keys[todo[j]], rows)
        done[keys[todo[j]]] = rows
        progress.update()

    interrupted = False
    try:
        items = [tasks[i] for i in todo]
        if executor == "dask":
            from .executor import run_dask

            try:
                run_dask(items, run_task, on_done, scheduler=args.dask_scheduler, workers=workers,
                         keys=[f"lavqa-trial-{keys[i]}" for i in todo])
            except (InputError, OSError) as exc:  # a threaded cluster, or no scheduler at that address
                print(f"{prog}: error: {exc}".replace("\n", " "), file=sys.stderr)
                return 2
        else:
            from .executor import run_isolated

            run_isolated(items, run_task, on_done, workers=workers)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        records.close()
        progress.close()

    rows = [r for k in keys if k in done for r in done[k]]
    if not rows:
        print(f"{prog}: interrupted before any trial finished; run the same command again to start", file=sys.stderr)
        return 130
    trials = pd.DataFrame(rows)
    if "error" not in trials:
        trials["error"] = ""
    trials["error"] = trials["error"].fillna("")
    # integer columns stay integers where failed rows leave them empty
    typical = next((r for r in rows if not r.get("error")), {})
    for c, v in typical.items():
        if isinstance(v, int) and not isinstance(v, bool) and trials[c].isna().any():
            trials[c] = trials[c].astype("Int64")
    order = {n: i for i, n in enumerate(names)}
    morder = {m: i for i, m in enumerate(config.methods)}
    trials = trials.sort_values(["scenario", "method", "latency_ms", "trial"],
                                key=lambda c: c.map(order) if c.name == "scenario" else
                                (c.map(morder) if c.name == "method" else c), kind="stable").reset_index(drop=True)
    _atomic_write(out / "trials.csv", trials.to_csv(index=False))
    summary = summarise(trials)
    _atomic_write(out / "summary.csv", summary.to_csv(index=False))
    from .report import plot_collision_rates, summary_markdown

    _atomic_write(out / "summary.md", summary_markdown(summary) + "\n")
    png = out / "collision_rate_vs_latency.png"
    tmp_png = out / f".{png.name}.tmp{os.getpid()}.png"
    plot_collision_rates(summary, tmp_png)
    os.replace(tmp_png, png)
    if interrupted:
        n_done = sum(k in done for k in keys)
        print(f"{prog}: interrupted: {n_done} of {len(tasks)} trial runs done and kept in {out / RECORDS_FILE}; "
              f"tables written for them; run the same command again to resume", file=sys.stderr)
        return 130
    figures: list = []
    figures_failed = None
    if config.obstacle and not args.no_figures:
        from .executor import run_isolated

        job = {"out": out, "scenarios": scenarios, "trials": trials, "seed": config.seed,
               "operator": config.operator, "gif": args.gif, "save_questions": args.save_questions,
               "methods": config.methods, "latency_ms": config.latency_ms}

        def got_figures(_, paths, error):
            nonlocal figures, figures_failed
            figures, figures_failed = paths or [], error

        try:
            run_isolated([job], _figures_job, got_figures, workers=1)
        except KeyboardInterrupt:
            print(f"{prog}: interrupted while drawing the figures; all {len(tasks)} trial runs are done and the "
                  f"tables written; run the same command again for the figures", file=sys.stderr)
            return 130
    if not args.quiet:
        _print_summary(summary, sys.stdout)
        print(f"wrote {out / 'trials.csv'}, {out / 'summary.csv'}, {out / 'summary.md'}, {png.name}, "
              f"{out / 'config.json'}" + (f" and {len(figures)} figure files" if figures else ""))
    rc = 0
    if figures_failed:
        print(f"{prog}: the figures failed: {figures_failed}", file=sys.stderr)
        rc = 1
    failed = int((trials["error"] != "").sum())
    if failed:
        first = trials.loc[trials["error"] != "", "error"].iloc[0]
        print(f"{prog}: {failed} of {len(trials)} trials failed; first: {first}", file=sys.stderr)
        rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
