"""What the Monte Carlo references of the collision probability and of LICP share (no lavqa_sumo here).

:func:`split_by_distance` settles most draws by the centres' distance alone, so only the rest go through a
separating-axis test, :func:`boxes_overlap` (checked against shapely in ``test_risk_montecarlo``)."""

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


def boxes_overlap(pose_a, size_a, pose_b, size_b) -> np.ndarray:
    """True where the centre-pose rectangles ``pose_a`` (x, y, heading) sized ``size_a`` (length, width)
    and ``pose_b`` sized ``size_b`` overlap; touching counts. Broadcasts over the poses' leading
    dimensions. The separating-axis theorem for two oriented boxes: on each box's two axes, the centres'
    offset projected must not exceed the sum of the boxes' projected half-extents (a box of half-length l
    and half-width w at relative angle phi projects to l |cos phi| + w |sin phi| on the other's length
    axis, l |sin phi| + w |cos phi| on its width axis)."""
    pa, pb = np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float)
    la, wa = 0.5 * float(size_a[0]), 0.5 * float(size_a[1])
    lb, wb = 0.5 * float(size_b[0]), 0.5 * float(size_b[1])
    dx, dy = pb[..., 0] - pa[..., 0], pb[..., 1] - pa[..., 1]
    ca, sa = np.cos(pa[..., 2]), np.sin(pa[..., 2])
    cb, sb = np.cos(pb[..., 2]), np.sin(pb[..., 2])
    c = np.abs(ca * cb + sa * sb)  # |cos| and |sin| of the relative heading
    s = np.abs(sb * ca - cb * sa)
    return (
        (np.abs(dx * ca + dy * sa) <= la + lb * c + wb * s)
        & (np.abs(dy * ca - dx * sa) <= wa + lb * s + wb * c)
        & (np.abs(dx * cb + dy * sb) <= lb + la * c + wa * s)
        & (np.abs(dy * cb - dx * sb) <= wb + la * s + wa * c)
    )
