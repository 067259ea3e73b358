"""LICOM: the fast map against the exact per-cell evaluation, the lane rule, thresholding, sumo-gui export."""

import os
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

from lavqa_sumo.risk.licom import GridSpec, lane_poses, latency_induced_collision_map
from lavqa_sumo.risk.licp import TrackedObstacle
from lavqa_sumo.risk.perceived import detection_times, ground_truth_risk, shift_steps
from lavqa_sumo.sim.network import lane_shapes
from lavqa_sumo.study.analysis import moment_step, tracked_at, tracked_trial
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

ACCURACY = 0.03  # the bound on |fast - exact| per cell


@pytest.fixture(scope="module")
def scenes(simulator, scenarios):
    """Per scenario: the tracker's state 3 s before the first collision of a proceeding ego, and its grid."""
    out = {}
    for name, sc in scenarios.items():
        i = next(
            i
            for i in range(30)
            if run_trial(
                simulator, sc, TrialConfig(method="proceed", latency_ms=0, trial=i, seed=trial_seed(2026, name, i))
            ).row["collided"]
        )
        st = tracked_trial(simulator, sc, i, trial_seed(2026, name, i))
        k = moment_step(st)
        ego, obs = st.result.ego_pose[k], st.result.obstacle_pose[k]
        grid = GridSpec.centred(0.5 * (ego[0] + obs[0]), 0.5 * (ego[1] + obs[1]), 0.5, 200, 200)
        out[name] = (sc, st, k, grid, lane_poses(lane_shapes(sc.network), grid))
    return out


@pytest.mark.parametrize("name", ["merge", "right_turn", "left_turn"])
@pytest.mark.parametrize("tau_s", [0.5, 1.5, 2.5])
def test_fast_map_is_within_0_03_of_the_exact_evaluation_on_sumo_scenes(scenes, name, tau_s):
    sc, st, k, grid, poses = scenes[name]
    size = (sc.ego_type.length_m, sc.ego_type.width_m)
    obstacles = tracked_at(st, k)
    fast = latency_induced_collision_map(obstacles, tau_s, poses, size, prediction=sc.spec.prediction)
    exact = latency_induced_collision_map(obstacles, tau_s, poses, size, prediction=sc.spec.prediction, exact=True)
    assert fast.values.shape == (200, 200) and fast.x_m.shape == (200,) and fast.y_m.shape == (200,)
    assert np.array_equal(np.isnan(fast.values), np.isnan(exact.values))
    assert np.nanmax(np.abs(fast.values - exact.values)) <= ACCURACY
    assert np.nanmax(exact.values) > 0.5  # the scene has a danger to map
    assert np.nanmean(exact.values > 0.3) < 0.2  # ... and a safe region


def _crossing_lanes():
    """Three 3.2 m lanes through the origin at 0, 30 and 90 degrees."""
    lanes = []
    for deg in (0.0, 30.0, 90.0):
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        lanes.append((np.array([[-40 * c, -40 * s], [40 * c, 40 * s]]), 3.2))
    return lanes


@pytest.mark.parametrize("heading_sd", [0.0, 0.05, 0.3])
@pytest.mark.parametrize("obstacle_heading_deg", [0.0, 12.0, 45.0, 88.0])
def test_fast_map_is_within_0_03_of_exact_for_synthetic_obstacles(heading_sd, obstacle_heading_deg):
    rng = np.random.default_rng(int(obstacle_heading_deg * 10 + heading_sd * 100))
    grid = GridSpec.centred(0.0, 0.0, 0.5, 120, 120)
    poses = lane_poses(_crossing_lanes(), grid)
    h = np.radians(obstacle_heading_deg)
    for pos_sd in (0.05, 0.4, 2.0):
        cov5 = np.diag([pos_sd**2, (0.6 * pos_sd) ** 2, heading_sd**2, 0.1, 0.01])
        a = rng.normal(size=(2, 2)) * 0.3 * pos_sd
        cov5[:2, :2] += a @ a.T  # a tilted position covariance
        ob = TrackedObstacle(np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), h, 0.0, 0.0]), cov5, (4.6, 1.9))
        fast = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8))
        exact = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8), exact=True)
        assert np.nanmax(np.abs(fast.values - exact.values)) <= ACCURACY, pos_sd


