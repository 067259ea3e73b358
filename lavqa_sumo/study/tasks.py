"""A sweep's unit of work: one trial of one scenario, method and latency, run in a worker process.

Trial ``i`` of a scenario has the same seed, hence the same start conditions, for every method and
latency (paired comparison). A latency-free method (``MethodInfo.latency_free``) runs once per trial
and its row stands for every latency of the sweep.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from lavqa_sumo.decision.methods import REGISTRY, OperatorSpec
from lavqa_sumo.scenario.load import Scenario
from lavqa_sumo.sim.boundary import STEP_S
from lavqa_sumo.study.latency import LatencySpec
from lavqa_sumo.study.records import task_key
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

__all__ = ["Task", "iter_tasks", "build_tasks", "run_task", "failure_rows", "task_key_of", "FAULT_ENV"]

FAULT_ENV = "LAVQA_SUMO_FAULT"
"""Fault injection: ``LAVQA_SUMO_FAULT=scenario:method:trial`` makes the worker running that trial die
of SIGSEGV (to check a sweep's, or a cluster's, crash recovery); ``hang:scenario:method:trial`` makes it
hang, as a SUMO stuck in a step would (to check ``--trial-timeout-s``)."""


@dataclass(frozen=True)
class Task:
    """One trial to run; the key ``(scenario, method, latency_ms, trial)`` is unique in a sweep.

    ``latencies_ms``: the rows of ``trials.csv`` this run stands for (all the sweep's latencies for a
    latency-free method, else just ``latency_ms``). ``latency``: the sweep's latency distribution when
    it is drawn (``latency_ms`` its median), None for the paper's fixed tau; it carries an empirical
    file's name and sha256, not its delays (each worker reads the file once, :meth:`LatencySpec.model`).
    """

    scenario: Scenario
    method: str
    latency_ms: float
    trial: int
    seed: int
    obstacle: bool = True
    step_s: float = STEP_S
    operator: OperatorSpec = OperatorSpec()
    latencies_ms: tuple[float, ...] = ()
    latency: LatencySpec | None = None
    ssm: bool = False
    """Equip the ego with SUMO's SSM device (``TrialConfig.ssm``, docs/ssm.md)."""
    warmup_cache: Path | None = None
    """A folder of saved warm-up states (``TrialConfig.warmup_cache``); None (the default, and what
    :func:`iter_tasks` gives today): every run steps its warm-up."""

    @property
    def trial_config(self) -> TrialConfig:
        return TrialConfig(
            method=self.method,
            latency_ms=self.latency_ms,
            trial=self.trial,
            seed=self.seed,
            with_obstacle=self.obstacle,
            step_s=self.step_s,
            operator=self.operator,
            latency=self.latency.model(self.latency_ms) if self.latency is not None else None,
            ssm=self.ssm,
            warmup_cache=self.warmup_cache,
        )

    @property
    def rows_latencies_ms(self) -> tuple[float, ...]:
        return self.latencies_ms or (self.latency_ms,)


def iter_tasks(config, scenarios: list[Scenario]) -> Iterator[Task]:
    """All trials of a :class:`~lavqa_sumo.study.sweep.SweepConfig`, one at a time (a sweep of 10^5 trials
    never holds them all), ordered so that one trial's methods and latencies are adjacent (they share a
    reference)."""
    lats = tuple(float(v) for v in config.latency_ms)
    latency = config.latency if config.latency.drawn else None
    for sc in scenarios:
        for i in range(config.trials):
            seed = trial_seed(config.seed, sc.name, i)
            for m in config.methods:
                rows = [lats] if REGISTRY[m].latency_free else [(lat,) for lat in lats]
                for r in rows:
                    yield Task(
                        sc, m, r[0], i, seed, config.obstacle, config.step_s, config.operator, r, latency, config.ssm
                    )


def build_tasks(config, scenarios: list[Scenario]) -> list[Task]:
    """:func:`iter_tasks` as a list."""
    return list(iter_tasks(config, scenarios))


def run_task(task: Task) -> list[dict]:
    """Run one trial in this process: its rows (one per latency it stands for); a failure becomes rows
    with ``error`` set (never an exception)."""
    from lavqa_sumo.sim.sumo import process_simulator

    fault = os.environ.get(FAULT_ENV, "")
    if fault == f"{task.scenario.name}:{task.method}:{task.trial}":
        os.kill(os.getpid(), signal.SIGSEGV)  # fault injection: this worker dies as a segfaulting SUMO would
    if fault == f"hang:{task.scenario.name}:{task.method}:{task.trial}":
        while True:  # fault injection: this worker hangs (only a kill ends it)
            time.sleep(3600)
    try:
        row = run_trial(process_simulator(), task.scenario, task.trial_config).row
    except Exception as exc:  # the row records it (SUMO's message as text: libsumo's exceptions do not pickle)
        return failure_rows(task, f"{type(exc).__name__}: {exc}")
    return [{**row, "latency_ms": float(lat)} for lat in task.rows_latencies_ms]


def failure_rows(task: Task, reason: str) -> list[dict]:
    """The rows of a trial that failed (an exception, or its worker process died), ``error`` = the reason."""
    row = {
        "scenario": task.scenario.name,
        "method": task.method,
        "latency_ms": task.latency_ms,
        "trial": task.trial,
        "seed": task.seed,
        "error": reason.replace("\n", " "),
    }
    return [{**row, "latency_ms": float(lat)} for lat in task.rows_latencies_ms]


def task_key_of(task: Task) -> str:
    return task_key(task.scenario.name, task.method, task.trial, task.rows_latencies_ms)
