"""Act: the ego's longitudinal controller and the command to the simulator.

:class:`Act` advances the ego's :class:`~lavqa_sumo.ego.control.EgoState` along its reference under
the plan (``controller``, by default :func:`lavqa_sumo.ego.control.longitudinal_step`) and commands the
ego (:class:`~lavqa_sumo.sim.boundary.PlaceEgo`) to the pose at its new arc length on the plan's path
(the reference, or past a withheld maneuver's pivot the straight line on:
:meth:`~lavqa_sumo.ego.reference.ReferenceTrajectory.pose_on`); the commands are kept for replays
(``TrialResult.ego_commands``).
"""

from __future__ import annotations

from typing import Callable

from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.sim.boundary import PlaceEgo

__all__ = ["Act", "Controller"]

Controller = Callable[[EgoState, EgoPlan, ReferenceTrajectory, Limits, float], EgoState]
"""``controller(state, plan, reference, limits, step_s) -> state`` one step later."""


class Act:
    """Executes a plan for one step and commands the ego in ``sim``."""

    def __init__(
        self,
        sim,
        reference: ReferenceTrajectory,
        limits: Limits,
        step_s: float,
        controller: Controller = longitudinal_step,
    ):
        self.sim, self.reference, self.limits, self.step_s = sim, reference, limits, float(step_s)
        self.controller = controller
        self.commands: list[tuple] = []
        """``(x, y, heading, speed)`` of each step's command."""

    def step(self, state: EgoState, plan: EgoPlan) -> EgoState:
        """The ego's state one step later under ``plan``, commanded to the simulator."""
        state = self.controller(state, plan, self.reference, self.limits, self.step_s)
        x, y, h = self.reference.pose_on(state.s_m, plan.straight_from_s_m)
        self.sim.command_ego(PlaceEgo(x, y, h, state.v_mps))
        self.commands.append((x, y, h, state.v_mps))
        return state
