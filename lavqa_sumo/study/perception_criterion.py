"""The perception criterion (issue 36 item 4): which reading of the paper's closed loop reproduces its
perception observations, chosen on ``proceed`` trials of the calibration seed before any collision rate
is looked at (``python -m lavqa_sumo.calibrate_perception``).

:data:`CRITERION` is the criterion, committed before its run. A *candidate* (:class:`Candidate`) is one
setting of every factor of :data:`FACTORS`; each is judged by a perception check on the ``proceed``
trials that collide (:func:`candidate_rows`), and its *total deviation* from the paper's observations
(:func:`deviation_terms`) is the sum of the terms of :data:`TERMS`. The candidates are searched by
coordinate descent from the co-author's harness's combination (:func:`search`).

The paper's "ground truth" is, in its co-author's harness, a second EKF fed the current poses, predicted
and scored as the view under test (``../shared/notes/paper-mechanics.md``, "More of the harness"). So the
criterion compares like with like: its ground truth is ``GT_h(t) = LICP(t, 0)`` of the candidate's own
tracker fed the current observations, its prediction, score and horizon (:func:`harness_ground_truth`);
the latency-agnostic view under test is

- ``decision`` placement: the operator judged the scene tau before its answer acts, ``LICP(t - tau, 0)``
  (``GT_h`` shifted by tau);
- ``perception`` placement: the tracker tau behind, judged against the ego from now on as if current,
  the harness's view (:func:`lavqa_sumo.study.perception_check.view_curves`' stale curve).

The true-future ground truth (the true poses, :func:`lavqa_sumo.study.analysis.ground_truth_of`) is
reported beside it, not used by the criterion.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from lavqa_sumo.risk.licp import LICPSpec, licp_from_poses
from lavqa_sumo.risk.perceived import detection_times, shift_steps
from lavqa_sumo.risk.tracking import PerceptionSpec
from lavqa_sumo.scenario.load import Scenario
from lavqa_sumo.study.analysis import StudyTrial, ego_size, ground_truth_of, tracked_at
from lavqa_sumo.study.kinematics import KinematicsSpec, with_kinematics
from lavqa_sumo.study.perception_check import PAPER_MANEUVER_START_S

__all__ = [
    "CRITERION",
    "FACTORS",
    "START",
    "TERMS",
    "CAP_S",
    "RISE",
    "LAMBDA",
    "Candidate",
    "candidate_scenario",
    "harness_ground_truth",
    "candidate_rows",
    "deviation_terms",
    "total_deviation",
    "search",
]

RISE = 0.01
"""The onset level: the operator's rise threshold (``OperatorSpec.rise_threshold``)."""
LAMBDA = 0.3
"""The high-risk level: lambda (paper l.404)."""
CAP_S = 2.0
"""Each term's deviation is capped at this [s], and a term that cannot be measured (no crossing in
more than half of the trials) counts it in full."""

PERCEPTION_NOISE = {
    "precise": PerceptionSpec(position_sd_m=0.1, heading_sd_rad=0.01, speed_sd_mps=0.1),
    "ours": PerceptionSpec(),
    "noisy": PerceptionSpec(position_sd_m=1.0, heading_sd_rad=0.1, speed_sd_mps=1.0),
}
"""The observation noise's family (sd of position, heading, speed), a simulator's EKF's plausible range:
CARLA's poses are exact (the harness adds no noise, so ``precise``), ours are 0.3 m, 0.05 rad, 0.3 m/s."""
PROCESS_NOISE = {
    "low": (0.3, 0.15),
    "ours": (1.0, 0.5),
    "high": (3.0, 1.5),
}
"""Our tracker's process noise (longitudinal acceleration sd [m/s^2], yaw acceleration sd [rad/s^2]);
the harness's tracker has its own, fixed (R = Q = 0.1 I)."""
PREDICTIONS = {
    "lanes_exact": {"model": "lanes", "score": "exact"},
    "ekf_exact": {"model": "ekf", "score": "exact"},
    "ekf_phi": {"model": "ekf", "score": "phi"},
}
"""The prediction and the score: the lane-following mixture with the exact probability (ours), the EKF's
own extrapolation with the exact probability, or with the harness's ``Phi(-d / 0.2 m)``."""
KINEMATICS = {
    "cruise": KinematicsSpec(kind="cruise"),
    "from_rest_1.5": KinematicsSpec(kind="from_rest", obstacle_accel_mps2=1.5),
    "from_rest_2.5": KinematicsSpec(kind="from_rest", obstacle_accel_mps2=2.5),
}
"""Both cars cruising (ours), or both from rest, the obstacle at one of the accelerations the harness's
throttles plausibly give (:data:`lavqa_sumo.study.kinematics.FROM_REST_OBSTACLE_ACCELS_MPS2`)."""

