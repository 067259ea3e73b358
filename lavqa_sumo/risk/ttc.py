"""Time to collision on footprints and predicted paths, TTC (pure numpy): the signal of the ``ttc`` and
``ttc_lavqa`` operators and of the ROC analysis.

``TTC(t, tau)`` [s], deterministic (no covariance): the ego executes ``plan`` for ``tau`` (stepped by
the longitudinal controller at the reference's step, as the trial loop does), then both keep their
speeds from ``t + tau`` on:

* the ego along its reference path at its speed at ``t + tau`` (straight on past the path's end);
* each obstacle along each mode of its mixture prediction from the tracker's state at ``t``
  (:func:`~lavqa_sumo.risk.prediction.predict_mixture`): the mode's mean pose at ``t + tau + u``. That
  mean is constant speed along the mode's path at the lateral offset the obstacle has now (the
  prediction's unknown acceleration only widens the covariance, which TTC ignores); without a path,
  constant velocity along the estimated heading.

``TTC`` is the first ``u`` of the grid ``0, step_s, ..., horizon_s`` at which the ego's footprint (an
oriented rectangle of ``ego_size``) overlaps a mode's mean footprint (touching counts); the minimum over
the modes of weight at least ``min_mode_weight`` and over the obstacles; ``inf`` when none touches
within the horizon. It is the classical TTC (gap over closing speed, for two vehicles on a line) on the
predicted paths and the real footprints, resolved to ``step_s``. ``tau = 0`` is ``TTC(t)``, what the
``ttc`` operator perceives; ``TTC(t, tau)`` is what ``ttc_lavqa`` perceives.

Why modes above a weight floor, not the most likely mode: the mode weights favour the paths whose curves
the obstacle's speed allows, and at a junction several are about equally likely; taking the likeliest
would flip between them on noise. A floor keeps every plausible path (the conservative, worst-case TTC)
and drops only the paths the speed makes implausible. :func:`time_to_collision` has the signature of
:func:`~lavqa_sumo.risk.licp.latency_induced_collision_probability`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.ego.control import EgoPlan, EgoState, longitudinal_step
from lavqa_sumo.risk.geometry import footprint_series
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture

__all__ = ["TTCSpec", "time_to_collision", "ego_state_after", "ego_poses_at_constant_speed"]


@dataclass(frozen=True)
class TTCSpec:
    """How TTC is evaluated."""

    horizon_s: float = 10.0
    """The longest TTC looked for [s]; beyond it TTC is ``inf``."""
    step_s: float = 0.01
    """The resolution of the time grid after ``t + tau`` [s] (the simulation step by default)."""
    min_mode_weight: float = 0.1
    """A prediction mode counts when its weight is at least this (the likeliest always counts)."""

    def __post_init__(self):
        check(0 < self.horizon_s <= 60, "horizon_s", f"must be in (0, 60] s, got {self.horizon_s:g}")
        check(0 < self.step_s <= 1, "step_s", f"must be in (0, 1] s, got {self.step_s:g}")
        check(0 <= self.min_mode_weight <= 1, "min_mode_weight", f"must be in [0, 1], got {self.min_mode_weight:g}")

    @property
    def u_s(self) -> np.ndarray:
        """The time grid after ``t + tau`` [s]."""
        return np.arange(int(math.floor(self.horizon_s / self.step_s + 1e-9)) + 1) * self.step_s


def ego_state_after(reference, state: EgoState, plan: EgoPlan, limits, delay_steps: int) -> EgoState:
    """The ego's state after ``delay_steps`` steps (of ``reference.step_s``) of executing ``plan``."""
    for _ in range(int(delay_steps)):
        state = longitudinal_step(state, plan, reference, limits, reference.step_s)
    return state


def ego_poses_at_constant_speed(reference, state: EgoState, u_s, straight_from_s_m: float | None = None) -> np.ndarray:
    """Ego centre poses (T, 3) at ``s = state.s_m + state.v_mps * u`` along the reference path, straight
    on along its last heading past its end (and past ``straight_from_s_m``, a withheld maneuver's pivot,
    along the heading there: :meth:`~lavqa_sumo.ego.reference.ReferenceTrajectory.poses_on`)."""
    s = state.s_m + max(float(state.v_mps), 0.0) * np.asarray(u_s, dtype=float)
    if straight_from_s_m is not None:
        return reference.poses_on(s, straight_from_s_m)
    poses = reference.poses_at(s)
    beyond = s - float(reference.s_m[-1])
    past = beyond > 0
    if past.any():
        h = float(reference.pose[-1, 2])
        poses[past, 0] = reference.pose[-1, 0] + beyond[past] * math.cos(h)
        poses[past, 1] = reference.pose[-1, 1] + beyond[past] * math.sin(h)
        poses[past, 2] = h
    return poses


def _first_contact_s(ego_poses, ego_size, obstacle, t_s, u_s, spec: TTCSpec, prediction: PredictionSpec) -> float:
    mix = predict_mixture(obstacle.mean5, obstacle.cov5, obstacle.paths, t_s, prediction)
    keep = (mix.weights >= spec.min_mode_weight) | (mix.weights == mix.weights.max())
    best = math.inf
    for j in np.flatnonzero(keep):
        overlap, _ = footprint_series(ego_poses, ego_size, mix.means[j], obstacle.size)
        hit = np.flatnonzero(overlap)
        if hit.size:
            best = min(best, float(u_s[hit[0]]))
    return best


def time_to_collision(
    tau_s: float,
    reference,
    ego_state: EgoState,
    plan: EgoPlan,
    limits,
    ego_size,
    obstacles,
    spec: TTCSpec = TTCSpec(),
    prediction: PredictionSpec = PredictionSpec(),
    ahead_s: float = 0.0,
) -> float:
    """``TTC(t, tau)`` [s] (module docstring): ``ego_state``/``plan``: the ego at time t and what it is
    executing; ``obstacles``: the tracker's states at t (:class:`~lavqa_sumo.risk.licp.TrackedObstacle`).
    ``tau_s`` is rounded to whole steps of the reference. ``inf``: no contact within ``spec.horizon_s``.
    ``ahead_s``: the tracker's states are that much older than t (a stale view), so their prediction is
    shifted that much further (0: they are of t)."""
    if not obstacles:
        return math.inf
    delay = int(round(tau_s / reference.step_s))
    at_tau = ego_state_after(reference, ego_state, plan, limits, delay)
    u = spec.u_s
    pivot = plan.straight_from_s_m if plan.off_path(at_tau.s_m) else None  # a withheld maneuver stays so
    ego_poses = ego_poses_at_constant_speed(reference, at_tau, u, pivot)
    t = delay * reference.step_s + ahead_s + u
    return min(_first_contact_s(ego_poses, ego_size, o, t, u, spec, prediction) for o in obstacles)
