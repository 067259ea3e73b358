"""One trial, step by step: the tracker's estimate and LICP per latency (``python -m lavqa_sumo.trace``).

:func:`trace_trial` runs the trial (the ego always proceeding, the obstacle tracked by the EKF, LICP
evaluated for every latency), :func:`trace_table` is its per-step table and :func:`licp_crossings`
when LICP first reached a threshold.
"""

from __future__ import annotations

import numpy as np

from lavqa_sumo.sim.boundary import Simulator

__all__ = ["trace_trial", "trace_table", "licp_crossings"]


def trace_trial(simulator: Simulator, scenario, trial: int, seed: int, latency_ms, every: int):
    """Trial ``trial`` of ``scenario`` (the sweep's start conditions for base seed ``seed``) with the ego
    proceeding, LICP(t, tau) for every latency of ``latency_ms`` every ``every`` steps: its result."""
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    taus = tuple(v / 1000.0 for v in latency_ms)
    return run_trial(
        simulator,
        scenario,
        TrialConfig(
            method="proceed",
            latency_ms=0.0,
            trial=trial,
            seed=trial_seed(seed, scenario.name, trial),
            risk_taus_s=taus,
            risk_every_steps=every,
        ),
    )


def trace_table(r, latency_ms):
    """The trial's steps (pandas DataFrame): time, true and estimated obstacle pose, the estimate's sds,
    the footprint overlap and a column of LICP per latency (``licp_<ms>ms``)."""
    import pandas as pd  # at the edge

    k = len(r.ego_pose)
    est, est_cov, licp = r.series("estimate"), r.series("estimate_cov"), r.series("licp")
    table = pd.DataFrame(
        {
            "time_s": np.arange(k) * r.reference.step_s,
            "ego_x_m": r.ego_pose[:, 0],
            "ego_y_m": r.ego_pose[:, 1],
            "ego_heading_rad": r.ego_pose[:, 2],
            "obstacle_x_m": r.obstacle_pose[:, 0],
            "obstacle_y_m": r.obstacle_pose[:, 1],
            "obstacle_heading_rad": r.obstacle_pose[:, 2],
            "estimate_x_m": est[:, 0],
            "estimate_y_m": est[:, 1],
            "estimate_heading_rad": est[:, 2],
            "estimate_speed_mps": est[:, 3],
            "estimate_x_sd_m": np.sqrt(est_cov[:, 0, 0]),
            "estimate_y_sd_m": np.sqrt(est_cov[:, 1, 1]),
            "estimate_heading_sd_rad": np.sqrt(est_cov[:, 2, 2]),
            "overlap": r.overlap,
        }
    )
    for j, ms in enumerate(latency_ms):
        table[f"licp_{ms:g}ms"] = licp[:, j]
    return table


def licp_crossings(r, latency_ms, threshold: float) -> list[tuple[float, float, float]]:
    """Per latency ``(ms, first time LICP >= threshold [s], how long before the collision [s])``; NaN
    where it never did, or the trial did not collide."""
    licp = r.series("licp")
    hit = r.row["collision_time_s"]
    out = []
    for j, ms in enumerate(latency_ms):
        above = np.flatnonzero(np.nan_to_num(licp[:, j]) >= threshold)
        first = above[0] * r.reference.step_s if above.size else float("nan")
        lead = hit - first if r.row["collided"] and above.size else float("nan")
        out.append((ms, first, lead))
    return out