FACTORS: dict[str, tuple] = {
    "kinematics": tuple(KINEMATICS),
    "tracker": ("harness", "ours"),
    "perception": tuple(PERCEPTION_NOISE),
    "process": tuple(PROCESS_NOISE),
    "placement": ("perception", "decision"),
    "prediction": tuple(PREDICTIONS),
    "horizon_s": (2.0, 1.0, 0.4),
}
"""Every factor and its values, in the search's order (the harness's value first)."""


@dataclass(frozen=True)
class Candidate:
    """One reading of the closed loop's perception (a value of each of :data:`FACTORS`)."""

    kinematics: str = "from_rest_2.5"
    tracker: str = "harness"
    perception: str = "precise"
    process: str = "ours"
    """Our tracker's process noise (not a setting of the harness's tracker)."""
    placement: str = "perception"
    prediction: str = "ekf_phi"
    horizon_s: float = 2.0

    @property
    def key(self) -> tuple:
        """The candidate as judged: the process noise is no setting of the harness's tracker."""
        return dataclasses.astuple(dataclasses.replace(self, process="-") if self.tracker == "harness" else self)

    @property
    def recording(self) -> tuple:
        """What its trials' recording depends on (the other factors are evaluated on the same poses)."""
        k = self.key
        return k[:4]


START = Candidate()
"""The co-author's harness's combination: from rest, its tracker, exact poses (precise), the perception
placement, the EKF's extrapolation scored by Phi(-d / 0.2 m), 200 steps (2 s)."""

CURRENT = Candidate("cruise", "ours", "ours", "ours", "decision", "lanes_exact", 2.0)
"""The default before this criterion (evaluated beside the search, for reference)."""

# (name, kind, scenario, latency [ms], paper value [s], paper line): kinds: "gt_cross" (GT_h crosses lambda,
# relative to the maneuver's start), "gt_lead" (GT_h crosses lambda, before the collision: the harness's
# figures), "onset"/"high" (the view's delay behind GT_h), "missed" (share of trials whose view never
# reaches lambda before the collision: the paper's "misses the threshold-crossing event")
TERMS: tuple[tuple[str, str, str, int, float, str], ...] = (
    ("merge GT crosses lambda rel. start", "gt_cross", "merge", 0, 5.4 - PAPER_MANEUVER_START_S, "l.543"),
    ("right_turn GT crosses lambda rel. start", "gt_cross", "right_turn", 0, 4.5 - PAPER_MANEUVER_START_S, "l.553"),
    ("left_turn GT crosses lambda rel. start", "gt_cross", "left_turn", 0, 4.5 - PAPER_MANEUVER_START_S, "l.556"),
    ("merge 100 ms onset", "onset", "merge", 100, 0.12, "l.543"),
    ("merge 100 ms high", "high", "merge", 100, 0.20, "l.543"),
    ("merge 400 ms onset", "onset", "merge", 400, 0.48, "l.543"),
    ("merge 400 ms high", "high", "merge", 400, 0.40, "l.543"),
    ("right_turn 100 ms onset", "onset", "right_turn", 100, 0.18, "l.553"),
    ("right_turn 100 ms high", "high", "right_turn", 100, 0.29, "l.553"),
    ("right_turn 200 ms onset", "onset", "right_turn", 200, 0.41, "l.553"),
    ("right_turn 200 ms high", "high", "right_turn", 200, 0.75, "l.553"),
    ("left_turn 100 ms onset", "onset", "left_turn", 100, 0.22, "l.556"),
    ("left_turn 100 ms high", "high", "left_turn", 100, 0.71, "l.556"),
    ("left_turn 150 ms onset", "onset", "left_turn", 150, 0.36, "l.556"),
    ("left_turn 150 ms high", "high", "left_turn", 150, 1.58, "l.556"),
    ("right_turn 300 ms high missed", "missed", "right_turn", 300, 1.0, "l.553"),
    ("right_turn 400 ms high missed", "missed", "right_turn", 400, 1.0, "l.553"),
    ("left_turn 300 ms high missed", "missed", "left_turn", 300, 1.0, "l.556"),
    ("left_turn 400 ms high missed", "missed", "left_turn", 400, 1.0, "l.556"),
    ("merge GT crosses 0.3 before the collision", "gt_lead", "merge", 0, 0.7, "harness figures"),
    ("right_turn GT crosses 0.3 before the collision", "gt_lead", "right_turn", 0, 2.2, "harness figures"),
    ("left_turn GT crosses 0.3 before the collision", "gt_lead", "left_turn", 0, 2.3, "harness figures"),
)
"""The paper's perception observations the criterion measures, each a term of the total deviation.
The ground truth's rise relative to the maneuver's start takes the start at 5 s (our inference from the
5 s straight, l.395-401); the merge's 100 ms high-risk delay is "an additional 0.08 s" after its 0.12 s
onset (l.543): 0.20 s; the harness's figures are read off by eye (``../shared/notes/paper-mechanics.md``)."""

