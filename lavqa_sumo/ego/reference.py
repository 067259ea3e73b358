"""The ego's reference trajectory: the path and speed profile it follows by arc length (plain numpy data).

Recorded by :func:`lavqa_sumo.study.reference.record_reference` (the scenario run without its obstacle).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["ReferenceTrajectory"]


@dataclass(frozen=True, eq=False)
class ReferenceTrajectory:
    """The recorded plan, one row per step (``step_s`` apart).

    Attributes
    ----------
    pose : ndarray, shape (K, 3)
        Centre pose ``(x_m, y_m, heading_rad)``; heading unwrapped (continuous).
    speed_mps : ndarray, shape (K,)
    s_m : ndarray, shape (K,)
        Distance driven since the start [m], non-decreasing (the integral of the speed).
    maneuver_start_step, maneuver_end_step : int
        Steps at which the maneuver (lane change or the time on the junction) starts and ends.
    conflict_step : int or None
        First step at which the ego's footprint overlaps the obstacle's lane corridor (the conflict
        zone, :func:`lavqa_sumo.study.reference.footprint_conflict`); ``None``: not known, the
        maneuver's start stands in.
    """

    step_s: float
    pose: np.ndarray
    speed_mps: np.ndarray
    s_m: np.ndarray
    maneuver_start_step: int
    maneuver_end_step: int
    conflict_step: int | None = None

    @property
    def n_steps(self) -> int:
        return len(self.s_m)

    @property
    def duration_s(self) -> float:
        return (self.n_steps - 1) * self.step_s

    @cached_property
    def end_s_m(self) -> float:
        return float(self.s_m[-1])

    @cached_property
    def _lists(self) -> tuple[list, list, list]:
        """``s_m``, ``speed_mps`` and ``pose`` as Python lists, for the per-step scalar lookups
        (:meth:`pose_at`, :meth:`target_speed`): ``bisect`` on a list finds the same index as
        ``numpy.searchsorted`` at a tenth of the cost, with the same float arithmetic after it."""
        return self.s_m.tolist(), self.speed_mps.tolist(), self.pose.tolist()

    @property
    def conflict_s_m(self) -> float:
        """Arc length at which the ego's footprint first enters the obstacle's lanes (the conflict zone),
        or where the maneuver begins when that is not known [m]."""
        k = self.maneuver_start_step if self.conflict_step is None else self.conflict_step
        return float(self.s_m[k])

    @property
    def conflict_time_s(self) -> float:
        """Time on the reference at :attr:`conflict_s_m` [s]."""
        k = self.maneuver_start_step if self.conflict_step is None else self.conflict_step
        return k * self.step_s

    def lateral_acceleration_mps2(self, grid_m: float = 0.5, window_m: float = 2.5) -> np.ndarray:
        """|v^2 kappa| along the path [m/s^2], per step: the curvature is the heading's rate of change with
        arc length on a ``grid_m`` grid, averaged over ``window_m`` (SUMO's lane shapes are polylines, so
        the raw per-step rate has spikes at their vertices)."""
        s = self.s_m
        if s[-1] <= grid_m:
            return np.zeros(len(s))
        grid = np.arange(0.0, s[-1], grid_m)
        heading = np.interp(grid, s, self.pose[:, 2])
        kappa = np.gradient(heading, grid_m)
        n = max(1, int(round(window_m / grid_m)))
        kappa = np.convolve(kappa, np.ones(n) / n, mode="same")
        return np.abs(np.interp(s, grid, kappa)) * self.speed_mps**2

    @property
    def maneuver_start_s(self) -> float:
        return self.maneuver_start_step * self.step_s

    @property
    def maneuver_end_s(self) -> float:
        return self.maneuver_end_step * self.step_s

    def pose_at(self, s_m: float) -> tuple[float, float, float]:
        """Centre pose at arc length ``s_m``, linearly interpolated (clamped to the ends)."""
        s, _, pose = self._lists
        i = bisect.bisect_right(s, s_m) - 1
        i = min(max(i, 0), len(s) - 2)
        ds = s[i + 1] - s[i]
        f = 0.0 if ds <= 0 else min(max((s_m - s[i]) / ds, 0.0), 1.0)
        (x0, y0, h0), (x1, y1, h1) = pose[i], pose[i + 1]
        return (x0 + f * (x1 - x0), y0 + f * (y1 - y0), h0 + f * (h1 - h0))

    def poses_at(self, s_m) -> np.ndarray:
        """:meth:`pose_at` for an array of arc lengths: (N, 3), the same interpolation, vectorised."""
        q = np.asarray(s_m, dtype=float)
        s = self.s_m
        i = np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(s) - 2)
        ds = s[i + 1] - s[i]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(ds <= 0, 0.0, np.clip((q - s[i]) / np.where(ds <= 0, 1.0, ds), 0.0, 1.0))
        return self.pose[i] + f[:, None] * (self.pose[i + 1] - self.pose[i])

    def pose_on(self, s_m: float, straight_from_s_m: float | None) -> tuple[float, float, float]:
        """:meth:`pose_at` on the path of a plan (``EgoPlan.straight_from_s_m``): the reference up to the
        pivot ``straight_from_s_m`` (None: no pivot), past it the straight line along the reference's
        heading at the pivot (the maneuver withheld, the wheels straightened)."""
        if straight_from_s_m is None or s_m <= straight_from_s_m:
            return self.pose_at(s_m)
        x, y, h = self.pose_at(straight_from_s_m)
        d = s_m - straight_from_s_m
        return (x + d * math.cos(h), y + d * math.sin(h), h)

    def poses_on(self, s_m, straight_from_s_m: float | None) -> np.ndarray:
        """:meth:`pose_on` for an array of arc lengths: (N, 3)."""
        poses = self.poses_at(s_m)
        if straight_from_s_m is None:
            return poses
        d = np.asarray(s_m, dtype=float) - straight_from_s_m
        past = d > 0
        if past.any():
            x, y, h = self.pose_at(straight_from_s_m)
            poses[past, 0] = x + d[past] * math.cos(h)
            poses[past, 1] = y + d[past] * math.sin(h)
            poses[past, 2] = h
        return poses

    def continue_from(self, s_m: float, v_mps: float, n_steps: int, tol: float = 1e-9) -> np.ndarray | None:
        """Arc lengths after 1..n steps of following the reference from a state on it, else ``None``.

        A state is on the reference when its arc length and speed match a recorded step (within
        ``tol``); then following the reference (``EgoPlan.CONTINUE``) reproduces the recording, and past
        its end the ego keeps the last speed. This is what :func:`lavqa_sumo.control.longitudinal_step`
        computes step by step (a test checks it), without the Python loop.
        """
        s, v = self.s_m, self.speed_mps
        # the last recorded step at this arc length, as target_speed reads it (a standstill repeats s)
        i = int(np.searchsorted(s, s_m, side="right")) - 1
        if i < 0 or abs(s[i] - s_m) > tol or abs(v[i] - v_mps) > tol:
            return None
        ahead = s[i + 1 : i + 1 + n_steps]
        if len(ahead) < n_steps:
            extra = n_steps - len(ahead)
            ahead = np.concatenate([ahead, s[-1] + v[-1] * self.step_s * np.arange(1, extra + 1)])
        return ahead + (s_m - s[i])

    def target_speed(self, s_m: float) -> float:
        """The reference's speed on the step after the one at arc length ``s_m`` [m/s].

        Tracking this from a state on the reference reproduces the reference exactly (SUMO's Euler
        update: ``s[k+1] = s[k] + v[k+1] * dt``).
        """
        s, v, _ = self._lists
        if s_m >= s[-1]:
            return v[-1]
        i = bisect.bisect_right(s, s_m) - 1
        i = min(max(i, 0), len(s) - 2)
        return v[i + 1]
