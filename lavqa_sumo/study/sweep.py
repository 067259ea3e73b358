"""Sweeps as a function: :func:`run_sweep` runs scenarios x latencies x methods x trials and returns the
trials and summary tables (:class:`SweepResult`), writing ``trials.csv``, ``summary.csv``,
``summary.md``, the plot, ``config.json`` and the figures into ``out_dir`` when one is given.

Trials run in worker processes (:mod:`lavqa_sumo.study.executor`; a dying worker costs only its trial)
or on Dask. With an ``out_dir`` each finished trial is appended to ``trials.jsonl`` at once
(:mod:`lavqa_sumo.study.records`): running the same sweep again runs only the missing trials, and a
different configuration in the same folder is refused unless ``fresh``. Nothing here prints or parses
arguments: ``python -m lavqa_sumo.sweep`` and ``python -m lavqa_sumo.sensitivity`` are CLIs over it.

The sweep's process does not grow with the number of trials: the trials are made as they are handed
out (:data:`BATCH_TASKS` at a time), a finished trial's rows go to ``trials.jsonl`` and are not kept,
and the tables are computed from ``trials.jsonl`` in chunks (:mod:`lavqa_sumo.study.tables`). What stays
per trial is a few bytes (which runs are done; the summary's per-trial columns).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import platform
import tempfile
from dataclasses import dataclass, field
from importlib import metadata
from itertools import islice
from pathlib import Path
from typing import Any, Callable, Iterator

from lavqa_sumo import __version__
from lavqa_sumo.core.config import FieldError, InputError, check, from_mapping, load_toml
from lavqa_sumo.core.files import atomic_path, atomic_write_text
from lavqa_sumo.core.machine import machine
from lavqa_sumo.core.resources import BUILTIN_SCENARIOS, PAPER_SCENARIOS
from lavqa_sumo.core.seeds import EVALUATION_SEED
from lavqa_sumo.decision.methods import REGISTRY, OperatorSpec, method_names
from lavqa_sumo.scenario.load import Scenario, display_path, load_scenario, scenario_summary
from lavqa_sumo.sim.boundary import STEP_S
from lavqa_sumo.sim.sumo import sumo_options
from lavqa_sumo.study.kinematics import KinematicsSpec, with_kinematics
from lavqa_sumo.study.latency import LatencySpec
from lavqa_sumo.study.records import RECORDS_FILE, TrialRecords, differences, fingerprint, read_run, write_run
from lavqa_sumo.study.tables import TaskGrid, build_tables, csv_text, index_records, load_trials_frame, summarise
from lavqa_sumo.study.tasks import Task, failure_rows, iter_tasks, run_task, task_key_of

__all__ = [
    "SweepConfig",
    "SweepResult",
    "FigureOptions",
    "run_sweep",
    "load_sweep_file",
    "summarise",
    "load_scenarios",
    "config_fingerprint",
    "override_latency",
    "override_config",
    "BATCH_TASKS",
    "DEFAULT_LATENCY_MS",
    "LatencySpec",
]

BATCH_TASKS = 4096
"""Trial runs handed to the executor at a time (each batch starts its worker processes afresh: a few
seconds per batch against the hours of 10^5 trials); the sweep's process holds one batch of them."""

DEFAULT_LATENCY_MS = (200.0, 300.0, 400.0)
"""The paper's latencies [ms], the default grid."""
OBSTACLE_SPEEDS = ("variable", "constant", "sumo")
"""The values of :attr:`SweepConfig.obstacle_speed`."""


