"""The operator's cost per LICP evaluation in the loop, at several horizons: ``lavqa`` trials of the paper's
three scenarios, every call of the assess stage's LICP timed (its caches as SUMO's step leaves them, not a
warm microbenchmark). Runs on this version and on earlier ones (for a before/after in the same session:
``PYTHONPATH=<checkout of the earlier commit> python benchmarks/licp_per_evaluation.py``); ``--prune``
also times the branch and bound over the steps (this version's ``TrialConfig.prune_licp``) and reports the
share of its evaluations whose LICP is 0 or at least 1e-3 and the share of the horizon's steps it
evaluated in each.

    python benchmarks/licp_per_evaluation.py [--horizons-s 0.4 2 3] [--trials 6] [--prune]

``python -m lavqa_sumo.bench`` prints the same figures for this version.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--horizons-s", type=float, nargs="+", default=[0.4, 2.0, 3.0])
    p.add_argument("--trials", type=int, default=6)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--prune", action="store_true")
    args = p.parse_args(argv)

    import lavqa_sumo.study.stages.assess as assess_stage
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.decision.methods import OperatorSpec
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    real = assess_stage.latency_induced_collision_probability
    times: list[float] = []
    results: list[tuple[float, float]] = []  # (LICP, share of the steps evaluated)

    def timed(*a, **k):
        t0 = time.perf_counter()
        try:
            r = real(*a, **k)
        finally:
            times.append(time.perf_counter() - t0)
        results.append((r.value, float(np.isfinite(r.per_step).mean())))
        return r

    sim = process_simulator()
    scenarios = [load_scenario(n) for n in PAPER_SCENARIOS]
    assess_stage.latency_induced_collision_probability = timed
    print(f"{'LICP per evaluation, in the loop':<34}{'horizon':>9}{'evaluations':>13}{'mean':>10}{'median':>10}")
    for horizon_s in args.horizons_s:
        for pruned in (False, True) if args.prune else (False,):
            op = dataclasses.replace(OperatorSpec(), horizon_s=horizon_s)
            extra = {"prune_licp": True} if pruned else {}

            def config(sc, i):
                seed = trial_seed(args.seed, sc.name, i)
                return TrialConfig(method="lavqa", latency_ms=300.0, trial=i, seed=seed, operator=op, **extra)

            for sc in scenarios:  # untimed: the kernels and the road graph warm
                run_trial(sim, sc, config(sc, 0))
            times.clear()
            results.clear()
            for sc in scenarios:
                for i in range(args.trials):
                    run_trial(sim, sc, config(sc, i))
            t = np.asarray(times)
            label = "branch and bound" if pruned else "exhaustive"
            mean_ms, median_ms = 1e3 * t.mean(), 1e3 * np.median(t)
            print(f"{label:<34}{horizon_s:>7g} s{len(t):>13}{mean_ms:>7.3f} ms{median_ms:>7.3f} ms")
            if pruned:
                v, share = np.array(results).T
                zero, big = v == 0, v >= 1e-3
                print(
                    f"  LICP 0 in {zero.mean():.0%} of the evaluations (steps evaluated {share[zero].mean():.0%}), "
                    f">= 1e-3 in {big.mean():.0%} (steps evaluated {share[big].mean() if big.any() else np.nan:.0%})"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
