"""Visual questions and their answers (pure Python): templates, parsing, and the planner's checks.

The paper (Section "VQA For AV Shared Autonomy", Table I): a question is generated from a template for
the situation, names the obstacle, and has a closed answer space that maps to a command. Here:

* :func:`describe_vehicle` names an obstacle from its SUMO vehicle class and colour ("red car");
* :func:`make_question` fills the situation's template (:data:`TEMPLATES`) with it;
* :func:`parse_answer` turns an operator's text into a command: ``go`` (carry on with the maneuver),
  ``stop`` (yield: brake to a stop before the conflict area) or a ``waypoint`` (x, y); the words of
  Table I and clear synonyms, case-insensitive; anything else is a :class:`ParseError`, never a crash;
* :func:`check_answer` is the local planner's verification before execution (Section "VQA Triggering
  Condition and Execution"): an answer to a superseded question, or a waypoint already behind the ego,
  is *outdated*; a stop that can no longer be made before the conflict area within the vehicle type's
  emergency deceleration is *infeasible*. Rejected answers carry the reason.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from lavqa_sumo.ego.control import required_deceleration

__all__ = [
    "TEMPLATES",
    "GO_WORDS",
    "STOP_WORDS",
    "Question",
    "Answer",
    "ParseError",
    "describe_vehicle",
    "make_question",
    "parse_answer",
    "check_answer",
]

# situation -> (template, (answer meaning go, answer meaning stop)), after the paper's Table I
TEMPLATES = {
    "merge": ("Is it safe to merge in front of the oncoming {vehicle}?", ("proceed", "yield")),
    "right_turn": ("Can I turn right before the cross-traffic {vehicle}?", ("turn", "yield")),
    "left_turn": ("Is the current left-turn gap before the oncoming {vehicle} sufficient to cross?", ("go", "wait")),
    "generic": ("Is it safe to proceed before the {vehicle}?", ("proceed", "stop")),
}
GO_WORDS = frozenset({"proceed", "go", "turn", "merge", "pass", "yes", "continue", "cross", "ok", "okay", "safe"})
STOP_WORDS = frozenset({"yield", "stop", "wait", "hold", "no", "brake", "halt", "unsafe", "dont", "don't"})

_NAMED_COLOURS = {
    "red": (220, 30, 30),
    "blue": (0, 110, 255),
    "green": (0, 160, 60),
    "yellow": (240, 220, 0),
    "white": (245, 245, 245),
    "black": (20, 20, 20),
    "grey": (128, 128, 128),
    "orange": (255, 140, 0),
    "purple": (130, 40, 160),
    "cyan": (0, 200, 220),
}
_VEHICLE_NOUNS = {
    "passenger": "car",
    "taxi": "taxi",
    "private": "car",
    "evehicle": "car",
    "truck": "truck",
    "trailer": "truck",
    "delivery": "van",
    "bus": "bus",
    "coach": "bus",
    "tram": "tram",
    "motorcycle": "motorcycle",
    "moped": "moped",
    "bicycle": "cyclist",
    "pedestrian": "pedestrian",
    "emergency": "emergency vehicle",
}


def describe_vehicle(vclass: str = "passenger", color: str | None = None) -> str:
    """``"red car"`` from a SUMO vClass and colour (``"r,g,b"`` 0-255 or 0-1, or a colour name)."""
    noun = _VEHICLE_NOUNS.get((vclass or "passenger").lower(), "vehicle")
    name = None
    if color:
        c = color.strip().lower()
        if c in _NAMED_COLOURS or c == "gray":
            name = "grey" if c == "gray" else c
        else:
            try:
                rgb = [float(v) for v in c.split(",")[:3]]
                if len(rgb) == 3:
                    if max(rgb) <= 1.0:
                        rgb = [255 * v for v in rgb]
                    name = min(_NAMED_COLOURS, key=lambda n: sum((a - b) ** 2 for a, b in zip(rgb, _NAMED_COLOURS[n])))
            except ValueError:
                name = None
    return f"{name} {noun}" if name else noun


@dataclass(frozen=True)
class Question:
    """A visual question: its text, closed answer space, and the step it was asked at."""

    question_id: int
    situation: str
    text: str
    answers: tuple[str, str]
    """(the word meaning go, the word meaning stop)."""
    asked_step: int
    obstacle_id: str = ""


@dataclass(frozen=True)
class Answer:
    """A parsed answer: ``kind`` is ``"go"``, ``"stop"`` or ``"waypoint"``."""

    question_id: int
    kind: str
    word: str = ""
    waypoint: tuple[float, float] | None = None


class ParseError(ValueError):
    """An answer that is not in the question's answer space (recorded in the trial, never raised out)."""


