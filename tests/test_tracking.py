"""The EKF is consistent: truth inside the predicted ellipses as often as a Gaussian says, NEES in band."""

import numpy as np
import pytest
from scipy.stats import chi2

from lavqa_sumo.risk.ekf import CTRVTracker
from lavqa_sumo.risk.tracking import (
    PerceptionSpec,
    TrackingSpec,
    ctrv_jacobian,
    ctrv_noise_gain,
    ctrv_transition,
    observe,
    wrap_angle,
)

DT = 0.01


@pytest.mark.parametrize("w", [0.0, 1e-8, 0.4, -0.7])
def test_jacobian_matches_finite_differences(w):
    x = np.array([3.0, -2.0, 0.7, 12.0, w])
    F = ctrv_jacobian(x, 0.05)
    eps = 1e-4  # central differences: O(eps^2) error, and clear of rounding near w = 0
    num = np.column_stack(
        [(ctrv_transition(x + eps * e, 0.05) - ctrv_transition(x - eps * e, 0.05)) / (2 * eps) for e in np.eye(5)]
    )
    assert np.allclose(F, num, atol=1e-5)


def test_transition_closed_forms():
    # straight: moves v dt along the heading; circle: a quarter turn ends at the arc's end
    x = ctrv_transition(np.array([0.0, 0.0, 0.0, 10.0, 0.0]), 1.0)
    assert np.allclose(x, [10.0, 0.0, 0.0, 10.0, 0.0])
    r, w = 20.0, 0.5
    x = ctrv_transition(np.array([0.0, 0.0, 0.0, r * w, w]), np.pi / 2 / w)
    assert np.allclose(x[:3], [r, r, np.pi / 2])


def simulate(rng, steps, perception, tracking):
    """Truth from the filter's own model (CTRV + piecewise-constant accelerations), and observations."""
    x = np.array([0.0, 0.0, 0.3, 12.0, 0.1])
    truth, obs = [], []
    for _ in range(steps):
        w = rng.standard_normal(2) * [tracking.accel_sd_mps2, tracking.yaw_accel_sd_radps2]
        x = ctrv_transition(x, DT) + ctrv_noise_gain(x, DT) @ w
        truth.append(x.copy())
        obs.append(observe(x[0], x[1], x[2], x[3], perception, rng))
    return np.array(truth), np.array(obs)


def run_filter(truth, obs, perception, tracking):
    f = CTRVTracker(obs[0], perception, tracking)
    nees_pos, nees_full = [], []
    for k in range(1, len(obs)):
        f.step(obs[k], DT)
        e = truth[k] - f.x
        e[2] = wrap_angle(e[2])
        nees_pos.append(e[:2] @ np.linalg.solve(f.P[:2, :2], e[:2]))
        nees_full.append(e @ np.linalg.solve(f.P, e))
    return np.array(nees_pos), np.array(nees_full)


@pytest.fixture(scope="module")
def nees():
    perception, tracking = PerceptionSpec(), TrackingSpec()
    rng = np.random.default_rng(2024)
    runs = [run_filter(*simulate(rng, 400, perception, tracking), perception, tracking) for _ in range(60)]
    return np.array([r[0] for r in runs]), np.array([r[1] for r in runs])


def test_truth_inside_the_3_sigma_ellipse_as_often_as_a_gaussian_says(nees):
    pos, _ = nees
    inside = (pos[:, 50:] <= 9.0).mean()  # 3-sigma ellipse of a 2-D Gaussian: chi2(2) <= 9
    expected = chi2.cdf(9.0, 2)  # 0.9889
    assert abs(inside - expected) < 0.006, f"inside {inside:.4f}, Gaussian {expected:.4f}"


def test_average_nees_stays_in_its_chi_square_band(nees):
    _, full = nees
    n_runs = full.shape[0]
    lo, hi = chi2.ppf([0.025, 0.975], 5 * n_runs) / n_runs
    mean_nees = full[:, 50:].mean(axis=0)  # after the filter has settled
    inside = ((mean_nees >= lo) & (mean_nees <= hi)).mean()
    assert inside >= 0.9, f"average NEES in its 95% band at {inside:.0%} of steps"
    assert lo <= mean_nees.mean() <= hi


def test_observations_are_seeded_and_unbiased():
    spec = PerceptionSpec(position_sd_m=0.5, heading_sd_rad=0.1, speed_sd_mps=0.2)
    a = [observe(1.0, 2.0, 0.0, 10.0, spec, np.random.default_rng(3)) for _ in range(2)]
    assert np.array_equal(a[0], a[1])
    rng = np.random.default_rng(4)
    z = np.array([observe(1.0, 2.0, 0.0, 10.0, spec, rng) for _ in range(20000)])
    assert np.allclose(z.mean(axis=0), [1.0, 2.0, 0.0, 10.0], atol=0.02)
    assert np.allclose(z.std(axis=0), [0.5, 0.5, 0.1, 0.2], rtol=0.03)


def test_the_lean_update_is_filterpys_update():
    """CTRVTracker.correct writes filterpy's Joseph-form update out for H = [I4 0]; same numbers."""
    rng = np.random.default_rng(5)
    spec = PerceptionSpec()
    lean = CTRVTracker(np.array([1.0, 2.0, 3.1, 10.0]), spec, TrackingSpec())
    ref = CTRVTracker(np.array([1.0, 2.0, 3.1, 10.0]), spec, TrackingSpec())
    x = np.array([1.0, 2.0, 3.1, 10.0, 0.2])
    for _ in range(300):  # heading crosses +-pi: the residual wraps
        x = ctrv_transition(x, 0.01)
        z = observe(x[0], x[1], x[2], x[3], spec, rng)
        for t in (lean, ref):
            t.predict_dt(0.01)
        lean.correct(z)
        ref.correct_filterpy(z)
        assert np.allclose(lean.x, ref.x, rtol=0, atol=1e-10) and np.allclose(lean.P, ref.P, rtol=0, atol=1e-12)
