"""The sweep process's peak memory against the number of trials (issue 14: a 10^5-trial sweep does not
grow the sweep's process with its trials).

Runs ``python -m lavqa_sumo.sweep`` of the cheapest trials (default: ``left_turn``, method ``proceed``,
one latency, ``--workers 2``, no figures) in a fresh process for each ``--trials`` count and prints that
process's own peak resident set (``getrusage(RUSAGE_SELF).ru_maxrss``: the worker processes, which run
the trials, are not counted), beside what it was after its imports, and the size of ``trials.jsonl``.
Then the summary stage alone (``trials.csv``, ``summary.csv``, ``summary.md`` from ``trials.jsonl``, as
the sweep computes them: :func:`lavqa_sumo.study.tables.build_tables`) in a fresh process per records
file, its peak resident set and its peak of Python allocations (tracemalloc, a second run); with
``--in-memory`` also the whole-table path (:func:`~lavqa_sumo.study.tables.load_trials_frame` and
:func:`~lavqa_sumo.study.tables.summarise`: every row at once, what the sweep did before).

``--synthesize N ...`` writes records of N trials per cell by replicating the real rows of the largest
sweep run here (or of ``--from DIR``) with new trial numbers, to measure the summary stage at sizes too
slow to run; ``--records DIR ...`` measures the summary stage of existing sweep folders, or of their
``trials.jsonl`` (the folder's ``config.json`` says what the sweep was).

    python benchmarks/sweep_memory.py --trials 1000 3000 --synthesize 10000 100000 --in-memory

Exit codes: 0 done, 1 a sweep failed, 2 bad input (one line).
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PROG = "python benchmarks/sweep_memory.py"


def _peak_rss_mib() -> float:
    """This process's peak resident set so far [MiB] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _import_baseline() -> None:
    """Import what a sweep imports, so that the baseline counts the libraries, not the trials."""
    import importlib

    for name in (
        "pandas",
        "numpy",
        "scipy.stats",
        "matplotlib.pyplot",
        "lavqa_sumo.sweep",
        "lavqa_sumo.study.sweep",
        "lavqa_sumo.study.executor",
        "lavqa_sumo.study.report",
        "lavqa_sumo.study.tables",
        "lavqa_sumo.sim.sumo",
    ):
        try:
            importlib.import_module(name)
        except ImportError:  # an older version of the package, without that module
            pass


def _child_sweep(argv: list[str]) -> int:
    """In the measured process: the sweep command; prints its peak memory as JSON on the last line."""
    _import_baseline()
    base = _peak_rss_mib()
    from lavqa_sumo.sweep import main as sweep_main

    t0 = time.monotonic()
    rc = sweep_main(argv)
    print(json.dumps({"rc": rc, "peak_mib": _peak_rss_mib(), "base_mib": base, "wall_s": time.monotonic() - t0}))
    return 0


def _config_of(folder: Path):
    """The :class:`SweepConfig` of a sweep folder, from its ``config.json``."""
    from lavqa_sumo.core.config import from_mapping
    from lavqa_sumo.study.sweep import SweepConfig

    sweep = json.loads((folder / "config.json").read_text())["sweep"]
    known = {k: v for k, v in sweep.items() if k in SweepConfig.__dataclass_fields__}
    return from_mapping(SweepConfig, known, source=str(folder / "config.json"))


