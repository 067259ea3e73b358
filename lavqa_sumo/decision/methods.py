"""Decision methods: the protocol every method implements, and the registry that names them.

A method is built per trial by its factory from a :class:`MethodContext` and is asked once per step,
``plan(step, ego_state, scene) -> EgoPlan``; ``record(step_s)`` gives its columns of ``trials.csv``.
A new method is one :func:`register` call: the sweep, the CLIs' ``--methods`` and every
method-parametrized test take their list from :data:`REGISTRY`. The methods, after the paper:

* ``proceed``: no operator; the ego always carries out its maneuver.
* ``baseline``: the operator judges the current scene, ``LICP(t, 0)`` (the paper's Baseline VQA).
* ``lavqa``: the operator sees ``LICP(t, tau)``, the risk when its answer takes effect.
* ``zero_latency``: the same operator with ``tau = 0``, an oracle for the delay.
* ``ttc``/``ttc_lavqa``: the same questions, latency and execution, but the operator perceives the time to
  collision at t (``TTC(t)``) or at t + tau and withholds the maneuver below ``ttc_threshold_s``.

The question loop of the operator methods is :class:`lavqa_sumo.decision.operator.RemoteOperator`;
``docs/study.md`` describes it step by step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np

from lavqa_sumo.core.config import check
from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.vqa import Question
from lavqa_sumo.ego.control import EgoPlan, EgoState
from lavqa_sumo.ego.reference import ReferenceTrajectory

__all__ = [
    "OperatorSpec",
    "Scene",
    "DecisionMethod",
    "MethodContext",
    "MethodInfo",
    "REGISTRY",
    "register",
    "make_method",
    "method_names",
    "operator_methods",
    "latency_free_methods",
    "interactive_methods",
    "Proceed",
    "empty_record",
]


TRIGGERS = ("cadence", "rising_risk", "instance")
YIELD_MODES = ("brake", "withhold", "stop_line")
YIELD_DECELS = ("decel", "emergency")
BASELINE_VIEWS = ("fresh", "stale")
LATENCY_PLACEMENTS = ("decision", "perception")


def yield_deceleration(yield_decel: str, decel_mps2: float | None, emergency_decel_mps2: float) -> float:
    """The deceleration [m/s^2] of a stop answer braking as ``yield_decel`` (``OperatorSpec.yield_decel``)
    says: ``"decel"``, the ego type's ``decel`` (``emergency_decel_mps2`` where none is given);
    ``"emergency"``, its ``emergencyDecel``."""
    return emergency_decel_mps2 if yield_decel == "emergency" or decel_mps2 is None else decel_mps2


TTC_THRESHOLD_S = 1.45  # python -m lavqa_sumo.calibrate_ttc --seed 777 --trials 100 (results/calibration/ttc.md)
"""The TTC operators' default threshold theta [s], frozen from ``python -m lavqa_sumo.calibrate_ttc`` on the
calibration seed 777, 100 proceed trials of each paper scenario; criterion: the same false-alarm rate as
``LICP(t, 0) > lambda = 0.3`` (the share of the trials that do not collide under ``proceed`` on which the
signal crosses its threshold at a question time: 52% of 42 for both, at the 2 s horizon of the
reconstructed default and its start ranges; the first version, 0.85 s, matched 18% of 51 at 0.4 s)."""


@dataclass(frozen=True)
class OperatorSpec:
    """``[sweep.operator]``: the simulated remote operator and the ego's question trigger."""

    risk_threshold: float = 0.3
    """lambda: the operator withholds the maneuver when the perceived collision probability exceeds it."""
    horizon_s: float = 2.0
    """LICP's planning horizon after the answer takes effect [s]: the co-author's harness's 200 steps of
    0.01 s (the perception criterion's choice of 0.4, 1 and 2 s, results/calibration/perception_criterion/);
    the text's "40 steps, 0.01 seconds apart" (l.389), 0.4 s, is the variant."""
    approach_s: float = 3.0
    """The approach window opens this long before the maneuver starts on the reference [s]."""
    rise_threshold: float = 0.01
    """Trigger (a): the ego's own LICP(t, 0) at least this and rising."""
    uncertainty_m: float = 1.0
    """Trigger (b): tracker position standard deviation above this [m]."""
    monitor_every_s: float = 0.1
    """How often the ego checks its own risk for trigger (a) [s]."""
    question_interval_s: float = 0.1
    """The cadence of the questions (``trigger = "cadence"``; 0.1 s, the default: a decision every 10
    steps, the issue-36 cadence candidate whose study runs in minutes; 0.01 s, a decision every step as
    the co-author's harness re-decides its brake every tick, is the ``per_step`` variant), or the least
    time between two questions (``"rising_risk"``) [s]."""
    trigger: str = "cadence"
    """When the ego asks: ``"cadence"`` (the default: the operator keeps watching, as the harness
    re-decides its brake every tick and releases it once the risk drops below lambda, and as the
    paper's baseline "responds to each visual query", l.406: every ``question_interval_s`` from the
    moment the ego enters its approach window until its maneuver ends, several questions in flight, the
    latest answer to take effect wins, so every method is asked the same questions and they differ only
    in what the operator perceives), ``"instance"`` (a variant, the former default, our reading of the
    paper's VQA instance, "initiated by a triggering condition", l.276, over the decision space {turn} /
    {stop}, l.271: triggered as ``rising_risk``; a stop answer yields and the ego asks again while it
    yields; the first go answer that takes effect commits the maneuver, and the ego asks nothing more.
    That a go commits and a stop is re-asked is ours: l.276-277 say neither) or ``"rising_risk"`` (a
    variant: when its own LICP(t, 0) starts to rise, one question in flight, never committed)."""
    yield_mode: str = "brake"
    """What a stop answer makes the ego do: ``"brake"`` (the default: brake at once along its path, the
    maneuver kept, so a go answer releases the brake and the ego takes up its maneuver from where it
    stands, as the harness releases its brake once the risk drops; the paper's "the local planner ...
    executes a braking control immediately", l.404), ``"withhold"`` (a variant, the former default: the
    harness's brake with steer 0, "the human operator withhold[s] the turning action", l.404: brake at
    once to a standstill with the maneuver withheld, straight on past the maneuver's start, or inside it
    along the heading where the ego is, and no go answer can take it up again once the ego is past that
    point: :class:`lavqa_sumo.decision.operator.AnswerExecutor`) or ``"stop_line"`` (a variant: stop
    before the conflict zone, the answer rejected as infeasible once that needs more than the emergency
    deceleration)."""
    yield_decel: str = "emergency"
    """The deceleration of a ``withhold`` or ``brake`` yield: the ego type's ``"emergency"``
    (``emergencyDecel``, the default: the harness's full brake, ``brake = 1.0``) or ``"decel"`` (a
    variant: the braking a planner commands in normal operation, SUMO's "deceleration ability")."""
    baseline_view: str = "fresh"
    """What the latency-agnostic ``baseline`` operator judges, as if current, under the ``decision``
    placement: ``"fresh"`` (the default: the scene at the step the question is asked, LICP(t, 0), the
    text's "based solely on the current scene state", l.406; its answer acts tau later, so its
    information is tau old when it does, as every operator's) or ``"stale"`` (the variant ``stale
    double count``, the former default: the scene as it was tracked tau ago, judged against the ego from
    now on, ``Scene.stale_risk``, and its answer still acts tau later: 2 tau)."""
    ttc_threshold_s: float = TTC_THRESHOLD_S
    """theta: the ``ttc``/``ttc_lavqa`` operators withhold the maneuver when the perceived time to
    collision (:func:`lavqa_sumo.risk.ttc.time_to_collision`) is below it [s]."""
    latency_placement: str = "decision"
    """Where the one latency tau lies, the same for every operator (``docs/study.md``, "Where the latency lies"):
    ``"decision"`` (the default, the perception criterion's choice; the paper's text: "the AV continues to follow its
    default planner and controller for a duration equal to the measured latency before applying the delayed operator
    decision", l.385): every operator sees the tracked scene when it is asked, and its answer takes effect tau later;
    the baseline judges it as if its answer acted now, LICP(t, 0), LAVQA judges LICP(t, tau). ``"perception"`` (the
    co-author's harness: its EKF is fed the observations ``delta_k`` ticks late, "commands are not delayed in this
    version", ``../shared/notes/paper-mechanics.md``): the observations reach the tracker tau late and every answer
    takes effect at once; the baseline judges the stale estimate as if current, LAVQA predicts it tau further forward
    (``Scene.stale_risk`` and ``Scene.stale_ttc`` with ``ahead_steps``). With ``"decision"``, ``baseline_view =
    "stale"`` adds the harness's stale view on top of the decision's delay, so the baseline's information is 2 tau old
    when its answer acts (the named variant ``stale double count``); ``"perception"`` takes ``baseline_view = "fresh"``
    only (its baseline is stale already)."""

    def __post_init__(self):
        check(0 < self.risk_threshold < 1, "risk_threshold", f"lambda must be in (0, 1), got {self.risk_threshold:g}")
        check(0.01 <= self.horizon_s <= 10, "horizon_s", f"must be in [0.01, 10] s, got {self.horizon_s:g}")
        check(0 <= self.approach_s <= 60, "approach_s", f"must be in [0, 60] s, got {self.approach_s:g}")
        check(0 <= self.rise_threshold < 1, "rise_threshold", f"must be in [0, 1), got {self.rise_threshold:g}")
        check(0 < self.uncertainty_m <= 100, "uncertainty_m", f"must be in (0, 100] m, got {self.uncertainty_m:g}")
        check(
            0.01 <= self.monitor_every_s <= 10,
            "monitor_every_s",
            f"must be in [0.01, 10] s, got {self.monitor_every_s:g}",
        )
        check(
            0.01 <= self.question_interval_s <= 10,
            "question_interval_s",
            f"must be in [0.01, 10] s, got {self.question_interval_s:g}",
        )
        check(self.trigger in TRIGGERS, "trigger", f"must be one of {', '.join(TRIGGERS)}, got {self.trigger!r}")
        check(
            self.yield_mode in YIELD_MODES,
            "yield_mode",
            f"must be one of {', '.join(YIELD_MODES)}, got {self.yield_mode!r}",
        )
        check(
            self.yield_decel in YIELD_DECELS,
            "yield_decel",
            f"must be one of {', '.join(YIELD_DECELS)}, got {self.yield_decel!r}",
        )
        check(
            self.baseline_view in BASELINE_VIEWS,
            "baseline_view",
            f"must be one of {', '.join(BASELINE_VIEWS)}, got {self.baseline_view!r}",
        )
        check(
            0 < self.ttc_threshold_s <= 10,
            "ttc_threshold_s",
            f"must be in (0, 10] s, got {self.ttc_threshold_s:g}",
        )
        check(
            self.latency_placement in LATENCY_PLACEMENTS,
            "latency_placement",
            f"must be one of {', '.join(LATENCY_PLACEMENTS)}, got {self.latency_placement!r}",
        )
        check(
            self.latency_placement == "decision" or self.baseline_view == "fresh",
            "baseline_view",
            'with latency_placement = "perception" the baseline already judges the tracks tau old: '
            'baseline_view = "stale" would count the latency twice (set baseline_view = "fresh")',
        )


