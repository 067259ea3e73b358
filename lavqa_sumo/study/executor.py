"""Running work items in worker processes whose death the parent survives (at the edge).

libsumo allows one simulation per process and can take its process down on bad input
(../shared/notes/sumo.md), so every trial runs in a worker process, one thread each, never in the
sweep's own process:

* :func:`run_isolated` keeps ``workers`` processes busy, one item each at a time. An item's result (or
  the text of the exception it raised) comes back as it finishes; a worker that dies (a signal, an
  exit) takes only its item with it: the item is reported as failed with the reason (``"worker died:
  SIGSEGV"``) and the worker is replaced.
* :func:`run_dask` does the same on a Dask distributed cluster (an existing scheduler, or a
  ``LocalCluster`` of one-thread worker processes started here). Dask retries an item whose worker
  died on another worker, and reports it failed (``KilledWorker``) when it has killed several.

Results stream to ``on_done(index, result, error)`` in the order they finish; ``error`` is ``None``
or a one-line reason. Workers ignore Ctrl-C (SIGINT): the parent stops them, so an interrupted run
leaves no half-reported item behind.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from multiprocessing.connection import wait

from lavqa_sumo.core.config import InputError

__all__ = ["run_isolated", "run_dask", "check_dask_scheduler", "ONE_THREAD_ENV"]

ONE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "LAVQA_SUMO_THREADS": "1",
}
"""Set in every worker's environment: one thread each (numeric libraries and the LICOM's pool)."""


class _Failure:
    """An exception raised by an item, as text (libsumo's exceptions cannot be pickled)."""

    def __init__(self, reason: str):
        self.reason = reason


def _worker_main(conn, work) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the workers
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        index, item = msg
        try:
            result = work(item)
        except BaseException as exc:  # anything an item raises becomes its error record
            result = _Failure(f"{type(exc).__name__}: {exc}".replace("\n", " "))
        try:
            conn.send((index, result))
        except Exception as exc:  # a result that does not pickle (an exception object in it, say)
            conn.send((index, _Failure(f"the result could not be sent back: {type(exc).__name__}: {exc}")))


def _death_reason(exitcode) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            return f"worker died: {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"worker died: signal {-exitcode}"
    return f"worker died: exit code {exitcode}"


class _one_thread_env:
    """Set :data:`ONE_THREAD_ENV` while processes are started (they inherit it), then restore."""

    def __enter__(self):
        self.old = {k: os.environ.get(k) for k in ONE_THREAD_ENV}
        os.environ.update(ONE_THREAD_ENV)

    def __exit__(self, *exc):
        for k, v in self.old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _Worker:
    def __init__(self, ctx, work):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker_main, args=(child, work), daemon=True)
        with _one_thread_env():
            self.process.start()
        child.close()
        self.index = None  # the item it is running
        self.started = 0.0  # when it was handed that item (time.monotonic)

    def stop(self, kill: bool = False) -> None:
        if self.process.is_alive():
            if kill:
                self.process.kill()
            else:
                try:
                    self.conn.send(None)
                except (BrokenPipeError, OSError):
                    pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def run_isolated(items, work, on_done, workers: int = 1, timeout_s: float | None = None) -> None:
    """Run ``work(item)`` for every item in ``workers`` isolated processes (module docstring); an item
    still running after ``timeout_s`` is killed with its worker and reported as timed out.

    ``work`` must be importable by name (it is sent to spawned processes). Items are handed out in
    order. On KeyboardInterrupt the workers are killed and the interrupt propagates; items finished
    until then have been reported.
    """
    items = list(items)
    if not items:
        return
    ctx = multiprocessing.get_context("spawn")
    pool = [_Worker(ctx, work) for _ in range(max(1, min(workers, len(items))))]
    next_item = 0
    running = 0
    try:

        def assign(w: _Worker) -> None:
            nonlocal next_item, running
            if next_item < len(items):
                w.index = next_item
                w.started = time.monotonic()
                w.conn.send((next_item, items[next_item]))
                next_item += 1
                running += 1

        def replace(w: _Worker) -> None:
            """Retire a dead worker; a fresh one takes the next item, if any is left."""
            w.stop(kill=True)
            pool.remove(w)
            if next_item < len(items):
                fresh = _Worker(ctx, work)
                pool.append(fresh)
                assign(fresh)

        for w in pool:
            assign(w)
        while running:
            busy = [w for w in pool if w.index is not None]
            left = None
            if timeout_s is not None:
                left = max(0.0, min(w.started for w in busy) + timeout_s - time.monotonic())
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=left)
            if timeout_s is not None:
                now = time.monotonic()
                for w in [w for w in busy if now - w.started >= timeout_s and w.conn not in ready]:
                    index, w.index = w.index, None  # hung: kill it with its item, a fresh worker goes on
                    running -= 1
                    replace(w)
                    on_done(index, None, f"timed out after {timeout_s:g} s (worker killed)")
            for w in list(pool):
                if w.index is None:
                    continue
                got = None
                if w.conn in ready or w.process.sentinel in ready:
                    try:
                        if w.conn.poll():
                            got = w.conn.recv()
                    except (EOFError, OSError):
                        got = None
                    if got is None and (w.process.sentinel in ready or not w.process.is_alive()):
                        # the worker died with the item: report it, replace the worker
                        index, w.index = w.index, None
                        running -= 1
                        w.process.join()
                        reason = _death_reason(w.process.exitcode)
                        replace(w)
                        on_done(index, None, reason)
                        continue
                if got is not None:
                    index, result = got
                    w.index = None
                    running -= 1
                    if isinstance(result, _Failure):
                        on_done(index, None, result.reason)
                    else:
                        on_done(index, result, None)
                    if w.process.is_alive():
                        assign(w)
                    else:  # it died after answering: replace it before handing out more
                        replace(w)
    except BaseException:
        for w in pool:
            w.stop(kill=True)
        pool = []
        raise
    finally:
        for w in pool:
            w.stop()