@dataclass(frozen=True)
class SweepConfig:
    """The sweep's settings: defaults here, overridden by a sweep file (table ``[sweep]``) and flags."""

    scenarios: tuple[str, ...] = PAPER_SCENARIOS
    """Built-in scenario names or paths of scenario files."""
    latency_ms: tuple[float, ...] = DEFAULT_LATENCY_MS
    """Decision latencies tau [ms] (with a lognormal ``latency``: the medians; with an empirical one: the
    file's median, set from it)."""
    methods: tuple[str, ...] = ("proceed", "baseline", "lavqa", "zero_latency", "ttc", "ttc_lavqa")
    trials: int = 100
    """Trials per scenario, latency and method."""
    seed: int = EVALUATION_SEED
    workers: int = 0
    """Worker processes (one libsumo each); 0 = one per CPU."""
    out: str = "results"
    obstacle: bool = True
    """False runs every trial without the obstacle (a control: nothing may collide)."""
    step_s: float = STEP_S
    operator: OperatorSpec = OperatorSpec()
    """Table ``[sweep.operator]``: lambda, the LICP horizon, the question trigger and the yield."""
    obstacle_speed: str = "variable"
    """``"variable"``: each obstacle follows its scenario's driver model (``[obstacle] accel_sd_mps2``);
    ``"constant"`` (a variant): every obstacle keeps its start speed, the prediction unchanged; ``"sumo"`` (a
    variant): SUMO's own car-following and junction model drives it, at most at its start speed, so it
    brakes for a vehicle in its path (``[obstacle] sumo_driven``), the prediction unchanged."""
    trial_timeout_s: float = 600.0
    """Wall-clock limit of one trial run [s]: a trial still running then (a hung SUMO) is killed with its
    worker and recorded as failed, and the sweep goes on (worker processes and Dask)."""
    latency: LatencySpec = LatencySpec()
    """Table ``[sweep.latency]``: each question's delay fixed (the paper, the default) or drawn from a
    lognormal or a file of measured delays, and the quantile LAVQA shifts by."""
    ssm: bool = True
    """SUMO's SSM device on the ego of every trial: the ``ssm_*`` columns of ``trials.csv`` (docs/ssm.md);
    it only observes, so a trial's outcome is the same without it (``--no-ssm``)."""
    kinematics: KinematicsSpec = KinematicsSpec()
    """Table ``[sweep.kinematics]``: both cars cruising (the default) or both from rest, accelerating as
    under the co-author's harness's throttle (:mod:`lavqa_sumo.study.kinematics`)."""

    def __post_init__(self):
        self._resolve_latency_grid()
        check(len(self.scenarios) > 0, "scenarios", "must not be empty")
        check(len(self.latency_ms) > 0, "latency_ms", "must not be empty")
        for v in self.latency_ms:
            check(0 <= v <= 60_000, "latency_ms", f"must be in [0, 60000] ms, got {v:g}")
        check(len(self.methods) > 0, "methods", "must not be empty")
        for m in self.methods:
            known = ", ".join(method_names())
            check(m in REGISTRY, "methods", f"unknown method {m!r} (known: {known})")
            check(
                not REGISTRY[m].interactive,
                "methods",
                f"{m} needs a person to answer: run it in the console (python -m lavqa_sumo.console)",
            )
        check(len(set(self.methods)) == len(self.methods), "methods", "lists a method twice")
        check(len(set(self.latency_ms)) == len(self.latency_ms), "latency_ms", "lists a latency twice")
        check(1 <= self.trials <= 1_000_000, "trials", f"must be in [1, 1000000], got {self.trials}")
        check(0 <= self.seed < 2**63, "seed", f"must be in [0, 2^63), got {self.seed}")
        check(0 <= self.workers <= 512, "workers", f"must be in [0, 512], got {self.workers}")
        check(bool(self.out), "out", "must not be empty")
        check(
            0 < self.trial_timeout_s <= 86_400,
            "trial_timeout_s",
            f"must be in (0, 86400] s, got {self.trial_timeout_s:g}",
        )
        check(self.step_s == STEP_S, "step_s", "only 0.01 s (100 Hz, as in the paper) is supported")
        check(
            self.obstacle_speed in OBSTACLE_SPEEDS,
            "obstacle_speed",
            f'must be "variable", "constant" or "sumo", got {self.obstacle_speed!r}',
        )
        check(
            self.kinematics.kind == "cruise" or self.obstacle_speed == "variable",
            "obstacle_speed",
            f"the from_rest kinematics script the obstacle's speed; obstacle_speed {self.obstacle_speed!r} "
            "is for cruise",
        )
        check(
            self.latency.kind == "fixed" or self.operator.latency_placement == "decision",
            "latency.kind",
            f"a {self.latency.kind} latency is drawn per question, which the perception placement does not "
            'model: set operator.latency_placement = "decision"',
        )
        if self.latency.kind == "lognormal":
            for v in self.latency_ms:
                check(v > 0, "latency_ms", f"a lognormal latency's median must be > 0 ms, got {v:g}")

    def _resolve_latency_grid(self) -> None:
        """``latency.median_ms`` and an empirical file's median become ``latency_ms`` (the grid). The
        default grid gives way to them; another grid that differs is an error (a sweep file or the
        command line giving the default grid explicitly is refused by their loaders)."""
        lat = self.latency
        default = tuple(self.latency_ms) == DEFAULT_LATENCY_MS
        if lat.median_ms:
            check(
                default or tuple(self.latency_ms) == lat.median_ms,
                "latency.median_ms",
                f"{_ms(lat.median_ms)} differs from latency_ms {_ms(self.latency_ms)} (each latency is a median: "
                "give one of them)",
            )
            object.__setattr__(self, "latency_ms", tuple(float(v) for v in lat.median_ms))
            object.__setattr__(self, "latency", dataclasses.replace(lat, median_ms=()))
        elif lat.kind == "empirical":
            grid = (float(lat.file_median_ms),)
            check(
                default or tuple(self.latency_ms) == grid,
                "latency_ms",
                f"an empirical latency's grid is one point, its file's median ({grid[0]:g} ms): do not give latency_ms",
            )
            object.__setattr__(self, "latency_ms", grid)


