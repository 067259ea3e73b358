"""The compiled risk kernels (numba) against their numpy references, and the fallback without numba.

``lavqa_sumo.risk.collision`` computes the batched collision probability and the LICOM's fast path in
numba-compiled loops when ``lavqa_sumo.core.jit.JIT``, and in its numpy reference otherwise
(``LAVQA_SUMO_JIT=0``, or no numba). Checked here:

* the kernel's special functions against scipy's: Owen's T within 5e-16 (absolute) over every method
  region of Patefield and Tandy's table, Phi within 3e-16 and Phi^-1 within 4e-15 (relative beyond |z| = 1;
  p down to 1e-300);
* the batched collision probability, compiled against the numpy reference, within 1e-12 (absolute) on 3000
  seeded random elements and on edge cases: exact heading, tiny and zero covariances, far obstacles, means
  on an edge, parallel sides (relative headings at multiples of pi/2), near-steps in heading, heading sds
  up to 2 rad (many kinks), strong correlations;
* the LICOM's fast path, compiled against its numpy reference, within 1e-12 per cell on synthetic scenes,
  with one thread and with several;
* one compiled signature whatever the callers' array layouts;
* the fallback: a fresh process with ``LAVQA_SUMO_JIT=0`` runs the numpy reference (no numba dispatcher)
  and gives the same numbers within 1e-12, so the existing risk tests, which run the default (compiled)
  path, and this one keep both paths tested.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.special import ndtr, ndtri, owens_t

import lavqa_sumo.risk.collision as risk
import lavqa_sumo.risk.licom as licom
from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk.licom import GridSpec, lane_poses, latency_induced_collision_map
from lavqa_sumo.risk.licp import TrackedObstacle

KERNEL_TOL = 1e-12
"""|compiled - numpy reference| bound on probabilities (both compute the same formulas; they differ in
rounding and in the special functions' last bits)."""

needs_jit = pytest.mark.skipif(not JIT, reason="numba not in use (LAVQA_SUMO_JIT=0 or not installed)")

SIZES = np.array([(3.5, 1.6), (4.6, 1.8), (4.5, 1.8), (5.5, 2.0), (8.5, 2.5), (12.0, 2.55)])


def _cov(rng, sx, sy, sh):
    """A random 3x3 covariance with position sds sx, sy, heading sd sh and random correlations (|rho| < 0.9)."""
    while True:
        r = rng.uniform(-0.9, 0.9, 3)
        corr = np.array([[1, r[0], r[1]], [r[0], 1, r[2]], [r[1], r[2], 1]])
        if np.linalg.eigvalsh(corr).min() > 0.02:
            break
    sd = np.array([sx, sy, sh])
    return corr * np.outer(sd, sd)


def random_elements(n, seed):
    """n seeded elements (ego pose, ego size, obstacle mean, covariance, obstacle size) covering near, touching,
    overlapping and far obstacles, all relative headings (a third at multiples of pi/2, exactly or within
    1e-6), position sds 0.01-3 m and heading sds 0-0.5 rad."""
    rng = np.random.default_rng(seed)
    ego = np.column_stack([rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-np.pi, np.pi, n)])
    es = SIZES[rng.integers(len(SIZES), size=n)]
    osz = SIZES[rng.integers(len(SIZES), size=n)]
    dist = rng.uniform(0, 1.3, n) * 0.5 * (np.hypot(*es.T) + np.hypot(*osz.T)) + rng.exponential(1.0, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    rel = rng.uniform(-np.pi, np.pi, n)
    snap = rng.random(n) < 0.35
    rel[snap] = rng.integers(-4, 5, snap.sum()) * np.pi / 2 + rng.choice([0.0, 0.0, 1e-6, -1e-6], snap.sum())
    mean = np.column_stack([ego[:, 0] + dist * np.cos(ang), ego[:, 1] + dist * np.sin(ang), ego[:, 2] + rel])
    sxy = np.exp(rng.uniform(np.log(0.01), np.log(3.0), (n, 2)))
    sh = np.where(rng.random(n) < 0.15, 0.0, np.exp(rng.uniform(np.log(1e-4), np.log(0.5), n)))
    cov = np.stack([_cov(rng, sxy[i, 0], sxy[i, 1], sh[i]) for i in range(n)])
    return ego, es, mean, cov, osz


def edge_elements():
    """Hand-made edge cases, as (ego, ego size, mean, cov, obstacle size) rows."""
    rows = []
    car, bus = (4.5, 1.8), (12.0, 2.55)

    def add(ego, es, mean, cov, osz):
        rows.append((np.array(ego, float), np.array(es, float), np.array(mean, float), np.array(cov, float), osz))

    # exact heading (no heading variance, or below the 1e-7 rad threshold), parallel and perpendicular
    for rel in (0.0, np.pi / 2, np.pi, -np.pi / 2, 0.3):
        add((0, 0, 0.2), car, (3.0, 1.0, 0.2 + rel), np.diag([0.5, 0.3, 0.0]), car)
        add((0, 0, 0.2), car, (3.0, 1.0, 0.2 + rel), np.diag([0.5, 0.3, 1e-16]), bus)
    # tiny and zero covariances (the 1e-10 m^2 jitter), inside, outside and near the boundary
    for d in (0.0, 2.0, 4.49, 4.6, 4.7, 9.0):
        add((0, 0, 0), car, (d, 0.1, 0.0), np.diag([1e-12, 1e-12, 1e-12]), car)
        add((0, 0, 0), car, (d, 0.1, 0.0), np.zeros((3, 3)), car)
        add((0, 0, 0), car, (d, 0.3, 0.4), np.diag([1e-6, 4e-6, 1e-8]), bus)
    # far: beyond the 9-sd cut, and just inside it
    add((0, 0, 0), bus, (200.0, 0.0, 0.0), np.diag([9.0, 9.0, 0.09]), bus)
    add((0, 0, 0), car, (4.5 + 9.0 * 0.5, 0.0, 0.0), np.diag([0.25, 0.25, 0.01]), car)
    add((0, 0, 0), car, (1000.0, -1000.0, 0.7), np.diag([9.0, 9.0, 0.09]), car)
    # the mean on an edge line of the octagon (a whitened distance of 0): touching in x, and at a corner
    add((0, 0, 0), car, (4.5, 0.0, 0.0), np.diag([0.04, 0.04, 0.0]), car)
    add((0, 0, 0), car, (4.5, 1.8, 0.0), np.diag([0.04, 0.09, 0.0]), car)
    # near-steps in heading: an almost exact position, a large heading sd
    for sh in (0.1, 0.3, 0.5):
        add((0, 0, 0), bus, (7.5, 2.3, 0.1), np.diag([1e-4, 1e-4, sh**2]), bus)
    # heading sd of 1 and 2 rad: many kinks (more breakpoints than the kernel's first buffer)
    for sh in (1.0, 2.0):
        add((1, 2, 0.3), car, (4.0, 3.0, 1.0), np.diag([0.5, 0.5, sh**2]), bus)
    # strong position-heading coupling
    c = np.array([[1.0, 0.0, 0.7 * 0.3], [0.0, 1.0, -0.6 * 0.3], [0.7 * 0.3, -0.6 * 0.3, 0.09]])
    add((0, 0, -0.3), (5.5, 2.0), (4.0, 1.5, 1.7), c, (8.5, 2.5))
    # an exact heading, then an uncertain one with the same single heading piece [-4, 4] sd, then one with a kink
    # at its mean ([-4, 0], [0, 4]): the kernel reuses a piece's weight and nodes from one element to the next
    add((0, 0, 0), (4.6, 1.9), (3.0, 1.0, 0.7), np.diag([1.0, 1.0, 0.0]), car)
    add((0, 0, 0), (4.6, 1.9), (3.0, 1.0, 0.7), np.diag([1.0, 1.0, 0.05**2]), car)
    add((0, 0, 0), (4.6, 1.9), (3.0, 1.0, np.pi / 2), np.diag([1.0, 1.0, 0.05**2]), car)
    add((0, 0, 0), (4.6, 1.9), (3.0, 1.0, 0.7), np.diag([1.0, 1.0, 0.05**2]), car)
    # unwrapped headings far from [-pi, pi)
    add((0, 0, 40.0), car, (3.0, -2.0, -33.0), np.diag([0.6, 0.6, 0.04]), car)
    return [np.stack(a) for a in zip(*rows)]


def both(args):
    """(compiled, numpy reference) of the batch."""
    return risk._batch(*args, compiled=True), risk._batch(*args, compiled=False)


# --------------------------------------------------------------------------------------------
# special functions
# --------------------------------------------------------------------------------------------


def _owens_t_grid():
    """(h, a) over every cell of Patefield and Tandy's method table (edges and a > 1 included), plus specials."""
    h_edges = np.concatenate([[0.0], risk._OT_H_EDGES, [9.5]])
    a_edges = np.concatenate([[0.0], risk._OT_A_EDGES, [1.0]])
    rng = np.random.default_rng(5)
    hs, as_ = [], []
    for h0, h1 in zip(h_edges[:-1], h_edges[1:]):
        for a0, a1 in zip(a_edges[:-1], a_edges[1:]):
            hs.append(rng.uniform(h0, h1, 40))
            as_.append(rng.uniform(a0, a1, 40))
    h, a = np.concatenate(hs), np.concatenate(as_)
    h = np.concatenate([h, h / np.maximum(a, 1e-3), rng.uniform(0, 12, 2000), h_edges, h_edges])
    a = np.concatenate([a, 1.0 / np.maximum(a, 1e-300), 10 ** rng.uniform(-12, 12, 2000), np.ones(16), np.zeros(16)])
    sign = rng.choice([-1.0, 1.0], a.size)
    return np.concatenate([h, [0.0, 1.0, 3.0, 1e-12]]), np.concatenate([a * sign, [2.0, np.inf, -np.inf, 1e12]])


def test_owens_t_matches_scipy_over_every_method():
    h, a = _owens_t_grid()
    ours = np.array([risk._owens_t(float(x), float(y)) for x, y in zip(h, a)])
    ref = owens_t(h, a)
    assert np.isfinite(ours).all()
    assert np.max(np.abs(ours - ref)) <= 5e-16
    # the grid does reach every method of the table (for |a| <= 1 directly, beyond through T(a h, 1 / a))
    fa = np.abs(a)
    hh, aa = np.where(fa > 1, fa * h, h), np.where(fa > 1, 1 / np.maximum(fa, 1e-300), fa)
    cells = risk._OT_CELL[np.searchsorted(risk._OT_A_EDGES, aa), np.searchsorted(risk._OT_H_EDGES, hh)]
    assert set(risk._OT_METHOD[cells[(hh <= 9) & (aa > 0) & (aa < 1) & (hh > 0)]]) == {1, 2, 3, 4, 5, 6}


def test_normal_cdf_and_its_inverse_match_scipy():
    z = np.linspace(-9, 9, 3001)
    assert max(abs(risk._ndtr(float(x)) - ndtr(x)) for x in z) <= 3e-16  # an ulp of 1
    p = np.concatenate([np.linspace(1e-6, 1 - 1e-6, 3001), 10.0 ** np.arange(-300, -1)])
    ours = np.array([risk._ndtri(float(x)) for x in p])
    ref = ndtri(p)
    assert np.max(np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))) <= 4e-15
    assert risk._ndtri(0.0) == -math.inf and risk._ndtri(1.0) == math.inf and risk._ndtri(0.5) == 0.0


