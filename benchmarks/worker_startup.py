"""What a sweep's worker process costs before its trials, and what the fork server saves.

    python benchmarks/worker_startup.py [--repeats 3]

Each figure is measured in fresh processes (nothing imported or loaded before):

1. the imports a worker needs (``lavqa_sumo.study.tasks``): numpy, scipy.special and numba first, then
   filterpy's on top (it brings scipy.stats), then the rest;
2. a worker's first trial against its second and third (the first loads libsumo, numba's cached kernels
   and the scenario's reference run);
3. a small sweep (8 trial runs, 2 workers, ``run_isolated``) run twice in one process (as the tests and
   the sensitivity study run several), with workers spawned afresh against workers forked from the
   preloaded fork server (:func:`lavqa_sumo.study.executor._context`): wall time of the whole process
   and of each run, interleaved repeats.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

IMPORTS = """
import time
t = time.perf_counter(); import numpy, scipy.special, numba; a = time.perf_counter() - t
t = time.perf_counter(); import filterpy.kalman; b = time.perf_counter() - t
t = time.perf_counter(); import lavqa_sumo.study.tasks; c = time.perf_counter() - t
print(f"{a + b + c:.3f} {a:.3f} {b:.3f}")
"""

TRIALS = """
import time
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.sumo import process_simulator
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed
sim, s = process_simulator(), load_scenario("right_turn")
out = []
for i in range(3):
    t = time.perf_counter()
    run_trial(sim, s, TrialConfig("lavqa", 300.0, i, trial_seed(21, s.name, i)))
    out.append(time.perf_counter() - t)
print(" ".join(f"{x:.3f}" for x in out))
"""

SWEEP = """
import multiprocessing, sys
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.study import executor
from lavqa_sumo.study.tasks import Task, run_task
from lavqa_sumo.study.trial import trial_seed
if sys.argv[1] == "spawn":
    executor._context = lambda: multiprocessing.get_context("spawn")
s = load_scenario("right_turn")
tasks = [Task(s, m, 300.0, i, trial_seed(21, s.name, i)) for m in ("proceed", "baseline") for i in range(4)]
import time
errors, walls = [], []
for _ in range(2):
    t = time.perf_counter()
    executor.run_isolated(tasks, run_task, lambda i, r, e: errors.append(e) if e else None, workers=2)
    walls.append(time.perf_counter() - t)
assert not errors, errors
print(" ".join(f"{w:.2f}" for w in walls))
"""


def run(code: str, *args: str) -> str:
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, check=True)
    return done.stdout.strip()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python benchmarks/worker_startup.py", description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args(argv)
    for r in range(args.repeats):
        total, base, filterpy = run(IMPORTS).split()
        print(
            f"imports, fresh process {r + 1}: lavqa_sumo.study.tasks {total} s in all; of it numpy, scipy.special "
            f"and numba {base} s, then filterpy (with scipy.stats) {filterpy} s"
        )
    for r in range(args.repeats):
        first, second, third = run(TRIALS).split()
        print(f"lavqa trials in a fresh process {r + 1}: first {first} s, second {second} s, third {third} s")
    for r in range(args.repeats):
        for how in ("spawn", "forkserver"):
            t = time.perf_counter()
            first, second = run(SWEEP, how).split()
            print(
                f"8 trial runs, 2 workers, {how:10s} (repeat {r + 1}): the process {time.perf_counter() - t:.2f} s "
                f"wall; in it the first run_isolated {first} s, a second one in the same process {second} s"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