def _ms(values) -> str:
    return "[" + ", ".join(f"{float(v):g}" for v in values) + "]"


@dataclass(frozen=True)
class FigureOptions:
    """What :func:`run_sweep` draws after the tables (into ``out_dir``; never without one)."""

    study: bool = True
    """The LICOM and perceived-risk figures, ``detection_delays.csv`` and the sumo-gui export."""
    save_questions: bool = False
    gif: bool = False


@dataclass
class SweepResult:
    """What a sweep produced. ``interrupted``: ``""``, ``"trials"`` (Ctrl-C while trials ran: the tables
    hold the finished ones) or ``"figures"`` (every trial done, the figures not).

    :attr:`trials` (the whole trials table) is not held by a sweep with an ``out_dir``: it is read from
    ``trials.jsonl`` when first asked for; :attr:`failed`, :attr:`rows` and :attr:`first_error` are counted
    as the tables are written.
    """

    _trials: Any = field(repr=False)
    """The trials table if held (None: read when :attr:`trials` is first asked for)."""
    summary: Any
    """pandas DataFrame, per scenario, latency and method (``summary.csv``); None if no trial finished."""
    tasks: int
    resumed: int
    """Trial runs that were already done in ``out_dir`` and not run again."""
    runs_done: int = 0
    """Trial runs finished (resumed ones included)."""
    out_dir: Path | None = None
    written: list[Path] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    figures_error: str | None = None
    interrupted: str = ""
    rows: int | None = None
    """Rows of ``trials.csv`` (None: ``len(trials)``)."""
    failed_rows: int | None = None
    """Rows whose trial failed (None: counted in :attr:`trials`)."""
    first_error: str = ""
    """The error of the first failed row of ``trials.csv`` (``""``: none failed)."""
    trials_loader: Callable[[], Any] | None = field(default=None, repr=False, compare=False)
    """Reads the trials table (from ``out_dir``'s ``trials.jsonl``) for :attr:`trials`."""

    @property
    def trials(self):
        """pandas DataFrame, one row per trial and latency (``trials.csv``); empty if none finished.
        Read from ``trials.jsonl`` at the first call when not held (it holds every trial)."""
        if self._trials is None and self.trials_loader is not None:
            self._trials = self.trials_loader()
        return self._trials

    @property
    def failed(self) -> int:
        """Rows whose trial failed (``error`` set)."""
        if self.failed_rows is not None:
            return self.failed_rows
        if self.trials is None or len(self.trials) == 0:
            return 0
        return int((self.trials["error"] != "").sum())

    def failures(self) -> tuple[int, str]:
        """``(rows, first)``: the rows of ``trials.csv`` and the error of its first failed row (as counted
        when the tables were written, else from the trials table); call it when :attr:`failed`."""
        if self.rows is not None:
            return self.rows, self.first_error
        trials = self.trials
        return len(trials), trials.loc[trials["error"] != "", "error"].iloc[0]