# --------------------------------------------------------------------------------------------
# the batched collision probability
# --------------------------------------------------------------------------------------------


@needs_jit
@pytest.mark.parametrize("seed", [11, 12, 13])
def test_compiled_batch_matches_the_numpy_reference_on_random_elements(seed):
    args = random_elements(1000, seed)
    fast, ref = both(args)
    assert fast.shape == ref.shape == (1000,)
    assert 0.1 < np.mean(ref > 1e-3) < 0.9  # the draw mixes certain, uncertain and negligible risks
    assert np.max(np.abs(fast - ref)) <= KERNEL_TOL


@needs_jit
def test_compiled_batch_matches_the_numpy_reference_on_edge_cases():
    args = edge_elements()
    fast, ref = both(args)
    assert np.all((fast >= 0) & (fast <= 1))
    assert np.max(np.abs(fast - ref)) <= KERNEL_TOL
    far = np.array([m[0] for m in args[2]]) >= 200.0
    assert (fast[far] == 0.0).all() and (ref[far] == 0.0).all()


@needs_jit
def test_compiled_batch_follows_the_module_constants(monkeypatch):
    """The tunables are passed to the kernel at each call (numba would otherwise freeze them at compile time)."""
    args = random_elements(300, 21)
    monkeypatch.setattr(risk, "_FAR_SD", np.inf)
    monkeypatch.setattr(risk, "MIN_PIECE_WIDTH_SD", 0.05)
    fast, ref = both(args)
    assert np.max(np.abs(fast - ref)) <= KERNEL_TOL