@pytest.mark.parametrize("rho", [-0.7, 0.7])
def test_fast_map_conditions_the_position_on_the_heading_like_the_exact_one(rho):
    grid = GridSpec.centred(0.0, 0.0, 0.5, 120, 120)
    poses = lane_poses(_crossing_lanes(), grid)
    cov5 = np.diag([0.6**2, 0.3**2, 0.15**2, 0.1, 0.01])
    cov5[0, 2] = cov5[2, 0] = rho * 0.6 * 0.15  # position and heading coupled, as a tracker's estimate is
    cov5[1, 2] = cov5[2, 1] = -0.5 * rho * 0.3 * 0.15
    ob = TrackedObstacle(np.array([1.0, -1.5, np.radians(20.0), 0.0, 0.0]), cov5, (4.6, 1.9))
    fast = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8))
    exact = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8), exact=True)
    assert np.nanmax(np.abs(fast.values - exact.values)) <= ACCURACY
    assert np.nanmax(exact.values) > 0.5


def test_cells_take_the_headings_of_the_lanes_through_them_and_off_road_is_empty():
    grid = GridSpec(-10.0, -10.0, 0.5, 40, 40)
    poses = lane_poses([(np.array([[-20.0, 0.0], [20.0, 0.0]]), 3.0)], grid)
    road = poses.road
    rows = np.flatnonzero(road.any(axis=1))
    assert np.allclose(grid.y_m[rows], np.arange(-1.25, 1.5, 0.5))  # |y| < 1.5 m: six rows of cells
    assert road[rows].all() and np.allclose(poses.heading_rad, 0.0)
    ob = TrackedObstacle(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), np.diag([0.01, 0.01, 1e-4, 0.1, 0.01]), (4.5, 1.8))
    m = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8))
    assert np.isnan(m.values[~road]).all() and not np.isnan(m.values[road]).any()
    assert m.values[20, 20] > 0.99 and m.values[20, 0] < 1e-3  # on the obstacle / 10 m away
    # a crossing lane adds its heading (mod 180 degrees) to the cells it shares
    both = lane_poses(
        [(np.array([[-20.0, 0.0], [20.0, 0.0]]), 3.0), (np.array([[0.0, 20.0], [0.0, -20.0]]), 3.0)], grid
    )
    centre = both.heading_rad[both.cell == 20 * 40 + 20]
    assert np.allclose(np.sort(centre), [0.0, np.pi / 2])


def test_lambda_thresholding_keeps_only_the_dense_region():
    grid = GridSpec.centred(0.0, 0.0, 0.5, 80, 80)
    poses = lane_poses([(np.array([[-20.0, 0.0], [20.0, 0.0]]), 3.2)], grid)
    ob = TrackedObstacle(np.array([0.0, 0.0, 0.0, 0.0, 0.0]), np.diag([1.0, 0.04, 1e-3, 0.1, 0.01]), (4.5, 1.8))
    plain = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8))
    cut = latency_induced_collision_map([ob], 0.0, poses, (4.5, 1.8), density_threshold=0.3)
    road = poses.road
    assert (cut.values[road] <= plain.values[road]).all()
    x, y = np.meshgrid(grid.x_m, grid.y_m)
    d2 = x**2 / 1.0 + y**2 / 0.04  # squared Mahalanobis distance from the predicted centre
    inside = road & (d2 <= -2 * np.log(0.3) * 0.99)
    assert inside.sum() >= 4
    assert np.allclose(cut.values[inside], plain.values[inside])
    beyond = road & (np.abs(x) > 2.0) & (plain.values > 0.05)
    assert beyond.any() and (cut.values[beyond] == 0).all()  # risk the threshold drops: it understates


def test_perceived_curves_and_detection_times():
    curve = np.array([0, 0, 0.02, 0.5, 0.9, 1.0])
    assert np.array_equal(shift_steps(curve, 2)[2:], curve[:-2]) and np.isnan(shift_steps(curve, 2)[:2]).all()
    assert detection_times(curve, 0.1, (0.01, 0.3)) == pytest.approx([0.2, 0.3])
    assert np.isnan(detection_times(curve, 0.1, (0.3,), before_step=3)[0])  # not before the collision
    ego = np.zeros((60, 3))
    obstacle = np.stack([np.linspace(20, -5, 60), np.zeros(60), np.zeros(60)], axis=1)
    gt = ground_truth_risk(ego, (4.5, 1.8), obstacle, (4.5, 1.8), 0.3, 0.05, horizon_steps=10)
    touch = np.flatnonzero(np.abs(obstacle[:, 0]) <= 4.5)[0]
    assert gt[touch - 9] > 0.4 and gt[touch - 20] < 0.01  # the horizon sees the touch 10 steps ahead


