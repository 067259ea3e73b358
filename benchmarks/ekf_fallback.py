"""What the tracker's step costs without the compiled kernels (issue 36).

Without numba (``LAVQA_SUMO_JIT=0``) :meth:`lavqa_sumo.risk.ekf.CTRVTracker.step` runs the compiled
kernel's loops as Python (:func:`lavqa_sumo.risk.tracking.ctrv_ekf_step`), so that a study run without
the kernels has the compiled run's bits; before, it ran the numpy filter (``predict_dt`` then
``correct``), which rounds differently. This prints the microseconds per step of the three in fresh
processes (the compiled kernel; the kernel as Python; the numpy filter), each the median of
``--repeats`` timings of ``--steps`` steps of one tracker on a straight road, and their ratios.

    python benchmarks/ekf_fallback.py --steps 2000 --repeats 5

Exit codes: 0 done, 2 bad input (one line).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

PROG = "python benchmarks/ekf_fallback.py"

_TIMING = """
import json, statistics, sys, time
import numpy as np
from lavqa_sumo.risk.ekf import CTRVTracker
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec
steps, repeats, which = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
tr = CTRVTracker(np.array([0.0, 0.0, 0.3, 10.0]), PerceptionSpec(), TrackingSpec())
zs = [np.array([0.1 * k * np.cos(0.3), 0.1 * k * np.sin(0.3), 0.3, 10.0]) for k in range(steps)]
def run():
    for z in zs:
        if which == "numpy filter":
            tr.predict_dt(0.01)
            tr.correct(z)
        else:
            tr.step(z, 0.01)
run()  # the first call compiles or loads the kernel
times = []
for _ in range(repeats):
    t0 = time.perf_counter()
    run()
    times.append((time.perf_counter() - t0) / steps)
print(json.dumps(statistics.median(times) * 1e6))
"""

PATHS = {
    "compiled kernel": ("step", {}),
    "kernel as Python": ("step", {"LAVQA_SUMO_JIT": "0"}),
    "numpy filter": ("numpy filter", {"LAVQA_SUMO_JIT": "0"}),
}


def _time(which: str, env_extra: dict, steps: int, repeats: int) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("LAVQA_SUMO_JIT", "NUMBA_DISABLE_JIT")}
    done = subprocess.run(
        [sys.executable, "-c", _TIMING, str(steps), str(repeats), which],
        env={**env, **env_extra},
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(done.stdout.strip().splitlines()[-1]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        print(f"{PROG}: --steps and --repeats must be at least 1", file=sys.stderr)
        return 2
    us = {name: _time(which, extra, args.steps, args.repeats) for name, (which, extra) in PATHS.items()}
    for name, t in us.items():
        print(f"{name:18s} {t:8.1f} us per step")
    print(f"kernel as Python / numpy filter: {us['kernel as Python'] / us['numpy filter']:.2f}x")
    print(f"kernel as Python / compiled kernel: {us['kernel as Python'] / us['compiled kernel']:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
