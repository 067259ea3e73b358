"""Decision methods: who decides what the ego executes while it approaches the conflict (pure Python).

A method is a policy object built per trial by :func:`make_method`, with
``plan(step, ego_state, scene) -> EgoPlan`` called once per step and ``record() -> dict`` (its columns
of ``trials.csv``). ``scene`` is the loop's :class:`Scene`: what the ego's perception knows at this
step (the tracked obstacles) and a function for the latency-induced collision probability.

* ``proceed``: no operator; the ego always carries out its maneuver (how dangerous the scenario is).
* ``baseline``: the paper's Baseline VQA. The simulated operator judges the question on the risk of
  the current scene as if its answer took effect now, ``LICP(t, 0)``.
* ``lavqa``: the operator sees what LAVQA shows, ``LICP(t, tau)``: the risk at the moment its answer
  takes effect.
* ``zero_latency``: the same operator with ``tau = 0`` (answers take effect the step they are asked):
  an oracle for the delay that brackets its effect.

Everything but the perceived risk (trigger, tracker, prediction, lambda, horizon, planner) is the same
for ``baseline``, ``lavqa`` and ``zero_latency``, so their difference is the latency compensation.

The question loop (:class:`RemoteOperator`), after the paper's Sections "VQA Triggering Condition and
Execution", "Latency Definition" and "Experimental Setup":

1. **Trigger.** At step ``k`` the ego raises a question when all of these hold: it is in its approach
   window (from ``approach_s`` before the maneuver's start on the reference until the maneuver's end;
   while stopped before the conflict it stays in the window), an obstacle is tracked, no question is
   waiting for its answer, the last question was asked at least ``question_interval_s`` ago, and one
   of: (a) the ego's own latency-agnostic risk ``LICP(t, 0)``, checked every ``monitor_every_s``, is at
   least ``rise_threshold`` and higher than at the previous check (an obstacle whose collision
   probability is rising); (b) the tracker's position uncertainty (the larger standard deviation of its
   position covariance) exceeds ``uncertainty_m`` (a region of high uncertainty); (c) the ego is
   yielding (it must ask again to be released).
2. **Question.** From the situation's template (:func:`lavqa_sumo.vqa.make_question`), naming the
   obstacle from its SUMO vehicle class and colour, with its closed answer space.
3. **Operator.** The best-effort operator answers from the perceived collision probability ``p``
   against ``lambda`` (``risk_threshold``, default 0.3): ``p > lambda`` withholds the maneuver (the
   answer space's stop word, e.g. "Yield"), otherwise it lets the ego go ("Proceed"). It sees the scene
   of the step the question was asked.
4. **Latency.** The answer takes effect exactly ``tau`` later (``round(tau / dt)`` steps); until then the
   ego carries on with its current plan. Questions are answered one at a time.
5. **Execution.** The answer text is parsed (:func:`lavqa_sumo.vqa.parse_answer`); the planner checks it
   (:func:`lavqa_sumo.vqa.check_answer`: outdated or infeasible); a valid stop becomes
   ``EgoPlan.stop_before(conflict)``, a valid go ``EgoPlan.CONTINUE``, a waypoint a stop at the
   waypoint's arc length. A rejected or unparsable answer is recorded with its reason and the ego keeps
   its safe default: the plan it is executing.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import check
from .control import EgoPlan
from .vqa import Answer, ParseError, Question, check_answer, make_question, parse_answer

__all__ = ["METHODS", "OPERATOR_METHODS", "OperatorSpec", "Scene", "make_method", "Proceed", "RemoteOperator"]


@dataclass(frozen=True)
class OperatorSpec:
    """``[sweep.operator]``: the simulated remote operator and the ego's question trigger."""

    risk_threshold: float = 0.3
    """lambda: the operator withholds the maneuver when the perceived collision probability exceeds it."""
    horizon_s: float = 0.4
    """LICP's planning horizon after the answer takes effect [s] (the paper: 40 steps of 0.01 s)."""
    approach_s: float = 3.0
    """The approach window opens this long before the maneuver starts on the reference [s]."""
    rise_threshold: float = 0.01
    """Trigger (a): the ego's own LICP(t, 0) at least this and rising."""
    uncertainty_m: float = 1.0
    """Trigger (b): tracker position standard deviation above this [m]."""
    monitor_every_s: float = 0.1
    """How often the ego checks its own risk for trigger (a) [s]."""
    question_interval_s: float = 0.1
    """Least time between two questions [s] (matters for short latencies)."""

    def __post_init__(self):
        check(0 < self.risk_threshold < 1, "risk_threshold", f"lambda must be in (0, 1), got {self.risk_threshold:g}")
        check(0.01 <= self.horizon_s <= 10, "horizon_s", f"must be in [0.01, 10] s, got {self.horizon_s:g}")
        check(0 <= self.approach_s <= 60, "approach_s", f"must be in [0, 60] s, got {self.approach_s:g}")
        check(0 <= self.rise_threshold < 1, "rise_threshold", f"must be in [0, 1), got {self.rise_threshold:g}")
        check(0 < self.uncertainty_m <= 100, "uncertainty_m", f"must be in (0, 100] m, got {self.uncertainty_m:g}")
        check(0.01 <= self.monitor_every_s <= 10, "monitor_every_s", f"must be in [0.01, 10] s, got {self.monitor_every_s:g}")
        check(0.01 <= self.question_interval_s <= 10, "question_interval_s",
              f"must be in [0.01, 10] s, got {self.question_interval_s:g}")


