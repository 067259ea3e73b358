"""Pieces of the exact collision probability: the octagon, the polygon mass, the far-element cut."""

import numpy as np
import pytest
import shapely
from scipy.stats import multivariate_normal

import lavqa_sumo.risk.collision as risk
from lavqa_sumo.risk.collision import (
    collision_probability,
    collision_probability_batch,
    combine_obstacles,
    gaussian_polygon_mass,
    minkowski_octagon,
    mixture_collision_probability,
)
from lavqa_sumo.risk.geometry import rectangle_corners


@pytest.mark.parametrize("phi", [0.0, 0.3, np.pi / 2, 2.0, np.pi, -0.7, 4.0])
def test_octagon_is_the_minkowski_sum(phi):
    ego, obs = (4.6, 1.9), (12.0, 2.55)
    v = minkowski_octagon(phi, ego, obs)
    ref = shapely.MultiPoint(
        [tuple(a + b) for a in rectangle_corners((0, 0, 0), ego) for b in rectangle_corners((0, 0, phi), obs)]
    ).convex_hull
    assert shapely.Polygon(v).equals_exact(ref, 1e-9) or shapely.Polygon(v).symmetric_difference(ref).area < 1e-9
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area > 0  # counter-clockwise


def test_polygon_mass_matches_scipy_on_a_square():
    # an axis-aligned box: the mass is a product of normal cdf differences (independent axes)
    from scipy.stats import norm

    sq = np.array([[-1.0, -2.0], [3.0, -2.0], [3.0, 1.0], [-1.0, 1.0]])
    mean, sd = np.array([0.5, -0.3]), np.array([1.2, 0.7])
    expected = np.prod(norm.cdf((np.array([3.0, 1.0]) - mean) / sd) - norm.cdf((np.array([-1.0, -2.0]) - mean) / sd))
    # exact up to the 1e-10 m^2 jitter added to the variances
    assert gaussian_polygon_mass(sq, mean, np.diag(sd**2)) == pytest.approx(expected, abs=1e-9)
    # correlated: against scipy's bivariate cdf on the same box
    cov = np.array([[1.0, 0.6], [0.6, 0.8]])
    mvn = multivariate_normal(mean, cov)
    box = mvn.cdf([3.0, 1.0]) - mvn.cdf([-1.0, 1.0]) - mvn.cdf([3.0, -2.0]) + mvn.cdf([-1.0, -2.0])
    assert gaussian_polygon_mass(sq, mean, cov) == pytest.approx(box, abs=1e-6)


def test_the_far_cut_changes_nothing(monkeypatch):
    rng = np.random.default_rng(8)
    n = 400
    ego = np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(-np.pi, np.pi, n)])
    mean = np.column_stack([rng.uniform(-25, 25, n), rng.uniform(-25, 25, n), rng.uniform(-np.pi, np.pi, n)])
    sd = rng.uniform(0.05, 3.0, (n, 3)) * [1, 1, 0.1]
    cov = np.einsum("ni,nj,ij->nij", sd, sd, np.eye(3))
    with_cut = collision_probability_batch(ego, (4.6, 1.9), mean, cov, (4.5, 1.8))
    monkeypatch.setattr(risk, "_FAR_SD", np.inf)
    without = collision_probability_batch(ego, (4.6, 1.9), mean, cov, (4.5, 1.8))
    assert (with_cut == 0).sum() > 50  # the cut did skip elements
    assert np.abs(with_cut - without).max() < 1e-15


def test_mixture_and_obstacles_combine_as_documented():
    ego = (0.0, 0.0, 0.0)
    means = np.array([[3.0, 0.5, 0.0], [30.0, 0.0, 0.0]])
    covs = np.array([np.diag([1.0, 0.5, 0.01])] * 2)
    p = [collision_probability(ego, (4.6, 1.9), m, c, (4.5, 1.8)) for m, c in zip(means, covs)]
    mix = mixture_collision_probability(ego, (4.6, 1.9), [0.25, 0.75], means, covs, (4.5, 1.8))
    assert mix == pytest.approx(0.25 * p[0] + 0.75 * p[1])
    assert combine_obstacles([0.5, 0.2]) == pytest.approx(0.6)
    assert np.allclose(combine_obstacles([np.array([0.5, 1.0]), np.array([0.2, 0.3])]), [0.6, 1.0])
    assert combine_obstacles([]) == 0.0 and combine_obstacles([1.2]) == 1.0  # clipped into [0, 1]
