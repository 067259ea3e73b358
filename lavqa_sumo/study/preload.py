"""What the workers' fork server loads once, before it forks any worker (at the edge).

:func:`lavqa_sumo.study.executor.run_isolated` starts its workers from a fork server (where the platform
has one, as Linux and macOS do): a process started afresh, like a spawned worker, that imports this module
and then forks a worker whenever one is asked for. Each worker so starts with the imports done (numpy,
scipy, numba, the trial's modules, libsumo's library) and numba's compiler set up, instead of doing all of
it itself (1.35-1.78 s of imports, then numba's set-up on its first trial:
``benchmarks/worker_startup.py``, docs/performance.md). Nothing here starts a
simulation: libsumo runs one per process, and each worker starts its own.
"""

from __future__ import annotations

from lavqa_sumo.core.jit import JIT
from lavqa_sumo.risk import ekf  # noqa: F401 - the tracker (filterpy, scipy.stats), which the stages import late
from lavqa_sumo.sim.sumo import _libsumo
from lavqa_sumo.study import tasks  # noqa: F401 - the sweep's unit of work and everything it imports

_libsumo()
if JIT:  # load one compiled kernel: numba sets its compiler up on the first one (a few tenths of a second)
    import numpy as np

    from lavqa_sumo.risk.tracking import ctrv_ekf_step

    ctrv_ekf_step(np.zeros(5), np.eye(5), np.zeros(4), 0.01, np.ones(4), 1.0, 1.0)
