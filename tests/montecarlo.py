"""What the Monte Carlo references of the collision probability and of LICP share (no lavqa_sumo here).

:func:`split_by_distance` settles most draws by the centres' distance alone, so only the rest go through a
separating-axis test."""

from __future__ import annotations

import math

import numpy as np


def split_by_distance(d2, size_a, size_b) -> tuple[np.ndarray, np.ndarray]:
    """``(sure, undecided)`` for squared centre distances ``d2`` of rectangles sized ``size_a`` and
    ``size_b``: farther apart than the sum of their half-diagonals they cannot touch; closer than the sum
    of their half-widths (their inscribed discs overlap) they overlap; the rest are undecided. A margin of
    1e-9 m keeps rounding out of both cases, so ``sure.sum()`` plus the overlaps among the undecided is
    the count a test of every draw gives."""
    far = 0.5 * (math.hypot(*size_a) + math.hypot(*size_b)) + 1e-9
    near = 0.5 * (min(size_a) + min(size_b)) - 1e-9
    sure = d2 < near * near
    return sure, ~sure & (d2 <= far * far)
