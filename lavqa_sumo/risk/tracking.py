"""Perception noise and the CTRV model of the obstacle tracker (pure numpy; the filter: :mod:`~lavqa_sumo.risk.ekf`).

The paper (Section "Experimental Setup"): "motion prediction for dynamic obstacles is performed using
an Extended Kalman Filter (EKF)". Here the obstacle is observed every step from SUMO's true state with
seeded Gaussian noise (:func:`observe`), and tracked by :class:`~lavqa_sumo.risk.ekf.CTRVTracker`, filterpy's
``ExtendedKalmanFilter`` with the constant turn rate and velocity (CTRV) model:

* state ``x = (x_m, y_m, heading_rad, speed_mps, yaw_rate_radps)`` of the obstacle's centre;
* motion :func:`ctrv_transition`, Jacobian :func:`ctrv_jacobian` (filterpy's ``predict`` is linear, so
  ``predict_x`` is overridden and ``F`` is set to the Jacobian at each step);
* process noise :func:`ctrv_process_noise`: white longitudinal acceleration and yaw acceleration, each
  constant over a step;
* measurement ``z = (x_m, y_m, heading_rad, speed_mps)``, linear, heading residual wrapped.

The filter's state covariance is what the prediction and risk layers use.

:meth:`~lavqa_sumo.risk.ekf.CTRVTracker.step` (predict then update, every step of a trial) runs as one compiled kernel,
:func:`ctrv_ekf_step`, when numba is available (:data:`lavqa_sumo.core.jit.JIT`): the same arithmetic as
:meth:`~lavqa_sumo.risk.ekf.CTRVTracker.predict_dt` followed by
:meth:`~lavqa_sumo.risk.ekf.CTRVTracker.correct`, in explicit loops, equal to it up to floating-point
rounding (a test bounds the difference). Without numba the same loops run as Python, with the 4 x 4
inverse by the LAPACK routines numba's ``np.linalg.inv`` calls (``_inv4``), so the step has
the compiled kernel's bits on every path (``LAVQA_SUMO_JIT=0``, ``NUMBA_DISABLE_JIT=1``; a test compares
them bit for bit): the filter amplifies a last-bit difference (see
:data:`lavqa_sumo.study.tables.CSV_COLUMN_DECIMALS`), and a study run without the compiled kernels
writes the compiled run's tables.

The filter lives in its own module so that what only needs the specs (the scenario schema, every
command parsing its input) does not import filterpy, and with it scipy.stats (about 1 s of a process's
start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.core.jit import COMPILES, njit

__all__ = [
    "PerceptionSpec",
    "TrackingSpec",
    "TRACKER_MODELS",
    "HARNESS_NOISE",
    "HARNESS_P0",
    "euler_transition",
    "euler_jacobian",
    "observe",
    "observe_with",
    "NormalStream",
    "ctrv_transition",
    "ctrv_jacobian",
    "ctrv_process_noise",
    "wrap_angle",
    "ctrv_ekf_step",
    "ctrv_ekf_batch",
]

_EPS_YAW = 1e-6


@dataclass(frozen=True)
class PerceptionSpec:
    """``[perception]``: noise of each observation of the obstacle (one per step), standard deviations."""

    position_sd_m: float = 0.3
    """The code's default (0.3 m, 0.05 rad, 0.3 m/s); the paper's scenarios set the perception criterion's
    ``precise`` observations (0.1 m, 0.01 rad, 0.1 m/s) in their TOMLs (issue 36)."""
    heading_sd_rad: float = 0.05
    speed_sd_mps: float = 0.3
    range_m: float = float("inf")
    """Sensor range for the road users other than the designated obstacle [m] (that one is always
    seen): each within range is observed and tracked, its track retired when it leaves."""

    def __post_init__(self):
        check(self.range_m > 0, "range_m", "must be > 0 (inf: every road user)")
        check(0 < self.position_sd_m <= 10, "position_sd_m", "must be in (0, 10]")
        check(0 < self.heading_sd_rad <= 1, "heading_sd_rad", "must be in (0, 1]")
        check(0 < self.speed_sd_mps <= 10, "speed_sd_mps", "must be in (0, 10]")


TRACKER_MODELS = ("ctrv", "harness")
"""The values of :attr:`TrackingSpec.model`."""


@dataclass(frozen=True)
class TrackingSpec:
    """``[tracking]``: the EKF's model, process noise and initial yaw-rate uncertainty."""

    accel_sd_mps2: float = 1.0
    """Longitudinal acceleration noise [m/s^2] (the paper's scenarios set the perception criterion's
    ``high`` process noise, 3.0 and 1.5 rad/s^2, in their TOMLs)."""
    yaw_accel_sd_radps2: float = 0.5
    """Yaw acceleration noise [rad/s^2]."""
    initial_yaw_rate_sd_radps: float = 0.3
    model: str = "ctrv"
    """``"ctrv"`` (ours: :class:`~lavqa_sumo.risk.ekf.CTRVTracker`, position, heading and speed measured
    with ``[perception]``'s variances, the process noise above) or ``"harness"`` (the co-author's CARLA
    harness's EKF, ``../shared/notes/paper-mechanics.md``: position and yaw measured, never speed;
    R = Q = :data:`HARNESS_NOISE` I per step, P0 = :data:`HARNESS_P0` I, Euler steps of the CTRV state:
    :class:`~lavqa_sumo.risk.ekf.HarnessTracker`; the process noise above is not used)."""

    def __post_init__(self):
        check(0 < self.accel_sd_mps2 <= 20, "accel_sd_mps2", "must be in (0, 20]")
        check(0 < self.yaw_accel_sd_radps2 <= 20, "yaw_accel_sd_radps2", "must be in (0, 20]")
        check(0 < self.initial_yaw_rate_sd_radps <= 5, "initial_yaw_rate_sd_radps", "must be in (0, 5]")
        check(self.model in TRACKER_MODELS, "model", f"must be one of {', '.join(TRACKER_MODELS)}, got {self.model!r}")


