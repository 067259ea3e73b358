"""What SUMO's step between two of the loop's calls does to their cost: the tracker's per-step work (one
noisy observation, ``observe_with``, and one compiled EKF step, ``ctrv_ekf_step``) and one collision
probability of a 2 s horizon (``mixture_probabilities``, 3 modes x 20 steps) timed three ways, each call on
its own:

- hot: called again and again, nothing in between (a microbenchmark's figure);
- after a SUMO step: a ``lavqa`` trial of the left turn replayed into SUMO through the boundary, one call
  after each of its steps (the trial loop's situation);
- after a 32 MB sweep: a 32 MB array written between two calls (every cache level evicted, no SUMO).

    python benchmarks/cold_cache.py [--calls 3000]

Prints the median microseconds per call in each setting and their ratio to hot.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--calls", type=int, default=3000)
    p.add_argument("--seed", type=int, default=2026)
    args = p.parse_args(argv)

    from lavqa_sumo.risk.collision import mixture_probabilities
    from lavqa_sumo.risk.tracking import PerceptionSpec, ctrv_ekf_step, observe_with
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.boundary import PlaceEgo
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed, trial_setup, trial_steps

    rng = np.random.default_rng(args.seed)
    spec = PerceptionSpec()
    x = np.array([10.0, 5.0, 0.3, 8.0, 0.01])
    P = np.eye(5) * 0.5
    r = np.array([0.04, 0.04, 0.01, 0.04])
    z = np.array([10.1, 5.1, 0.31, 8.1])
    h = 20
    t = np.arange(h) * 0.1
    ego = np.stack([5.0 + 8.0 * t, np.zeros(h), np.zeros(h)], axis=1)
    modes = [np.stack([30.0 - 8.0 * t + k, 0.5 * np.ones(h) * k, np.full(h, np.pi)], axis=1) for k in range(3)]
    means = np.stack(modes)
    covs = np.broadcast_to(np.diag([0.5, 0.3, 0.01]), (3, h, 3, 3)).copy()
    sizes = (4.5, 1.9)

    def tracker():
        observe_with(10.0, 5.0, 0.3, 8.0, spec, *rng.standard_normal(4).tolist())
        ctrv_ekf_step(x, P, z, 0.05, r, 4.0, 0.25)

    def licp():
        mixture_probabilities(ego, sizes, means, covs, sizes)

    calls = {"tracker (observe + EKF step)": tracker, "collision probability, 3 x 20": licp}
    for f in calls.values():  # compile and warm
        for _ in range(50):
            f()

    def timed(f, between, n):
        out = np.empty(n)
        for i in range(n):
            between(i)
            t0 = time.perf_counter()
            f()
            out[i] = time.perf_counter() - t0
        return 1e6 * float(np.median(out))

    sweep = np.zeros(32 * 2**20 // 8)

    def flush(_i):
        sweep[:] += 1.0

    sim_wrap = process_simulator()
    sc = load_scenario("left_turn")
    seed = trial_seed(args.seed, sc.name, 0)
    result = run_trial(sim_wrap, sc, TrialConfig("lavqa", 300.0, 0, seed))
    rows = np.asarray(result.ego_commands, dtype=float).tolist()
    setup = trial_setup(sc, result.start, seed, True, 0.05, trial_steps(sc, result.reference, 0.05))

    print(f"{'median us per call':<34}{'hot':>8}{'after a SUMO step':>20}{'after 32 MB':>14}")
    for name, f in calls.items():
        hot = timed(f, lambda _i: None, args.calls)
        sumo_times = []
        done = 0
        while done < args.calls:  # the trial replayed as often as the calls need
            sim = sim_wrap.start(setup)
            try:
                n = min(len(rows), args.calls - done)

                def step(i, sim=sim):
                    x_, y_, h_, v_ = rows[i]
                    sim.command_ego(PlaceEgo(x_, y_, h_, v_))
                    sim.step()

                sumo_times.append((timed(f, step, n), n))
                done += n
            finally:
                sim.close()
        after_sumo = sum(m * n for m, n in sumo_times) / sum(n for _, n in sumo_times)
        cold = timed(f, flush, min(args.calls, 500))
        print(f"{name:<34}{hot:>8.1f}{after_sumo:>12.1f} ({after_sumo / hot:.1f}x){cold:>8.1f} ({cold / hot:.1f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
