"""The obstacle's driver model and the predictor derived from it: an Ornstein-Uhlenbeck acceleration,
its position variance in closed form against quadrature and against seeded draws of the profile the
simulation is given, and the calibration check's 95% region."""

import math

import numpy as np
import pytest

from lavqa_sumo.risk.prediction import ou_position_variance
from lavqa_sumo.study.calibration import inside_hdr
from lavqa_sumo.study.obstacle import ou_speed_profile


def _quadrature(t, sd, T, n=600):
    x = (np.arange(n) + 0.5) * t / n
    X, Y = np.meshgrid(x, x)
    return sd * sd * np.sum(X * Y * np.exp(-np.abs(X - Y) / T)) * (t / n) ** 2


@pytest.mark.parametrize("T", [0.3, 1.0, 2.0, 10.0])
@pytest.mark.parametrize("t", [0.05, 0.4, 1.0, 2.0, 5.0])
def test_the_closed_form_is_the_double_integral(t, T):
    assert ou_position_variance(t, 0.7, T) == pytest.approx(_quadrature(t, 0.7, T), rel=2e-3)


def test_a_long_correlation_time_is_a_constant_unknown_acceleration():
    t = np.array([0.1, 0.4, 1.0, 2.0])
    assert np.allclose(ou_position_variance(t, 1.0, math.inf), t**4 / 4)
    assert np.allclose(ou_position_variance(t, 1.0, 1e6), t**4 / 4, rtol=1e-4)
    # and the series and the closed form agree where they meet
    r = 0.5
    assert ou_position_variance(r * 2.0 - 1e-9, 1.0, 2.0) == pytest.approx(ou_position_variance(r * 2.0, 1.0, 2.0))


def test_the_speed_profile_spreads_as_the_predictor_says():
    rng = np.random.default_rng(11)
    dt, n, sd, T, v0 = 0.01, 201, 0.5, 2.0, 12.0
    draws = np.array([ou_speed_profile(v0, n, dt, sd, T, rng) for _ in range(3000)])
    assert np.all(draws[:, 0] == v0)
    # the distance driven, SUMO's way (x[k+1] = x[k] + v[k+1] dt), less the constant-speed distance
    for k in (40, 100, 200):
        extra = np.sum(draws[:, 1 : k + 1], axis=1) * dt - v0 * k * dt
        var = ou_position_variance(k * dt, sd, T)
        # the sample variance of 3000 draws is within about 5% (3 sd of its sampling error: 3 * sqrt(2/3000))
        assert np.var(extra) == pytest.approx(var, rel=0.08), k


def test_the_profile_keeps_to_the_limits_and_a_zero_sd_is_constant():
    rng = np.random.default_rng(3)
    v = ou_speed_profile(10.0, 3000, 0.01, 3.0, 1.0, rng, max_speed_mps=11.0, accel_mps2=1.0, decel_mps2=2.0)
    assert v.max() <= 11.0 and v.min() >= 0.0
    dv = np.diff(v) / 0.01
    assert dv.max() <= 1.0 + 1e-9 and dv.min() >= -2.0 - 1e-9
    assert np.all(ou_speed_profile(10.0, 50, 0.01, 0.0, 1.0, rng) == 10.0)


def test_the_95_percent_region_holds_95_percent_of_the_mixture():
    rng = np.random.default_rng(5)
    w = np.array([0.7, 0.3])
    means = np.array([[0.0, 0.0], [4.0, 1.0]])
    covs = np.array([[[1.0, 0.3], [0.3, 0.5]], [[0.4, 0.0], [0.0, 2.0]]])
    counts = rng.multinomial(600, w)
    pts = np.concatenate([rng.multivariate_normal(m, c, size=k) for m, c, k in zip(means, covs, counts)])
    inside = np.mean([inside_hdr(p, w, means, covs, rng, n_samples=3000) for p in pts])
    assert inside == pytest.approx(0.95, abs=0.03)  # 3 sd of a share of 600 is 0.027
    assert not inside_hdr([20.0, 20.0], w, means, covs, rng)
