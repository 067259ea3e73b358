"""The study's analyses of single trials: the representative trial, reruns with the EKF and LICP
recorded, the scene at a step, LICOM maps of it, perceived-risk curves and detection delays.

What the figures (:mod:`lavqa_sumo.study.figures`), the sumo-gui export and the benchmarks draw on;
the definitions of the curves are in :mod:`lavqa_sumo.risk.perceived`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.risk.licom import LICOM, GridSpec, lane_poses, latency_induced_collision_map
from lavqa_sumo.risk.licp import LICPSpec, TrackedObstacle
from lavqa_sumo.risk.perceived import detection_times, ground_truth_risk, perceived_baseline, perceived_lavqa
from lavqa_sumo.scenario.schema import Scenario
from lavqa_sumo.sim.boundary import STEP_S
from lavqa_sumo.sim.network import lane_shapes, load_road_graph
from lavqa_sumo.study.trial import TrialConfig, TrialResult, run_trial

__all__ = [
    "LICOM_LATENCIES_S",
    "PERCEIVED_LATENCIES_MS",
    "StudyTrial",
    "representative_trial",
    "study_trial",
    "tracked_trial",
    "tracked_at",
    "others_at",
    "footprints_at",
    "grid_for",
    "map_at",
    "moment_step",
    "perceived_curves",
    "detection_table",
    "ego_size",
]

LICOM_LATENCIES_S = (0.5, 1.0, 1.5, 2.0, 2.5)
"""The columns of the LICOM figure (the paper's)."""
PERCEIVED_LATENCIES_MS = (0, 100, 200, 300, 400)
"""The perceived-risk curves (the paper's)."""
MOMENT_BEFORE_COLLISION_S = 3.0
"""The LICOM figure shows the scene this long before the representative trial's collision."""


@dataclass
class StudyTrial:
    scenario: Scenario
    trial: int
    seed: int
    result: TrialResult
    """The :class:`~lavqa_sumo.study.trial.TrialResult`, with the estimate and LICP(t, tau) per step."""
    taus_s: tuple
    horizon_steps: int

    @property
    def step_s(self) -> float:
        """The trial's simulation step [s] (from its reference)."""
        return self.result.reference.step_s

    @property
    def collision_step(self) -> int | None:
        hit = np.flatnonzero(self.result.overlap)
        return int(hit[0]) if hit.size else None


def representative_trial(trials, scenario_name: str) -> int:
    """The first trial of ``scenario_name`` whose ``proceed`` row collided (else the first trial)."""
    g = trials[(trials["scenario"] == scenario_name) & (trials["method"] == "proceed")]
    hit = g[g["collided"].astype(bool)]
    if len(hit):
        return int(hit["trial"].min())
    g = trials[trials["scenario"] == scenario_name]
    return int(g["trial"].min()) if len(g) else 0


def tracked_trial(
    simulator, scenario, trial: int, seed: int, method: str = "proceed", latency_ms: float = 0.0, operator=None
) -> StudyTrial:
    """Rerun a trial with the EKF's estimate recorded every step (no LICP): enough for maps."""
    r = run_trial(
        simulator,
        scenario,
        TrialConfig(
            method=method,
            latency_ms=latency_ms,
            trial=trial,
            seed=seed,
            track=True,
            operator=operator or OperatorSpec(),
            record_others=True,
        ),
    )
    return StudyTrial(scenario, trial, seed, r, (), 0)


def study_trial(simulator, scenario, trial: int, seed: int, operator) -> StudyTrial:
    """Rerun a trial with ``proceed``, the EKF and LICP(t, tau) for tau = 0..0.4 s recorded every step
    (over the operator's horizon)."""
    h = max(1, int(round(operator.horizon_s / STEP_S)))
    taus = tuple(ms / 1000.0 for ms in PERCEIVED_LATENCIES_MS)
    r = run_trial(
        simulator,
        scenario,
        TrialConfig(
            method="proceed",
            latency_ms=0.0,
            trial=trial,
            seed=seed,
            track=True,
            risk_taus_s=taus,
            licp_spec=LICPSpec(horizon_steps=h, step_s=STEP_S),
            record_others=True,
        ),
    )
    return StudyTrial(scenario, trial, seed, r, taus, h)


def tracked_at(st: StudyTrial, k: int) -> list[TrackedObstacle]:
    """The scene state at step ``k``: the tracked obstacle (none before it is seen) and every other road
    user tracked then (pedestrians predicted at constant velocity, as in the trial)."""
    graph = load_road_graph(st.scenario.network)
    out = []
    est = st.result.estimate
    if est is not None and not np.isnan(est[k, 0]):
        lane = graph.match(*est[k, :3])
        ot = st.scenario.obstacle_type
        out.append(
            TrackedObstacle(
                est[k].copy(),
                st.result.series("estimate_cov")[k].copy(),
                (ot.length_m, ot.width_m),
                graph.paths(lane) if lane else (),
            )
        )
    tracks = (u.tracked(graph) for u in others_at(st, k))
    return out + [t for t in tracks if t is not None]


def others_at(st: StudyTrial, k: int) -> tuple:
    """Every other road user at step ``k`` (:class:`~lavqa_sumo.study.trial.SeenUser`), if recorded."""
    others = st.result.others
    return others[k] if others is not None and k < len(others) else ()


USER_RGB = {"ego": "0,110,255", "obstacle": "220,30,30", "pedestrian": "194,24,91", "bicycle": "239,143,0"}
"""Colours of the road users in the sumo-gui export (any other class: grey)."""


def footprints_at(st: StudyTrial, k: int) -> list[tuple]:
    """``(id, "r,g,b", corners (4, 2))`` of every road user at step ``k``: the ego, the obstacle (when in
    the network) and everyone else recorded, with their true footprints (for the sumo-gui export)."""
    from lavqa_sumo.risk.geometry import rectangle_corners

    sc = st.scenario
    out = [("ego", USER_RGB["ego"], rectangle_corners(st.result.ego_pose[k], ego_size(sc)))]
    obs = st.result.obstacle_pose[k]
    if not np.isnan(obs[0]):
        ot = sc.obstacle_type
        out.append(("obstacle", USER_RGB["obstacle"], rectangle_corners(obs, (ot.length_m, ot.width_m))))
    for u in others_at(st, k):
        out.append(
            (u.user_id, USER_RGB.get(u.vclass, "120,120,120"), rectangle_corners(np.asarray(u.pose, float), u.size))
        )
    return out


def ego_size(scenario):
    return (scenario.ego_type.length_m, scenario.ego_type.width_m)


FIGURE_CELLS = 120
"""Figures show at least 120 x 120 cells of 0.5 m (60 m), more in a direction where the ego and the
obstacle are farther apart (up to 400 cells, 200 m), so both stay in view."""
_FIGURE_MARGIN_M = 12.0


def grid_for(st: StudyTrial, k, cell_m: float = 0.5) -> GridSpec:
    """A grid that shows the ego and the obstacle at step ``k`` (or at each of the steps ``k``) with a
    margin, at least :data:`FIGURE_CELLS` cells each way (cells rounded to the cell size)."""
    ks = np.atleast_1d(np.asarray(k, dtype=int))
    pts = np.concatenate([st.result.ego_pose[ks, :2], st.result.obstacle_pose[ks, :2]])
    pts = pts[~np.isnan(pts[:, 0])]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cx, cy = 0.5 * (lo + hi)
    nx, ny = (
        int(min(max(FIGURE_CELLS, math.ceil((float(span) + 2 * _FIGURE_MARGIN_M) / cell_m)), 400)) for span in hi - lo
    )
    return GridSpec.centred(round(cx / cell_m) * cell_m, round(cy / cell_m) * cell_m, cell_m, nx + nx % 2, ny + ny % 2)


def map_at(st: StudyTrial, k: int, tau_s: float, grid: GridSpec | None = None, poses=None) -> LICOM:
    """The LICOM of step ``k`` for latency ``tau_s``."""
    grid = grid or grid_for(st, k)
    poses = poses or lane_poses(lane_shapes(st.scenario.network, st.scenario.ego_type.vclass), grid)
    return latency_induced_collision_map(
        tracked_at(st, k), tau_s, poses, ego_size(st.scenario), prediction=st.scenario.spec.prediction
    )


def moment_step(st: StudyTrial) -> int:
    """The step the LICOM figure shows: 3 s before the collision (or mid-trial), after the obstacle is seen."""
    k_hit = st.collision_step
    k = (k_hit if k_hit is not None else len(st.result.ego_pose) // 2) - int(
        round(MOMENT_BEFORE_COLLISION_S / st.step_s)
    )
    seen = np.flatnonzero(~np.isnan(st.result.series("estimate")[:, 0]))
    first = int(seen[0]) + 10 if seen.size else 0
    return int(min(max(k, first), len(st.result.ego_pose) - 1))


def ground_truth_of(st: StudyTrial, horizon_steps: int) -> np.ndarray:
    """``GT(t)`` of a study trial over ``horizon_steps`` (:func:`lavqa_sumo.risk.perceived.ground_truth_risk`
    of its true poses, with the scenario's perception noise)."""
    r, sc = st.result, st.scenario
    p, ot = sc.spec.perception, sc.obstacle_type
    return ground_truth_risk(
        r.ego_pose, ego_size(sc), r.obstacle_pose, (ot.length_m, ot.width_m), p.position_sd_m, p.heading_sd_rad,
        horizon_steps,
    )  # fmt: skip


def perceived_curves(st: StudyTrial):
    """(t_s, GT, {tau_ms: baseline curve}, {tau_ms: lavqa curve}) of a study trial."""
    r = st.result
    gt = ground_truth_of(st, st.horizon_steps)
    licp = r.series("licp")
    now = licp[:, 0]
    base, lav = {}, {}
    for j, ms in enumerate(PERCEIVED_LATENCIES_MS):
        steps = int(round(ms / 1000.0 / st.step_s))
        base[ms] = perceived_baseline(now, steps)
        lav[ms] = perceived_lavqa(licp[:, j], steps)
    return np.arange(len(gt)) * st.step_s, gt, base, lav


def detection_table(studies: list[StudyTrial], rise: float, lam: float):
    """Rows of ``detection_delays.csv``: per scenario, method and latency, the times the perceived risk
    first reaches ``rise`` and ``lam`` before the collision, and their delays behind the ground truth."""
    rows = []
    for st in studies:
        t, gt, base, lav = perceived_curves(st)
        k_hit = st.collision_step
        gt_rise, gt_cross = detection_times(gt, st.step_s, (rise, lam), k_hit)
        for method, curves in (("baseline", base), ("lavqa", lav)):
            for ms, curve in curves.items():
                t_rise, t_cross = detection_times(curve, st.step_s, (rise, lam), k_hit)
                rows.append(
                    {
                        "scenario": st.scenario.name,
                        "trial": st.trial,
                        "method": method,
                        "latency_ms": float(ms),
                        "collision_time_s": k_hit * st.step_s if k_hit is not None else math.nan,
                        "gt_rise_s": round(gt_rise, 2),
                        "gt_cross_s": round(gt_cross, 2),
                        "rise_s": round(t_rise, 2),
                        "cross_s": round(t_cross, 2),
                        "rise_delay_s": round(t_rise - gt_rise, 2),
                        "cross_delay_s": round(t_cross - gt_cross, 2),
                        "missed_rise": math.isnan(t_rise),
                        "missed_cross": math.isnan(t_cross),
                    }
                )
    return rows