@dataclass(frozen=True, eq=False)
class Scene:
    """What the ego knows at one step, as the loop hands it to a method.

    ``obstacle_ids``/``position_sd_m``: the tracked obstacles (closest first) and the larger standard
    deviation of each one's position estimate; ``risk(tau_s, plan)``: LICP(t, tau) of carrying on after
    ``tau_s`` of executing ``plan``, over all tracked obstacles (0 when none is tracked).
    """

    obstacle_ids: tuple[str, ...] = ()
    position_sd_m: tuple[float, ...] = ()
    risk: Callable[[float, EgoPlan], float] = lambda tau_s, plan: 0.0


class Proceed:
    """No operator: always follow the reference."""

    name = "proceed"
    needs_scene = False

    def plan(self, step: int, ego_state, scene: Scene | None = None) -> EgoPlan:
        return EgoPlan.CONTINUE

    def record(self, step_s: float) -> dict:
        return _empty_record()


@dataclass
class _Pending:
    question: Question
    answer_text: str
    perceived_risk: float
    effect_step: int
    log: dict


def _empty_record() -> dict:
    return {"questions": 0, "first_question_s": math.nan, "first_question": "", "answers": "",
            "executed": 0, "rejected": 0, "rejections": "", "peak_perceived_risk": math.nan,
            "braked": False, "brake_time_s": math.nan, "question_log": "[]"}


