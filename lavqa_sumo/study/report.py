"""Tables and plots of a sweep, at the edge (pandas and matplotlib live here, not in the core).

* :data:`PAPER_COLLISION_RATES`: the paper's Tables II-IV (collision rate by scenario, latency and
  method), for side-by-side comparison;
* :func:`add_reduction_ratio`: the paper's "Reduction Ratio" column, baseline rate / method rate;
* :func:`add_paired_statistics`: each method against the baseline on the same trials (paired by seed):
  the discordant pairs, McNemar's exact p and a bootstrap 95% interval of the reduction ratio (from the
  whole trials table, or from the pairs alone: :func:`add_paired_statistics_of`);
* :func:`summary_markdown`: ``summary.md``, one table per scenario laid out like Tables II-IV;
* :func:`plot_collision_rates`: ``collision_rate_vs_latency.png``, one panel per scenario, a line per
  method with its Wilson 95% band.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = [
    "PAPER_COLLISION_RATES",
    "PAPER_TABLES",
    "add_reduction_ratio",
    "add_paired_statistics",
    "add_paired_statistics_of",
    "summary_markdown",
    "summary_text",
    "plot_collision_rates",
    "format_ratio",
]

PAPER_COLLISION_RATES = {
    # (scenario, latency_ms, method) -> collision rate; the paper, Tables II (merge), III (right turn)
    # and IV (left turn), CARLA Town03, 100 trials each
    ("merge", 200, "baseline"): 1.00,
    ("merge", 200, "lavqa"): 0.160,
    ("merge", 300, "baseline"): 1.00,
    ("merge", 300, "lavqa"): 0.370,
    ("merge", 400, "baseline"): 1.00,
    ("merge", 400, "lavqa"): 0.660,
    ("right_turn", 200, "baseline"): 0.808,
    ("right_turn", 200, "lavqa"): 0.090,
    ("right_turn", 300, "baseline"): 0.828,
    ("right_turn", 300, "lavqa"): 0.340,
    ("right_turn", 400, "baseline"): 0.973,
    ("right_turn", 400, "lavqa"): 0.728,
    ("left_turn", 200, "baseline"): 0.460,
    ("left_turn", 200, "lavqa"): 0.120,
    ("left_turn", 300, "baseline"): 0.490,
    ("left_turn", 300, "lavqa"): 0.163,
    ("left_turn", 400, "baseline"): 0.538,
    ("left_turn", 400, "lavqa"): 0.371,
}
PAPER_TABLES = {
    "merge": "Table II (opposite-direction merge)",
    "right_turn": "Table III (right turn)",
    "left_turn": "Table IV (left turn)",
}
METHOD_LABELS = {
    "proceed": "Proceed (no operator)",
    "baseline": "Baseline VQA",
    "lavqa": "LAVQA",
    "zero_latency": "Zero latency (oracle)",
    "ttc": "TTC(t) operator",
    "ttc_lavqa": "TTC(t + tau) operator",
}


def format_ratio(r: float) -> str:
    """``"2.70x"``; ``"-"`` when undefined (both rates 0), ``"inf"`` when only the method's rate is 0."""
    if r is None or (isinstance(r, float) and math.isnan(r)):
        return "-"
    if math.isinf(r):
        return "inf"
    return f"{r:.2f}x"


def add_reduction_ratio(summary):
    """Adds ``reduction_ratio`` = baseline's collision rate / the method's, per scenario and latency.

    1 for the baseline itself (the paper's "1x"); NaN where the scenario and latency have no baseline
    row, or where both rates are 0; inf where only the method's rate is 0.
    """
    summary = summary.copy()
    ratios = []
    for _, row in summary.iterrows():
        base = summary[
            (summary["scenario"] == row["scenario"])
            & (summary["latency_ms"] == row["latency_ms"])
            & (summary["method"] == "baseline")
        ]
        if base.empty:
            ratios.append(math.nan)
            continue
        b, m = float(base["collision_rate"].iloc[0]), float(row["collision_rate"])
        if math.isnan(b) or math.isnan(m) or (b == 0 and m == 0):
            ratios.append(math.nan)
        elif m == 0:
            ratios.append(math.inf)
        else:
            ratios.append(b / m)
    summary["reduction_ratio"] = ratios
    return summary


PAIRED_COLUMNS = ("baseline_only_collisions", "method_only_collisions", "mcnemar_p", "ratio_ci_low", "ratio_ci_high")
"""The columns :func:`add_paired_statistics` adds (NaN on the baseline's own rows and without a baseline)."""


