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
  died on another worker, and reports it failed when it has killed several (``"worker died:
  KilledWorker: 4 workers died while running it"``, Dask's ``allowed-failures`` plus one); with
  ``timeout_s`` an item still running then is reported as timed out, cancelled, and its worker
  restarted by its nanny (:class:`_DaskWatchdog`).

Results stream to ``on_done(index, result, error)`` in the order they finish; ``error`` is ``None``
or a one-line reason. Workers ignore Ctrl-C (SIGINT): the parent stops them, so an interrupted run
leaves no half-reported item behind.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from functools import partial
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


class _Started:
    """Sent (the class itself) by a worker as it takes an item: the item's time limit runs from then, not
    from when it was handed to a worker still starting (a fresh process's imports take seconds, more on a
    loaded machine)."""


STARTUP_LIMIT_S = 120.0
"""The least time a worker is given to start and take its item (its imports: libsumo, numba, scipy),
however short the items' own limit: a start-up is not a trial, and on a loaded machine it takes many
seconds (a hung trial is still killed at the items' limit once its worker has taken it)."""


def _worker_main(conn, work, env: dict[str, str]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the workers
    # the parent's environment as it is now (a fork server's children would otherwise have the one it
    # had when the server started): as a spawned worker's
    os.environ.clear()
    os.environ.update(env)
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        index, item = msg
        conn.send((index, _Started))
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


PRELOAD_MODULE = "lavqa_sumo.study.preload"
"""What a worker imports before its first item: the process pool's fork server imports it before it forks
any worker (:func:`run_isolated`), a Dask worker before it announces its first item (:func:`run_dask`)."""


def _context():
    """Where the platform has one, a fork server that has imported :mod:`lavqa_sumo.study.preload`
    (started, with :data:`ONE_THREAD_ENV`, by the first worker this process starts, and kept until it
    ends): each worker is a fork of it, its imports done. Else (Windows) spawned workers, each doing
    its own imports. Either way a worker is a process of its own, with the parent's environment, that
    has never run a simulation."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([PRELOAD_MODULE])
    return ctx


class _Worker:
    def __init__(self, ctx, work):
        self.conn, child = ctx.Pipe()
        with _one_thread_env():
            self.process = ctx.Process(target=_worker_main, args=(child, work, dict(os.environ)), daemon=True)
            self.process.start()
        child.close()
        self.index = None  # the item it is running
        self.group = None  # that item's group
        self.started = 0.0  # when it was handed that item, then when it took it (time.monotonic)
        self.taken = False  # whether it has taken that item (sent _Started)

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


class _Queue:
    """The items not yet handed out, by group: a worker keeps to its group (items that share a
    worker-side cache, such as one trial's methods and latencies sharing its reference), takes the first
    group nobody has when its own is done, and helps with the largest one left at the end."""

    def __init__(self, n: int, groups):
        keys = list(range(n)) if groups is None else list(groups)
        if len(keys) != n:
            raise ValueError(f"{len(keys)} groups for {n} items")
        self.pending: dict = {}
        for i, key in enumerate(keys):
            self.pending.setdefault(key, []).append(i)
        for q in self.pending.values():
            q.reverse()  # popped from the end: in item order
        self.owner: dict = {}  # group -> the worker (id) keeping to it
        self.left = n

    def take(self, worker_id: int, last_group):
        """``(index, group)`` of the next item for a worker whose last item was of ``last_group``."""
        if not self.left:
            return None
        group = last_group if self.pending.get(last_group) else None
        if group is None:
            group = next((g for g, q in self.pending.items() if q and g not in self.owner), None)
        if group is None:  # every group left is someone's: help with the largest
            group = max((g for g, q in self.pending.items() if q), key=lambda g: len(self.pending[g]))
        self.owner[group] = worker_id
        self.left -= 1
        index = self.pending[group].pop()
        if not self.pending[group]:
            del self.pending[group]
        return index, group


def run_isolated(items, work, on_done, workers: int = 1, timeout_s: float | None = None, groups=None) -> None:
    """Run ``work(item)`` for every item in ``workers`` isolated processes (module docstring); an item
    still running ``timeout_s`` after its worker took it is killed with its worker and reported as timed
    out (as is one whose worker has not taken it :data:`STARTUP_LIMIT_S`, or ``timeout_s`` if longer,
    after it was handed over).

    ``work`` must be importable by name (it is sent to spawned processes). Items are handed out in
    order; with ``groups`` (a key per item) a worker keeps to the items of one group while it has any,
    then takes the first group no worker has (so items that share a worker's cache, one trial's runs
    sharing its reference, are mostly run by one worker, the cache filled once). On KeyboardInterrupt
    the workers are killed and the interrupt propagates; items finished until then have been reported.
    """
    items = list(items)
    if not items:
        return
    ctx = _context()
    pool = [_Worker(ctx, work) for _ in range(max(1, min(workers, len(items))))]
    queue = _Queue(len(items), groups)
    running = 0
    try:

        def assign(w: _Worker, last_group=None) -> None:
            nonlocal running
            got = queue.take(id(w), last_group)
            if got is not None:
                w.index, w.group = got
                w.started, w.taken = time.monotonic(), False
                w.conn.send((w.index, items[w.index]))
                running += 1

        def replace(w: _Worker) -> None:
            """Retire a dead worker; a fresh one takes the next item, if any is left."""
            w.stop(kill=True)
            pool.remove(w)
            if queue.left:
                fresh = _Worker(ctx, work)
                pool.append(fresh)
                assign(fresh, w.group)  # it carries on with the dead one's group

        def limit_s(w: _Worker) -> float:
            assert timeout_s is not None
            return timeout_s if w.taken else max(timeout_s, STARTUP_LIMIT_S)

        for w in pool:
            assign(w)
        while running:
            busy = [w for w in pool if w.index is not None]
            left = None
            if timeout_s is not None:
                left = max(0.0, min(w.started + limit_s(w) for w in busy) - time.monotonic())
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=left)
            if timeout_s is not None:
                now = time.monotonic()
                for w in [w for w in busy if now - w.started >= limit_s(w) and w.conn not in ready]:
                    index, w.index = w.index, None  # hung: kill it with its item, a fresh worker goes on
                    running -= 1
                    waited = limit_s(w)
                    replace(w)
                    on_done(index, None, f"timed out after {waited:g} s (worker killed)")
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
                if got is not None and got[1] is _Started:
                    w.started, w.taken = time.monotonic(), True  # the item's own limit runs from now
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
                        assign(w, w.group)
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

STARTED_TOPIC = "lavqa-item-started"
"""The Dask event topic on which a worker announces that it starts an item (``{"key", "worker"}``)."""

WATCH_EVERY_S = 0.25
"""How often :func:`run_dask` looks for items over their time limit [s]."""

RESTART_TIMEOUT_S = 60.0
"""How long a restart of a timed-out item's worker may take (its nanny kills it after 4 s) [s]. While
:func:`run_dask` runs, Dask's ``distributed.deploy.lost-worker-timeout`` is at least this long too: a
``LocalCluster`` closes the nanny of a worker that has not come back within it (15 s by default), and a
restart on a loaded machine can take longer (with six spinning processes on two cores a worker that
imports the trial's modules as it starts took 11.9-14.7 s to restart, and one restart in three lost its
worker for good: ``benchmarks/dask_restart.py``)."""

LOST_WORKER_KEY = "distributed.deploy.lost-worker-timeout"

LOCAL_CLUSTER_CONFIG = {"distributed.scheduler.worker-saturation": 1.0}
"""Dask settings of the ``LocalCluster`` that :func:`run_dask` starts: a one-thread worker holds only
the item it runs (Dask's default 1.1 sends it a second one to wait), so a worker killed by its item
takes no other item with it (Dask counts a death against every item the worker held, and gives one
up as ``KilledWorker`` after four)."""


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


def _announced(work, item):
    """``work(item)`` on a Dask worker, after importing :data:`PRELOAD_MODULE` (once per worker) and then
    telling the client that it starts (topic :data:`STARTED_TOPIC`): the item's time limit counts from
    here, not from when it was queued, nor the worker's imports and numba's set-up (the slowest trial run
    of a small sweep on fresh workers 2.97 s with them inside the clock, 0.74 s without:
    ``benchmarks/dask_first_trial.py``)."""
    import importlib

    from distributed import get_worker

    importlib.import_module(PRELOAD_MODULE)
    worker = get_worker()
    worker.log_event(STARTED_TOPIC, {"key": str(worker.get_current_task()), "worker": worker.address})
    return work(item)


async def _remove_worker(address: str, dask_scheduler=None) -> None:
    """On the scheduler: forget a worker and tell it to close (one without a nanny cannot be restarted)."""
    await dask_scheduler.remove_worker(address=address, close=True, stimulus_id=f"lavqa-timeout-{time.time()}")


class _DaskWatchdog:
    """The client side of :func:`run_dask`'s per-item time limit.

    Workers announce each item as they start it (:func:`_announced`); the announcement's arrival here
    starts its clock (this machine's ``time.monotonic``, so the clocks of the cluster's machines do not
    matter). An item whose clock has run ``timeout_s`` and which the scheduler still shows processing
    on the worker that announced it is overdue (:meth:`overdue`); :meth:`stop` cancels it, so that Dask
    does not run it again elsewhere, and restarts its worker through the worker's nanny (which kills
    the process, a hung SUMO with it, after 4 s, and starts a fresh one). A worker without a nanny is
    removed from the cluster instead.
    """

    def __init__(self, client, timeout_s: float):
        self.client = client
        self.timeout_s = timeout_s
        self._lock = threading.Lock()  # the announcements arrive on the client's event-loop thread
        self._started: dict[str, tuple[str, float]] = {}  # key -> (worker, time.monotonic() of arrival)
        self._over: set[str] = set()  # keys done or given up: a late announcement is ignored
        client.subscribe_topic(STARTED_TOPIC, self._on_started)

    def _on_started(self, event) -> None:
        _, msg = event
        with self._lock:
            if msg["key"] not in self._over:
                self._started[msg["key"]] = (msg["worker"], time.monotonic())

    def forget(self, key: str) -> None:
        """The item ``key`` came back (a result or an error): its clock stops."""
        with self._lock:
            self._started.pop(key, None)
            self._over.add(key)

    def overdue(self) -> list[tuple[str, str]]:
        """``(key, worker)`` of every item running longer than ``timeout_s`` (asks the scheduler only
        when some clock has run out: an item whose worker died since it started is not overdue)."""
        now = time.monotonic()
        with self._lock:
            late = [(k, w) for k, (w, t0) in self._started.items() if now - t0 >= self.timeout_s]
        if not late:
            return []
        processing = self.client.processing()
        return [(k, w) for k, w in late if k in processing.get(w, ())]

    def stop(self, future, worker: str) -> str:
        """Cancel the overdue item ``future`` and restart (or remove) its worker; the reason to record."""
        self.forget(future.key)
        future.cancel()
        how = "worker killed"
        try:
            try:
                status = self.client.restart_workers([worker], timeout=RESTART_TIMEOUT_S, raise_for_error=False)
            except ValueError:  # no nanny: it cannot be restarted
                self.client.run_on_scheduler(_remove_worker, worker)
                how = "worker removed from the cluster"
            else:
                if status.get(worker) not in (None, "OK"):
                    how = "worker removed from the cluster"  # Dask removes one that did not stop in time
        except Exception as exc:  # the record still says what happened to the item
            how = f"its worker could not be stopped: {type(exc).__name__}: {exc}"
        return f"timed out after {self.timeout_s:g} s ({how})"


def _dask_reason(exc: BaseException) -> str:
    """An item's error as one line; ``KilledWorker`` (its workers kept dying) without the last worker's
    address, so that the record does not depend on where the item ran."""
    from distributed import KilledWorker

    if isinstance(exc, KilledWorker):
        tries = getattr(exc, "allowed_failures", None)
        n = f"{tries + 1} workers" if isinstance(tries, int) else "the workers"
        return f"worker died: KilledWorker: {n} died while running it"
    return f"{type(exc).__name__}: {exc}".replace("\n", " ")


def start_local_cluster(workers: int, timeout_s: float | None = None):
    """The ``LocalCluster`` of ``workers`` one-thread worker processes that :func:`run_dask` runs on
    without a scheduler's address: with :data:`LOCAL_CLUSTER_CONFIG`, :data:`ONE_THREAD_ENV` (which the
    nanny gives a restarted worker too), and, with a time limit ``timeout_s``, a ``worker-ttl``
    of at least twice it (a worker whose hung item holds the GIL sends no heartbeats, and Dask would
    otherwise drop it and run the item again elsewhere before the limit is reached)."""
    import dask
    from distributed import LocalCluster

    settings: dict = dict(LOCAL_CLUSTER_CONFIG)
    if timeout_s is not None:
        settings["distributed.scheduler.worker-ttl"] = f"{max(300.0, 2 * timeout_s):g}s"
    with _one_thread_env(), dask.config.set(settings):
        return LocalCluster(
            n_workers=max(1, workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=40,
        )


def run_dask(
    items,
    work,
    on_done,
    *,
    scheduler: str | None = None,
    workers: int = 1,
    keys=None,
    timeout_s: float | None = None,
) -> None:
    """Run ``work(item)`` for every item on a Dask cluster, reporting results as they arrive.

    ``scheduler``: the address of a running scheduler (``tcp://host:8786``); without it a
    ``LocalCluster`` of ``workers`` one-thread worker processes is started for the run and closed after
    (:func:`start_local_cluster`). ``keys``: a unique, deterministic name per item (Dask's task
    keys). ``timeout_s``: the wall-clock limit of one item, from when a worker starts it: an item still
    running then is reported as ``"timed out after S s (worker killed)"``, not run again, and its worker
    is restarted (:class:`_DaskWatchdog`); None: no limit. ``work`` must be importable on the workers.
    """
    import dask
    from dask.utils import parse_timedelta
    from distributed import Client, as_completed

    items = list(items)
    if not items:
        return
    lost_s = max(parse_timedelta(dask.config.get(LOST_WORKER_KEY)), RESTART_TIMEOUT_S)
    with dask.config.set({LOST_WORKER_KEY: f"{lost_s:g}s"}):  # read when a worker leaves (RESTART_TIMEOUT_S)
        cluster = start_local_cluster(workers, timeout_s) if scheduler is None else None
        client = Client(cluster if cluster is not None else scheduler, timeout=CONNECT_TIMEOUT)
        try:
            _refuse_threaded_workers(client, scheduler)
            watchdog = _DaskWatchdog(client, timeout_s) if timeout_s is not None else None
            task = partial(_announced, work) if watchdog is not None else work
            futures = client.map(task, items, key=list(keys) if keys is not None else None, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            reported: set = set()  # keys given up on by the watchdog (their cancelled futures still come back)
            pending = as_completed(futures)
            next_watch = time.monotonic() + WATCH_EVERY_S
            while not pending.is_empty():
                batch = pending.next_batch(block=watchdog is None)
                for fut in batch:
                    if fut.key in reported:
                        continue
                    if watchdog is not None:
                        watchdog.forget(fut.key)
                    i = index[fut.key]
                    try:
                        result = fut.result()
                    except BaseException as exc:  # KilledWorker, or an exception Dask could not carry
                        if isinstance(exc, KeyboardInterrupt):
                            raise
                        on_done(i, None, _dask_reason(exc))
                        continue
                    on_done(i, result, None)
                    fut.release()
                if watchdog is None:
                    continue
                if time.monotonic() >= next_watch:
                    for key, worker in watchdog.overdue():
                        reported.add(key)
                        on_done(index[key], None, watchdog.stop(futures[index[key]], worker))
                    next_watch = time.monotonic() + WATCH_EVERY_S
                if not batch:
                    time.sleep(min(0.05, WATCH_EVERY_S))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