def make_question(situation: str, vehicle: str, question_id: int, asked_step: int, obstacle_id: str = "") -> Question:
    """The situation's question about ``vehicle`` (e.g. ``"red car"``); unknown situations use ``generic``."""
    template, answers = TEMPLATES.get(situation, TEMPLATES["generic"])
    return Question(question_id, situation, template.format(vehicle=vehicle), answers, asked_step, obstacle_id)


_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)"
_WAYPOINT = re.compile(
    rf"^\s*(?:waypoint|wp|go to|goto)?\s*[(\[]?\s*({_NUMBER})\s*[, ]\s*({_NUMBER})\s*[)\]]?\s*$", re.I
)


def parse_answer(text: str, question: Question) -> Answer:
    """Parse an operator's answer to ``question``; raises :class:`ParseError` with the reason."""
    if not isinstance(text, str) or not text.strip():
        raise ParseError("empty answer")
    m = _WAYPOINT.match(text)
    if m:
        x, y = float(m.group(1)), float(m.group(2))
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ParseError(f"waypoint not finite: {text!r}")
        return Answer(question.question_id, "waypoint", "waypoint", (x, y))
    words = re.findall(r"[a-z']+", text.lower())
    go = [w for w in words if w in GO_WORDS or w == question.answers[0]]
    stop = [w for w in words if w in STOP_WORDS or w == question.answers[1]]
    if go and stop:
        raise ParseError(f"ambiguous answer {text!r}: both {go[0]!r} and {stop[0]!r}")
    if go:
        return Answer(question.question_id, "go", go[0])
    if stop:
        return Answer(question.question_id, "stop", stop[0])
    raise ParseError(f"not an answer to {question.answers[0]!r}/{question.answers[1]!r}: {text!r}")


def check_answer(
    answer: Answer,
    *,
    current_question_id: int,
    ego_s_m: float,
    ego_v_mps: float,
    conflict_s_m: float,
    emergency_decel_mps2: float,
    waypoint_s_m: float | None = None,
    stop_line: bool = True,
) -> str | None:
    """The planner's check before executing ``answer``: ``None`` if it may run, else the reason.

    ``current_question_id``: the oldest question whose answer may still take effect (an answer to an
    older one is outdated); ``waypoint_s_m`` is the waypoint's arc length along the ego's path (for
    waypoint answers); ``stop_line``: a stop means stopping before ``conflict_s_m`` (the ``stop_line``
    yield), infeasible beyond the emergency deceleration. Without it a stop is a brake at once, which is
    always feasible (the paper's "executes a braking control immediately").
    """
    if answer.question_id < current_question_id:
        return f"outdated: answers question {answer.question_id}, superseded by question {current_question_id}"
    if answer.kind == "waypoint":
        if waypoint_s_m is None:
            return "infeasible: waypoint not on the ego's path"
        if waypoint_s_m <= ego_s_m:
            return f"outdated: waypoint {waypoint_s_m - ego_s_m:.1f} m behind the ego"
    if answer.kind == "stop" and stop_line:
        need = required_deceleration(ego_s_m, ego_v_mps, conflict_s_m)
        if need > emergency_decel_mps2:
            if math.isinf(need):
                return "infeasible: the ego is already in the conflict area"
            return f"infeasible: stopping before the conflict needs {need:.1f} m/s^2 > {emergency_decel_mps2:.1f}"
    return None
