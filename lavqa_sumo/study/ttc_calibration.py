"""The TTC operators' threshold theta, chosen on a calibration seed (``python -m lavqa_sumo.calibrate_ttc``).

The criterion (:data:`CRITERION`, fixed before any run, and quoted in ``ttc.md``): theta is matched to
lambda on false alarms, on ``proceed`` trials of the calibration seed. :func:`probe_trial` runs one
trial and probes it at the times the cadence trigger would ask; :func:`calibrate_ttc` runs them all and
chooses theta (:func:`matched_threshold`); :func:`ttc_markdown` is the report.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

__all__ = ["CRITERION", "GRID_S", "matched_threshold", "probe_trial", "calibrate_ttc", "ttc_markdown", "write_ttc"]

CRITERION = (
    "The criterion, fixed before any run: theta is matched to lambda on false alarms. On ``proceed`` "
    "trials of the calibration seed (777, never the evaluation seed 2026) of the three paper scenarios, "
    "the ego is probed at the times the cadence trigger would ask (every ``question_interval_s`` through "
    "its approach window, with the obstacle tracked: "
    ":class:`~lavqa_sumo.decision.operator.QuestionTrigger`), perceiving ``LICP(t, 0)`` (the operator's "
    "horizon) and ``TTC(t, 0)`` (:func:`lavqa_sumo.risk.ttc.time_to_collision`) of carrying on. A trial "
    "*fires* for LICP when ``LICP(t, 0) > lambda`` (0.3) at one of those times, and for TTC at theta when "
    "``TTC(t, 0) < theta`` at one of them. Among the trials that do not collide under ``proceed`` (pooled "
    "over the scenarios), LICP fires on a share ``FA``; theta is the largest value on a 0.05 s grid at "
    "which TTC fires on no larger share (at most the same number of those trials): the comparison of the "
    "TTC and LICP operators is then at matched false alarms. The hit rates (the share of colliding trials "
    "fired) are reported beside it but choose nothing. Only ``proceed`` runs: no operator result is seen. "
    "The chosen theta is then written into ``OperatorSpec.ttc_threshold_s``'s default "
    "(:data:`lavqa_sumo.decision.methods.TTC_THRESHOLD_S`) by hand, with the command in a comment, and "
    "frozen."
)
"""The criterion, as ``ttc.md`` states it."""
GRID_S = 0.05
"""theta's grid [s]."""


def matched_threshold(min_ttc_s, fired_licp, grid_s: float = GRID_S, max_s: float = 10.0) -> float:
    """The largest theta on the grid (``grid_s`` .. ``max_s``) at which ``min_ttc_s < theta`` holds for at
    most as many trials as ``fired_licp`` (the non-colliding trials' least TTC and LICP alarms); NaN
    when even the smallest fires on more."""
    m = np.asarray(min_ttc_s, dtype=float)
    allowed = int(np.sum(np.asarray(fired_licp, dtype=bool)))
    grid = np.round(np.arange(1, int(round(max_s / grid_s)) + 1) * grid_s, 9)
    ok = [theta for theta in grid if int(np.sum(m < theta)) <= allowed]
    return float(ok[-1]) if ok else math.nan


