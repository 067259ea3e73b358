"""Is the predictor calibrated to the obstacle it predicts? Coverage of the predicted 95% region, and the
perceived risk's lead time before a collision (``python -m lavqa_sumo.calibration`` prints the tables).

Coverage: on ``proceed`` trials with the EKF recorded, every ``every_s`` the mixture prediction from the
estimate at ``t`` (:func:`lavqa_sumo.risk.prediction.predict_mixture`, the scenario's prediction spec) is
compared with the obstacle's true centre at ``t + h``: inside when the mixture's density there is at
least the density level that holds 95% of its mass (the highest-density region of the position
marginal, found from ``n_samples`` seeded draws of the mixture). A calibrated predictor has about 95%
inside at every ``h``.

Lead time: on the ``proceed`` trials that collide, the time from the perceived risk's first crossing of
lambda to the collision: the baseline's ``LICP(t, 0)`` and LAVQA's ``LICP(t, tau)``, each at the
operator's horizon.

The perception check (:mod:`lavqa_sumo.study.perception_check`): on the same trials, when the ground
truth's risk crosses lambda relative to the maneuver's start, and the latency-agnostic view's detection
delays (fresh and stale views) per latency, at the paper's text's horizon and the co-author's harness's,
beside the paper's statements (l.543-556).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from lavqa_sumo.decision.methods import OperatorSpec
from lavqa_sumo.risk.prediction import predict_mixture
from lavqa_sumo.scenario.load import Scenario
from lavqa_sumo.sim.boundary import Simulator
from lavqa_sumo.sim.network import load_road_graph
from lavqa_sumo.study.analysis import study_trial
from lavqa_sumo.study.perception_check import perception_markdown, perception_rows
from lavqa_sumo.study.trial import TrialResult, trial_seed

__all__ = [
    "inside_hdr",
    "coverage_rows",
    "lead_time_rows",
    "calibration_trial",
    "calibration_tables",
    "calibration_markdown",
    "write_calibration",
]


def _mixture_xy_density(points, weights, means, covs):
    """Density of a 2-D Gaussian mixture at ``points`` (N, 2); means (J, 2), covs (J, 2, 2)."""
    dens = np.zeros(len(points))
    for w, m, c in zip(weights, means, covs):
        c = c + 1e-9 * np.eye(2)
        inv = np.linalg.inv(c)
        d = points - m
        q = np.einsum("ni,ij,nj->n", d, inv, d)
        dens += w * np.exp(-0.5 * q) / (2 * math.pi * math.sqrt(np.linalg.det(c)))
    return dens


def inside_hdr(point, weights, means, covs, rng: np.random.Generator, level: float = 0.95, n_samples: int = 4000):
    """Whether ``point`` (2,) lies in the ``level`` highest-density region of a 2-D Gaussian mixture."""
    weights = np.asarray(weights, dtype=float)
    counts = rng.multinomial(n_samples, weights / weights.sum())
    samples = np.concatenate(
        [rng.multivariate_normal(m, c + 1e-9 * np.eye(2), size=n) for m, c, n in zip(means, covs, counts) if n]
    )
    threshold = np.quantile(_mixture_xy_density(samples, weights, means, covs), 1.0 - level)
    return bool(_mixture_xy_density(np.asarray(point, dtype=float)[None], weights, means, covs)[0] >= threshold)


def calibration_trial(simulator: Simulator, scenario: Scenario, trial: int, seed: int, operator=None) -> TrialResult:
    """A ``proceed`` trial of the study's seeds with the EKF and LICP(t, tau) for tau = 0-400 ms recorded
    (:func:`lavqa_sumo.study.analysis.study_trial`, over the operator's horizon)."""
    return study_trial(
        simulator, scenario, trial, trial_seed(seed, scenario.name, trial), operator or OperatorSpec()
    ).result


def coverage_rows(
    scenario: Scenario, result: TrialResult, trial: int, horizons_s, every_s: float, rng: np.random.Generator
) -> list[dict]:
    """One row per (prediction time, horizon) of a trial: whether the truth was in the 95% region."""
    est, cov, truth = result.series("estimate"), result.series("estimate_cov"), result.obstacle_pose
    graph = load_road_graph(scenario.network)
    step = result.reference.step_s
    every = max(1, int(round(every_s / step)))
    rows = []
    for k in range(0, len(est), every):
        if np.isnan(est[k, 0]):
            continue
        lane = graph.match(*est[k, :3])
        paths = graph.paths(lane) if lane else ()
        for h in horizons_s:
            j = k + int(round(h / step))
            if j >= len(truth) or np.isnan(truth[j, 0]):
                continue
            mix = predict_mixture(est[k], cov[k], paths, np.array([h]), scenario.spec.prediction)
            means, covs = mix.means[:, 0, :2], mix.covs[:, 0, :2, :2]
            inside = inside_hdr(truth[j, :2], mix.weights, means, covs, rng)
            err = float(np.min(np.hypot(*(means - truth[j, :2]).T)))
            rows.append(
                {
                    "scenario": scenario.name,
                    "trial": trial,
                    "t_s": round(k * step, 6),
                    "horizon_s": float(h),
                    "inside_95": inside,
                    "nearest_mode_error_m": err,
                    "position_sd_m": float(np.sqrt(np.max(np.linalg.eigvalsh(covs[int(np.argmax(mix.weights))])))),
                }
            )
    return rows


def lead_time_rows(scenario: Scenario, result: TrialResult, trial: int, operator: OperatorSpec) -> list[dict]:
    """Per latency recorded in ``result.licp``: the time from the perceived risk's first crossing of lambda
    (before the collision) to the collision; none for a trial without a collision."""
    row = result.row
    if not row["collided"]:
        return []
    step = result.reference.step_s
    k_hit = int(round(row["collision_time_s"] / step))
    licp = result.series("licp")
    out = []
    for i, tau in enumerate(result.risk_taus_s):
        curve = licp[: k_hit + 1, i]
        above = np.flatnonzero(np.nan_to_num(curve, nan=0.0) > operator.risk_threshold)
        out.append(
            {
                "scenario": scenario.name,
                "trial": trial,
                "perceived_tau_s": float(tau),
                "collision_time_s": row["collision_time_s"],
                "lead_time_s": (k_hit - above[0]) * step if above.size else math.nan,
            }
        )
    return out


def calibration_tables(simulator: Simulator, scenarios, trials: int, seed: int, horizons_s, operator: OperatorSpec):
    """``trials`` calibration trials per scenario: ``(coverage, leads, perception)``, the rows of
    :func:`coverage_rows` (every 0.5 s), :func:`lead_time_rows` and
    :func:`lavqa_sumo.study.perception_check.perception_rows` as pandas DataFrames."""
    import pandas as pd

    cov_rows, lead_rows, seen_rows = [], [], []
    for sc in scenarios:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 7]))
        for i in range(trials):
            st = study_trial(simulator, sc, i, trial_seed(seed, sc.name, i), operator)
            cov_rows += coverage_rows(sc, st.result, i, horizons_s, 0.5, rng)
            lead_rows += lead_time_rows(sc, st.result, i, operator)
            seen_rows += perception_rows(st, operator.rise_threshold, operator.risk_threshold)
    coverage, leads, perception = pd.DataFrame(cov_rows), pd.DataFrame(lead_rows), pd.DataFrame(seen_rows)
    if leads.empty:
        leads = pd.DataFrame(columns=["scenario", "trial", "perceived_tau_s", "collision_time_s", "lead_time_s"])
    return coverage, leads, perception