def _child_summary(folder: Path, how: str, trace: bool, dest: Path) -> int:
    """In the measured process: the tables of a sweep folder from its ``trials.jsonl`` (``how``:
    ``streaming`` as the sweep does, or ``in-memory``, the whole table at once), written into ``dest``
    (not into the sweep's folder); prints its peak memory as JSON."""
    import tracemalloc

    _import_baseline()
    from lavqa_sumo.core.files import atomic_write_text
    from lavqa_sumo.study.records import TrialRecords
    from lavqa_sumo.study.report import summary_markdown
    from lavqa_sumo.study.sweep import load_scenarios
    from lavqa_sumo.study.tables import TaskGrid, build_tables, load_trials_frame, summarise

    config = _config_of(folder)
    scenarios = load_scenarios(config)
    base = _peak_rss_mib()
    dest.mkdir(parents=True, exist_ok=True)
    if trace:
        tracemalloc.start()
    t0 = time.monotonic()
    records = TrialRecords(folder)
    if how == "streaming":
        tables = build_tables(records, TaskGrid(config, [s.name for s in scenarios]), dest / "trials.csv")
        rows, summary = tables.rows, tables.summary
    else:
        trials = load_trials_frame(records, config, scenarios)
        atomic_write_text(dest / "trials.csv", trials.to_csv(index=False))
        rows, summary = len(trials), summarise(trials)
    atomic_write_text(dest / "summary.csv", summary.to_csv(index=False))
    atomic_write_text(dest / "summary.md", summary_markdown(summary) + "\n")
    wall = time.monotonic() - t0
    py_peak = tracemalloc.get_traced_memory()[1] / 2**20 if trace else None
    out = {"rows": rows, "peak_mib": _peak_rss_mib(), "base_mib": base, "wall_s": wall, "py_peak_mib": py_peak}
    print(json.dumps(out))
    return 0


def _run_child(args: list[str]) -> dict:
    """Run this script as a measured child process; its JSON line (or ``{"error": ...}``)."""
    proc = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    lines = proc.stdout.strip().splitlines()
    try:
        return json.loads(lines[-1])
    except (IndexError, ValueError):
        return {"error": (proc.stderr.strip().splitlines() or ["no output"])[-1]}


def _synthesize(source: Path, dest: Path, trials: int) -> int:
    """Records of ``trials`` trials per cell in ``dest``: ``source``'s records replicated with new trial
    numbers (cycling through its trials), with its ``run.json`` and a ``config.json`` saying ``trials``.
    Returns the rows written."""
    from lavqa_sumo.study.records import RECORDS_FILE, RUN_FILE

    groups: dict[tuple[str, str, str], list[dict]] = {}  # (scenario, method, latencies) -> its records
    with open(source / RECORDS_FILE, "rb") as f:
        for line in f:
            rec = json.loads(line)
            name, method, _, lats = rec["key"].rsplit("|", 3)
            groups.setdefault((name, method, lats), []).append(rec)
    if dest.exists():
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    rows = 0
    with open(dest / RECORDS_FILE, "w", encoding="utf-8") as f:
        for i in range(trials):
            for (name, method, lats), recs in groups.items():
                rec = recs[i % len(recs)]
                out_rows = [{**r, "trial": i} for r in rec["rows"]]
                key = f"{name}|{method}|{i}|{lats}"
                f.write(json.dumps({"key": key, "rows": out_rows}, separators=(",", ":")) + "\n")
                rows += len(out_rows)
    config = json.loads((source / "config.json").read_text())
    config["sweep"]["trials"] = trials
    (dest / "config.json").write_text(json.dumps(config, indent=2) + "\n")
    shutil.copy(source / RUN_FILE, dest / RUN_FILE)  # the trial count differs: informative only
    return rows


