"""The speed-ups of issue 26 change no result: each is held here to the code it replaced, bit for bit.

* the collision kernels: the mixture kernel (one obstacle's modes at the ego's poses) gives the batch
  kernel's elements; the exact-zero tests (:func:`~lavqa_sumo.risk.collision._whitened_gap`) return 0
  only where the full integral is 0; the elements' upper bounds hold;
* LICP by branch and bound over the steps (``LICPSpec.prune_steps``) gives the exhaustive LICP's bits;
* the prediction's modes in one call, the trackers stepped in one call, the road graph's compiled map
  matching: the bits of one call per path, per tracker, and of the numpy matching;
* the observation noise drawn in blocks: the same numbers as one draw of 4 per observation, for the
  designated obstacle and for the others (stacked when there are many);
* the loop's stages: the lazy scene, the remembered tracks of the stale view, the operator's short way
  out, the judge's and the tracks' prefilters: the same values as computed at once.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import lavqa_sumo.risk.collision as risk
from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk import prediction
from lavqa_sumo.risk.licp import LICPSpec, TrackedObstacle, licp_from_poses
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture
from lavqa_sumo.risk.tracking import (
    NormalStream,
    PerceptionSpec,
    TrackingSpec,
    ctrv_ekf_batch,
    ctrv_ekf_step,
    observe,
)
from lavqa_sumo.sim.boundary import VehicleState
from lavqa_sumo.sim.network import Path, load_road_graph
from lavqa_sumo.study.stages.judge import NEAR_MISS_M, OtherRoadUsers
from lavqa_sumo.study.stages.sense import OBSTACLE_ID, OTHERS_STREAM, Sense

needs_jit = pytest.mark.skipif(not JIT, reason="the compiled kernels need numba")
CAR, BUS = (4.5, 1.8), (12.0, 2.55)


def crossing_scene(rng, n_steps=200, n_modes=3):
    """An ego driving along x and an obstacle's mixture crossing its path, modes spread in time and
    laterally, covariances growing along the horizon: near, touching and far elements in one scene."""
    t = np.arange(n_steps) * 0.01
    v_ego = rng.uniform(3, 15)
    ego = np.column_stack([v_ego * t, rng.normal(0, 0.2) + 0 * t, np.full(n_steps, rng.normal(0, 0.05))])
    t_cross = rng.uniform(0.2, 3.0)
    means, covs = np.empty((n_modes, n_steps, 3)), np.zeros((n_modes, n_steps, 3, 3))
    for j in range(n_modes):
        v = rng.uniform(2, 14)
        h = np.pi / 2 + rng.normal(0, 0.4) + (j - 1) * rng.uniform(0, 0.8)
        cx, cy = v_ego * t_cross + rng.normal(0, 2), rng.normal(0, 1)
        means[j, :, 0] = cx + v * (t - t_cross) * np.cos(h)
        means[j, :, 1] = cy + v * (t - t_cross) * np.sin(h)
        means[j, :, 2] = h
        s_along, s_across = 0.05 + rng.uniform(0.2, 1.5) * t, 0.05 + rng.uniform(0.05, 0.4) * t
        c, s = np.cos(h), np.sin(h)
        covs[j, :, 0, 0] = c * c * s_along**2 + s * s * s_across**2
        covs[j, :, 1, 1] = s * s * s_along**2 + c * c * s_across**2
        covs[j, :, 0, 1] = covs[j, :, 1, 0] = c * s * (s_along**2 - s_across**2)
        covs[j, :, 2, 2] = (0.01 + rng.uniform(0, 0.1) * t) ** 2
        covs[j, :, 0, 2] = covs[j, :, 2, 0] = 0.3 * np.sqrt(covs[j, :, 0, 0] * covs[j, :, 2, 2]) * rng.uniform(-1, 1)
    weights = rng.dirichlet(np.ones(n_modes))
    return ego, means, covs, weights


# --- collision kernels ---------------------------------------------------------------------------------


@needs_jit
def test_the_mixture_kernel_gives_the_batch_kernels_bits_and_the_zero_tests_change_nothing(monkeypatch):
    rng = np.random.default_rng(26)
    zeros_skipped = 0
    for _ in range(40):
        ego, means, covs, _ = crossing_scene(rng)
        size = BUS if rng.random() < 0.3 else CAR
        batch = risk.collision_probability_batch(ego[None], CAR, means, covs, size)
        mixture = risk.mixture_probabilities(ego, CAR, means, covs, size)
        assert np.array_equal(mixture, batch)
        monkeypatch.setattr(risk, "_ZERO_SD", np.inf)  # the exact-zero tests off: the full integral everywhere
        full = risk.mixture_probabilities(ego, CAR, means, covs, size)
        monkeypatch.undo()
        assert np.array_equal(mixture, full)
        assert (full > 0).any() and (full == 0).any()
        zeros_skipped += int((full == 0).sum())
    assert zeros_skipped > 1000


@needs_jit
def test_the_mixture_kernel_evaluates_only_the_steps_asked_for():
    rng = np.random.default_rng(3)
    ego, means, covs, _ = crossing_scene(rng)
    full = risk.mixture_probabilities(ego, CAR, means, covs, CAR)
    steps = rng.random(len(ego)) < 0.3
    part = risk.mixture_probabilities(ego, CAR, means, covs, CAR, steps)
    assert np.array_equal(part[:, steps], full[:, steps]) and (part[:, ~steps] == 0).all()
    rest = risk.mixture_probabilities(ego, CAR, means, covs, CAR, ~steps, out=part)
    assert rest is part and np.array_equal(part, full)
    with pytest.raises(ValueError):
        risk.mixture_probabilities(ego[:-1], CAR, means, covs, CAR)


@needs_jit
def test_the_element_bounds_hold():
    """Each element's bound is at least the element (they prune the LICP's steps), and 0 only where it is 0."""
    rng = np.random.default_rng(11)
    tight = 0
    for _ in range(40):
        ego, means, covs, _ = crossing_scene(rng)
        p = risk.mixture_probabilities(ego, CAR, means, covs, CAR)
        b = risk.mixture_bounds(ego, CAR, means, covs, CAR)
        assert (b >= p).all() and (b <= 1).all()
        assert (p[b == 0] == 0).all()
        tight += int(((b > 0) & (b < 1e-6)).sum())
    assert tight > 0  # the bound is informative somewhere, not just 1 or 0


# --- LICP ------------------------------------------------------------------------------------------------


def _obstacles(rng, n):
    """``n`` tracked obstacles moving straight (no paths: constant velocity) across the ego's path."""
    out = []
    for _ in range(n):
        x, y, h = rng.uniform(0, 40), rng.uniform(-25, 25), rng.uniform(-np.pi, np.pi)
        h = math.atan2(-y, rng.uniform(-5, 5)) if rng.random() < 0.7 else h  # mostly towards the ego's lane
        cov = np.diag([rng.uniform(0.05, 0.6), rng.uniform(0.05, 0.6), rng.uniform(1e-4, 0.02), 0.1, 0.01])
        size = CAR if rng.random() < 0.7 else BUS
        out.append(TrackedObstacle(np.array([x, y, h, rng.uniform(1, 12), 0.0]), cov, size))
    return out


