"""The study over the mechanics' variants: one sweep per named variant of the default study, and the table
of baseline -> LAVQA collision rates across them (``python -m lavqa_sumo.sensitivity``).

Each variant changes one thing of the default, the paper's loop as reconstructed from all its evidence
and the perception criterion's reading (``docs/study.md``, "The mechanics"), but ``text_literal``, which
changes every one of them the paper's text states otherwise:

* ``default``: ``experiments/paper.toml``: a decision every 0.1 s, a stop braking at the emergency
  deceleration and a go releasing it, the baseline judging the scene now (tau counted once, at the
  decision), a 2 s horizon, both cars from rest, the scenarios' EKF extrapolation;
* ``text_literal``: the text's reading (``experiments/text_literal.toml``): a 0.4 s horizon, one VQA
  instance, the brake along the path at the type's ``decel``, the network's turn speeds, both cars
  cruising;
* ``horizon_0_4``: the text's 40 steps of 0.01 s (l.389); ``horizon_1``: 1 s, between it and the default;
* ``risk_instant``: LICP the probability at t_d alone (the Definition's instant, l.337-345), not the
  maximum over the horizon after it;
* ``yield_brake_path``: a stop brakes along the path at the type's ``decel``, the turn kept;
* ``yield_withhold``: a stop withholds the maneuver for good (issue 24's rule);
* ``trigger_instance``: one VQA instance whose go commits the maneuver (issue 24's protocol);
* ``per_step``: a decision every 0.01 s, every step, as the harness's every tick;
* ``view_stale``: the baseline judges the scene tau old and its answer acts tau later (tau counted twice,
  issue 24's reading);
* ``placement_perception``: tau lies in the perception (the harness): the tracks are tau old, the answer
  acts at once;
* ``kinematics_cruise``: both cars cruising at their start speeds (the former kinematics);
* ``speed_network``: the turns at the network's own speeds (``experiments/turn_speed/*_network.toml``);
* ``obstacle_sumo``: SUMO's car-following and junction model drives the obstacle (it brakes for a vehicle
  in its path), at most at its start speed; the cars cruising, since a from-rest obstacle is scripted.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

from lavqa_sumo.study.kinematics import KinematicsSpec
from lavqa_sumo.study.report import format_ratio
from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, SweepResult, run_sweep

__all__ = ["VARIANTS", "variant_config", "run_sensitivity", "variant_table", "sensitivity_markdown"]


def _operator(**changes) -> Callable[[SweepConfig], SweepConfig]:
    return lambda c: dataclasses.replace(c, operator=dataclasses.replace(c.operator, **changes))


def _network_turn_speeds(c: SweepConfig) -> SweepConfig:
    """The built-in turns replaced by their network-speed files (``experiments/turn_speed/``)."""
    from lavqa_sumo.core.resources import data_root, shown_path

    folder = data_root() / "experiments" / "turn_speed"

    def swap(name: str) -> str:
        path = folder / f"{name}_network.toml"
        return shown_path(path) if path.is_file() else name

    return dataclasses.replace(c, scenarios=tuple(swap(s) for s in c.scenarios))


TEXT_LITERAL = {
    "horizon_s": 0.4,
    "trigger": "instance",
    "yield_mode": "brake",
    "yield_decel": "decel",
    "baseline_view": "fresh",
}
"""The operator of the text-literal reading (``experiments/text_literal.toml``), its cars cruising."""

CRUISE = KinematicsSpec(kind="cruise")

VARIANTS: dict[str, Callable[[SweepConfig], SweepConfig]] = {
    "default": lambda c: c,
    "text_literal": lambda c: dataclasses.replace(
        _operator(**TEXT_LITERAL)(_network_turn_speeds(c)), kinematics=CRUISE
    ),
    "horizon_0_4": _operator(horizon_s=0.4),
    "horizon_1": _operator(horizon_s=1.0),
    "risk_instant": _operator(horizon_s=0.01),
    "yield_brake_path": _operator(yield_mode="brake", yield_decel="decel"),
    "yield_withhold": _operator(yield_mode="withhold"),
    "trigger_instance": _operator(trigger="instance"),
    "view_stale": _operator(baseline_view="stale"),
    "placement_perception": _operator(latency_placement="perception"),
    "kinematics_cruise": lambda c: dataclasses.replace(c, kinematics=CRUISE),
    "speed_network": _network_turn_speeds,
    "obstacle_sumo": lambda c: dataclasses.replace(c, obstacle_speed="sumo", kinematics=CRUISE),
    "per_step": _operator(question_interval_s=0.01),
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
    run = run or (lambda cfg: run_sweep(cfg, cfg.out, figures=FigureOptions(study=False)))
    summaries, results = {}, []
    for v in variants:
        result = run(variant_config(base, v, methods, Path(out)))
        results.append(result)
        if result.interrupted or result.summary is None:
            return None, results
        summaries[v] = result.summary
    return variant_table(summaries), results


def variant_table(summaries):
    """The sensitivity's table: each variant's summary rows (``{variant: DataFrame}``, in order), a
    ``variant`` column first (what :func:`sensitivity_markdown` and :mod:`lavqa_sumo.study.claims` read)."""
    import pandas as pd

    frames = []
    for v, summary in summaries.items():
        s = summary.copy()
        s.insert(0, "variant", v)
        frames.append(s)
    return pd.concat(frames, ignore_index=True)