HARNESS_NOISE = 0.1
"""The harness's R and Q: 0.1 times the identity, per 0.01 s step (its yaw sd about 0.32 rad)."""
HARNESS_P0 = 1000.0
"""The harness's initial covariance: 1000 times the identity."""


def euler_transition(x, dt_s):
    """The harness's motion model over ``dt_s``: one Euler step of the CTRV state,
    ``x += v cos(theta) dt, y += v sin(theta) dt, theta += omega dt``."""
    px, py, th, v, w = x
    return np.array([px + v * math.cos(th) * dt_s, py + v * math.sin(th) * dt_s, th + w * dt_s, v, w])


def euler_jacobian(x, dt_s):
    """Jacobian of :func:`euler_transition` with respect to the state."""
    _, _, th, v, _ = x
    F = np.eye(5)
    c, s = math.cos(th), math.sin(th)
    F[0, 2], F[0, 3] = -v * s * dt_s, c * dt_s
    F[1, 2], F[1, 3] = v * c * dt_s, s * dt_s
    F[2, 4] = dt_s
    return F


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


_PI = math.pi
_TWO_PI = 2 * math.pi


def observe(x_m, y_m, heading_rad, speed_mps, spec: PerceptionSpec, rng) -> np.ndarray:
    """One noisy observation ``(x, y, heading, speed)`` of a true state; draws 4 normals from ``rng``."""
    n0, n1, n2, n3 = rng.standard_normal(4).tolist()
    return observe_with(x_m, y_m, heading_rad, speed_mps, spec, n0, n1, n2, n3)


def observe_with(x_m, y_m, heading_rad, speed_mps, spec: PerceptionSpec, n0, n1, n2, n3) -> np.ndarray:
    """:func:`observe` with its 4 standard normals given (:class:`NormalStream`)."""
    return np.array(
        [
            x_m + spec.position_sd_m * n0,
            y_m + spec.position_sd_m * n1,
            (heading_rad + spec.heading_sd_rad * n2 + _PI) % _TWO_PI - _PI,  # wrap_angle, in scalars
            speed_mps + spec.speed_sd_mps * n3,
        ]
    )


class NormalStream:
    """A generator's standard normals, drawn ``block`` at a time and handed out four at a time: the same
    numbers, in the same order, as ``rng.standard_normal(4)`` called again and again (numpy fills an
    array from the stream one normal after another; a test checks it), at a fraction of the cost of a
    call into the generator every step (the trial's loop calls it for every observed road user every step,
    with its caches cold from SUMO's step). The generator is the stream's alone."""

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 1024):
        self._rng, self._block = rng, int(block) - int(block) % 4 or 4
        self._buf: list[float] = []
        self._i = 0

    def next4(self) -> tuple[float, float, float, float]:
        """The next four standard normals."""
        i = self._i
        if i >= len(self._buf):
            self._buf, i = self._rng.standard_normal(self._block).tolist(), 0
        self._i = i + 4
        b = self._buf
        return b[i], b[i + 1], b[i + 2], b[i + 3]