@dataclass(frozen=True, eq=False)
class Scene:
    """What the ego knows at one step, as the loop hands it to a method.

    ``obstacle_ids``/``position_sd_m``: the tracked obstacles (closest first) and the larger standard
    deviation of each one's position estimate; ``risk(tau_s, plan)``: LICP(t, tau) of carrying on after
    ``tau_s`` of executing ``plan``, over all tracked obstacles (0 when none is tracked);
    ``ttc(tau_s, plan)``: the time to collision at t + tau in the same situation
    (:func:`lavqa_sumo.risk.ttc.time_to_collision`, ``inf`` when none is tracked or none touches) [s].
    """

    obstacle_ids: tuple[str, ...] = ()
    position_sd_m: tuple[float, ...] = ()
    risk: Callable[[float, EgoPlan], float] = lambda tau_s, plan: 0.0
    ttc: Callable[[float, EgoPlan], float] = lambda tau_s, plan: math.inf
    stale_risk: Callable[..., float] = lambda steps, plan, ahead_steps=0: 0.0
    """``stale_risk(steps, plan, ahead_steps=0)``: LICP of carrying on now with ``plan`` against the road
    users as they were tracked ``steps`` steps ago, judged as if current (the view of an operator whose
    video is ``steps`` old, ``baseline_stale``), or with ``ahead_steps`` their prediction shifted that
    many steps further (LAVQA's compensation under ``latency_placement = "perception"``); the loop keeps
    that many steps of tracks only for a method whose ``stale_view_steps`` asks for them (0 otherwise:
    nobody seen)."""
    stale_ttc: Callable[..., float] = lambda steps, plan, ahead_steps=0: math.inf
    """``stale_ttc(steps, plan, ahead_steps=0)``: the time to collision of carrying on now with ``plan``
    against the road users as tracked ``steps`` steps ago, their prediction shifted ``ahead_steps``
    further (the TTC operators under ``latency_placement = "perception"``) [s]."""


