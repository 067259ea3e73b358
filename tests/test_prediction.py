"""Mixture prediction along the network: modes from connectivity, means and covariances in closed form."""

import numpy as np
import pytest

from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture
from lavqa_sumo.sim.network import Path, load_road_graph


def straight_path(y=0.0, length=300.0):
    return Path.from_points(["L"], [(0.0, y), (length, y)])


def test_straight_road_is_one_mode_moving_at_the_estimated_speed():
    spec = PredictionSpec(accel_sd_mps2=1.0, lateral_sd_rate_mps=0.2, heading_sd_rate_radps=0.05)
    mean5 = np.array([50.0, 0.4, 0.02, 12.0, 0.0])
    cov5 = np.diag([0.3, 0.2, 0.01, 0.25, 0.04])
    t = np.linspace(0, 2, 21)
    mix = predict_mixture(mean5, cov5, [straight_path()], t, spec)
    assert mix.weights.tolist() == [1.0] and mix.means.shape == (1, 21, 3) and mix.covs.shape == (1, 21, 3, 3)
    m, c = mix.means[0], mix.covs[0]
    assert np.allclose(m[:, 0], 50.0 + 12.0 * t)
    assert np.allclose(m[:, 1], 0.4)  # keeps its lateral offset
    assert np.allclose(m[:, 2], 0.0)  # heading along the road
    assert np.allclose(c[:, 0, 0], 0.3 + t**2 * 0.25 + t**4 / 4)
    assert np.allclose(c[:, 1, 1], 0.2 + (0.2 * t) ** 2)
    assert np.allclose(c[:, 2, 2], 0.01 + (0.05 * t) ** 2)
    assert np.all(np.linalg.eigvalsh(c) >= 0)


def test_a_curve_turns_along_path_uncertainty_into_heading_uncertainty():
    r = 20.0
    a = np.linspace(0, np.pi / 2, 200)
    arc = Path.from_points(["arc"], np.column_stack([r * np.sin(a), r * (1 - np.cos(a))]))
    mix = predict_mixture(
        [0, 0, 0, 5.0, 0.25],
        np.diag([0.5, 0.1, 0.001, 0.1, 0.01]),
        [arc],
        [1.0],
        PredictionSpec(heading_sd_rate_radps=0.0),
    )
    var_s = 0.5 + 0.1 + 1.0 / 4
    assert mix.covs[0, 0, 2, 2] == pytest.approx(0.001 + var_s / r**2, rel=0.02)
    assert mix.means[0, 0, 2] == pytest.approx(5.0 / r, abs=0.01)  # 5 m along an arc of radius 20


@pytest.fixture(scope="module")
def right_turn_graph(root):
    return load_road_graph(root / "networks" / "right_turn.net.xml")


def test_junction_approach_has_one_mode_per_connection(right_turn_graph):
    g = right_turn_graph
    lane = g.match(-40.0, 1.6 * -1, 0.0)  # on W2C, heading east
    assert lane == "W2C_0"
    paths = g.paths(lane)
    assert {p.lanes[-1] if p.lanes[-1].startswith("C2") else p.lanes[2] for p in paths} >= {"C2S_0", "C2E_0", "C2N_0"}
    assert len(paths) == 3
    fast = predict_mixture([-40, -1.6, 0, 12.0, 0], np.diag([0.1, 0.1, 0.01, 0.1, 0.01]), paths, [0.5, 1.0])
    slow = predict_mixture([-40, -1.6, 0, 3.0, 0], np.diag([0.1, 0.1, 0.01, 0.1, 0.01]), paths, [0.5, 1.0])
    straight = [i for i, p in enumerate(paths) if "C2E_0" in p.lanes][0]
    assert fast.weights.sum() == pytest.approx(1.0) and slow.weights.sum() == pytest.approx(1.0)
    assert fast.weights[straight] > 0.99  # too fast for either turn
    assert np.allclose(slow.weights, 1 / 3)  # slow enough for all three


def test_inside_the_junction_only_the_path_it_is_on(right_turn_graph):
    g = right_turn_graph
    internal = [p for p in g.paths("W2C_0") if "C2E_0" in p.lanes][0].lanes[1]
    assert internal.startswith(":")
    assert len(g.paths(internal)) == 1


def test_straight_road_in_the_merge_network_has_one_mode(root):
    g = load_road_graph(root / "networks" / "merge.net.xml")
    lane = g.match(250.0, 1.6, np.pi)
    assert lane == "EW_0" and len(g.paths(lane)) == 1


def test_no_lane_falls_back_to_constant_velocity():
    mix = predict_mixture([0, 0, np.pi / 2, 10.0, 0], np.diag([0.1, 0.1, 0.01, 0.1, 0.01]), [], [0.0, 1.0])
    assert np.allclose(mix.means[0, 1], [0.0, 10.0, np.pi / 2])
    # heading uncertainty spreads the position across the motion: var_x = 0.1 + (v t)^2 var_heading
    assert mix.covs[0, 1, 0, 0] == pytest.approx(0.1 + 100.0 * 0.01)