GT_BEFORE_START_S = 4.0
"""GT_h is evaluated from this long before the maneuver's start (or from the tracker's first estimate,
if later) to the collision."""
VIEW_BEFORE_S = 1.0
"""A view is evaluated from this long before GT_h's onset to the collision (a view that is at its level
already there has its delay counted from there)."""

LATENCIES_MS = tuple(sorted({t[3] for t in TERMS if t[3]}))
"""The latencies the terms need: 100, 150, 200, 300, 400 ms."""

CRITERION = f"""The perception criterion (issue 36 item 4), fixed before any of its runs, in its own commit.

Trials: the first {{trials}} `proceed` trials per paper scenario of the calibration seed 777 (the sweep's
trial seeds), each recorded with the candidate's kinematics, tracker and observation noise; only those
that collide are measured (their collision step is the judge's). No other seed, and no trial of any
operator, is run or looked at.

Curves, per trial and candidate, each the maximum collision probability over the candidate's horizon,
scored by the candidate's prediction and score: the harness's ground truth GT_h(t) = LICP(t, 0) of the
candidate's tracker fed the current observations; the latency-agnostic view at each latency of
{", ".join(f"{ms} ms" for ms in LATENCIES_MS)} by the candidate's placement (decision: GT_h(t - tau);
perception: the tracker's state at t - tau against the ego's poses from t on). Onset: the first step at or
above {RISE:g}; high: the first at or above lambda = {LAMBDA:g}; both before the collision. GT_h is evaluated
from {GT_BEFORE_START_S:g} s before the maneuver's start (or the tracker's first estimate, if later), a view from
{VIEW_BEFORE_S:g} s before GT_h's onset. A view's delays are its onset and high times minus GT_h's.

Terms ({len(TERMS)}), each a deviation in seconds, capped at {CAP_S:g} s:
- gt_cross: |median over the trials of (GT_h's high time - the maneuver's start) - the paper's| (merge +0.4,
  turns -0.5 s: the paper's 5.4 s and 4.5 s, l.543-556, less a 5 s straight, our inference);
- gt_lead: |median of (collision time - GT_h's high time) - the harness's figures'| (merge 0.7, right turn
  2.2, left turn 2.3 s);
- onset / high at the paper's (scenario, latency) cells: |median delay - the paper's| (l.543-556; a trial
  whose view never reaches the level counts its delay as infinite in the median);
- missed, where the paper's view misses high risk (right and left turn at 300 and 400 ms, l.553-556):
  {CAP_S:g} s x (1 - the share of trials whose view misses it).
A term whose median is infinite or undefined (no trial, or more than half never crossing) counts {CAP_S:g} s.
Total deviation: the sum of the terms; smaller is better.

Search (the candidates are too many for the full grid: {math.prod(len(v) for v in FACTORS.values())} settings):
coordinate descent from the harness's combination (from rest with the obstacle at 2.5 m/s^2, the harness's
tracker, precise observations, the perception placement, the EKF's extrapolation scored by Phi(-d / 0.2 m),
2 s). Each pass varies one factor at a time over all its values, in the order kinematics, tracker,
perception noise, process noise (our tracker only), placement, prediction, horizon, the others at the
current best; a value that lowers the total becomes the current best at once (ties keep the current). The
search stops after a pass that changes nothing, or after 3 passes. The default before this criterion
(cruise, our tracker and noise, decision, lanes with the exact score, 2 s) is evaluated beside it, for
reference only. The candidate of the smallest total deviation becomes the study's default of these
factors; the prediction's coverage (the share of the true future centre inside the predicted 95% region at
the candidate's horizon, every 1 s of the measured trials) is reported beside each candidate, not scored.
"""


