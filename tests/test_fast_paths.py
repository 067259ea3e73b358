"""The speed-ups of issue 14 change no result, or change it within a stated rounding bound.

* Scalar rewrites (the boundary's pose conversions, the reference's lookups, the obstacle's speed
  profile) are bit for bit the numpy code they replace.
* Compiled kernels (the EKF step, the prediction's path modes) match their numpy reference within a
  bound set by floating-point rounding (they sum in another order), far below any physical effect.
* Without numba (``LAVQA_SUMO_JIT=0``) a trial falls back to the numpy references and decides the same;
  the EKF step then runs its own loops as Python, with the compiled kernel's bits.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from lavqa_sumo.core import jit
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk import prediction
from lavqa_sumo.risk.ekf import CTRVTracker
from lavqa_sumo.risk.geometry import centre_to_front, compass_to_heading, front_to_centre, heading_to_compass
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec, ctrv_ekf_step, observe
from lavqa_sumo.sim.network import load_road_graph
from lavqa_sumo.sim.sumo import _centre_pose, _front_pose
from lavqa_sumo.study.obstacle import ou_speed_profile


def test_boundary_pose_conversions_are_bit_identical_to_numpy():
    rng = np.random.default_rng(14)
    for angle, xf, yf, length in zip(
        rng.uniform(0, 360, 5000),
        rng.uniform(-500, 500, 5000),
        rng.uniform(-500, 500, 5000),
        rng.uniform(0.3, 18, 5000),
    ):
        angle, xf, yf, length = float(angle), float(xf), float(yf), float(length)
        heading = float(compass_to_heading(angle))
        x, y = front_to_centre(xf, yf, heading, length)
        assert _centre_pose(xf, yf, angle, length) == (heading, float(x), float(y))
        fx, fy = centre_to_front(float(x), float(y), heading, length)
        assert _front_pose(float(x), float(y), heading, length) == (
            float(fx),
            float(fy),
            float(heading_to_compass(heading)),
        )
    for angle in (0.0, 90.0, 180.0, 270.0, 359.9999999):  # the wrap's edges
        assert _centre_pose(0.0, 0.0, angle, 4.0)[0] == float(compass_to_heading(angle))


def test_reference_scalar_lookups_are_bit_identical_to_numpy():
    rng = np.random.default_rng(3)
    n = 400
    speed = np.concatenate([rng.uniform(0, 14, n - 50), np.zeros(50)])  # a standstill repeats s
    s = np.cumsum(speed) * 0.01
    pose = np.column_stack([np.cumsum(rng.normal(size=n)), np.cumsum(rng.normal(size=n)), rng.normal(size=n)])
    ref = ReferenceTrajectory(0.01, pose, speed, s, 10, 20)
    for q in np.concatenate([rng.uniform(-1, s[-1] + 1, 3000), s[::7], [s[-1], s[0]]]):
        q = float(q)
        i = min(max(int(np.searchsorted(s, q, side="right")) - 1, 0), n - 2)
        ds = s[i + 1] - s[i]
        f = 0.0 if ds <= 0 else min(max((q - s[i]) / ds, 0.0), 1.0)
        p = pose[i] + f * (pose[i + 1] - pose[i])
        assert ref.pose_at(q) == (float(p[0]), float(p[1]), float(p[2]))
        v = float(speed[-1]) if q >= s[-1] else float(speed[i + 1])
        assert ref.target_speed(q) == v


def _ou_speed_profile_numpy(v0, n, dt, sd, tc, rng, top, accel, decel):
    """The driver model's loop as it was written before the speed-up (numpy element access)."""
    rho = math.exp(-dt / tc)
    kick = sd * math.sqrt(1.0 - rho * rho)
    xi = rng.standard_normal(n)
    a = sd * xi[0]
    v = np.empty(n)
    v[0] = v0
    top = max(top, v0)
    for k in range(1, n):
        applied = min(max(a, -decel), accel)
        v[k] = min(max(v[k - 1] + applied * dt, 0.0), top)
        a = rho * a + kick * xi[k]
    return v


