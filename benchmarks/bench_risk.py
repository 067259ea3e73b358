"""Benchmark of lavqa_sumo.risk.collision_probability: batched and scalar, against Monte Carlo.

    python benchmarks/bench_risk.py

Prints microseconds per evaluation (fastest of 9 repeats) for a 40-step horizon x 3 modes in one batched
call at three heading uncertainties: the default path (the numba-compiled kernel when
``lavqa_sumo.core.jit.JIT``, else the numpy reference), the numpy reference, and a vectorised 1000-sample
Monte Carlo of the same cases (the cheapest sampling estimate, with RMSE ~0.015), with the ratio MC / default;
then a single scalar call and the first call's time in this process (numba's compile, or its cached load).
"""

from __future__ import annotations

import time

import numpy as np

from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk.collision import _batch, collision_probability, collision_probability_batch
from lavqa_sumo.risk.ekf import CTRVTracker
from lavqa_sumo.risk.prediction import predict_mixture
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec, observe
from lavqa_sumo.sim.network import Path

EGO_SIZE = (4.6, 1.9)
OBSTACLE_SIZE = (4.5, 1.8)


def timed(fn, repeats=9, number=40):
    """Seconds per call: the fastest of ``repeats`` runs (the least disturbed by a noisy machine)."""
    fn()
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t) / number)
    return min(runs)


def horizon_case(heading_sd, coupling):
    """Ego driving east at 10 m/s, an oncoming obstacle in 3 modes (lateral offsets), 40 steps of 0.01 s.

    ``coupling`` is the correlation of the obstacle's x with its heading (0 for the covariances the
    along-path prediction produces).
    """
    t = np.arange(40) * 0.01
    ego = np.column_stack([5.0 + 10.0 * t, np.full(40, -1.6), np.zeros(40)])
    means = np.stack(
        [np.column_stack([18.0 - 12.0 * t, np.full(40, 1.6 - 1.2 * j), np.full(40, np.pi)]) for j in range(3)]
    )
    sd = np.array([0.9, 0.55, heading_sd])
    corr = np.array([[1.0, 0.2, coupling], [0.2, 1.0, coupling / 3], [coupling, coupling / 3, 1.0]])
    cov = corr * np.outer(sd, sd)
    return ego, np.broadcast_to(ego, (3, 40, 3)), means, np.broadcast_to(cov, (3, 40, 3, 3))


def tracked_case():
    """As LICP uses it: an EKF that tracked an oncoming car for 2 s at 100 Hz (default noise), its
    three-mode prediction (one mode per path of a junction ahead, here parallel) 0.4 s ahead over a
    40-step horizon, against an ego merging into the car's lane: probabilities from 0 to near 1."""
    rng = np.random.default_rng(0)
    perception, tracking = PerceptionSpec(), TrackingSpec()
    f = None
    for k in range(200):
        z = observe(40.0 - 0.12 * k, 1.6, np.pi, 12.0, perception, rng)
        if f is None:
            f = CTRVTracker(z, perception, tracking)
        else:
            f.step(z, 0.01)
    paths = [Path.from_points(["L"], [(100.0, 1.6 + dy), (-100.0, 1.6 + dy)]) for dy in (0.0, -1.6, -3.2)]
    t = 0.4 + np.arange(40) * 0.01
    mix = predict_mixture(f.x, f.P, paths, t)
    ego = np.column_stack([4.0 + 10.0 * t, np.linspace(-0.8, 0.4, 40), np.full(40, 0.1)])
    return np.broadcast_to(ego, (3, 40, 3)), mix.means, mix.covs, float(np.sqrt(mix.covs[0, -1, 2, 2]))


def mc_batch(ego, means, covs, n=1000, seed=0):
    """Monte Carlo with n samples per evaluation and a lean separating-axis test (4 axes, projected radii)."""
    rng = np.random.default_rng(seed)
    m, c = means.reshape(-1, 3), covs.reshape(-1, 3, 3)
    e = np.broadcast_to(ego, means.shape).reshape(-1, 3)
    z = rng.standard_normal((m.shape[0], n, 3))
    s = m[:, None, :] + np.einsum("bij,bnj->bni", np.linalg.cholesky(c), z)
    tx, ty = s[..., 0] - e[:, None, 0], s[..., 1] - e[:, None, 1]
    ae, ao = e[:, None, 2], s[..., 2]
    (le, we), (lo, wo) = np.multiply(EGO_SIZE, 0.5), np.multiply(OBSTACLE_SIZE, 0.5)
    ce, se, co, so = np.cos(ae), np.sin(ae), np.cos(ao), np.sin(ao)
    cd, sd = np.abs(ce * co + se * so), np.abs(se * co - ce * so)  # |cos|, |sin| of the relative heading
    sep = np.abs(tx * ce + ty * se) > le + lo * cd + wo * sd
    sep |= np.abs(-tx * se + ty * ce) > we + lo * sd + wo * cd
    sep |= np.abs(tx * co + ty * so) > lo + le * cd + we * sd
    sep |= np.abs(-tx * so + ty * co) > wo + le * sd + we * cd
    return (~sep).mean(axis=1)


def main() -> int:
    t0 = time.perf_counter()
    collision_probability_batch((0.0, 0.0, 0.0), EGO_SIZE, (3.0, 1.0, 0.3), np.diag([1.0, 1.0, 0.01]), OBSTACLE_SIZE)
    first = time.perf_counter() - t0
    default = "compiled (numba)" if JIT else "numpy (LAVQA_SUMO_JIT=0 or no numba)"
    print(f"collision_probability, 40-step horizon x 3 modes = 120 evaluations per call; default path: {default}")
    print(
        f"{'x-heading corr':>15} {'heading sd [rad]':>17} {'default [us/eval]':>18} {'numpy [us/eval]':>16} "
        f"{'MC 1e3 [us/eval]':>17} {'MC / default':>13}"
    )

    def row(label, sd_label, ego_b, means, covs, note=""):
        exact = timed(lambda: collision_probability_batch(ego_b, EGO_SIZE, means, covs, OBSTACLE_SIZE)) / 120
        ref = timed(lambda: _batch(ego_b, EGO_SIZE, means, covs, OBSTACLE_SIZE, False), number=10) / 120
        mc = timed(lambda: mc_batch(ego_b, means, covs), number=5) / 120
        print(
            f"{label:>15} {sd_label:>17} {exact * 1e6:>18.2f} {ref * 1e6:>16.2f} {mc * 1e6:>17.2f} "
            f"{mc / exact:>12.1f}x{note}"
        )

    for coupling in (0.0, 0.3):
        for sd in (0.02, 0.1, 0.3):
            _, ego_b, means, covs = horizon_case(sd, coupling)
            row(f"{coupling:.1f}", f"{sd:.2f}", ego_b, means, covs)
    ego_b, means, covs, sd = tracked_case()
    row("as in LICP", f"{sd:.3f}", ego_b, means, covs, "   (EKF after 2 s, 3-mode prediction 0.4 s ahead)")
    args = ((0.0, 0.0, 0.0), EGO_SIZE, (3.0, 1.0, 0.3), np.diag([1.0, 1.0, 0.01]), OBSTACLE_SIZE)
    scalar = timed(lambda: collision_probability(*args), number=500)
    print(f"single scalar call: {scalar * 1e6:.1f} us")
    print(f"first call in this process: {first:.2f} s (numba's compile, or its load from the on-disk cache)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