@needs_jit
@pytest.mark.parametrize("horizon_steps", [40, 200, 300])
def test_pruned_licp_is_the_exhaustive_licp_bit_for_bit(horizon_steps):
    rng = np.random.default_rng(horizon_steps)
    spec = LICPSpec(horizon_steps=horizon_steps)
    pruned_spec = dataclasses.replace(spec, prune_steps=True)
    skipped = nonzero = 0
    for _ in range(60):
        v = rng.uniform(3, 15)
        t = 0.3 + np.arange(horizon_steps) * 0.01
        ego = np.column_stack([v * t, np.zeros_like(t), np.zeros_like(t)])
        obstacles = _obstacles(rng, int(rng.integers(1, 5)))
        full = licp_from_poses(ego, CAR, obstacles, 0.3, spec)
        pruned = licp_from_poses(ego, CAR, obstacles, 0.3, pruned_spec)
        assert pruned.value == full.value
        evaluated = ~np.isnan(pruned.per_step)
        assert np.array_equal(pruned.per_step[evaluated], full.per_step[evaluated])
        assert full.per_step[~evaluated].max(initial=0.0) <= full.value
        skipped += int((~evaluated).sum())
        nonzero += full.value > 0
    assert nonzero > 10 and skipped > 0


@needs_jit
def test_the_prediction_modes_in_one_call_are_one_call_per_path(monkeypatch):
    graph = load_road_graph(_network("left_turn"))
    rng = np.random.default_rng(5)
    t = np.arange(200) * 0.01 + 0.3
    lanes = [lane for lane in graph.lane_ids if len(graph.paths(lane)) >= 2]
    assert lanes
    for lane in lanes[:8]:
        paths = graph.paths(lane)
        p0 = paths[0].points[0]
        mean5 = np.array([p0[0] + rng.normal(0, 1), p0[1] + rng.normal(0, 1), paths[0].heading_rad[0], 8.0, 0.01])
        cov5 = np.diag([0.3, 0.3, 0.01, 0.2, 0.01])
        mix = predict_mixture(mean5, cov5, paths, t, PredictionSpec())
        accel_var = prediction.ou_position_variance(t, PredictionSpec().accel_sd_mps2, math.inf)
        for j, path in enumerate(paths):
            m, c, _ = prediction.path_mode(
                path.points, path.s_m, path.heading_rad, path.curvature_1pm, float(mean5[0]), float(mean5[1]), 8.0,
                cov5, t, accel_var, 0.2, 0.05, 8.0 * PredictionSpec().lookahead_s + 10.0,
            )  # fmt: skip
            assert np.array_equal(mix.means[j], m) and np.array_equal(mix.covs[j], c)


