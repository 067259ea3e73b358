"""The ego's speed profile, chosen on the calibration seed by physical plausibility and the paper's phases
(``python -m lavqa_sumo.calibrate_speeds``; issue 24 item 2).

The candidates (:func:`candidates_for`) are an approach (``cruise``: the scenario's own start ranges, about
17 m/s; ``from_rest``: the co-author's harness, both cars start at rest and the ego accelerates at its
type's ``accel``, its start placed so that the maneuver begins 5 s in) and, for a turn, the ego's speed
limit through the junction (``[maneuver] turn_speed_mps``: the network's own, or 7, 6, 5 or 4 m/s).
Each candidate's references are recorded without the obstacle (no trial runs, no collision is seen) and
measured (:func:`measure`); :data:`CRITERION` chooses. The chosen profile is a named variant until the
reconstructed default adopts it (issue 24 item 1).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

__all__ = [
    "CRITERION",
    "candidates_for",
    "TURN_SPEEDS_MPS",
    "PAPER_START_DISTANCE_M",
    "PAPER_STRAIGHT_S",
    "PAPER_MANEUVER_S",
    "MAX_LATERAL_MPS2",
    "DRAWS",
    "Candidate",
    "candidate_scenario",
    "measure",
    "choose",
    "calibrate_speeds",
    "speed_markdown",
    "write_speeds",
]

PAPER_START_DISTANCE_M = 90.0
"""Each scenario starts 90 m before its maneuver (l.395, l.398, l.401)."""
PAPER_STRAIGHT_S = 5.0
"""5 s of straight driving before it (l.395, l.398, l.401)."""
PAPER_MANEUVER_S = 2.5
"""2.5 s of merging or turning (l.395, l.398, l.401)."""
MAX_LATERAL_MPS2 = 4.0
"""The upper end of the lateral acceleration drivers accept in a turn, about 3-4 m/s^2 (issue 24 item 2)."""
DRAWS = 20
"""Ego start draws per cruise candidate: the first trials' draws of the calibration seed."""
TURN_SPEEDS_MPS = (None, 7.0, 6.0, 5.0, 4.0)
"""The turn's speed limits tried (None: the network's own)."""
FROM_REST_TOLERANCE_S = 0.01
"""``from_rest``: the maneuver starts within this of :data:`PAPER_STRAIGHT_S`."""

CRITERION = (
    "The criterion, fixed before any run (its own commit, before the one with the output): for each "
    "scenario and candidate profile, the ego's references are recorded without the obstacle (SUMO's "
    f"autopilot, as every reference is) from the ego start conditions of the first {DRAWS} trials of the "
    "calibration seed (777, never the evaluation seed 2026) for `cruise`, and from the one start that puts "
    f"the maneuver's start at {PAPER_STRAIGHT_S:g} s for `from_rest`. A candidate is *admissible* when the "
    "peak lateral acceleration of every reference (|v^2 kappa|, the curvature averaged over 2.5 m of path, "
    f"`ReferenceTrajectory.lateral_acceleration_mps2`) is at most {MAX_LATERAL_MPS2:g} m/s^2. Among the "
    "admissible candidates of a scenario the one chosen has the smallest *phase distance* to the paper's "
    "setup, the sum of the relative deviations of the medians over its references of the distance from "
    f"the start to the maneuver ({PAPER_START_DISTANCE_M:g} m, l.395, l.398, l.401), the time to the maneuver "
    f"({PAPER_STRAIGHT_S:g} s straight) and the maneuver's duration ({PAPER_MANEUVER_S:g} s); equal "
    "distances (within 1e-9): the faster turn. No candidate admissible: none is chosen and the table says "
    "so. Only references are recorded: no trial runs and no collision rate is seen."
)
"""The criterion, as ``speed_profiles.md`` states it."""


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One speed profile: the approach and the turn's speed limit (None: the network's)."""

    approach: str
    turn_speed_mps: float | None = None

    @property
    def name(self) -> str:
        turn = "network" if self.turn_speed_mps is None else f"{self.turn_speed_mps:g}"
        return f"{self.approach}, turn {turn}"


def candidates_for(kind: str) -> tuple[Candidate, ...]:
    """The candidates for a maneuver ``kind``: both approaches, and for a turn every turn speed."""
    turns = TURN_SPEEDS_MPS if kind == "turn" else (None,)
    return tuple(Candidate(a, v) for a in ("cruise", "from_rest") for v in turns)


def candidate_scenario(scenario, candidate: Candidate):
    """``scenario`` with the candidate's turn speed (the approach is the start condition)."""
    m = dataclasses.replace(scenario.spec.maneuver, turn_speed_mps=candidate.turn_speed_mps)
    return dataclasses.replace(scenario, spec=dataclasses.replace(scenario.spec, maneuver=m))


