"""The risk signals as yield triggers, compared as detectors: ROC, AUC and lead time (issue 16).

On ``proceed`` trials (the ego never yields, so the signal is what an operator would see before any
answer), every ``every_s`` of the approach window, four signals are evaluated from the tracked obstacle:

* ``licp_now``: LICP(t, 0), what the baseline operator perceives;
* ``licp_tau``: LICP(t, tau), what the LAVQA operator perceives;
* ``ttc_now``: TTC(t), the time to collision the ``ttc`` operator perceives;
* ``ttc_tau``: TTC(t + tau) from the same mixture prediction (``ttc_lavqa``).

The ground truth of a trial is "this trial collides under proceed". A trial's score is the signal's
most alarming value in its window, from the approach window's opening (``approach_s`` before the
maneuver) until the collision (colliding trials) or the maneuver's end: the largest LICP, the smallest
TTC (score = -TTC). The ROC is over the thresholds of the score; AUC by the Mann-Whitney statistic (ties
count half). At a fixed false-alarm rate (``far``: the share of non-colliding trials the trigger fires
on) the threshold is the score's ``1 - far`` quantile among the non-colliding trials; for each colliding
trial it fires on, the lead time is the collision time minus the first time the signal crossed that
threshold, and the lead after the latency is that minus tau (how long before the contact the answer
could take effect). Because every signal is at its extreme just before a contact, the AUC over the whole
window is near 1 for all four; the discriminating figures are "in time": the AUC with a colliding trial's
signal counted only up to tau before its collision (:func:`in_time_scores`), and the share of colliding
trials a trigger at the fixed false-alarm rate catches at least tau before the contact (``in_time_rate``).
Pure numpy here; :mod:`lavqa_sumo.roc` runs the trials and writes the tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["SIGNALS", "TrialSignals", "auc", "roc_curve", "at_false_alarm_rate", "trial_score", "in_time_scores"]

SIGNALS = ("licp_now", "licp_tau", "ttc_now", "ttc_tau")
"""The four triggers, in the tables' order."""
HIGHER_IS_RISK = {"licp_now": True, "licp_tau": True, "ttc_now": False, "ttc_tau": False}


@dataclass(frozen=True)
class TrialSignals:
    """One proceed trial's signals: times ``t_s`` (K,) and per signal (K,) values; ``collision_s`` NaN
    when it does not collide."""

    scenario: str
    trial: int
    latency_ms: float
    t_s: np.ndarray
    values: dict
    collision_s: float

    @property
    def collided(self) -> bool:
        return not math.isnan(self.collision_s)


def _risk(signal: str, v: np.ndarray) -> np.ndarray:
    """Higher is riskier: LICP as it is, TTC negated (inf -> -inf: never alarming)."""
    v = np.asarray(v, dtype=float)
    return v if HIGHER_IS_RISK[signal] else -v


def trial_score(ts: TrialSignals, signal: str, until_s: float = math.inf) -> float:
    """The trial's most alarming value of ``signal`` in its window, up to ``until_s`` (-inf when never
    evaluated there)."""
    r = _risk(signal, ts.values[signal])[ts.t_s <= until_s + 1e-9]
    r = r[~np.isnan(r)]
    return float(r.max()) if r.size else -math.inf


def in_time_scores(trials: list[TrialSignals], signal: str, latency_s: float) -> tuple[list, list]:
    """``(colliding, non-colliding)`` scores counting a colliding trial's signal only up to ``tau`` before
    its collision: an alarm later than that cannot take effect before the contact."""
    pos = [trial_score(t, signal, t.collision_s - latency_s) for t in trials if t.collided]
    neg = [trial_score(t, signal) for t in trials if not t.collided]
    return pos, neg


def auc(scores_pos, scores_neg) -> float:
    """Area under the ROC: P(score of a colliding trial > that of a non-colliding one), ties half."""
    p, n = np.asarray(scores_pos, float), np.asarray(scores_neg, float)
    if p.size == 0 or n.size == 0:
        return math.nan
    greater = (p[:, None] > n[None, :]).sum()
    ties = (p[:, None] == n[None, :]).sum()
    return float((greater + 0.5 * ties) / (p.size * n.size))


def roc_curve(scores_pos, scores_neg) -> tuple[np.ndarray, np.ndarray]:
    """``(false_alarm_rate, detection_rate)`` over every threshold (fires when score >= threshold),
    from (0, 0) to (1, 1)."""
    p, n = np.asarray(scores_pos, float), np.asarray(scores_neg, float)
    thresholds = np.unique(np.concatenate([p, n]))[::-1]
    fpr = [0.0] + [float((n >= th).mean()) if n.size else math.nan for th in thresholds]
    tpr = [0.0] + [float((p >= th).mean()) if p.size else math.nan for th in thresholds]
    return np.asarray(fpr + [1.0]), np.asarray(tpr + [1.0])


def at_false_alarm_rate(trials: list[TrialSignals], signal: str, far: float, latency_s: float) -> dict:
    """The trigger at false-alarm rate ``far``: its threshold, the detection rate it reaches, and the
    colliding trials' median lead time (and lead after the latency) at that threshold."""
    neg = np.array([trial_score(t, signal) for t in trials if not t.collided])
    pos_trials = [t for t in trials if t.collided]
    if neg.size == 0 or not pos_trials:
        nan = math.nan
        return {"threshold": nan, "detection_rate": nan, "lead_s": nan, "lead_after_tau_s": nan, "in_time_rate": nan}
    finite = neg[np.isfinite(neg)]
    # the smallest threshold that fires on at most a share far of the non-colliding trials
    th = float(np.quantile(finite, 1.0 - far, method="higher")) if finite.size else math.inf
    if (neg >= th).mean() > far:
        th = np.nextafter(th, math.inf)
    leads: list[float] = []
    for t in pos_trials:
        r = _risk(signal, t.values[signal])
        hit = np.flatnonzero(r >= th)
        if hit.size:
            leads.append(t.collision_s - float(t.t_s[hit[0]]))
    thr = th if HIGHER_IS_RISK[signal] else -th
    return {
        "threshold": float(thr),
        "false_alarm_rate": float((neg >= th).mean()),
        "detection_rate": len(leads) / len(pos_trials),
        "lead_s": float(np.median(leads)) if leads else math.nan,
        "lead_after_tau_s": float(np.median(leads)) - latency_s if leads else math.nan,
        "in_time_rate": sum(lead >= latency_s for lead in leads) / len(pos_trials),
    }
