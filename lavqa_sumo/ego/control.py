"""The ego's local planner and longitudinal controller (pure Python/numpy, no simulator).

The ego follows its reference path by arc length ``s``. What it executes is an :class:`EgoPlan`:

* ``EgoPlan.CONTINUE``: track the reference speed at the current position;
* ``EgoPlan.brake_now(d)``: brake at once at the constant deceleration ``d`` to a standstill, wherever
  the ego is, and hold (the paper's yield: "The local planner of the vehicles executes a braking
  control immediately");
* ``EgoPlan.withhold(d, s_pivot)``: brake at once at ``d`` to a standstill with the maneuver withheld
  (the ``withhold`` yield, the co-author's harness's full brake with the wheels straightened): the
  ego's path is its reference up to ``s_pivot`` and, past it, the straight line along the reference's
  heading at ``s_pivot`` (:meth:`lavqa_sumo.ego.reference.ReferenceTrajectory.pose_on`);
* ``EgoPlan.stop_before(s_stop)``: brake to a stop with the front bumper at or before ``s_stop`` (the
  start of the conflict area), then hold (the ``stop_line`` yield variant). The deceleration is the
  constant one that stops exactly at ``s_stop``, limited by the vehicle type's emergency deceleration;
  a stop needing more than that is infeasible and the ego overshoots at full emergency braking. Once
  its speed is below what the comfortable deceleration removes in one step, it comes to rest (no
  creeping towards the line).

So the operator's answers map to plans: "proceed" -> CONTINUE, "yield"/"stop" -> brake_now (withhold in the
``withhold`` yield, stop_before in the ``stop_line`` one).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

__all__ = ["EgoPlan", "EgoState", "Limits", "required_deceleration", "longitudinal_step"]


@dataclass(frozen=True)
class EgoPlan:
    """What the ego is executing: follow the reference (no field set), stop before ``stop_s_m``, or
    brake now at ``brake_mps2`` to a standstill; with ``straight_from_s_m`` too, the brake withholds the
    maneuver: past that arc length the ego goes straight on along the reference's heading there."""

    stop_s_m: float | None = None
    brake_mps2: float | None = None
    straight_from_s_m: float | None = None
    CONTINUE: ClassVar["EgoPlan"]
    """Follow the reference (set below the class)."""

    @staticmethod
    def stop_before(stop_s_m: float) -> "EgoPlan":
        return EgoPlan(stop_s_m=float(stop_s_m))

    @staticmethod
    def brake_now(decel_mps2: float) -> "EgoPlan":
        if not decel_mps2 > 0:
            raise ValueError(f"a brake needs a positive deceleration, got {decel_mps2}")
        return EgoPlan(brake_mps2=float(decel_mps2))

    @staticmethod
    def withhold(decel_mps2: float, straight_from_s_m: float) -> "EgoPlan":
        """Brake now at ``decel_mps2`` to a standstill, the maneuver withheld: straight on past
        ``straight_from_s_m`` (the pivot) along the path's heading there."""
        return dataclasses.replace(EgoPlan.brake_now(decel_mps2), straight_from_s_m=float(straight_from_s_m))

    def off_path(self, s_m: float) -> bool:
        """Whether an ego at arc length ``s_m`` has left its reference path under this plan (withheld
        maneuver, past the pivot): it can no longer take up its maneuver."""
        return self.straight_from_s_m is not None and s_m > self.straight_from_s_m

    @property
    def is_stop(self) -> bool:
        return self.stop_s_m is not None or self.brake_mps2 is not None


EgoPlan.CONTINUE = EgoPlan()


class EgoState(NamedTuple):
    """Longitudinal state along the reference: arc length [m], speed [m/s], last acceleration [m/s^2]
    (immutable; a named tuple because the controller makes one every step, and the LICP's look-ahead
    many more)."""

    s_m: float
    v_mps: float
    a_mps2: float = 0.0


@dataclass(frozen=True)
class Limits:
    """Acceleration limits of the ego's vehicle type [m/s^2] (all positive)."""

    accel_mps2: float
    decel_mps2: float
    emergency_decel_mps2: float


def required_deceleration(s_m: float, v_mps: float, stop_s_m: float) -> float:
    """Constant deceleration that stops a vehicle at ``s_m`` with speed ``v_mps`` exactly at ``stop_s_m``.

    ``v^2 / (2 d)``; infinite when the stop line is reached or passed while still moving.
    """
    gap = stop_s_m - s_m
    if v_mps <= 0.0:
        return 0.0
    if gap <= 0.0:
        return float("inf")
    return v_mps * v_mps / (2.0 * gap)


def longitudinal_step(state: EgoState, plan: EgoPlan, reference, limits: Limits, dt_s: float) -> EgoState:
    """Advance the ego by one step under ``plan`` (Euler, as SUMO: ``s += v_new * dt``)."""
    v = state.v_mps
    if plan.brake_mps2 is not None:
        a = -min(plan.brake_mps2, v / dt_s)  # to a standstill, then hold
    elif plan.stop_s_m is None:
        target = reference.target_speed(state.s_m)
        a = (target - v) / dt_s
        # the reference obeys the same limits; the tolerance absorbs rounding in SUMO's output
        a = min(max(a, -limits.emergency_decel_mps2), limits.accel_mps2 * (1 + 1e-9) + 1e-9)
    else:
        d = required_deceleration(state.s_m, v, plan.stop_s_m)
        a = -min(d, limits.emergency_decel_mps2)
        if v <= limits.decel_mps2 * dt_s:  # come to rest instead of creeping towards the line forever
            a = -v / dt_s
    v_new = max(0.0, v + a * dt_s)
    a = (v_new - v) / dt_s
    return EgoState(state.s_m + v_new * dt_s, v_new, a)