def candidate_scenario(base: Scenario, candidate: Candidate) -> Scenario:
    """``base`` with the candidate's kinematics, tracker, observation noise and prediction (its placement
    and horizon are the operator's, not the scenario's)."""
    spec = base.spec
    tracking = dataclasses.replace(spec.tracking, model="harness" if candidate.tracker == "harness" else "ctrv")
    if candidate.tracker == "ours":
        accel_sd, yaw_sd = PROCESS_NOISE[candidate.process]
        tracking = dataclasses.replace(tracking, accel_sd_mps2=accel_sd, yaw_accel_sd_radps2=yaw_sd)
    noise = PERCEPTION_NOISE[candidate.perception]
    perception = dataclasses.replace(
        spec.perception,
        position_sd_m=noise.position_sd_m,
        heading_sd_rad=noise.heading_sd_rad,
        speed_sd_mps=noise.speed_sd_mps,
    )
    chosen = PREDICTIONS[candidate.prediction]
    prediction = dataclasses.replace(spec.prediction, model=chosen["model"], score=chosen["score"])
    scenario = dataclasses.replace(
        base, spec=dataclasses.replace(spec, tracking=tracking, perception=perception, prediction=prediction)
    )
    return with_kinematics(scenario, KINEMATICS[candidate.kinematics])


def _licp_curve(
    st: StudyTrial, horizon_steps: int, k_obs_of, k_from: int, k_to: int, cache: dict | None = None
) -> np.ndarray:
    """LICP at each step ``t`` of ``k_from..k_to`` (NaN elsewhere): the tracks of step ``k_obs_of(t)``
    against the ego's recorded poses from ``t`` on, at the scenario's prediction and score (``cache``: the
    trial's tracks by step, shared by its curves)."""
    r, sc = st.result, st.scenario
    k = len(r.ego_pose)
    spec = LICPSpec(horizon_steps=horizon_steps, step_s=st.step_s)
    size = ego_size(sc)
    out = np.full(k, np.nan)
    cache = {} if cache is None else cache
    for t in range(max(0, k_from), min(k, k_to + 1)):
        k_obs = k_obs_of(t)
        if k_obs < 0:
            continue
        if k_obs not in cache:
            cache[k_obs] = tracked_at(st, k_obs)
        obs = cache[k_obs]
        if obs:
            poses = r.ego_pose[t : min(k, t + horizon_steps)]
            out[t] = licp_from_poses(poses, size, obs, 0.0, spec, sc.spec.prediction).value
    return out


def harness_ground_truth(
    st: StudyTrial, horizon_steps: int, k_from: int = 0, k_to: int | None = None, cache: dict | None = None
) -> np.ndarray:
    """``GT_h(t) = LICP(t, 0)``: the trial's tracker fed the current observations, against the ego's
    poses from ``t`` on (the co-author's harness's "ground truth"), at steps ``k_from..k_to``."""
    k_to = len(st.result.ego_pose) - 1 if k_to is None else k_to
    return _licp_curve(st, horizon_steps, lambda t: t, k_from, k_to, cache)


