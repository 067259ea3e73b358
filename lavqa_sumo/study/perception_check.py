"""The perception check: when the risk rises on ``proceed`` trials and how late a latency-agnostic
operator sees it, beside what the paper reports (``python -m lavqa_sumo.calibration`` prints it).

These are properties of perception, fixed before any collision rate is looked at: they say which
reading of the paper's closed loop reproduces its reported timings (paper l.543-556), whatever the
collision tables then show.

On a ``proceed`` trial that collides, with the EKF's estimate recorded every step
(:func:`lavqa_sumo.study.analysis.study_trial`), each curve is a risk over a prediction horizon of
``H`` steps (the maximum over the horizon, as in the paper's curves and the co-author's harness):

- **ground truth** ``GT(t)``: the true poses (:func:`lavqa_sumo.risk.perceived.ground_truth_risk`);
- **fresh view** (today's latency-agnostic baseline): ``LICP(t - tau, 0)``, the tracker's state at
  ``t - tau`` against the ego's poses from ``t - tau`` on, so every curve is the tau = 0 one shifted by
  tau (:func:`lavqa_sumo.risk.perceived.perceived_baseline`) and its delays equal tau;
- **stale view** (the harness, ``../shared/notes/paper-mechanics.md``): the tracker fed observations
  tau old, its prediction compared with the ego's poses from *now* on, with no compensation: the
  obstacle is seen where it was. An EKF fed the observations tau late holds at ``t`` the state the
  timely one held at ``t - tau``, so this is the recorded state at ``t - tau`` against the ego's true
  poses from ``t`` (on ``proceed`` trials the ego's plan is its reference, which it follows). The whole
  of tau is staleness here, as in the harness, which delays observations and not commands.

A curve's onset is its first step at or above the operator's rise threshold, its high risk the first at
or above lambda, both before the collision (:func:`lavqa_sumo.risk.perceived.detection_times`); a view's
delays are those times minus the ground truth's. The ground truth's crossing of lambda is also given
relative to the maneuver's start (the reference's ``maneuver_start_step``) and to the collision.
"""

from __future__ import annotations

import math

import numpy as np

from lavqa_sumo.risk.licp import LICPSpec, licp_from_poses
from lavqa_sumo.risk.perceived import detection_times, shift_steps
from lavqa_sumo.study.analysis import StudyTrial, ego_size, ground_truth_of, tracked_at

__all__ = [
    "HORIZONS_S",
    "LATENCIES_MS",
    "PAPER_GROUND_TRUTH",
    "PAPER_DELAYS",
    "view_curves",
    "perception_rows",
    "perception_markdown",
]

HORIZONS_S = (0.4, 2.0)
"""The prediction horizons checked: the paper's text, "a planning horizon of 40 steps, 0.01 seconds
apart" (l.391), and the co-author's harness, 8000 / 40 = 200 steps (2 s)."""

LATENCIES_MS = (100, 150, 200, 300, 400)
"""The latencies of the paper's detection delays (l.543-556: 100, 150, 200, 300 and 400 ms)."""

PRE_WINDOW_S = 2.0
"""The views are evaluated from this long before the ground truth's onset to the collision."""

PAPER_MANEUVER_START_S = 5.0
"""Each paper scenario's maneuver follows "5 s of straight driving" (l.395, l.398, l.401)."""

PAPER_GROUND_TRUTH = {
    "merge": ("rises sharply starting at 5.4 s and peaks near 5.7 s", 543, 5.4),
    "right_turn": ("surges at 4.5 s when the right turn begins", 553, 4.5),
    "left_turn": ("rises at 4.5 s and saturates by 4.9 s", 556, 4.5),
}
"""Per paper scenario: the paper's words on its ground-truth risk, their line, and the time of the rise
[s]. Relative to the maneuver's start at :data:`PAPER_MANEUVER_START_S` (our inference from l.395-401:
the trial starts with the 5 s straight) the rise is +0.4, -0.5 and -0.5 s."""

