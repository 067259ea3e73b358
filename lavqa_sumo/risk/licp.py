"""Latency-induced collision probability, LICP (pure numpy): the paper's Definition "Latency-Induced
Collision Probability".

``LICP(t, tau)``: the ego's pose at ``t + tau`` follows the plan it is executing, the obstacle's comes
from the tracker's state at ``t`` through the mixture prediction; the per-step collision probabilities
over the planning horizon after ``t + tau`` (40 steps of 0.01 s) are combined by their maximum (why:
``docs/risk.md``, "LICP"). With ``tau = 0`` it is the risk the latency-agnostic baseline perceives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.ego.control import EgoPlan, EgoState, longitudinal_step
from lavqa_sumo.risk.collision import collision_probability_batch, combine_obstacles
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture

__all__ = [
    "LICPSpec",
    "TrackedObstacle",
    "LICPResult",
    "ego_poses_after",
    "licp_from_poses",
    "latency_induced_collision_probability",
]


@dataclass(frozen=True)
class LICPSpec:
    """How LICP is evaluated."""

    horizon_steps: int = 40
    """Planning horizon after t_d, in steps (the paper: 40)."""
    step_s: float = 0.01
    """The simulation step [s] (``lavqa_sumo.sim.boundary.STEP_S``)."""
    closest_only: bool = False
    """Only the obstacle closest to the ego now (the paper's choice); default: any obstacle."""

    def __post_init__(self):
        check(1 <= self.horizon_steps <= 10_000, "horizon_steps", "must be in [1, 10000]")
        check(0 < self.step_s <= 1, "step_s", "must be in (0, 1]")


@dataclass(frozen=True, eq=False)
class TrackedObstacle:
    """What the risk layer knows of an obstacle at time t: the tracker's state and the paths it can take."""

    mean5: np.ndarray
    """``(x, y, heading, speed, yaw_rate)`` estimate."""
    cov5: np.ndarray
    size: tuple[float, float]
    """``(length_m, width_m)``."""
    paths: tuple = ()


@dataclass(frozen=True, eq=False)
class LICPResult:
    value: float
    """LICP: the maximum over the horizon of the per-step collision probability."""
    per_step: np.ndarray
    """(H,) per-step probability (all obstacles combined)."""
    ego_poses: np.ndarray
    """(H, 3) ego poses from t_d on."""


def ego_poses_after(
    reference, state: EgoState, plan: EgoPlan, limits, step_s: float, delay_steps: int, horizon_steps: int
) -> np.ndarray:
    """Ego poses (H, 3) at ``t_d = t + delay_steps * dt`` and the ``horizon_steps - 1`` steps after it.

    Up to ``t_d`` the ego executes ``plan`` (what it is doing while the answer is on its way); from
    ``t_d`` on it carries on with its maneuver (``EgoPlan.CONTINUE``): the risk being asked about.
    When the ego is on its reference and carrying on anyway, the arc lengths are read off the
    reference (:meth:`~lavqa_sumo.reference.ReferenceTrajectory.continue_from`) instead of stepping.
    """
    s_list = None
    if (not plan.is_stop or delay_steps == 0) and abs(step_s - reference.step_s) < 1e-12:
        ahead = reference.continue_from(state.s_m, state.v_mps, delay_steps + horizon_steps - 1)
        if ahead is not None:  # and the recording keeps within the limits the controller applies
            speeds = np.diff(np.concatenate([[state.s_m], ahead])) / step_s
            dv = np.diff(np.concatenate([[state.v_mps], speeds]))
            if not (
                np.all(dv <= limits.accel_mps2 * step_s * (1 + 1e-6) + 1e-6)
                and np.all(dv >= -limits.emergency_decel_mps2 * step_s * (1 + 1e-6) - 1e-6)
            ):
                ahead = None
        if ahead is not None:
            s_list = np.concatenate([[state.s_m], ahead])[delay_steps:]
    if s_list is None:
        for _ in range(delay_steps):
            state = longitudinal_step(state, plan, reference, limits, step_s)
        s_list = np.empty(horizon_steps)
        for h in range(horizon_steps):
            s_list[h] = state.s_m
            state = longitudinal_step(state, EgoPlan.CONTINUE, reference, limits, step_s)
    return reference.poses_at(s_list)


def licp_from_poses(
    ego_poses,
    ego_size,
    obstacles,
    t0_s: float,
    spec: LICPSpec = LICPSpec(),
    prediction: PredictionSpec = PredictionSpec(),
) -> LICPResult:
    """LICP for given ego poses at ``t0_s, t0_s + dt, ...`` after the tracker's time (``t0_s = tau``)."""
    ego_poses = np.asarray(ego_poses, dtype=float)
    h = ego_poses.shape[0]
    t = t0_s + np.arange(h) * spec.step_s
    if spec.closest_only and len(obstacles) > 1:
        d = [np.hypot(o.mean5[0] - ego_poses[0, 0], o.mean5[1] - ego_poses[0, 1]) for o in obstacles]
        obstacles = [obstacles[int(np.argmin(d))]]

    def per_obstacle(o):
        mix = predict_mixture(o.mean5, o.cov5, o.paths, t, prediction)
        p = collision_probability_batch(ego_poses[None], ego_size, mix.means, mix.covs, o.size)  # (J, H)
        return mix.weights @ p

    per_step = np.broadcast_to(combine_obstacles(per_obstacle(o) for o in obstacles), (h,))
    return LICPResult(float(per_step.max()) if h else 0.0, per_step, ego_poses)


def latency_induced_collision_probability(
    tau_s: float,
    reference,
    ego_state: EgoState,
    plan: EgoPlan,
    limits,
    ego_size,
    obstacles,
    spec: LICPSpec = LICPSpec(),
    prediction: PredictionSpec = PredictionSpec(),
) -> LICPResult:
    """``LICP(t, tau)`` (paper, Definition "Latency-Induced Collision Probability").

    ``ego_state``/``plan``: the ego at time t and what it is executing; ``obstacles``: the tracker's
    states at t (:class:`TrackedObstacle`). ``tau_s`` is rounded to whole steps.
    """
    delay = int(round(tau_s / spec.step_s))
    poses = ego_poses_after(reference, ego_state, plan, limits, spec.step_s, delay, spec.horizon_steps)
    return licp_from_poses(poses, ego_size, obstacles, delay * spec.step_s, spec, prediction)