class DecisionMethod(Protocol):
    """What the closed loop asks of a method (one instance per trial)."""

    name: str
    needs_scene: bool
    """Whether the loop must track the obstacle and hand over a :class:`Scene` with LICP. A method may
    also set ``stale_view_steps`` (int, default 0): how many steps of past tracks its
    ``Scene.stale_risk`` needs."""

    def plan(self, step: int, ego_state: EgoState, scene: Scene) -> EgoPlan:
        """The plan the ego executes at integer step ``step``."""
        ...

    def record(self, step_s: float) -> dict:
        """This trial's method columns of ``trials.csv`` (the same keys for every method)."""
        ...


@dataclass(frozen=True, eq=False)
class MethodContext:
    """Everything a method's factory gets for one trial."""

    latency_s: float
    """The decision latency tau [s]."""
    reference: ReferenceTrajectory
    operator: OperatorSpec = OperatorSpec()
    situation: str = "generic"
    """The visual-question template (:data:`lavqa_sumo.decision.vqa.TEMPLATES`)."""
    vehicle: str = "vehicle"
    """How a question names the obstacle ("red car")."""
    emergency_decel_mps2: float = 9.0
    decel_mps2: float = 4.5
    """The ego type's normal deceleration ability [m/s^2] (SUMO's ``decel``)."""
    step_s: float = 0.01
    rng: np.random.Generator | None = None
    respond: Callable[[Question, float], str] | None = None
    """Replaces the simulated operator's answer text (``respond(question, perceived_risk)``), for tests."""
    latency: LatencyModel | None = None
    """Each question's delay (None: every question waits ``latency_s``, the paper's fixed tau)."""
    latency_rng: np.random.Generator | None = None
    """The trial's latency stream (:data:`lavqa_sumo.decision.latency.LATENCY_STREAM`)."""
    human: Any = None
    """The channel to a person who answers (:class:`lavqa_sumo.decision.human.HumanChannel`), for the
    ``human_*`` methods of the console."""


