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
The analysis is pure numpy; :func:`roc_trial` runs one trial's signals (libsumo, in a worker process),
:func:`run_roc` all of them, :func:`analyse` and :func:`write_roc` the tables and the figure
(``python -m lavqa_sumo.roc``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "SIGNALS",
    "SIGNAL_LABELS",
    "TrialSignals",
    "auc",
    "roc_curve",
    "at_false_alarm_rate",
    "trial_score",
    "in_time_scores",
    "roc_trial",
    "run_roc",
    "analyse",
    "roc_markdown",
    "write_roc",
]

SIGNALS = ("licp_now", "licp_tau", "ttc_now", "ttc_tau")
"""The four triggers, in the tables' order."""
HIGHER_IS_RISK = {"licp_now": True, "licp_tau": True, "ttc_now": False, "ttc_tau": False}
EVERY_S = 0.1
"""The signals every 0.1 s (the question cadence)."""
SIGNAL_LABELS = {
    "licp_now": "LICP(t, 0)",
    "licp_tau": "LICP(t, tau)",
    "ttc_now": "TTC(t)",
    "ttc_tau": "TTC(t + tau)",
}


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


def roc_trial(job: dict) -> dict:
    """One proceed trial's signals (in a worker process): LICP from the trial's own series, TTC from
    its steps."""
    from lavqa_sumo.ego.control import Limits
    from lavqa_sumo.risk.licp import LICPSpec
    from lavqa_sumo.risk.ttc import TTCSpec, time_to_collision
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import STEP_S, TrialConfig, run_trial, trial_seed

    sc = load_scenario(job["scenario"])
    taus = (0.0, *job["taus_s"])
    every = int(round(EVERY_S / STEP_S))
    et = sc.ego_type
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    ttc_spec = TTCSpec()
    ttc_rows: dict[int, list[float]] = {}

    def on_step(v) -> None:
        if v.k % every or v.users is None:
            return
        vals = []
        for tau in taus:
            obstacles = [u.get() for u in v.users(tau + ttc_spec.horizon_s)]
            vals.append(
                time_to_collision(
                    tau, v.reference, v.state, v.plan, limits, v.ego.size, obstacles, ttc_spec, sc.spec.prediction
                )
                if obstacles
                else math.inf
            )
        ttc_rows[v.k] = vals

    seed = trial_seed(job["seed"], sc.name, job["trial"])
    config = TrialConfig(
        "proceed",
        0.0,
        job["trial"],
        seed,
        risk_taus_s=taus,
        risk_every_steps=every,
        licp_spec=LICPSpec(horizon_steps=int(round(job["horizon_s"] / STEP_S)), step_s=STEP_S),
        on_step=on_step,
    )
    r = run_trial(process_simulator(), sc, config)
    ref = r.reference
    start = max(0, ref.maneuver_start_step - int(round(job["approach_s"] / STEP_S)))
    hit = r.row["collision_time_s"]
    end = int(round(hit / STEP_S)) if r.row["collided"] else ref.maneuver_end_step
    series = r.series("licp")
    ks = [k for k in range(start, min(end, len(series) - 1) + 1) if k % every == 0 and k in ttc_rows]
    licp = series[ks] if ks else np.zeros((0, len(taus)))
    ttc = np.array([ttc_rows[k] for k in ks]).reshape(len(ks), len(taus))
    return {
        "scenario": sc.name,
        "trial": job["trial"],
        "t_s": [k * STEP_S for k in ks],
        "licp": licp.tolist(),
        "ttc": np.where(np.isinf(ttc), 1e9, ttc).tolist(),
        "collision_s": float(hit) if r.row["collided"] else math.nan,
        "taus_s": list(taus),
    }


def run_roc(scenarios, trials: int, seed: int, latencies_ms, horizon_s: float, approach_s: float, workers: int):
    """Every trial's signals (:func:`roc_trial`, ``workers`` worker processes): ``(results, errors)``, the
    results of the trials that ran and one line per trial that failed."""
    from lavqa_sumo.study.executor import run_isolated

    jobs = [
        {
            "scenario": s,
            "trial": i,
            "seed": seed,
            "taus_s": [v / 1000.0 for v in latencies_ms],
            "horizon_s": horizon_s,
            "approach_s": approach_s,
        }
        for s in scenarios
        for i in range(trials)
    ]
    results: list[dict | None] = [None] * len(jobs)
    errors: list[str] = []

    def done(i, value, error):
        if error is not None:
            errors.append(f"{jobs[i]['scenario']} trial {jobs[i]['trial']}: {error}")
        results[i] = value

    run_isolated(jobs, roc_trial, done, workers=workers)
    return [r for r in results if r is not None], errors


def _signals(result: dict, j: int, latency_ms: float) -> TrialSignals:
    licp, ttc = np.asarray(result["licp"], float), np.asarray(result["ttc"], float)
    ttc = np.where(ttc >= 1e9, np.inf, ttc)
    values = {"licp_now": licp[:, 0], "licp_tau": licp[:, j], "ttc_now": ttc[:, 0], "ttc_tau": ttc[:, j]}
    return TrialSignals(
        result["scenario"], result["trial"], latency_ms, np.asarray(result["t_s"]), values, result["collision_s"]
    )


