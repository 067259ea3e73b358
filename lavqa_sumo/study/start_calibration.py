"""The trials' start ranges (ego depart position and speed, obstacle speed), derived from the paper's
statements and the network by a criterion committed before its run (``python -m lavqa_sumo.calibrate_starts``;
issue 24 item 4).

The first version's ranges were chosen on the evaluation seed 2026 and never re-derived. Here they follow
from :data:`CRITERION`: the ego starts :data:`PAPER_START_DISTANCE_M` before its maneuver at the speed
that covers it in :data:`PAPER_STRAIGHT_S` (both l.395, l.398, l.401), each within a stated spread; the
obstacle drives a little below its road's speed limit. The distance from a depart position to the
maneuver's start is the network's geometry, read off one reference recorded without the obstacle
(:func:`derive`); the ranges are then checked on the calibration seed's first draws (references only, no
trial runs, no collision seen). Every candidate (the first version's ranges beside the derived ones) is
written to ``start_ranges.csv``/``.md``, and a test ties each built-in scenario's TOML to the choice.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from lavqa_sumo.study.speed_calibration import PAPER_START_DISTANCE_M, PAPER_STRAIGHT_S

__all__ = [
    "CRITERION",
    "POSITION_SPREAD_M",
    "SPEED_SPREAD_MPS",
    "OBSTACLE_SPEED_FACTORS",
    "DRAWS",
    "StartRanges",
    "derive",
    "with_ranges",
    "calibrate_starts",
    "start_markdown",
    "write_starts",
    "chosen_ranges",
    "start_calibration_file",
]

POSITION_SPREAD_M = 2.0
"""Half the width of the ego's depart-position range [m]: the paper samples "randomly initial
positions" (l.393) without a width; ours, stated (the first version's range was 4 m wide)."""
SPEED_SPREAD_MPS = 1.0
"""Half the width of the ego's depart-speed range [m/s] (the paper: "randomly ... velocities", l.393)."""
OBSTACLE_SPEED_FACTORS = (0.9, 1.0)
"""The obstacle's start speed as fractions of its route's speed limit: from one standard deviation of
SUMO's default passenger-car speed factor (speedDev 0.1) below the limit, up to the limit (the paper
gives no obstacle speed)."""
DRAWS = 20
"""References checked per scenario: the first trials' draws of the calibration seed."""
PAPER_SPEED_MPS = PAPER_START_DISTANCE_M / PAPER_STRAIGHT_S
"""90 m in 5 s: 18 m/s."""

CRITERION = (
    "The criterion, fixed before any run (its own commit, before the one with the output): the ego's depart "
    f"position range is [p - {POSITION_SPREAD_M:g}, p + {POSITION_SPREAD_M:g}] m, p the position on its first "
    f"edge from which the maneuver starts {PAPER_START_DISTANCE_M:g} m ahead on the reference (l.395, l.398, "
    "l.401; read off one reference recorded without the obstacle from the first version's lowest depart "
    "position, the distance being the network's geometry). Its depart speed range is "
    f"[{PAPER_SPEED_MPS:g} - {SPEED_SPREAD_MPS:g}, {PAPER_SPEED_MPS:g} + {SPEED_SPREAD_MPS:g}] m/s "
    f"({PAPER_START_DISTANCE_M:g} m in {PAPER_STRAIGHT_S:g} s straight, the same lines), each end capped at "
    "the speed limit of the ego's first edge. The obstacle's start speed range is "
    f"[{OBSTACLE_SPEED_FACTORS[0]:g}, {OBSTACLE_SPEED_FACTORS[1]:g}] x the speed limit of its route (SUMO's "
    "default speed deviation of 0.1 below the limit, up to it: the paper gives no obstacle speed). The "
    f"derived ranges are then checked on the references of the first {DRAWS} draws of the calibration seed "
    "(777, never the evaluation seed 2026): the median distance from the start to the maneuver within 1 m "
    f"of {PAPER_START_DISTANCE_M:g} m. Only references are recorded: no trial runs and no collision rate "
    "is seen. The arrival gaps are recalibrated after, by their own criterion, on the new ranges."
)
"""The criterion, as ``start_ranges.md`` states it."""