def add_paired_statistics(summary, trials):
    """Adds, per row, the method against the baseline of its scenario and latency on the trials both ran
    without error, paired by trial (same seed): the discordant pairs (``baseline_only_collisions``,
    ``method_only_collisions``), McNemar's exact two-sided p (``mcnemar_p``) and a percentile bootstrap
    95% interval of the reduction ratio (``ratio_ci_low``, ``ratio_ci_high``), seeded per row
    (:data:`lavqa_sumo.study.stats.BOOTSTRAP_SEED` and the row's scenario, latency and method).
    ``trials``: the whole trials table (pandas DataFrame); :func:`add_paired_statistics_of` takes the
    pairs instead.
    """
    ok = trials[trials["error"].fillna("") == ""]

    def pairs(scenario, latency_ms, method):
        same = ok[(ok["scenario"] == scenario) & (ok["latency_ms"] == latency_ms)]
        base = same[same["method"] == "baseline"][["trial", "collided"]]
        own = same[same["method"] == method][["trial", "collided"]]
        paired = base.merge(own, on="trial", suffixes=("_base", "_method"))
        return paired["collided_base"].astype(bool).to_numpy(), paired["collided_method"].astype(bool).to_numpy()

    return add_paired_statistics_of(summary, pairs)


def add_paired_statistics_of(summary, pairs):
    """:func:`add_paired_statistics` with the pairs given by ``pairs(scenario, latency_ms, method)``:
    ``(baseline_hits, method_hits)``, numpy bool arrays of the trials both ran without error, in the
    baseline's trial order."""
    import numpy as np

    from lavqa_sumo.study.stats import BOOTSTRAP_SEED, bootstrap_ratio_ci, mcnemar_exact_p

    summary = summary.copy()
    out = {c: [] for c in PAIRED_COLUMNS}
    for _, row in summary.iterrows():
        values = dict.fromkeys(PAIRED_COLUMNS, math.nan)
        if row["method"] != "baseline":
            b_hit, m_hit = pairs(row["scenario"], row["latency_ms"], row["method"])
            if len(b_hit):
                b, c = int((b_hit & ~m_hit).sum()), int((m_hit & ~b_hit).sum())
                key = f"{row['scenario']}|{float(row['latency_ms']):g}|{row['method']}".encode()
                rng = np.random.default_rng(np.random.SeedSequence([BOOTSTRAP_SEED, len(key), *key]))
                lo, hi = bootstrap_ratio_ci(b_hit, m_hit, rng)
                values = {
                    "baseline_only_collisions": b,
                    "method_only_collisions": c,
                    "mcnemar_p": mcnemar_exact_p(b, c),
                    "ratio_ci_low": lo,
                    "ratio_ci_high": hi,
                }
        for col in PAIRED_COLUMNS:
            out[col].append(values[col])
    import pandas as pd

    for col in PAIRED_COLUMNS:
        if col.endswith("_collisions"):  # counts stay integers, empty on the baseline's rows
            summary[col] = pd.array([None if v != v else v for v in out[col]], dtype="Int64")
        else:
            summary[col] = out[col]
    return summary


def _pct(v: float) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f}%"


def _ratio_ci(r) -> str:
    lo, hi = r.get("ratio_ci_low", math.nan), r.get("ratio_ci_high", math.nan)
    return "-" if math.isnan(lo) else f"{format_ratio(lo)}-{format_ratio(hi)}"


def _mcnemar(r) -> str:
    p = r.get("mcnemar_p", math.nan)
    if math.isnan(p):
        return "-"
    return f"{p:.3g} ({int(r['baseline_only_collisions'])}/{int(r['method_only_collisions'])})"


def _whom(r) -> str:
    """``obstacle 70, passenger 8, pedestrian 2``: the first contacts of a summary row."""
    import json

    parts = [f"obstacle {int(r['collisions_obstacle'])}"]
    parts += [f"{k} {v}" for k, v in json.loads(r["collisions_others"] or "{}").items()]
    return ", ".join(parts)


