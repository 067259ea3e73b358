"""The study's figures, at the edge: LICOM maps, perceived-risk curves, question images, animations.

Each figure is drawn from one *representative trial* per scenario: the first trial (lowest index) in
which the ego collides when it proceeds without an operator (so there is a danger to see), rerun with
tracking and LICP recorded every step (:func:`study_trial`). Trials are deterministic in their seed, so
the rerun is the trial of ``trials.csv``.

* :func:`plot_licom_grid` -> ``licom_across_latencies.png`` (the paper's Figure "LICOM Across Driving
  Scenarios and Latency Levels"): rows are scenarios, columns latencies 0.5 to 2.5 s, at the moment
  3 s before that trial's collision; each panel the map over the network's lanes (sumolib), red
  unsafe, green safe, with the ego's and the obstacle's footprints, every other road user's (grey
  vehicles, orange bicycles, magenta pedestrians; hollow out of sensor range), the ego's planned path,
  and where the ego will be at ``t + tau`` (hollow). The map combines every tracked road user.
* :func:`plot_perceived` -> ``perceived_collision_probability.png`` (Figure "Perceived Collision
  Probability Across Scenarios and Latencies") and :func:`detection_table` -> ``detection_delays.csv``
  (definitions in :mod:`lavqa_sumo.perceived`).
* :func:`question_image`: the bird's-eye view a remote operator is shown with a question.
* :func:`write_animation`: a GIF of a trial with its LICOM evolving.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lavqa_sumo.core.files import atomic_path, atomic_write_text
from lavqa_sumo.decision.methods import operator_methods
from lavqa_sumo.risk.geometry import rectangle_corners
from lavqa_sumo.risk.licom import LICOM, lane_poses
from lavqa_sumo.sim.gui_export import CMAP, write_sumo_gui
from lavqa_sumo.sim.network import lane_shapes
from lavqa_sumo.sim.sumo import process_simulator
from lavqa_sumo.study.analysis import (
    LICOM_LATENCIES_S,
    USER_RGB,
    StudyTrial,
    detection_table,
    ego_size,
    footprints_at,
    grid_for,
    map_at,
    moment_step,
    others_at,
    perceived_curves,
    representative_trial,
    study_trial,
    tracked_trial,
)
from lavqa_sumo.study.tables import csv_text
from lavqa_sumo.study.trial import trial_seed

__all__ = [
    "plot_licom_grid",
    "plot_perceived",
    "question_image",
    "write_animation",
    "write_study_figures",
    "save_question_images",
]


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
    ax.imshow(
        m.values,
        origin="lower",
        extent=m.grid.extent,
        cmap=CMAP,
        vmin=0.0,
        vmax=1.0,
        alpha=0.85,
        interpolation="nearest",
        zorder=1,
    )
    ref = st.result.reference
    ego = st.result.ego_pose[k]
    d = np.hypot(ref.pose[:, 0] - ego[0], ref.pose[:, 1] - ego[1])
    i0 = int(np.argmin(d))  # the ego's place on its reference
    ahead = ref.pose[i0:]
    ax.plot(ahead[:, 0], ahead[:, 1], ls="--", color="#1f3a93", lw=1.0, zorder=3, label="ego's planned path")
    size = ego_size(sc)
    ax.add_patch(Polygon(rectangle_corners(ego, size), closed=True, fc="#1f3a93", ec="k", lw=0.6, zorder=4))
    # where the ego will be when an answer given now takes effect (if it carries on)
    k_tau = min(i0 + int(round(tau_s / ref.step_s)), ref.n_steps - 1)
    ax.add_patch(
        Polygon(
            rectangle_corners(ref.pose[k_tau], size), closed=True, fc="none", ec="#1f3a93", lw=1.0, ls="-", zorder=4
        )
    )
    obs = st.result.obstacle_pose[k]
    if not np.isnan(obs[0]):
        ot = sc.obstacle_type
        ax.add_patch(Polygon(rectangle_corners(obs, (ot.length_m, ot.width_m)), closed=True, fc="k", ec="k", zorder=4))
    _draw_others(ax, others_at(st, k))
    ax.set_xlim(m.grid.extent[0], m.grid.extent[1])
    ax.set_ylim(m.grid.extent[2], m.grid.extent[3])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=9)


USER_COLOURS = {c: "#{:02x}{:02x}{:02x}".format(*map(int, USER_RGB[c].split(","))) for c in ("pedestrian", "bicycle")}
"""Face colours of the other road users in the figures (any other class: grey); hollow where the
operator's sensor does not see them (out of ``perception.range_m``)."""
_USER_MIN_SIZE_M = 0.8  # a pedestrian's 0.25 x 0.6 m is drawn at least this big, to stay visible