@needs_jit
def test_one_compiled_signature_whatever_the_layout():
    ego = np.zeros((1, 40, 3))
    means = np.zeros((3, 40, 3)) + [5.0, 1.0, 0.5]
    covs = np.broadcast_to(np.diag([0.3, 0.3, 0.01]), (3, 40, 3, 3))
    risk.collision_probability_batch(ego, (4.6, 1.9), means, covs, (4.5, 1.8))  # broadcast, read-only views
    risk.collision_probability_batch(ego[0, ::2], [4, 2], means[0, ::2], covs[0, ::2].copy(), np.array([4, 2]))
    risk.collision_probability((0, 0, 0), (4, 2), (3, 1, 0), np.eye(3).astype(np.float32), (4, 2))
    assert len(risk._batch_kernel.signatures) == 1


def test_broadcasting_is_the_same_on_both_paths():
    rng = np.random.default_rng(3)
    ego = np.column_stack([rng.uniform(-5, 5, 40), rng.uniform(-5, 5, 40), rng.uniform(-3, 3, 40)])[None]
    means = np.array([[0.0, 0.0, 0.0], [4.0, -2.0, np.pi / 2], [-3.0, 5.0, 2.5]])[:, None, :]
    covs = np.stack([np.diag([0.5, 0.5, 0.05]), np.diag([3.0, 1.0, 0.3]), np.diag([1.0, 2.0, 0.1])])[:, None]
    osz = np.array([(4.5, 1.8), (12.0, 2.55), (8.5, 2.5)])[:, None, :]
    fast, ref = both((ego, (5.5, 2.0), means, covs, osz))
    assert fast.shape == ref.shape == (3, 40)
    assert np.max(np.abs(fast - ref)) <= KERNEL_TOL
    assert risk._batch(np.zeros((0, 3)), (4, 2), (1, 1, 0), np.eye(3), (4, 2), compiled=True).shape == (0,)
    with pytest.raises(ValueError):
        risk._batch(np.zeros((4, 3)), (4, 2), np.zeros((3, 3)), np.eye(3), (4, 2), compiled=True)


