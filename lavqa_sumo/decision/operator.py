"""The remote operator methods: a vehicle that asks visual questions, and a delayed simulated operator.

:class:`RemoteOperator` is the method (``baseline``, ``lavqa``, ``zero_latency``); it composes four
parts, each with one job, after the paper's Sections "VQA Triggering Condition and Execution",
"Latency Definition" and "Experimental Setup":

1. :class:`QuestionTrigger`: when the ego asks (by default at a fixed cadence through its approach
   window, several questions in flight; the ``rising_risk`` variant: one question in flight, a least
   interval, and rising risk, high uncertainty or yielding);
2. :class:`BestEffortOperator`: the simulated operator's answer from the perceived collision probability
   against lambda (:class:`TTCOperator`, of the ``ttc`` methods: from the perceived time to collision
   against theta);
3. :class:`AnswerExecutor`: parsing and checking an answer when it takes effect, tau later, and the plan
   it leaves the ego with;
4. :class:`QuestionLog`: every question's entry and the trial's columns of ``trials.csv``.
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.methods import (
    MethodContext,
    OperatorSpec,
    Scene,
    empty_record,
    register,
    yield_deceleration,
)
from lavqa_sumo.decision.vqa import Answer, ParseError, Question, check_answer, make_question, parse_answer
from lavqa_sumo.ego.control import EgoPlan, EgoState
from lavqa_sumo.ego.reference import ReferenceTrajectory

__all__ = [
    "QuestionTrigger",
    "BestEffortOperator",
    "TTCOperator",
    "AnswerExecutor",
    "QuestionLog",
    "RemoteOperator",
    "SIGNALS",
    "TTC_METHODS",
]

SIGNALS = ("risk", "ttc")
"""What an operator perceives: ``"risk"``, LICP (``scene.risk``), or ``"ttc"``, the time to collision
(``scene.ttc``)."""


_NOT_REFUSED = ("pending", "unanswered", "withdrawn")
"""Statuses of questions whose answer was not refused: still in flight, or (a person) never answered."""


@dataclass
class _Pending:
    question: Question
    answer_text: str
    perceived_risk: float
    effect_step: int
    log: dict


class QuestionTrigger:
    """When the ego raises a question (``docs/study.md``, "The question loop", step 1).

    ``trigger = "cadence"`` (the default): in the approach window (from ``approach_s`` before the
    maneuver's start on the reference until the ego has reached the maneuver's end), with an obstacle
    tracked, every ``question_interval_s``, whatever is in flight. So every method is asked the same
    questions at the same times, and the methods differ only in what the operator perceives.

    ``trigger = "rising_risk"`` (the variant): in the approach window (until the end of the trial), with
    an obstacle tracked and no question waiting, at least ``question_interval_s`` after the last
    question, and one of: (a) the ego's own ``LICP(t, 0)``, checked every ``monitor_every_s``, at least
    ``rise_threshold`` and higher than at the previous check; (b) the tracker's position sd above
    ``uncertainty_m``; (c) the ego yielding. A pending question about another obstacle than the closest
    is superseded at once.

    ``trigger = "instance"`` (the paper's VQA instance, l.271-277): as ``rising_risk`` until a go answer
    takes effect (:meth:`committed`); from then on the maneuver is committed and nothing is asked. A
    stop answer yields, and the ego yielding asks again (c) until a go answer commits it.

    With any trigger, an ego whose maneuver is withheld past its pivot (the ``withhold`` yield,
    ``EgoPlan.off_path``) asks nothing more: no answer could take the maneuver up again.
    """

    def __init__(self, spec: OperatorSpec, reference: ReferenceTrajectory, step_s: float):
        self.spec = spec
        self.cadence = spec.trigger == "cadence"
        self.instance = spec.trigger == "instance"
        self.done = False  # "instance": a go answer took effect, the maneuver is committed
        start = max(0, reference.maneuver_start_step - int(round(spec.approach_s / step_s)))
        self.window_start_s_m = float(reference.s_m[start])
        # cadence: the question is moot once the maneuver is done; rising risk: open until the trial ends
        self.window_end_s_m = float(reference.s_m[reference.maneuver_end_step]) if self.cadence else math.inf
        self.monitor_steps = max(1, int(round(spec.monitor_every_s / step_s)))
        self.interval_steps = max(1, int(round(spec.question_interval_s / step_s)))
        self.last_asked_step: int | None = None
        self.last_monitor_step: int | None = None
        self.last_monitor_risk = math.nan

    def idle(self, ego_state: EgoState) -> bool:
        """Whether nothing can be asked at this state whatever the scene: the maneuver committed, or the
        ego outside the question window (:meth:`reason`'s first test)."""
        return self.done or not (self.window_start_s_m <= ego_state.s_m < self.window_end_s_m)

    def reason(
        self, step: int, ego_state: EgoState, scene: Scene, pending_obstacle: str | None, current: EgoPlan
    ) -> str:
        """Why to ask now about ``scene.obstacle_ids[0]`` ("" for not now). ``pending_obstacle``: the
        obstacle of the question in flight (None if none); ``current``: the plan being executed."""
        if not scene.obstacle_ids or self.idle(ego_state):
            return ""
        if current.off_path(ego_state.s_m):
            return ""  # the maneuver is withheld for good (past its pivot): nothing is left to decide
        if self.cadence:
            due = self.last_asked_step is None or step - self.last_asked_step >= self.interval_steps
            return "cadence" if due else ""
        superseded = pending_obstacle is not None and pending_obstacle != scene.obstacle_ids[0]
        if pending_obstacle is not None and not superseded:
            return ""
        if not superseded and self.last_asked_step is not None and step - self.last_asked_step < self.interval_steps:
            return ""
        if superseded:
            return "superseded"
        if current.is_stop:
            return "yielding"
        if scene.position_sd_m and scene.position_sd_m[0] > self.spec.uncertainty_m:
            return "uncertainty"
        if self.last_monitor_step is None or step - self.last_monitor_step >= self.monitor_steps:
            own = float(scene.risk(0.0, current))
            rising = own >= self.spec.rise_threshold and (
                math.isnan(self.last_monitor_risk) or own > self.last_monitor_risk
            )
            self.last_monitor_step, self.last_monitor_risk = step, own
            if rising:
                return "rising risk"
        return ""

    def asked(self, step: int) -> None:
        self.last_asked_step = step

    def committed(self) -> None:
        """A go answer took effect: with ``trigger = "instance"`` the ego asks nothing more."""
        if self.instance:
            self.done = True


class BestEffortOperator:
    """The paper's simulated operator: withhold the maneuver (the stop word) when the perceived collision
    probability exceeds lambda (``risk_threshold``), else let the ego go."""

    def __init__(self, risk_threshold: float):
        self.risk_threshold = float(risk_threshold)

    def __call__(self, question: Question, perceived_risk: float) -> str:
        word = question.answers[1] if perceived_risk > self.risk_threshold else question.answers[0]
        return word.capitalize()


class TTCOperator:
    """The TTC operator: withhold the maneuver (the stop word) when the perceived time to collision is
    below theta (``ttc_threshold_s``), else let the ego go."""

    def __init__(self, ttc_threshold_s: float):
        self.ttc_threshold_s = float(ttc_threshold_s)

    def __call__(self, question: Question, perceived_ttc_s: float) -> str:
        word = question.answers[1] if perceived_ttc_s < self.ttc_threshold_s else question.answers[0]
        return word.capitalize()


class AnswerExecutor:
    """An answer when it takes effect: parsed, checked by the planner, and turned into the ego's plan.

    ``yield_mode = "brake"`` (the default): a stop is ``EgoPlan.brake_now(yield_decel_mps2)``, at once
    and wherever the ego is; it is rejected only when outdated or unparsable. ``"withhold"`` (the
    co-author's harness's brake, wheels straightened): the same brake with the maneuver withheld,
    ``EgoPlan.withhold(yield_decel_mps2, pivot)``, the pivot the maneuver's start on the reference or,
    inside the maneuver, where the ego is; once the ego is past the pivot it cannot take up its
    maneuver again, and a go answer is rejected as infeasible. ``"stop_line"`` (the variant): a stop
    is ``EgoPlan.stop_before(conflict)`` and is rejected as infeasible once that needs more than the
    emergency deceleration. A go is ``EgoPlan.CONTINUE`` and releases a yield (the ego
    accelerates back to its reference's speed from where it stands); a waypoint is a stop at its arc
    length. A rejected or unparsable answer leaves the plan being executed.

    Yields are released only by a go answer: the ego keeps asking while it yields (cadence, or the
    ``yielding`` trigger), so a go follows once the operator perceives the risk of proceeding at or
    below lambda; a yield never released is a deadlock (the trial ends at its time limit).
    """

    def __init__(
        self,
        reference: ReferenceTrajectory,
        emergency_decel_mps2: float,
        yield_mode: str = "brake",
        yield_decel_mps2: float | None = None,
    ):
        self.reference = reference
        self.conflict_s_m = reference.conflict_s_m
        self.emergency_decel_mps2 = float(emergency_decel_mps2)
        self.stop_line = yield_mode == "stop_line"
        self.withhold = yield_mode == "withhold"
        self.maneuver_start_s_m = float(reference.s_m[reference.maneuver_start_step])
        self.yield_decel_mps2 = float(yield_decel_mps2 if yield_decel_mps2 is not None else emergency_decel_mps2)
        self.current = EgoPlan.CONTINUE
        self.current_question_id = 0
        """The oldest question whose answer may still take effect."""
        self.brake_step: int | None = None
        self.releases = 0

    def execute(self, answer_text: str, question: Question, step: int, ego_state: EgoState) -> str:
        """Carry out an answer at ``step``; returns its status for the log."""
        try:
            answer = parse_answer(answer_text, question)
        except ParseError as exc:
            return f"parse error: {exc}"
        waypoint_s = None
        if answer.kind == "waypoint":
            waypoint_s = self._waypoint_s(answer)
        reason = check_answer(
            answer,
            current_question_id=self.current_question_id,
            ego_s_m=ego_state.s_m,
            ego_v_mps=ego_state.v_mps,
            conflict_s_m=self.conflict_s_m,
            emergency_decel_mps2=self.emergency_decel_mps2,
            waypoint_s_m=waypoint_s,
            stop_line=self.stop_line,
        )
        if reason is None and answer.kind == "waypoint" and waypoint_s is not None:
            reason = check_answer(
                Answer(answer.question_id, "stop"),
                current_question_id=self.current_question_id,
                ego_s_m=ego_state.s_m,
                ego_v_mps=ego_state.v_mps,
                conflict_s_m=waypoint_s,
                emergency_decel_mps2=self.emergency_decel_mps2,
            )
        if reason is None and answer.kind == "go" and self.current.off_path(ego_state.s_m):
            reason = "infeasible: the maneuver was withheld past its start, the ego is off its path"
        if reason is not None:
            return f"rejected: {reason}"
        if answer.kind == "go":
            if self.current.is_stop:
                self.releases += 1
            self.current = EgoPlan.CONTINUE
        else:
            if answer.kind == "stop" and self.withhold:
                pivot = max(ego_state.s_m, self.maneuver_start_s_m)
                plan = self.current if self.current.is_stop else EgoPlan.withhold(self.yield_decel_mps2, pivot)
            elif answer.kind == "stop" and not self.stop_line:
                plan = self.current if self.current.is_stop else EgoPlan.brake_now(self.yield_decel_mps2)
            else:
                stop_s = self.conflict_s_m if answer.kind == "stop" else waypoint_s
                assert stop_s is not None  # check_answer refuses a waypoint off the path
                plan = EgoPlan.stop_before(stop_s)
            if not self.current.is_stop and self.brake_step is None:
                self.brake_step = step
            self.current = plan
        return "executed"

    def _waypoint_s(self, answer: Answer, max_lateral_m: float = 2.0) -> float | None:
        """The waypoint's arc length along the ego's path, or ``None`` if it is off the path."""
        if answer.waypoint is None:
            return None
        xy = self.reference.pose[:, :2]
        d = np.hypot(xy[:, 0] - answer.waypoint[0], xy[:, 1] - answer.waypoint[1])
        i = int(np.argmin(d))
        return float(self.reference.s_m[i]) if d[i] <= max_lateral_m else None


class QuestionLog:
    """Every question of a trial (text, options, trigger, times, perceived risk, answer, status) and the
    trial's question columns of ``trials.csv``.

    ``trials.csv``'s ``question_log`` holds the trial's *decisions*, not all of its questions (with the
    cadence trigger a trial asks 50-60, mostly repeating the previous answer): the first question, every
    one whose answer differs from the one before, every one not executed, and the last. ``questions``,
    ``executed`` and ``rejected`` count them all; :attr:`entries` keeps them all in memory.

    ``signal = "ttc"`` (the ``ttc`` methods): the perceived value is a time to collision [s]; each entry's
    ``perceived_risk`` and ``perceived_ttc_s`` hold it (null: no contact within the TTC horizon), the
    trial's ``peak_perceived_risk`` is NaN (no collision probability was perceived) and
    :attr:`min_ttc_s` is the least TTC perceived. Every method keeps the same columns of ``trials.csv``,
    so the least TTC is not one of them (each kept entry of ``question_log`` has its ``perceived_ttc_s``)."""

    def __init__(self, step_s: float, signal: str = "risk"):
        self.step_s = float(step_s)
        self.entries: list[dict] = []
        self.peak_risk = math.nan
        self.ttc = signal == "ttc"
        self.min_ttc_s = math.inf

    def add(
        self, question: Question, trigger: str, step: int, effect_step: int, perceived_risk: float, answer_text: str
    ) -> dict:
        if self.ttc:
            self.min_ttc_s = min(self.min_ttc_s, perceived_risk)
        else:
            self.peak_risk = perceived_risk if math.isnan(self.peak_risk) else max(self.peak_risk, perceived_risk)
        perceived = round(perceived_risk, 6) if math.isfinite(perceived_risk) or not self.ttc else None
        entry = {
            "id": question.question_id,
            "text": question.text,
            "options": list(question.answers),
            "trigger": trigger,
            "asked_s": round(step * self.step_s, 6),
            "effect_s": round(effect_step * self.step_s, 6),
            "perceived_risk": perceived,
            **({"perceived_ttc_s": perceived} if self.ttc else {}),
            "answer": answer_text,
            "status": "pending",
        }
        self.entries.append(entry)
        return entry

    def record(self, step_s: float, brake_step: int | None, releases: int = 0) -> dict:
        log = self.entries
        for e in log:
            if e["status"] == "pending":
                e["status"] = "pending at end of trial"
        rec = empty_record()
        if log:
            refused = [e for e in log if e["status"] != "executed" and not e["status"].startswith(_NOT_REFUSED)]
            kept = [
                e
                for i, e in enumerate(log)
                if i == 0 or i == len(log) - 1 or e["answer"] != log[i - 1]["answer"] or e["status"] != "executed"
            ]
            rec.update(
                questions=len(log),
                first_question_s=log[0]["asked_s"],
                first_question=log[0]["text"],
                answers=";".join(e["answer"] for e in log),
                executed=sum(e["status"] == "executed" for e in log),
                rejected=len(refused),
                rejections=";".join(f"q{e['id']} {e['status']}" for e in refused),
                peak_perceived_risk=self.peak_risk,
                question_log=json.dumps(kept, separators=(",", ":")),
            )
        rec["braked"] = brake_step is not None
        rec["brake_time_s"] = brake_step * step_s if brake_step is not None else math.nan
        rec["released"] = int(releases)
        return rec


class RemoteOperator:
    """A vehicle that asks visual questions and a simulated operator who answers them tau later.

    ``latency_s``: tau, from asking to the answer taking effect (``round(tau / dt)`` steps);
    ``latency`` (a drawn :class:`~lavqa_sumo.decision.latency.LatencyModel`): instead, each question's
    own delay, drawn from ``latency_rng`` as it is asked; ``perceived_tau_s``: the latency the operator
    accounts for (0 for ``baseline``, tau, or the stated quantile of a drawn latency, for ``lavqa``);
    ``respond(question, p)`` produces the answer text (default :class:`BestEffortOperator`, or
    :class:`TTCOperator` for ``signal = "ttc"``); ``signal``: what the operator perceives, LICP
    (``scene.risk``) or the time to collision (``scene.ttc``), at ``perceived_tau_s``; everything else
    (trigger, questions, delays, execution) is the same for both.

    Where tau lies is ``spec.latency_placement`` (:class:`~lavqa_sumo.decision.methods.OperatorSpec`):
    ``"decision"``: the operator sees the scene of the step the question was asked (or, with
    ``stale_view``, as tracked tau before it) and the answer takes effect tau later; ``"perception"``:
    the operator sees the scene as tracked tau before the question (``Scene.stale_risk`` /
    ``Scene.stale_ttc``, LAVQA's prediction shifted ``perceived_tau_s`` further) and the answer takes
    effect at once. :attr:`timings` keeps, for every answer that took effect, the step it was asked, the
    step of the newest observation behind it and the step it took effect.
    """

    needs_scene = True

    def __init__(
        self,
        name: str,
        *,
        latency_s: float,
        perceived_tau_s: float,
        spec: OperatorSpec,
        reference: ReferenceTrajectory,
        situation: str,
        vehicle: str,
        emergency_decel_mps2: float,
        step_s: float,
        respond: Callable[[Question, float], str] | None = None,
        decel_mps2: float | None = None,
        latency: LatencyModel | None = None,
        latency_rng: np.random.Generator | None = None,
        signal: str = "risk",
        stale_view: bool = False,
    ):
        if signal not in SIGNALS:
            raise ValueError(f"signal must be one of {', '.join(SIGNALS)}, got {signal!r}")
        self.name = name
        self.signal = signal
        self.spec = spec
        self.situation = situation
        self.vehicle = vehicle
        self.step_s = float(step_s)
        tau_steps = int(round(latency_s / step_s))
        self.perception = spec.latency_placement == "perception"
        """tau lies in the perception: the operator's information is tau old, its answer acts at once."""
        self.delay_steps = 0 if self.perception else tau_steps
        """Steps from a question to its answer taking effect."""
        self.stale_view_steps = tau_steps if self.perception or stale_view else 0
        """How old the tracks the operator judges are [steps]: tau under the perception placement; with
        ``stale_view`` under the decision placement all of tau on top of the answer's delay (the
        co-author's harness's delayed observations, judged as if current: ``Scene.stale_risk``)."""
        self.ahead_steps = int(round(perceived_tau_s / step_s)) if self.perception else 0
        """Under the perception placement, how far past the stale tracks' time the operator predicts
        (LAVQA: tau; the baseline: 0)."""
        if stale_view and signal != "risk" and not self.perception:
            raise ValueError("a stale view is of the collision probability (signal 'risk')")
        self.latency = latency if latency is not None and latency.drawn else None
        if self.latency is not None and latency_rng is None:
            raise ValueError("a drawn latency needs the trial's latency stream (latency_rng)")
        if self.latency is not None and self.perception:
            raise ValueError('a drawn latency is placed in the decision (latency_placement = "decision")')
        self.timings: list[tuple[int, int, int]] = []
        """``(asked, information, effect)`` steps of every answer that took effect, in order."""
        self.latency_rng = latency_rng
        self.delays_ms: list[float] = []
        self.perceived_tau_s = float(perceived_tau_s)
        default: Callable[[Question, float], str] = (
            TTCOperator(spec.ttc_threshold_s) if signal == "ttc" else BestEffortOperator(spec.risk_threshold)
        )
        self.respond = respond or default
        self.trigger = QuestionTrigger(spec, reference, step_s)
        yield_decel = yield_deceleration(spec.yield_decel, decel_mps2, emergency_decel_mps2)
        self.executor = AnswerExecutor(reference, emergency_decel_mps2, spec.yield_mode, yield_decel)
        self.questions = QuestionLog(step_s, signal)
        self.pending: deque[_Pending] = deque()
        self.next_id = 1

    @property
    def log(self) -> list[dict]:
        return self.questions.entries

    @property
    def current(self) -> EgoPlan:
        return self.executor.current

    def plan(self, step: int, ego_state: EgoState, scene: Scene) -> EgoPlan:
        if not self.pending and self.trigger.idle(ego_state):
            return self.executor.current  # nothing in flight, nothing to ask
        self._deliver(step, ego_state)  # answers due now, so the next question can follow at once
        pending_obstacle = self.pending[-1].question.obstacle_id if self.pending else None
        reason = self.trigger.reason(step, ego_state, scene, pending_obstacle, self.executor.current)
        if reason:
            self._ask(step, scene, scene.obstacle_ids[0], reason)
        self._deliver(step, ego_state)  # with tau = 0 the answer takes effect the step it is asked
        return self.executor.current

    def _deliver(self, step: int, ego_state: EgoState) -> None:
        while self.pending and self.pending[0].effect_step <= step:
            item = self.pending.popleft()
            item.log["status"] = status = self.executor.execute(item.answer_text, item.question, step, ego_state)
            asked = item.question.asked_step
            self.timings.append((asked, asked - self.stale_view_steps, step))
            if self.trigger.cadence and status == "executed":
                # the latest answer to take effect wins: one to an older question is outdated from now on
                self.executor.current_question_id = item.question.question_id
            if status == "executed" and not self.executor.current.is_stop:
                self.trigger.committed()  # a go answer: the VQA instance is over ("instance")

    def _ask(self, step: int, scene: Scene, obstacle_id: str, trigger: str) -> None:
        q = make_question(self.situation, self.vehicle, self.next_id, step, obstacle_id)
        self.next_id += 1
        if not self.trigger.cadence:  # one question in flight: a new one supersedes the pending one
            self.executor.current_question_id = q.question_id
        self.trigger.asked(step)
        if self.stale_view_steps:
            stale = scene.stale_ttc if self.signal == "ttc" else scene.stale_risk
            ahead = (self.ahead_steps,) if self.ahead_steps else ()
            p = float(stale(self.stale_view_steps, self.executor.current, *ahead))
        else:
            perceive = scene.ttc if self.signal == "ttc" else scene.risk
            p = float(perceive(self.perceived_tau_s, self.executor.current))
        try:
            text = self.respond(q, p)
        except Exception as exc:  # a broken operator is recorded, not raised
            text = f"<operator error: {type(exc).__name__}: {exc}>"
        delay_steps = self.delay_steps
        if self.latency is not None:  # this question's own delay, from the trial's latency stream
            assert self.latency_rng is not None  # __init__ refuses a drawn latency without its stream
            delay_s = self.latency.draw(self.latency_rng)
            delay_steps = int(round(delay_s / self.step_s))
            self.delays_ms.append(round(delay_s * 1000.0, 3))
        effect = step + delay_steps
        entry = self.questions.add(q, trigger, step, effect, p, text)
        if self.latency is not None:
            entry["delay_ms"] = self.delays_ms[-1]
        self.pending.append(_Pending(q, text, p, effect, entry))

    def record(self, step_s: float) -> dict:
        """This trial's question columns of ``trials.csv`` (with a drawn latency also
        ``question_delays_ms``: every question's delay, in order, ``;``-separated)."""
        rec = self.questions.record(step_s, self.executor.brake_step, self.executor.releases)
        if self.latency is not None:
            rec["question_delays_ms"] = ";".join(
                f"{d:.10g}" for d in self.delays_ms
            )  # :g would cut 1112.551 to 6 digits
        return rec


def _operator(name: str, perceived: str, signal: str = "risk"):
    """The factory of an operator method; ``perceived``: the tau its operator accounts for, ``"none"``
    (0, baseline), ``"tau"`` (LAVQA: the latency, or the ``lavqa_quantile`` quantile of a drawn one),
    ``"zero"`` (no latency at all: the oracle) or ``"stale"`` (0, and the scene it judges is tau old:
    ``baseline_stale``; ``"none"`` too when ``OperatorSpec.baseline_view`` is ``"stale"``, for LICP);
    ``signal``: LICP or the time to collision."""

    def factory(ctx: MethodContext) -> RemoteOperator:
        stale_baseline = ctx.operator.baseline_view == "stale"
        latency = ctx.latency if perceived != "zero" else None
        tau = 0.0 if perceived == "zero" else ctx.latency_s
        perceived_tau = 0.0
        if perceived == "tau":
            perceived_tau = latency.lavqa_tau_s if latency is not None and latency.drawn else tau
        return RemoteOperator(
            name,
            latency_s=tau,
            perceived_tau_s=perceived_tau,
            latency=latency,
            respond=ctx.respond,
            signal=signal,
            stale_view=perceived == "stale" or (perceived == "none" and signal == "risk" and stale_baseline),
            **operator_context(ctx),
        )

    return factory


def operator_context(ctx: MethodContext) -> dict:
    """What every operator method takes from its trial's context (the scenario's question and the ego)."""
    return {
        "spec": ctx.operator,
        "reference": ctx.reference,
        "situation": ctx.situation,
        "vehicle": ctx.vehicle,
        "emergency_decel_mps2": ctx.emergency_decel_mps2,
        "step_s": ctx.step_s,
        "decel_mps2": ctx.decel_mps2,
        "latency_rng": ctx.latency_rng,
    }


register("baseline", "operator judges the current scene, LICP(t, 0)", asks_operator=True)(_operator("baseline", "none"))
register("lavqa", "operator sees the latency-induced risk, LICP(t, tau)", asks_operator=True)(_operator("lavqa", "tau"))
register(
    "baseline_stale",
    "operator judges the scene as it was tau ago (its video tau old), as if current: the harness's view",
    asks_operator=True,
)(_operator("baseline_stale", "stale"))
register(
    "zero_latency", "operator with no delay (tau = 0): an oracle for the latency", latency_free=True, asks_operator=True
)(_operator("zero_latency", "zero"))
register(
    "ttc", "operator yields when the time to collision it perceives now, TTC(t), is below theta", asks_operator=True
)(_operator("ttc", "none", "ttc"))
register("ttc_lavqa", "operator yields when the time to collision at t + tau is below theta", asks_operator=True)(
    _operator("ttc_lavqa", "tau", "ttc")
)

TTC_METHODS = ("ttc", "ttc_lavqa")
"""The methods whose operator perceives the time to collision (``OperatorSpec.ttc_threshold_s``)."""