def _draw_others(ax, users) -> None:
    """Every other road user's true footprint: background vehicles grey, bicycles orange, pedestrians
    magenta; hollow if untracked."""
    from matplotlib.patches import Polygon

    for u in users:
        colour = USER_COLOURS.get(u.vclass, "#6d6d6d")
        size = (max(u.size[0], _USER_MIN_SIZE_M), max(u.size[1], _USER_MIN_SIZE_M))
        seen = u.estimate is not None
        ax.add_patch(
            Polygon(
                rectangle_corners(np.asarray(u.pose, dtype=float), size),
                closed=True,
                fc=colour if seen else "none",
                ec=colour,
                lw=0.6,
                zorder=4,
            )
        )


def plot_licom_grid(studies: list[StudyTrial], path: Path, latencies_s=LICOM_LATENCIES_S) -> dict:
    """``licom_across_latencies.png``; returns {scenario: (step, {tau: LICOM})} for reuse."""
    plt = _plt()
    rows, cols = len(studies), len(latencies_s)
    fig, axes = plt.subplots(
        rows, cols, figsize=(2.5 * cols + 1.0, 2.5 * rows + 0.5), squeeze=False, layout="constrained"
    )
    maps: dict = {}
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
            _draw_scene(axes[r, c], st, k, m, tau_s=tau, lanes=lanes, title=f"tau = {tau:g} s" if r == 0 else None)
            image = axes[r, c].images[-1]
        axes[r, 0].set_ylabel(f"{st.scenario.name}\ntrial {st.trial}, t = {k * st.step_s:.2f} s", fontsize=9)
    fig.suptitle(
        "LICOM: collision probability if the ego is in a cell when the answer takes effect (t + tau)", fontsize=10
    )
    if image is not None:
        cb = fig.colorbar(image, ax=axes, shrink=0.6, pad=0.01)
        cb.set_label("LICOM (max LICP over the cell's lane headings)", fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return maps


def plot_perceived(studies: list[StudyTrial], path: Path, lam: float) -> None:
    """``perceived_collision_probability.png``: ground truth and the latency-agnostic operator's perceived
    risk at 0-400 ms, one panel per scenario, lambda dashed, the maneuver's start and the ego's entry
    into the conflict zone (its footprint in the obstacle's lanes) marked."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(studies), figsize=(4.4 * len(studies), 3.4), squeeze=False, sharey=True)
    cmap = plt.get_cmap("viridis")
    for ax, st in zip(axes[0], studies):
        t, gt, base, _ = perceived_curves(st)
        k_hit = st.collision_step
        t_hit = k_hit * st.step_s if k_hit is not None else t[-1]
        for i, (ms, curve) in enumerate(base.items()):
            ax.plot(t, curve, color=cmap(i / max(1, len(base) - 1)), lw=1.2, label=f"perceived, {ms} ms")
        ax.plot(t, gt, color="k", lw=2.0, label="ground truth")
        ax.axhline(lam, color="r", ls="--", lw=1.0, label=f"lambda = {lam:g}")
        if k_hit is not None:
            ax.axvline(t_hit, color="0.4", ls=":", lw=1.0, label="collision")
        ref = st.result.reference
        ax.axvline(ref.maneuver_start_s, color="tab:orange", ls="-.", lw=1.0, label="maneuver starts")
        ax.axvline(ref.conflict_time_s, color="tab:purple", ls="-.", lw=1.0, label="ego enters conflict zone")
        ax.set_xlim(max(0.0, min(t_hit - 1.5, ref.maneuver_start_s - 0.3)), t_hit + 0.3)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("time of the moment judged [s]")
        ax.set_title(f"{st.scenario.name} (trial {st.trial})", fontsize=10)
    axes[0, 0].set_ylabel("collision probability over the horizon")
    axes[0, -1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def question_image(
    st: StudyTrial, k: int, tau_s: float, question: str, options, answer: str | None, path: Path, poses=None
) -> None:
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
    ax.set_title(f"t = {k * st.step_s:.2f} s, LICOM for tau = {tau_s * 1000:.0f} ms", fontsize=9)
    fig.text(0.02, 0.02, text, fontsize=9, va="bottom", wrap=True)
    fig.subplots_adjust(bottom=0.16, top=0.94)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_animation(st: StudyTrial, tau_s: float, path: Path, every_s: float = 0.1, fps: int = 10) -> int:
    """A GIF of the trial's last seconds with its LICOM for ``tau_s`` evolving; returns the frame count."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter

    k_end = st.collision_step if st.collision_step is not None else len(st.result.ego_pose) - 1
    seen = np.flatnonzero(~np.isnan(st.result.series("estimate")[:, 0]))
    k0 = max(int(seen[0]) + 10 if seen.size else 0, k_end - 400)
    frames = list(range(k0, k_end + 1, max(1, int(round(every_s / st.step_s)))))
    grid = grid_for(st, frames)
    lanes = lane_shapes(st.scenario.network, st.scenario.ego_type.vclass)
    poses = lane_poses(lanes, grid)
    fig, ax = plt.subplots(figsize=(4.8, 4.8))

    def draw(k):
        ax.clear()
        _draw_scene(
            ax,
            st,
            k,
            map_at(st, k, tau_s, grid, poses),
            tau_s=tau_s,
            lanes=lanes,
            title=f"{st.scenario.name}: t = {k * st.step_s:.1f} s, tau = {tau_s:g} s",
        )
        return []

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return len(frames)


def write_study_figures(
    out: Path, scenarios, trials, base_seed: int, operator, simulator=None, gif: bool = False
) -> list[Path]:
    """The study's figures into ``out``: the LICOM figure, the perceived-risk figure,
    ``detection_delays.csv``, a sumo-gui export of each scenario's map at tau = 1 s (``sumo_gui/``), and
    with ``gif`` an animation per scenario. Returns the paths written."""
    import pandas as pd

    simulator = simulator or process_simulator()
    studies = []
    for sc in scenarios:
        i = representative_trial(trials, sc.name)
        studies.append(study_trial(simulator, sc, i, trial_seed(base_seed, sc.name, i), operator))
    written = []
    png = out / "licom_across_latencies.png"
    with atomic_path(png) as tmp:
        maps = plot_licom_grid(studies, tmp)
    written.append(png)
    png = out / "perceived_collision_probability.png"
    with atomic_path(png) as tmp:
        plot_perceived(studies, tmp, operator.risk_threshold)
    written.append(png)
    table = pd.DataFrame(detection_table(studies, operator.rise_threshold, operator.risk_threshold))
    written.append(atomic_write_text(out / "detection_delays.csv", csv_text(table)))
    for st in studies:
        k, by_tau = maps[st.scenario.name]
        tau = 1.0 if 1.0 in by_tau else next(iter(by_tau))
        t_s = k * st.step_s
        note = (
            f"{st.scenario.name}, trial {st.trial} (seed {st.seed}), t = {t_s:.2f} s, tau = {tau:g} s; "
            f"python -m lavqa_sumo.sumo_gui with scenario {st.scenario.name}, trial {st.trial}, seed {base_seed}, "
            f"time_s {t_s:.2f}, latency_s {tau:g} writes the same"
        )
        written.extend(
            write_sumo_gui(
                by_tau[tau],
                st.scenario.network,
                out / "sumo_gui",
                f"{st.scenario.name}_trial{st.trial}_t{t_s:.2f}s_tau{tau:g}s",
                note,
                footprints_at(st, k),
            )
        )
        if gif:
            path = out / f"licom_{st.scenario.name}.gif"
            with atomic_path(path) as tmp:
                write_animation(st, 1.0, tmp)
            written.append(path)
    return written


MAX_QUESTION_IMAGES = 40
"""At most this many question images per trial (the first ones)."""


def save_question_images(
    out: Path, scenarios, trials, base_seed: int, operator, methods, latencies_ms, simulator=None
) -> list[Path]:
    """``questions/<scenario>/<method>_<latency>ms_trial<k>/q<id>.png``: for the representative trial of
    each scenario, every question each operator method asked (up to :data:`MAX_QUESTION_IMAGES`), as
    the operator saw it: the LICOM for the latency that method perceives (baseline and zero-latency: 0;
    LAVQA: tau), the question, its options and the answer."""
    import json

    simulator = simulator or process_simulator()
    asks = operator_methods()
    written = []
    for sc in scenarios:
        i = representative_trial(trials, sc.name)
        seed = trial_seed(base_seed, sc.name, i)
        for method in (m for m in methods if m in asks):
            for lat in latencies_ms if method != "zero_latency" else latencies_ms[:1]:
                st = tracked_trial(simulator, sc, i, seed, method, lat, operator)
                tau = lat / 1000.0 if method == "lavqa" else 0.0
                folder = out / "questions" / sc.name / f"{method}_{lat:g}ms_trial{i}"
                folder.mkdir(parents=True, exist_ok=True)
                for q in json.loads(st.result.row["question_log"])[:MAX_QUESTION_IMAGES]:
                    k = int(round(q["asked_s"] / st.step_s))
                    path = folder / f"q{q['id']:03d}_t{q['asked_s']:.2f}s.png"
                    with atomic_path(path) as tmp:
                        question_image(st, k, tau, q["text"], q["options"], f"{q['answer']} ({q['status']})", tmp)
                    written.append(path)
    return written


RATIO_LIMITS = (0.3, 12.0)
"""The regime map's ratio axis (log scale); a ratio of 0 (only LAVQA collides) or infinity (only the
baseline does) is drawn at its ends."""


def plot_regime(table, path: Path) -> None:
    """The regime map: one panel per scenario (rows) and tau (columns), the reduction ratio baseline /
    LAVQA against the LICP horizon, one line per turn speed, with the paired bootstrap 95% intervals. A cell
    where neither collides has no point."""
    import numpy as np

    plt = _plt()
    lo_lim, hi_lim = RATIO_LIMITS
    scenarios = list(dict.fromkeys(table["scenario"]))
    lats = sorted(set(table["latency_ms"]))
    fig, axes = plt.subplots(len(scenarios), len(lats), figsize=(4.0 * len(lats), 3.0 * len(scenarios)), squeeze=False)
    for i, sc in enumerate(scenarios):
        for j, lat in enumerate(lats):
            ax = axes[i][j]
            g = table[(table["scenario"] == sc) & (table["latency_ms"] == lat)]
            for (prof, v), gp in g.groupby(["profile", "conflict_speed_mps"], sort=False):
                gp = gp.sort_values("horizon_s")
                y = gp["reduction_ratio"].to_numpy(dtype=float).clip(lo_lim, hi_lim)
                lo = np.nan_to_num(gp["ratio_ci_low"].to_numpy(dtype=float), nan=lo_lim).clip(lo_lim, hi_lim)
                hi = np.nan_to_num(gp["ratio_ci_high"].to_numpy(dtype=float), nan=hi_lim).clip(lo_lim, hi_lim)
                err = np.where(np.isnan(y), 0.0, [np.clip(y - lo, 0, None), np.clip(hi - y, 0, None)])
                ax.errorbar(
                    gp["horizon_s"],
                    y,
                    yerr=np.nan_to_num(err),
                    marker="o",
                    capsize=3,
                    label=f"turn {prof} (conflict {v:.1f} m/s)",
                )
            ax.set_yscale("log")
            ax.axhline(1.0, color="0.5", lw=0.8)
            ax.axhspan(4.0, 9.0, color="tab:green", alpha=0.08)  # the paper's 4-9x
            ax.set_ylim(lo_lim * 0.9, hi_lim * 1.1)
            ax.set_yticks([0.5, 1, 2, 4, 8])
            ax.set_yticklabels(["0.5", "1", "2", "4", "8"])
            ax.set_title(f"{sc}, tau {lat:g} ms", fontsize=9)
            ax.set_xlabel("LICP horizon [s]")
            if j == 0:
                ax.set_ylabel("baseline / LAVQA")
            ax.legend(fontsize=6)
    fig.suptitle(
        "Where latency-awareness pays (shaded: the paper's 4-9x; 0 and infinity at the axis' ends; "
        "no point: neither collided)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