@dataclass(frozen=True)
class MethodInfo:
    """A registered method: its factory and what the sweep needs to know of it."""

    name: str
    help: str
    factory: Callable[[MethodContext], DecisionMethod]
    latency_free: bool = False
    """Its trials do not depend on tau: run once per trial, the row repeated for every latency."""
    asks_operator: bool = False
    """It asks the remote operator visual questions (the figures draw its questions)."""
    interactive: bool = False
    """A person answers (the console's ``human_*`` methods): not for sweeps."""


REGISTRY: dict[str, MethodInfo] = {}
"""Method name -> :class:`MethodInfo`, in registration order (the order of the sweep's tables)."""


def register(
    name: str, help: str, *, latency_free: bool = False, asks_operator: bool = False, interactive: bool = False
):
    """Decorator: register ``factory(context) -> DecisionMethod`` under ``name``."""

    def deco(factory: Callable[[MethodContext], DecisionMethod]):
        if name in REGISTRY:
            raise ValueError(f"method {name!r} is registered twice")
        REGISTRY[name] = MethodInfo(name, help, factory, latency_free, asks_operator, interactive)
        return factory

    return deco


def method_names() -> tuple[str, ...]:
    """The methods the simulator runs alone (the sweep's, the CLIs'); the console's ``human_*`` methods,
    which need a person, are not among them (:func:`interactive_methods`)."""
    return tuple(n for n, m in REGISTRY.items() if not m.interactive)


def interactive_methods() -> tuple[str, ...]:
    """The methods a person answers (the console's)."""
    return tuple(n for n, m in REGISTRY.items() if m.interactive)


def operator_methods() -> tuple[str, ...]:
    return tuple(n for n, m in REGISTRY.items() if m.asks_operator)


def latency_free_methods() -> tuple[str, ...]:
    return tuple(n for n, m in REGISTRY.items() if m.latency_free)


def make_method(
    name: str,
    *,
    latency_s: float,
    reference,
    rng=None,
    operator: OperatorSpec | None = None,
    situation: str = "generic",
    vehicle: str = "vehicle",
    emergency_decel_mps2: float = 9.0,
    step_s: float = 0.01,
    respond=None,
    decel_mps2: float = 4.5,
    latency: LatencyModel | None = None,
    latency_rng: np.random.Generator | None = None,
    human: Any = None,
) -> DecisionMethod:
    """A fresh policy for one trial of the registered method ``name``; ``latency_s`` is tau [s]."""
    if name not in REGISTRY:
        raise ValueError(f"unknown method {name!r} (known: {', '.join(REGISTRY)})")
    ctx = MethodContext(
        float(latency_s),
        reference,
        operator or OperatorSpec(),
        situation,
        vehicle,
        float(emergency_decel_mps2),
        float(decel_mps2),
        float(step_s),
        rng,
        respond,
        latency,
        latency_rng,
        human,
    )
    return REGISTRY[name].factory(ctx)


def empty_record() -> dict:
    """The method columns of a trial without questions."""
    return {
        "questions": 0,
        "first_question_s": math.nan,
        "first_question": "",
        "answers": "",
        "executed": 0,
        "rejected": 0,
        "rejections": "",
        "peak_perceived_risk": math.nan,
        "braked": False,
        "brake_time_s": math.nan,
        "released": 0,
        "question_log": "[]",
    }


class Proceed:
    """No operator: always follow the reference."""

    name = "proceed"
    needs_scene = False

    def plan(self, step: int, ego_state: EgoState, scene: Scene | None = None) -> EgoPlan:
        return EgoPlan.CONTINUE

    def record(self, step_s: float) -> dict:
        return empty_record()


register("proceed", "no operator: always carry out the maneuver", latency_free=True)(lambda ctx: Proceed())