def candidate_rows(st: StudyTrial, candidate: Candidate, collision_step: int) -> list[dict]:
    """The measurements of one colliding ``proceed`` trial under ``candidate``: one ``ground_truth`` row
    (GT_h's onset and high times, the maneuver's start, the collision; the true-future GT's high time
    beside them), then one row per latency of :data:`LATENCIES_MS` (the view's onset and high delays
    behind GT_h, NaN where it never reaches the level before the collision)."""
    step = st.step_s
    h = max(1, int(round(candidate.horizon_s / step)))
    k_hit = int(collision_step)
    start = st.result.reference.maneuver_start_step
    first_seen = np.flatnonzero(~np.isnan(st.result.series("estimate")[:, 0]))
    k0 = max(int(first_seen[0]) if first_seen.size else 0, start - int(round(GT_BEFORE_START_S / step)))
    tracks: dict[int, list] = {}
    gt = harness_ground_truth(st, h, k0, k_hit, tracks)  # every step the tracker has an estimate, to the collision
    gt_rise, gt_high = detection_times(gt, step, (RISE, LAMBDA), k_hit)
    true_gt = ground_truth_of(st, h)
    _, true_high = detection_times(true_gt, step, (RISE, LAMBDA), k_hit)
    base = {
        "scenario": st.scenario.name,
        "trial": st.trial,
        "collision_time_s": round(k_hit * step, 2),
        "maneuver_start_s": round(start * step, 2),
        "gt_rise_s": round(gt_rise, 2),
        "gt_high_s": round(gt_high, 2),
        "true_gt_high_s": round(true_high, 2),
    }
    rows = [{**base, "latency_ms": 0, "onset_delay_s": 0.0, "high_delay_s": 0.0}]
    if math.isnan(gt_rise):
        return rows
    k_from = int(round(gt_rise / step)) - int(round(VIEW_BEFORE_S / step))
    for ms in LATENCIES_MS:
        tau = int(round(ms / 1000.0 / step))
        if candidate.placement == "decision":  # judged tau before the answer acts: GT_h(t - tau)
            view = shift_steps(gt, tau)
            view[: max(0, k_from)] = np.nan
        else:
            view = _licp_curve(st, h, lambda t, tau=tau: t - tau, k_from, k_hit, tracks)
        t_rise, t_high = detection_times(view, step, (RISE, LAMBDA), k_hit)
        rows.append(
            {
                **base,
                "latency_ms": ms,
                "onset_delay_s": round(t_rise - gt_rise, 2),
                "high_delay_s": round(t_high - gt_high, 2) if not math.isnan(gt_high) else math.nan,
            }
        )
    return rows


def _median_inf(values) -> float:
    """The median with NaN (never crossed) counted as infinite; NaN without values."""
    x = np.asarray([math.inf if math.isnan(v) else v for v in values], dtype=float)
    return float(np.median(x)) if x.size else math.nan


def deviation_terms(table) -> list[dict]:
    """Each term of :data:`TERMS` on a candidate's rows (a pandas DataFrame of :func:`candidate_rows`):
    ours, the paper's, and the deviation [s] (capped at :data:`CAP_S`)."""
    out = []
    for name, kind, sc, ms, paper, line in TERMS:
        g = table[table["scenario"] == sc] if len(table) else table.iloc[0:0]
        gt = g[g["latency_ms"] == 0]
        view = g[g["latency_ms"] == ms]
        if kind == "gt_cross":
            ours = _median_inf((gt["gt_high_s"] - gt["maneuver_start_s"]).tolist())
        elif kind == "gt_lead":
            ours = _median_inf((gt["collision_time_s"] - gt["gt_high_s"]).tolist())
        elif kind == "onset":
            ours = _median_inf(view["onset_delay_s"].tolist())
        elif kind == "high":
            ours = _median_inf(view["high_delay_s"].tolist())
        else:  # missed
            ours = float(view["high_delay_s"].isna().mean()) if len(view) else math.nan
        if kind == "missed":
            dev = CAP_S * (1.0 - ours) if not math.isnan(ours) else CAP_S
        else:
            dev = min(CAP_S, abs(ours - paper)) if math.isfinite(ours) else CAP_S
        out.append({"term": name, "kind": kind, "ours": ours, "paper": paper, "line": line, "deviation_s": dev})
    return out