def calibration_markdown(coverage, leads, lam: float, horizon_s: float, perception=None, rise: float = 0.01) -> str:
    """The tables: coverage per scenario and horizon, lead times per scenario and perceived tau, and (with
    ``perception``) the perception check's two."""
    lines = [
        "# Calibration of the prediction, and the perceived risk's lead time",
        "",
        "Share of the obstacle's true future centre inside the predicted 95% region (target 90-98%), "
        "over every 0.5 s of the `proceed` trials; median error of the nearest mode and median predicted "
        "position sd.",
        "",
        "| scenario | horizon [s] | predictions | inside 95% region | median error [m] | median sd [m] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for (sc, h), g in coverage.groupby(["scenario", "horizon_s"], sort=False):
        lines.append(
            f"| {sc} | {h:g} | {len(g)} | {100 * g['inside_95'].mean():.1f}% | "
            f"{g['nearest_mode_error_m'].median():.2f} | {g['position_sd_m'].median():.2f} |"
        )
    lines += [
        "",
        f"Lead time of the perceived risk (LICP at the operator's horizon {horizon_s:g} s) crossing "
        f"lambda = {lam:g} before the collision, over the `proceed` trials that collide. tau 0 is what "
        "the baseline perceives.",
        "",
        "| scenario | perceived tau [s] | collisions | crossed | lead time median [s] | min-max [s] |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for (sc, tau), g in leads.groupby(["scenario", "perceived_tau_s"], sort=False):
        x = g["lead_time_s"].dropna()
        rng = f"{x.min():.2f}-{x.max():.2f}" if len(x) else "-"
        med = f"{x.median():.2f}" if len(x) else "-"
        lines.append(f"| {sc} | {tau:g} | {len(g)} | {len(x)} | {med} | {rng} |")
    if perception is not None:
        lines += ["", perception_markdown(perception, rise, lam)]
    return "\n".join(lines)


def write_calibration(out: Path, coverage, leads, markdown: str, settings: dict, perception=None) -> None:
    """Write ``coverage.csv``, ``lead_times.csv``, ``perception_check.csv`` (with ``perception``),
    ``calibration.md`` and ``config.json`` (``settings``)."""
    from lavqa_sumo.core.files import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    if perception is not None:
        atomic_write_text(out / "perception_check.csv", perception.to_csv(index=False))
    atomic_write_text(out / "coverage.csv", coverage.to_csv(index=False))
    atomic_write_text(out / "lead_times.csv", leads.to_csv(index=False))
    atomic_write_text(out / "calibration.md", markdown + "\n")
    atomic_write_text(out / "config.json", json.dumps(settings, indent=2) + "\n")
