"""Perceived collision probability over time and the detection delays of a delayed operator (pure numpy).

The paper's Section "Perceived Collision Probability Over Different Latencies": the ground truth
(:func:`ground_truth_risk`), the latency-agnostic operator's ``LICP(t - tau, 0)``
(:func:`perceived_baseline`) and LAVQA's ``LICP(t - tau, tau)`` (:func:`perceived_lavqa`), each curve
indexed by the moment it is about, and :func:`detection_times` (definitions: ``docs/risk.md``,
"Perceived risk").
"""

from __future__ import annotations

import numpy as np

from lavqa_sumo.risk.collision import collision_probability_batch

__all__ = ["ground_truth_risk", "perceived_baseline", "perceived_lavqa", "detection_times", "shift_steps"]


def ground_truth_risk(
    ego_pose, ego_size, obstacle_pose, obstacle_size, position_sd_m: float, heading_sd_rad: float, horizon_steps: int
) -> np.ndarray:
    """``GT(t)`` per step (K,) from the true poses (K, 3) of a trial (obstacle NaN while absent)."""
    ego_pose = np.asarray(ego_pose, dtype=float)
    obstacle_pose = np.asarray(obstacle_pose, dtype=float)
    k = ego_pose.shape[0]
    present = ~np.isnan(obstacle_pose[:, 0])
    cov = np.diag([position_sd_m**2, position_sd_m**2, heading_sd_rad**2])
    per_step = np.zeros(k)
    if present.any():
        per_step[present] = collision_probability_batch(
            ego_pose[present], ego_size, obstacle_pose[present], cov, obstacle_size
        )
    # max over the horizon after each step (the window is cut at the end of the trial)
    gt = per_step.copy()
    for h in range(1, horizon_steps):
        gt[:-h] = np.maximum(gt[:-h], per_step[h:])
    return gt


def shift_steps(curve, steps: int) -> np.ndarray:
    """``curve(t - steps)``: the value at each step of the curve ``steps`` earlier (NaN before its start)."""
    curve = np.asarray(curve, dtype=float)
    out = np.full(curve.shape, np.nan)
    if steps == 0:
        return curve.copy()
    out[steps:] = curve[:-steps]
    return out


def perceived_baseline(licp_now, tau_steps: int) -> np.ndarray:
    """The latency-agnostic operator's perceived risk about each moment: ``LICP(t - tau, 0)``.

    ``licp_now``: LICP(t, 0) per step of the trial (from the tracker)."""
    return shift_steps(licp_now, tau_steps)


def perceived_lavqa(licp_tau, tau_steps: int) -> np.ndarray:
    """The LAVQA operator's perceived risk about each moment: ``LICP(t - tau, tau)``.

    ``licp_tau``: LICP(t, tau) per step of the trial."""
    return shift_steps(licp_tau, tau_steps)


def detection_times(curve, step_s: float, levels, before_step: int | None = None) -> list[float]:
    """First time [s] the curve reaches each level (NaN where it does not before ``before_step``)."""
    curve = np.nan_to_num(np.asarray(curve, dtype=float), nan=0.0)
    if before_step is not None:
        curve = curve[:before_step]
    out = []
    for level in levels:
        hit = np.flatnonzero(curve >= level)
        out.append(float(hit[0] * step_s) if hit.size else float("nan"))
    return out