class RemoteOperator:
    """A vehicle that asks visual questions and a simulated best-effort operator who answers them.

    ``latency_s``: tau, from asking to the answer taking effect; ``perceived_tau_s``: the latency the
    operator accounts for (0 for ``baseline``, tau for ``lavqa``); ``respond(question, p)`` produces the
    answer text (default: the best-effort rule on lambda; tests inject others).
    """

    needs_scene = True

    def __init__(self, name: str, *, latency_s: float, perceived_tau_s: float, spec: OperatorSpec, reference,
                 situation: str, vehicle: str, emergency_decel_mps2: float, step_s: float,
                 respond: Callable[[Question, float], str] | None = None):
        self.name = name
        self.spec = spec
        self.reference = reference
        self.situation = situation
        self.vehicle = vehicle
        self.emergency_decel_mps2 = float(emergency_decel_mps2)
        self.step_s = float(step_s)
        self.delay_steps = int(round(latency_s / step_s))
        self.perceived_tau_s = float(perceived_tau_s)
        self.respond = respond or self.best_effort
        start = max(0, reference.maneuver_start_step - int(round(spec.approach_s / step_s)))
        self.window_start_s_m = float(reference.s_m[start])
        self.window_end_s_m = math.inf  # the window stays open until the trial ends
        self.conflict_s_m = reference.conflict_s_m
        self.monitor_steps = max(1, int(round(spec.monitor_every_s / step_s)))
        self.interval_steps = max(1, int(round(spec.question_interval_s / step_s)))
        self.current = EgoPlan.CONTINUE
        self.pending: deque[_Pending] = deque()
        self.log: list[dict] = []
        self.next_id = 1
        self.current_question_id = 0
        self.last_asked_step: int | None = None
        self.last_monitor_step: int | None = None
        self.last_monitor_risk = math.nan
        self.peak_risk = math.nan
        self.brake_step: int | None = None

    # -- the operator ------------------------------------------------------------------------------
    def best_effort(self, question: Question, perceived_risk: float) -> str:
        """The paper's simulated operator: withhold (stop word) above lambda, else let the ego go."""
        word = question.answers[1] if perceived_risk > self.spec.risk_threshold else question.answers[0]
        return word.capitalize()

    # -- the loop ----------------------------------------------------------------------------------
    def plan(self, step: int, ego_state, scene: Scene) -> EgoPlan:
        self._deliver(step, ego_state)  # answers due now, so the next question can follow at once
        self._maybe_ask(step, ego_state, scene)
        self._deliver(step, ego_state)  # with tau = 0 the answer takes effect the step it is asked
        return self.current

    def _deliver(self, step: int, ego_state) -> None:
        while self.pending and self.pending[0].effect_step <= step:
            self._execute(self.pending.popleft(), step, ego_state)

    def _in_window(self, ego_state) -> bool:
        return self.window_start_s_m <= ego_state.s_m < self.window_end_s_m

    def _maybe_ask(self, step: int, ego_state, scene: Scene) -> None:
        if not scene.obstacle_ids or not self._in_window(ego_state):
            return
        closest = scene.obstacle_ids[0]
        # a question about another obstacle than the closest one is superseded by a new question
        superseded = bool(self.pending) and self.pending[-1].question.obstacle_id != closest
        if self.pending and not superseded:
            return
        if not superseded and self.last_asked_step is not None and step - self.last_asked_step < self.interval_steps:
            return
        reason = ""
        if superseded:
            reason = "superseded"
        elif self.current.is_stop:
            reason = "yielding"
        elif scene.position_sd_m and scene.position_sd_m[0] > self.spec.uncertainty_m:
            reason = "uncertainty"
        if not reason and (self.last_monitor_step is None or step - self.last_monitor_step >= self.monitor_steps):
            own = float(scene.risk(0.0, self.current))
            rising = own >= self.spec.rise_threshold and (math.isnan(self.last_monitor_risk) or own > self.last_monitor_risk)
            self.last_monitor_step, self.last_monitor_risk = step, own
            if rising:
                reason = "rising risk"
        if reason:
            self._ask(step, ego_state, scene, closest, reason)

    def _ask(self, step: int, ego_state, scene: Scene, obstacle_id: str, trigger: str) -> None:
        q = make_question(self.situation, self.vehicle, self.next_id, step, obstacle_id)
        self.next_id += 1
        self.current_question_id = q.question_id
        self.last_asked_step = step
        p = float(scene.risk(self.perceived_tau_s, self.current))
        self.peak_risk = p if math.isnan(self.peak_risk) else max(self.peak_risk, p)
        try:
            text = self.respond(q, p)
        except Exception as exc:  # a broken operator is recorded, not raised
            text = f"<operator error: {type(exc).__name__}: {exc}>"
        entry = {"id": q.question_id, "text": q.text, "options": list(q.answers), "trigger": trigger,
                 "asked_s": round(step * self.step_s, 6), "effect_s": round((step + self.delay_steps) * self.step_s, 6),
                 "perceived_risk": round(p, 6), "answer": text, "status": "pending"}
        self.log.append(entry)
        self.pending.append(_Pending(q, text, p, step + self.delay_steps, entry))

    def _execute(self, item: _Pending, step: int, ego_state) -> None:
        entry = item.log
        try:
            answer = parse_answer(item.answer_text, item.question)
        except ParseError as exc:
            entry["status"] = f"parse error: {exc}"
            return
        waypoint_s = None
        if answer.kind == "waypoint":
            waypoint_s = self._waypoint_s(answer)
        reason = check_answer(answer, current_question_id=self.current_question_id, ego_s_m=ego_state.s_m,
                              ego_v_mps=ego_state.v_mps, conflict_s_m=self.conflict_s_m,
                              emergency_decel_mps2=self.emergency_decel_mps2, waypoint_s_m=waypoint_s)
        if reason is None and answer.kind == "waypoint":
            reason = check_answer(Answer(answer.question_id, "stop"), current_question_id=self.current_question_id,
                                  ego_s_m=ego_state.s_m, ego_v_mps=ego_state.v_mps, conflict_s_m=waypoint_s,
                                  emergency_decel_mps2=self.emergency_decel_mps2)
        if reason is not None:
            entry["status"] = f"rejected: {reason}"
            return
        entry["status"] = "executed"
        if answer.kind == "go":
            self.current = EgoPlan.CONTINUE
        else:
            stop_s = self.conflict_s_m if answer.kind == "stop" else waypoint_s
            if not self.current.is_stop and self.brake_step is None:
                self.brake_step = step
            self.current = EgoPlan.stop_before(stop_s)

    def _waypoint_s(self, answer: Answer, max_lateral_m: float = 2.0) -> float | None:
        """The waypoint's arc length along the ego's path, or ``None`` if it is off the path."""
        xy = self.reference.pose[:, :2]
        d = np.hypot(xy[:, 0] - answer.waypoint[0], xy[:, 1] - answer.waypoint[1])
        i = int(np.argmin(d))
        return float(self.reference.s_m[i]) if d[i] <= max_lateral_m else None

    def record(self, step_s: float) -> dict:
        """This trial's question columns of ``trials.csv``."""
        import json

        for e in self.log:
            if e["status"] == "pending":
                e["status"] = "pending at end of trial"
        rec = _empty_record()
        if self.log:
            refused = [e for e in self.log if e["status"] != "executed" and not e["status"].startswith("pending")]
            rec.update(
                questions=len(self.log), first_question_s=self.log[0]["asked_s"], first_question=self.log[0]["text"],
                answers=";".join(e["answer"] for e in self.log),
                executed=sum(e["status"] == "executed" for e in self.log),
                rejected=len(refused), rejections=";".join(f"q{e['id']} {e['status']}" for e in refused),
                peak_perceived_risk=self.peak_risk, question_log=json.dumps(self.log, separators=(",", ":")))
        rec["braked"] = self.brake_step is not None
        rec["brake_time_s"] = self.brake_step * step_s if self.brake_step is not None else math.nan
        return rec


METHODS = {"proceed": "no operator: always carry out the maneuver",
           "baseline": "operator judges the current scene, LICP(t, 0)",
           "lavqa": "operator sees the latency-induced risk, LICP(t, tau)",
           "zero_latency": "operator with no delay (tau = 0): an oracle for the latency"}
OPERATOR_METHODS = ("baseline", "lavqa", "zero_latency")


def make_method(name: str, *, latency_s: float, reference, rng=None, operator: OperatorSpec | None = None,
                situation: str = "generic", vehicle: str = "vehicle", emergency_decel_mps2: float = 9.0,
                step_s: float = 0.01, respond=None):
    """A fresh policy for one trial. ``latency_s`` is the decision latency tau [s]."""
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r} (known: {', '.join(METHODS)})")
    if name == "proceed":
        return Proceed()
    operator = operator or OperatorSpec()
    tau = 0.0 if name == "zero_latency" else float(latency_s)
    perceived = tau if name == "lavqa" else 0.0
    return RemoteOperator(name, latency_s=tau, perceived_tau_s=perceived, spec=operator, reference=reference,
                          situation=situation, vehicle=vehicle, emergency_decel_mps2=emergency_decel_mps2,
                          step_s=step_s, respond=respond)