def ctrv_transition(x, dt_s):
    """CTRV motion over ``dt_s``: an arc of constant speed and yaw rate."""
    px, py, th, v, w = x
    if abs(w) > _EPS_YAW:
        th2 = th + w * dt_s
        return np.array([px + v / w * (np.sin(th2) - np.sin(th)), py + v / w * (np.cos(th) - np.cos(th2)), th2, v, w])
    # small yaw rate: the arc to second order in w (continuous with the branch above)
    c, s, h = np.cos(th), np.sin(th), 0.5 * w * dt_s * dt_s
    return np.array([px + v * (c * dt_s - s * h), py + v * (s * dt_s + c * h), th + w * dt_s, v, w])


def ctrv_jacobian(x, dt_s):
    """Jacobian of :func:`ctrv_transition` with respect to the state."""
    _, _, th, v, w = x
    F = np.eye(5)
    if abs(w) > _EPS_YAW:
        th2 = th + w * dt_s
        s1, c1, s2, c2 = np.sin(th), np.cos(th), np.sin(th2), np.cos(th2)
        F[0, 2] = v / w * (c2 - c1)
        F[0, 3] = (s2 - s1) / w
        F[0, 4] = v * dt_s * c2 / w - v / (w * w) * (s2 - s1)
        F[1, 2] = v / w * (s2 - s1)
        F[1, 3] = (c1 - c2) / w
        F[1, 4] = v * dt_s * s2 / w - v / (w * w) * (c1 - c2)
    else:
        c, s = np.cos(th), np.sin(th)
        F[0, 2], F[0, 3], F[0, 4] = -v * s * dt_s, c * dt_s, -0.5 * v * s * dt_s * dt_s
        F[1, 2], F[1, 3], F[1, 4] = v * c * dt_s, s * dt_s, 0.5 * v * c * dt_s * dt_s
    F[2, 4] = dt_s
    return F


def ctrv_noise_gain(x, dt_s):
    """How a step's constant acceleration and yaw acceleration enter the state (5 x 2)."""
    th = x[2]
    h = 0.5 * dt_s * dt_s
    return np.array([[h * np.cos(th), 0.0], [h * np.sin(th), 0.0], [0.0, h], [dt_s, 0.0], [0.0, dt_s]])


def ctrv_process_noise(x, dt_s, accel_sd_mps2, yaw_accel_sd_radps2):
    """Process noise ``Q = G diag(sa^2, sw^2) G^T`` for accelerations constant over the step."""
    G = ctrv_noise_gain(x, dt_s)
    return G @ np.diag([accel_sd_mps2**2, yaw_accel_sd_radps2**2]) @ G.T


_H = np.hstack([np.eye(4), np.zeros((4, 1))])


def _residual(z, hx):
    y = z - hx
    y[2] = wrap_angle(y[2])
    return y


if COMPILES:

    @njit
    def _inv4(S):  # pragma: no cover - compiled
        return np.linalg.inv(S)

else:

    def _inv4(S):
        """The inverse of ``S`` by LAPACK's ``dgetrf`` and ``dgetri`` through scipy: the routines, and
        the library, that numba's ``np.linalg.inv`` calls, so the bits of the compiled
        :func:`ctrv_ekf_step`'s inverse (numpy's own ``inv`` rounds differently). scipy is imported on
        the first call (a lookup on the later ones), so what imports only the specs stays without it."""
        from scipy.linalg import lapack

        lu, piv, _ = lapack.dgetrf(S)
        inv, _ = lapack.dgetri(lu, piv)
        return inv


@njit
def ctrv_ekf_step(x, P, z, dt_s, r_diag, accel_var, yaw_accel_var):  # pragma: no cover - compiled
    """One EKF step (CTRV predict over ``dt_s``, then the Joseph-form update with ``z = H x``,
    ``H = [I4 0]``), in loops for numba: the arithmetic of
    :meth:`~lavqa_sumo.risk.ekf.CTRVTracker.predict_dt` and :meth:`~lavqa_sumo.risk.ekf.CTRVTracker.correct`.
    ``x`` (5,), ``P`` (5, 5), ``z`` (4,), ``r_diag`` (4,) the measurement
    variances; returns the new ``(x, P)`` (fresh arrays)."""
    xn = np.empty(5)
    Pn = np.empty((5, 5))
    _ekf_into(x, P, z, dt_s, r_diag, accel_var, yaw_accel_var, xn, Pn)
    return xn, Pn


