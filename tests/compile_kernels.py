"""Compile the package's numba kernels once, before the test processes start (``.ci/run``).

The kernels are compiled with ``cache=True``: the first process to call one writes it to ``__pycache__``
and every later process loads it. In a fresh clone nothing is there yet, and the suite's processes (the
test processes, their sweeps' workers, the console's simulation) each compile the same kernels at the same
time, 16-19 s of CPU each on the 2-core machine (docs/performance.md). One trial of every method and the console's own
warm-up (a LAVQA trial with a LICOM), in this one process, compile them once (two processes split by
method took as long: their kernels are mostly the same).

Run: ``python tests/compile_kernels.py``; it prints how long it took.
"""

from __future__ import annotations

import time


def main() -> int:
    t0 = time.perf_counter()
    from lavqa_sumo.console.runner import _warm_up
    from lavqa_sumo.decision.methods import method_names
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    scenario = load_scenario("right_turn")
    methods = method_names()
    for method in methods:
        run_trial(process_simulator(), scenario, TrialConfig(method, 300.0, 0, trial_seed(21, scenario.name, 0)))
    _warm_up(scenario)
    took = time.perf_counter() - t0
    print(f"compiled the kernels: {len(methods)} trials and the console's warm-up in {took:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