CHECK_TOLERANCE_M = 1.0


@dataclasses.dataclass(frozen=True)
class StartRanges:
    """One candidate: the ego's depart position and speed ranges and the obstacle's speed range."""

    ego_depart_pos_m: tuple[float, float]
    ego_depart_speed_mps: tuple[float, float]
    obstacle_speed_mps: tuple[float, float]


def _rounded(lo: float, hi: float) -> tuple[float, float]:
    return (round(lo, 2), round(hi, 2))


def derive(scenario, start_distance_m: float, probe_pos_m: float) -> StartRanges:
    """The criterion's ranges for ``scenario``, given the distance from ``probe_pos_m`` to the maneuver's
    start on a reference recorded from there (``start_distance_m``)."""
    p = probe_pos_m + start_distance_m - PAPER_START_DISTANCE_M
    limit = scenario.edge_speeds_mps.get(scenario.ego_edges[0], math.inf)
    v_lo = min(PAPER_SPEED_MPS - SPEED_SPREAD_MPS, limit)
    v_hi = min(PAPER_SPEED_MPS + SPEED_SPREAD_MPS, limit)
    o = scenario.obstacle_speed_limit_mps()
    return StartRanges(
        _rounded(max(0.0, p - POSITION_SPREAD_M), p + POSITION_SPREAD_M),
        _rounded(v_lo, v_hi),
        _rounded(OBSTACLE_SPEED_FACTORS[0] * o, OBSTACLE_SPEED_FACTORS[1] * o),
    )


def first_version(scenario) -> StartRanges:
    """The scenario's ranges as its TOML gives them."""
    e, o = scenario.spec.ego, scenario.spec.obstacle
    return StartRanges(
        (e.depart_pos_m.low, e.depart_pos_m.high),
        (e.depart_speed_mps.low, e.depart_speed_mps.high),
        (o.speed_mps.low, o.speed_mps.high),
    )


def with_ranges(scenario, ranges: StartRanges):
    """``scenario`` with ``ranges`` in place of its TOML's."""
    from lavqa_sumo.core.config import Range

    spec = scenario.spec
    ego = dataclasses.replace(
        spec.ego, depart_pos_m=Range(*ranges.ego_depart_pos_m), depart_speed_mps=Range(*ranges.ego_depart_speed_mps)
    )
    obstacle = dataclasses.replace(spec.obstacle, speed_mps=Range(*ranges.obstacle_speed_mps))
    return dataclasses.replace(scenario, spec=dataclasses.replace(spec, ego=ego, obstacle=obstacle))


def _check(simulator, scenario, seed: int, draws: int, step_s: float) -> dict:
    """The medians over the references of the first ``draws`` draws of ``seed``."""
    from lavqa_sumo.scenario.schema import draw_start_conditions
    from lavqa_sumo.study.reference import record_reference
    from lavqa_sumo.study.speed_calibration import measure
    from lavqa_sumo.study.trial import trial_seed

    measured = []
    for i in range(draws):
        s = draw_start_conditions(scenario, np.random.default_rng(trial_seed(seed, scenario.name, i)))
        ref = record_reference(simulator, scenario, s.ego_depart_pos_m, s.ego_depart_speed_mps, step_s)
        measured.append(measure(ref))
    return {k: float(np.median([m[k] for m in measured])) for k in measured[0]}