PAPER_DELAYS = {
    ("merge", 100): ("0.12", "+0.08 after it", 543),
    ("merge", 400): ("0.48", "0.40", 543),
    ("right_turn", 100): ("0.18", "0.29", 553),
    ("right_turn", 200): ("0.41", "0.75", 553),
    ("right_turn", 300): ("seen", "missed", 553),
    ("right_turn", 400): ("seen", "missed", 553),
    ("left_turn", 100): ("0.22", "0.71", 556),
    ("left_turn", 150): ("0.36", "1.58", 556),
    ("left_turn", 300): ("seen", "missed", 556),
    ("left_turn", 400): ("seen", "missed", 556),
}
"""The paper's detection delays of the latency-agnostic view [s], (onset, high risk, line). "missed":
"misses the threshold-crossing event before collision" (right turn, 300 ms or greater) and "fails to
perceive high risk before impact" (left turn, beyond 200 ms); the merge's 100 ms high-risk delay is
given as "after an additional 0.08 s"."""


def view_curves(st: StudyTrial, horizon_steps: int, taus_steps, k_from: int, k_to: int):
    """``(fresh, stale)``: per tau in ``taus_steps`` the two views' curves (K,), evaluated at steps
    ``k_from..k_to`` (NaN elsewhere, and where the tracker had no estimate at ``t - tau``)."""
    r, sc = st.result, st.scenario
    k = len(r.ego_pose)
    spec = LICPSpec(horizon_steps=horizon_steps, step_s=st.step_s)
    size = ego_size(sc)
    tracked: dict[int, list] = {}

    def licp(k_obs: int, k_ego: int) -> float:
        if k_obs < 0:
            return math.nan
        if k_obs not in tracked:
            tracked[k_obs] = tracked_at(st, k_obs)
        obs = tracked[k_obs]
        if not obs:
            return math.nan
        poses = r.ego_pose[k_ego : min(k, k_ego + horizon_steps)]
        return licp_from_poses(poses, size, obs, 0.0, spec, sc.spec.prediction).value

    steps = range(max(0, k_from), min(k, k_to + 1))
    timely = np.full(k, np.nan)  # LICP(t, 0) from the earliest step any view looks back to
    for t in range(max(0, k_from - max(taus_steps, default=0)), steps.stop):
        timely[t] = licp(t, t)
    fresh, stale = {}, {}
    for tau in taus_steps:
        f, s = np.full(k, np.nan), np.full(k, np.nan)
        f[steps.start : steps.stop] = shift_steps(timely, tau)[steps.start : steps.stop]  # LICP(t - tau, 0)
        for t in steps:
            s[t] = licp(t - tau, t)
        fresh[tau], stale[tau] = f, s
    return fresh, stale


def perception_rows(st: StudyTrial, rise: float, lam: float, horizons_s=HORIZONS_S, latencies_ms=LATENCIES_MS):
    """The rows of ``perception_check.csv`` of one study trial (none if it does not collide): per horizon,
    one ``ground_truth`` row, then one row per view and latency."""
    k_hit = st.collision_step
    if k_hit is None:
        return []
    r, sc = st.result, st.scenario
    step = st.step_s
    start = r.reference.maneuver_start_step
    rows = []
    for h_s in horizons_s:
        h = max(1, int(round(h_s / step)))
        gt = ground_truth_of(st, h)
        gt_rise, gt_cross = detection_times(gt, step, (rise, lam), k_hit)
        base = {
            "scenario": sc.name,
            "trial": st.trial,
            "horizon_s": float(h_s),
            "collision_time_s": round(k_hit * step, 2),
            "maneuver_start_s": round(start * step, 2),
            "gt_rise_s": round(gt_rise, 2),
            "gt_cross_s": round(gt_cross, 2),
        }
        truth = {"rise_s": base["gt_rise_s"], "cross_s": base["gt_cross_s"], "rise_delay_s": 0.0, "cross_delay_s": 0.0}
        rows.append({**base, "view": "ground_truth", "latency_ms": 0.0, **truth})
        if math.isnan(gt_rise):
            continue
        k_from = int(round(gt_rise / step)) - int(round(PRE_WINDOW_S / step))
        taus = [int(round(ms / 1000.0 / step)) for ms in latencies_ms]
        fresh, stale = view_curves(st, h, taus, k_from, k_hit)
        for view, curves in (("fresh", fresh), ("stale", stale)):
            for ms, tau in zip(latencies_ms, taus):
                t_rise, t_cross = detection_times(curves[tau], step, (rise, lam), k_hit)
                rows.append(
                    {
                        **base,
                        "view": view,
                        "latency_ms": float(ms),
                        "rise_s": round(t_rise, 2),
                        "cross_s": round(t_cross, 2),
                        "rise_delay_s": round(t_rise - gt_rise, 2),
                        "cross_delay_s": round(t_cross - gt_cross, 2),
                    }
                )
    return rows


