"""Small statistics for the results tables (pure numpy-free Python)."""

from __future__ import annotations

import math

__all__ = ["wilson_interval", "Z95"]

Z95 = 1.959963984540054
"""Two-sided 95% standard-normal quantile."""


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (Wilson, JASA 1927).

    Returns ``(low, high)``; ``(nan, nan)`` for ``n == 0``. Unlike the normal approximation it stays
    inside [0, 1] and is informative at 0 and n successes. Written out rather than calling scipy's
    ``binomtest(k, n).proportion_ci(method="wilson")`` (the tests' oracle, equal within 1e-12): scipy's
    arithmetic differs in the last bit for 24 of the 36 rows of the default study's ``summary.csv``, and
    the tables are kept byte for byte.
    """
    if n <= 0:
        return (math.nan, math.nan)
    if not 0 <= successes <= n:
        raise ValueError(f"successes {successes} not in [0, {n}]")
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)  # exact 0 / 1, without rounding noise
    high = 1.0 if successes == n else min(1.0, centre + half)
    return (low, high)