def total_deviation(terms: list[dict]) -> float:
    """The criterion's total: the sum of the terms' deviations [s]."""
    return float(sum(t["deviation_s"] for t in terms))


def search(evaluate, start: Candidate = START, max_passes: int = 3) -> tuple[Candidate, list[tuple[Candidate, float]]]:
    """Coordinate descent over :data:`FACTORS` from ``start`` (:data:`CRITERION`): ``evaluate(candidate)
    -> total`` is called once per distinct :attr:`Candidate.key`. Returns the best candidate and every
    evaluation in order."""
    seen: dict[tuple, float] = {}
    order: list[tuple[Candidate, float]] = []

    def score(c: Candidate) -> float:
        if c.key not in seen:
            seen[c.key] = float(evaluate(c))
            order.append((c, seen[c.key]))
        return seen[c.key]

    best, best_total = start, score(start)
    for _ in range(max_passes):
        changed = False
        for factor, values in FACTORS.items():
            if factor == "process" and best.tracker == "harness":
                continue  # no setting of the harness's tracker
            for value in values:
                cand = dataclasses.replace(best, **{factor: value})
                total = score(cand)
                if total < best_total:
                    best, best_total, changed = cand, total, True
        if not changed:
            break
    return best, order


# -- running it ---------------------------------------------------------------------------------------


def scenario_rows(item: tuple) -> tuple[list[dict], list[dict], int]:
    """One scenario's measurements under one candidate (a worker's item: ``(candidate, scenario name or
    file, trials, seed)``, ``trials`` a count or a ``(first, stop)`` range of trial indices): its colliding
    ``proceed`` trials' rows (:func:`candidate_rows`), the coverage rows at the candidate's horizon every
    1 s of those trials (each chunk its own coverage sampling stream), and how many trials ran."""
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.calibration import coverage_rows
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    candidate, name, trials, seed = item
    first, stop = trials if isinstance(trials, tuple) else (0, trials)
    sc = candidate_scenario(load_scenario(name), candidate)
    sim = process_simulator()
    h = max(1, int(round(candidate.horizon_s / 0.01)))
    rows: list[dict] = []
    coverage: list[dict] = []
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 7, first]))
    for i in range(first, stop):
        s = trial_seed(seed, sc.name, i)
        r = run_trial(sim, sc, TrialConfig(method="proceed", latency_ms=0.0, trial=i, seed=s, track=True))
        st = StudyTrial(sc, i, s, r, (), h)
        k_hit = st.collision_step
        if k_hit is None:
            continue
        rows += candidate_rows(st, candidate, k_hit)
        coverage += coverage_rows(sc, r, i, (candidate.horizon_s,), 1.0, rng)
    return rows, coverage, stop - first


CHUNK_TRIALS = 10
"""Trials per worker item (a scenario's trials in chunks, so two workers share three scenarios evenly)."""


def evaluate(candidate: Candidate, scenarios, trials: int, seed: int, workers: int):
    """``(terms, rows, coverage)`` of a candidate over ``scenarios`` (pandas DataFrames for the rows and
    the coverage), the scenarios run in ``workers`` isolated processes."""
    import pandas as pd

    from lavqa_sumo.study.executor import run_isolated

    chunks = [(a, min(trials, a + CHUNK_TRIALS)) for a in range(0, trials, CHUNK_TRIALS)]
    items = [(candidate, name, chunk, seed) for name in scenarios for chunk in chunks]
    done: dict[int, tuple] = {}
    errors: list[str] = []

    def on_done(index, result, error=None):
        if error is not None or result is None:
            errors.append(f"{items[index][1]}: {error}")
        else:
            done[index] = result

    run_isolated(items, scenario_rows, on_done, workers=workers, timeout_s=3600.0)
    if errors:
        raise RuntimeError(f"the perception criterion's candidate {candidate} failed: {'; '.join(errors)}")
    rows = pd.DataFrame([r for i in sorted(done) for r in done[i][0]])
    coverage = pd.DataFrame([r for i in sorted(done) for r in done[i][1]])
    return deviation_terms(rows), rows, coverage