def _network(name):
    from lavqa_sumo.scenario.load import load_scenario

    return load_scenario(name).network


# --- tracking, sensing, map matching ------------------------------------------------------------------


@needs_jit
def test_trackers_stepped_together_are_each_stepped_alone():
    rng = np.random.default_rng(8)
    n = 37
    X = np.column_stack(
        [rng.uniform(-50, 50, (n, 2)), rng.uniform(-3, 3, n), rng.uniform(0, 15, n), rng.normal(0, 0.3, n)]
    )
    P = np.stack([np.diag(rng.uniform(0.01, 1.0, 5)) for _ in range(n)])
    Z = X[:, :4] + rng.normal(0, 0.3, (n, 4))
    r, q = np.array([0.09, 0.09, 0.0025, 0.09]), (1.0, 0.25)
    xs, ps = ctrv_ekf_batch(X, P, Z, 0.01, r, *q)
    for i in range(n):
        x1, p1 = ctrv_ekf_step(X[i], P[i], Z[i], 0.01, r, *q)
        assert np.array_equal(xs[i], x1) and np.array_equal(ps[i], p1)


@needs_jit
def test_step_trackers_leaves_each_tracker_as_its_own_step_does():
    from lavqa_sumo.risk.ekf import CTRVTracker, step_trackers
    from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec

    rng = np.random.default_rng(12)
    perception, tracking = PerceptionSpec(), TrackingSpec()
    z0 = [
        np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-3, 3), rng.uniform(0, 15)]) for _ in range(6)
    ]
    together = [CTRVTracker(z, perception, tracking) for z in z0]
    alone = [CTRVTracker(z, perception, tracking) for z in z0]
    for _ in range(30):
        zs = [np.asarray(tr.x[:4]) + rng.normal(0, 0.3, 4) for tr in alone]
        step_trackers(together, zs, 0.05)
        for tr, z in zip(alone, zs):
            tr.step(z, 0.05)
    for a, b in zip(together, alone):
        assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)


def test_the_noise_blocks_are_the_generators_draws_of_four():
    for block in (4, 12, 1024):
        a = np.random.default_rng(np.random.SeedSequence([9, 1]))
        b = NormalStream(np.random.default_rng(np.random.SeedSequence([9, 1])), block)
        for _ in range(700):  # across block boundaries
            assert list(b.next4()) == a.standard_normal(4).tolist()


def _user(uid, x, y, h=0.3, v=5.0, size=CAR, vclass="passenger"):
    return VehicleState(uid, x, y, h, v, size[0], size[1], "e", 0.0, 0.0, vclass)


def test_sensing_many_others_at_once_draws_and_observes_each_as_alone():
    from zlib import crc32

    from lavqa_sumo.sim.boundary import World

    spec = PerceptionSpec()
    sense = Sense(7, spec, observe_obstacle=True, observe_others=True)
    ego = _user("ego", 0.0, 0.0)
    streams = {}
    obstacle_rng = np.random.default_rng(np.random.SeedSequence([7, 1]))
    for k in range(300):  # across the noise blocks; 2 then 9 others (one observation each, then stacked)
        n_others = 2 if k < 150 else 9
        others = [_user(f"u{i}", 10.0 + i + 0.1 * k, -3.0 * i, 0.1 * i - 2, 3.0 + i) for i in range(n_others)]
        users = (*others, _user(OBSTACLE_ID, 30.0 - 0.1 * k, 2.0, 2.5, 7.0))
        seen = sense.step(k, World(k, ego, users, ()))
        assert np.array_equal(seen.z_obstacle, observe(30.0 - 0.1 * k, 2.0, 2.5, 7.0, spec, obstacle_rng))
        assert [u.vehicle_id for u, _ in seen.z_others] == [u.vehicle_id for u in others]
        for u, z in seen.z_others:
            key = [7, OTHERS_STREAM, crc32(u.vehicle_id.encode())]
            rng = streams.setdefault(u.vehicle_id, np.random.default_rng(np.random.SeedSequence(key)))
            assert np.array_equal(z, observe(u.x_m, u.y_m, u.heading_rad, u.speed_mps, spec, rng))


