"""Decide: the trial's decision method (and through it the remote operator) chooses the ego's plan.

:class:`Decide` runs one method of the registry (:data:`lavqa_sumo.decision.methods.REGISTRY`), built for
the trial by :meth:`Decide.build`; a new method or variant is a :func:`~lavqa_sumo.decision.methods.register`
call, never a change of the loop.
"""

from __future__ import annotations

import numpy as np

from lavqa_sumo.decision.latency import LATENCY_STREAM
from lavqa_sumo.decision.methods import DecisionMethod, Scene, make_method
from lavqa_sumo.decision.vqa import describe_vehicle
from lavqa_sumo.ego.control import EgoPlan, EgoState

__all__ = ["Decide"]


class Decide:
    """The plan each step: ``policy.plan(k, state, scene)``."""

    def __init__(self, policy: DecisionMethod):
        self.policy = policy
        self.needs_scene = bool(policy.needs_scene)
        """Whether the method is handed a :class:`Scene` (tracking and risk), or the empty one."""
        self.stale_view_steps = int(getattr(policy, "stale_view_steps", 0))
        """How many steps of past tracks the method's ``Scene.stale_risk`` needs (0: none)."""
        self.stale_ahead_steps = int(getattr(policy, "ahead_steps", 0))
        """How far past those tracks' time the method predicts them (the perception placement's LAVQA)."""

    @classmethod
    def build(cls, config, scenario, reference, rng: np.random.Generator) -> "Decide":
        """The method of ``config`` (a :class:`~lavqa_sumo.study.trial.TrialConfig`) for one trial of
        ``scenario`` on ``reference``; ``rng`` is the trial's generator (after its start conditions),
        the latency draws come from the trial's own latency stream."""
        et, ot = scenario.ego_type, scenario.obstacle_type
        policy = make_method(
            config.method,
            latency_s=config.latency_ms / 1000.0,
            reference=reference,
            rng=rng,
            operator=config.operator,
            situation=scenario.spec.maneuver.question_situation,
            vehicle=describe_vehicle(ot.vclass, ot.color),
            emergency_decel_mps2=et.emergency_decel_mps2,
            decel_mps2=et.decel_mps2,
            step_s=config.step_s,
            respond=config.respond,
            latency=config.latency,
            latency_rng=np.random.default_rng(np.random.SeedSequence([int(config.seed), LATENCY_STREAM])),
            human=config.human,
        )
        return cls(policy)

    def step(self, k: int, state: EgoState, scene: Scene) -> EgoPlan:
        """The plan the ego executes from integer step ``k``."""
        return self.policy.plan(k, state, scene)

    def record(self, step_s: float) -> dict:
        """The method's columns of ``trials.csv``."""
        return self.policy.record(step_s)

    def timings(self) -> tuple:
        """``(asked, information, effect)`` steps of every answer that took effect (none without an
        operator): :attr:`lavqa_sumo.decision.operator.RemoteOperator.timings`."""
        return tuple(getattr(self.policy, "timings", ()))
