"""Bare SUMO's floor (libsumo called directly, :func:`lavqa_sumo.sim.sumo.raw_replay`) in a process that does
nothing else: ``proceed`` trials of the paper's three scenarios, each replayed by the version's
``raw_replay`` (its public-API loop where it has the choice) and by the public-API loop written out here
(the same calls as the boundary's before issue 26, with Python's ``%`` for the angle); the first of two
rounds untimed. ``python -m lavqa_sumo.bench`` measures the same floor in a process that also runs every
method's trials, where it comes out higher. Runs on earlier versions:
``PYTHONPATH=<checkout> python benchmarks/floor_alone.py``.
"""

from __future__ import annotations

import math
import sys
import time


def _written_out(setup, commands) -> tuple[int, float]:
    from lavqa_sumo.sim.sumo import EGO_ID, KEEP_ROUTE_EXACT, process_simulator

    sim = process_simulator().start(setup)
    ls = sim._ls
    v = ls.vehicle
    length = sim._const[EGO_ID][0] if hasattr(sim, "_const") else sim._sizes[EGO_ID][0]
    profiles = list(sim._profiles.items())
    try:
        t0 = time.perf_counter()
        for k, (x, y, h, speed) in enumerate(commands.tolist()):
            half = 0.5 * length
            angle = (90.0 - math.degrees(h)) % 360.0
            v.moveToXY(EGO_ID, "", -1, x + half * math.cos(h), y + half * math.sin(h), angle, KEEP_ROUTE_EXACT)
            v.setSpeed(EGO_ID, max(0.0, speed))
            ls.simulationStep()
            for vid, (profile, inserted) in profiles:
                if vid in v.getIDList():
                    v.setSpeed(vid, profile[min(k + 2 - inserted, len(profile) - 1)])
            for vid in v.getIDList():
                v.getPosition(vid), v.getAngle(vid), v.getSpeed(vid), v.getRoadID(vid)
                v.getLanePosition(vid), v.getDistance(vid)
            ls.simulation.getCollisions()
        return len(commands), time.perf_counter() - t0
    finally:
        sim.close()


def main() -> int:
    from lavqa_sumo.core.resources import PAPER_SCENARIOS
    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim import sumo
    from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed, trial_setup, trial_steps

    public = ("compiled",) if "compiled" in sumo.raw_replay.__code__.co_varnames else ()
    sim = sumo.process_simulator()
    totals = {"the version's raw_replay": [0, 0.0], "the public-API loop written out": [0, 0.0]}
    for rnd in range(2):
        for name in PAPER_SCENARIOS:
            sc = load_scenario(name)
            for i in range(6):
                seed = trial_seed(2026, sc.name, i)
                r = run_trial(sim, sc, TrialConfig("proceed", 300.0, i, seed))
                setup = trial_setup(sc, r.start, seed, True, 0.05, trial_steps(sc, r.reference, 0.05))
                runs = (
                    sumo.raw_replay(setup, r.ego_commands, *([False] if public else [])),
                    _written_out(setup, r.ego_commands),
                )
                for key, (n, t) in zip(totals, runs):
                    if rnd:
                        totals[key][0] += n
                        totals[key][1] += t
    for key, (n, t) in totals.items():
        print(f"{key}: {1e6 * t / n:.1f} us per step ({n} steps)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
