"""Whether a restarted Dask worker comes back on a loaded machine, with Dask's default lost-worker
timeout and with the one :func:`lavqa_sumo.study.executor.run_dask` sets.

    python benchmarks/dask_restart.py [--busy 6] [--restarts 3]

A ``LocalCluster`` (``SpecCluster``) closes the nanny of a worker that left the scheduler when no worker
of the same name is back within ``distributed.deploy.lost-worker-timeout`` (15 s by default): a restart
slower than that loses the worker for good, and ``restart_workers`` reports it "timed out". Restarts are
what the sweep's time limit does to a hung trial's worker (:class:`lavqa_sumo.study.executor._DaskWatchdog`).
This starts ``--busy`` processes that spin (to load the machine as a CI run does), then, for each timeout,
a 2-worker ``LocalCluster`` (:func:`lavqa_sumo.study.executor.start_local_cluster`) whose workers also
import :data:`lavqa_sumo.study.executor.PRELOAD_MODULE` as they start (Dask's ``preload``; what makes a
start slow here), and restarts one worker after another, printing each restart's status and duration.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

SPIN = "while True: pass"


def _restarts(lost: str, n: int) -> list[tuple[str, float]]:
    import dask
    from distributed import Client, LocalCluster

    from lavqa_sumo.study import executor

    with executor._one_thread_env(), dask.config.set(executor.LOCAL_CLUSTER_CONFIG):
        cluster = LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=50,
            preload=[executor.PRELOAD_MODULE],
        )
    out = []
    with dask.config.set({executor.LOST_WORKER_KEY: lost}), cluster, Client(cluster) as client:
        for i in range(n):
            workers = sorted(client.scheduler_info()["workers"])
            if not workers:
                out.append(("no worker left", 0.0))
                break
            t0 = time.monotonic()
            status = client.restart_workers(
                [workers[i % len(workers)]], timeout=executor.RESTART_TIMEOUT_S, raise_for_error=False
            )
            out.append((next(iter(status.values())), time.monotonic() - t0))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--busy", type=int, default=6, help="spinning processes that load the machine (default 6)")
    parser.add_argument("--restarts", type=int, default=3, help="restarts per timeout (default 3)")
    args = parser.parse_args(argv)
    spinners = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(args.busy)]
    try:
        from lavqa_sumo.study.executor import RESTART_TIMEOUT_S

        for lost in ("15s", f"{RESTART_TIMEOUT_S:g}s"):
            got = _restarts(lost, args.restarts)
            ok = sum(status == "OK" for status, _ in got)
            shown = ", ".join(f"{status} {seconds:.1f} s" for status, seconds in got)
            print(f"lost-worker-timeout {lost}, {args.busy} busy processes: {ok} of {len(got)} came back ({shown})")
    finally:
        for p in spinners:
            p.kill()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
