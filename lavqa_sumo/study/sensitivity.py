"""The study over the LICP horizon and lambda: one sweep per (horizon, lambda) cell, and the table of
baseline -> LAVQA collision rates across the cells (``python -m lavqa_sumo.sensitivity``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

from lavqa_sumo.study.report import format_ratio
from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, SweepResult, run_sweep

__all__ = ["cell_name", "cell_config", "run_sensitivity", "sensitivity_markdown"]


def cell_name(horizon_s: float, lam: float) -> str:
    return f"horizon_{horizon_s:g}s_lambda_{lam:g}"


def sensitivity_markdown(table) -> str:
    """Per scenario: rows latency, columns (horizon, lambda): ``baseline% -> lavqa% (ratio)``."""
    lines = [
        "# Sensitivity of the study to the LICP horizon and lambda",
        "",
        "Each cell: baseline collision rate -> LAVQA collision rate (reduction ratio); zero-latency "
        "operator in brackets. Same trials (seeds) in every cell.",
        "",
    ]
    cells = list(dict.fromkeys(zip(table["horizon_s"], table["risk_threshold"])))
    for sc, g in table.groupby("scenario", sort=False):
        lines += [
            f"## {sc}",
            "",
            "| Latency (ms) | " + " | ".join(f"H {h:g} s, lambda {lam:g}" for h, lam in cells) + " |",
            "|---:|" + "---:|" * len(cells),
        ]
        for lat, gl in g.groupby("latency_ms", sort=True):
            out = []
            for h, lam in cells:
                c = gl[(gl["horizon_s"] == h) & (gl["risk_threshold"] == lam)]

                def rate(m):
                    r = c.loc[c["method"] == m, "collision_rate"]
                    return float(r.iloc[0]) if len(r) else math.nan

                ratio = c.loc[c["method"] == "lavqa", "reduction_ratio"]
                b, lv, z = rate("baseline"), rate("lavqa"), rate("zero_latency")
                r = format_ratio(float(ratio.iloc[0]) if len(ratio) else math.nan)
                out.append(f"{100 * b:.0f}% -> {100 * lv:.0f}% ({r})" + ("" if math.isnan(z) else f" [{100 * z:.0f}%]"))
            lines.append(f"| {lat:g} | " + " | ".join(out) + " |")
        lines.append("")
    return "\n".join(lines)


def cell_config(base: SweepConfig, horizon_s: float, lam: float, methods: tuple[str, ...], out: Path) -> SweepConfig:
    """The sweep of one cell: ``base`` with the cell's horizon, lambda, methods and output folder."""
    operator = dataclasses.replace(base.operator, horizon_s=horizon_s, risk_threshold=lam)
    return dataclasses.replace(
        base, methods=tuple(methods), operator=operator, out=str(out / cell_name(horizon_s, lam))
    )


def run_sensitivity(
    base: SweepConfig,
    horizons_s,
    lambdas,
    methods: tuple[str, ...],
    out: Path,
    run: Callable[[SweepConfig], SweepResult] | None = None,
):
    """Run every cell (``run(config)``, default :func:`run_sweep` without figures) and return
    ``(table, results)``: the cells' summary rows with their horizon and lambda (pandas DataFrame, None
    if a cell was interrupted) and each cell's :class:`SweepResult`. Stops at an interrupted cell."""
    import pandas as pd

    run = run or (lambda cfg: run_sweep(cfg, cfg.out, figures=FigureOptions(study=False)))
    frames, results = [], []
    for h in horizons_s:
        for lam in lambdas:
            result = run(cell_config(base, h, lam, methods, Path(out)))
            results.append(result)
            if result.interrupted or result.summary is None:
                return None, results
            s = result.summary.copy()
            s.insert(0, "risk_threshold", lam)
            s.insert(0, "horizon_s", h)
            frames.append(s)
    return pd.concat(frames, ignore_index=True), results