def measure(reference) -> dict:
    """What the criterion reads of one reference."""
    k0 = reference.maneuver_start_step
    v = reference.speed_mps
    k = reference.conflict_step if reference.conflict_step is not None else k0
    return {
        "start_distance_m": float(reference.s_m[k0]),
        "straight_s": reference.maneuver_start_s,
        "maneuver_s": reference.maneuver_end_s - reference.maneuver_start_s,
        "approach_speed_mps": float(v[: k0 + 1].max()),
        "conflict_speed_mps": float(v[k]),
        "peak_lateral_mps2": float(reference.lateral_acceleration_mps2().max()),
    }


def phase_distance(start_distance_m: float, straight_s: float, maneuver_s: float) -> float:
    """The sum of the relative deviations from the paper's 90 m, 5 s and 2.5 s."""
    return (
        abs(start_distance_m - PAPER_START_DISTANCE_M) / PAPER_START_DISTANCE_M
        + abs(straight_s - PAPER_STRAIGHT_S) / PAPER_STRAIGHT_S
        + abs(maneuver_s - PAPER_MANEUVER_S) / PAPER_MANEUVER_S
    )


def choose(rows: list[dict]) -> int | None:
    """The index of the chosen row among one scenario's candidate rows (each with ``admissible``,
    ``phase_distance`` and ``turn_speed_mps``, NaN for the network's), by :data:`CRITERION`; None when
    none is admissible."""
    ok = [i for i, r in enumerate(rows) if r["admissible"]]
    if not ok:
        return None
    best = min(rows[i]["phase_distance"] for i in ok)
    tied = [i for i in ok if rows[i]["phase_distance"] <= best + 1e-9]

    def speed(i: int) -> float:
        v = rows[i]["turn_speed_mps"]
        return math.inf if v is None or (isinstance(v, float) and math.isnan(v)) else float(v)

    return max(tied, key=speed)


def _from_rest_start(simulator, scenario, step_s: float) -> tuple[float, object]:
    """The depart position from which the ego, starting at rest, begins the maneuver
    :data:`PAPER_STRAIGHT_S` in (bisection on the recorded references), and that reference."""
    from lavqa_sumo.study.reference import record_reference

    first, m = scenario.ego_edges[0], scenario.spec.maneuver
    hi = scenario.edge_lengths_m[first] - scenario.ego_type.length_m - 0.1
    if m.kind == "lane_change" and m.edge == first and m.pos_m is not None:
        hi = min(hi, m.pos_m - 1.0)  # the lane change begins at pos_m: start before it
    lo, hi = 0.0, max(0.0, hi)
    ref_lo = record_reference(simulator, scenario, lo, 0.0, step_s)
    if ref_lo.maneuver_start_s <= PAPER_STRAIGHT_S:  # even from the edge's start it is there in time
        return lo, ref_lo
    best = (lo, ref_lo)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        ref = record_reference(simulator, scenario, mid, 0.0, step_s)
        t = ref.maneuver_start_s
        best = (mid, ref)
        if abs(t - PAPER_STRAIGHT_S) <= FROM_REST_TOLERANCE_S:
            break
        lo, hi = (mid, hi) if t > PAPER_STRAIGHT_S else (lo, mid)
    return best


