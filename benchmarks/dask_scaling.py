"""How the sweep scales on Dask: the same small sweep on a ``LocalCluster`` of 1 worker, of 2 workers,
and on a separately started ``dask scheduler`` with ``dask worker --nworkers 2 --nthreads 1``.

For each it prints the trial runs per second and the efficiency against one worker
(``throughput_n / (n * throughput_1)``), then whether the three ``trials.csv`` are identical. What is
timed: the trial phase, from the first trial run recorded to the last (rate = (runs - 1) / that
interval), which leaves out the cluster's start-up, the workers' first imports and one trial's
duration; the wall time of the whole sweep call is printed beside it.

    python benchmarks/dask_scaling.py [--trials N] [--latency-ms MS ...] [--keep DIR]

Each run writes into its own folder (a temporary one unless ``--keep``). The scheduler and workers of
the third run are subprocesses of this script, with the one-thread environment of the sweep's own
workers (:data:`lavqa_sumo.study.executor.ONE_THREAD_ENV`) and one task per worker
(:data:`lavqa_sumo.study.executor.LOCAL_CLUSTER_CONFIG`); they are stopped at the end, also on an error
or Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run from a checkout: the package next to this folder

from lavqa_sumo.study.executor import LOCAL_CLUSTER_CONFIG, ONE_THREAD_ENV  # noqa: E402
from lavqa_sumo.study.sweep import FigureOptions, SweepConfig, run_sweep  # noqa: E402

WORKERS_UP_TIMEOUT_S = 120.0
"""How long the external scheduler and its workers may take to come up [s]."""


@dataclass
class Timing:
    """When the trial runs of one sweep were recorded (``time.monotonic`` [s])."""

    runs: int = 0
    done_s: list[float] = field(default_factory=list)

    def start(self, n: int) -> None:
        self.runs = n

    def trial(self) -> None:
        self.done_s.append(time.monotonic())

    @property
    def rate_per_s(self) -> float:
        """Trial runs per second between the first and the last recorded (NaN with fewer than two)."""
        if len(self.done_s) < 2 or self.done_s[-1] <= self.done_s[0]:
            return float("nan")
        return (len(self.done_s) - 1) / (self.done_s[-1] - self.done_s[0])

    @property
    def phase_s(self) -> float:
        """The timed interval: first to last trial run recorded [s]."""
        return self.done_s[-1] - self.done_s[0] if self.done_s else float("nan")


@dataclass
class Run:
    name: str
    workers: int
    out: Path
    timing: Timing
    wall_s: float
    rows: int
    failed: int
    load_1min: float
    """The load average at the end of the run (other work on the machine shows here)."""


def machine() -> str:
    """The CPU model, the CPUs this process may use, the load."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    return f"{model}, {os.cpu_count()} CPUs ({usable} usable), load average {load}"


def sweep_config(args: argparse.Namespace, workers: int) -> SweepConfig:
    return SweepConfig(
        scenarios=(args.scenario,),
        latency_ms=tuple(args.latency_ms),
        methods=tuple(args.methods),
        trials=args.trials,
        seed=args.seed,
        workers=workers,
    )


def run_one(name: str, args: argparse.Namespace, out: Path, workers: int, scheduler: str | None = None) -> Run:
    """One sweep on Dask into ``out``: a LocalCluster of ``workers`` (the sweep starts it), or ``scheduler``."""
    timing = Timing()
    t0 = time.monotonic()
    result = run_sweep(
        sweep_config(args, workers),
        out,
        "dask",
        dask_scheduler=scheduler,
        fresh=True,
        figures=FigureOptions(study=False),
        on_start=timing.start,
        on_trial=timing.trial,
    )
    wall_s = time.monotonic() - t0
    if result.interrupted:  # run_sweep keeps what Ctrl-C left; the benchmark stops
        raise KeyboardInterrupt
    rows = getattr(result, "rows", None)  # counted by the sweep as it writes trials.csv, where it does
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    n_rows = rows if rows is not None else len(result.trials)
    return Run(name, workers, out, timing, wall_s, n_rows, result.failed, load)


def _env() -> dict[str, str]:
    """The environment of the external scheduler and workers: one thread each, the package importable,
    the scheduler's worker saturation as in the sweep's own LocalCluster."""
    env = dict(os.environ, **ONE_THREAD_ENV)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    for key, value in LOCAL_CLUSTER_CONFIG.items():  # distributed.scheduler.x-y -> DASK_DISTRIBUTED__SCHEDULER__X_Y
        env["DASK_" + key.upper().replace(".", "__").replace("-", "_")] = str(value)
    return env