@pytest.mark.parametrize("seed", range(20))
def test_obstacle_speed_profile_is_bit_identical(seed):
    args = (11.0, 1200, 0.01, 1.5, 1.8)
    fast = ou_speed_profile(*args, np.random.default_rng(seed), max_speed_mps=13.9, accel_mps2=2.6, decel_mps2=4.5)
    ref = _ou_speed_profile_numpy(*args, np.random.default_rng(seed), 13.9, 2.6, 4.5)
    assert np.array_equal(fast, ref)


@pytest.mark.parametrize(
    "yaw_rate_radps, start_heading_rad",
    [(0.0, 3.1), (0.3, 3.1), (-0.6, -3.0), (2e-7, 0.4)],  # straight, turning across +-pi, tiny yaw rate
)
def test_ekf_kernel_matches_the_numpy_filter(yaw_rate_radps, start_heading_rad):
    perception, tracking = PerceptionSpec(), TrackingSpec()
    rng = np.random.default_rng(7)
    x, y, h, v = 1.0, -2.0, start_heading_rad, 10.0
    z0 = observe(x, y, h, v, perception, rng)
    fast, ref = CTRVTracker(z0, perception, tracking), CTRVTracker(z0, perception, tracking)
    worst_x = worst_p = 0.0
    for k in range(2000):
        h = (h + yaw_rate_radps * 0.01 + math.pi) % (2 * math.pi) - math.pi
        x, y = x + v * 0.01 * math.cos(h), y + v * 0.01 * math.sin(h)
        z = observe(x, y, h, v, perception, rng)
        fx, fp = ctrv_ekf_step(fast.x, fast.P, z, 0.01, fast._r_diag, *fast._noise)
        fast.x, fast.P = fx, fp
        ref.predict_dt(0.01)  # the numpy reference: filterpy's predict, then the Joseph-form update
        ref.correct(z)
        dx = np.abs(fast.x - ref.x)
        dx[2] = min(dx[2], 2 * math.pi - dx[2])  # the same heading either side of the wrap
        worst_x, worst_p = max(worst_x, float(dx.max())), max(worst_p, float(np.abs(fast.P - ref.P).max()))
    print(f"largest state difference {worst_x:.2e}, covariance {worst_p:.2e}")
    # rounding only, amplified where the estimated yaw rate hovers just above the CTRV's small-yaw
    # branch (1e-6 rad/s: v / w * (sin - sin) and v / w^2 cancel there), and kept bounded by the filter:
    # metres, radians and m/s to 1e-6, covariances (about 1e-3 to 1e-1 here) to 1e-7
    assert worst_x < 1e-6, worst_x
    assert worst_p < 1e-7, worst_p


@pytest.mark.parametrize("name", ["merge", "right_turn", "left_turn", "signalized"])
def test_prediction_kernel_matches_the_numpy_modes(scenarios, name, monkeypatch):
    sc = scenarios[name]
    graph = load_road_graph(sc.network)
    rng = np.random.default_rng(11)
    t = 0.3 + np.arange(40) * 0.01
    compared = 0
    for _ in range(150):
        k = int(rng.integers(len(graph.seg_a)))
        x, y = graph.seg_a[k] + rng.uniform(0, 1) * graph.seg_d[k] + rng.normal(0, 0.5, 2)
        lane = graph.match(x, y, graph.seg_heading[k])
        paths = graph.paths(lane) if lane else ()
        if not paths:
            continue
        a = rng.normal(size=(5, 5)) * 0.1
        mean = np.array([x, y, graph.seg_heading[k], rng.uniform(0, 15), rng.normal(0, 0.2)])
        cov = a @ a.T + 0.01 * np.eye(5)
        monkeypatch.setattr(prediction, "_use_kernel", True)
        fast = prediction.predict_mixture(mean, cov, paths, t, sc.spec.prediction)
        monkeypatch.setattr(prediction, "_use_kernel", False)
        ref = prediction.predict_mixture(mean, cov, paths, t, sc.spec.prediction)
        assert np.allclose(fast.means, ref.means, rtol=0, atol=1e-9)
        assert np.allclose(fast.covs, ref.covs, rtol=0, atol=1e-12)
        assert np.allclose(fast.weights, ref.weights, rtol=0, atol=1e-12)
        compared += 1
    assert compared > 30