ROW_COLUMNS = (
    "scenario", "trial", "collision_time_s", "maneuver_start_s", "gt_rise_s", "gt_high_s", "true_gt_high_s",
    "latency_ms", "onset_delay_s", "high_delay_s",
)  # fmt: skip
"""The columns of :func:`candidate_rows`."""


def candidate_record(index: int, candidate: Candidate, terms: list[dict], rows, coverage) -> dict:
    """One line of ``candidates.csv``: the candidate, its total and each term's deviation, the colliding
    trials measured per scenario and the coverage of its prediction."""
    rec: dict = {"order": index, **dataclasses.asdict(candidate)}
    if candidate.tracker == "harness":
        rec["process"] = "-"
    rec["total_deviation_s"] = round(total_deviation(terms), 4)
    for sc in ("merge", "right_turn", "left_turn"):
        g = rows[(rows["scenario"] == sc) & (rows["latency_ms"] == 0)] if len(rows) else rows
        rec[f"collided_{sc}"] = int(len(g))
    rec["coverage_95"] = round(float(coverage["inside_95"].mean()), 4) if len(coverage) else math.nan
    for t in terms:
        rec[t["term"]] = round(t["deviation_s"], 4)
    return rec


def criterion_markdown(records: list[dict], best: Candidate, best_terms: list[dict], trials: int, current) -> str:
    """The run's report: the criterion, every candidate by total deviation, the chosen one's terms."""
    lines = [
        "# The perception criterion: which reading reproduces the paper's perception observations",
        "",
        "Written by `python -m lavqa_sumo.calibrate_perception` (calibration seed 777). The criterion, as "
        "committed before this run:",
        "",
        *[f"> {line}" if line else ">" for line in CRITERION.format(trials=trials).splitlines()],
        "",
        "## Every candidate evaluated, by total deviation",
        "",
        "| total [s] | kinematics | tracker | perception | process | placement | prediction | horizon [s] "
        "| collided (merge/right/left) | coverage 95% | order |",
        "|---:|---|---|---|---|---|---|---:|---|---:|---:|",
    ]
    for r in sorted(records, key=lambda r: (r["total_deviation_s"], r["order"])):
        lines.append(
            f"| {r['total_deviation_s']:.2f} | {r['kinematics']} | {r['tracker']} | {r['perception']} | "
            f"{r['process']} | {r['placement']} | {r['prediction']} | {r['horizon_s']:g} | "
            f"{r['collided_merge']}/{r['collided_right_turn']}/{r['collided_left_turn']} | "
            f"{100 * r['coverage_95']:.1f}% | {r['order']} |"
        )
    lines += [
        "",
        f"## The chosen candidate: {best}",
        "",
        f"The default before this criterion, for reference: {current}.",
        "",
        "| term | ours | paper | source | deviation [s] |",
        "|---|---:|---:|---|---:|",
    ]
    for t in best_terms:
        ours = "missed" if t["kind"] != "missed" and math.isinf(t["ours"]) else f"{t['ours']:.2f}"
        if t["kind"] == "missed":
            ours = f"{100 * t['ours']:.0f}% missed" if not math.isnan(t["ours"]) else "-"
            paper = "missed"
        else:
            paper = f"{t['paper']:+.2f}" if t["kind"] == "gt_cross" else f"{t['paper']:.2f}"
        lines.append(f"| {t['term']} | {ours} | {paper} | {t['line']} | {t['deviation_s']:.2f} |")
    lines.append(f"| **total** | | | | **{total_deviation(best_terms):.2f}** |")
    return "\n".join(lines)
