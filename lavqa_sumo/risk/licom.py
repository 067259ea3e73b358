"""Latency-induced collision map, LICOM: the paper's Definition "LICOM".

For a latency tau each grid cell holds the largest collision probability at t + tau over the ego poses
of the cell (:func:`lane_poses`: the headings of the lanes through it; a cell off the road is NaN):
:func:`latency_induced_collision_map`, exact (``exact=True``, the reference) or fast (the default,
within 0.03 of exact). For a delay drawn from a distribution, :func:`expected_collision_map` holds
each pose's collision probability averaged over the delay (then the largest over the cell's poses).
The fast path's bounded savings and the lambda-thresholding are derived in ``docs/risk.md``, "LICOM".
Numpy throughout; the fast path's per-pose heading nodes and masses run in a compiled kernel
(``lavqa_sumo.risk.collision._licom_mode_kernel``) when :data:`lavqa_sumo.core.jit.JIT`.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.special import ndtr, ndtri

from lavqa_sumo.core.config import check
from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk.collision import (
    _condition,
    _ego_frame,
    _licom_mode_kernel,
    _octagon,
    _whitened_mass,
    collision_probability_batch,
    combine_obstacles,
)
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture

__all__ = [
    "GridSpec",
    "EgoPoses",
    "LICOM",
    "lane_poses",
    "latency_induced_collision_map",
    "expected_collision_map",
    "LatencyNodes",
    "EXPECTED_NODES",
    "HEADING_STEP_DEG",
    "TOLERANCE",
]

HEADING_STEP_DEG = 5.0
"""Ego headings of a cell are rounded to multiples of this [deg]."""
TOLERANCE = 1e-4
"""Poses whose upper bound on the collision probability is below this are set to 0 (fast path)."""
_SPAN_SD = 3.0
"""Heading integral of the fast path: mean +- this many sd (the rest of the mass is renormalised)."""
_H_RANGE = 5.0
"""Fast path: an edge whose line is this many (whitened) sd from the mean is skipped (each of its
two Owen's T terms is below exp(-12.5) / 4 = 1e-6)."""
_MIN_HEADING_SCALE = 1.0
"""Fast path: a mode whose heading spread moves the obstacle's corners by more than its smallest
position sd (per heading sd) is evaluated exactly (the three-node rule cannot follow a near-step)."""
_GL_X, _GL_W = np.polynomial.legendre.leggauss(2)
EXPECTED_NODES = 33
"""Quantile nodes of :func:`expected_collision_map` by default: measured against 801 nodes on a crossing
with an obstacle at 10 m/s and a lognormal delay of median 0.4 s, the largest error per cell is 0.004,
0.006 and 0.007 for sigma 0.25, 0.5 and 1 (9 nodes: 0.013, 0.035 and 0.058; the error falls as 1/n, the
nodes' tails are where it is), within the fast path's own 0.03 (``tests/test_latency.py``)."""


@dataclass(frozen=True)
class GridSpec:
    """A bird's-eye grid: ``nx`` x ``ny`` square cells of ``cell_m``, lower-left corner at (x_min_m, y_min_m)."""

    x_min_m: float
    y_min_m: float
    cell_m: float = 0.5
    nx: int = 200
    ny: int = 200

    def __post_init__(self):
        check(0 < self.cell_m <= 100, "cell_m", "must be in (0, 100]")
        check(1 <= self.nx <= 10_000, "nx", "must be in [1, 10000]")
        check(1 <= self.ny <= 10_000, "ny", "must be in [1, 10000]")

    @classmethod
    def centred(cls, x_m: float, y_m: float, cell_m: float = 0.5, nx: int = 200, ny: int = 200) -> "GridSpec":
        """The grid of ``nx`` x ``ny`` cells centred on (x_m, y_m)."""
        return cls(x_m - 0.5 * nx * cell_m, y_m - 0.5 * ny * cell_m, cell_m, nx, ny)

    @property
    def x_m(self) -> np.ndarray:
        """Cell-centre x coordinates (nx,)."""
        return self.x_min_m + (np.arange(self.nx) + 0.5) * self.cell_m

    @property
    def y_m(self) -> np.ndarray:
        """Cell-centre y coordinates (ny,)."""
        return self.y_min_m + (np.arange(self.ny) + 0.5) * self.cell_m

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) [m], as matplotlib's ``imshow`` wants it."""
        return (self.x_min_m, self.x_min_m + self.nx * self.cell_m, self.y_min_m, self.y_min_m + self.ny * self.cell_m)


