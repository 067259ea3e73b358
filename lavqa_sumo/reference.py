"""The ego's reference trajectory: recorded by running the scenario without the obstacle.

The paper (Section "Experimental Setup"): "The reference trajectory of the ego-vehicle is collected by
running the full simulation without the obstacle vehicle." Here SUMO drives the ego on its route (its
own car-following and turn speeds; a TraCI lane change for ``lane_change`` maneuvers), and every step's
pose, speed and odometer are recorded. In a trial the ego follows this path by arc length, so braking
changes *when* it is where, never *where* it drives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .simulator import EGO_ID, ChangeLane, SimulationError, Simulator, TrialSetup, VehicleSpawn

__all__ = ["ReferenceTrajectory", "record_reference", "MAX_REFERENCE_S"]

MAX_REFERENCE_S = 300.0
"""Longest reference recorded before giving up on reaching the maneuver [s]."""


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
    """

    step_s: float
    pose: np.ndarray
    speed_mps: np.ndarray
    s_m: np.ndarray
    maneuver_start_step: int
    maneuver_end_step: int

    @property
    def n_steps(self) -> int:
        return len(self.s_m)

    @property
    def duration_s(self) -> float:
        return (self.n_steps - 1) * self.step_s

    @property
    def end_s_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def conflict_s_m(self) -> float:
        """Arc length at which the maneuver begins: the ego enters the conflict area here [m]."""
        return float(self.s_m[self.maneuver_start_step])

    @property
    def maneuver_start_s(self) -> float:
        return self.maneuver_start_step * self.step_s

    @property
    def maneuver_end_s(self) -> float:
        return self.maneuver_end_step * self.step_s

    def pose_at(self, s_m: float) -> tuple[float, float, float]:
        """Centre pose at arc length ``s_m``, linearly interpolated (clamped to the ends)."""
        s = self.s_m
        i = int(np.searchsorted(s, s_m, side="right")) - 1
        i = min(max(i, 0), len(s) - 2)
        ds = s[i + 1] - s[i]
        f = 0.0 if ds <= 0 else min(max((s_m - s[i]) / ds, 0.0), 1.0)
        p = self.pose[i] + f * (self.pose[i + 1] - self.pose[i])
        return (float(p[0]), float(p[1]), float(p[2]))

    def poses_at(self, s_m) -> np.ndarray:
        """:meth:`pose_at` for an array of arc lengths: (N, 3), the same interpolation, vectorised."""
        q = np.asarray(s_m, dtype=float)
        s = self.s_m
        i = np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(s) - 2)
        ds = s[i + 1] - s[i]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = np.where(ds <= 0, 0.0, np.clip((q - s[i]) / np.where(ds <= 0, 1.0, ds), 0.0, 1.0))
        return self.pose[i] + f[:, None] * (self.pose[i + 1] - self.pose[i])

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
        ahead = s[i + 1:i + 1 + n_steps]
        if len(ahead) < n_steps:
            extra = n_steps - len(ahead)
            ahead = np.concatenate([ahead, s[-1] + v[-1] * self.step_s * np.arange(1, extra + 1)])
        return ahead + (s_m - s[i])

    def target_speed(self, s_m: float) -> float:
        """The reference's speed on the step after the one at arc length ``s_m`` [m/s].

        Tracking this from a state on the reference reproduces the reference exactly (SUMO's Euler
        update: ``s[k+1] = s[k] + v[k+1] * dt``).
        """
        s, v = self.s_m, self.speed_mps
        if s_m >= s[-1]:
            return float(v[-1])
        i = int(np.searchsorted(s, s_m, side="right")) - 1
        i = min(max(i, 0), len(s) - 2)
        return float(v[i + 1])


def record_reference(simulator: Simulator, scenario, ego_depart_pos_m: float, ego_depart_speed_mps: float,
                     step_s: float) -> ReferenceTrajectory:
    """Run ``scenario`` without its obstacle and record the ego's trajectory.

    The recording ends ``maneuver.post_maneuver_s`` after the maneuver ends (or when the ego leaves the
    network, if that is earlier and the maneuver has ended).
    """
    m = scenario.spec.maneuver
    setup = TrialSetup(
        network=scenario.network, routes=scenario.routes, seed=0, step_s=step_s,
        ego=VehicleSpawn(EGO_ID, scenario.ego_type.id, scenario.ego_edges, 0.0, ego_depart_pos_m,
                         ego_depart_speed_mps),
        obstacles=(), ego_autopilot=True, lane_change_duration_s=m.duration_s,
    )
    post_steps = int(round(m.post_maneuver_s / step_s))
    lc_steps = int(round(m.duration_s / step_s))
    max_steps = int(round(MAX_REFERENCE_S / step_s))
    rows = []
    start = end = None
    sim = simulator.start(setup)
    try:
        world = sim.world()
        for k in range(max_steps):
            ego = world.ego
            if ego is None:
                break
            rows.append((ego.x_m, ego.y_m, ego.heading_rad, ego.speed_mps))
            if m.kind == "lane_change":
                if start is None and ego.edge_id == m.edge and ego.lane_pos_m >= m.pos_m:
                    start, end = k, k + lc_steps
                    sim.command_ego(ChangeLane(m.lane_offset))
            else:
                internal = ego.edge_id.startswith(":")
                if start is None and internal:
                    start = k
                elif start is not None and end is None and not internal:
                    end = k
            if end is not None and k >= end + post_steps:
                break
            world = sim.step()
    finally:
        sim.close()
    if start is None or end is None or len(rows) <= end:
        where = f"edge {m.edge!r} pos {m.pos_m}" if m.kind == "lane_change" else "a junction"
        raise SimulationError(f"{scenario.source}: the ego never completed its maneuver at {where} "
                              f"(recorded {len(rows) * step_s:.1f} s without the obstacle)")
    a = np.asarray(rows, dtype=float)
    pose = a[:, :3].copy()
    pose[:, 2] = np.unwrap(pose[:, 2])
    # arc length from the speeds, as SUMO integrates (Euler: s[k+1] = s[k] + v[k+1] * dt); SUMO's own
    # odometer is not usable here, it jumps when the ego moves onto an opposite-direction lane
    s = np.concatenate([[0.0], np.cumsum(a[1:, 3] * step_s)])
    return ReferenceTrajectory(step_s, pose, a[:, 3].copy(), s, start, end)