@njit
def ctrv_ekf_batch(X, PP, Z, dt_s, r_diag, accel_var, yaw_accel_var):  # pragma: no cover - compiled
    """:func:`ctrv_ekf_step` of N trackers in one call (``X`` (N, 5), ``PP`` (N, 5, 5), ``Z`` (N, 4), the
    same settings): the new states (N, 5) and covariances (N, 5, 5), fresh arrays, each row the bits of
    its own :func:`ctrv_ekf_step` (the same arithmetic)."""
    n = X.shape[0]
    Xn = np.empty((n, 5))
    Pn = np.empty((n, 5, 5))
    for i in range(n):
        _ekf_into(X[i], PP[i], Z[i], dt_s, r_diag, accel_var, yaw_accel_var, Xn[i], Pn[i])
    return Xn, Pn


@njit
def _ekf_into(x, P, z, dt_s, r_diag, accel_var, yaw_accel_var, xn, Pn):  # pragma: no cover - compiled
    """:func:`ctrv_ekf_step` into ``xn`` (5,) and ``Pn`` (5, 5)."""
    px, py, th, v, w = x[0], x[1], x[2], x[3], x[4]
    F = np.eye(5)
    xp = np.empty(5)
    if abs(w) > 1e-6:  # _EPS_YAW
        th2 = th + w * dt_s
        s1, c1, s2, c2 = math.sin(th), math.cos(th), math.sin(th2), math.cos(th2)
        xp[0] = px + v / w * (s2 - s1)
        xp[1] = py + v / w * (c1 - c2)
        xp[2] = th2
        F[0, 2] = v / w * (c2 - c1)
        F[0, 3] = (s2 - s1) / w
        F[0, 4] = v * dt_s * c2 / w - v / (w * w) * (s2 - s1)
        F[1, 2] = v / w * (s2 - s1)
        F[1, 3] = (c1 - c2) / w
        F[1, 4] = v * dt_s * s2 / w - v / (w * w) * (c1 - c2)
    else:
        c, s, h = math.cos(th), math.sin(th), 0.5 * w * dt_s * dt_s
        xp[0] = px + v * (c * dt_s - s * h)
        xp[1] = py + v * (s * dt_s + c * h)
        xp[2] = th + w * dt_s
        F[0, 2], F[0, 3], F[0, 4] = -v * s * dt_s, c * dt_s, -0.5 * v * s * dt_s * dt_s
        F[1, 2], F[1, 3], F[1, 4] = v * c * dt_s, s * dt_s, 0.5 * v * c * dt_s * dt_s
    xp[3], xp[4] = v, w
    F[2, 4] = dt_s
    xp[2] = (xp[2] + math.pi) % (2 * math.pi) - math.pi
    # Q = G diag(sa^2, sw^2) G^T at the prior heading
    h2 = 0.5 * dt_s * dt_s
    ga = np.array([h2 * math.cos(th), h2 * math.sin(th), 0.0, dt_s, 0.0])
    gw = np.array([0.0, 0.0, h2, 0.0, dt_s])
    FP = np.zeros((5, 5))
    for i in range(5):
        for j in range(5):
            acc = 0.0
            for k in range(5):
                acc += F[i, k] * P[k, j]
            FP[i, j] = acc
    Pp = np.empty((5, 5))
    for i in range(5):
        for j in range(5):
            acc = 0.0
            for k in range(5):
                acc += FP[i, k] * F[j, k]
            Pp[i, j] = acc + accel_var * ga[i] * ga[j] + yaw_accel_var * gw[i] * gw[j]
    # update: S = P[:4, :4] + R, K = P[:, :4] S^-1
    S = np.empty((4, 4))
    for i in range(4):
        for j in range(4):
            S[i, j] = Pp[i, j]
        S[i, i] += r_diag[i]
    Si = _inv4(S)
    K = np.zeros((5, 4))
    for i in range(5):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += Pp[i, k] * Si[k, j]
            K[i, j] = acc
    y = np.empty(4)
    for i in range(4):
        y[i] = z[i] - xp[i]
    y[2] = (y[2] + math.pi) % (2 * math.pi) - math.pi
    for i in range(5):
        acc = 0.0
        for k in range(4):
            acc += K[i, k] * y[k]
        xn[i] = xp[i] + acc
    xn[2] = (xn[2] + math.pi) % (2 * math.pi) - math.pi
    A = np.eye(5)  # I - K H
    for i in range(5):
        for j in range(4):
            A[i, j] -= K[i, j]
    AP = np.zeros((5, 5))
    for i in range(5):
        for j in range(5):
            acc = 0.0
            for k in range(5):
                acc += A[i, k] * Pp[k, j]
            AP[i, j] = acc
    for i in range(5):
        for j in range(5):
            acc = 0.0
            for k in range(5):
                acc += AP[i, k] * A[j, k]
            kr = 0.0
            for k in range(4):
                kr += K[i, k] * r_diag[k] * K[j, k]
            Pn[i, j] = acc + kr
