"""The study's figures, at the edge: LICOM maps, perceived-risk curves, question images, animations.

Each figure is drawn from one *representative trial* per scenario: the first trial (lowest index) in
which the ego collides when it proceeds without an operator (so there is a danger to see), rerun with
tracking and LICP recorded every step (:func:`study_trial`). Trials are deterministic in their seed, so
the rerun is the trial of ``trials.csv``.

* :func:`plot_licom_grid` -> ``licom_across_latencies.png`` (the paper's Figure "LICOM Across Driving
  Scenarios and Latency Levels"): rows are scenarios, columns latencies 0.5 to 2.5 s, at the moment
  3 s before that trial's collision; each panel the map over the network's lanes (sumolib), red
  unsafe, green safe, with the ego's and the obstacle's footprints, the ego's planned path, and where
  the ego will be at ``t + tau`` (hollow).
* :func:`plot_perceived` -> ``perceived_collision_probability.png`` (Figure "Perceived Collision
  Probability Across Scenarios and Latencies") and :func:`detection_table` -> ``detection_delays.csv``
  (definitions in :mod:`lavqa_sumo.perceived`).
* :func:`question_image`: the bird's-eye view a remote operator is shown with a question.
* :func:`write_animation`: a GIF of a trial with its LICOM evolving.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import rectangle_corners
from .licom import GridSpec, LICOM, lane_poses, latency_induced_collision_map
from .licp import LICPSpec, TrackedObstacle
from .network import lane_shapes, load_road_graph
from .perceived import detection_times, ground_truth_risk, perceived_baseline, perceived_lavqa

__all__ = ["LICOM_LATENCIES_S", "PERCEIVED_LATENCIES_MS", "StudyTrial", "representative_trial", "study_trial", "tracked_trial",
           "tracked_at", "map_at", "plot_licom_grid", "plot_perceived", "detection_table", "question_image",
           "write_animation", "write_study_figures", "save_question_images", "CMAP"]

LICOM_LATENCIES_S = (0.5, 1.0, 1.5, 2.0, 2.5)
"""The columns of the LICOM figure (the paper's)."""
PERCEIVED_LATENCIES_MS = (0, 100, 200, 300, 400)
"""The perceived-risk curves (the paper's)."""
MOMENT_BEFORE_COLLISION_S = 3.0
"""The LICOM figure shows the scene this long before the representative trial's collision."""
CMAP = "RdYlGn_r"
"""Green (0, safe) to red (1, unsafe)."""


@dataclass
class StudyTrial:
    scenario: object
    trial: int
    seed: int
    result: object
    """The :class:`~lavqa_sumo.trial.TrialResult`, with the estimate and LICP(t, tau) per step."""
    taus_s: tuple
    horizon_steps: int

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


def tracked_trial(simulator, scenario, trial: int, seed: int, method: str = "proceed", latency_ms: float = 0.0,
                  operator=None) -> StudyTrial:
    """Rerun a trial with the EKF's estimate recorded every step (no LICP): enough for maps."""
    from .trial import run_trial

    r = run_trial(simulator, scenario, method=method, latency_ms=latency_ms, trial=trial, seed=seed, track=True,
                  operator=operator)
    return StudyTrial(scenario, trial, seed, r, (), 0)


def study_trial(simulator, scenario, trial: int, seed: int, operator) -> StudyTrial:
    """Rerun a trial with ``proceed``, the EKF and LICP(t, tau) for tau = 0..0.4 s recorded every step
    (over the operator's horizon)."""
    from .trial import run_trial

    h = max(1, int(round(operator.horizon_s / 0.01)))
    taus = tuple(ms / 1000.0 for ms in PERCEIVED_LATENCIES_MS)
    r = run_trial(simulator, scenario, method="proceed", latency_ms=0.0, trial=trial, seed=seed, track=True,
                  risk_taus_s=taus, licp_spec=LICPSpec(horizon_steps=h, step_s=0.01))
    return StudyTrial(scenario, trial, seed, r, taus, h)


def tracked_at(st: StudyTrial, k: int) -> list[TrackedObstacle]:
    """The scene state at step ``k``: the tracked obstacle (none before it is seen)."""
    est = st.result.estimate
    if est is None or np.isnan(est[k, 0]):
        return []
    graph = load_road_graph(st.scenario.network)
    lane = graph.match(*est[k, :3])
    ot = st.scenario.obstacle_type
    return [TrackedObstacle(est[k].copy(), st.result.estimate_cov[k].copy(), (ot.length_m, ot.width_m),
                            graph.paths(lane) if lane else ())]


def _ego_size(scenario):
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
    nx, ny = (int(min(max(FIGURE_CELLS, math.ceil((float(span) + 2 * _FIGURE_MARGIN_M) / cell_m)), 400))
              for span in hi - lo)
    return GridSpec.centred(round(cx / cell_m) * cell_m, round(cy / cell_m) * cell_m, cell_m, nx + nx % 2,
                            ny + ny % 2)


def map_at(st: StudyTrial, k: int, tau_s: float, grid: GridSpec | None = None, poses=None) -> LICOM:
    """The LICOM of step ``k`` for latency ``tau_s``."""
    grid = grid or grid_for(st, k)
    poses = poses or lane_poses(lane_shapes(st.scenario.network, st.scenario.ego_type.vclass), grid)
    return latency_induced_collision_map(tracked_at(st, k), tau_s, poses, _ego_size(st.scenario),
                                         prediction=st.scenario.spec.prediction)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_scene(ax, st: StudyTrial, k: int, m: LICOM, *, tau_s: float, lanes=None, title: str | None = None):
    """One bird's-eye panel: lanes, the map, footprints, the planned path and the ego at t + tau."""
    from matplotlib.patches import Polygon
    from shapely.geometry import LineString

    sc = st.scenario
    lanes = lanes if lanes is not None else lane_shapes(sc.network, sc.ego_type.vclass)
    for shape, width in lanes:
        poly = LineString(shape).buffer(0.5 * width, cap_style="flat")
        if poly.geom_type == "Polygon" and not poly.is_empty:
            ax.add_patch(Polygon(np.asarray(poly.exterior.coords), closed=True, fc="#d9d9d9", ec="none", zorder=0))
    ax.imshow(m.values, origin="lower", extent=m.grid.extent, cmap=CMAP, vmin=0.0, vmax=1.0, alpha=0.85,
              interpolation="nearest", zorder=1)
    ref = st.result.reference
    ego = st.result.ego_pose[k]
    d = np.hypot(ref.pose[:, 0] - ego[0], ref.pose[:, 1] - ego[1])
    i0 = int(np.argmin(d))  # the ego's place on its reference
    ahead = ref.pose[i0:]
    ax.plot(ahead[:, 0], ahead[:, 1], ls="--", color="#1f3a93", lw=1.0, zorder=3, label="ego's planned path")
    ego_size = _ego_size(sc)
    ax.add_patch(Polygon(rectangle_corners(ego, ego_size), closed=True, fc="#1f3a93", ec="k", lw=0.6, zorder=4))
    # where the ego will be when an answer given now takes effect (if it carries on)
    k_tau = min(i0 + int(round(tau_s / ref.step_s)), ref.n_steps - 1)
    ax.add_patch(Polygon(rectangle_corners(ref.pose[k_tau], ego_size), closed=True, fc="none", ec="#1f3a93", lw=1.0,
                         ls="-", zorder=4))
    obs = st.result.obstacle_pose[k]
    if not np.isnan(obs[0]):
        ot = sc.obstacle_type
        ax.add_patch(Polygon(rectangle_corners(obs, (ot.length_m, ot.width_m)), closed=True, fc="k", ec="k",
                             zorder=4))
    ax.set_xlim(m.grid.extent[0], m.grid.extent[1])
    ax.set_ylim(m.grid.extent[2], m.grid.extent[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


def moment_step(st: StudyTrial) -> int:
    """The step the LICOM figure shows: 3 s before the collision (or mid-trial), after the obstacle is seen."""
    k_hit = st.collision_step
    k = (k_hit if k_hit is not None else len(st.result.ego_pose) // 2) - int(round(MOMENT_BEFORE_COLLISION_S / 0.01))
    seen = np.flatnonzero(~np.isnan(st.result.estimate[:, 0]))
    first = int(seen[0]) + 10 if seen.size else 0
    return int(min(max(k, first), len(st.result.ego_pose) - 1))


def plot_licom_grid(studies: list[StudyTrial], path: Path, latencies_s=LICOM_LATENCIES_S) -> dict:
    """``licom_across_latencies.png``; returns {scenario: (step, {tau: LICOM})} for reuse."""
    plt = _plt()
    rows, cols = len(studies), len(latencies_s)
    fig, axes = plt.subplots(rows, cols, figsize=(2.5 * cols + 1.0, 2.5 * rows + 0.5), squeeze=False,
                             layout="constrained")
    maps = {}
    image = None
    for r, st in enumerate(studies):
        k = moment_step(st)
        grid = grid_for(st, k)
        lanes = lane_shapes(st.scenario.network, st.scenario.ego_type.vclass)
        poses = lane_poses(lanes, grid)
        maps[st.scenario.name] = (k, {})
        for c, tau in enumerate(latencies_s):
            m = map_at(st, k, tau, grid, poses)
            maps[st.scenario.name][1][tau] = m
            _draw_scene(axes[r, c], st, k, m, tau_s=tau, lanes=lanes,
                        title=f"tau = {tau:g} s" if r == 0 else None)
            image = axes[r, c].images[-1]
        axes[r, 0].set_ylabel(f"{st.scenario.name}\ntrial {st.trial}, t = {k * 0.01:.2f} s", fontsize=9)
    fig.suptitle("LICOM: collision probability if the ego is in a cell when the answer takes effect (t + tau)",
                 fontsize=10)
    if image is not None:
        cb = fig.colorbar(image, ax=axes, shrink=0.6, pad=0.01)
        cb.set_label("LICOM (max LICP over the cell's lane headings)", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return maps


def _curves(st: StudyTrial):
    """(t_s, GT, {tau_ms: baseline curve}, {tau_ms: lavqa curve}) of a study trial."""
    r, sc = st.result, st.scenario
    p = sc.spec.perception
    ot = sc.obstacle_type
    gt = ground_truth_risk(r.ego_pose, _ego_size(sc), r.obstacle_pose, (ot.length_m, ot.width_m),
                           p.position_sd_m, p.heading_sd_rad, st.horizon_steps)
    now = r.licp[:, 0]
    base, lav = {}, {}
    for j, ms in enumerate(PERCEIVED_LATENCIES_MS):
        steps = int(round(ms / 10.0))
        base[ms] = perceived_baseline(now, steps)
        lav[ms] = perceived_lavqa(r.licp[:, j], steps)
    return np.arange(len(gt)) * 0.01, gt, base, lav


def detection_table(studies: list[StudyTrial], rise: float, lam: float):
    """Rows of ``detection_delays.csv``: per scenario, method and latency, the times the perceived risk
    first reaches ``rise`` and ``lam`` before the collision, and their delays behind the ground truth."""
    rows = []
    for st in studies:
        t, gt, base, lav = _curves(st)
        k_hit = st.collision_step
        gt_rise, gt_cross = detection_times(gt, 0.01, (rise, lam), k_hit)
        for method, curves in (("baseline", base), ("lavqa", lav)):
            for ms, curve in curves.items():
                t_rise, t_cross = detection_times(curve, 0.01, (rise, lam), k_hit)
                rows.append({
                    "scenario": st.scenario.name, "trial": st.trial, "method": method, "latency_ms": float(ms),
                    "collision_time_s": k_hit * 0.01 if k_hit is not None else math.nan,
                    "gt_rise_s": round(gt_rise, 2), "gt_cross_s": round(gt_cross, 2), "rise_s": round(t_rise, 2),
                    "cross_s": round(t_cross, 2),
                    "rise_delay_s": round(t_rise - gt_rise, 2), "cross_delay_s": round(t_cross - gt_cross, 2),
                    "missed_rise": math.isnan(t_rise), "missed_cross": math.isnan(t_cross)})
    return rows


def plot_perceived(studies: list[StudyTrial], path: Path, lam: float) -> None:
    """``perceived_collision_probability.png``: ground truth and the latency-agnostic operator's perceived
    risk at 0-400 ms, one panel per scenario, lambda dashed."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(studies), figsize=(4.4 * len(studies), 3.4), squeeze=False, sharey=True)
    cmap = plt.get_cmap("viridis")
    for ax, st in zip(axes[0], studies):
        t, gt, base, _ = _curves(st)
        k_hit = st.collision_step
        t_hit = k_hit * 0.01 if k_hit is not None else t[-1]
        for i, (ms, curve) in enumerate(base.items()):
            ax.plot(t, curve, color=cmap(i / max(1, len(base) - 1)), lw=1.2, label=f"perceived, {ms} ms")
        ax.plot(t, gt, color="k", lw=2.0, label="ground truth")
        ax.axhline(lam, color="r", ls="--", lw=1.0, label=f"lambda = {lam:g}")
        if k_hit is not None:
            ax.axvline(t_hit, color="0.4", ls=":", lw=1.0, label="collision")
        ax.set_xlim(max(0.0, t_hit - 1.5), t_hit + 0.3)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("time of the moment judged [s]")
        ax.set_title(f"{st.scenario.name} (trial {st.trial})", fontsize=10)
    axes[0, 0].set_ylabel("collision probability over the horizon")
    axes[0, -1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def question_image(st: StudyTrial, k: int, tau_s: float, question: str, options, answer: str | None,
                   path: Path, poses=None) -> None:
    """The operator's view of a question asked at step ``k``: the bird's-eye view with the LICOM for
    ``tau_s``, the question and its answer options (and the answer given)."""
    plt = _plt()
    grid = grid_for(st, k)
    m = map_at(st, k, tau_s, grid, poses)
    fig, ax = plt.subplots(figsize=(5.2, 6.0))
    _draw_scene(ax, st, k, m, tau_s=tau_s)
    text = f"{question}\noptions: {' / '.join(options)}"
    if answer is not None:
        text += f"\nanswer: {answer}"
    ax.set_title(f"t = {k * 0.01:.2f} s, LICOM for tau = {tau_s * 1000:.0f} ms", fontsize=9)
    fig.text(0.02, 0.02, text, fontsize=9, va="bottom", wrap=True)
    fig.subplots_adjust(bottom=0.16, top=0.94)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_animation(st: StudyTrial, tau_s: float, path: Path, every_s: float = 0.1, fps: int = 10) -> int:
    """A GIF of the trial's last seconds with its LICOM for ``tau_s`` evolving; returns the frame count."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    k_end = st.collision_step if st.collision_step is not None else len(st.result.ego_pose) - 1
    seen = np.flatnonzero(~np.isnan(st.result.estimate[:, 0]))
    k0 = max(int(seen[0]) + 10 if seen.size else 0, k_end - 400)
    frames = list(range(k0, k_end + 1, max(1, int(round(every_s / 0.01)))))
    grid = grid_for(st, frames)
    lanes = lane_shapes(st.scenario.network, st.scenario.ego_type.vclass)
    poses = lane_poses(lanes, grid)
    fig, ax = plt.subplots(figsize=(4.8, 4.8))

    def draw(k):
        ax.clear()
        _draw_scene(ax, st, k, map_at(st, k, tau_s, grid, poses), tau_s=tau_s, lanes=lanes,
                    title=f"{st.scenario.name}: t = {k * 0.01:.1f} s, tau = {tau_s:g} s")
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return len(frames)


def write_study_figures(out: Path, scenarios, trials, base_seed: int, operator, simulator=None,
                        gif: bool = False) -> list[Path]:
    """The study's figures into ``out``: the LICOM figure, the perceived-risk figure,
    ``detection_delays.csv``, a sumo-gui export of each scenario's map at tau = 1 s (``sumo_gui/``), and
    with ``gif`` an animation per scenario. Returns the paths written."""
    import pandas as pd

    from .sumo_gui import write_sumo_gui
    from .trial import trial_seed

    if simulator is None:
        from .sumo_backend import SumoSimulator

        simulator = SumoSimulator()
    studies = []
    for sc in scenarios:
        i = representative_trial(trials, sc.name)
        studies.append(study_trial(simulator, sc, i, trial_seed(base_seed, sc.name, i), operator))
    written = []
    png = out / "licom_across_latencies.png"
    maps = plot_licom_grid(studies, _tmp(png))
    written.append(_commit(png))
    png = out / "perceived_collision_probability.png"
    plot_perceived(studies, _tmp(png), operator.risk_threshold)
    written.append(_commit(png))
    csv = out / "detection_delays.csv"
    table = pd.DataFrame(detection_table(studies, operator.rise_threshold, operator.risk_threshold))
    _tmp(csv).write_text(table.to_csv(index=False), encoding="utf-8")
    written.append(_commit(csv))
    for st in studies:
        k, by_tau = maps[st.scenario.name]
        tau = 1.0 if 1.0 in by_tau else next(iter(by_tau))
        note = (f"{st.scenario.name}, trial {st.trial} (seed {st.seed}), t = {k * 0.01:.2f} s, tau = {tau:g} s; "
                f"python -m lavqa_sumo.sumo_gui with scenario {st.scenario.name}, trial {st.trial}, seed {base_seed}, "
                f"time_s {k * 0.01:.2f}, latency_s {tau:g} writes the same")
        written.extend(write_sumo_gui(by_tau[tau], st.scenario.network, out / "sumo_gui",
                                      f"{st.scenario.name}_trial{st.trial}_t{k * 0.01:.2f}s_tau{tau:g}s", note))
        if gif:
            path = out / f"licom_{st.scenario.name}.gif"
            write_animation(st, 1.0, _tmp(path))
            written.append(_commit(path))
    return written


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.stem}.tmp{os.getpid()}{path.suffix}")


def _commit(path: Path) -> Path:
    """Move the temporary file of ``path`` into place (atomic: a reader never sees half a figure)."""
    os.replace(_tmp(path), path)
    return path


MAX_QUESTION_IMAGES = 40
"""At most this many question images per trial (the first ones)."""


def save_question_images(out: Path, scenarios, trials, base_seed: int, operator, methods, latencies_ms,
                         simulator=None) -> list[Path]:
    """``questions/<scenario>/<method>_<latency>ms_trial<k>/q<id>.png``: for the representative trial of
    each scenario, every question each operator method asked (up to :data:`MAX_QUESTION_IMAGES`), as
    the operator saw it: the LICOM for the latency that method perceives (baseline and zero-latency: 0;
    LAVQA: tau), the question, its options and the answer."""
    import json

    from .methods import OPERATOR_METHODS
    from .trial import trial_seed

    if simulator is None:
        from .sumo_backend import SumoSimulator

        simulator = SumoSimulator()
    written = []
    for sc in scenarios:
        i = representative_trial(trials, sc.name)
        seed = trial_seed(base_seed, sc.name, i)
        for method in (m for m in methods if m in OPERATOR_METHODS):
            for lat in (latencies_ms if method != "zero_latency" else latencies_ms[:1]):
                st = tracked_trial(simulator, sc, i, seed, method, lat, operator)
                tau = lat / 1000.0 if method == "lavqa" else 0.0
                folder = out / "questions" / sc.name / f"{method}_{lat:g}ms_trial{i}"
                folder.mkdir(parents=True, exist_ok=True)
                for q in json.loads(st.result.row["question_log"])[:MAX_QUESTION_IMAGES]:
                    k = int(round(q["asked_s"] / 0.01))
                    path = folder / f"q{q['id']:03d}_t{q['asked_s']:.2f}s.png"
                    question_image(st, k, tau, q["text"], q["options"], f"{q['answer']} ({q['status']})",
                                   _tmp(path))
                    written.append(_commit(path))
    return written
