"""The regime map (issue 24 item 7): where latency-awareness pays, as a function of the look-ahead
horizon and the speed at which the ego meets the conflict (``python -m lavqa_sumo.regime``).

One sweep per cell: a speed profile of a paper scenario (the built-in one, whose turn is the network's,
or a turn-speed variant of ``experiments/turn_speed/``, each with its arrival gap calibrated on the
calibration seed) at one LICP horizon, methods baseline, lavqa and zero_latency, tau 200/300/400 ms, on
the evaluation seed. Per cell and tau: the reduction ratio baseline / LAVQA with its paired bootstrap
interval and McNemar p, and LAVQA's distance to the zero-latency operator (its collision rate minus the
oracle's) with its paired bootstrap interval. It answers: under which conditions does the paper's 4-9x
appear?
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

import numpy as np

from lavqa_sumo.core.resources import PAPER_SCENARIOS, data_root, shown_path

__all__ = [
    "HORIZONS_S",
    "LATENCIES_MS",
    "METHODS",
    "TRIALS",
    "Profile",
    "profiles",
    "cell_config",
    "cell_rows",
    "run_regime",
    "regime_markdown",
]

HORIZONS_S = (0.4, 1.0, 2.0, 3.0)
"""The LICP horizons after the answer takes effect [s]: the paper's text (0.4 s, l.389) to beyond the
co-author's harness (2 s)."""
LATENCIES_MS = (200.0, 300.0, 400.0)
METHODS = ("baseline", "lavqa", "zero_latency")
TRIALS = 40
"""Trials per cell (the paper's 100 for the whole grid would take about an hour here)."""


@dataclasses.dataclass(frozen=True)
class Profile:
    """A speed profile of a scenario: ``scenario`` a built-in name or a scenario file, ``turn_speed_mps``
    its turn's speed limit (None: the network's own)."""

    name: str
    scenario: str
    turn_speed_mps: float | None = None

    @property
    def label(self) -> str:
        return "network" if self.turn_speed_mps is None else f"{self.turn_speed_mps:g} m/s"

    @property
    def slug(self) -> str:
        return f"{self.name}_{'network' if self.turn_speed_mps is None else f'{self.turn_speed_mps:g}mps'}"


def profiles(root: Path | None = None) -> list[Profile]:
    """Every paper scenario as built in (at its own turn speed) and each turn-speed variant
    ``experiments/turn_speed/<name>_*.toml`` there is, per scenario the fastest turn first (the network's
    own, ``turn_speed_mps`` None, before any limit)."""
    from lavqa_sumo.scenario.load import load_scenario

    folder = (root or data_root() / "experiments") / "turn_speed"
    out = []
    for name in PAPER_SCENARIOS:
        found = [Profile(name, name, load_scenario(name).spec.maneuver.turn_speed_mps)]
        for path in sorted(folder.glob(f"{name}_*.toml")) if folder.is_dir() else ():
            found.append(Profile(name, shown_path(path), load_scenario(str(path)).spec.maneuver.turn_speed_mps))
        out += sorted(found, key=lambda p: -(math.inf if p.turn_speed_mps is None else p.turn_speed_mps))
    return out


def cell_config(profile: Profile, horizon_s: float, trials: int, seed: int, workers: int, out: Path, base=None):
    """The sweep of one cell: ``base`` (default: the paper's study, ``experiments/paper.toml``, so the
    map follows the study's default loop and kinematics) at the profile, the horizon and the map's
    latencies, methods, trials and seed."""
    from lavqa_sumo.core.resources import paper_study_file
    from lavqa_sumo.study.sweep import sweep_config_from_file

    base = base if base is not None else sweep_config_from_file(paper_study_file())
    return dataclasses.replace(
        base,
        scenarios=(profile.scenario,),
        latency_ms=LATENCIES_MS,
        methods=METHODS,
        trials=trials,
        seed=seed,
        workers=workers,
        operator=dataclasses.replace(base.operator, horizon_s=horizon_s),
        out=str(out / f"{profile.slug}_h{horizon_s:g}".replace(".", "_")),
    )


