"""The obstacle tracker: filterpy's ``ExtendedKalmanFilter`` with the CTRV model of
:mod:`lavqa_sumo.risk.tracking` (the paper's EKF, Section "Experimental Setup").

Kept apart from the model and the specs so that importing those does not import filterpy (and with it
scipy.stats, about 1 s of a process's start).
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk.tracking import (
    _H,
    HARNESS_NOISE,
    HARNESS_P0,
    PerceptionSpec,
    TrackingSpec,
    _residual,
    ctrv_ekf_batch,
    ctrv_ekf_step,
    ctrv_jacobian,
    ctrv_process_noise,
    ctrv_transition,
    euler_jacobian,
    euler_transition,
    wrap_angle,
)

__all__ = ["CTRVTracker", "HarnessTracker", "make_tracker", "step_trackers"]


class CTRVTracker(ExtendedKalmanFilter):
    """filterpy's EKF with the CTRV model; initialised from the first observation.

    Use :meth:`step` once per simulation step with that step's observation.
    """

    def __init__(self, z0, perception: PerceptionSpec, tracking: TrackingSpec):
        super().__init__(dim_x=5, dim_z=4)
        self.tracking = tracking
        self.R = np.diag(
            [
                perception.position_sd_m**2,
                perception.position_sd_m**2,
                perception.heading_sd_rad**2,
                perception.speed_sd_mps**2,
            ]
        )
        self.x = np.array([z0[0], z0[1], z0[2], z0[3], 0.0])
        self.P = np.diag([*np.diag(self.R), tracking.initial_yaw_rate_sd_radps**2])
        self._dt: float | None = None
        self._r_diag = np.ascontiguousarray(np.diag(self.R))
        self._noise = (float(tracking.accel_sd_mps2**2), float(tracking.yaw_accel_sd_radps2**2))
        self.compiled = JIT
        """Whether :meth:`step`'s :func:`ctrv_ekf_step` is compiled (else it runs as Python, to the same
        bits); many compiled trackers are stepped in one call (:func:`step_trackers`)."""

    def predict_x(self, u=0):
        self.x = ctrv_transition(self.x, self._dt)

    def predict_dt(self, dt_s: float) -> None:
        """Propagate the state and covariance by ``dt_s`` (F is the Jacobian at the prior state)."""
        self._dt = dt_s
        self.F = ctrv_jacobian(self.x, dt_s)
        self.Q = ctrv_process_noise(self.x, dt_s, self.tracking.accel_sd_mps2, self.tracking.yaw_accel_sd_radps2)
        self.predict()
        self.x[2] = float(wrap_angle(self.x[2]))

    def correct(self, z) -> None:
        """filterpy's ``update`` (Joseph form) for the linear observation ``z = H x``, ``H = [I4 0]``.

        The same arithmetic as ``ExtendedKalmanFilter.update`` with ``HJacobian = H`` (a test checks
        it), written out for the constant ``H``: 4 x 4 inverse by numpy instead of scipy's checked one,
        about 4x faster, and this runs every step.
        """
        P = self.P
        PHT = P[:, :4]
        S = P[:4, :4] + self.R
        K = PHT @ np.linalg.inv(S)
        y = _residual(np.asarray(z, dtype=float), self.x[:4])
        self.x = self.x + K @ y
        I_KH = self._I.copy()
        I_KH[:, :4] -= K
        self.P = I_KH @ P @ I_KH.T + K @ self.R @ K.T
        self.S, self.K, self.y, self.z = S, K, y, np.asarray(z, dtype=float).copy()
        self.x[2] = float(wrap_angle(self.x[2]))

    def correct_filterpy(self, z) -> None:
        """The same update through filterpy's generic ``update`` (the reference for :meth:`correct`)."""
        self.update(np.asarray(z, dtype=float), lambda x: _H, lambda x: _H @ x, residual=_residual)
        self.x[2] = float(wrap_angle(self.x[2]))

    def step(self, z, dt_s: float) -> None:
        """Predict over one step, then update with its observation ``z``: :func:`ctrv_ekf_step`, compiled
        where :attr:`compiled`, else its loops run as Python, with the bits of the compiled kernel either
        way (only ``x`` and ``P`` are kept, not filterpy's intermediate ``S``, ``K``).

        Not :meth:`predict_dt` and :meth:`correct` without numba: those are the reference a test holds
        the kernel to, but they round differently (numpy's products and inverse), and the filter carries
        a last-bit difference forward and amplifies it (to about 1e-8 in a perceived risk), so a study
        run without the compiled kernels would not write the same tables
        (``tests/test_csv_precision.py``).

        ``x`` and ``P`` are new arrays after each step, never written into afterwards, so a caller may
        keep the previous ones without copying them."""
        self.x, self.P = ctrv_ekf_step(self.x, self.P, z, float(dt_s), self._r_diag, *self._noise)

    @property
    def pose_mean(self) -> np.ndarray:
        """``(x, y, heading)`` of the estimate."""
        return self.x[:3].copy()

    @property
    def pose_cov(self) -> np.ndarray:
        """3 x 3 covariance of ``(x, y, heading)``."""
        return self.P[:3, :3].copy()