@dataclass(frozen=True, eq=False)
class EgoPoses:
    """The ego poses of a grid's cells: pose ``k`` is at the centre of flat cell ``cell[k]`` (``iy * nx + ix``)
    with heading ``heading_rad[k]`` (in [0, pi))."""

    grid: GridSpec
    cell: np.ndarray
    heading_rad: np.ndarray

    @property
    def x_m(self) -> np.ndarray:
        return self.grid.x_min_m + (self.cell % self.grid.nx + 0.5) * self.grid.cell_m

    @property
    def y_m(self) -> np.ndarray:
        return self.grid.y_min_m + (self.cell // self.grid.nx + 0.5) * self.grid.cell_m

    @property
    def road(self) -> np.ndarray:
        """(ny, nx) bool: cells with at least one pose (on the road)."""
        mask = np.zeros(self.grid.nx * self.grid.ny, dtype=bool)
        mask[self.cell] = True
        return mask.reshape(self.grid.ny, self.grid.nx)


@dataclass(frozen=True, eq=False)
class LICOM:
    """A latency-induced collision map: ``values`` (ny, nx) in [0, 1], NaN off the road; row ``i`` is at
    ``y_m[i]``, column ``j`` at ``x_m[j]`` (cell centres)."""

    values: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    tau_s: float
    grid: GridSpec


def lane_poses(lanes, grid: GridSpec, heading_step_deg: float = HEADING_STEP_DEG) -> EgoPoses:
    """The ego poses of each cell from the lanes through it (see the module docstring for the rule).

    ``lanes``: iterable of ``(shape, width_m)``, ``shape`` an (N, 2) polyline in driving direction (as
    :func:`lavqa_sumo.network.lane_shapes` reads them from a ``.net.xml``).
    """
    check(0 < heading_step_deg <= 90, "heading_step_deg", "must be in (0, 90]")
    step = grid.cell_m / 4.0
    n_bins = max(1, int(round(180.0 / heading_step_deg)))
    keys = []
    for shape, width_m in lanes:
        pts = np.asarray(shape, dtype=float)
        if pts.shape[0] < 2:
            continue
        d = np.diff(pts, axis=0)
        length = np.hypot(d[:, 0], d[:, 1])
        ok = length > 1e-9
        a, d, length = pts[:-1][ok], d[ok], length[ok]
        if a.shape[0] == 0:
            continue
        u = d / length[:, None]
        bins = np.mod(np.round(np.degrees(np.arctan2(u[:, 1], u[:, 0])) / heading_step_deg), n_bins).astype(np.int64)
        across = (np.arange(max(1, int(math.ceil(width_m / step)))) + 0.5) * (
            width_m / max(1, int(math.ceil(width_m / step)))
        ) - 0.5 * width_m
        b = a + d
        pad = 0.5 * width_m + grid.cell_m
        x_hi, y_hi = grid.x_min_m + grid.nx * grid.cell_m, grid.y_min_m + grid.ny * grid.cell_m
        near = (
            (np.maximum(a[:, 0], b[:, 0]) >= grid.x_min_m - pad)
            & (np.minimum(a[:, 0], b[:, 0]) <= x_hi + pad)
            & (np.maximum(a[:, 1], b[:, 1]) >= grid.y_min_m - pad)
            & (np.minimum(a[:, 1], b[:, 1]) <= y_hi + pad)
        )
        for i in np.flatnonzero(near):  # segments away from the grid cannot cover its cells
            along = np.arange(0.0, length[i] + 1e-9, step)
            px = a[i, 0] + along[:, None] * u[i, 0] - across[None, :] * u[i, 1]
            py = a[i, 1] + along[:, None] * u[i, 1] + across[None, :] * u[i, 0]
            ix = np.floor((px.ravel() - grid.x_min_m) / grid.cell_m).astype(np.int64)
            iy = np.floor((py.ravel() - grid.y_min_m) / grid.cell_m).astype(np.int64)
            inside = (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
            keys.append((iy[inside] * grid.nx + ix[inside]) * n_bins + bins[i])
    keys = np.unique(np.concatenate(keys)) if keys else np.zeros(0, dtype=np.int64)
    return EgoPoses(grid, keys // n_bins, np.radians((keys % n_bins) * (180.0 / n_bins)))


_POOL = None
_PARALLEL_MIN_ROWS = 2000
"""Batches of at least this many octagons are split over the CPUs (numpy and scipy release the GIL)."""


def _workers() -> int:
    """Threads for a large batch: ``LAVQA_SUMO_THREADS`` (a sweep's workers set 1), else up to 4 CPUs."""
    return int(os.environ.get("LAVQA_SUMO_THREADS", "0") or 0) or min(4, os.cpu_count() or 1)


def _parallel_mass(vx, vy, mx, my, rxx, rxy, ryy):
    """:func:`lavqa_sumo.risk._whitened_mass` over row chunks on a thread pool (same values, elementwise)."""
    global _POOL
    n = vx.shape[0]
    workers = _workers()
    if n < _PARALLEL_MIN_ROWS or workers < 2:
        return _whitened_mass(vx, vy, mx, my, rxx, rxy, ryy, True, _H_RANGE)
    if _POOL is None:
        _POOL = ThreadPoolExecutor(workers, thread_name_prefix="licom")
    bounds = np.linspace(0, n, workers + 1).astype(int)
    parts = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    out = _POOL.map(lambda s: _whitened_mass(vx[s], vy[s], mx[s], my[s], rxx[s], rxy[s], ryy[s], True, _H_RANGE), parts)
    return np.concatenate(list(out))


_PARALLEL_MIN_POSES = 400
"""Compiled fast path: at least this many poses are split over the CPUs' threads (the kernel releases the GIL)."""


def _mode_fast_compiled(px, py, ph, mean, cov, le, we, lo, wo):
    """The fast path's heading nodes and masses at poses (K,) by the compiled kernel
    (``lavqa_sumo.risk.collision._licom_mode_kernel``), over threads for large K."""
    global _POOL
    out = np.empty(px.shape[0])
    args = (
        float(mean[0]),
        float(mean[1]),
        float(mean[2]),
        float(cov[0, 0]),
        float(cov[0, 1]),
        float(cov[1, 1]),
        float(cov[0, 2]),
        float(cov[1, 2]),
        float(cov[2, 2]),
        le,
        we,
        lo,
        wo,
        _SPAN_SD,
        _H_RANGE,
        _GL_X,
        _GL_W,
    )
    n = px.shape[0]
    workers = _workers()
    if n < _PARALLEL_MIN_POSES or workers < 2:
        _licom_mode_kernel(px, py, ph, *args, out)
        return out
    if _POOL is None:
        _POOL = ThreadPoolExecutor(workers, thread_name_prefix="licom")
    bounds = np.linspace(0, n, workers + 1).astype(int)
    parts = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    list(_POOL.map(lambda s: _licom_mode_kernel(px[s], py[s], ph[s], *args, out[s]), parts))
    return out


def _mode_probability_fast(px, py, ph, mean, cov, weight, ego_size, obstacle_size, tolerance):
    """One mode's collision probability at poses (px, py, ph) (K,), the fast path (module docstring)."""
    le, we = float(ego_size[0]), float(ego_size[1])
    lo, wo = float(obstacle_size[0]), float(obstacle_size[1])
    evals, evecs = np.linalg.eigh(cov[:2, :2])
    sds = np.sqrt(np.maximum(evals, 1e-18))
    sdh = math.sqrt(max(float(cov[2, 2]), 0.0))
    p = np.zeros(px.shape[0])
    if weight <= tolerance:
        return p  # the bound below starts at the weight
    # a box around the support first (cheap): beyond the rectangles' reach plus 9 sd nothing collides
    reach = 0.5 * (math.hypot(le, we) + math.hypot(lo, wo)) + 9.0 * float(sds[-1])
    near = np.flatnonzero((np.abs(px - mean[0]) <= reach) & (np.abs(py - mean[1]) <= reach))
    if near.size == 0:
        return p
    px, py, ph = px[near], py[near], ph[near]
    dx, dy = px - mean[0], py - mean[1]
    # upper bound: Gaussian mass of the octagon's bounding box in the principal axes
    bound = np.full(px.shape[0], float(weight))
    spread = min(_SPAN_SD * sdh, 0.5 * np.pi)
    for k in range(2):
        ux, uy = evecs[0, k], evecs[1, k]
        alpha = math.atan2(uy, ux)
        a = dx * ux + dy * uy
        de = ph - alpha
        e_half = 0.5 * (le * np.abs(np.cos(de)) + we * np.abs(np.sin(de)))
        do = float(mean[2]) - alpha
        # the obstacle's half-extent along the axis over its heading range: sampled, plus the most a
        # corner can move between samples (half-diagonal x step)
        samples = np.linspace(-spread, spread, 9)
        o_half = max(0.5 * (lo * abs(math.cos(do + s)) + wo * abs(math.sin(do + s))) for s in samples)
        o_half += 0.5 * math.hypot(lo, wo) * (samples[1] - samples[0] if spread > 0 else 0.0)
        e = e_half + o_half
        bound *= ndtr((a + e) / sds[k]) - ndtr((a - e) / sds[k])
    act = np.flatnonzero(bound > tolerance)
    if act.size == 0:
        return p
    # a near-step in heading (an almost exact position, a corner that the heading's spread moves by
    # more than the position sd) needs the exact evaluation's adaptive heading pieces
    scale = float(sds[0]) / max(sdh * 0.5 * math.hypot(lo, wo), 1e-300)
    if scale < _MIN_HEADING_SCALE:
        ep = np.stack([px[act], py[act], ph[act]], axis=-1)
        p[near[act]] = collision_probability_batch(ep, ego_size, mean, cov, obstacle_size)
        return p
    if JIT:
        p[near[act]] = _mode_fast_compiled(px[act], py[act], ph[act], mean, cov, le, we, lo, wo)
        return p
    # heading nodes: [-span, kink] and [kink, span] in sd, two Gauss-Legendre nodes each in u = Phi(z)
    mu_phi = float(mean[2]) - ph[act]
    if sdh > 1e-7:
        kink = np.round(mu_phi / (0.5 * np.pi)) * (0.5 * np.pi)
        zk = np.clip((kink - mu_phi) / sdh, -_SPAN_SD, _SPAN_SD)
        ua, ub = ndtr(-_SPAN_SD), ndtr(_SPAN_SD)
        um = ndtr(zk)
        # the larger piece gets two Gauss-Legendre nodes, the smaller one its midpoint
        first_big = (um - ua) >= (ub - um)
        big_lo, big_hi = np.where(first_big, ua, um), np.where(first_big, um, ub)
        small_lo, small_hi = np.where(first_big, um, ua), np.where(first_big, ub, um)
        u, w = [], []
        for x, wx in zip(_GL_X, _GL_W):
            u.append(big_lo + (big_hi - big_lo) * 0.5 * (x + 1.0))
            w.append((big_hi - big_lo) * 0.5 * wx / (ub - ua))
        u.append(0.5 * (small_lo + small_hi))
        w.append((small_hi - small_lo) / (ub - ua))
        u, w = np.stack(u, 1), np.stack(w, 1)
        rows, cols = np.nonzero(w > 0)
        off = sdh * ndtri(u[rows, cols])
        w = w[rows, cols]
    else:
        rows, off, w = np.arange(act.size), np.zeros(act.size), np.ones(act.size)
    phi = mu_phi[rows] + off
    ones = np.ones(phi.shape[0])
    vx, vy = _octagon(phi, le * ones, we * ones, lo * ones, wo * ones)
    # the obstacle's Gaussian in each pose's ego frame, its position conditioned on the node's heading
    # (risk.py's own steps, so a position-heading covariance is treated as in the exact evaluation)
    mx, my, rxx, rxy, ryy, gx, gy, _ = _ego_frame(
        px[act][rows],
        py[act][rows],
        ph[act][rows],
        mean[0],
        mean[1],
        mean[2],
        cov[0, 0],
        cov[0, 1],
        cov[1, 1],
        cov[0, 2],
        cov[1, 2],
        xp=np,
    )
    _, _, kx, ky, cxx, cxy, cyy = _condition(
        rxx, rxy, ryy, gx, gy, float(cov[2, 2]), lo, wo, np.sqrt, np.where, np.maximum, np.hypot
    )
    mass = _parallel_mass(vx, vy, mx + kx * off, my + ky * off, cxx, cxy, cyy)
    p[near[act]] = np.clip(np.bincount(rows, weights=w * mass, minlength=act.size), 0.0, 1.0)
    return p


def _pose_probabilities(
    poses: EgoPoses,
    ego_size,
    obstacles,
    tau_s: float,
    prediction: PredictionSpec,
    exact: bool,
    tolerance: float,
    density_threshold,
):
    px, py, ph = poses.x_m, poses.y_m, poses.heading_rad

    def per_obstacle(o):
        mix = predict_mixture(o.mean5, o.cov5, o.paths, [tau_s], prediction)
        means, covs = mix.means[:, 0], mix.covs[:, 0]
        if exact:
            ep = np.stack([px, py, ph], axis=-1)
            p = mix.weights @ collision_probability_batch(ep[None], ego_size, means[:, None], covs[:, None], o.size)
        else:
            j_tol = tolerance / max(1, len(mix.weights))
            p = sum(
                _mode_probability_fast(px, py, ph, means[j], covs[j], mix.weights[j], ego_size, o.size, j_tol)
                * mix.weights[j]
                for j in range(len(mix.weights))
            )
        if density_threshold is not None:
            considered = np.zeros(px.shape[0], dtype=bool)
            for j in range(len(mix.weights)):
                inv = np.linalg.inv(covs[j][:2, :2] + 1e-12 * np.eye(2))
                dx, dy = px - means[j, 0], py - means[j, 1]
                d2 = inv[0, 0] * dx * dx + 2 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy
                considered |= np.exp(-0.5 * d2) >= density_threshold
            p = np.where(considered, p, 0.0)
        return p

    return np.broadcast_to(combine_obstacles(per_obstacle(o) for o in obstacles), px.shape)


def latency_induced_collision_map(
    obstacles,
    tau_s: float,
    poses: EgoPoses,
    ego_size,
    *,
    prediction: PredictionSpec = PredictionSpec(),
    exact: bool = False,
    tolerance: float = TOLERANCE,
    density_threshold: float | None = None,
) -> LICOM:
    """``LICOM(g; tau)`` for every cell of ``poses.grid`` (paper, Definition "LICOM").

    Parameters
    ----------
    obstacles : sequence of :class:`~lavqa_sumo.licp.TrackedObstacle`
        The scene state at time t: each obstacle's tracker mean and covariance, size, and the paths its
        mixture prediction follows.
    tau_s : float
        The latency: the map is of the moment ``t + tau``.
    poses : EgoPoses
        The grid and the ego poses of its cells (:func:`lane_poses`).
    ego_size : (length_m, width_m)
    exact : bool
        The reference evaluation instead of the fast one (module docstring).
    density_threshold : float, optional
        The paper's lambda-thresholding (module docstring); off by default.

    Returns
    -------
    LICOM
        ``values`` (ny, nx): per cell the maximum over its poses, NaN for cells off the road.
    """
    check(tau_s >= 0, "tau_s", "must be >= 0")
    check(0 < tolerance < 0.03, "tolerance", "must be in (0, 0.03)")
    if density_threshold is not None:
        check(0 < density_threshold < 1, "density_threshold", "must be in (0, 1)")
    grid = poses.grid
    flat = np.full(grid.nx * grid.ny, np.nan)
    if poses.cell.size:
        p = _pose_probabilities(
            poses, ego_size, obstacles, float(tau_s), prediction, exact, tolerance, density_threshold
        )
        flat[poses.cell] = 0.0  # every road cell (a cell's poses repeat it: the same 0)
        np.maximum.at(flat, poses.cell, p)
    return LICOM(flat.reshape(grid.ny, grid.nx), grid.x_m, grid.y_m, float(tau_s), grid)


class LatencyNodes(Protocol):
    """A delay distribution as :func:`expected_collision_map` reads it (e.g.
    :class:`lavqa_sumo.decision.latency.LatencyModel`)."""

    @property
    def median_s(self) -> float:
        """The median delay [s] (the map's ``tau_s``)."""
        ...

    def nodes(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(taus_s, weights)``: quadrature nodes of the delay [s] and their weights (summing to 1)."""
        ...


def expected_collision_map(
    obstacles,
    latency: LatencyNodes,
    poses: EgoPoses,
    ego_size,
    *,
    n_nodes: int = EXPECTED_NODES,
    prediction: PredictionSpec = PredictionSpec(),
    exact: bool = False,
    tolerance: float = TOLERANCE,
) -> LICOM:
    """The expected LICOM over a delay distribution: the paper's Definition "LICOM" with tau random.

    The paper's ``LICOM(g; tau) = max over the ego poses x of cell g of P(collision | x, t + tau)`` for
    one tau. With tau drawn from a distribution ``F`` the operator's answer takes effect at an unknown
    ``t + tau``; this map holds, per cell,

        ``E-LICOM(g; F) = max over x in g of E_{tau ~ F}[ P(collision | x, t + tau) ]``

    (the expectation per pose first: an ego at pose x meets the obstacle at whatever tau the answer
    takes, then the worst pose of the cell, as the LICOM). The expectation is a quadrature over
    ``latency.nodes(n_nodes)`` (for :class:`~lavqa_sumo.decision.latency.LatencyModel`, ``n_nodes``
    equally weighted quantile nodes ``(i + 0.5) / n``; one node for a fixed delay, where the map *is*
    :func:`latency_induced_collision_map` at that tau). Each node's per-pose probabilities are those of
    :func:`latency_induced_collision_map` (``exact`` and ``tolerance`` as there).

    Returns
    -------
    LICOM
        ``values`` (ny, nx) in [0, 1], NaN off the road; ``tau_s`` is the distribution's median.
    """
    check(1 <= n_nodes <= 1000, "n_nodes", "must be in [1, 1000]")
    check(0 < tolerance < 0.03, "tolerance", "must be in (0, 0.03)")
    taus, weights = latency.nodes(n_nodes)
    taus, weights = np.asarray(taus, dtype=float), np.asarray(weights, dtype=float)
    check(taus.ndim == 1 and taus.shape == weights.shape and taus.size > 0, "latency", "nodes must be (n,) and (n,)")
    check(bool(np.all(taus >= 0)), "latency", "every node must be >= 0 s")
    check(abs(float(weights.sum()) - 1.0) <= 1e-9 and bool(np.all(weights >= 0)), "latency", "weights must sum to 1")
    grid = poses.grid
    flat = np.full(grid.nx * grid.ny, np.nan)
    if poses.cell.size:
        p = np.zeros(poses.cell.size)
        for tau_s, w in zip(taus, weights):
            p = p + w * _pose_probabilities(
                poses, ego_size, obstacles, float(tau_s), prediction, exact, tolerance, None
            )
        flat[poses.cell] = 0.0
        np.maximum.at(flat, poses.cell, np.clip(p, 0.0, 1.0))
    return LICOM(flat.reshape(grid.ny, grid.nx), grid.x_m, grid.y_m, float(latency.median_s), grid)
