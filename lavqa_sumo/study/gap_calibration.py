"""A scenario's obstacle arrival gap, chosen on a calibration seed (``python -m lavqa_sumo.calibrate_gaps``,
whose help states the criterion).

:func:`candidates` orders the candidate ranges of ``[obstacle] arrival_gap_s`` as the criterion takes
them, :func:`gap_trials` runs a candidate's ``proceed`` trials, :func:`meets_criterion` judges them,
:func:`calibrate_gap` takes the candidates in order until one meets it, and
:func:`write_gap_calibration` writes every candidate tried to ``arrival_gaps_<scenario>.csv`` and
``.md`` (``results/calibration/``; :func:`chosen_gap` reads the choice back, and a test ties each
built-in scenario's frozen ``arrival_gap_s`` to it).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from lavqa_sumo.core.config import InputError, Range
from lavqa_sumo.core.files import atomic_write_text

__all__ = [
    "CENTRES_S",
    "COLLISION_RATE",
    "CONTACT_AFTER_ZONE_S",
    "CRITERION",
    "GapCandidate",
    "HALF_WIDTHS_S",
    "TRIALS",
    "calibrate_gap",
    "candidate_row",
    "candidates",
    "candidate_order",
    "chosen_gap",
    "gap_calibration_file",
    "gap_trials",
    "gap_trial_results",
    "judge_gap_trials",
    "meets_criterion",
    "write_gap_calibration",
]

CRITERION = (
    "The criterion, fixed before any run (docs/calibration.md): among candidate ranges "
    "[centre - half_width, centre + half_width] of [obstacle] arrival_gap_s, the widest half width first "
    "(0.5 s, then 0.25 s) and within it in order of |centre| (the conflict closest to simultaneous arrival "
    "first), the first for which the proceed trials of the calibration seed (a) collide with the designated "
    "obstacle in 80-100% of trials and (b) make that first contact at most 1 s (median) after the ego's "
    "front enters the obstacle's corridor (the conflict zone). A trial whose first contact is another road "
    "user counts as not colliding with the obstacle. Only proceed runs: no operator result is seen, and the "
    "evaluation seed is never used. The chosen range is then written into the scenario's TOML by hand and "
    "frozen."
)
"""The criterion, as ``arrival_gaps_<scenario>.md`` states it."""

COLLISION_RATE = (0.8, 1.0)
CONTACT_AFTER_ZONE_S = 1.0
CENTRES_S = (0.0, -0.25, 0.25, -0.5, 0.5, -1.0, 1.0)
"""The candidate centres of ``arrival_gap_s`` [s] (``calibrate_gaps`` and the scan's study)."""
HALF_WIDTHS_S = (0.5, 0.25)
"""The candidate half widths [s], the widest taken first."""
TRIALS = 40
"""``proceed`` trials per candidate (``calibrate_gaps``; the scan's study takes fewer, stated in its report)."""


def candidates(centres, half_width_s: float) -> list[Range]:
    """The candidate ranges in the order the criterion takes them (by ``|centre|``, then centre)."""
    return [Range(c - half_width_s, c + half_width_s) for c in sorted(centres, key=lambda c: (abs(c), c))]


def candidate_order(centres, half_widths_s) -> list[Range]:
    """Every candidate, the widest half width first and within it by :func:`candidates`."""
    return [c for w in sorted(half_widths_s, reverse=True) for c in candidates(centres, w)]


def meets_criterion(collision_rate: float, median_contact_after_zone_s: float) -> bool:
    lo, hi = COLLISION_RATE
    return lo <= collision_rate <= hi and median_contact_after_zone_s <= CONTACT_AFTER_ZONE_S


def gap_trial_results(sim, scenario, gap: Range, trials: int, seed: int) -> list:
    """The ``trials`` proceed trials of ``scenario`` that the criterion judges for the arrival gap ``gap``
    (seed ``seed``; the obstacle timed by the gap alone: no extra depart position or time), as
    :class:`~lavqa_sumo.study.trial.TrialResult` objects. A trial that fails raises its ``InputError``."""
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    ob = dataclasses.replace(
        scenario.spec.obstacle, arrival_gap_s=gap, depart_pos_m=Range(0.0, 0.0), depart_time_s=Range(0.0, 0.0)
    )
    trial_sc = dataclasses.replace(scenario, spec=dataclasses.replace(scenario.spec, obstacle=ob))
    return [
        run_trial(
            sim,
            trial_sc,
            TrialConfig(method="proceed", latency_ms=0.0, trial=i, seed=trial_seed(seed, scenario.name, i)),
        )
        for i in range(trials)
    ]


def judge_gap_trials(results) -> tuple[float, float]:
    """What the criterion reads from :func:`gap_trial_results`: the share of trials that collide with the
    designated obstacle, and the median time from the conflict zone to that contact (inf: none)."""
    after = [
        r.row["collision_time_s"] - r.reference.conflict_time_s
        for r in results
        if r.row["collided"] and r.row["collision_with"] == "obstacle"
    ]
    return len(after) / len(results), float(np.median(after)) if after else float("inf")


def gap_trials(sim, scenario, gap: Range, trials: int, seed: int) -> tuple[float, float]:
    """:func:`judge_gap_trials` of :func:`gap_trial_results`: the share of ``trials`` proceed trials that
    collide with the designated obstacle, and the median time from the conflict zone to that contact."""
    return judge_gap_trials(gap_trial_results(sim, scenario, gap, trials, seed))


@dataclass(frozen=True)
class GapCandidate:
    """One candidate range tried, with its ``proceed`` trials' result (a row of the calibration's CSV)."""

    scenario: str
    arrival_gap_low_s: float
    arrival_gap_high_s: float
    seed: int
    trials: int
    collision_rate: float
    median_contact_after_zone_s: float
    """inf: no trial collided with the obstacle."""
    meets: bool
    error: str = ""
    """Why the candidate's trials could not run (then it does not meet the criterion)."""


def calibrate_gap(
    sim,
    scenario,
    centres,
    half_widths_s,
    trials: int,
    seed: int,
    on_candidate: Callable[[GapCandidate], None] | None = None,
) -> tuple[list[GapCandidate], Range | None]:
    """Every candidate tried in the criterion's order (:func:`candidate_order`) up to the first that meets
    it, and that one (None: none did). A candidate whose trials fail with an ``InputError`` (the obstacle
    cannot be timed so) is recorded with its error and does not meet the criterion."""
    rows: list[GapCandidate] = []
    for cand in candidate_order(centres, half_widths_s):
        try:
            rate, med = gap_trials(sim, scenario, cand, trials, seed)
            row = GapCandidate(scenario.name, cand.low, cand.high, seed, trials, rate, med, meets_criterion(rate, med))
        except InputError as exc:
            row = GapCandidate(scenario.name, cand.low, cand.high, seed, trials, math.nan, math.nan, False, str(exc))
        rows.append(row)
        if on_candidate is not None:
            on_candidate(row)
        if row.meets:
            return rows, cand
    return rows, None


def candidate_row(r: GapCandidate) -> str:
    """``r`` as a row of the calibration's Markdown table (arrival gap, collision rate, median contact
    after the conflict zone, whether it meets the criterion)."""
    verdict = "yes" if r.meets else ("no" if not r.error else f"no ({r.error})")
    return (
        f"| [{r.arrival_gap_low_s:g}, {r.arrival_gap_high_s:g}] | {100 * r.collision_rate:.0f}% "
        f"| {r.median_contact_after_zone_s:.2f} | {verdict} |"
    )


def gap_calibration_file(out: Path, scenario: str, suffix: str = ".csv") -> Path:
    """``<out>/arrival_gaps_<scenario>.csv`` (or ``.md``)."""
    return Path(out) / f"arrival_gaps_{scenario}{suffix}"


def write_gap_calibration(out: Path, rows: list[GapCandidate], chosen: Range | None, command: str) -> None:
    """Write one scenario's calibration: every candidate tried (CSV, with a ``chosen`` column) and the
    criterion, the command and the table (Markdown)."""
    name = rows[0].scenario
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fields = [f.name for f in dataclasses.fields(GapCandidate)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([*fields, "chosen"])
    for r in rows:
        is_chosen = chosen is not None and (r.arrival_gap_low_s, r.arrival_gap_high_s) == (chosen.low, chosen.high)
        w.writerow([*(getattr(r, k) for k in fields), is_chosen])
    lines = [
        f"# The arrival gap of {name}, chosen on the calibration seed {rows[0].seed}",
        "",
        f"`{command}`",
        "",
        CRITERION,
        "",
        f"{rows[0].trials} proceed trials per candidate.",
        "",
        "| arrival_gap_s | collision rate | median contact after conflict zone [s] | meets |",
        "|---|---:|---:|---|",
    ]
    lines += [candidate_row(r) for r in rows]
    lines += ["", "Chosen: arrival_gap_s = " + (f"[{chosen.low:g}, {chosen.high:g}]" if chosen else "none"), ""]
    # both written whole (a killed run leaves the old file or the new, never a part), the table last
    atomic_write_text(gap_calibration_file(out, name, ".md"), "\n".join(lines))
    atomic_write_text(gap_calibration_file(out, name), buf.getvalue())


def chosen_gap(path: Path) -> Range | None:
    """The range a written calibration chose (None: none met the criterion)."""
    with Path(path).open(newline="") as f:
        for row in csv.DictReader(f):
            if row["chosen"] == "True":
                return Range(float(row["arrival_gap_low_s"]), float(row["arrival_gap_high_s"]))
    return None
