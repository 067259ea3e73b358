"""What a Dask worker's first trial costs inside its time limit, with the worker's imports before the
limit's clock starts and inside it.

    python benchmarks/dask_first_trial.py [--repeats 3]

``--trial-timeout-s`` counts from when a worker announces that it starts a trial
(:func:`lavqa_sumo.study.executor._announced`). A fresh worker has imported only what unpickling the
trial needs; the rest (libsumo, the tracker's filterpy and scipy.stats, numba's set-up) it imports on its
first trial. ``_announced`` imports :data:`lavqa_sumo.study.executor.PRELOAD_MODULE` before it
announces; before that change the imports fell inside the first trial's clock. This runs the fault
tests' small sweep (right_turn, 300 ms, ``proceed`` and ``baseline``, 3 trials, seed 21: 6 trial runs)
on a fresh 2-worker ``LocalCluster`` (:func:`lavqa_sumo.study.executor.start_local_cluster`) per run,
both ways, alternating, and prints what each trial run's clock would show (imports inside: from the call
of the trial to its return; imports before: the same after the import), each worker's first apart from
the rest. The numba kernels are compiled and cached first, so neither way compiles.
"""

from __future__ import annotations

import argparse
import statistics
import time


def _timed(task, before: bool):
    """On the worker: the trial run and how long its clock ran [s] (pickled by value, from ``__main__``)."""
    import importlib

    from lavqa_sumo.study.executor import PRELOAD_MODULE
    from lavqa_sumo.study.tasks import run_task

    if before:
        importlib.import_module(PRELOAD_MODULE)
    t0 = time.perf_counter()
    rows = run_task(task)
    return rows, time.perf_counter() - t0, __import__("os").getpid()


def _run(tasks, before: bool) -> tuple[list[float], list[float]]:
    from functools import partial

    from lavqa_sumo.study.executor import run_dask, start_local_cluster
    from lavqa_sumo.study.tasks import task_key_of

    got: list[tuple[float, int]] = []
    with start_local_cluster(2) as cluster:

        def done(i, result, error):
            assert error is None, error
            got.append((result[1], result[2]))

        run_dask(
            tasks,
            partial(_timed, before=before),
            done,
            scheduler=cluster.scheduler_address,
            keys=[f"b-{task_key_of(t)}" for t in tasks],
        )
    first, rest, seen = [], [], set()
    for seconds, pid in got:  # in the order they came back: a worker's first is its first to come back
        (rest if pid in seen else first).append(seconds)
        seen.add(pid)
    return first, rest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2, help="runs of each variant, alternating (default 2)")
    args = parser.parse_args(argv)

    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.sweep import SweepConfig, load_scenarios
    from lavqa_sumo.study.tasks import build_tasks
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    scenario = load_scenario("right_turn")  # compile and cache the kernels, as the tests' warm_kernels does
    run_trial(process_simulator(), scenario, TrialConfig("baseline", 300.0, 0, trial_seed(21, scenario.name, 0)))
    config = SweepConfig(
        scenarios=("right_turn",), latency_ms=(300.0,), methods=("proceed", "baseline"), trials=3, seed=21
    )
    tasks = build_tasks(config, load_scenarios(config))
    firsts: dict[bool, list[float]] = {True: [], False: []}
    rests: dict[bool, list[float]] = {True: [], False: []}
    names = {False: "imports inside the clock", True: "imports before the clock"}
    for r in range(args.repeats):
        for before in (False, True):
            first, rest = _run(tasks, before)
            firsts[before] += first
            rests[before] += rest
            print(
                f"repeat {r + 1}, {names[before]}: first trials {[round(x, 2) for x in first]} s, "
                f"the rest {[round(x, 2) for x in rest]} s",
                flush=True,
            )
    for before in (False, True):
        print(
            f"{names[before]}: a worker's first trial max {max(firsts[before]):.2f} s "
            f"(median {statistics.median(firsts[before]):.2f} s), its later trials max {max(rests[before]):.2f} s"
        )
    slowest = {b: max(firsts[b] + rests[b]) for b in (False, True)}
    print(
        f"slowest trial run's clock: {slowest[False]:.2f} s with the imports inside, {slowest[True]:.2f} s with "
        f"them before ({slowest[False] / slowest[True]:.1f}x); the tests' 8 s limit is {8 / slowest[True]:.1f}x it"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