def calibrate_starts(names, seed: int, draws: int = DRAWS, step_s: float = 0.01):
    """Per scenario two rows (pandas DataFrame): the first version's ranges and the derived ones, each
    checked on the calibration seed's references; ``chosen`` marks the derived row that passes."""
    import pandas as pd

    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.reference import record_reference

    simulator = process_simulator()
    out = []
    for name in names:
        base = load_scenario(name)
        old = first_version(base)
        probe = old.ego_depart_pos_m[0]
        probe_ref = record_reference(simulator, base, probe, old.ego_depart_speed_mps[0], step_s)
        start_distance = float(probe_ref.s_m[probe_ref.maneuver_start_step])
        new = derive(base, start_distance, probe)
        for label, ranges in (("first version (chosen on seed 2026)", old), ("derived", new)):
            med = _check(simulator, with_ranges(base, ranges), seed, draws, step_s)
            ok = abs(med["start_distance_m"] - PAPER_START_DISTANCE_M) <= CHECK_TOLERANCE_M
            out.append(
                {
                    "scenario": base.name,
                    "candidate": label,
                    "ego_depart_pos_m": list(ranges.ego_depart_pos_m),
                    "ego_depart_speed_mps": list(ranges.ego_depart_speed_mps),
                    "obstacle_speed_mps": list(ranges.obstacle_speed_mps),
                    "probe_pos_m": probe,
                    "probe_start_distance_m": start_distance,
                    "ego_speed_limit_mps": base.edge_speeds_mps.get(base.ego_edges[0], math.nan),
                    "obstacle_speed_limit_mps": base.obstacle_speed_limit_mps(),
                    "references": draws,
                    **{f"median_{k}": v for k, v in med.items()},
                    "check_passes": ok,
                    "chosen": label == "derived" and ok,
                }
            )
    return pd.DataFrame(out)


def _range(r) -> str:
    lo, hi = r
    return f"[{lo:g}, {hi:g}]"


def start_markdown(table, seed: int, command: str) -> str:
    """The report: the criterion, the command and every candidate."""
    lines = [
        "# The trials' start ranges: derived from the paper's statements, checked on the calibration seed",
        "",
        CRITERION,
        "",
        f"Command: `{command}` (seed {seed}). Medians over each candidate's references.",
        "",
        "| scenario | candidate | ego depart pos [m] | ego depart speed [m/s] | obstacle speed [m/s] "
        "| ego / obstacle speed limit [m/s] | start to maneuver [m] | straight [s] | approach speed [m/s] "
        "| check | chosen |",
        "|---|---|---|---|---|---|---:|---:|---:|---|---|",
    ]
    for _, r in table.iterrows():
        lines.append(
            f"| {r['scenario']} | {r['candidate']} | {_range(r['ego_depart_pos_m'])} "
            f"| {_range(r['ego_depart_speed_mps'])} | {_range(r['obstacle_speed_mps'])} "
            f"| {r['ego_speed_limit_mps']:.2f} / {r['obstacle_speed_limit_mps']:.2f} "
            f"| {r['median_start_distance_m']:.1f} | {r['median_straight_s']:.2f} "
            f"| {r['median_approach_speed_mps']:.1f} | {'passes' if r['check_passes'] else 'fails'} "
            f"| {'**chosen**' if r['chosen'] else ''} |"
        )
    none = sorted(set(table["scenario"]) - set(table.loc[table["chosen"], "scenario"]))
    if none:
        lines += ["", f"The derived ranges fail the check, none chosen: {', '.join(none)}."]
    return "\n".join(lines)


def start_calibration_file(out: Path) -> Path:
    return Path(out) / "start_ranges.csv"


def write_starts(out: Path, table, markdown: str) -> None:
    """Write ``start_ranges.csv`` and ``start_ranges.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    t = table.copy()
    for c in ("ego_depart_pos_m", "ego_depart_speed_mps", "obstacle_speed_mps"):
        t[c] = [f"{lo:g} {hi:g}" for lo, hi in t[c]]
    t.to_csv(start_calibration_file(out), index=False)
    (out / "start_ranges.md").write_text(markdown + "\n")


def chosen_ranges(out: Path) -> dict[str, StartRanges]:
    """Scenario name -> the chosen ranges, read back from ``start_ranges.csv``."""
    chosen = {}
    with open(start_calibration_file(out), newline="") as f:
        for row in csv.DictReader(f):
            if row["chosen"] == "True":

                def pair(key: str, row=row) -> tuple[float, float]:
                    lo, hi = (float(x) for x in row[key].split())
                    return (lo, hi)

                chosen[row["scenario"]] = StartRanges(
                    pair("ego_depart_pos_m"), pair("ego_depart_speed_mps"), pair("obstacle_speed_mps")
                )
    return chosen