def load_sweep_file(path: Path) -> dict:
    """The ``[sweep]`` table of a sweep file, with scenario paths made relative to the file."""
    raw = load_toml(Path(path))
    unknown = sorted(set(raw) - {"sweep"})
    if unknown:
        raise InputError(f"{path}: {unknown[0]}: unknown table (expected [sweep])")
    if not isinstance(raw.get("sweep", {}), dict):
        raise InputError(f"{path}: sweep: expected a table")
    base = dict(raw.get("sweep", {}))
    cfg_dir = Path(path).parent
    # scenario paths in a sweep file are relative to it, like the paths in a scenario file
    if isinstance(base.get("scenarios"), list):
        base["scenarios"] = [
            s if (not isinstance(s, str) or s in BUILTIN_SCENARIOS) else str(cfg_dir / s) for s in base["scenarios"]
        ]
    if isinstance(base.get("latency"), dict):
        base["latency"] = _latency_table(path, base, dict(base["latency"]))
    return base


def _numbers(value) -> list[float] | None:
    """A TOML number or list of numbers as floats (None: something else, for the type check to report)."""
    items = value if isinstance(value, list) else [value]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
        return [float(v) for v in items]
    return None


def _latency_table(path: Path, sweep: dict, lat: dict) -> dict:
    """``[sweep.latency]`` as :func:`from_mapping` reads it: ``median_ms`` a number or a list, ``file``
    relative to the sweep file; ``latency_ms`` beside an empirical latency, or beside a different
    ``median_ms``, refused here (where it is known that both were written)."""
    if isinstance(lat.get("file"), str) and lat["file"]:
        lat["file"] = str(Path(path).parent / lat["file"])
    if "median_ms" in lat and not isinstance(lat["median_ms"], list) and _numbers(lat["median_ms"]) is not None:
        lat["median_ms"] = [lat["median_ms"]]
    if lat.get("kind") == "empirical" and "latency_ms" in sweep:
        raise InputError(
            f"{path}: sweep.latency_ms: cannot be combined with an empirical latency (the grid is one point, the "
            "file's median): remove it"
        )
    if "median_ms" in lat and "latency_ms" in sweep:
        a, b = _numbers(lat["median_ms"]), _numbers(sweep["latency_ms"])
        if a is not None and b is not None and a != b:
            raise InputError(
                f"{path}: sweep.latency.median_ms: {_ms(a)} differs from sweep.latency_ms {_ms(b)} (each latency is "
                "a median: give one of them)"
            )
    return lat


def sweep_config_from_file(path: Path | None) -> SweepConfig:
    """A :class:`SweepConfig` from a sweep file (None: the defaults)."""
    if path is None:
        return SweepConfig()
    return from_mapping(SweepConfig, load_sweep_file(path), source=str(path), prefix="sweep")


EMPIRICAL_GRID = "an empirical latency's grid is one point, its file's median: drop --latency-ms"


def override_latency(current: LatencySpec, changes: dict, grid_given: bool) -> LatencySpec | None:
    """The latency ``changes`` (keys of :class:`LatencySpec`) make of ``current`` (None: no changes, the
    current one stays). A kind other than the current one's starts from the defaults (its sigma or file
    belong to its kind); the changes replace its keys. A bad value is a ``FieldError`` of its key, a grid
    (``grid_given``) with an empirical latency one of ``latency_ms``."""
    if not changes:
        return None
    base = current if changes.get("kind", current.kind) == current.kind else LatencySpec()
    if changes.get("kind", base.kind) == "empirical" and grid_given:
        raise FieldError("latency_ms", EMPIRICAL_GRID)
    return dataclasses.replace(base, **changes)


