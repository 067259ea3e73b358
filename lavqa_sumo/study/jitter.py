"""The jitter study: what jitter in the decision latency does to the baseline and to LAVQA
(``python -m lavqa_sumo.jitter`` runs it).

The paper's study once per lognormal spread sigma of the delay (0: the paper's fixed tau), each a sweep
(a :class:`JitterCell`, folder ``sigma<S>``), and for every sigma > 0 the LAVQA operator who shifts by a
higher quantile of the delay beside the median (0.5, the paper's nominal tau; folder ``sigma<S>_q<Q>``,
method lavqa, compared with the median cell's baseline on the same trials, which drew the same delays).
:func:`jitter_table` combines the cells' trials, :func:`jitter_markdown` and :func:`plot_jitter` show it,
:func:`write_licom_figure` draws the expected LICOM per sigma.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from lavqa_sumo import __version__
from lavqa_sumo.core.config import check
from lavqa_sumo.core.files import atomic_path, atomic_write_text
from lavqa_sumo.study.latency import MAX_SIGMA, QUANTILE_RANGE, LatencySpec
from lavqa_sumo.study.stats import mcnemar_exact_p, wilson_interval
from lavqa_sumo.study.sweep import SweepConfig, SweepResult

__all__ = [
    "DEFAULT_SIGMAS",
    "DEFAULT_QUANTILES",
    "DEFAULT_METHODS",
    "LICOM_FIGURE",
    "JitterCell",
    "jitter_cells",
    "jitter_settings",
    "run_jitter",
    "jitter_table",
    "jitter_markdown",
    "plot_jitter",
    "write_jitter",
    "write_licom_figure",
]

DEFAULT_SIGMAS = (0.0, 0.25, 0.5)
DEFAULT_QUANTILES = (0.9,)
DEFAULT_METHODS = ("proceed", "baseline", "lavqa")


@dataclass(frozen=True)
class JitterCell:
    """One sweep of the study: a spread ``sigma`` (0: fixed) and the quantile LAVQA shifts by."""

    sigma: float
    quantile: float
    folder: str
    config: SweepConfig


def _folder(sigma: float, quantile: float) -> str:
    return f"sigma{sigma:g}" + ("" if quantile == 0.5 else f"_q{quantile:g}")


def jitter_cells(base: SweepConfig, sigmas, quantiles, methods: tuple[str, ...], out: Path) -> list[JitterCell]:
    """The study's sweeps: per sigma the median (0.5) with ``methods``, and for sigma > 0 each quantile of
    ``quantiles`` with lavqa alone; bad values are a ``FieldError`` (key ``sigma``, ``quantile``)."""
    check(len(sigmas) > 0, "sigma", "must not be empty")
    check(len(set(sigmas)) == len(sigmas), "sigma", "lists a sigma twice")
    check(len(set(quantiles)) == len(quantiles), "lavqa-quantiles", "lists a quantile twice")
    for s in sigmas:
        check(0 <= s <= MAX_SIGMA, "sigma", f"must be in [0, {MAX_SIGMA:g}] (0: the fixed tau), got {s:g}")
    lo, hi = QUANTILE_RANGE
    for q in quantiles:
        check(lo <= q <= hi and q != 0.5, "lavqa-quantiles", f"must be in [{lo:g}, {hi:g}] and not 0.5, got {q:g}")
    check("baseline" in methods and "lavqa" in methods, "methods", "the study compares baseline and lavqa: give both")
    cells = []
    for s in sigmas:
        for q in (0.5, *quantiles) if s > 0 else (0.5,):
            latency = LatencySpec() if s == 0 else LatencySpec("lognormal", sigma=float(s), lavqa_quantile=float(q))
            ms = methods if q == 0.5 else ("lavqa",)
            folder = _folder(s, q)
            cfg = dataclasses.replace(base, latency=latency, methods=tuple(ms), out=str(Path(out) / folder))
            cells.append(JitterCell(float(s), float(q), folder, cfg))
    return cells


def jitter_settings(
    command: str, argv: list[str], sigmas, quantiles, methods, cells: list[JitterCell], base, out
) -> dict:
    """The study's ``config.json``: the package, the command line, the sigmas and quantiles, the cells and
    the sweep every cell runs (``base``, its ``out`` the study's folder)."""
    return {
        "package": "lavqa_sumo",
        "version": __version__,
        "command": command,
        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "argv": argv,
        "sigmas": [float(s) for s in sigmas],
        "lavqa_quantiles": [0.5] + [float(q) for q in quantiles],
        "methods": list(methods),
        "cells": [
            {"folder": c.folder, "sigma": c.sigma, "lavqa_quantile": c.quantile, "methods": list(c.config.methods)}
            for c in cells
        ],
        "sweep": dataclasses.asdict(dataclasses.replace(base, out=str(out))),
    }


def run_jitter(
    cells: list[JitterCell], run: Callable[[JitterCell], SweepResult]
) -> tuple[dict[str, Any] | None, dict[str, SweepResult]]:
    """Run every cell (``run(cell)``: its sweep) and return ``(trials, results)``: each cell's trials table
    by folder (None if one was interrupted: the last of ``results``) and each one's :class:`SweepResult`.
    Stops at an interrupted cell."""
    results: dict[str, SweepResult] = {}
    trials: dict[str, Any] = {}
    for c in cells:
        r = run(c)
        results[c.folder] = r
        if r.interrupted or r.summary is None:
            return None, results
        trials[c.folder] = r.trials
    return trials, results


def _delays(values) -> list[float]:
    out: list[float] = []
    for v in values:
        if isinstance(v, str) and v:
            out.extend(float(x) for x in v.split(";"))
    return out


def jitter_table(cells: list[JitterCell], trials: dict[str, Any]):
    """The combined table (pandas DataFrame): per scenario, median latency, sigma, method and LAVQA's
    quantile the collision rate and its Wilson 95% interval, the braked share, LAVQA's reduction ratio and
    McNemar p against the baseline of the same sigma (the same trials), a quantile variant's McNemar p
    against LAVQA at the median (``mcnemar_p_vs_median``), how much later the first brake came than with
    the fixed tau (``brake_shift_s``: the median over the trials braked in both, the same trials), and the
    drawn delays' 10/50/90th percentiles.
    ``trials``: each cell's trials table, by folder."""
    import numpy as np
    import pandas as pd

    from lavqa_sumo.decision.latency import LatencyModel

    medians = {c.sigma: trials[c.folder] for c in cells if c.quantile == 0.5}
    fixed = medians.get(0.0)

    def brake_shift(good, sc, lat, method) -> float:
        """The median over the trials braked in both of how much later the first brake came than with
        the fixed tau (the same trials, the same method) [s]."""
        if fixed is None:
            return math.nan
        f = fixed[(fixed["scenario"] == sc) & (fixed["latency_ms"] == lat) & (fixed["method"] == method)]
        pair = good[["trial", "brake_time_s"]].merge(f[["trial", "brake_time_s"]], on="trial", suffixes=("", "_f"))
        d = (pair["brake_time_s"] - pair["brake_time_s_f"]).dropna()
        return float(d.median()) if len(d) else math.nan

    def paired(good, other, sc, lat, method):
        """McNemar's p and the reduction ratio of ``good`` against ``method`` of ``other``, same trials."""
        if other is None:
            return math.nan, math.nan
        b = other[(other["scenario"] == sc) & (other["latency_ms"] == lat) & (other["method"] == method)]
        pair = good.merge(b[["trial", "collided"]], on="trial", suffixes=("", "_b"))
        if len(pair) == 0:
            return math.nan, math.nan
        x, y = pair["collided"].astype(bool), pair["collided_b"].astype(bool)
        p = mcnemar_exact_p(int((y & ~x).sum()), int((x & ~y).sum()))
        return p, (float(y.mean() / x.mean()) if x.mean() > 0 else math.inf)

    rows = []
    for c in cells:
        t = trials[c.folder]
        base = medians.get(c.sigma)
        for (sc, lat, m), g in t.groupby(["scenario", "latency_ms", "method"], sort=False):
            if c.quantile != 0.5 and m != "lavqa":
                continue  # the quantile variant's baseline is the median cell's (the same trials and delays)
            good = g[g["error"].fillna("") == ""] if "error" in g else g
            n, hits = len(good), int(good["collided"].astype(bool).sum())
            lo, hi = wilson_interval(hits, n)
            p, ratio, p_median = math.nan, math.nan, math.nan
            if m == "lavqa":
                p, ratio = paired(good, base, sc, lat, "baseline")
                if c.quantile != 0.5:
                    p_median, _ = paired(good, base, sc, lat, "lavqa")
            d = _delays(good["question_delays_ms"]) if "question_delays_ms" in good else []
            q10, q50, q90 = np.percentile(d, [10, 50, 90]) if d else (math.nan,) * 3
            perceived = math.nan
            if m == "lavqa":
                model = (
                    LatencyModel.fixed(lat / 1000.0)
                    if c.sigma == 0
                    else LatencyModel("lognormal", median_s=lat / 1000.0, sigma=c.sigma, lavqa_quantile=c.quantile)
                )
                perceived = 1000.0 * model.lavqa_tau_s
            rows.append(
                {
                    "scenario": sc,
                    "median_latency_ms": float(lat),
                    "sigma": c.sigma,
                    "method": m,
                    "lavqa_quantile": c.quantile if m == "lavqa" else math.nan,
                    "lavqa_tau_ms": perceived,
                    "trials": n,
                    "collisions": hits,
                    "collision_rate": hits / n if n else math.nan,
                    "ci_low": lo,
                    "ci_high": hi,
                    "braked_rate": float(good["braked"].astype(bool).mean()) if m != "proceed" and n else math.nan,
                    "brake_shift_s": brake_shift(good, sc, lat, m) if m != "proceed" else math.nan,
                    "reduction_ratio": ratio,
                    "mcnemar_p": p,
                    "mcnemar_p_vs_median": p_median,
                    "delays": len(d),
                    "delay_p10_ms": float(q10),
                    "delay_p50_ms": float(q50),
                    "delay_p90_ms": float(q90),
                    "cell": c.folder,
                }
            )
    table = pd.DataFrame(rows)
    order = {"proceed": 0, "baseline": 1, "lavqa": 2}
    table["_m"] = table["method"].map(lambda m: order.get(m, 3))
    table["_q"] = table["lavqa_quantile"].fillna(0.0)
    table["_s"] = table["scenario"].map({s: i for i, s in enumerate(dict.fromkeys(table["scenario"]))})
    table = table.sort_values(["_s", "median_latency_ms", "sigma", "_m", "_q"], kind="stable")
    return table.drop(columns=["_m", "_q", "_s"]).reset_index(drop=True)


def _rate(r) -> str:
    return f"{100 * r.collision_rate:.0f}% [{100 * r.ci_low:.0f}-{100 * r.ci_high:.0f}]"


def jitter_markdown(table, argv_note: str) -> str:
    """Per scenario: rows median latency x sigma; columns proceed, baseline, LAVQA at each quantile."""
    quantiles = sorted({q for q in table["lavqa_quantile"].dropna()})
    lines = [
        "# Jitter in the decision latency: collision rates",
        "",
        "Each question's delay lognormal with the row's median and sigma (0: every question waits the "
        "median, the paper's fixed tau); the same trials (seeds) and, per trial, the same drawn delays for "
        "every method. Collision rate [Wilson 95% interval]; LAVQA's McNemar p against the baseline of the "
        "same row (a higher quantile's also against LAVQA at the median), uncorrected for the comparisons; "
        "LAVQA q: the quantile of the delay it shifts by (its tau in ms). Drawn delays: the "
        f"10th-90th percentile of the baseline's questions' delays. Written by `{argv_note}`.",
        "",
    ]
    head = ["median tau [ms]", "sigma", "proceed", "baseline"] + [f"LAVQA q {q:g}" for q in quantiles]
    head += ["drawn delays p10-p90 [ms]"]
    for sc, g in table.groupby("scenario", sort=False):
        lines += [f"## {sc}", "", "| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
        for (lat, sigma), gl in g.groupby(["median_latency_ms", "sigma"], sort=True):
            cells = [f"{lat:g}", f"{sigma:g}"]
            for m in ("proceed", "baseline"):
                r = gl[gl["method"] == m]
                cells.append(_rate(r.iloc[0]) if len(r) else "")
            for q in quantiles:
                r = gl[(gl["method"] == "lavqa") & (gl["lavqa_quantile"] == q)]
                if len(r) == 0 and sigma == 0:
                    cells.append("(fixed: as q 0.5)")
                    continue
                if len(r) == 0:
                    cells.append("")
                    continue
                r0 = r.iloc[0]
                vs = "" if q == 0.5 else f", {r0.mcnemar_p_vs_median:.2g} vs q 0.5"
                cells.append(f"{_rate(r0)} (p {r0.mcnemar_p:.2g}{vs}; {r0.lavqa_tau_ms:.0f} ms)")
            b = gl[gl["method"] == "baseline"]
            cells.append(
                f"{b.iloc[0].delay_p10_ms:.0f}-{b.iloc[0].delay_p90_ms:.0f}"
                if len(b) and not math.isnan(b.iloc[0].delay_p10_ms)
                else "fixed"
            )
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot_jitter(table, path: Path) -> None:
    """Collision rate against the median latency: a row per scenario, a panel each for the baseline and
    LAVQA, a line per sigma with its 95% band (LAVQA's other quantiles dashed); proceed dotted grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(table["scenario"]))
    sigmas = sorted(set(table["sigma"]))
    cmap = plt.get_cmap("viridis")
    colours = {s: cmap(0.85 * i / max(1, len(sigmas) - 1)) for i, s in enumerate(sigmas)}
    fig, axes = plt.subplots(
        len(scenarios), 2, figsize=(9.0, 3.0 * len(scenarios)), sharex=True, sharey=True, squeeze=False
    )
    for row, sc in zip(axes, scenarios):
        g = table[table["scenario"] == sc]
        for ax, m in zip(row, ("baseline", "lavqa")):
            pro = g[(g["method"] == "proceed") & (g["sigma"] == sigmas[0])].sort_values("median_latency_ms")
            if len(pro):
                ax.plot(pro["median_latency_ms"], 100 * pro["collision_rate"], ls=":", color="#7f7f7f", label="proceed")
            for s in sigmas:
                gm = g[(g["method"] == m) & (g["sigma"] == s)]
                for q, gq in gm.groupby(gm["lavqa_quantile"].fillna(0.5), sort=True):
                    gq = gq.sort_values("median_latency_ms")
                    label = "fixed" if s == 0 else f"sigma {s:g}"
                    if m == "lavqa" and s > 0:
                        label += f", q {q:g}"
                    ls = "-" if q == 0.5 else "--"
                    x, c = gq["median_latency_ms"], colours[s]
                    ax.plot(x, 100 * gq["collision_rate"], marker="o", ls=ls, color=c, label=label)
                    if q == 0.5:
                        ax.fill_between(x, 100 * gq["ci_low"], 100 * gq["ci_high"], color=c, alpha=0.12, lw=0)
            ax.set_title(f"{sc}: {'baseline' if m == 'baseline' else 'LAVQA'}")
            ax.grid(alpha=0.3)
        row[0].set_ylabel("collision rate [%]")
    for ax in axes[-1]:
        ax.set_xlabel("median decision latency [ms]")
    for ax in axes[0]:
        ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_jitter(out: Path, table, settings: dict, note: str) -> Path:
    """Write ``config.json``, ``jitter.csv``, ``jitter.md`` and the plot into ``out``; the plot's path."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.json", json.dumps(settings, indent=2, default=str) + "\n")
    atomic_write_text(out / "jitter.csv", table.to_csv(index=False))
    atomic_write_text(out / "jitter.md", jitter_markdown(table, note) + "\n")
    png = out / "collision_rate_vs_median_latency.png"
    with atomic_path(png) as tmp:
        plot_jitter(table, tmp)
    return png


LICOM_FIGURE = "expected_licom.png"


def _licom_job(job: dict) -> str:
    """``expected_licom.png``, in a worker process (it reruns trials with libsumo): per scenario, at the
    LICOM figure's moment of its representative trial, the LICOM at the median latency and the expected
    LICOM (:func:`~lavqa_sumo.risk.licom.expected_collision_map`) for each lognormal sigma."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from lavqa_sumo.decision.latency import LatencyModel
    from lavqa_sumo.risk.geometry import rectangle_corners
    from lavqa_sumo.risk.licom import expected_collision_map, lane_poses
    from lavqa_sumo.sim.network import lane_shapes
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.analysis import ego_size, grid_for, moment_step, tracked_at, tracked_trial
    from lavqa_sumo.study.trial import trial_seed

    median_s, sigmas = job["median_ms"] / 1000.0, job["sigmas"]
    sim = process_simulator()
    rows = job["trials"]
    fig, axes = plt.subplots(
        len(rows),
        len(sigmas),
        figsize=(2.9 * len(sigmas) + 0.8, 2.9 * len(rows) + 0.4),
        squeeze=False,
        layout="constrained",
    )
    image = None
    for r, (sc, i) in enumerate(rows):
        st = tracked_trial(sim, sc, i, trial_seed(job["seed"], sc.name, i))
        k = moment_step(st)
        grid = grid_for(st, k)
        poses = lane_poses(lane_shapes(sc.network, sc.ego_type.vclass), grid)
        obstacles = tracked_at(st, k)
        for c, sigma in enumerate(sigmas):
            lat = (
                LatencyModel.fixed(median_s)
                if sigma == 0
                else LatencyModel("lognormal", median_s=median_s, sigma=sigma)
            )
            m = expected_collision_map(obstacles, lat, poses, ego_size(sc), prediction=sc.spec.prediction)
            ax = axes[r, c]
            image = ax.imshow(m.values, origin="lower", extent=grid.extent, cmap="magma_r", vmin=0, vmax=1)
            ax.add_patch(Polygon(rectangle_corners(st.result.ego_pose[k], ego_size(sc)), fc="#1f3a93", ec="k"))
            obs = st.result.obstacle_pose[k]
            if obs[0] == obs[0]:
                ot = sc.obstacle_type
                ax.add_patch(
                    Polygon(rectangle_corners(obs, (ot.length_m, ot.width_m)), fc="none", ec="#2ca02c", lw=1.2)
                )
            ax.set_xticks([])
            ax.set_yticks([])
            if r == 0:
                what = "fixed" if sigma == 0 else f"lognormal, sigma {sigma:g}"
                ax.set_title(f"median {median_s * 1000:g} ms, {what}", fontsize=9)
        axes[r, 0].set_ylabel(f"{sc.name}\ntrial {i}, t = {k * st.step_s:.2f} s", fontsize=9)
    fig.suptitle(
        "Expected LICOM over the delay (per pose the mean collision probability, max over the cell); "
        "ego blue, obstacle green, at t",
        fontsize=9,
    )
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.6, pad=0.01).set_label("expected LICOM", fontsize=8)
    with atomic_path(Path(job["path"])) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return str(job["path"])


def write_licom_figure(cells: list[JitterCell], trials: dict[str, Any], path: Path) -> str | None:
    """:func:`_licom_job` in a worker process for the study's scenarios (each one's representative trial,
    its first colliding ``proceed`` trial, as in the sweep's figures) at its largest median latency; the
    error text if it failed (None: written)."""
    from lavqa_sumo.study.analysis import representative_trial
    from lavqa_sumo.study.executor import run_isolated
    from lavqa_sumo.study.sweep import load_scenarios

    first = next(c for c in cells if c.quantile == 0.5)
    base = trials[first.folder]
    if "proceed" not in set(base["method"]):
        return None
    scenarios = load_scenarios(first.config)
    job = {
        "trials": [(sc, representative_trial(base, sc.name)) for sc in scenarios],
        "seed": first.config.seed,
        "median_ms": max(first.config.latency_ms),
        "sigmas": sorted({c.sigma for c in cells}),
        "path": str(path),
    }
    errors: list[str] = []
    run_isolated([job], _licom_job, lambda _, __, error: errors.append(error) if error else None, workers=1)
    return errors[0] if errors else None