def test_sumo_accepts_the_exported_licom(scenes, tmp_path):
    from lavqa_sumo.sim.gui_export import write_sumo_gui
    from lavqa_sumo.sim.netbuild import sumo_binary

    sc, st, k, grid, poses = scenes["right_turn"]
    m = latency_induced_collision_map(tracked_at(st, k), 1.0, poses, (sc.ego_type.length_m, sc.ego_type.width_m))
    add, cfg = write_sumo_gui(m, sc.network, tmp_path / "gui", "right_turn")
    polys = ET.parse(add).getroot().findall("poly")
    area = sum(
        (float(p.get("shape").split()[1].split(",")[0]) - float(p.get("shape").split()[0].split(",")[0])) * grid.cell_m
        for p in polys
    )
    assert len(polys) > 10 and area == pytest.approx(poses.road.sum() * grid.cell_m**2, rel=1e-6)
    import sumo

    # with SUMO_HOME set, SUMO validates both files against its own XML schemas
    env = {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}
    cmd = [sumo_binary("sumo"), "-c", str(cfg), "--xml-validation", "always", "--no-step-log", "true"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    assert "error" not in done.stderr.lower() and "warning" not in done.stderr.lower(), done.stderr
    add.write_text(add.read_text().replace('fill="1"', 'fill="1" thickness="2"', 1))  # not a poly attribute
    bad = subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode != 0 and "thickness" in bad.stderr  # the check would catch a malformed file


@pytest.mark.sumo
def test_sumo_gui_command(tmp_path, capsys):
    from lavqa_sumo.sumo_gui import main

    assert main(["--scenario", "merge", "--time-s", "999", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--time-s" in err[0]
    assert main(["--scenario", "nowhere", "--time-s", "1", "--out", str(tmp_path)]) == 2
    assert main(["--scenario", "merge", "--method", "fast", "--time-s", "1", "--out", str(tmp_path)]) == 2
    assert not list(tmp_path.iterdir())  # nothing written on bad input
    capsys.readouterr()
    assert (
        main(
            [
                "--scenario",
                "left_turn",
                "--method",
                "lavqa",
                "--time-s",
                "3.0",
                "--latency-s",
                "0.3",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    cfg = tmp_path / "left_turn_lavqa_t3.00s_tau0.3s.sumocfg"
    assert cfg.is_file() and "method lavqa" in cfg.read_text()


@pytest.mark.sumo
def test_the_sweep_writes_the_figures_and_detection_delays(tmp_path):
    from lavqa_sumo.sweep import main

    out = tmp_path / "out"
    assert (
        main(
            [
                "--scenario",
                "right_turn",
                "--latency-ms",
                "300",
                "--trials",
                "2",
                "--methods",
                "proceed",
                "lavqa",
                "--workers",
                "1",
                "--out",
                str(out),
                "--quiet",
                "--save-questions",
                "--gif",
            ]
        )
        == 0
    )
    for name in ("licom_across_latencies.png", "perceived_collision_probability.png", "collision_rate_vs_latency.png"):
        assert (out / name).stat().st_size > 10_000
    d = pd.read_csv(out / "detection_delays.csv")
    assert len(d) == 2 * 5 and set(d.method) == {"baseline", "lavqa"}
    base = d[d.method == "baseline"].set_index("latency_ms")
    seen = base[~base.missed_rise]
    # the latency-agnostic view is the tracker's own curve shifted by tau
    assert np.allclose(seen.rise_s - base.loc[0.0, "rise_s"], seen.index / 1000.0, atol=0.011)
    assert len(list((out / "sumo_gui").glob("*.sumocfg"))) == 1
    assert list((out / "questions" / "right_turn").glob("lavqa_300ms_trial*/q*.png"))
    from PIL import Image

    with Image.open(out / "licom_right_turn.gif") as gif:
        assert gif.n_frames > 10  # the last seconds of the trial, a frame every 0.1 s