def override_config(
    config: SweepConfig, changes: dict, operator: dict, latency: LatencySpec | None, grid_given: bool
) -> SweepConfig:
    """``config`` with ``changes`` (keys of :class:`SweepConfig`; ``kinematics`` may be its kind alone),
    ``operator`` (keys of its :class:`OperatorSpec`) and ``latency`` (from :func:`override_latency`; None:
    unchanged) applied. An empirical latency's grid is its file's median; a file's empirical latency
    changed to another kind without a grid (``grid_given``) has the default grid. A bad value is a
    ``FieldError`` of its key."""
    changes = dict(changes)
    if isinstance(changes.get("kinematics"), str):  # a flag gives the kind
        changes["kinematics"] = dataclasses.replace(config.kinematics, kind=changes["kinematics"])
    if latency is not None:
        changes["latency"] = latency
        if latency.kind == "empirical":
            changes["latency_ms"] = (latency.file_median_ms,)  # its grid (a given grid refused above)
        elif config.latency.kind == "empirical" and not grid_given:
            changes["latency_ms"] = DEFAULT_LATENCY_MS  # not the file's median: the default grid
    elif config.latency.kind == "empirical" and grid_given:
        raise FieldError("latency_ms", EMPIRICAL_GRID)
    if operator:
        changes["operator"] = dataclasses.replace(config.operator, **operator)
    return dataclasses.replace(config, **changes)


def config_fingerprint(config: SweepConfig, scenarios) -> dict:
    """The resume fingerprint of a sweep (:func:`~lavqa_sumo.study.records.fingerprint`). The latency
    table is left out while it is the default (fixed), so every folder of sweeps from before it existed
    resumes; a drawn latency is in it by its settings and, for a file, by the file's sha256 (not its
    path: the same delays from another folder are the same sweep). ``ssm`` is left out while it is the
    default (on): the device only observes, so the trials' outcomes are those of folders from before it
    (whose rows lack the ``ssm_*`` columns until rerun with ``--fresh``)."""
    d = json.loads(json.dumps(dataclasses.asdict(config), default=str))
    if config.kinematics == KinematicsSpec():  # folders from before it resume
        del d["kinematics"]
    if config.latency == LatencySpec():
        del d["latency"]
    else:
        d["latency"].pop("file", None)
    if config.ssm:
        del d["ssm"]
    if config.operator.latency_placement == "decision":  # as before the placement existed
        d["operator"].pop("latency_placement", None)
    if not set(config.methods) & {"ttc", "ttc_lavqa"}:  # theta changes no row of the other methods
        d["operator"].pop("ttc_threshold_s", None)
    return fingerprint(d, scenarios, __version__)


def load_scenarios(config: SweepConfig) -> list[Scenario]:
    """Every scenario of the sweep, loaded and checked (before any simulation)."""
    scenarios = [load_scenario(s) for s in config.scenarios]
    if config.obstacle_speed != "variable":  # no driver model (the prediction is as loaded)
        sumo = config.obstacle_speed == "sumo"
        scenarios = [
            dataclasses.replace(
                s,
                spec=dataclasses.replace(
                    s.spec, obstacle=dataclasses.replace(s.spec.obstacle, accel_sd_mps2=0.0, sumo_driven=sumo)
                ),
            )
            for s in scenarios
        ]
    scenarios = [with_kinematics(s, config.kinematics) for s in scenarios]
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise InputError(
            f"--scenario: two scenarios share the name {sorted(n for n in names if names.count(n) > 1)[0]!r}"
        )
    return scenarios


