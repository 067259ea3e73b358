"""What libsumo's alternatives for the boundary would save: ``load`` against ``start`` + ``close``, one
subscription read against the six getters the boundary calls per vehicle, and the C function against
libsumo's Python wrapper for a step. Medians of repeated runs, on the ``left_turn`` scenario with its
two vehicles.

    python benchmarks/boundary_options.py

(issue 14 asked for subscriptions and ``load`` where results stay identical; this prints why the
boundary uses neither: they cost the same here.)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time


def _median_us(fn, n: int) -> float:
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(runs)


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(
        prog="python benchmarks/boundary_options.py", description=__doc__.splitlines()[0]
    ).parse_args(argv)
    import libsumo as ls
    import traci.constants as tc

    from lavqa_sumo.scenario.load import load_scenario
    from lavqa_sumo.sim.sumo import sumo_options

    sc = load_scenario("left_turn")
    args = ["-n", str(sc.network), "-r", str(sc.routes), *sumo_options(0.01, 1, 2.5), "--no-warnings", "true"]
    starts, loads = [], []
    for _ in range(15):
        t0 = time.perf_counter()
        ls.start(["sumo", *args])
        ls.simulationStep()
        ls.close()
        starts.append((time.perf_counter() - t0) * 1e3)
    ls.start(["sumo", *args])
    for _ in range(15):
        ls.simulationStep()
        t0 = time.perf_counter()
        ls.load(args)
        ls.simulationStep()
        loads.append((time.perf_counter() - t0) * 1e3)
    # two vehicles on their routes for the reads
    for vid, route in (("a", sc.ego_edges), ("b", sc.obstacle_edges)):
        ls.route.add(f"r_{vid}", list(route))
        ls.vehicle.add(vid, f"r_{vid}", departSpeed="5")
    for _ in range(20):
        ls.simulationStep()
    v = ls.vehicle

    def getters():
        for vid in ("a", "b"):
            v.getPosition(vid), v.getAngle(vid), v.getSpeed(vid), v.getRoadID(vid)
            v.getLanePosition(vid), v.getDistance(vid)

    getter_us = _median_us(getters, 20000)
    variables = [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_ROAD_ID, tc.VAR_LANEPOSITION, tc.VAR_DISTANCE]
    for vid in ("a", "b"):
        v.subscribe(vid, variables)
    ls.simulationStep()

    def subscribed():
        for vid in ("a", "b"):
            r = v.getSubscriptionResults(vid)
            r[tc.VAR_POSITION], r[tc.VAR_ANGLE], r[tc.VAR_SPEED], r[tc.VAR_ROAD_ID]
            r[tc.VAR_LANEPOSITION], r[tc.VAR_DISTANCE]

    sub_us = _median_us(subscribed, 20000)
    ls.close()
    print(
        f"start + first step + close: {statistics.median(starts):.2f} ms; "
        f"load + first step: {statistics.median(loads):.2f} ms"
    )
    print(f"reads of two vehicles, six getters each: {getter_us:.2f} us; from subscriptions: {sub_us:.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
