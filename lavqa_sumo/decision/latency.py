"""Decision latency as a distribution (pure numpy): what tau is for each question.

The paper's tau is one number, network transmission plus human response ("Latency Definition"). In
practice both vary from question to question. A :class:`LatencyModel` gives each question its own
delay, drawn from the trial's seeded latency stream, and the figures the operator can account for:

* ``kind = "fixed"``: every question waits ``median_s`` (the paper; nothing is drawn);
* ``kind = "lognormal"``: ``median_s * exp(sigma * z)``, ``z`` standard normal (a right-skewed delay
  with the stated median; ``sigma`` is the spread of ``log tau``);
* ``kind = "empirical"``: one of the measured delays ``values_s``, each equally likely (a bootstrap of
  a file of delays, for example the console's ``delays.csv``).

:meth:`LatencyModel.quantile` is the tau a LAVQA operator shifts by (``lavqa_quantile``);
:meth:`LatencyModel.nodes` are equally weighted quantile nodes for an expectation over the
distribution (the expected LICOM, :func:`lavqa_sumo.risk.licom.expected_collision_map`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["LatencyModel", "LATENCY_KINDS", "LATENCY_STREAM"]

LATENCY_KINDS = ("fixed", "lognormal", "empirical")
LATENCY_STREAM = 2
"""A trial's latency draws come from ``default_rng(SeedSequence([seed, LATENCY_STREAM]))``: a stream of
the trial's seed of its own (start conditions use the trial's generator, perception noise stream 1), so
drawing delays never changes anything else, and every method of a trial draws the same delays for the
same questions (paired)."""


@dataclass(frozen=True, eq=False)
class LatencyModel:
    """The per-question decision latency of one trial run [s]."""

    kind: str = "fixed"
    median_s: float = 0.0
    """The median delay (fixed: the delay) [s]."""
    sigma: float = 0.0
    """Lognormal: the standard deviation of ``log tau``."""
    values_s: tuple[float, ...] = ()
    """Empirical: the measured delays [s]."""
    lavqa_quantile: float = 0.5
    """The LAVQA operator shifts its risk by this quantile of the delay (:attr:`lavqa_tau_s`)."""

    _values: np.ndarray = field(init=False, repr=False, default_factory=lambda: np.empty(0))

    def __post_init__(self):
        if self.kind not in LATENCY_KINDS:
            raise ValueError(f"latency kind must be one of {', '.join(LATENCY_KINDS)}, got {self.kind!r}")
        if self.kind == "empirical":
            if not self.values_s:
                raise ValueError("an empirical latency needs at least one delay")
            object.__setattr__(self, "_values", np.sort(np.asarray(self.values_s, dtype=float)))
            object.__setattr__(self, "median_s", float(np.median(self._values)))
        if not (math.isfinite(self.median_s) and self.median_s >= 0):
            raise ValueError(f"latency median must be >= 0, got {self.median_s!r}")
        if not 0.0 < self.lavqa_quantile < 1.0:
            raise ValueError(f"lavqa_quantile must be in (0, 1), got {self.lavqa_quantile!r}")

    @property
    def lavqa_tau_s(self) -> float:
        """The tau a LAVQA operator accounts for: the ``lavqa_quantile`` quantile (fixed: the delay)."""
        return self.quantile(self.lavqa_quantile)

    @classmethod
    def fixed(cls, tau_s: float) -> "LatencyModel":
        return cls("fixed", float(tau_s))

    @property
    def drawn(self) -> bool:
        """Whether questions draw their delays (False for ``fixed``)."""
        return self.kind != "fixed"

    def draw(self, rng: np.random.Generator) -> float:
        """One question's delay [s] (``fixed``: the delay, and ``rng`` is not used)."""
        if self.kind == "fixed":
            return self.median_s
        if self.kind == "lognormal":
            return float(self.median_s * math.exp(self.sigma * rng.standard_normal()))
        return float(self._values[rng.integers(len(self._values))])

    def quantile(self, q: float) -> float:
        """The ``q`` quantile of the delay [s] (``q`` in (0, 1))."""
        if not 0.0 < q < 1.0:
            raise ValueError(f"quantile must be in (0, 1), got {q!r}")
        if self.kind == "fixed":
            return self.median_s
        if self.kind == "lognormal":
            from scipy.special import ndtri  # here, not at the top: parsing a command's input never needs scipy

            return float(self.median_s * math.exp(self.sigma * float(ndtri(q))))
        return float(np.quantile(self._values, q, method="inverted_cdf"))  # type: ignore[call-overload]

    def nodes(self, n: int = 9) -> tuple[np.ndarray, np.ndarray]:
        """``(taus_s, weights)``: ``n`` equally weighted quantile nodes ``(i + 0.5) / n`` of the delay
        (one node for ``fixed``), for an expectation over the distribution."""
        if self.kind == "fixed":
            return np.array([self.median_s]), np.array([1.0])
        qs = (np.arange(n) + 0.5) / n
        return np.array([self.quantile(float(q)) for q in qs]), np.full(n, 1.0 / n)

    def describe(self) -> str:
        """One line for tables and logs, e.g. ``"lognormal, median 300 ms, sigma 0.5"``."""
        ms = self.median_s * 1000.0
        if self.kind == "fixed":
            return f"fixed {ms:g} ms"
        if self.kind == "lognormal":
            return f"lognormal, median {ms:g} ms, sigma {self.sigma:g}"
        return f"empirical, {len(self.values_s)} delays, median {ms:g} ms"
