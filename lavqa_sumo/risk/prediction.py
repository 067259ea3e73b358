"""Multi-modal motion prediction along the road network (pure numpy): the paper's Section "Motion
Prediction" (Eq. "predict").

The obstacle's future pose is a Gaussian mixture with one mode per path it can still take from the lane
its estimate is map-matched to (:func:`predict_mixture`): each mode keeps its speed with an unknown
constant acceleration and its lateral offset; the weights favour the paths whose curves its speed
allows. The formulas: ``docs/risk.md``, "Prediction".

Each mode is computed by the compiled :func:`path_mode` where numba is available
(:data:`lavqa_sumo.core.jit.JIT`), else by the numpy code of :func:`predict_mixture` itself (the
reference; a test bounds their difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.core.jit import JIT, njit

__all__ = [
    "PredictionSpec",
    "Mixture",
    "predict_mixture",
    "ekf_extrapolation",
    "ou_position_variance",
    "PREDICTION_MODELS",
    "LICP_SCORES",
]


def ou_position_variance(t_s, accel_sd_mps2: float, time_constant_s: float) -> np.ndarray:
    """Variance of the distance an unknown acceleration adds over ``t_s`` [m^2].

    The acceleration is a stationary Ornstein-Uhlenbeck process with sd ``sigma`` and correlation time
    ``T`` (covariance ``sigma^2 exp(-|u - w| / T)``), the obstacle's driver model of
    :mod:`lavqa_sumo.study.obstacle`; the distance it adds by ``t`` is ``int_0^t (t - u) a(u) du``, whose
    variance is ``sigma^2 I(t)`` with ``I = int_0^t int_0^t x y exp(-|x - y| / T) dx dy
    = 2 T t^3 / 3 - T^2 t^2 + 2 T^4 - 2 T^3 (t + T) exp(-t / T)``. For ``t << T`` (and ``T = inf``, a
    constant unknown acceleration) it is ``sigma^2 t^4 / 4``; the series
    ``T^4 sum_{k >= 4} 2 (-1)^k (k - 1) / k! (t / T)^k`` is used there, where the closed form cancels.
    """
    t = np.abs(np.asarray(t_s, dtype=float))
    s2 = float(accel_sd_mps2) ** 2
    T = float(time_constant_s)
    if math.isinf(T):
        return s2 * t**4 / 4.0
    r = t / T
    closed = 2 * T * t**3 / 3 - T * T * t * t + 2 * T**4 - 2 * T**3 * (t + T) * np.exp(-r)
    series = np.zeros_like(t)
    term_fact = 1.0
    for k in range(1, 25):
        term_fact *= k
        if k >= 4:
            series += 2 * (-1) ** k * (k - 1) / term_fact * r**k
    series *= T**4
    return s2 * np.where(r < 0.5, series, closed)


@lru_cache(maxsize=256)
def _ou_position_variance_cached(t_key: bytes, accel_sd_mps2: float, time_constant_s: float) -> np.ndarray:
    """:func:`ou_position_variance` of the times in ``t_key`` (their bytes), memoised: an LICP asks for
    the same horizon's times at every question (read-only result)."""
    out = ou_position_variance(np.frombuffer(t_key, dtype=float), accel_sd_mps2, time_constant_s)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class PredictionSpec:
    """``[prediction]``: how the mixture's modes spread with time."""

    accel_sd_mps2: float = 1.0
    """Sd of the obstacle's unknown acceleration over the prediction [m/s^2]. A scenario's loader sets
    it (and the time constant) from the obstacle's stated driver model unless ``[prediction]`` gives it."""
    accel_time_constant_s: float = math.inf
    """Correlation time of that acceleration, an Ornstein-Uhlenbeck process [s]; ``inf``: a constant
    unknown acceleration (:func:`ou_position_variance`)."""
    lateral_sd_rate_mps: float = 0.2
    """Growth of the lateral sd [m per s of prediction]."""
    heading_sd_rate_radps: float = 0.05
    """Growth of the heading sd [rad per s of prediction]."""
    comfort_lateral_accel_mps2: float = 3.0
    """Lateral acceleration a driver takes without hesitation [m/s^2] (mode weights)."""
    lateral_accel_sd_mps2: float = 1.0
    """How sharply a path's weight falls with the lateral acceleration beyond that [m/s^2]."""
    lookahead_s: float = 3.0
    """Time ahead over which a path's tightest curve is sought [s]."""
    model: str = "lanes"
    """``"ekf"`` (the paper's scenarios' since issue 36, the perception criterion's choice, set in their
    TOMLs; the paper's closed loop, "motion
    prediction ... using an Extended Kalman Filter", l.390, as the co-author's harness runs it: the EKF's own model
    stepped forward from the tracked state, heading and yaw rate included, never along the lanes:
    :func:`ekf_extrapolation`, one Gaussian mode) or ``"lanes"`` (a variant, ours and the former default: the mixture
    along the network's paths, :func:`predict_mixture`)."""
    yaw_accel_sd_radps2: float = 0.5
    """``model = "ekf"``: the yaw acceleration noise of the extrapolation's covariance [rad/s^2] (its
    longitudinal one is ``accel_sd_mps2``)."""
    score: str = "exact"
    """How LICP scores a predicted step: ``"exact"`` (ours, the default: the exact collision
    probability of the two rectangles under the mode's Gaussian pose,
    :func:`lavqa_sumo.risk.collision.mixture_probabilities`) or ``"phi"`` (the harness's:
    ``Phi(-d / phi_scale_m)`` of the signed distance ``d`` between the ego's box and the mode's mean box,
    :func:`lavqa_sumo.risk.geometry.signed_rectangles_distance`; the covariance is not used)."""
    phi_scale_m: float = 0.2
    """``score = "phi"``: the harness's scale of the signed distance [m]."""

    def __post_init__(self):
        check(0 <= self.accel_sd_mps2 <= 20, "accel_sd_mps2", "must be in [0, 20]")
        check(self.accel_time_constant_s > 0, "accel_time_constant_s", "must be > 0 (inf: constant acceleration)")
        check(0 <= self.lateral_sd_rate_mps <= 10, "lateral_sd_rate_mps", "must be in [0, 10]")
        check(0 <= self.heading_sd_rate_radps <= 2, "heading_sd_rate_radps", "must be in [0, 2]")
        check(0 <= self.comfort_lateral_accel_mps2 <= 20, "comfort_lateral_accel_mps2", "must be in [0, 20]")
        check(0 < self.lateral_accel_sd_mps2 <= 20, "lateral_accel_sd_mps2", "must be in (0, 20]")
        check(0 < self.lookahead_s <= 30, "lookahead_s", "must be in (0, 30]")
        check(self.model in PREDICTION_MODELS, "model", f"must be one of {', '.join(PREDICTION_MODELS)}")
        check(0 < self.yaw_accel_sd_radps2 <= 20, "yaw_accel_sd_radps2", "must be in (0, 20]")
        check(self.score in LICP_SCORES, "score", f"must be one of {', '.join(LICP_SCORES)}")
        check(0 < self.phi_scale_m <= 10, "phi_scale_m", "must be in (0, 10] m")