def summary_markdown(summary, title: str = "Collision rates by latency and method") -> str:
    """``summary.md``: per scenario a table like the paper's Tables II-IV, with the paper's numbers beside."""
    if "reduction_ratio" not in summary:
        summary = add_reduction_ratio(summary)
    lines = [
        f"# {title}",
        "",
        "Collision rate over the trials of each row with its Wilson 95% interval; reduction ratio = "
        "baseline rate / method rate (the paper's column), with a bootstrap 95% interval over the trials "
        "paired by seed; McNemar p = exact two-sided test of the method against the baseline on the same "
        "trials (discordant pairs: baseline only / method only); completed = reached the end of the "
        "reference without a collision; braked = a stop answer took effect; deadlocked = neither collided "
        "nor completed by the time limit (a yield never released); time lost = mean time to complete "
        "less the reference's duration, over the completed trials. `zero_latency` ignores the latency of "
        "its row (tau = 0). Paper: the paper's Tables II-IV (CARLA).",
        "",
    ]
    order = {m: i for i, m in enumerate(dict.fromkeys(summary["method"]))}
    whom = "collisions_others" in summary
    if whom:
        lines[-2] += (
            " Hit first: whom the ego's first contact was with, the designated obstacle or another road "
            "user by its class."
        )
    for sc, g in summary.groupby("scenario", sort=False):
        g = g.assign(_m=g["method"].map(order)).sort_values(["latency_ms", "_m"], kind="stable")
        lines += [
            f"## {sc}" + (f" (paper: {PAPER_TABLES[sc]})" if sc in PAPER_TABLES else ""),
            "",
            "| Latency (ms) | Method | Collision rate | 95% CI | Reduction ratio | Ratio 95% CI | McNemar p "
            "(discordant) | Completed | Braked | Deadlocked | Time lost | Paper |" + (" Hit first |" if whom else ""),
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|" + ("---|" if whom else ""),
        ]
        for _, r in g.iterrows():
            paper = PAPER_COLLISION_RATES.get((sc, int(r["latency_ms"]), r["method"]))
            t = r.get("mean_time_lost_s", math.nan)
            lines.append(
                f"| {r['latency_ms']:g} | {METHOD_LABELS.get(r['method'], r['method'])} | "
                f"{_pct(r['collision_rate'])} ({int(r['collisions'])}/{int(r['trials'])}) | "
                f"{_pct(r['ci_low'])}-{_pct(r['ci_high'])} | {format_ratio(r['reduction_ratio'])} | "
                f"{_ratio_ci(r)} | {_mcnemar(r)} | {_pct(r['completion_rate'])} | "
                f"{_pct(r.get('braked_rate', math.nan))} | {_pct(r.get('deadlock_rate', math.nan))} | "
                f"{'-' if math.isnan(t) else f'{t:.2f} s'} | "
                f"{_pct(paper) if paper is not None else ''} |" + (f" {_whom(r)} |" if whom else "")
            )
        lines.append("")
    return "\n".join(lines)


def summary_text(summary) -> str:
    """The summary as a plain-text table (the sweep prints it): per scenario, latency and method the
    trials, collisions, collision rate and its interval, reduction ratio, McNemar p and completion rate."""
    cols = [
        "scenario",
        "latency_ms",
        "method",
        "trials",
        "collisions",
        "collision_rate",
        "ci_low",
        "ci_high",
        "reduction_ratio",
        "mcnemar_p",
        "completion_rate",
    ]
    table = summary[cols].copy()
    for c in ("collision_rate", "ci_low", "ci_high", "completion_rate"):
        table[c] = table[c].map(lambda v: f"{v:.1%}")
    table["reduction_ratio"] = table["reduction_ratio"].map(format_ratio)
    table["mcnemar_p"] = table["mcnemar_p"].map(lambda v: "-" if v != v else f"{v:.3g}")
    return table.to_string(index=False)


def plot_collision_rates(summary, path: Path) -> None:
    """``collision_rate_vs_latency.png``: one panel per scenario, a line per method with its 95% band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(summary["scenario"]))
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.2 * len(scenarios), 3.6), sharey=True, squeeze=False)
    colours = {
        "proceed": "#7f7f7f",
        "baseline": "#d62728",
        "lavqa": "#1f77b4",
        "zero_latency": "#2ca02c",
        "ttc": "#ff7f0e",
        "ttc_lavqa": "#9467bd",
    }
    for ax, sc in zip(axes[0], scenarios):
        g = summary[summary["scenario"] == sc]
        for m, gm in g.groupby("method", sort=False):
            gm = gm.sort_values("latency_ms")
            c = colours.get(m)
            ax.plot(gm["latency_ms"], 100 * gm["collision_rate"], marker="o", color=c, label=METHOD_LABELS.get(m, m))
            ax.fill_between(gm["latency_ms"], 100 * gm["ci_low"], 100 * gm["ci_high"], color=c, alpha=0.15, lw=0)
        paper = [(lat, m, v) for (s, lat, m), v in PAPER_COLLISION_RATES.items() if s == sc]
        for m in ("baseline", "lavqa"):
            pts = sorted((lat, v) for lat, mm, v in paper if mm == m)
            if pts:
                ax.plot(
                    [p[0] for p in pts],
                    [100 * p[1] for p in pts],
                    ls=":",
                    marker="x",
                    color=colours[m],
                    alpha=0.8,
                    label=f"paper: {METHOD_LABELS[m]}",
                )
        ax.set_title(sc)
        ax.set_xlabel("decision latency tau [ms]")
        ax.set_ylim(-2, 102)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("collision rate [%]")
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