def _mib(path: Path) -> float:
    return path.stat().st_size / 2**20


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--trials", type=int, nargs="*", default=[1000, 10000], help="real sweeps of N trials each")
    p.add_argument("--scenario", default="left_turn", help="built-in scenario of the sweeps (default: left_turn)")
    p.add_argument("--method", default="proceed", help="the sweeps' one method (default: proceed)")
    p.add_argument("--latency-ms", type=float, default=300.0, help="the sweeps' one latency (default: 300)")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the sweeps (default: 2)")
    p.add_argument("--synthesize", type=int, nargs="*", default=[], metavar="N", help="synthetic records of N trials")
    p.add_argument("--from", dest="source", metavar="DIR", help="sweep folder whose rows --synthesize replicates")
    p.add_argument(
        "--records",
        nargs="*",
        default=[],
        metavar="DIR",
        help="existing sweep folders (or their trials.jsonl) to summarise",
    )
    p.add_argument("--in-memory", action="store_true", help="also the whole-table summary (the old path)")
    p.add_argument(
        "--work",
        default=str(Path(tempfile.gettempdir()) / "sweep_memory"),
        help="folder for the sweeps (default: sweep_memory in the system's temporary folder)",
    )
    p.add_argument("--no-summary", action="store_true", help="the sweeps only (e.g. of an older version)")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["--child"]:  # the measured process
        if argv[1] == "sweep":
            return _child_sweep(argv[2:])
        return _child_summary(Path(argv[2]), argv[1], trace=argv[3] == "trace", dest=Path(argv[4]))
    args = parser().parse_args(argv)
    for n in [*args.trials, *args.synthesize]:
        if not 1 <= n <= 1_000_000:
            print(f"{PROG}: error: trial counts must be in [1, 1000000], got {n}", file=sys.stderr)
            return 2
    folders = [Path(d).parent if Path(d).is_file() else Path(d) for d in args.records]  # a folder or its trials.jsonl
    for d in folders:
        if not (d / "trials.jsonl").is_file() or not (d / "config.json").is_file():
            print(f"{PROG}: error: --records {d}: no trials.jsonl and config.json there", file=sys.stderr)
            return 2
    if args.synthesize and not args.source and not args.trials:
        print(f"{PROG}: error: --synthesize needs --from DIR or a --trials sweep to copy", file=sys.stderr)
        return 2
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    print(
        f"sweeps: --scenario {args.scenario} --methods {args.method} --latency-ms {args.latency_ms:g} "
        f"--workers {args.workers} --no-figures; memory [MiB]: the measured process's own peak resident set"
    )
    print(
        f"{'stage':<22} {'trials':>7} {'rows':>7} {'trials.jsonl':>13} {'after imports':>13} {'peak RSS':>9} "
        f"{'growth':>7} {'py peak':>8} {'wall':>8}"
    )

    def line(stage, trials, rows, jsonl, got) -> None:
        if "error" in got:
            print(f"{stage:<22} {trials:>7} failed: {got['error']}")
            return
        py = got.get("py_peak_mib")
        print(
            f"{stage:<22} {trials:>7} {rows:>7} {jsonl:>10.1f} MB {got['base_mib']:>13.1f} {got['peak_mib']:>9.1f} "
            f"{got['peak_mib'] - got['base_mib']:>7.1f} {'-' if py is None else f'{py:.1f}':>8} {got['wall_s']:>7.1f}s",
            flush=True,
        )

    rc = 0
    for n in args.trials:
        out = work / f"sweep_{n}"
        if out.exists():
            shutil.rmtree(out)
        sweep = [
            *("--scenario", args.scenario, "--methods", args.method, "--latency-ms", f"{args.latency_ms:g}"),
            *("--trials", str(n), "--workers", str(args.workers), "--no-figures", "--quiet", "--out", str(out)),
        ]
        got = _run_child(["--child", "sweep", *sweep])
        if got.get("rc") not in (0, None):
            rc = 1
        line("sweep", n, n, _mib(out / "trials.jsonl") if (out / "trials.jsonl").is_file() else 0.0, got)
        folders.append(out)
    source = Path(args.source) if args.source else (work / f"sweep_{max(args.trials)}" if args.trials else None)
    for n in args.synthesize:
        assert source is not None
        dest = work / f"synthetic_{n}"
        _synthesize(source, dest, n)
        folders.append(dest)
    for k, d in enumerate([] if args.no_summary else folders):
        trials = _config_of(d).trials
        size = _mib(d / "trials.jsonl")
        for how in ("streaming", "in-memory") if args.in_memory else ("streaming",):
            dest = str(work / f"tables_{k}_{d.name}_{how}")
            got = _run_child(["--child", how, str(d), "rss", dest])
            traced = _run_child(["--child", how, str(d), "trace", dest])
            if "error" not in got and "error" not in traced:
                got["py_peak_mib"] = traced["py_peak_mib"]
            line(f"summary ({how})", trials, got.get("rows", 0), size, got)
    return rc


if __name__ == "__main__":
    sys.exit(main())