def step_trackers(trackers, zs, dt_s: float) -> None:
    """:meth:`CTRVTracker.step` of each of ``trackers`` (compiled, of one perception and tracking spec) with
    its observation in ``zs``, in one compiled call (:func:`~lavqa_sumo.risk.tracking.ctrv_ekf_batch`: each
    row the bits of its own step). Each tracker's ``x`` and ``P`` become rows of this step's new arrays,
    never written into afterwards (as :meth:`CTRVTracker.step` leaves them)."""
    first = trackers[0]
    xs, ps = ctrv_ekf_batch(
        np.array([tr.x for tr in trackers]),
        np.array([tr.P for tr in trackers]),
        np.array(zs),
        float(dt_s),
        first._r_diag,
        *first._noise,
    )
    for i, tr in enumerate(trackers):
        tr.x, tr.P = xs[i], ps[i]


class HarnessTracker:
    """The co-author's CARLA harness's EKF (``TrackingSpec.model = "harness"``,
    ``../shared/notes/paper-mechanics.md``, "More of the harness"): the state ``(x, y, heading, speed,
    yaw_rate)`` stepped by :func:`~lavqa_sumo.risk.tracking.euler_transition`, the measurement position
    and yaw only (``z[:3]`` of an observation: speed is never measured, it is inferred from the
    positions), ``R = Q = 0.1 I`` per step, ``P0 = 1000 I``, the state started at the first observation
    with speed and yaw rate 0. One difference, ours: the heading's innovation is wrapped to [-pi, pi)
    (the harness's is not; near +-pi its estimate then jumps, a defect its prototype's replica measured,
    not a mechanism of the paper's).

    The interface of :class:`CTRVTracker` the loop uses: :meth:`step`, ``x``, ``P`` (new arrays each
    step), ``compiled`` (False: it is stepped on its own, never batched)."""

    compiled = False

    def __init__(self, z0, perception: PerceptionSpec | None = None, tracking: TrackingSpec | None = None):
        self.x = np.array([z0[0], z0[1], z0[2], 0.0, 0.0], dtype=float)
        self.P = np.eye(5) * HARNESS_P0
        self._q = np.eye(5) * HARNESS_NOISE
        self._r = np.eye(3) * HARNESS_NOISE

    def step(self, z, dt_s: float) -> None:
        """Predict over one step (Euler), then update with the observation's position and yaw."""
        F = euler_jacobian(self.x, dt_s)
        x = euler_transition(self.x, dt_s)
        P = F @ self.P @ F.T + self._q
        S = P[:3, :3] + self._r
        K = P[:, :3] @ np.linalg.inv(S)
        y = np.asarray(z[:3], dtype=float) - x[:3]
        y[2] = float(wrap_angle(y[2]))
        x = x + K @ y
        x[2] = float(wrap_angle(x[2]))
        I_KH = np.eye(5)
        I_KH[:, :3] -= K
        self.x, self.P = x, I_KH @ P @ I_KH.T + K @ self._r @ K.T

    @property
    def pose_mean(self) -> np.ndarray:
        return self.x[:3].copy()

    @property
    def pose_cov(self) -> np.ndarray:
        return self.P[:3, :3].copy()


def make_tracker(z0, perception: PerceptionSpec, tracking: TrackingSpec):
    """The tracker ``tracking.model`` names, started from the observation ``z0``."""
    if tracking.model == "harness":
        return HarnessTracker(z0, perception, tracking)
    return CTRVTracker(z0, perception, tracking)