_EKF_BITS = """
import json, math
import numpy as np
from lavqa_sumo.core import jit
from lavqa_sumo.risk.ekf import CTRVTracker, step_trackers
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec, observe
perception, tracking = PerceptionSpec(), TrackingSpec()
rng = np.random.default_rng(5)
out = []
for w in (0.0, 0.3, -0.6, 2e-7):  # straight, turning across +-pi, just above the small-yaw branch
    x, y, h, v = 1.0, -2.0, 3.1, 10.0
    z0 = observe(x, y, h, v, perception, rng)
    one, many = CTRVTracker(z0, perception, tracking), [CTRVTracker(z0, perception, tracking) for _ in range(3)]
    for k in range(600):
        h = (h + w * 0.01 + math.pi) % (2 * math.pi) - math.pi
        x, y = x + v * 0.01 * math.cos(h), y + v * 0.01 * math.sin(h)
        z = observe(x, y, h, v, perception, rng)
        one.step(z, 0.01)
        step_trackers(many, [z] * 3, 0.01)
    out.append([float(a).hex() for a in np.concatenate([one.x, one.P.ravel(), *(t.x for t in many)])])
print(json.dumps({"jit": jit.JIT, "compiles": jit.COMPILES, "bits": out}))
"""


def test_the_ekf_step_has_the_same_bits_compiled_and_uncompiled():
    """The tracker's step (one tracker, and several in one batched call) over 600 steps in four motions,
    in fresh processes: compiled, numba's kernels run as Python (``NUMBA_DISABLE_JIT=1``) and without
    numba (``LAVQA_SUMO_JIT=0``) give the same bits. The filter amplifies a last-bit difference, so a
    study run without the compiled kernels writes the same tables only if this holds."""
    runs = {}
    for name, extra in {
        "compiled": {},
        "interpreted": {"NUMBA_DISABLE_JIT": "1"},
        "numpy": {"LAVQA_SUMO_JIT": "0"},
    }.items():
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_DISABLE_JIT", "LAVQA_SUMO_JIT")}
        done = subprocess.run(
            [sys.executable, "-c", _EKF_BITS], env={**env, **extra}, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr[-2000:]
        runs[name] = json.loads(done.stdout)
    assert (runs["compiled"]["compiles"], runs["interpreted"]["compiles"], runs["numpy"]["jit"]) == (True, False, False)
    assert runs["compiled"]["bits"] == runs["interpreted"]["bits"] == runs["numpy"]["bits"]
    # and the batched rows are those of the single tracker, bit for bit
    assert all(b[:5] == b[30:35] == b[35:40] == b[40:45] for b in runs["compiled"]["bits"])


_TRIAL_ROW = """
import json, sys
from lavqa_sumo.core import jit
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.sim.sumo import process_simulator
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed
sc = load_scenario("left_turn")
rows = []
for i in range(2):
    c = TrialConfig(method="lavqa", latency_ms=300.0, trial=i, seed=trial_seed(2026, sc.name, i))
    rows.append(run_trial(process_simulator(), sc, c).row)
print(json.dumps({"jit": jit.JIT, "rows": rows}, default=str))
"""


@pytest.mark.sumo
def test_without_numba_a_trial_falls_back_and_decides_the_same():
    """Real SUMO, two trials in a process with the compiled kernels and in one without (the numpy
    references): the same decisions, outcome and question log; the perceived risk equal to 1e-12."""
    out = {}
    for flag in ("1", "0"):
        env = {**os.environ, "LAVQA_SUMO_JIT": flag}
        proc = subprocess.run([sys.executable, "-c", _TRIAL_ROW], env=env, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        out[flag] = json.loads(proc.stdout)
    assert out["0"]["jit"] is False and out["1"]["jit"] is jit.JIT
    for a, b in zip(out["1"]["rows"], out["0"]["rows"]):
        for key in a:
            if key == "peak_perceived_risk":
                # the tracker's step has the same bits (test above); what differs is downstream of it
                # (the collision probability's numpy reference, about 1e-16 relative) and not amplified
                assert abs(float(a[key]) - float(b[key])) < 1e-12
            else:  # the question log too: its risks logged to 6 decimals
                assert a[key] == b[key] or (a[key] != a[key] and b[key] != b[key]), key  # NaN: NaN


@pytest.mark.sumo
@pytest.mark.parametrize("name", ["merge", "left_turn"])
def test_ego_rollout_kernel_is_bit_identical(simulator, scenarios, name, monkeypatch):
    """The LICP's ego poses after t + tau: the compiled rollout gives the Python controller's bits, on
    the reference and off it, carrying on, braking and stopping before a line."""
    from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits
    from lavqa_sumo.risk import licp
    from lavqa_sumo.study.reference import reference_for

    sc = scenarios[name]
    ego = sc.spec.ego
    ref = reference_for(simulator, sc, float(ego.depart_pos_m.low), float(ego.depart_speed_mps.low))
    et = sc.ego_type
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    rng = np.random.default_rng(5)
    plans = [EgoPlan.CONTINUE, EgoPlan.brake_now(4.5), EgoPlan.stop_before(float(ref.conflict_s_m))]
    for _ in range(300):
        k = int(rng.integers(ref.n_steps))
        on_ref = rng.uniform() < 0.5
        s = float(ref.s_m[k]) if on_ref else float(ref.s_m[k] + rng.normal(0, 0.5))
        v = float(ref.speed_mps[k]) if on_ref else float(max(0.0, ref.speed_mps[k] + rng.normal(0, 1.0)))
        plan = plans[int(rng.integers(3))]
        delay, horizon = int(rng.integers(0, 60)), int(rng.integers(1, 80))
        state = EgoState(s, v)
        monkeypatch.setattr(licp, "_use_kernel", True)
        fast = licp.ego_poses_after(ref, state, plan, limits, 0.01, delay, horizon)
        monkeypatch.setattr(licp, "_use_kernel", False)
        slow = licp.ego_poses_after(ref, state, plan, limits, 0.01, delay, horizon)
        assert np.array_equal(fast, slow)


def test_footprint_series_is_bit_identical_to_the_numpy_judges():
    from lavqa_sumo.risk.geometry import footprint_series, rectangles_distance, rectangles_overlap

    rng = np.random.default_rng(21)
    for trial in range(60):
        n = 500
        ego = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-10, 10, n), rng.uniform(-4, 4, n)])
        obs = np.column_stack([rng.uniform(-10, 10, n), rng.uniform(-10, 10, n), rng.uniform(-4, 4, n)])
        if trial % 2:  # many touching and overlapping pairs
            obs[:, :2] = ego[:, :2] + rng.normal(0, 2, (n, 2))
        obs[:5, 2] = ego[:5, 2]  # parallel sides
        size = (float(rng.uniform(0.5, 6)), float(rng.uniform(0.5, 2.5)))
        overlap, distance = footprint_series(ego, (4.6, 1.9), obs, size)
        assert np.array_equal(overlap, rectangles_overlap(ego, (4.6, 1.9), obs, size))
        assert np.array_equal(distance, rectangles_distance(ego, (4.6, 1.9), obs, size))
        assert overlap.any() or trial % 2 == 0