def probe_trial(job: tuple) -> dict:
    """One ``proceed`` trial with the tracker on: its peak LICP(t, 0) and least TTC(t, 0) at the times the
    cadence trigger would ask."""
    scenario_name, trial, seed = job
    from lavqa_sumo.decision.methods import OperatorSpec, Scene
    from lavqa_sumo.decision.operator import QuestionTrigger
    from lavqa_sumo.ego.control import Limits
    from lavqa_sumo.risk.licp import LICPSpec
    from lavqa_sumo.risk.ttc import TTCSpec
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import process_simulator
    from lavqa_sumo.study.trial import TrialConfig, _risk_function, _ttc_function, run_trial, trial_seed

    sc = load_scenario(scenario_name)
    spec = OperatorSpec()
    et = sc.ego_type
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    probes: list[tuple[float, float, float]] = []
    trigger: list = []

    def on_step(view) -> None:
        step_s = view.reference.step_s
        if not trigger:
            trigger.append(QuestionTrigger(spec, view.reference, step_s))
        if view.users is None or not view.tracks:
            return
        licp_spec = LICPSpec(horizon_steps=max(1, int(round(spec.horizon_s / step_s))), step_s=step_s)
        args = (view.reference, view.state, limits, view.ego.size, view.users)
        scene = Scene(
            (view.tracks[0][0],),
            (0.0,),
            _risk_function(*args, licp_spec, sc.spec.prediction),
            _ttc_function(*args, TTCSpec(step_s=step_s), sc.spec.prediction),
        )
        if trigger[0].reason(view.k, view.state, scene, None, view.plan):
            trigger[0].asked(view.k)
            probes.append((view.k * step_s, scene.risk(0.0, view.plan), scene.ttc(0.0, view.plan)))

    r = run_trial(
        process_simulator(),
        sc,
        TrialConfig(
            method="proceed",
            latency_ms=0.0,
            trial=trial,
            seed=trial_seed(seed, sc.name, trial),
            record_others=True,  # the tracker and the road graph on, as for an operator method
            on_step=on_step,
        ),
    )
    licp = [p[1] for p in probes]
    ttc = [p[2] for p in probes]
    return {
        "scenario": sc.name,
        "trial": trial,
        "collided": bool(r.row["collided"]),
        "probes": len(probes),
        "peak_licp_0": max(licp) if licp else math.nan,
        "min_ttc_0_s": min(ttc) if ttc else math.inf,
    }


def calibrate_ttc(names, trials: int, seed: int, workers: int):
    """Probe ``trials`` proceed trials of each scenario (``workers`` processes) and choose theta:
    ``(table, theta, lambda)``, the table one row per trial (:func:`probe_trial`'s columns, and whether
    LICP and TTC at theta fired)."""
    import pandas as pd

    from lavqa_sumo.decision.methods import OperatorSpec

    lam = OperatorSpec().risk_threshold
    jobs = [(s, i, seed) for s in names for i in range(trials)]
    with ProcessPoolExecutor(workers) as pool:
        rows = list(pool.map(probe_trial, jobs))
    table = pd.DataFrame(rows)
    table["fired_licp"] = table["peak_licp_0"] > lam
    clear = table[~table["collided"]]
    theta = matched_threshold(clear["min_ttc_0_s"], clear["fired_licp"])
    table["fired_ttc"] = table["min_ttc_0_s"] < theta
    return table, theta, lam


def ttc_markdown(table, theta: float, lam: float, seed: int, command: str) -> str:
    """``ttc.md``: the criterion and, per scenario and over all, the alarm shares of LICP and TTC."""
    lines = [
        f"# TTC threshold theta, calibrated on seed {seed} (`{command}`)",
        "",
        CRITERION,
        "",
        "| scenario | trials | collide (proceed) | LICP(t,0) > lambda: no collision / collision "
        "| TTC(t,0) < theta: no collision / collision |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, g in [*table.groupby("scenario", sort=False), ("all", table)]:
        c, n = g[g["collided"]], g[~g["collided"]]

        def share(frame, col):
            return f"{frame[col].mean():.0%} of {len(frame)}" if len(frame) else "-"

        lines.append(
            f"| {name} | {len(g)} | {g['collided'].mean():.0%} | {share(n, 'fired_licp')} / {share(c, 'fired_licp')} "
            f"| {share(n, 'fired_ttc')} / {share(c, 'fired_ttc')} |"
        )
    lines += ["", f"lambda = {lam:g}; chosen theta = {theta:g} s (grid {GRID_S:g} s)", ""]
    return "\n".join(lines)


def write_ttc(out: Path, table, markdown: str) -> None:
    """Write ``ttc.csv`` (the table) and ``ttc.md`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "ttc.csv", index=False)
    (out / "ttc.md").write_text(markdown)