CONNECT_TIMEOUT = "30s"
"""How long a sweep tries to reach a Dask scheduler."""


def _refuse_threaded_workers(client, scheduler) -> None:
    """libsumo is not thread-safe: two trials in one process give wrong results (../shared/notes/sumo.md)."""
    info = client.scheduler_info().get("workers", {})
    threaded = sorted(addr for addr, w in info.items() if w.get("nthreads", 1) > 1)
    if threaded:
        raise InputError(
            f"--dask-scheduler {scheduler}: worker {threaded[0]} runs "
            f"{info[threaded[0]]['nthreads']} threads; start the workers with --nthreads 1 "
            "(libsumo allows one simulation per process)"
        )


def check_dask_scheduler(scheduler: str, timeout: str | None = None) -> None:
    """Connect to the scheduler and check its workers, before a sweep writes anything: an unreachable
    scheduler or a worker with several threads is an :class:`InputError`."""
    from distributed import Client

    try:
        client = Client(scheduler, timeout=timeout or CONNECT_TIMEOUT)
    except OSError as exc:  # no scheduler at that address
        raise InputError(str(exc).replace("\n", " ")) from None
    try:
        _refuse_threaded_workers(client, scheduler)
    finally:
        client.close()


def run_dask(items, work, on_done, *, scheduler: str | None = None, workers: int = 1, keys=None) -> None:
    """Run ``work(item)`` for every item on a Dask cluster, reporting results as they arrive.

    ``scheduler``: the address of a running scheduler (``tcp://host:8786``); without it a
    ``LocalCluster`` of ``workers`` one-thread worker processes is started for the run and closed after.
    ``keys``: a unique, deterministic name per item (Dask's task keys).
    """
    from distributed import Client, LocalCluster, as_completed

    items = list(items)
    if not items:
        return
    cluster = None
    if scheduler is None:
        with _one_thread_env():  # the nanny restarts a dead worker with this environment too
            cluster = LocalCluster(
                n_workers=max(1, workers), threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
            )
    client = Client(cluster if cluster is not None else scheduler, timeout=CONNECT_TIMEOUT)
    try:
        _refuse_threaded_workers(client, scheduler)
        futures = client.map(work, items, key=list(keys) if keys is not None else None, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                result = fut.result()
            except BaseException as exc:  # KilledWorker, or an exception Dask could not carry
                if isinstance(exc, KeyboardInterrupt):
                    raise
                on_done(i, None, f"{type(exc).__name__}: {exc}".replace("\n", " "))
                continue
            on_done(i, result, None)
            fut.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
