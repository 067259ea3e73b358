"""``python -m lavqa_sumo.roc``: is LICP a better yield trigger than TTC under latency? (issue 16)

Runs ``proceed`` trials of the paper's three scenarios (the evaluation seed's trials, the same as the
sweep's), evaluates LICP(t, 0), LICP(t, tau), TTC(t) and TTC(t + tau) every 0.1 s of each trial's
approach window from the tracked obstacle, and writes into ``--out`` (default ``results/roc``):

* ``roc.csv`` / ``roc.md``: per scenario, latency and signal the AUC against "collides under proceed",
  and at a false-alarm rate of ``--far`` the detection rate and the median lead time before the
  collision (and after the latency);
* ``roc.png``: the ROC curves, a panel per scenario and latency;
* ``config.json``: the effective settings.

The analysis is :mod:`lavqa_sumo.study.roc`. Exit codes: 0 done, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from lavqa_sumo.core.config import InputError
from lavqa_sumo.core.resources import PAPER_SCENARIOS
from lavqa_sumo.study.roc import (
    SIGNALS,
    TrialSignals,
    at_false_alarm_rate,
    auc,
    in_time_scores,
    roc_curve,
    trial_score,
)

__all__ = ["main", "roc_trial"]

PROG = "python -m lavqa_sumo.roc"
EVERY_S = 0.1
"""The signals every 0.1 s (the question cadence)."""
SIGNAL_LABELS = {
    "licp_now": "LICP(t, 0)",
    "licp_tau": "LICP(t, tau)",
    "ttc_now": "TTC(t)",
    "ttc_tau": "TTC(t + tau)",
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


def _markdown(rows: list[dict], far: float, argv) -> str:
    lines = [
        '# The risk signals as yield triggers: ROC against "collides under proceed"',
        "",
        f"AUC (in time: a colliding trial's signal counted only up to tau before its collision); at a "
        f"false-alarm rate of {far:.0%} of the non-colliding trials: the detection rate, the share detected "
        "at least tau before the collision (in time), and the median lead time before the collision "
        "(after the latency: minus tau). "
        f"Written by `{PROG} {' '.join(argv)}`.",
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


def _figure(curves: dict, rows: list[dict], path: Path) -> None:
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


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scenario", nargs="+", default=list(PAPER_SCENARIOS))
    p.add_argument("--latency-ms", nargs="+", type=float, default=[200.0, 300.0, 400.0])
    p.add_argument("--trials", type=int, default=100)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--horizon-s", type=float, default=0.4, help="LICP's horizon (default: the paper's 0.4 s)")
    p.add_argument("--far", type=float, default=0.1, help="the false-alarm rate of the lead times (default 0.1)")
    p.add_argument("--approach-s", type=float, default=3.0, help="the approach window's opening before the maneuver")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default="results/roc")
    args = p.parse_args(argv)
    try:
        if not 1 <= args.trials <= 100_000:
            raise InputError(f"--trials: must be in [1, 100000], got {args.trials}")
        if not 0 < args.far < 1:
            raise InputError(f"--far: must be in (0, 1), got {args.far:g}")
        if not 0.01 <= args.horizon_s <= 10:
            raise InputError(f"--horizon-s: must be in [0.01, 10] s, got {args.horizon_s:g}")
        if any(not 0 < v <= 60_000 for v in args.latency_ms):
            raise InputError("--latency-ms: every latency must be in (0, 60000] ms")
        from lavqa_sumo.scenario.load import load_scenario

        for s in args.scenario:
            load_scenario(s)
    except InputError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    from lavqa_sumo.study.executor import run_isolated

    jobs = [
        {
            "scenario": s,
            "trial": i,
            "seed": args.seed,
            "taus_s": [v / 1000.0 for v in args.latency_ms],
            "horizon_s": args.horizon_s,
            "approach_s": args.approach_s,
        }
        for s in args.scenario
        for i in range(args.trials)
    ]
    results: list[dict | None] = [None] * len(jobs)
    errors: list[str] = []

    def done(i, value, error):
        if error is not None:
            errors.append(f"{jobs[i]['scenario']} trial {jobs[i]['trial']}: {error}")
        results[i] = value

    run_isolated(jobs, roc_trial, done, workers=args.workers)
    if errors:
        print(f"{PROG}: {len(errors)} trials failed; first: {errors[0]}", file=sys.stderr)
        return 1
    rows, curves = analyse([r for r in results if r is not None], args.latency_ms, args.far)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import pandas as pd

    from lavqa_sumo.core.files import atomic_write_text

    atomic_write_text(out / "roc.csv", pd.DataFrame(rows).to_csv(index=False))
    atomic_write_text(out / "roc.md", _markdown(rows, args.far, argv))
    atomic_write_text(out / "config.json", json.dumps({"argv": argv, **vars(args)}, indent=2) + "\n")
    _figure(curves, rows, out / "roc.png")
    print((out / "roc.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
