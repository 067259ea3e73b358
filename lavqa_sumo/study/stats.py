"""Statistics of the results tables: Wilson intervals of a rate, and paired comparisons of two methods on
the same trials (McNemar's exact test, a bootstrap interval of the reduction ratio)."""

from __future__ import annotations

import math

__all__ = [
    "wilson_interval",
    "Z95",
    "mcnemar_exact_p",
    "bootstrap_difference_ci",
    "bootstrap_ratio_ci",
    "BOOTSTRAP_RESAMPLES",
    "BOOTSTRAP_BLOCK",
    "BOOTSTRAP_SEED",
]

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


BOOTSTRAP_RESAMPLES = 2000
"""Resamples of the paired trials behind :func:`bootstrap_ratio_ci`."""
BOOTSTRAP_BLOCK = 1 << 19
"""Draws of trial indices per block of :func:`bootstrap_ratio_ci`'s resamples (about 12 MB at a time)."""
BOOTSTRAP_SEED = 20261213
"""The bootstrap's fixed seed (with the row's key), so ``summary.csv`` is the same on every run."""


def mcnemar_exact_p(b: int, c: int) -> float:
    """McNemar's exact test on paired binary outcomes (McNemar, Psychometrika 1947), two-sided.

    ``b``, ``c``: the discordant pairs (one method collides and the other does not, either way round).
    Under the null both kinds are equally likely: a binomial test of ``b`` successes in ``b + c`` trials
    with p = 1/2 (scipy's ``binomtest``). 1.0 without discordant pairs.
    """
    if b < 0 or c < 0:
        raise ValueError(f"discordant counts must be >= 0, got {b}, {c}")
    if b + c == 0:
        return 1.0
    from scipy.stats import binomtest

    return float(binomtest(int(b), int(b + c), 0.5).pvalue)


def _paired(a_hits, b_hits):
    """Two paired outcome arrays as floats, checked to be 1-D and of the same trials."""
    import numpy as np

    a, b = np.asarray(a_hits, dtype=float), np.asarray(b_hits, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("the outcomes must be two 1-D arrays of the same paired trials")
    return a, b


def _resampled_means(rng, resamples: int, *arrays):
    """Each array's mean over the same ``resamples`` bootstrap resamples of its (paired) trials. Drawn in
    blocks of about BOOTSTRAP_BLOCK draws (memory: 24 bytes a draw, not resamples x trials of them): the
    generator's stream, hence every draw, is the same as in one call, and a mean of 0/1 outcomes is exact
    in any order, so the interval is the same to the last bit."""
    import numpy as np

    n = arrays[0].size
    rows = max(1, BOOTSTRAP_BLOCK // n)
    out = [np.empty(resamples) for _ in arrays]
    for lo in range(0, resamples, rows):
        idx = rng.integers(0, n, size=(min(rows, resamples - lo), n))
        for o, x in zip(out, arrays):
            o[lo : lo + len(idx)] = x[idx].mean(axis=1)
    return out


def bootstrap_ratio_ci(
    reference_hits, method_hits, rng, resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap interval of the reduction ratio ``mean(reference) / mean(method)``.

    ``reference_hits``, ``method_hits``: 0/1 outcomes of the same trials (paired by seed, same order);
    the pairs are resampled together with ``rng`` (a ``numpy.random.Generator``). A resample where the
    method never collides gives ``inf`` (or is dropped when neither does), so the bounds are order
    statistics of the resampled ratios, not interpolations. ``(nan, nan)`` without trials or when no
    resample is defined.
    """
    import numpy as np

    a, m = _paired(reference_hits, method_hits)
    if a.size == 0:
        return (math.nan, math.nan)
    ra, rm = _resampled_means(rng, resamples, a, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(rm > 0, ra / np.where(rm > 0, rm, 1.0), np.where(ra > 0, np.inf, np.nan))
    ratio = ratio[~np.isnan(ratio)]
    if ratio.size == 0:
        return (math.nan, math.nan)
    tail = 0.5 * (1.0 - level)
    return (float(np.quantile(ratio, tail, method="lower")), float(np.quantile(ratio, 1.0 - tail, method="higher")))


def bootstrap_difference_ci(
    a_hits, b_hits, rng, resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``mean(a) - mean(b)`` for 0/1 outcomes of the same trials (paired
    by seed, same order), the pairs resampled together with ``rng``; ``(nan, nan)`` without trials."""
    import numpy as np

    a, b = _paired(a_hits, b_hits)
    if a.size == 0:
        return (math.nan, math.nan)
    (out,) = _resampled_means(rng, resamples, a - b)
    tail = 0.5 * (1.0 - level)
    return (float(np.quantile(out, tail, method="lower")), float(np.quantile(out, 1.0 - tail, method="higher")))
