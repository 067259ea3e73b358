"""Decision methods: who decides what the ego executes while it approaches the conflict.

A method is a policy object with ``plan(step, world, ego_state) -> EgoPlan``, built per trial by
:func:`make_method`. In this version the only method is ``proceed``: no operator, the ego always carries
out its maneuver (the paper's reference for how dangerous the scenarios are). The operator methods of
the paper (``baseline``, ``lavqa``) plug in here.
"""

from __future__ import annotations

from .control import EgoPlan

__all__ = ["METHODS", "make_method", "Proceed"]


class Proceed:
    """No operator: always follow the reference."""

    name = "proceed"

    def plan(self, step: int, world, ego_state) -> EgoPlan:
        return EgoPlan.CONTINUE


METHODS = {"proceed": Proceed}


def make_method(name: str, *, latency_s: float, reference, rng):
    """A fresh policy for one trial. ``latency_s`` is the decision latency tau [s]."""
    try:
        cls = METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r} (known: {', '.join(METHODS)})") from None
    return cls()
