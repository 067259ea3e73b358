import pytest
from scipy.stats import binomtest

from lavqa_sumo.study.stats import wilson_interval


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (37, 50), (1, 1), (500, 1000)])
def test_wilson_matches_scipy(k, n):
    ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert wilson_interval(k, n) == pytest.approx((ref.low, ref.high), abs=1e-12)


def test_wilson_edge_cases():
    lo, hi = wilson_interval(0, 0)
    assert lo != lo and hi != hi  # nan
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_wilson_is_exact_at_the_bounds():
    assert wilson_interval(0, 50)[0] == 0.0
    assert wilson_interval(50, 50)[1] == 1.0