# --------------------------------------------------------------------------------------------
# the LICOM's fast path
# --------------------------------------------------------------------------------------------


def _licom_scene(pos_sd, heading_sd, rho, heading_deg, seed):
    rng = np.random.default_rng(seed)
    grid = GridSpec.centred(0.0, 0.0, 0.5, 100, 100)
    lanes = []
    for deg in (0.0, 30.0, 90.0):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        lanes.append((np.array([[-40 * c, -40 * s], [40 * c, 40 * s]]), 3.2))
    poses = lane_poses(lanes, grid)
    cov5 = np.diag([pos_sd**2, (0.6 * pos_sd) ** 2, heading_sd**2, 0.1, 0.01])
    a = rng.normal(size=(2, 2)) * 0.3 * pos_sd
    cov5[:2, :2] += a @ a.T
    cov5[0, 2] = cov5[2, 0] = rho * pos_sd * heading_sd
    ob = TrackedObstacle(
        np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), np.radians(heading_deg), 0.0, 0.0]), cov5, (4.6, 1.9)
    )
    return [ob], poses


def _maps(monkeypatch, obstacles, poses, tau_s, compiled):
    monkeypatch.setattr(licom, "JIT", compiled)
    monkeypatch.setattr(risk, "JIT", compiled)
    return latency_induced_collision_map(obstacles, tau_s, poses, (4.5, 1.8)).values


