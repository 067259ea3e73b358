"""A sweep of about 1000 trial runs killed twice with SIGKILL and resumed twice ends identical to an
uninterrupted one.

    python benchmarks/kill_resume.py [--out DIR] [--trials 42] [--workers 2]

Runs the same ``python -m lavqa_sumo.sweep`` command (3 scenarios x 4 methods x tau 200/300/400 ms x
``--trials``; 42 trials give 1008 trial runs, 1512 rows) once uninterrupted into ``OUT/whole`` and
once into ``OUT/killed``: started, killed (the whole process group, SIGKILL) after a third of the
runs, started again, killed after two thirds, started again to the end. Prints the record counts at
each kill, the wall times, and whether ``trials.csv``, ``summary.csv`` and ``summary.md`` are
byte-identical; exit 0 only if they are.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def sweep_cmd(out: Path, trials: int, workers: int) -> list[str]:
    return [
        sys.executable,
        "-m",
        "lavqa_sumo.sweep",
        "--trials",
        str(trials),
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--no-figures",
        "--quiet",
    ]


def records(out: Path) -> int:
    path = out / "trials.jsonl"
    return path.read_bytes().count(b"\n") if path.is_file() else 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--out",
        default=str(Path(tempfile.gettempdir()) / "kill_resume"),
        help="default: kill_resume in the system's temporary folder",
    )
    p.add_argument("--trials", type=int, default=42)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    base = Path(args.out)
    shutil.rmtree(base, ignore_errors=True)
    whole, killed = base / "whole", base / "killed"
    t0 = time.monotonic()
    subprocess.run(sweep_cmd(whole, args.trials, args.workers), check=True)
    t_whole = time.monotonic() - t0
    total = records(whole)
    print(f"uninterrupted: {total} trial runs in {t_whole:.0f} s")
    t0 = time.monotonic()
    for k, frac in enumerate((1 / 3, 2 / 3), start=1):
        proc = subprocess.Popen(
            sweep_cmd(killed, args.trials, args.workers), start_new_session=True, stderr=subprocess.DEVNULL
        )
        while records(killed) < frac * total:
            if proc.poll() is not None:
                print("the sweep ended before it was killed", file=sys.stderr)
                return 1
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        print(f"kill {k}: SIGKILL with {records(killed)} of {total} trial runs recorded")
    done = subprocess.run(sweep_cmd(killed, args.trials, args.workers), capture_output=True, text=True)
    t_killed = time.monotonic() - t0
    print(
        f"resumed twice: exit {done.returncode}; {done.stderr.strip().splitlines()[0] if done.stderr.strip() else ''}"
    )
    print(f"killed and resumed: {records(killed)} trial runs recorded, {t_killed:.0f} s in all")
    same = all(
        (whole / f).read_bytes() == (killed / f).read_bytes() for f in ("trials.csv", "summary.csv", "summary.md")
    )
    print(f"trials.csv, summary.csv, summary.md identical to the uninterrupted run: {same}")
    return 0 if same and done.returncode == 0 and records(killed) == total else 1


if __name__ == "__main__":
    sys.exit(main())