def test_a_bounded_sensor_range_sees_the_same_users():
    from lavqa_sumo.sim.boundary import World

    rng = np.random.default_rng(4)
    spec = PerceptionSpec(range_m=30.0)
    sense = Sense(1, spec, observe_obstacle=False, observe_others=True)
    ego = _user("ego", 1.0, 2.0)
    users = tuple(_user(f"u{i}", *rng.uniform(-45, 45, 2)) for i in range(400))
    users += (_user("edge", 1.0 + 30.0, 2.0), _user("diag", 1.0 + 30.0 / math.sqrt(2), 2.0 + 30.0 / math.sqrt(2)))
    seen = sense.step(0, World(0, ego, users, ()))
    expected = [u.vehicle_id for u in users if not np.hypot(u.x_m - 1.0, u.y_m - 2.0) > 30.0]
    assert [u.vehicle_id for u, _ in seen.z_others] == expected and "edge" in expected


@needs_jit
def test_compiled_map_matching_is_the_numpy_matching():
    import lavqa_sumo.sim.network as network

    for name in ("merge", "left_turn", "signalized"):
        graph = load_road_graph(_network(name))
        rng = np.random.default_rng(2)
        lo, hi = graph.seg_a.min(0) - 40, graph.seg_a.max(0) + 40
        pts = np.concatenate([rng.uniform(lo, hi, (3000, 2)), graph.seg_a, graph.seg_a + 0.5 * graph.seg_d])
        hs = np.concatenate([rng.uniform(-4, 4, 3000), graph.seg_heading, graph.seg_heading + 1.0471975511965976])
        for (x, y), h in zip(pts.tolist(), hs.tolist()):
            _, d2 = network._closest_on_segments(graph.seg_a, graph.seg_d, x, y)
            mismatch = np.abs((h - graph.seg_heading + np.pi) % (2 * np.pi) - np.pi)
            d2 = np.where(mismatch <= network._MAX_HEADING_MISMATCH_RAD, d2, np.inf)
            i = int(np.argmin(d2))
            assert graph.match(x, y, h) == (None if not np.isfinite(d2[i]) else graph.lane_ids[graph.seg_lane[i]])
        assert graph.match(math.nan, 0.0, 0.0) is None


def test_a_path_set_is_packed_once():
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 5.0]])
    paths = (Path.from_points(("a",), pts), Path.from_points(("b",), pts[:2]))
    assert prediction._packed(paths) is prediction._packed(paths)
    packed = prediction._packed(paths)
    assert packed[4].tolist() == [0, 3, 5] and np.array_equal(packed[0][3:5], pts[:2])


# --- the judge's and the tracks' prefilters ------------------------------------------------------------


def test_the_judges_prefilter_passes_the_users_the_distance_passes():
    rng = np.random.default_rng(6)
    ego = _user("ego", 0.0, 0.0, 0.0)
    judge = OtherRoadUsers(CAR)
    reach = 0.5 * float(np.hypot(*CAR))
    users = [
        _user(f"u{i}", *rng.uniform(-12, 12, 2), rng.uniform(-3, 3), size=BUS if i % 3 else CAR) for i in range(3000)
    ]
    judge.observe(0, ego, users)
    near = {
        u.vehicle_id
        for u in users
        if not float(np.hypot(u.x_m, u.y_m)) - reach - 0.5 * float(np.hypot(*u.size)) > NEAR_MISS_M
    }
    assert set(judge.closest) == near and 0 < len(near) < len(users)


def test_the_tracks_prefilter_and_closest_are_the_one_at_a_time_values():
    from lavqa_sumo.study.stages.track import OtherTracks

    rng = np.random.default_rng(12)
    spec = type("Spec", (), {"perception": PerceptionSpec(), "tracking": TrackingSpec()})()
    tracks = OtherTracks(spec, graph=None)
    users = [_user(f"u{i}", *rng.uniform(-60, 60, 2), rng.uniform(-3, 3), rng.uniform(0, 12)) for i in range(80)]
    tracks.update([(u, np.array([u.x_m, u.y_m, u.heading_rad, u.speed_mps])) for u in users], 0.01)
    ego_xy, v, within = (3.0, -2.0), 6.0, 2.3
    reach = 0.5 * float(np.hypot(*CAR))
    expected = []
    for uid, tr in tracks.trackers.items():
        x = tr.x
        gap = float(np.hypot(x[0] - ego_xy[0], x[1] - ego_xy[1])) - reach - 0.5 * float(np.hypot(*tracks.info[uid][0]))
        if not gap > (max(float(x[3]), 0.0) + v) * within + 1.0:
            expected.append(uid)
    got = tracks.relevant(ego_xy, v, CAR, within)
    assert [id(t.mean5) != id(tracks.trackers[u].x) for t, u in zip(got, expected)] == [True] * len(expected)
    assert [t.mean5.tolist() for t in got] == [tracks.trackers[u].x.tolist() for u in expected]
    assert 0 < len(got) < len(users)
    closest = min(tracks.trackers, key=lambda u: np.hypot(*(tracks.trackers[u].x[:2] - ego_xy)))
    assert tracks.closest(ego_xy) == closest