def analyse(results: list[dict], latencies_ms, far: float) -> tuple[list[dict], dict]:
    """The table's rows and, per (scenario, latency, signal), the ROC curve."""
    rows, curves = [], {}
    for name in dict.fromkeys(r["scenario"] for r in results):
        mine = [r for r in results if r["scenario"] == name]
        for j, ms in enumerate(latencies_ms, start=1):
            trials = [_signals(r, j, ms) for r in mine]
            for sig in SIGNALS:
                pos = [trial_score(t, sig) for t in trials if t.collided]
                neg = [trial_score(t, sig) for t in trials if not t.collided]
                at = at_false_alarm_rate(trials, sig, far, ms / 1000.0)
                pos_in_time, neg_in_time = in_time_scores(trials, sig, ms / 1000.0)
                curves[name, ms, sig] = roc_curve(pos_in_time, neg_in_time)
                rows.append(
                    {
                        "scenario": name,
                        "latency_ms": ms,
                        "signal": sig,
                        "trigger": SIGNAL_LABELS[sig],
                        "colliding": len(pos),
                        "not_colliding": len(neg),
                        "auc": round(auc(pos, neg), 4),
                        "auc_in_time": round(auc(pos_in_time, neg_in_time), 4),
                        "false_alarm_rate": round(at.get("false_alarm_rate", math.nan), 4),
                        "threshold": round(at["threshold"], 4),
                        "detection_rate": round(at["detection_rate"], 4),
                        "median_lead_s": round(at["lead_s"], 3),
                        "median_lead_after_tau_s": round(at["lead_after_tau_s"], 3),
                        "in_time_rate": round(at["in_time_rate"], 4),
                    }
                )
    return rows, curves


def roc_markdown(rows: list[dict], far: float, command: str) -> str:
    """``roc.md``: per scenario the table of :func:`analyse`'s rows; ``command`` the command line that wrote it."""
    lines = [
        '# The risk signals as yield triggers: ROC against "collides under proceed"',
        "",
        f"AUC (in time: a colliding trial's signal counted only up to tau before its collision); at a "
        f"false-alarm rate of {far:.0%} of the non-colliding trials: the detection rate, the share detected "
        "at least tau before the collision (in time), and the median lead time before the collision "
        "(after the latency: minus tau). "
        f"Written by `{command}`.",
    ]
    for name in dict.fromkeys(r["scenario"] for r in rows):
        lines += ["", f"## {name}", ""]
        lines += ["| tau [ms] | trigger | AUC | AUC in time | detection | in time | lead [s] | lead after tau [s] |"]
        lines += ["|---:|---|---:|---:|---:|---:|---:|---:|"]
        for r in rows:
            if r["scenario"] == name:
                lines.append(
                    f"| {r['latency_ms']:g} | {r['trigger']} | {r['auc']:.3f} | {r['auc_in_time']:.3f} | "
                    f"{r['detection_rate']:.0%} | {r['in_time_rate']:.0%} | "
                    f"{r['median_lead_s']:.2f} | {r['median_lead_after_tau_s']:.2f} |"
                )
    return "\n".join(lines) + "\n"


def plot_roc(curves: dict, rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["scenario"] for r in rows))
    lats = list(dict.fromkeys(r["latency_ms"] for r in rows))
    aucs = {(r["scenario"], r["latency_ms"], r["signal"]): r["auc_in_time"] for r in rows}
    fig, axes = plt.subplots(len(names), len(lats), figsize=(3.6 * len(lats), 3.4 * len(names)), squeeze=False)
    styles = {"licp_now": ("C0", "--"), "licp_tau": ("C0", "-"), "ttc_now": ("C3", "--"), "ttc_tau": ("C3", "-")}
    for i, name in enumerate(names):
        for j, ms in enumerate(lats):
            ax = axes[i][j]
            for sig in SIGNALS:
                fpr, tpr = curves[name, ms, sig]
                c, ls = styles[sig]
                ax.step(fpr, tpr, where="post", color=c, ls=ls, label=f"{SIGNAL_LABELS[sig]} {aucs[name, ms, sig]:.2f}")
            ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
            ax.set_title(f"{name}, tau {ms:g} ms", fontsize=9)
            ax.set_xlabel("false-alarm rate", fontsize=8)
            ax.set_ylabel("detection rate", fontsize=8)
            ax.legend(fontsize=7, loc="lower right", title="trigger, AUC in time", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_roc(out: Path, rows: list[dict], curves: dict, far: float, command: str, settings: dict) -> Path:
    """Write ``roc.csv``, ``roc.md``, ``config.json`` (``settings``) and ``roc.png`` into ``out``; the
    path of ``roc.md``."""
    import json

    import pandas as pd

    from lavqa_sumo.core.files import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "roc.csv", pd.DataFrame(rows).to_csv(index=False))
    atomic_write_text(out / "roc.md", roc_markdown(rows, far, command))
    atomic_write_text(out / "config.json", json.dumps(settings, indent=2) + "\n")
    plot_roc(curves, rows, out / "roc.png")
    return out / "roc.md"