PREDICTION_MODELS = ("lanes", "ekf")
"""The values of :attr:`PredictionSpec.model`."""
LICP_SCORES = ("exact", "phi")
"""The values of :attr:`PredictionSpec.score`."""

EKF_STEP_S = 0.01
"""The extrapolation's largest step [s] (:func:`ekf_extrapolation`): the simulation's, as the harness's."""


def ekf_extrapolation(mean5, cov5, t_s, spec: "PredictionSpec") -> tuple[np.ndarray, np.ndarray]:
    """The EKF's own prediction of the tracked state to times ``t_s`` (T,), ascending, from 0: means
    ``(x, y, heading)`` (T, 3) and covariances (T, 3, 3). The state is stepped by the harness's Euler
    CTRV model (:func:`lavqa_sumo.risk.tracking.euler_transition`, speed and yaw rate constant) in steps
    of at most :data:`EKF_STEP_S`; the covariance by its Jacobian with the process noise of constant
    accelerations over each step (:func:`lavqa_sumo.risk.tracking.ctrv_process_noise`, ``accel_sd_mps2``
    and ``yaw_accel_sd_radps2``)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    if t.size and (t[0] < 0 or np.any(np.diff(t) < 0)):
        raise ValueError("the extrapolation's times must be ascending from 0")
    return _ekf_rollout(
        np.ascontiguousarray(mean5, dtype=float),
        np.ascontiguousarray(cov5, dtype=float),
        t,
        EKF_STEP_S,
        float(spec.accel_sd_mps2) ** 2,
        float(spec.yaw_accel_sd_radps2) ** 2,
    )


@njit
def _ekf_rollout(x0, p0, t, dt_max, accel_var, yaw_var):  # pragma: no cover - compiled where numba is
    """:func:`ekf_extrapolation` in loops (compiled by numba where it is available, else run as written)."""
    n_t = t.shape[0]
    means = np.empty((n_t, 3))
    covs = np.empty((n_t, 3, 3))
    x = x0.copy()
    P = p0.copy()
    FP = np.empty((5, 5))
    F = np.eye(5)
    ga = np.zeros(5)  # how a step's acceleration and yaw acceleration enter the state
    gw = np.zeros(5)
    now = 0.0
    for k in range(n_t):
        gap = t[k] - now
        n = int(math.ceil(gap / dt_max - 1e-9)) if gap > 0 else 0
        for _ in range(n):
            dt = gap / n
            th, v = x[2], x[3]
            c, s = math.cos(th), math.sin(th)
            F[0, 2], F[0, 3] = -v * s * dt, c * dt
            F[1, 2], F[1, 3] = v * c * dt, s * dt
            F[2, 4] = dt
            h = 0.5 * dt * dt
            ga[0], ga[1], ga[3] = h * c, h * s, dt
            gw[2], gw[4] = h, dt
            x[0] += v * c * dt
            x[1] += v * s * dt
            x[2] += x[4] * dt
            for i in range(5):  # P = F P F^T + Q, Q = sa^2 ga ga^T + sw^2 gw gw^T
                for j in range(5):
                    acc = 0.0
                    for m in range(5):
                        acc += F[i, m] * P[m, j]
                    FP[i, j] = acc
            for i in range(5):
                for j in range(5):
                    acc = 0.0
                    for m in range(5):
                        acc += FP[i, m] * F[j, m]
                    P[i, j] = acc + accel_var * ga[i] * ga[j] + yaw_var * gw[i] * gw[j]
        now = t[k]
        means[k, 0], means[k, 1], means[k, 2] = x[0], x[1], x[2]
        for i in range(3):
            for j in range(3):
                covs[k, i, j] = P[i, j]
    return means, covs


@dataclass(frozen=True, eq=False)
class Mixture:
    """A Gaussian mixture over ``(x, y, heading)`` at times ``t_s`` (T,).

    ``weights`` (J,), ``means`` (J, T, 3), ``covs`` (J, T, 3, 3), ``paths`` (J,) the modes' paths.
    """

    t_s: np.ndarray
    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    paths: tuple


def _straight_path_mode(mean5, cov5, t):
    """No lane to follow: constant velocity along the estimated heading."""
    x, y, th, v = mean5[:4]
    c, s = np.cos(th), np.sin(th)
    means = np.stack([x + v * t * c, y + v * t * s, np.full_like(t, th)], axis=-1)
    J = np.zeros((len(t), 3, 5))
    J[:, 0, 0] = J[:, 1, 1] = J[:, 2, 2] = 1.0
    J[:, 0, 2], J[:, 1, 2] = -v * t * s, v * t * c
    J[:, 0, 3], J[:, 1, 3] = t * c, t * s
    J[:, 2, 4] = t
    return means, J @ cov5 @ J.transpose(0, 2, 1)


def _path_mode_numpy(path, x, y, v, cov5, t, accel_var, spec: PredictionSpec):
    """One path's mode (mean (T, 3), covariance (T, 3, 3)) and its tightest curve ahead [1/m]: the
    numpy reference of :func:`path_mode`."""
    t2 = t * t
    s0, d0, h0 = path.project(x, y)
    ch, sh = np.cos(h0), np.sin(h0)
    R = np.array([[ch, sh], [-sh, ch]])  # world -> (along, across)
    P = R @ cov5[:2, :2] @ R.T
    c_sv = (R @ cov5[:2, 3])[0]
    var_s = P[0, 0] + 2 * t * c_sv + t2 * cov5[3, 3] + accel_var
    var_d = P[1, 1] + (spec.lateral_sd_rate_mps * t) ** 2
    c_sd = P[0, 1]
    s = s0 + v * t
    pts, h = path.at(s)
    nx, ny = -np.sin(h), np.cos(h)
    kappa = np.interp(s, path.s_m, path.curvature_1pm)
    var_h = cov5[2, 2] + (spec.heading_sd_rate_radps * t) ** 2 + kappa * kappa * var_s
    mean = np.stack([pts[:, 0] + d0 * nx, pts[:, 1] + d0 * ny, h], axis=-1)
    c, sn = np.cos(h), np.sin(h)
    cov = np.zeros((len(t), 3, 3))
    cov[:, 0, 0] = c * c * var_s - 2 * c * sn * c_sd + sn * sn * var_d
    cov[:, 1, 1] = sn * sn * var_s + 2 * c * sn * c_sd + c * c * var_d
    cov[:, 0, 1] = cov[:, 1, 0] = c * sn * (var_s - var_d) + (c * c - sn * sn) * c_sd
    cov[:, 2, 2] = var_h
    return mean, cov, path.max_curvature_ahead(s0, v * spec.lookahead_s + 10.0)


@njit
def path_mode(
    points, s_path, heading, curvature, x, y, v, cov5, t, accel_var, lateral_rate, heading_rate, ahead_m
):  # pragma: no cover - compiled
    """:func:`_path_mode_numpy` in loops for numba: the obstacle's projection on the path (closest point
    of its segments, the first of equals), its mode's mean and covariance at times ``t``, and the path's
    largest vertex curvature within ``ahead_m`` of the projection."""
    mean = np.empty((t.shape[0], 3))
    cov = np.zeros((t.shape[0], 3, 3))
    k_max = _path_mode_into(
        points, s_path, heading, curvature, x, y, v, cov5, t, accel_var, lateral_rate, heading_rate, ahead_m, mean, cov
    )
    return mean, cov, k_max


@njit
def _modes_kernel(
    points, s_path, heading, curvature, starts, x, y, v, cov5, t, accel_var, lateral_rate, heading_rate, ahead_m
):  # pragma: no cover - compiled
    """:func:`path_mode` of every path of a packed set (:func:`_packed`: path ``j``'s vertices are rows
    ``starts[j]:starts[j + 1]`` of ``points``, ``s_path`` and ``curvature``, its segments the same rows of
    ``heading`` but the last) in one call: the modes' means (J, T, 3), covariances (J, T, 3, 3) and tightest
    curves (J,), the same bits as one call per path."""
    n_paths, n_t = starts.shape[0] - 1, t.shape[0]
    means = np.empty((n_paths, n_t, 3))
    covs = np.zeros((n_paths, n_t, 3, 3))
    k_max = np.empty(n_paths)
    for j in range(n_paths):
        a, b = starts[j], starts[j + 1]
        k_max[j] = _path_mode_into(
            points[a:b], s_path[a:b], heading[a : b - 1], curvature[a:b], x, y, v, cov5, t, accel_var,
            lateral_rate, heading_rate, ahead_m, means[j], covs[j],
        )  # fmt: skip
    return means, covs, k_max


@njit
def _path_mode_into(
    points, s_path, heading, curvature, x, y, v, cov5, t, accel_var, lateral_rate, heading_rate, ahead_m, mean, cov
):  # pragma: no cover - compiled
    """:func:`path_mode` into ``mean`` (T, 3) and ``cov`` (T, 3, 3, zeros); returns the tightest curve."""
    n_seg = points.shape[0] - 1
    best, best_i, best_t = np.inf, 0, 0.0
    for i in range(n_seg):
        dx, dy = points[i + 1, 0] - points[i, 0], points[i + 1, 1] - points[i, 1]
        l2 = max(dx * dx + dy * dy, 1e-24)
        u = min(max(((x - points[i, 0]) * dx + (y - points[i, 1]) * dy) / l2, 0.0), 1.0)
        ex, ey = x - points[i, 0] - u * dx, y - points[i, 1] - u * dy
        d2 = ex * ex + ey * ey
        if d2 < best:
            best, best_i, best_t = d2, i, u
    i = best_i
    dx, dy = points[i + 1, 0] - points[i, 0], points[i + 1, 1] - points[i, 1]
    px, py = points[i, 0] + best_t * dx, points[i, 1] + best_t * dy
    h0 = heading[i]
    d0 = -(x - px) * math.sin(h0) + (y - py) * math.cos(h0)
    s0 = s_path[i] + best_t * (s_path[i + 1] - s_path[i])
    ch, sh = math.cos(h0), math.sin(h0)
    # P = R C R^T with R = [[ch, sh], [-sh, ch]] (world -> along, across)
    c00, c01, c11 = cov5[0, 0], cov5[0, 1], cov5[1, 1]
    p00 = ch * (ch * c00 + sh * c01) + sh * (ch * c01 + sh * c11)
    p01 = -sh * (ch * c00 + sh * c01) + ch * (ch * c01 + sh * c11)
    p11 = -sh * (-sh * c00 + ch * c01) + ch * (-sh * c01 + ch * c11)
    c_sv = ch * cov5[0, 3] + sh * cov5[1, 3]
    n_t = t.shape[0]
    n_pts = s_path.shape[0]
    for k in range(n_t):
        tk = t[k]
        var_s = p00 + 2 * tk * c_sv + tk * tk * cov5[3, 3] + accel_var[k]
        lat = lateral_rate * tk
        var_d = p11 + lat * lat
        s = s0 + v * tk
        # Path.at: the segment whose start is the last at or before s (clamped), straight on beyond
        j = np.searchsorted(s_path, s, side="right") - 1
        j = min(max(j, 0), n_seg - 1)
        h = heading[j]
        ds = s - s_path[j]
        c, sn = math.cos(h), math.sin(h)
        bx, by = points[j, 0] + ds * c, points[j, 1] + ds * sn
        # np.interp(s, s_path, curvature): clamped at the ends
        if s <= s_path[0]:
            kappa = curvature[0]
        elif s >= s_path[n_pts - 1]:
            kappa = curvature[n_pts - 1]
        else:
            m = np.searchsorted(s_path, s, side="right") - 1
            w = (s - s_path[m]) / (s_path[m + 1] - s_path[m])
            kappa = curvature[m] + w * (curvature[m + 1] - curvature[m])
        hr = heading_rate * tk
        mean[k, 0] = bx - d0 * sn
        mean[k, 1] = by + d0 * c
        mean[k, 2] = h
        cov[k, 0, 0] = c * c * var_s - 2 * c * sn * p01 + sn * sn * var_d
        cov[k, 1, 1] = sn * sn * var_s + 2 * c * sn * p01 + c * c * var_d
        cov[k, 0, 1] = c * sn * (var_s - var_d) + (c * c - sn * sn) * p01
        cov[k, 1, 0] = cov[k, 0, 1]
        cov[k, 2, 2] = cov5[2, 2] + hr * hr + kappa * kappa * var_s
    k_max = 0.0
    for m in range(n_pts):
        if s_path[m] >= s0 and s_path[m] <= s0 + ahead_m and curvature[m] > k_max:
            k_max = curvature[m]
    return k_max


_PACKED: dict[int, tuple] = {}
"""``id(paths)`` -> ``(paths, packed arrays)``: a road graph hands out the same tuple of paths for a lane every
time (:meth:`~lavqa_sumo.sim.network.RoadGraph.paths`), so each is packed once (kept with it, so its id is
not reused while it is here)."""


def _packed(paths) -> tuple:
    """The paths' arrays concatenated for :func:`_modes_kernel`: ``(points, s_m, heading_rad, curvature_1pm,
    starts)``, headings padded by one row per path so the rows line up."""
    key = id(paths)
    hit = _PACKED.get(key)
    if hit is not None and hit[0] is paths:
        return hit[1]
    pts = np.ascontiguousarray(np.concatenate([p.points for p in paths]), dtype=float)
    s_m = np.ascontiguousarray(np.concatenate([p.s_m for p in paths]), dtype=float)
    heading = np.ascontiguousarray(np.concatenate([np.append(p.heading_rad, 0.0) for p in paths]), dtype=float)
    curvature = np.ascontiguousarray(np.concatenate([p.curvature_1pm for p in paths]), dtype=float)
    starts = np.cumsum([0] + [len(p.s_m) for p in paths]).astype(np.int64)
    packed = (pts, s_m, heading, curvature, starts)
    if len(_PACKED) >= 4096:
        _PACKED.clear()
    _PACKED[key] = (paths, packed)
    return packed


_use_kernel = JIT


def predict_mixture(mean5, cov5, paths, t_s, spec: PredictionSpec = PredictionSpec()) -> Mixture:
    """Predict the obstacle to times ``t_s`` (T,) after the estimate, one mode per path.

    ``mean5``, ``cov5``: the tracker's ``(x, y, heading, speed, yaw_rate)`` mean and covariance.
    ``paths``: :class:`lavqa_sumo.network.Path` objects the obstacle can take (none: one mode moving
    straight on at constant velocity, with the tracker's covariance propagated linearly). With
    ``spec.model = "ekf"`` the paths are not used: one mode, the EKF's own extrapolation
    (:func:`ekf_extrapolation`).
    """
    mean5 = np.asarray(mean5, dtype=float)
    cov5 = np.asarray(cov5, dtype=float)
    t = np.atleast_1d(np.asarray(t_s, dtype=float))
    if spec.model == "ekf":  # the EKF's own extrapolation, whatever the lanes
        m, c = ekf_extrapolation(mean5, cov5, t, spec)
        return Mixture(t, np.ones(1), m[None], c[None], ())
    if not paths:
        m, c = _straight_path_mode(mean5, cov5, t)
        return Mixture(t, np.ones(1), m[None], c[None], ())
    x, y, _, v = mean5[:4]
    v = max(float(v), 0.0)
    accel_var = _ou_position_variance_cached(t.tobytes(), float(spec.accel_sd_mps2), float(spec.accel_time_constant_s))
    if _use_kernel:
        pts, s_m, heading, curvature, starts = _packed(paths)
        means_a, covs_a, k_maxes = _modes_kernel(
            pts,
            s_m,
            heading,
            curvature,
            starts,
            float(x),
            float(y),
            v,
            np.ascontiguousarray(cov5),
            t,
            accel_var,
            float(spec.lateral_sd_rate_mps),
            float(spec.heading_sd_rate_radps),
            v * spec.lookahead_s + 10.0,
        )
        k_list = k_maxes.tolist()
    else:
        modes = [_path_mode_numpy(path, x, y, v, cov5, t, accel_var, spec) for path in paths]
        means_a, covs_a = np.stack([m[0] for m in modes]), np.stack([m[1] for m in modes])
        k_list = [m[2] for m in modes]
    logw = []
    for k_max in k_list:
        excess = max(0.0, v * v * k_max - spec.comfort_lateral_accel_mps2) / spec.lateral_accel_sd_mps2
        logw.append(-0.5 * excess * excess)
    logw = np.array(logw)
    w = np.exp(logw - logw.max())
    return Mixture(t, w / w.sum(), means_a, covs_a, tuple(paths))