def cell_rows(profile: Profile, horizon_s: float, trials_table, conflict_speed_mps: float) -> list[dict]:
    """A cell's rows, one per tau, from its sweep's trials table (``scenario``, ``method``,
    ``latency_ms``, ``trial``, ``collided``)."""
    from lavqa_sumo.study.stats import (
        BOOTSTRAP_SEED,
        bootstrap_difference_ci,
        bootstrap_ratio_ci,
        mcnemar_exact_p,
        wilson_interval,
    )

    out = []
    for lat in LATENCIES_MS:
        hits = {}
        for m in METHODS:
            g = trials_table[(trials_table["method"] == m) & (trials_table["latency_ms"] == lat)]
            hits[m] = g.sort_values("trial")["collided"].astype(bool).to_numpy()
        b, lv, z = hits["baseline"], hits["lavqa"], hits["zero_latency"]
        n = len(b)
        rb, rl, rz = (float(np.mean(x)) if n else math.nan for x in (b, lv, z))
        ratio = rb / rl if rl > 0 else (math.inf if rb > 0 else math.nan)
        rng = np.random.default_rng(BOOTSTRAP_SEED)
        lo, hi = bootstrap_ratio_ci(b, lv, rng)
        dlo, dhi = bootstrap_difference_ci(lv, z, np.random.default_rng(BOOTSTRAP_SEED))
        wl, wh = wilson_interval(int(lv.sum()), n)
        out.append(
            {
                "scenario": profile.name,
                "profile": profile.label,
                "turn_speed_mps": math.nan if profile.turn_speed_mps is None else profile.turn_speed_mps,
                "conflict_speed_mps": conflict_speed_mps,
                "horizon_s": horizon_s,
                "latency_ms": lat,
                "trials": n,
                "baseline_rate": rb,
                "lavqa_rate": rl,
                "lavqa_ci_low": wl,
                "lavqa_ci_high": wh,
                "zero_latency_rate": rz,
                "reduction_ratio": ratio,
                "ratio_ci_low": lo,
                "ratio_ci_high": hi,
                "mcnemar_p": mcnemar_exact_p(int((b & ~lv).sum()), int((lv & ~b).sum())),
                "lavqa_minus_zero": rl - rz,
                "difference_ci_low": dlo,
                "difference_ci_high": dhi,
            }
        )
    return out


def conflict_speed(profile: Profile) -> float:
    """The ego's speed as its footprint first enters the obstacle's lanes, on the reference from the
    middle of the scenario's start ranges [m/s]."""
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.reference import reference_for
    from lavqa_sumo.study.speed_calibration import measure

    sc = load_scenario(profile.scenario)
    e = sc.spec.ego
    ref = reference_for(
        process_simulator(),
        sc,
        0.5 * (e.depart_pos_m.low + e.depart_pos_m.high),
        0.5 * (e.depart_speed_mps.low + e.depart_speed_mps.high),
    )
    return measure(ref)["conflict_speed_mps"]


def run_regime(
    cells: list[tuple[Profile, float]],
    trials: int,
    seed: int,
    workers: int,
    out: Path,
    run: Callable,
):
    """Every cell's sweep (``run(config)`` returns its :class:`~lavqa_sumo.study.sweep.SweepResult`) and
    the table (pandas DataFrame; None if a sweep was interrupted), with the results."""
    import pandas as pd

    rows, results, speeds = [], [], {}
    for profile, h in cells:
        result = run(cell_config(profile, h, trials, seed, workers, out))
        results.append(result)
        if result.interrupted or result.summary is None:
            return None, results
        if profile not in speeds:
            speeds[profile] = conflict_speed(profile)
        rows += cell_rows(profile, h, result.trials, speeds[profile])
    return pd.DataFrame(rows), results


def _ratio(r) -> str:
    if math.isnan(r["reduction_ratio"]):
        return "neither collides"

    def f(x):
        return "inf" if math.isinf(x) else ("-" if math.isnan(x) else f"{x:.2f}")

    return f"{f(r['reduction_ratio'])}x [{f(r['ratio_ci_low'])}-{f(r['ratio_ci_high'])}]"


def regime_markdown(table, command: str) -> str:
    """Per scenario: rows the profile and horizon, per tau ``ratio [95% CI] (p); LAVQA - zero latency``."""
    lines = [
        "# The regime map: where latency-awareness pays",
        "",
        f"Command: `{command}` (evaluation seed; {int(table['trials'].iloc[0])} trials per cell). Each cell: "
        "the reduction ratio baseline / LAVQA with its paired bootstrap 95% interval and McNemar p, then "
        "LAVQA's collision rate minus the zero-latency operator's in percentage points with its paired "
        "bootstrap 95% interval. Conflict speed: the ego's as its footprint enters the obstacle's lanes.",
        "",
    ]
    lats = sorted(set(table["latency_ms"]))
    for sc, g in table.groupby("scenario", sort=False):
        lines += [
            f"## {sc}",
            "",
            "| turn speed | conflict speed [m/s] | horizon [s] | baseline / LAVQA / zero latency at 400 ms | "
            + " | ".join(f"{lat:g} ms: ratio (p); LAVQA - zero [pp]" for lat in lats)
            + " |",
            "|---|---:|---:|---:|" + "---:|" * len(lats),
        ]
        for (prof, h), gh in g.groupby(["profile", "horizon_s"], sort=False):
            last = gh[gh["latency_ms"] == lats[-1]].iloc[0]
            cells = []
            for lat in lats:
                r = gh[gh["latency_ms"] == lat].iloc[0]
                d = 100 * r["lavqa_minus_zero"]
                cells.append(
                    f"{_ratio(r)} ({r['mcnemar_p']:.2g}); {d:+.1f} [{100 * r['difference_ci_low']:+.1f}, "
                    f"{100 * r['difference_ci_high']:+.1f}]"
                )
            rates = (
                f"{100 * last['baseline_rate']:.0f} / {100 * last['lavqa_rate']:.0f} / "
                f"{100 * last['zero_latency_rate']:.0f}%"
            )
            lines.append(
                f"| {prof} | {gh['conflict_speed_mps'].iloc[0]:.1f} | {h:g} | {rates} | " + " | ".join(cells) + " |"
            )
        lines.append("")
    return "\n".join(lines).rstrip()