def calibrate_speeds(names, seed: int, draws: int = DRAWS, step_s: float = 0.01):
    """Every candidate of every scenario measured on the calibration seed's ego starts: one row per
    candidate (pandas DataFrame) with the medians and extremes of :func:`measure`, ``admissible``,
    ``phase_distance`` and ``chosen``."""
    import pandas as pd

    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.scenario.schema import draw_start_conditions
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.reference import record_reference
    from lavqa_sumo.study.trial import trial_seed

    simulator = process_simulator()
    out = []
    for name in names:
        base = load_scenario(name)
        starts = [
            draw_start_conditions(base, np.random.default_rng(trial_seed(seed, base.name, i))) for i in range(draws)
        ]
        rows = []
        for cand in candidates_for(base.spec.maneuver.kind):
            sc = candidate_scenario(base, cand)
            if cand.approach == "cruise":
                pairs = [(s.ego_depart_pos_m, s.ego_depart_speed_mps) for s in starts]
                measured = [measure(record_reference(simulator, sc, p, v, step_s)) for p, v in pairs]
                pos = [p for p, _ in pairs]
            else:
                p, ref = _from_rest_start(simulator, sc, step_s)
                measured, pos = [measure(ref)], [p]
            med = {k: float(np.median([m[k] for m in measured])) for k in measured[0]}
            row = {
                "scenario": base.name,
                "approach": cand.approach,
                "turn_speed_mps": math.nan if cand.turn_speed_mps is None else cand.turn_speed_mps,
                "references": len(measured),
                "ego_depart_pos_m": f"{min(pos):.2f}-{max(pos):.2f}",
                **{f"median_{k}": v for k, v in med.items()},
                "max_peak_lateral_mps2": max(m["peak_lateral_mps2"] for m in measured),
            }
            row["admissible"] = row["max_peak_lateral_mps2"] <= MAX_LATERAL_MPS2
            row["phase_distance"] = phase_distance(med["start_distance_m"], med["straight_s"], med["maneuver_s"])
            rows.append(row)
        chosen = choose(rows)
        for i, r in enumerate(rows):
            r["chosen"] = i == chosen
        out += rows
    return pd.DataFrame(out)


def speed_markdown(table, seed: int, command: str) -> str:
    """The report: the criterion, the command and every candidate."""
    lines = [
        "# The ego's speed profile: candidates and the criterion's choice",
        "",
        CRITERION,
        "",
        f"Command: `{command}` (seed {seed}). Medians over each candidate's references; the peak lateral "
        "acceleration also as its maximum over them.",
        "",
        "| scenario | approach | turn speed [m/s] | references | ego start [m] | start to maneuver [m] "
        "| straight [s] | maneuver [s] | approach speed [m/s] | conflict speed [m/s] | peak lateral [m/s^2], "
        "median / max | admissible | phase distance | chosen |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---|",
    ]
    for _, r in table.iterrows():
        turn = "network" if math.isnan(r["turn_speed_mps"]) else f"{r['turn_speed_mps']:g}"
        lines.append(
            f"| {r['scenario']} | {r['approach']} | {turn} | {r['references']} | {r['ego_depart_pos_m']} "
            f"| {r['median_start_distance_m']:.1f} | {r['median_straight_s']:.2f} | {r['median_maneuver_s']:.2f} "
            f"| {r['median_approach_speed_mps']:.1f} | {r['median_conflict_speed_mps']:.1f} "
            f"| {r['median_peak_lateral_mps2']:.2f} / {r['max_peak_lateral_mps2']:.2f} "
            f"| {'yes' if r['admissible'] else 'no'} | {r['phase_distance']:.3f} "
            f"| {'**chosen**' if r['chosen'] else ''} |"
        )
    none = sorted(set(table["scenario"]) - set(table.loc[table["chosen"], "scenario"]))
    if none:
        lines += ["", f"No candidate admissible, none chosen: {', '.join(none)}."]
    return "\n".join(lines)


def write_speeds(out: Path, table, markdown: str) -> None:
    """Write ``speed_profiles.csv`` and ``speed_profiles.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "speed_profiles.csv", index=False)
    (out / "speed_profiles.md").write_text(markdown + "\n")