@needs_jit
@pytest.mark.parametrize(
    "pos_sd, heading_sd, rho, heading_deg",
    [(0.4, 0.05, 0.0, 12.0), (2.0, 0.3, 0.0, 45.0), (0.6, 0.15, 0.7, 20.0), (1.0, 0.0, 0.0, 88.0), (0.05, 0.3, 0.0, 0)],
)
def test_compiled_licom_fast_path_matches_its_numpy_reference(monkeypatch, pos_sd, heading_sd, rho, heading_deg):
    obstacles, poses = _licom_scene(pos_sd, heading_sd, rho, heading_deg, seed=int(pos_sd * 100 + heading_deg))
    for tau_s in (0.0, 1.0):
        ref = _maps(monkeypatch, obstacles, poses, tau_s, compiled=False)
        fast = _maps(monkeypatch, obstacles, poses, tau_s, compiled=True)
        assert np.array_equal(np.isnan(fast), np.isnan(ref))
        assert np.nanmax(ref) > 0.3  # a danger on the map
        assert np.nanmax(np.abs(fast - ref)) <= KERNEL_TOL


@needs_jit
def test_compiled_licom_is_the_same_on_one_thread_and_several(monkeypatch):
    obstacles, poses = _licom_scene(2.0, 0.1, 0.3, 30.0, seed=4)
    monkeypatch.setattr(licom, "_PARALLEL_MIN_POSES", 10)
    monkeypatch.setenv("LAVQA_SUMO_THREADS", "1")
    one = latency_induced_collision_map(obstacles, 1.5, poses, (4.5, 1.8)).values
    monkeypatch.setenv("LAVQA_SUMO_THREADS", "3")
    three = latency_induced_collision_map(obstacles, 1.5, poses, (4.5, 1.8)).values
    assert np.array_equal(one, three, equal_nan=True)
    assert len(risk._licom_mode_kernel.signatures) == 1  # chunks are views of the same float64 layout


# --------------------------------------------------------------------------------------------
# the fallback without numba
# --------------------------------------------------------------------------------------------

_FALLBACK_SCRIPT = """
import json, sys
import numpy as np
import lavqa_sumo.core.jit as jit
import lavqa_sumo.risk.collision as risk
from tests.test_risk_kernels import _licom_scene, edge_elements, random_elements
from lavqa_sumo.risk.licom import latency_induced_collision_map
args = [np.concatenate(a) for a in zip(random_elements(200, 31), edge_elements())]
p = risk.collision_probability_batch(*args)
obstacles, poses = _licom_scene(0.6, 0.15, 0.7, 20.0, seed=80)
m = latency_induced_collision_map(obstacles, 1.0, poses, (4.5, 1.8)).values
print(json.dumps({"jit": jit.JIT, "compiled_kernel": type(risk._batch_kernel).__name__, "p": p.tolist(),
                  "licom": np.nan_to_num(m, nan=-1.0).ravel().tolist()}))
"""


def test_without_numba_the_numpy_reference_runs_with_the_same_results():
    env = {**os.environ, "LAVQA_SUMO_JIT": "0"}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    done = subprocess.run(
        [sys.executable, "-c", _FALLBACK_SCRIPT], capture_output=True, text=True, timeout=600, env=env, cwd=root
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["jit"] is False and out["compiled_kernel"] == "function"  # plain Python: numba never compiled
    args = [np.concatenate(a) for a in zip(random_elements(200, 31), edge_elements())]
    here = risk.collision_probability_batch(*args)  # the default path of this process (compiled if JIT)
    assert np.max(np.abs(np.array(out["p"]) - here)) <= KERNEL_TOL
    obstacles, poses = _licom_scene(0.6, 0.15, 0.7, 20.0, seed=80)
    m = np.nan_to_num(latency_induced_collision_map(obstacles, 1.0, poses, (4.5, 1.8)).values, nan=-1.0).ravel()
    assert np.max(np.abs(np.array(out["licom"]) - m)) <= KERNEL_TOL