class ExternalCluster:
    """``dask scheduler`` and ``dask worker --nworkers N --nthreads 1`` as subprocesses (each in its own
    process group, so that stopping it stops its nanny's workers too)."""

    def __init__(self, folder: Path, nworkers: int):
        self.folder = folder
        self.nworkers = nworkers
        self.procs: list[subprocess.Popen] = []
        self.address = ""

    def _spawn(self, name: str, argv: list[str]) -> None:
        log = open(self.folder / f"{name}.log", "wb")
        try:
            proc = subprocess.Popen(
                [sys.executable, "-m", "dask", *argv],
                env=_env(),
                cwd=self.folder,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        finally:
            log.close()
        self.procs.append(proc)

    def start(self) -> str:
        """Start both and wait until every worker is connected; the scheduler's address."""
        from distributed import Client

        sched_file = self.folder / "scheduler.json"
        sched_file.unlink(missing_ok=True)  # a --keep folder's from an earlier run
        self._spawn("scheduler", ["scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file)])
        deadline = time.monotonic() + WORKERS_UP_TIMEOUT_S
        while not sched_file.is_file():
            if self.procs[0].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"dask scheduler did not start; see {self.folder / 'scheduler.log'}")
            time.sleep(0.1)
        time.sleep(0.2)  # the file is written whole, but give it a moment
        self.address = json.loads(sched_file.read_text())["address"]
        self._spawn(
            "workers",
            ["worker", self.address, "--nworkers", str(self.nworkers), "--nthreads", "1", "--no-dashboard"],
        )
        with Client(self.address, timeout="30s") as client:
            client.wait_for_workers(self.nworkers, timeout=WORKERS_UP_TIMEOUT_S)
        return self.address

    def stop(self) -> None:
        """SIGTERM to each process group (workers first), SIGKILL what is left after 20 s."""
        for proc in reversed(self.procs):
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        for proc in reversed(self.procs):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait()
        self.procs = []


def report(runs: list[Run]) -> list[str]:
    """The table: trial runs per second and efficiency against the first (one-worker) run."""
    base = runs[0].timing.rate_per_s
    lines = [
        "| run | workers | trial runs | rows | failed | trial phase [s] | trial runs/s | efficiency "
        "| whole sweep [s] | load after |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in runs:
        rate = r.timing.rate_per_s
        eff = rate / (r.workers * base)
        lines.append(
            f"| {r.name} | {r.workers} | {r.timing.runs} | {r.rows} | {r.failed} | {r.timing.phase_s:.1f} | "
            f"{rate:.2f} | {eff:.0%} | {r.wall_s:.1f} | {r.load_1min:.2f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python benchmarks/dask_scaling.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="left_turn", help="built-in scenario or scenario file (default: left_turn)")
    p.add_argument("--methods", nargs="+", default=["proceed", "lavqa"], help="default: proceed lavqa")
    p.add_argument("--latency-ms", nargs="+", type=float, default=[200.0, 300.0, 400.0], help="default: 200 300 400")
    p.add_argument(
        "--trials",
        type=int,
        default=100,
        help="trials per method and latency (default: 100, i.e. 400 trial runs with the default methods and "
        "latencies: proceed runs once per trial)",
    )
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--keep", metavar="DIR", help="write the three runs into DIR (default: a temporary folder)")
    args = p.parse_args(argv)

    import dask
    import distributed

    scratch = None
    if args.keep:
        base = Path(args.keep)
        base.mkdir(parents=True, exist_ok=True)
    else:
        scratch = tempfile.TemporaryDirectory(prefix="dask_scaling_")
        base = Path(scratch.name)
    print(f"machine: {machine()}")
    print(
        f"python {platform.python_version()}, dask {dask.__version__}, distributed {distributed.__version__}; "
        f"sweep: {args.scenario}, methods {' '.join(args.methods)}, "
        f"tau {' '.join(f'{v:g}' for v in args.latency_ms)} ms, "
        f"{args.trials} trials, seed {args.seed}"
    )
    print(
        "timed: the trial phase, first to last trial run recorded (rate = (runs - 1) / interval): "
        "no cluster start-up, no first imports; 'whole sweep' is the run_sweep call, start-up included"
    )
    runs: list[Run] = []
    external = None
    try:
        for n in (1, 2):
            print(f"running: LocalCluster, {n} worker(s) ...", flush=True)
            runs.append(run_one(f"LocalCluster x{n}", args, base / f"local_{n}", n))
        external = ExternalCluster(base, 2)
        print("running: dask scheduler + dask worker --nworkers 2 --nthreads 1 ...", flush=True)
        address = external.start()
        runs.append(run_one("dask scheduler + worker x2", args, base / "external", 2, scheduler=address))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        if external is not None:
            external.stop()
        if runs:
            print("\n".join(report(runs)))
        same = len(runs) == 3 and all(
            (r.out / "trials.csv").read_bytes() == (runs[0].out / "trials.csv").read_bytes() for r in runs
        )
        if len(runs) == 3:
            print(f"trials.csv identical across the three runs: {same}")
        if scratch is not None:
            scratch.cleanup()
        else:
            print(f"outputs in {base}")
    return 0 if same and not any(r.failed for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
