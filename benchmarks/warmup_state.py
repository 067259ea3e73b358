"""What a saved warm-up state saves, and whether it restarts the simulation exactly (issue 25, item 5).

    python benchmarks/warmup_state.py SCENARIO [--warmup-s 300] [--steps 1000] [--seed 2026]

On trial 0 of SCENARIO (a name or a file, e.g. a ``python -m lavqa_sumo.scan`` scenario with a
``[traffic] sumocfg``), one simulation at a time:

1. start + warm-up stepped (as without a cache), then ``--steps`` steps with the ego and the obstacle;
2. the warm-up's state made (:func:`lavqa_sumo.sim.sumo.make_warmup_state`'s fresh process, here without
   its exactness check, so the figure exists even where the cache would refuse), then start from it and
   the same steps; the worlds compared with run 1's step by step (what differs first, and how much);
3. the same trial without the background demand (no warm-up): the floor.

Prints seconds per run and the ratios. Needs SUMO; single process.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np


def _worlds(setup, steps: int):
    from lavqa_sumo.sim.sumo import SumoSimulation

    t = time.perf_counter()
    sim = SumoSimulation(setup)
    started = time.perf_counter() - t
    worlds = [sim.world()]
    t = time.perf_counter()
    for _ in range(steps):
        worlds.append(sim.step())
    stepped = time.perf_counter() - t
    state = sim.warmup_state
    sim.close()
    return started, stepped, worlds, state


def _first_difference(a, b) -> str:
    for k, (wa, wb) in enumerate(zip(a, b)):
        if wa == wb:
            continue
        oa, ob = {o.vehicle_id: o for o in wa.obstacles}, {o.vehicle_id: o for o in wb.obstacles}
        only = set(oa) ^ set(ob)
        diff = [v for v in oa if v in ob and oa[v] != ob[v]]
        moved = [
            v
            for v in diff
            if oa[v]._replace(distance_m=0, heading_rad=0) != ob[v]._replace(distance_m=0, heading_rad=0)
        ]
        dpos = max((np.hypot(oa[v].x_m - ob[v].x_m, oa[v].y_m - ob[v].y_m) for v in diff), default=0.0)
        return (
            f"first difference at step {k}: {len(diff)}/{len(oa)} road users differ ({len(moved)} beyond heading "
            f"and odometer), {len(only)} present in one run only, max |dpos| {dpos:.3g} m; ego same: {wa.ego == wb.ego}"
        )
    return "identical at every step"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scenario")
    p.add_argument("--warmup-s", type=float, default=None, help="override the scenario's warmup_s")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--seed", type=int, default=2026)
    a = p.parse_args(argv)
    from lavqa_sumo.scenario.load import draw_start_conditions, load_scenario
    from lavqa_sumo.sim.sumo import WARMUP_SAVE_OPTIONS, setup_options
    from lavqa_sumo.study.trial import trial_seed, trial_setup

    sc = load_scenario(a.scenario)
    seed = trial_seed(a.seed, sc.name, 0)
    setup = trial_setup(sc, draw_start_conditions(sc, np.random.default_rng(seed)), seed)
    if a.warmup_s is not None:
        setup = replace(setup, warmup_s=a.warmup_s)
    if setup.warmup_s <= 0:
        print(f"{a.scenario}: no warm-up (set --warmup-s)", file=sys.stderr)
        return 2
    print(f"{sc.name}: warm-up {setup.warmup_s:g} s at step {setup.step_s:g} s, then {a.steps} steps; seed {seed}")
    before = _worlds(setup, a.steps)
    n_bg = len(before[2][0].obstacles)
    print(f"1. warm-up stepped: start {before[0]:.2f} s + steps {before[1]:.2f} s ({n_bg} road users at step 0)")

    with tempfile.TemporaryDirectory(prefix="warmup_state_") as d:
        state = Path(d) / "state.xml.gz"
        args = ["sumo", *setup_options(setup)]
        code = (
            "import sys, libsumo as ls; ls.start(sys.argv[3:]); ls.simulationStep(float(sys.argv[1]));"
            "ids = ls.vehicle.getIDList();"
            "print(len(ls.person.getIDList()), sum(ls.vehicle.getLateralLanePosition(v) != 0 for v in ids));"
            "ls.simulation.saveState(sys.argv[2]); ls.close()"
        )
        t = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", code, f"{setup.warmup_s!r}", str(state), *args, *WARMUP_SAVE_OPTIONS],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.split()
        made = time.perf_counter() - t
        walking, changing = int(out[-2]), int(out[-1])
        print(
            f"   state made once in {made:.2f} s ({state.stat().st_size / 1e3:.0f} kB): at its time {walking} persons "
            f"walking, {changing} vehicles changing lanes "
            f"(the cache {'refuses' if walking or changing else 'keeps'} it)"
        )
        from lavqa_sumo.sim import sumo as sumo_mod

        key_name = None  # start from the state: the cache folder with the state under its key

        def fixed_key(setup_, options):
            return key_name

        key_name, real = "state", sumo_mod.warmup_state_key
        sumo_mod.warmup_state_key = fixed_key
        try:
            after = _worlds(replace(setup, warmup_cache=Path(d)), a.steps)
        finally:
            sumo_mod.warmup_state_key = real
    print(f"2. from the state ({after[3]}): start {after[0]:.2f} s + steps {after[1]:.2f} s")
    print(f"   {_first_difference(before[2], after[2])}")
    bare = _worlds(replace(setup, extra_routes=(), additional=(), warmup_s=0.0), a.steps)
    print(f"3. without the background demand: start {bare[0]:.2f} s + steps {bare[1]:.2f} s")
    tb, ta, tn = before[0] + before[1], after[0] + after[1], bare[0] + bare[1]
    print(
        f"per run: stepped {tb:.2f} s, from the state {ta:.2f} s, no demand {tn:.2f} s; "
        f"stepped / state {tb / ta:.1f}x, state / no demand {ta / tn:.1f}x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