def _med(x) -> str:
    x = x.dropna()
    return f"{x.median():.2f}" if len(x) else "-"


def _range(x) -> str:
    x = x.dropna()
    return f"{x.min():+.2f}..{x.max():+.2f}" if len(x) else "-"


def perception_markdown(table, rise: float, lam: float) -> str:
    """The two tables of the perception check (``table``: the rows of :func:`perception_rows`)."""
    lines = [
        "## The perception check: when the risk rises, and how late the latency-agnostic view sees it",
        "",
        f"`proceed` trials that collide; risk = the maximum collision probability over the horizon; onset: "
        f"first step at or above {rise:g}, high risk: first at or above lambda = {lam:g}, before the "
        "collision. Paper: its words and line; 'rel. start' of the paper is our inference (its maneuver "
        f"follows a 5 s straight, l.395-401, so start = {PAPER_MANEUVER_START_S:g} s).",
        "",
        "| scenario | horizon [s] | collisions | GT onset rel. maneuver start [s] | GT crosses lambda rel. "
        "start [s], median (range) | GT crosses lambda before the collision [s] | paper |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    if table.empty:
        return "\n".join([*lines, "", "(no `proceed` trial collided)"])
    gt = table[table["view"] == "ground_truth"]
    for (sc, h), g in gt.groupby(["scenario", "horizon_s"], sort=False):
        paper = PAPER_GROUND_TRUTH.get(sc)
        said = f'"{paper[0]}" (l.{paper[1]}; rise {paper[2] - PAPER_MANEUVER_START_S:+.1f} s)' if paper else "-"
        onset = g["gt_rise_s"] - g["maneuver_start_s"]
        cross = g["gt_cross_s"] - g["maneuver_start_s"]
        lead = g["collision_time_s"] - g["gt_cross_s"]
        lines.append(
            f"| {sc} | {h:g} | {len(g)} | {_med(onset)} | {_med(cross)} ({_range(cross)}) | {_med(lead)} | {said} |"
        )
    lines += [
        "",
        "Detection delays behind the ground truth [s], medians over the trials; 'missed': high risk not "
        "reached before the collision. Fresh view: today's baseline, LICP(t - tau, 0); stale view: the "
        "tracker tau behind, judged as if current (the co-author's harness).",
        "",
        "| scenario | tau [ms] | horizon [s] | fresh onset / high | fresh missed | stale onset / high | "
        "stale missed | paper onset / high |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    views = table[table["view"] != "ground_truth"]
    groups = [
        ((sc, ms, h), g)
        for sc, by_sc in views.groupby("scenario", sort=False)
        for (h, ms), g in by_sc.groupby(["horizon_s", "latency_ms"])
    ]
    for (sc, ms, h), g in groups:
        cells = []
        for view in ("fresh", "stale"):
            v = g[g["view"] == view]
            missed = int(v["cross_s"].isna().sum())
            cells += [f"{_med(v['rise_delay_s'])} / {_med(v['cross_delay_s'])}", f"{missed} of {len(v)}"]
        paper = PAPER_DELAYS.get((sc, int(ms)))
        said = f"{paper[0]} / {paper[1]} (l.{paper[2]})" if paper else "-"
        lines.append(f"| {sc} | {ms:g} | {h:g} | {' | '.join(cells)} | {said} |")
    return "\n".join(lines)
