"""The obstacle's driver model: a seeded speed profile with an Ornstein-Uhlenbeck acceleration.

A driver does not hold a speed exactly. The obstacle's acceleration is a stationary Ornstein-Uhlenbeck
process with sd ``accel_sd_mps2`` and correlation time ``accel_time_constant_s`` (``[obstacle]``),
sampled exactly at the step (``a[k+1] = a[k] e^(-dt/T) + sigma sqrt(1 - e^(-2 dt/T)) xi``), clipped to the
vehicle type's acceleration and deceleration, and integrated SUMO's way (``v[k+1] = v[k] + a[k] dt``)
within ``[0, the speed limit]``. The prediction's covariance is derived from the same model
(:func:`lavqa_sumo.risk.prediction.ou_position_variance`). ``accel_sd_mps2 = 0``: constant speed.

The profile is drawn from its own stream of the trial's seed, so the start conditions and the perception
noise are the same with or without it, and every method of a trial meets the same driver.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ou_speed_profile", "ramp_speed_profile", "ramp_distance_m", "ramp_time_s", "obstacle_rng"]


def obstacle_rng(seed: int) -> np.random.Generator:
    """The driver model's own stream of a trial's seed."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 2]))


def ou_speed_profile(
    v0_mps: float,
    n_steps: int,
    step_s: float,
    accel_sd_mps2: float,
    time_constant_s: float,
    rng: np.random.Generator,
    *,
    max_speed_mps: float = math.inf,
    accel_mps2: float = math.inf,
    decel_mps2: float = math.inf,
) -> np.ndarray:
    """Speeds (n_steps,) from insertion on: ``v[0] = v0``; constant where ``accel_sd_mps2 == 0``."""
    v = np.empty(n_steps)
    if n_steps == 0:
        return v
    if accel_sd_mps2 == 0:
        v[:] = v0_mps
        return v
    rho = math.exp(-step_s / time_constant_s)
    kick = accel_sd_mps2 * math.sqrt(1.0 - rho * rho)
    xi = rng.standard_normal(n_steps).tolist()  # Python floats: the loop below is scalar arithmetic
    a = accel_sd_mps2 * xi[0]  # stationary at insertion
    speed = float(v0_mps)
    out = [speed]
    top = max(float(max_speed_mps), float(v0_mps))
    for k in range(1, n_steps):
        applied = min(max(a, -decel_mps2), accel_mps2)
        speed = min(max(speed + applied * step_s, 0.0), top)
        out.append(speed)
        a = rho * a + kick * xi[k]
    v[:] = out
    return v


def ramp_speed_profile(
    v0_mps: float, n_steps: int, step_s: float, accel_mps2: float, max_speed_mps: float
) -> np.ndarray:
    """The scripted obstacle's speeds (n_steps,) from insertion on (``ObstacleSpec.accel_mps2``): from
    ``v0`` up by ``accel_mps2`` each second, integrated SUMO's way (``v[k+1] = v[k] + a dt``), held at
    ``max_speed_mps``; it never reacts to anyone (the co-author's harness's constant throttle)."""
    top = max(float(max_speed_mps), float(v0_mps))
    return np.minimum(float(v0_mps) + float(accel_mps2) * step_s * np.arange(n_steps), top)


def ramp_distance_m(v0_mps: float, accel_mps2: float, max_speed_mps: float, t_s: float) -> float:
    """How far the scripted obstacle drives in ``t_s`` after insertion [m] (the continuous ramp: its
    speed ``v0 + a t`` up to ``max_speed_mps``, then held)."""
    top = max(float(max_speed_mps), float(v0_mps))
    t_top = (top - v0_mps) / accel_mps2 if accel_mps2 > 0 else math.inf
    if t_s <= t_top:
        return v0_mps * t_s + 0.5 * accel_mps2 * t_s * t_s
    return v0_mps * t_top + 0.5 * accel_mps2 * t_top * t_top + top * (t_s - t_top)


def ramp_time_s(v0_mps: float, accel_mps2: float, max_speed_mps: float, distance_m: float) -> float:
    """The inverse of :func:`ramp_distance_m`: the time the scripted obstacle takes to drive
    ``distance_m`` from insertion [s]."""
    top = max(float(max_speed_mps), float(v0_mps))
    t_top = (top - v0_mps) / accel_mps2 if accel_mps2 > 0 else math.inf
    d_top = ramp_distance_m(v0_mps, accel_mps2, top, t_top) if math.isfinite(t_top) else math.inf
    if distance_m <= d_top:
        if accel_mps2 <= 0:
            return distance_m / v0_mps
        return (-v0_mps + math.sqrt(v0_mps * v0_mps + 2.0 * accel_mps2 * distance_m)) / accel_mps2
    return t_top + (distance_m - d_top) / top
