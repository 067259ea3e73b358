"""The study over the mechanics' variants: one sweep per named variant of the default study, and the table
of baseline -> LAVQA collision rates across them (``python -m lavqa_sumo.sensitivity``).

Each variant changes one thing of the default (one at a time, the rest the paper's reading):

* ``default``: brake-now yields at the type's ``decel``, questions at a cadence, a variable obstacle,
  horizon 0.4 s;
* ``yield_stop_line``: a stop means stopping before the conflict zone (rejected once infeasible);
* ``decel_emergency``: brake-now yields at the type's ``emergencyDecel``;
* ``trigger_rising_risk``: ask when the own-time risk rises, one question in flight;
* ``obstacle_constant``: the obstacle keeps its start speed;
* ``obstacle_sumo``: SUMO's car-following and junction model drives the obstacle (it brakes for a vehicle
  in its path), at most at its start speed;
* ``horizon_1s``, ``horizon_2s``: LICP's horizon after the answer takes effect.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

from lavqa_sumo.study.report import format_ratio
from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, SweepResult, run_sweep

__all__ = ["VARIANTS", "variant_config", "run_sensitivity", "sensitivity_markdown"]


def _operator(**changes) -> Callable[[SweepConfig], SweepConfig]:
    return lambda c: dataclasses.replace(c, operator=dataclasses.replace(c.operator, **changes))


VARIANTS: dict[str, Callable[[SweepConfig], SweepConfig]] = {
    "default": lambda c: c,
    "yield_stop_line": _operator(yield_mode="stop_line"),
    "decel_emergency": _operator(yield_decel="emergency"),
    "trigger_rising_risk": _operator(trigger="rising_risk"),
    "obstacle_constant": lambda c: dataclasses.replace(c, obstacle_speed="constant"),
    "obstacle_sumo": lambda c: dataclasses.replace(c, obstacle_speed="sumo"),
    "horizon_1s": _operator(horizon_s=1.0),
    "horizon_2s": _operator(horizon_s=2.0),
}
"""Variant name -> the change it makes to the base sweep."""


def variant_config(base: SweepConfig, variant: str, methods: tuple[str, ...], out: Path) -> SweepConfig:
    """The sweep of one variant: ``base`` changed by it, with the methods and output folder."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
    cfg = VARIANTS[variant](base)
    return dataclasses.replace(cfg, methods=tuple(methods), out=str(Path(out) / variant))


def sensitivity_markdown(table) -> str:
    """Per scenario: rows latency, columns variants: ``baseline% -> lavqa% (ratio)`` [zero latency]."""
    lines = [
        "# Sensitivity of the study to its mechanics",
        "",
        "Each cell: baseline collision rate -> LAVQA collision rate (reduction ratio, McNemar p); "
        "zero-latency operator in brackets. One change from the default per column; the same trials "
        "(seeds) in every cell.",
        "",
    ]
    variants = list(dict.fromkeys(table["variant"]))
    for sc, g in table.groupby("scenario", sort=False):
        lines += [f"## {sc}", "", "| Latency (ms) | " + " | ".join(variants) + " |", "|---:|" + "---:|" * len(variants)]
        for lat, gl in g.groupby("latency_ms", sort=True):
            out = []
            for v in variants:
                c = gl[gl["variant"] == v]

                def rate(m, c=c):
                    r = c.loc[c["method"] == m, "collision_rate"]
                    return float(r.iloc[0]) if len(r) else math.nan

                lv_row = c[c["method"] == "lavqa"]
                ratio = float(lv_row["reduction_ratio"].iloc[0]) if len(lv_row) else math.nan
                p = float(lv_row["mcnemar_p"].iloc[0]) if len(lv_row) and "mcnemar_p" in lv_row else math.nan
                b, lv, z = rate("baseline"), rate("lavqa"), rate("zero_latency")
                cell = f"{100 * b:.0f}% -> {100 * lv:.0f}% ({format_ratio(ratio)}, p {p:.2g})"
                out.append(cell + ("" if math.isnan(z) else f" [{100 * z:.0f}%]"))
            lines.append(f"| {lat:g} | " + " | ".join(out) + " |")
        lines.append("")
    return "\n".join(lines)


def run_sensitivity(
    base: SweepConfig,
    variants,
    methods: tuple[str, ...],
    out: Path,
    run: Callable[[SweepConfig], SweepResult] | None = None,
):
    """Run every variant (``run(config)``, default :func:`run_sweep` without figures) and return
    ``(table, results)``: the variants' summary rows with a ``variant`` column (pandas DataFrame, None
    if one was interrupted) and each one's :class:`SweepResult`. Stops at an interrupted variant."""
    import pandas as pd

    run = run or (lambda cfg: run_sweep(cfg, cfg.out, figures=FigureOptions(study=False)))
    frames, results = [], []
    for v in variants:
        result = run(variant_config(base, v, methods, Path(out)))
        results.append(result)
        if result.interrupted or result.summary is None:
            return None, results
        s = result.summary.copy()
        s.insert(0, "variant", v)
        frames.append(s)
    return pd.concat(frames, ignore_index=True), results
