"""A scenario's obstacle arrival gap, chosen on a calibration seed (``python -m lavqa_sumo.calibrate_gaps``,
whose help states the criterion).

:func:`candidates` orders the candidate ranges of ``[obstacle] arrival_gap_s`` as the criterion takes
them, :func:`gap_trials` runs a candidate's ``proceed`` trials, :func:`meets_criterion` judges them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lavqa_sumo.core.config import Range

__all__ = ["COLLISION_RATE", "CONTACT_AFTER_ZONE_S", "candidates", "candidate_order", "gap_trials", "meets_criterion"]

COLLISION_RATE = (0.8, 1.0)
CONTACT_AFTER_ZONE_S = 1.0


def candidates(centres, half_width_s: float) -> list[Range]:
    """The candidate ranges in the order the criterion takes them (by ``|centre|``, then centre)."""
    return [Range(c - half_width_s, c + half_width_s) for c in sorted(centres, key=lambda c: (abs(c), c))]


def candidate_order(centres, half_widths_s) -> list[Range]:
    """Every candidate, the widest half width first and within it by :func:`candidates`."""
    return [c for w in sorted(half_widths_s, reverse=True) for c in candidates(centres, w)]


def meets_criterion(collision_rate: float, median_contact_after_zone_s: float) -> bool:
    lo, hi = COLLISION_RATE
    return lo <= collision_rate <= hi and median_contact_after_zone_s <= CONTACT_AFTER_ZONE_S


def gap_trials(sim, scenario, gap: Range, trials: int, seed: int) -> tuple[float, float]:
    """``trials`` proceed trials of ``scenario`` with the obstacle's arrival gap ``gap`` (seed ``seed``):
    the share that collide with the designated obstacle, and the median time from the conflict zone to
    that contact (inf: none). A trial that fails raises its ``InputError``."""
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

    ob = dataclasses.replace(
        scenario.spec.obstacle, arrival_gap_s=gap, depart_pos_m=Range(0.0, 0.0), depart_time_s=Range(0.0, 0.0)
    )
    trial_sc = dataclasses.replace(scenario, spec=dataclasses.replace(scenario.spec, obstacle=ob))
    hits, after = 0, []
    for i in range(trials):
        r = run_trial(
            sim,
            trial_sc,
            TrialConfig(method="proceed", latency_ms=0.0, trial=i, seed=trial_seed(seed, scenario.name, i)),
        )
        if r.row["collided"] and r.row["collision_with"] == "obstacle":
            hits += 1
            after.append(r.row["collision_time_s"] - r.reference.conflict_time_s)
    return hits / trials, float(np.median(after)) if after else float("inf")