def _versions() -> dict:
    out: dict[str, str | None] = {"lavqa_sumo": __version__, "python": platform.python_version()}
    for dist in ("eclipse-sumo", "libsumo", "sumolib", "numpy", "pandas", "scipy", "filterpy", "numba", "llvmlite"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def _figures_job(job: dict) -> list[str]:
    """The figures, in a worker process (they rerun trials with libsumo)."""
    from lavqa_sumo.study.figures import save_question_images, write_study_figures

    opts: FigureOptions = job["options"]
    paths = write_study_figures(job["out"], job["scenarios"], job["trials"], job["seed"], job["operator"], gif=opts.gif)
    if opts.save_questions:
        paths += save_question_images(
            job["out"], job["scenarios"], job["trials"], job["seed"], job["operator"], job["methods"], job["latency_ms"]
        )
    return [str(p) for p in paths]


def run_sweep(
    config: SweepConfig,
    out_dir: Path | str | None = None,
    executor: str = "processes",
    *,
    dask_scheduler: str | None = None,
    fresh: bool = False,
    figures: FigureOptions | None = None,
    on_start: Callable[[int], None] | None = None,
    on_trial: Callable[[], None] | None = None,
    on_notice: Callable[[str], None] | None = None,
    provenance: dict | None = None,
) -> SweepResult:
    """Run the sweep ``config`` and return its tables.

    ``out_dir``: where the tables, records and figures go (None: nothing is written, no figures; the
    trials run from a scratch folder). ``executor``: ``"processes"`` (worker processes on this machine)
    or ``"dask"`` (a LocalCluster of ``config.workers`` processes, or ``dask_scheduler``).
    ``on_start(n)`` is called with the number of trial runs to do, ``on_trial()`` after each one,
    ``on_notice(text)`` with what a user should
    know (resuming); ``provenance`` (``argv``, ``config_file``) goes into ``config.json``.
    Bad input raises :class:`~lavqa_sumo.core.config.InputError` before anything is written.
    """
    if executor not in ("processes", "dask"):
        raise InputError(f"--executor: must be processes or dask, got {executor!r}")
    if dask_scheduler and executor != "dask":
        raise InputError("--dask-scheduler: runs on Dask; it cannot be combined with --executor processes")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError('--executor dask: Dask is not installed (pip install "lavqa_sumo[dask]")') from None
    figures = figures if figures is not None else FigureOptions()
    if figures.save_questions and config.latency.drawn:
        raise InputError(
            "--save-questions: the question images rerun each trial with a fixed tau; they cannot show a drawn "
            f"latency ({config.latency.describe()})"
        )
    scenarios = load_scenarios(config)  # every input checked before any simulation
    if dask_scheduler:  # a refused cluster is bad input too: found before the output folder is touched
        from lavqa_sumo.study.executor import check_dask_scheduler

        check_dask_scheduler(dask_scheduler)
    names = [s.name for s in scenarios]
    scratch = None
    if out_dir is None:
        scratch = tempfile.TemporaryDirectory(prefix="lavqa_sweep_")
        out = Path(scratch.name)
    else:
        out = Path(out_dir)
    try:
        if out.exists() and not out.is_dir():
            raise InputError(f"{out}: --out exists and is not a folder")
        fp = config_fingerprint(config, scenarios)
        old = read_run(out)
        if old is not None and old != fp and not fresh:
            what = "; ".join(differences(old, fp))
            raise InputError(
                f"{out}: holds a sweep with another configuration ({what}); rerun with --fresh to "
                f"discard its trials, or choose another --out"
            )
        return _run(
            config,
            scenarios,
            names,
            out,
            executor,
            dask_scheduler,
            fresh,
            figures,
            fp,
            (on_start, on_trial, on_notice),
            provenance or {},
            keep_files=scratch is None,
        )
    finally:
        if scratch is not None:
            scratch.cleanup()


def _batches(items: Iterator[Task], size: int) -> Iterator[list[Task]]:
    """``items`` in lists of at most ``size``."""
    while batch := list(islice(items, size)):
        yield batch


def _run(
    config: SweepConfig,
    scenarios,
    names,
    out: Path,
    executor: str,
    dask_scheduler,
    fresh: bool,
    figures: FigureOptions,
    fp: dict,
    callbacks,
    provenance: dict,
    keep_files: bool,
) -> SweepResult:
    import pandas as pd

    on_start, on_trial, on_notice = callbacks
    out.mkdir(parents=True, exist_ok=True)
    records = TrialRecords(out)
    if fresh:
        records.remove()
    write_run(out, fp)
    grid = TaskGrid(config, names)
    found = index_records(records, grid)  # which runs are done: one byte per run, not their rows
    done = found.done
    resumed = int(done.sum())
    todo = grid.n_tasks - resumed
    workers = config.workers or os.cpu_count() or 1
    workers = max(1, min(workers, max(1, todo)))
    effective = {
        "package": "lavqa_sumo",
        "version": __version__,
        "versions": _versions(),
        "machine": machine(),  # the compiled kernels' last bits follow the CPU (lavqa_sumo.core.machine)
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "argv": list(provenance.get("argv", [])),
        "config_file": display_path(Path(provenance["config_file"])) if provenance.get("config_file") else None,
        "sweep": {
            **dataclasses.asdict(config),
            "workers_used": workers,
            "tasks": grid.n_tasks,
            "executor": executor,
            "dask_scheduler": dask_scheduler,
            "resumed_tasks": resumed,
        },
        "scenarios": [scenario_summary(s) for s in scenarios],
        "sumo_options": {s.name: sumo_options(config.step_s, 0, s.spec.maneuver.duration_s) for s in scenarios},
        "sumo_options_note": "--seed is each trial's seed (column seed of trials.csv), not the 0 shown",
    }
    written = [atomic_write_text(out / "config.json", json.dumps(effective, indent=2, default=str) + "\n")]
    if found.records and on_notice:
        on_notice(f"resuming: {resumed} of {grid.n_tasks} trial runs already in {out / RECORDS_FILE}")

    if on_start:
        on_start(todo)

    finished = 0

    def run_batch(batch: list[Task]) -> None:
        """Run a batch of trials; each one's rows go to ``trials.jsonl`` as it finishes, and nowhere else."""
        keys = [task_key_of(t) for t in batch]

        def on_done(j: int, rows, error) -> None:
            nonlocal finished
            if error is not None:
                rows = failure_rows(batch[j], error)
            records.append(keys[j], rows)
            finished += 1
            if on_trial:
                on_trial()

        if executor == "dask":
            from lavqa_sumo.study.executor import run_dask

            try:
                run_dask(
                    batch,
                    run_task,
                    on_done,
                    scheduler=dask_scheduler,
                    workers=workers,
                    keys=[f"lavqa-trial-{k}" for k in keys],
                    timeout_s=config.trial_timeout_s,
                )
            except OSError as exc:  # no scheduler at that address
                raise InputError(str(exc).replace("\n", " ")) from None
        else:
            from lavqa_sumo.study.executor import run_isolated

            run_isolated(
                batch,
                run_task,
                on_done,
                workers=workers,
                timeout_s=config.trial_timeout_s,
                groups=[(t.scenario.name, t.trial) for t in batch],  # a trial's runs share its reference
            )

    interrupted = ""
    try:
        # the trials still to run, made as they are handed out
        pending = (t for pos, t in enumerate(iter_tasks(config, scenarios)) if not done[pos])
        for batch in _batches(pending, BATCH_TASKS):
            run_batch(batch)
    except KeyboardInterrupt:
        interrupted = "trials"
    finally:
        records.close()

    runs_done = resumed + finished
    tables = build_tables(records, grid, out / "trials.csv" if keep_files else None)
    counts = (grid.n_tasks, resumed, runs_done, out if keep_files else None, written)
    if not tables.rows:
        return SweepResult(pd.DataFrame(), None, *counts, interrupted=interrupted)
    summary = tables.summary
    result = SweepResult(
        None if keep_files else load_trials_frame(records, config, scenarios),  # the scratch folder goes
        summary,
        *counts,
        interrupted=interrupted,
        rows=tables.rows,
        failed_rows=tables.failed,
        first_error=tables.first_error,
        trials_loader=(lambda: load_trials_frame(records, config, scenarios)) if keep_files else None,
    )
    if not keep_files:
        return result
    from lavqa_sumo.study.report import plot_collision_rates, summary_markdown

    written.append(out / "trials.csv")
    written.append(atomic_write_text(out / "summary.csv", csv_text(summary)))
    written.append(atomic_write_text(out / "summary.md", summary_markdown(summary) + "\n"))
    png = out / "collision_rate_vs_latency.png"
    with atomic_path(png) as tmp:
        plot_collision_rates(summary, tmp)
    written.append(png)
    if interrupted or not (config.obstacle and figures.study):
        return result
    from lavqa_sumo.study.executor import run_isolated

    job = {
        "out": out,
        "scenarios": scenarios,
        "trials": tables.representative,  # the rows the figures' choice of trial reads, not the whole table
        "seed": config.seed,
        "operator": config.operator,
        "options": figures,
        "methods": config.methods,
        "latency_ms": config.latency_ms,
    }

    def got_figures(_, paths, error):
        result.figures = [Path(p) for p in (paths or [])]
        result.figures_error = error

    try:
        run_isolated([job], _figures_job, got_figures, workers=1)
    except KeyboardInterrupt:
        result.interrupted = "figures"
    return result
