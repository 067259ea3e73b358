"""A person as the remote operator: the ``human_baseline`` and ``human_lavqa`` methods of the console.

The question loop is the simulated operator's (:class:`~lavqa_sumo.decision.operator.RemoteOperator`:
the same questions, the same planner's checks, the same execution), with three differences that a
person in the loop needs:

* **One question in flight.** A person cannot answer ten questions a second: the ego asks when it is in
  its approach window with an obstacle tracked and no question of its is waiting, at least
  ``question_interval_s`` after the last one. A question still unanswered when the maneuver is over is
  withdrawn. (The simulated operator's ``cadence`` variant asks every 0.1 s with several in flight, its
  default ``instance`` trigger on rising risk until a go answer; this is the console's trigger, stated,
  not a silent change of the study's.)
* **The answer comes from the person**, through a :class:`HumanChannel`: the question is put on the
  person's screen half the network delay after it is asked (uplink), and the answer takes effect the
  other half after the key press (downlink). So an answer takes effect at
  ``asked + network + response`` in simulation time, exactly as the simulated operator's takes effect
  at ``asked + tau``; ``network`` is drawn per question from the trial's latency stream (the
  ``[sweep.latency]`` model), ``response`` is the person's measured response time.
* **What the person perceives** is the screen: the scene (``human_baseline``), or the scene with the
  LICOM and LICP at ``t + tau`` (``human_lavqa``, tau from :meth:`HumanChannel.lavqa_tau_s`). The log
  records the LICP the simulated operator would have perceived at the same question, for comparison.

An answer that arrives after its effect time has passed (a downlink delay shorter than the page's own
lag) takes effect at once and is recorded as late, with by how much.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.methods import MethodContext, Scene, register
from lavqa_sumo.decision.operator import RemoteOperator, _Pending, operator_context
from lavqa_sumo.decision.vqa import Question
from lavqa_sumo.ego.control import EgoPlan, EgoState

__all__ = ["HumanAnswer", "HumanChannel", "HumanOperator"]


@dataclass(frozen=True)
class HumanAnswer:
    """A person's answer as it reaches the vehicle's side of the link."""

    question_id: int
    text: str
    response_s: float
    """From the moment the question was on screen to the key press (the page's clock) [s]."""
    extra: dict = field(default_factory=dict)
    """What else was measured (for the log): ``via``, ``display_lag_ms``, ``clock_offset_ms``..."""


class HumanChannel(Protocol):
    """The link between the vehicle and the person (the console's, or a test's stand-in)."""

    def ask(self, question: Question, step: int, uplink_steps: int, info: dict) -> None:
        """Put ``question`` (asked at ``step``) on the person's screen ``uplink_steps`` later."""
        ...

    def withdraw(self, question_id: int, reason: str) -> None:
        """Take an unanswered question off the screen."""
        ...

    def answers(self) -> list[HumanAnswer]:
        """The answers that arrived since the last call (never blocks)."""
        ...

    def lavqa_tau_s(self) -> float:
        """The latency the LAVQA view shifts by: network plus the person's expected response [s]."""
        ...

    def acknowledge(self, question_id: int, effect_s: float, response_s: float) -> None:
        """The answer to ``question_id`` is in: it takes effect at ``effect_s`` (simulation time)."""
        ...


class HumanOperator(RemoteOperator):
    """The question loop with a person answering through ``channel`` (module docstring).

    ``network``: the per-question network delay (round trip: half before the question is shown, half
    after the answer is sent); ``view``: ``"baseline"`` or ``"lavqa"``.
    """

    def __init__(self, name: str, *, channel: HumanChannel, network: LatencyModel, view: str, **kwargs):
        super().__init__(name, latency_s=network.median_s, perceived_tau_s=0.0, **kwargs)
        self.channel = channel
        self.network = network
        self.view = view
        self.waiting: dict[int, tuple[Question, int, float, dict]] = {}
        """Questions asked and not yet answered: id -> (question, asked step, network delay [s], entry)."""
        self.in_flight: int | None = None
        """The question whose answer has not yet taken effect (one at a time)."""
        reference = kwargs["reference"]
        self.window_end_s_m = float(reference.s_m[reference.maneuver_end_step])
        """The console asks until the ego has reached its maneuver's end, whatever the simulated
        operator's trigger (its ``instance`` trigger would keep the window open to the trial's end)."""
        self.asked: list[int] = []
        self.network_ms: dict[int, float] = {}
        self.response_ms: dict[int, float] = {}
        self.late = 0

    def plan(self, step: int, ego_state: EgoState, scene: Scene) -> EgoPlan:
        for a in self.channel.answers():
            self._receive(a, step)
        self._deliver(step, ego_state)
        if self.in_flight is not None and self.in_flight not in self.waiting and not self.pending:
            self.in_flight = None  # its answer has taken effect
        over = ego_state.s_m >= self.window_end_s_m
        if over and self.in_flight is not None and self.in_flight in self.waiting:
            self._withdraw(self.in_flight, "the maneuver is over")
        if self.in_flight is None and scene.obstacle_ids:
            t = self.trigger
            in_window = t.window_start_s_m <= ego_state.s_m < self.window_end_s_m
            due = t.last_asked_step is None or step - t.last_asked_step >= t.interval_steps
            if in_window and due:
                self._ask(step, scene, scene.obstacle_ids[0], "human: none in flight")
        return self.executor.current

    def _ask(self, step: int, scene: Scene, obstacle_id: str, trigger: str) -> None:
        from lavqa_sumo.decision.vqa import make_question

        q = make_question(self.situation, self.vehicle, self.next_id, step, obstacle_id)
        self.next_id += 1
        self.executor.current_question_id = q.question_id  # one in flight: an older answer is outdated
        self.trigger.asked(step)
        tau = self.channel.lavqa_tau_s() if self.view == "lavqa" else 0.0
        p = float(scene.risk(tau, self.executor.current))
        network_s = self.network.median_s
        if self.network.drawn:
            assert self.latency_rng is not None  # the factory always hands the trial's latency stream
            network_s = self.network.draw(self.latency_rng)
        up_steps = int(round(0.5 * network_s / self.step_s))
        entry = self.questions.add(q, trigger, step, step, p, "")
        entry.update(status="unanswered", network_ms=round(network_s * 1000.0, 3), perceived_tau_s=round(tau, 4))
        entry["shown_s"] = round((step + up_steps) * self.step_s, 6)
        self.waiting[q.question_id] = (q, step, network_s, entry)
        self.in_flight = q.question_id
        self.asked.append(q.question_id)
        self.network_ms[q.question_id] = entry["network_ms"]
        self.channel.ask(q, step, up_steps, {"perceived_risk": p, "tau_s": tau, "network_ms": entry["network_ms"]})

    def _receive(self, a: HumanAnswer, step: int) -> None:
        item = self.waiting.pop(a.question_id, None)
        if item is None:
            return  # an answer to a withdrawn question, or a second one
        q, asked, network_s, entry = item
        effect = asked + int(round((network_s + a.response_s) / self.step_s))
        late = max(0, step - effect)
        if late:
            self.late += 1
            entry["late_ms"] = round(late * self.step_s * 1000.0, 3)
            effect = step
        entry.update(answer=a.text, status="pending", response_ms=round(a.response_s * 1000.0, 3), **a.extra)
        entry["effect_s"] = round(effect * self.step_s, 6)
        self.response_ms[q.question_id] = entry["response_ms"]
        self.channel.acknowledge(q.question_id, entry["effect_s"], a.response_s)
        self.pending.append(_Pending(q, a.text, entry["perceived_risk"], effect, entry))
        self.pending = type(self.pending)(sorted(self.pending, key=lambda p: p.effect_step))

    def _withdraw(self, question_id: int, reason: str) -> None:
        q, asked, network_s, entry = self.waiting.pop(question_id)
        entry["status"] = f"withdrawn: {reason}"
        self.in_flight = None
        self.channel.withdraw(question_id, reason)

    def record(self, step_s: float) -> dict:
        """The question columns of ``trials.csv``, with the person's: ``question_network_ms`` and
        ``question_response_ms`` (per question in the order asked, ``;``-separated, a response empty
        where the question went unanswered), ``answered``, ``unanswered``, ``late_answers`` and
        ``median_response_ms``."""
        for qid in list(self.waiting):
            self.waiting[qid][3]["status"] = "unanswered at end of trial"
        rec = self.questions.record(step_s, self.executor.brake_step, self.executor.releases)
        responses = list(self.response_ms.values())
        rec.update(
            question_network_ms=";".join(f"{self.network_ms[q]:g}" for q in self.asked),
            question_response_ms=";".join(
                f"{self.response_ms[q]:g}" if q in self.response_ms else "" for q in self.asked
            ),
            answered=len(responses),
            unanswered=len(self.asked) - len(responses),
            late_answers=self.late,
            median_response_ms=statistics.median(responses) if responses else math.nan,
        )
        return rec


def _human(view: str):
    def factory(ctx: MethodContext) -> HumanOperator:
        if ctx.human is None:
            raise ValueError(f"human_{view} needs a person: run it in the console (python -m lavqa_sumo.console)")
        network = ctx.latency if ctx.latency is not None else LatencyModel.fixed(ctx.latency_s)
        kwargs = operator_context(ctx)
        if kwargs["latency_rng"] is None:  # run_trial always hands the trial's stream; a bare context may not
            kwargs["latency_rng"] = np.random.default_rng(0)
        return HumanOperator(f"human_{view}", channel=ctx.human, network=network, view=view, **kwargs)

    return factory


register(
    "human_baseline", "a person answers, seeing the current scene (the console)", asks_operator=True, interactive=True
)(_human("baseline"))
register(
    "human_lavqa",
    "a person answers, seeing the LICOM and LICP at t + tau (the console)",
    asks_operator=True,
    interactive=True,
)(_human("lavqa"))
